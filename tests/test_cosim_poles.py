"""The discrete model of the co-simulated loop and the identification of its poles, without
FMUs: RK4's map against its closed form, the coupling shift's first-order convergence, and
ERA on a record the discrete model itself produces."""

import numpy as np
import pytest

pytest.importorskip("control")

from wheelset_model.analysis.antislip_design import fmu_linear_model  # noqa: E402
from wheelset_model.analysis.cosim_check import CosimRecord  # noqa: E402
from wheelset_model.analysis.cosim_poles import (compare_poles, cosim_discrete_model,  # noqa: E402
                                                 discrete_poles, excited_poles, hankel_order,
                                                 identify_poles, rk4_map)
from wheelset_model.analysis.drive_loop import DriveParameters, closed_loop_statespace  # noqa: E402
from wheelset_model.units import kmh_to_ms  # noqa: E402

S0, V = 0.002, kmh_to_ms(40.0)  # rising branch: the loop without control is stable


@pytest.fixture(scope="module")
def loop():
    model = fmu_linear_model(preset="full")
    ws = model.to_statespace(S0, V)
    r = model.radius[0]
    pred = excited_poles(closed_loop_statespace(ws, None, DriveParameters(), V, r))
    return ws, r, pred


def test_rk4_map_is_the_rk4_polynomial():
    a, b, h = -300.0, 2.0, 3e-5  # two substeps of 1.5e-5
    P, Q = rk4_map(np.array([[a]]), np.array([[b]]), h)
    x = a * h / 2
    R = 1 + x + x**2 / 2 + x**3 / 6 + x**4 / 24
    assert P[0, 0] == pytest.approx(R**2, rel=1e-14)
    # held input: the fixed point of the map is the ODE's, -b u / a
    assert Q[0, 0] / (1 - P[0, 0]) == pytest.approx(-b / a, rel=1e-12)


def test_coupling_shift_is_first_order_in_the_step(loop):
    ws, r, pred = loop
    errs = []
    for h in (4e-5, 2e-5, 1e-5):
        F = cosim_discrete_model(ws, None, DriveParameters(), V, r, h)[0]
        errs.append(compare_poles(pred, discrete_poles(F, h))[1])
    assert errs[0].max() > 5e-5  # the one-step delay is felt (measured 8.8e-5)
    ratio = errs[1] / errs[2]
    assert np.all(np.abs(ratio - 2) < 0.05), ratio  # error ∝ h
    assert np.all(np.abs(errs[0] / errs[1] - 2) < 0.05)


def test_era_returns_the_discrete_poles_of_a_discrete_record(loop):
    """A free response of the discrete model (3 outputs, 2.5e-5 s): ERA at the order of the
    Hankel singular values gives back its poles; a truncated order does not.  The record is
    0.12 s long: with the track as states the model has 44 more states, and from 0.08 s the
    slip pole came out 1.1e-6 off."""
    ws, r, pred = loop
    h = 2.5e-5
    F, G, H = cosim_discrete_model(ws, None, DriveParameters(), V, r, h)
    x = np.zeros(len(F))
    ys = []
    for k in range(int(round(0.13 / h))):
        x = F @ x + G[:, 0] * (0.2 if k < 200 else 0.0)
        ys.append(H @ x)
    ys = np.array(ys)
    rec = CosimRecord(h * np.arange(1, len(ys) + 1),
                      {"wheelset.slip_left": S0 + ys[:, 0], "wheelset.wheel_twist": ys[:, 1],
                       "drive.torque": ys[:, 2]})
    discrete, _ = compare_poles(pred, discrete_poles(F, h))
    ident, _ = compare_poles(discrete, identify_poles(rec, S0, 5e-3, duration=0.12))
    assert np.all(np.abs(ident - discrete) < 1e-6 * np.abs(discrete))
    assert hankel_order(np.array([1.0, 1e-3, 1e-10, 1e-13, 1e-14])) == 6


def test_a_stopped_identification_run_is_an_error():
    """A record that ended early (an FMU refused a step) is not identified from."""
    from wheelset_model.analysis.cosim_check import CosimRecord
    from wheelset_model.analysis.cosim_poles import identify_poles
    from wheelset_model.errors import WheelsetError

    t = np.arange(50) * 1e-4
    sig = {k: np.exp(-t) for k in ("wheelset.slip_left", "wheelset.wheel_twist", "drive.torque")}
    rec = CosimRecord(t, sig, {"time": 0.0049, "message": "wheelset: slip run-away"})
    with pytest.raises(WheelsetError, match="stopped at t = 0.0049 s: wheelset: slip run-away"):
        identify_poles(rec, 0.0, 0.0, 0.004)
