"""The native FMU against the Python FMU's runtime with exact zero-order hold, on a run with s0
and v changing at every step (the report's check; the tests hold the full set of runs)."""

from __future__ import annotations

import math

import numpy as np

from wheelset_model.fmu import interface as spec
from wheelset_model.rail.linear_model import OUTPUTS
from wheelset_model.units import kmh_to_ms

#: Outputs compared (the Real ones) and the wheel-centre displacements, which share one scale.
COMPARED = OUTPUTS + ("max_pole_real",)
_DISPLACEMENTS = slice(5, 9)


def ramp_inputs(t: float, T: float) -> dict:
    """s0 0.005 -> 0.007 over the run, v from 40 km/h at 1 m/s², a 500 N·m torque and a 2 kN
    vertical force [SI]."""
    return {"s0": 0.005 + 0.002 * t / T, "v": kmh_to_ms(40.0) + t,
            "torque_excitation": 500 * math.sin(2 * math.pi * 15 * t),
            "vertical_force_left": 2000 * math.sin(2 * math.pi * 60 * t),
            "vertical_force_right": 0.0}


def nonlinear_inputs(t: float, T: float) -> dict:
    """Nonlinear contact (a parameter, set at the start only): s0 = 0.009 held, v from 40 km/h at
    1 m/s², an 800 N·m torque sinusoid, the 2 kN vertical force [SI]."""
    return {**ramp_inputs(t, T), "contact_model": "nonlinear", "s0": 0.009,
            "torque_excitation": 800 * math.sin(2 * math.pi * 15 * t)}


def viscous_inputs(t: float, T: float) -> dict:
    """A viscoelastic shaft, A = 0.02 held, with the inputs of :func:`ramp_inputs`."""
    return {**ramp_inputs(t, T), "A": 0.02}


#: Parameters among the inputs: set before the run only.
_START_ONLY = ("contact_model",)


def native_against_exact(fmu_path, preset: str = "full", h: float = 1e-3, steps: int = 300,
                         inputs=ramp_inputs) -> dict:
    """Step the native FMU (fmpy) and ``CoSimulation`` with ``discretisation = "exact"`` side by
    side with the same inputs at every step.

    Returns
    -------
    dict
        ``output_error``: the largest difference of a Real output over its peak (the four
        displacements share the largest of their peaks) [1]; ``pole_error``: largest
        |Δ max_pole_real| [1/s]; ``stable_identical`` (bool); ``steps``, ``h`` [s].
    """
    from wheelset_model.analysis.identification import FmuSession

    first = inputs(0.0, steps * h)
    sim = spec.build_simulation({**spec.defaults(), "preset": preset, "discretisation": "exact",
                                 **first})
    session = FmuSession(fmu_path, first, h, name="check")
    for k in _START_ONLY:
        first.pop(k, None)
    Yn, Yp, same = [], [], True
    try:
        for i in range(steps):
            u = {k: v for k, v in inputs(i * h, steps * h).items() if k not in _START_ONLY}
            for k, v in u.items():
                session.set(k, v)
            session.do_step()
            Yn.append([session.get(k) for k in COMPARED])
            stable = bool(session.fmu.getBoolean([session.vr["stable"]])[0])
            sim.set_inputs(**u)
            sim.step(h)
            out = sim.outputs()
            Yp.append([out[k] for k in COMPARED])
            same &= stable == out["stable"]
    finally:
        session.close()
    Yn, Yp = np.array(Yn), np.array(Yp)
    peaks = np.abs(Yp[:, :-1]).max(axis=0)
    peaks[_DISPLACEMENTS] = peaks[_DISPLACEMENTS].max()
    err = np.abs(Yn[:, :-1] - Yp[:, :-1]).max(axis=0) / np.maximum(peaks, 1e-300)
    return {"output_error": float(err.max()), "pole_error": float(np.abs(Yn[:, -1] - Yp[:, -1]).max()),
            "stable_identical": bool(same), "steps": steps, "h": h}
