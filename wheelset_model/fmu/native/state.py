"""The native FMU's serialised state (``fmi2SerializeFMUstate``), read and written from Python.

Layout (little-endian, the C struct ``State`` of ``c/wheelset_instance.h`` on x86-64): the magic
``WSN3``, the reduced size m (uint32), then time, s0, v, A, the three excitations, ρ_ad and
adhesion_scale (float64), the contact model (int32, 0 = linear) and 4 bytes of padding, the held-input step
map's progress — its step h [s] (float64, 0: none) and the columns formed (uint32) and 4 zero
bytes — then the state vector (2m float64).  The step map's progress makes the steps after a
restore bit-identical to the run's own.  The FMU checks every state it is given
(``docs/fmu.md``).
"""

from __future__ import annotations

import json
import struct

import numpy as np

MAGIC = 0x334E5357  # "WSN3" (WSN2, before adhesion_scale, is refused: another layout)
_HEAD = struct.Struct("<II9di4xdII")
FIELDS = ("time", "s0", "v", "A", "torque_excitation", "vertical_force_left",
          "vertical_force_right", "rho_ad", "adhesion_scale")


def is_native_state(data: bytes) -> bool:
    return len(data) >= 4 and struct.unpack_from("<I", data)[0] == MAGIC


def decode_state(data: bytes) -> dict:
    """``{"time", "s0", …, "rho_ad", "adhesion_scale", "nonlinear", "cache_h", "cache_cols", "x"}`` from
    serialised bytes.

    Raises
    ------
    ValueError
        Not a native wheelset state, or its size does not match its m.
    """
    data = bytes(data)
    if not is_native_state(data) or len(data) < _HEAD.size:
        raise ValueError("not a serialised state of WheelsetRailNative")
    magic, m, *vals = _HEAD.unpack_from(data)
    if len(data) != _HEAD.size + 16 * m:
        raise ValueError(f"state of {len(data)} bytes: m = {m} needs {_HEAD.size + 16 * m}")
    k = len(FIELDS)
    out = dict(zip(FIELDS, vals[:k]), nonlinear=vals[k], cache_h=vals[k + 1],
               cache_cols=vals[k + 2])
    out["x"] = np.frombuffer(data, "<f8", count=2 * m, offset=_HEAD.size).copy()
    return out


def encode_state(state: dict) -> bytes:
    """Inverse of :func:`decode_state`."""
    x = np.asarray(state["x"], "<f8")
    head = _HEAD.pack(MAGIC, x.size // 2, *(float(state[k]) for k in FIELDS),
                      int(state["nonlinear"]), float(state.get("cache_h", 0.0)),
                      int(state.get("cache_cols", 0)), 0)
    return head + x.tobytes()


def state_as_dict(data: bytes) -> dict:
    """Either FMU's serialised state as ``{"runtime": {"time", "x", ...}, ...}``: the Python
    FMU's JSON as it is, the native layout with ``"native": True``."""
    if is_native_state(data):
        native = decode_state(data)
        return {"native": True, "runtime": {**native, "x": native["x"].tolist()}}
    return json.loads(bytes(data).decode("utf-8"))


def state_as_bytes(state: dict) -> bytes:
    """Inverse of :func:`state_as_dict`."""
    if state.get("native"):
        return encode_state(state["runtime"])
    return json.dumps(state).encode("utf-8")
