"""Fast (interpolated) discretisation against the exact one: error estimates of the boxes,
agreement over ramps, ``stable`` across the stability boundary, the nonlinear contact."""

import numpy as np
import pytest

from wheelset_model import WheelsetError
from wheelset_model.fmu import interface as spec
from wheelset_model.stepping.chebyshev import chebyshev_coefficients, lobatto
from wheelset_model.stepping.discretisation import (TOL_POLE, TOL_STEP, BoxStep, Discretiser,
                                           energy_weights)
from wheelset_model.fmu.runtime import CoSimulation
from wheelset_model.rail.linear_model import OUTPUT_UNITS, LinearWheelsetModel, discretise
from wheelset_model.rail.terms import rail_preset
from wheelset_model.units import kmh_to_ms

V40 = kmh_to_ms(40)


@pytest.fixture(scope="module")
def models(default_matrices):
    return {p: LinearWheelsetModel(default_matrices, rail_preset(p), modes=16)
            for p in ("paper", "full")}


def test_chebyshev_coefficients_of_a_polynomial():
    x = lobatto(9)
    f = 3.0 - 2.0 * x + 0.5 * (4 * x**3 - 3 * x)  # 3 T0 − 2 T1 + 0.5 T3
    np.testing.assert_allclose(chebyshev_coefficients(f, 0), [3, -2, 0, 0.5, 0, 0, 0, 0, 0],
                               atol=1e-14)


def _box_step(model, h, *points):
    d = Discretiser(model, "fast")
    for p in points[:-1]:
        d.step_map(*p[:2], 0.0, h, *p[2:])
    p = points[-1]
    step = d.step_map(*p[:2], 0.0, h, *p[2:])
    assert isinstance(step, BoxStep) and d.boxes_built == 1
    return d, step.lb


#: operating points of a run that moves in (s0, v), and of one whose adhesion_scale ramps too,
#: the whole point slowly enough for a box over the scale to pay (c 1e-5, s0 1e-7 a step)
RUNS = {"held": [(0.009, 11.11), (0.009 + 1e-6, 11.11 + 1e-4)],
        "ramping": [(0.009, 11.11, 1.0), (0.009 + 1e-7, 11.11 + 1e-4, 1.0 - 1e-5),
                    (0.009 + 2e-7, 11.11 + 2e-4, 1.0 - 2e-5)]}


@pytest.mark.parametrize("rail", sorted(RUNS))
@pytest.mark.parametrize("preset", ["paper", "full"])
def test_box_error_below_tolerance_and_estimate(models, preset, rail):
    """At random points of a box: the interpolated step map, output map and largest pole
    real part against the exact ones (the tolerances are the documented ones); with the
    adhesion_scale held (one node in it) and ramping (interpolated over it too)."""
    model, h = models[preset], 1e-3
    d, lb = _box_step(model, h, *RUNS[rail])
    box = lb.box
    assert (box.degree[2] > 1) is (rail == "ramping")
    rng = np.random.default_rng(7)
    n, p = lb.n, lb.p
    eye = np.eye(n + p)
    worst = 0.0
    for _ in range(6):
        s0, v, c = rng.uniform(box.lo, box.hi)
        om = model.with_adhesion_scale(c).at(s0, v)
        Phi, Gam = discretise(om.A, om.B, h)
        w = energy_weights(om.A)
        g = 1.0 / np.linalg.norm(w[:, None] * Gam, axis=0)
        col = np.r_[1.0 / w, g]
        step = d.step_map(s0, v, 0.0, h, c)
        S = np.column_stack([step.advance(eye[:n, k], eye[n:, k])[0] for k in range(n + p)])
        exact = np.hstack([Phi, Gam])
        err = np.linalg.norm(w[:, None] * (S - exact) * col) / np.linalg.norm(
            w[:, None] * exact * col)
        worst = max(worst, err)
        x = rng.standard_normal(n) / w
        u = rng.standard_normal(p) / g
        y, y_ex = step.output(x, u), om.C @ x + om.D @ u + om.y0
        x1, y1 = step.advance(x, u)
        x1_ex = Phi @ x + Gam @ u
        y1_ex = om.C @ x1_ex + om.D @ u + om.y0
        scale = np.abs(om.C / w).sum(axis=1) + np.abs(om.y0)
        assert np.all(np.abs(y - y_ex) <= 1e-9 * scale)
        assert np.all(np.abs(y1 - y1_ex) <= 1e-9 * (scale + np.abs(y1_ex)))
        assert np.linalg.norm(w * (x1 - x1_ex)) <= 1e-9 * np.linalg.norm(w * x1_ex)
        assert abs(step.max_real - om.max_real) <= TOL_POLE
        assert step.stable is om.stable
    # the documented guarantee of the method (not 10x the measured 3e-13 / 7e-12: the
    # estimate is conservative by design, and this is what a user may rely on)
    assert worst <= TOL_STEP


