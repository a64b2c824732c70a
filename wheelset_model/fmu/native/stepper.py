"""The native FMU's C core stepping the Python FMU: one code path for the same physics.

With ``discretisation = "fast"`` and linear contact the Python FMU's runtime
(:class:`~wheelset_model.fmu.runtime.CoSimulation`) hands its steps to the C core of the native
FMU, loaded with ctypes: the rational zero-order-hold step, the outputs, and the tracked poles
(``docs/fmu.md``), the model filled into the C struct ``wsn_model`` in memory from the same table
the native FMU's ``wheelset_data.c`` is generated from (:func:`~.fields.model_fields`; the
struct's layout is read from ``c/wheelset_core.h`` and checked against the compiled library).
Substeps of at most :data:`MAX_SUBSTEP` keep ``fast`` within 1e-6 of ``exact`` (``docs/fmu.md``).

The library (:data:`LIBRARY`, the core without FMI) is built with the Python FMU, into its
``resources/``; outside an FMU it is compiled once per process into a temporary folder.  Without
a C compiler there is no stepper and ``fast`` interpolates over boxes as before.
"""

from __future__ import annotations

import atexit
import ctypes
import re
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np

from wheelset_model.errors import WheelsetError
from wheelset_model.fmu.native.fields import model_fields

#: The library's file name, and its sources (the numerical core and the ctypes entry points).
LIBRARY = "libwheelset_step.so"
SOURCES = ("wheelset_core.c", "wheelset_assemble.c", "wheelset_dense.c", "wheelset_lu.c",
           "wheelset_contact.c", "wheelset_visc.c", "wheelset_eigen.c", "wheelset_poles.c",
           "wheelset_candidate.c", "wheelset_pairs.c", "wheelset_qep.c", "wheelset_stepper.c")
#: Largest substep of the Python FMU's fast discretisation [s] (1 ms: six substeps; five kept
#: 1e-6 until the track states brought modes of 200-500 Hz, then 1.22e-6 measured).
MAX_SUBSTEP = 1.0e-3 / 6
#: Order of its rational step (the native FMU's is :data:`~.method.ORDER`; this one is the
#: order its 1e-6 was measured with).
ORDER = 5
_CTYPES = {"int": ctypes.c_int, "double": ctypes.c_double}


def _c_dir() -> Path:
    from importlib import resources

    return Path(str(resources.files("wheelset_model.fmu.native") / "c"))


