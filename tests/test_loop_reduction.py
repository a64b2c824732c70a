"""The design search's reduced plant and its pool of scoring processes, against the full
closed loop: poles in the band, static gain, scores; the same scores in every process."""

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("control")

from wheelset_model.analysis.antislip import Candidate, LoopPoint, Requirements  # noqa: E402
from wheelset_model.analysis.antislip_design import fmu_linear_model  # noqa: E402
from wheelset_model.analysis.drive_loop import BAND_HZ, TWO_PI  # noqa: E402
from wheelset_model.analysis.loop_check import energy_operators  # noqa: E402
from wheelset_model.analysis.loop_reduction import reduce_plant  # noqa: E402
from wheelset_model.analysis.score_pool import ScorePool  # noqa: E402
from wheelset_model.errors import WheelsetError  # noqa: E402
from wheelset_model.units import kmh_to_ms  # noqa: E402

from test_antislip_design import CTRL  # noqa: E402

#: (s0, v [km/h]): the rising branch, the falling branch at low and at high speed
POINTS = ((0.003, 20.0), (0.014, 40.0), (0.03, 200.0))


@pytest.fixture(scope="module")
def points():
    full = fmu_linear_model(preset="full")
    energy = energy_operators(full)
    return [LoopPoint(full.to_statespace(s0, kmh_to_ms(v)), s0, kmh_to_ms(v), full, energy)
            for s0, v in POINTS]


def _controllers():
    """CTRL and nine controllers around it (every parameter within ±50 %)."""
    rng = np.random.default_rng(7)
    names = [k for k in CTRL.__dataclass_fields__ if k != "sensor_filter"]
    out = [CTRL]
    for _ in range(9):
        f = np.exp(0.4 * rng.standard_normal(len(names)))
        out.append(replace(CTRL, **{k: getattr(CTRL, k) * x for k, x in zip(names, f)}))
    return out


def _band(lam):
    lam = lam[(lam.imag >= -1e-9) & (np.abs(lam) > 1e-5) & (np.abs(lam) < TWO_PI * BAND_HZ)]
    return lam[np.argsort(np.abs(lam))]


def test_reduction_keeps_the_band_and_the_static_gain(points):
    for p in points:
        red = p.reduced
        assert 20 < red.A.shape[0] < p.plant.A.shape[0]  # states dropped, the band kept
        lam = np.linalg.eigvals(p.plant.A)
        inband = lam[np.abs(lam) < TWO_PI * BAND_HZ]
        assert all(np.min(np.abs(red.kept - x)) < 1e-9 * max(abs(x), 1) for x in inband)
        # the dropped modes' static correction: the same response in the band
        s = 1j * TWO_PI * np.array([0.5, 20.0, 150.0])
        full = p.plant.frequency_response(s.imag)[:, :2]
        r = np.array([(red.C @ np.linalg.solve(z * np.eye(len(red.A)) - red.A, red.B)
                       + red.D).ravel() for z in s])
        np.testing.assert_allclose(r, full, rtol=1e-6)


def test_reduced_closed_loop_poles_are_the_full_ones_in_the_band(points):
    worst = 0.0
    for p in points:
        for c in _controllers():
            full = _band(np.linalg.eigvals(p.plant.closed_loop(c)))
            red = _band(np.linalg.eigvals(p.reduced.closed_loop(c.matrices(p.speed, p.radius))))
            assert len(red) == len(full)
            worst = max(worst, max(np.min(np.abs(red - x)) / abs(x) for x in full))
    assert worst < 3e-6, worst


def test_score_from_the_reduced_plant_equals_the_full_plants(points):
    req = Requirements()
    for p in points:
        for c in _controllers():
            red = p.score(c, req)
            kept, p.reduced = p.reduced, reduce_plant(p.plant, tolerance=1e-30)  # keeps all
            assert p.reduced.A.shape == p.plant.A.shape
            full = p.score(c, req)
            p.reduced = kept
            assert red == pytest.approx(full, rel=1e-5, abs=1e-5)


def test_candidate_is_the_controller_at_every_speed(points):
    p = points[1]
    cand = Candidate(CTRL, p.radius)
    for v in (3.0, p.speed, 55.0):
        for a, b in zip(cand.matrices(v), CTRL.matrices(v, p.radius)):
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=0)
    w = p.omega[::50]
    K = CTRL.frequency_response(w, p.speed, p.radius)
    H = CTRL.speed_feedback(w)
    np.testing.assert_allclose(K, np.column_stack([H * p.speed, H * 1j * w]) / p.radius,
                               rtol=1e-14)


def test_pool_scores_and_checks_are_the_serial_ones(points):
    req = Requirements()
    cs = _controllers()[:3]
    with ScorePool(points, 1) as serial:
        s1 = [serial.scores(c, req, [0, 1, 2]) for c in cs]
        k1 = serial.checks([(0, None), (1, CTRL), (2, cs[1])])
    with ScorePool(points, 2) as pool:
        s2 = [pool.scores(c, req, [0, 1, 2]) for c in cs]
        k2 = pool.checks([(0, None), (1, CTRL), (2, cs[1])])
        with pytest.raises(AttributeError):  # a worker's error reaches the caller
            pool.scores("not a controller", req, [0, 1])
        assert pool.scores(CTRL, req, [2]) == [s1[0][2]]  # and the pool still answers
    assert s1 == s2 and k1 == k2


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_pool_refuses_bad_workers(points, workers):
    with pytest.raises(WheelsetError, match="workers"):
        ScorePool(points, workers)