def test_constant_inputs_stay_exact(models):
    model = models["paper"]
    runs = {}
    for method in ("exact", "fast"):
        sim = CoSimulation(model, 0.012, V40, discretisation=method)
        sim.set_inputs(torque_excitation=300.0)
        for _ in range(30):
            sim.step(1e-3)
        runs[method] = (sim.state.x.copy(), sim.outputs().complete())
        assert sim.discretiser.boxes_built == 0
    np.testing.assert_array_equal(runs["exact"][0], runs["fast"][0])
    assert runs["exact"][1] == runs["fast"][1]


def _run(model, method, inputs, steps, h=1e-3, contact_model="linear"):
    s0, v, _ = inputs(0)
    sim = CoSimulation(model, s0, v, contact_model=contact_model, discretisation=method)
    rows = []
    for k in range(steps):
        s0, v, tq = inputs(k)
        sim.set_inputs(s0=s0, v=v, torque_excitation=tq, vertical_force_left=100.0)
        sim.step(h)
        out = sim.outputs().complete()
        rows.append([float(out[n]) for n in sorted(out)])
    return sorted(out), np.array(rows), sim


def _assert_agree(names, exact, fast):
    """Each output within 1e-6 of its peak (the contract of ``fast``; measured 1e-10 to 2e-8,
    docs/performance.md); ``stable`` identical.  Two outputs can be
    rounding noise in both methods: ``max_pole_real`` on the stable side is the λ = 0 of the
    free rotation (about 1e-10 1/s; also allowed TOL_POLE absolute), and an output that is
    zero by structure (the longitudinal wheel displacement of the paper preset, which no
    input drives: 1e-15 m) — it is held to 1e-6 of the largest peak of the outputs with the
    same unit."""
    peaks = np.abs(exact).max(axis=0)
    unit = [OUTPUT_UNITS.get(n, n) for n in names]
    for i, name in enumerate(names):
        err = np.abs(exact[:, i] - fast[:, i]).max()
        if name == "stable":
            assert err == 0, name
            continue
        peak = peaks[i]
        same_unit = max(p for p, u in zip(peaks, unit) if u == unit[i])
        if peak < 1e-6 * same_unit:  # zero by structure, rounding noise in both methods
            peak = same_unit
        floor = TOL_POLE if name == "max_pole_real" else 0.0
        assert err <= 1e-6 * peak + floor, (name, err, peaks[i])


@pytest.mark.parametrize("preset", ["paper", "full"])
def test_fast_agrees_with_exact_on_a_ramp(models, preset):
    """The benchmark's ramp (s0 and v change at every step, wrapping after 500 steps)."""
    def ramp(k):
        return 0.009 + 1e-6 * (k % 500), 11.11 + 1e-4 * (k % 500), 10.0

    names, exact, _ = _run(models[preset], "exact", ramp, 520)
    _, fast, sim = _run(models[preset], "fast", ramp, 520)
    _assert_agree(names, exact, fast)
    assert sim.discretiser.boxes_built >= 1


def test_stable_identical_across_the_stability_boundary(models):
    """Paper preset at 40 km/h: s0 ramps through the adhesion peak (0.011735), where the
    slip pole crosses the imaginary axis, and back."""
    def across(k):
        return 0.011635 + 2e-7 * (k if k < 1000 else 2000 - k), V40, 10.0

    names, exact, _ = _run(models["paper"], "exact", across, 1200)
    _, fast, _ = _run(models["paper"], "fast", across, 1200)
    st = names.index("stable")
    assert exact[:, st].min() == 0 and exact[:, st].max() == 1  # the sign does change
    _assert_agree(names, exact, fast)


@pytest.mark.parametrize("preset", ["paper", "full"])
def test_nonlinear_contact_fast_agrees_with_exact(models, preset):
    def speed_and_torque(k):
        return 0.009, 11.11 + 1e-4 * (k % 500), 10.0 + 50.0 * ((k % 20) - 10)

    names, exact, _ = _run(models[preset], "exact", speed_and_torque, 150,
                           contact_model="nonlinear")
    _, fast, sim = _run(models[preset], "fast", speed_and_torque, 150,
                        contact_model="nonlinear")
    _assert_agree(names, exact, fast)
    assert sum(f.boxes_built for f in sim._nonlinear._families.values()) >= 1


def _schedule_run(model, schedule, s0, v):
    """A nonlinear-contact run of (h, s0, v, torque) steps: outputs and state at each step."""
    sim = CoSimulation(model, s0, v, contact_model="nonlinear", discretisation="fast")
    rows = []
    for h, s, vv, tq in schedule:
        sim.set_inputs(s0=s, v=vv, torque_excitation=tq, vertical_force_left=100.0)
        sim.step(h)
        out = sim.outputs().complete()
        rows.append([float(out[n]) for n in sorted(out)] + sim.state.x.tolist())
    return np.array(rows)


