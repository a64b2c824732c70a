"""The Python FMU's fast discretisation through the native FMU's C core (``fmu.native.stepper``):
against exact zero-order hold on whole runs with s0 and v changing at every step, across the
adhesion peak, at 1 and 0.1 ms; its set-up, fallback, errors and state.

"Within 1e-6 of each output's peak" as in ``tests/test_native_agreement.py``: the four wheel-centre
displacements share one scale, and every run excites every output (torque and vertical forces).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from wheelset_model.errors import WheelsetError
from wheelset_model.fmu import interface as spec
from wheelset_model.fmu.native import stepper as native_stepper
from wheelset_model.rail.linear_model import OUTPUTS
from wheelset_model.units import kmh_to_ms

from test_native_agreement import ramp  # noqa: E402  s0 0.005 -> 0.007, v at 1 m/s², forces

V40 = kmh_to_ms(40)


def across_peak(t, T):
    """s0 through the adhesion peak at 40 km/h (the slip pole crosses the axis)."""
    return {**ramp(t, T), "s0": 0.0110 + 0.0015 * t / T, "v": V40}


def run_both(preset, h, steps, inputs):
    first = inputs(0.0, steps * h)
    sims = [spec.build_simulation({**spec.defaults(), "preset": preset, "discretisation": d,
                                   **first}) for d in ("fast", "exact")]
    assert sims[0].native() is not None and sims[1].native() is None
    Y, S = [[], []], [[], []]
    for i in range(steps):
        u = inputs(i * h, steps * h)
        for k, sim in enumerate(sims):
            sim.set_inputs(**u)
            sim.step(h)
            out = sim.outputs()
            Y[k].append([out[n] for n in OUTPUTS] + [out["max_pole_real"]])
            S[k].append(out["stable"])
    return np.array(Y[0]), np.array(Y[1]), S[0], S[1]


CASES = [(p, h, c) for p in ("full", "paper") for h in (1e-3, 1e-4) for c in ("ramp", "peak")]


@pytest.mark.parametrize("preset,h,case", CASES, ids=[f"{p}-{h:g}-{c}" for p, h, c in CASES])
def test_fast_through_the_c_core_equals_exact(preset, h, case):
    steps = 300 if h == 1e-3 else 500
    yf, ye, sf, se = run_both(preset, h, steps, {"ramp": ramp, "peak": across_peak}[case])
    peaks = np.abs(ye[:, :-1]).max(axis=0)
    peaks[5:9] = peaks[5:9].max()
    err = np.abs(yf[:, :-1] - ye[:, :-1]).max(axis=0) / peaks
    assert err.max() <= 1e-6, dict(zip(OUTPUTS, err))
    assert err.max() > 0  # another integrator: not the same numbers by accident
    assert np.abs(yf[:, -1] - ye[:, -1]).max() <= 1e-6  # max_pole_real [1/s]
    assert sf == se
    if case == "peak":
        assert True in se and False in se


def test_the_stepper_is_used_only_where_it_applies(wheelset_fmu):
    import zipfile

    base = {**spec.defaults(), "preset": "paper"}
    assert spec.build_simulation(base).native() is not None
    assert spec.build_simulation({**base, "discretisation": "exact"}).native() is None
    assert spec.build_simulation({**base, "contact_model": "nonlinear"}).native() is None
    with zipfile.ZipFile(wheelset_fmu) as z:  # the FMU carries it: no compiler at run time
        assert f"resources/{native_stepper.LIBRARY}" in z.namelist()


def test_a_viscoelastic_shaft_is_still_discretised_exactly():
    base = {**spec.defaults(), "preset": "paper", "A": 0.02}
    sims = [spec.build_simulation({**base, "discretisation": d}) for d in ("fast", "exact")]
    for sim in sims:
        sim.set_inputs(torque_excitation=300.0)
        for _ in range(20):
            sim.step(1e-3)
    np.testing.assert_array_equal(sims[0].state.x, sims[1].state.x)


def test_without_a_compiler_fast_falls_back_to_boxes(monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler")
    monkeypatch.setattr(native_stepper, "_BUILT", {})
    sim = spec.build_simulation({**spec.defaults(), "preset": "paper"})
    with pytest.warns(UserWarning, match="no native stepper"):
        assert sim.native() is None
    sim.set_inputs(torque_excitation=200.0)
    sim.step(1e-3)  # boxes, as before
    assert math.isfinite(sim.outputs()["wheel_twist"])


def test_state_round_trip_and_errors_through_the_stepper():
    sim = spec.build_simulation({**spec.defaults(), "preset": "full", "s0": 0.011})
    sim.set_inputs(torque_excitation=200.0)
    for _ in range(20):
        sim.step(1e-3)
    st = sim.get_state()
    y = []
    for restore in (False, True, True):  # held inputs, then moving: both step paths
        if restore:
            sim.set_state(st)
        for k in range(40):
            if k >= 25:
                sim.set_inputs(s0=0.011 + 1e-5 * k, v=V40 + 1e-3 * k)
            sim.step(1e-3)
        y.append([sim.outputs()[n] for n in ("wheel_twist", "slip_left", "max_pole_real")])
    assert y[0][:2] == y[1][:2] == y[2][:2]  # bit for bit
    assert abs(y[0][2] - y[1][2]) <= 1e-9  # tracked poles: to their tolerance
    sim.set_inputs(v=0.1)
    with pytest.raises(WheelsetError, match="v = 0.1 m/s"):
        sim.step(1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sim.set_inputs(v=V40)
        sim.step(1e-3)


def test_the_struct_view_matches_the_table_of_fields(native_fmus):
    struct = native_stepper.model_struct()
    names = [f[0] for f in struct._fields_]
    from wheelset_model.fmu.native.data import native_model, pole_scan
    from wheelset_model.fmu.native.fields import model_fields

    nm = native_model(spec.build_simulation({**spec.defaults(), "preset": "paper"}).model)
    assert names == list(model_fields(nm, pole_scan(nm)))


def test_the_cheap_pole_bounds_bound_the_exact_ones():
    """Between refinements a tracked pole's residual bound comes from its anchor, the last
    point where it was formed (the triangle inequality over the pieces' coefficients: O(pieces)
    instead of O(pieces·m)); wherever it could decide anything it is formed exactly
    (``wheelset_poles.c``). The cheap bound must never be below the exact one: checked for
    every tracked pole, along a ramp in s0 and v through the adhesion peak, the tracking left
    as it is between the points (the anchors age) and advanced every tenth point."""
    import ctypes

    for preset in ("full", "paper"):
        sim = spec.build_simulation({**spec.defaults(), "preset": preset})
        stp, rho = sim.native(), sim.model.params.adhesion.rho
        ratio = stp._lib.wsn_stepper_bound_ratio
        ratio.restype, ratio.argtypes = ctypes.c_double, [ctypes.c_void_p, ctypes.c_void_p]
        stp.prepare(0.005, V40, rho, 0.0)
        stp.poles()
        worst = []
        for k in range(1, 61):
            stp.prepare(0.005 + 0.0002 * k, V40 + 0.05 * k, rho, 0.0)  # s0 to 0.017, past the peak
            worst.append(ratio(stp._md, stp._work))
            if k % 10 == 0:
                stp.poles()
        assert 0.0 < min(worst) and max(worst) <= 1.0 + 1e-12, (min(worst), max(worst))