def compile_library(out: Path, cc: str | None = None) -> Path:
    """Compile :data:`LIBRARY` into ``out`` (a file path) with ``cc`` (default ``CC`` or cc).

    Raises
    ------
    WheelsetError
        No compiler, or its error output.
    """
    import os

    cc = cc or os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        raise WheelsetError([f"C compiler {cc!r} not found"], "native stepper")
    src = _c_dir()
    cmd = [cc, "-std=c99", "-O3", "-fPIC", "-shared", f"-I{src}",
           *[str(src / f) for f in SOURCES], "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise WheelsetError([f"{' '.join(cmd)} failed:", proc.stderr.strip()], "native stepper")
    return out


_BUILT: dict = {}


def library(resources: str | None = None) -> Path | None:
    """The library: the FMU's ``resources/`` copy, else one compiled for this process (removed
    at exit); None, with a warning, when it cannot be compiled."""
    if resources and (Path(resources) / LIBRARY).is_file():
        return Path(resources) / LIBRARY
    if "path" not in _BUILT:
        tmp = Path(tempfile.mkdtemp(prefix="wheelset-step-"))
        atexit.register(shutil.rmtree, tmp, True)
        try:
            _BUILT["path"] = compile_library(tmp / LIBRARY)
        except WheelsetError as exc:
            warnings.warn(f"no native stepper ({exc}); fast discretisation interpolates over "
                          "boxes", stacklevel=2)
            _BUILT["path"] = None
    return _BUILT["path"]


class _Law(ctypes.Structure):
    _fields_ = [(k, ctypes.c_double) for k in ("a", "b", "c", "rho")]


def model_struct() -> type:
    """A ctypes Structure with ``wsn_model``'s fields, read from ``c/wheelset_core.h``."""
    text = (_c_dir() / "wheelset_core.h").read_text(encoding="utf-8")
    body = text[:text.index("} wsn_model;")].rsplit("typedef struct {", 1)[1]
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    fields = []
    for decl in body.split(";"):
        m = re.match(r"\s*(const\s+)?(double|int|wsn_law)\s+(.+)", decl, re.S)
        if not m:
            continue
        for name in (n.strip() for n in m.group(3).split(",")):
            if name.startswith("*"):
                fields.append((name[1:].strip(), ctypes.POINTER(ctypes.c_double)))
            else:
                fields.append((name, _Law if m.group(2) == "wsn_law" else _CTYPES[m.group(2)]))
    return type("WsnModel", (ctypes.Structure,), {"_fields_": fields})


class NativeStepper:
    """The C core at the operating points of one model, in the library's coordinates.

    Parameters
    ----------
    nm, scan : NativeModel, PoleScan
        :func:`~.data.native_model` and :func:`~.data.pole_scan` of the model.
    path : path
        The compiled :data:`LIBRARY`.
    max_substep : float
        Largest substep [s].
    """

    def __init__(self, nm, scan, path, max_substep: float = MAX_SUBSTEP):
        lib = self._lib = ctypes.CDLL(str(path))
        vp, d = ctypes.c_void_p, ctypes.c_double
        for name, res, args in (
                ("wsn_model_bytes", ctypes.c_size_t, []), ("wsn_model_check", d, [vp]),
                ("wsn_work_new", vp, [vp]), ("wsn_work_delete", None, [vp]),
                ("wsn_prepare", ctypes.c_int, [vp, vp, d, d, d, d, d, ctypes.c_int]),
                ("wsn_stepper_advance", ctypes.c_int, [vp, vp, vp, vp, vp, vp, d, vp, vp]),
                ("wsn_stepper_poles", ctypes.c_int, [vp, vp, vp]),
                ("wsn_stepper_outputs", None, [vp, vp, vp, vp, vp, vp]),
                ("wsn_stepper_forget", None, [vp])):
            getattr(lib, name).restype, getattr(lib, name).argtypes = res, args
        self._struct, self._arrays = model_struct()(), []
        fields = model_fields(nm, scan, max_substep, ORDER)
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                a = np.ascontiguousarray(value, float).ravel()
                self._arrays.append(a)
                value = a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
            elif isinstance(value, tuple):
                value = _Law(*value)
            setattr(self._struct, name, value)
        want = (fields["m"] + fields["law"][3] + fields["order"] + fields["track_radius"]
                + fields["loads"] + fields["nl_rate_step"] + fields["visc_im"]
                + fields["freezing_frequency"] + fields["B0"].flat[0] + fields["K_visc"].flat[0])
        self._md = ctypes.addressof(self._struct)
        if ctypes.sizeof(self._struct) != lib.wsn_model_bytes() or lib.wsn_model_check(
                self._md) != want:
            raise WheelsetError(["the C struct wsn_model does not match its header"],
                                "native stepper")
        self._work = lib.wsn_work_new(self._md)
        if not self._work:
            raise MemoryError("native stepper workspace")
        self.n = 2 * nm.m
        self.T = np.asfortranarray(nm.transform, float)  # column-major for the C matvec
        self.Ti = np.asfortranarray(np.linalg.inv(nm.transform), float)
        # buffers the C code reads and writes, by address (no conversion per call)
        self._xn, self._u, self._y, self._mr = np.zeros(self.n), np.zeros(3), np.zeros(9), np.zeros(1)
        self._x = np.zeros(self.n)
        self._addr = [a.ctypes.data for a in (self._xn, self._u, self._y, self._mr, self.T,
                                              self.Ti, self._x)]
        self.point = None

    def __del__(self):
        lib, work = getattr(self, "_lib", None), getattr(self, "_work", None)
        if lib is not None and work:
            lib.wsn_work_delete(work)

    def prepare(self, s0: float, v: float, rho: float, A: float, scale: float = 1.0) -> None:
        """The model at (s0 [1], v [m/s], ρ_ad [1], A [1]) on the rail condition ``scale``
        [1] (μ(s, v) times it, ``adhesion_scale``), validated by the caller."""
        point = (s0, v, rho, A, scale)
        if point == self.point:
            return
        self.point = None
        if self._lib.wsn_prepare(self._md, self._work, s0, v, rho, scale, A, 0) != 0:
            raise WheelsetError([f"the realisation of the viscoelastic shaft failed at s0 = "
                                 f"{s0:g}, v = {v:g} m/s, A = {A:g}"], "doStep")
        self.point = point

    def forget(self) -> None:
        """Drop the held-input step map (at a saved, restored or reset state), so that the
        steps after a restored state take the path they took after it was saved: the run
        repeats bit for bit."""
        self._lib.wsn_stepper_forget(self._work)

    def step(self, x: np.ndarray, u: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(state, outputs) after a step h [s] from x with the inputs u held (library
        coordinates; every step starts from them, so that a restored state repeats a run bit
        for bit)."""
        self._x[:] = x
        self._u[:] = u
        xn, ua, ya, _, T, Ti, xa = self._addr
        rc = self._lib.wsn_stepper_advance(self._md, self._work, T, Ti, xa, ua, h, ya, xn)
        if rc != 0:
            raise WheelsetError([("state is no longer finite after the step (growth beyond "
                                  "floating point range)") if rc == -2
                                 else "singular iteration matrix"], "doStep")
        return self._x.copy(), self._y.copy()

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """The outputs (``OUTPUTS``, SI) at state x (library coordinates), without stepping."""
        self._x[:] = x
        xn, _, ya, _, T, _, xa = self._addr
        self._lib.wsn_stepper_outputs(self._md, self._work, T, xa, ya, xn)
        return self._y.copy()

    def poles(self) -> tuple[float, bool]:
        """(max_pole_real [1/s], stable) at the prepared point."""
        stable = self._lib.wsn_stepper_poles(self._md, self._work, self._addr[3])
        if stable < 0:
            raise WheelsetError(["the eigenvalue iteration did not converge"], "poles")
        return float(self._mr[0]), bool(stable)


def for_model(lin, resources: str | None = None, max_substep: float = MAX_SUBSTEP):
    """The stepper of a :class:`~wheelset_model.rail.linear_model.LinearWheelsetModel`, or None
    when the library cannot be had (no C compiler): the caller then interpolates.

    Raises
    ------
    WheelsetError
        When the model's pieces do not rebuild it (:func:`~.data.native_model`).
    """
    from wheelset_model._threads import one_blas_thread
    from wheelset_model.fmu.native.data import native_model, pole_scan

    path = library(resources)
    if path is None:
        return None
    # made when first needed, in a host's process whose BLAS threads we do not control: on
    # one thread, as the model itself was built (small matrices)
    with one_blas_thread():
        nm = native_model(lin)
        scan = pole_scan(nm)
    return NativeStepper(nm, scan, path, max_substep)
