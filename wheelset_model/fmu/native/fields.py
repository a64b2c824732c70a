"""The fields of the C runtime's ``wsn_model`` (``c/wheelset_core.h``) for a native model: one
table, from which the build writes ``wheelset_data.c`` (:func:`c_initializer`) and the Python
FMU's stepper fills the struct in memory (:mod:`.stepper`).

Arrays are given in the layout the C code reads: the B and K pieces column by column (the
runtime sums columns; M̄ = I in these coordinates), the rest row by row.
"""

from __future__ import annotations

import numpy as np

from wheelset_model.fmu.native.method import (MAX_SUBSTEP, NONLINEAR_ORDER, ORDER,
                                              partial_fractions, restricted_approximation)
from wheelset_model.fmu.native.data import NativeModel, PoleScan
from wheelset_model.rail.nonlinear import MAX_CONTACT_RATE_STEP
from wheelset_model.rail.nonlinear import MAX_SUBSTEP as NONLINEAR_SUBSTEP
from wheelset_model.rail.linear_model import OSCILLATING
from wheelset_model.rail.poles import STABILITY_TOLERANCE
from wheelset_model.rail.terms import MIN_SPEED

#: Bound on a tracked pole's error where it decides max_pole_real [1/s], and the safety factor
#: on its first-order residual bound (docs/fmu.md).
POLE_TOLERANCE = 1e-7
POLE_SAFETY = 10.0
#: A pole nearer 0 than this [1/s] is tracked beside the free rotation's zero pole (which is
#: otherwise left out of the tracking: it is 0 at every operating point).
ZERO_SEPARATION = 1e-2
#: Two tracked poles nearer than this (relative) are one pole whose partner was lost.
DUPLICATE_TOLERANCE = 1e-9
#: A tracked pole whose error bound does not converge (near a double pole, where the
#: first-order bound is far larger than the converged value's error) decides nothing while it
#: lies this far left of the largest real part [1/s].
UNDECIDED_MARGIN = 1.0


def model_fields(nm: NativeModel, scan: PoleScan, max_substep: float = MAX_SUBSTEP,
                 order: int = ORDER) -> dict:
    """``wsn_model`` field name -> value (int, float, the law's four numbers as a tuple, or an
    array for a pointer field), for ``nm`` and its pole scan; ``max_substep`` [s] and
    ``order`` of the linear step (``method.MAX_SUBSTEP`` and ``method.ORDER`` in the native
    FMU)."""
    gamma, _ = restricted_approximation(order)
    nl_gamma, _ = restricted_approximation(NONLINEAR_ORDER)
    law = nm.law
    Bz0 = np.array([X @ scan.zero_vector for X in (nm.B0, nm.B_b11, nm.B_lat, nm.B_N, nm.B_G)])
    return {
        "m": nm.m, "B0": nm.B0.T, "B_b11": nm.B_b11.T, "B_lat": nm.B_lat.T, "B_N": nm.B_N.T,
        "B_G": nm.B_G.T, "K0": nm.K0.T, "K_N": nm.K_N.T, "K_spin": nm.K_spin.T, "F": nm.F,
        "C_fixed": nm.C_fixed, "C_kin": nm.C_kin, "C_creep": nm.C_creep, "C_normal": nm.C_normal,
        "law": (law["a"], law["b"], law["c"], law["rho"]), "normal_load": nm.normal_load,
        "spin_per_speed": nm.spin_per_speed, "min_speed": float(MIN_SPEED),
        "max_substep": float(max_substep), "order": order, "gamma": gamma,
        "fractions": partial_fractions(order, gamma), "nl_order": NONLINEAR_ORDER,
        "nl_gamma": nl_gamma, "nl_fractions": partial_fractions(NONLINEAR_ORDER, nl_gamma),
        "stability_tolerance": float(STABILITY_TOLERANCE), "track_radius": scan.track_radius,
        "has_zero": int(scan.has_zero), "zero_separation": ZERO_SEPARATION,
        "duplicate_tolerance": DUPLICATE_TOLERANCE, "undecided_margin": UNDECIDED_MARGIN,
        "z0": scan.zero_vector, "Bz0": Bz0, "pole_tolerance": POLE_TOLERANCE,
        "pole_safety": POLE_SAFETY, "Fc": nm.Fc, "contact_active": int(nm.contact_active),
        "loads": int(nm.loads), "coupling_norm": nm.coupling_norm,
        "nl_max_substep": float(NONLINEAR_SUBSTEP), "nl_rate_step": float(MAX_CONTACT_RATE_STEP),
        "visc_re": nm.visc_factor.real, "visc_im": nm.visc_factor.imag, "B_visc": nm.B_visc.T,
        "K_visc": nm.K_visc.T, "freezing_frequency": nm.freezing_frequency,
        "oscillating": OSCILLATING,
    }


def _hex(x) -> str:
    return str(x) if isinstance(x, (int, np.integer)) else float(x).hex()


def c_initializer(fields: dict, name: str = "WSN_MODEL") -> str:
    """C source of the arrays and ``const wsn_model name = {...}`` for :func:`model_fields`
    (hexadecimal floating-point literals: the doubles exactly)."""
    out, inits = [], []
    for key, value in fields.items():
        if isinstance(value, np.ndarray):
            flat = np.ascontiguousarray(value, float).ravel()
            body = ",\n".join(", ".join(float(x).hex() for x in flat[i:i + 4])
                              for i in range(0, len(flat), 4))
            out.append(f"static const double {key}_[{max(len(flat), 1)}] = {{\n"
                       f"{body or '0.0'}\n}};\n")
            inits.append(f".{key} = {key}_")
        elif isinstance(value, tuple):
            inits.append(f".{key} = {{{', '.join(_hex(v) for v in value)}}}")
        else:
            inits.append(f".{key} = {_hex(value)}")
    out.append(f"const wsn_model {name} = {{\n    " + ",\n    ".join(inits) + "};\n")
    return "\n".join(out)