def _threshold_slip(model, v, h):
    """The s0 at speed v where the substep rule of a step h changes from 10 to 20 substeps."""
    from wheelset_model.stepping import etd_kernels

    ig = CoSimulation(model, 0.009, v, contact_model="nonlinear")._nonlinear
    n = ig._min_substeps(h)

    def need(s):
        nom = ig.operating(s, v, 0.0)
        law = ig._law(nom)
        return ig._rate(nom, h) * abs(etd_kernels.adhesion_slope(s, *law[4:8]))

    lo, hi = 0.009, 0.005  # need(lo) <= n < need(hi)
    assert need(lo) <= n < need(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if need(mid) <= n else (lo, mid)
    return lo


def test_kept_kernel_arguments_give_the_same_bits(models, monkeypatch):
    """The per-step path of the nonlinear integrator (the kernel's arguments kept from the
    last step) against the general path on the same runs: identical outputs and states, and
    the per-step path did take most steps.  Runs: v and the torque at every step and s0 once;
    nine other step sizes in between (the family of the first is dropped from the cache); s0
    dithered across the substep rule's threshold (10 and 20 substeps in turn, the second
    family's box built on the way)."""
    from wheelset_model.stepping.nonlinear_integrator import NonlinearIntegrator

    model = models["full"]
    ramp = [(1e-3, 0.009 if k < 200 else 0.0091, 11.11 + 1e-4 * k, 10.0 + 50.0 * (k % 7))
            for k in range(300)]
    sizes = [(1e-3 * (1 + 0.01 * (k - 19) * (19 < k < 29)), 0.009, 11.11 + 1e-4 * (k % 50),
              10.0 + 50.0 * (k % 7)) for k in range(49)]
    s_thr, v_thr = _threshold_slip(model, 4.6, 1e-3), 4.6
    dither = ([(1e-3, s_thr + 2e-6 + 1e-7 * (k % 3), v_thr + 1e-5 * k, 0.0) for k in range(40)]
              + [(1e-3, s_thr + (2e-6 if c == "a" else -2e-6), v_thr + 1e-5 * (40 + j), 0.0)
                 for j, c in enumerate("babababbaa" * 3)])
    general = NonlinearIntegrator._advance_hot
    for schedule, s0, v, share in ((ramp, 0.009, 11.11, 0.8), (sizes, 0.009, 11.11, 0.6),
                                   (dither, s_thr + 2e-6, v_thr, 0.5)):
        taken = []

        def counting(self, *args):
            x = general(self, *args)
            taken.append(x is not None)
            return x

        monkeypatch.setattr(NonlinearIntegrator, "_advance_hot", counting)
        kept = _schedule_run(model, schedule, s0, v)
        monkeypatch.setattr(NonlinearIntegrator, "_advance_hot", lambda self, *args: None)
        every = _schedule_run(model, schedule, s0, v)
        assert sum(taken) > share * len(schedule)
        np.testing.assert_array_equal(kept, every)


def test_discretisation_value_is_checked(models):
    assert "discretisation = 'quick'" in spec.check_value("discretisation", "quick")
    assert spec.check_value("discretisation", "exact") is None
    with pytest.raises(WheelsetError, match="discretisation"):
        CoSimulation(models["paper"], discretisation="quick")


def test_speed_sweep_builds_one_dimensional_boxes(models):
    """A vehicle accelerating at 1 m/s² at constant s0 (the nonlinear contact's FMU case):
    the boxes have one node in s0 and are SPEED_ONLY_WIDENING times wider in v, and the
    interpolated run agrees with the exact one (outputs within 1e-6 of their peaks, stable
    identical)."""
    def sweep(k):
        return 0.009, V40 + 1e-3 * k, 10.0

    names, exact, _ = _run(models["full"], "exact", sweep, 450)
    _, fast, sim = _run(models["full"], "fast", sweep, 450)
    _assert_agree(names, exact, fast)
    boxes = [lb.box for bx in sim.discretiser._boxes.values() for lb in bx]
    assert boxes and all(b.degree[0] == 1 and b.lo[0] == b.hi[0] == 0.009 for b in boxes)
    assert all(b.hi[1] - b.lo[1] > 2 * 0.005 * V40 for b in boxes)  # wider than a 2-D box


def test_fixed_direction_interpolates_the_other():
    """build_box with a zero-width s0 direction: one node there, the v direction resolved as
    usual (a polynomial of degree 3 in v is reproduced to rounding)."""
    from wheelset_model.stepping.chebyshev import Group, build_box

    f = lambda s, v, c: np.array([1.0 + 0.3 * v - 0.02 * v**3 + s * c])  # noqa: E731
    box = build_box(f, [0.01, 10.0, 1.0], [0.01, 12.0, 1.0],
                    [Group("f", slice(0, 1), np.ones(1), 1e-12)])
    assert box.degree[0] == 1 and box.degree[2] == 1
    for v in (10.0, 10.7, 11.93, 12.0):
        assert box(0.01, v)[0] == pytest.approx(f(0.01, v, 1.0)[0], rel=1e-13)
    assert not box.contains(0.0100001, 11.0) and box.contains(0.01, 11.0)
    assert not box.contains(0.01, 11.0, 0.999)
