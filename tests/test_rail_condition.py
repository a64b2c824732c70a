"""The rail condition adhesion_scale on the Python paths: with the elastic shaft the split of
the nonlinear contact holds no term of μ (its maps are the same on every rail), the integrator takes the scale into
its law at every step, and the boxes of ``fast`` interpolate over it as over s0 and v, against
the exact discretisation with the scale moving at every step."""

import numpy as np
import pytest

from wheelset_model.fmu.runtime import CoSimulation
from wheelset_model.rail.linear_model import LinearWheelsetModel
from wheelset_model.rail.nonlinear import NonlinearWheelsetModel
from wheelset_model.rail.terms import rail_preset
from wheelset_model.units import kmh_to_ms

from test_discretisation import _assert_agree  # noqa: E402

V40 = kmh_to_ms(40)


@pytest.fixture(scope="module")
def models(default_matrices):
    return {p: LinearWheelsetModel(default_matrices, rail_preset(p), modes=16)
            for p in ("paper", "full")}


@pytest.mark.parametrize("preset", ["paper", "full"])
def test_the_split_holds_no_term_of_mu(models, preset):
    """On a wet (0.4) and a sanded (1.5) rail the nonlinear model's linear part (A0, B, B_c,
    C_c, C_n) is that of the dry rail; μ0, b11 and the law's a and c are the scale times
    theirs.  Were a term of μ left in A0, the integrator's scale-free substep maps would be
    wrong on a wet rail."""
    dry = NonlinearWheelsetModel(models[preset])
    for scale in (0.4, 1.5):
        wet = dry.with_adhesion_scale(scale)
        for s0, v in ((0.009, V40), (0.0125, 2.0 * V40), (-0.004, V40)):
            a, b = dry.at(s0, v), wet.at(s0, v)
            for name in ("A0", "B", "Bc", "Cc", "Cn"):
                x, y = getattr(a, name), getattr(b, name)
                if x is None:
                    assert y is None
                    continue
                assert np.abs(x - y).max() <= 1e-12 * np.abs(x).max(), (name, scale)
            assert b.mu0 == pytest.approx(scale * a.mu0, rel=1e-13)
            assert b.b11 == pytest.approx(scale * a.b11, rel=1e-13)
            assert (b.law.a, b.law.c) == pytest.approx((scale * a.law.a, scale * a.law.c))
    assert dry.with_adhesion_scale(1.0) is dry


@pytest.mark.parametrize("A", [0.0, 0.05])
@pytest.mark.parametrize("method", ["exact", "fast"])
def test_a_wet_rail_equals_a_model_built_on_the_wet_law(models, method, A):
    """Nonlinear contact, elastic and viscoelastic shaft: a run with adhesion_scale 0.4 set
    before the first step (its outputs read then, as an FMU master does) equals a run of a
    model built from scratch on the law with a and c times 0.4 (every output within 1e-9 of
    its peak).  Were the maps shared between rails with A > 0, the viscoelastic run would be
    off by about 5e-3 of a peak."""
    from dataclasses import replace

    from wheelset_model.rail.adhesion import AdhesionLaw, adhesion_coefficient

    base = models["full"]
    law = base.params.adhesion
    wet_law = AdhesionLaw(a=law.a * 0.4, b=law.b, c=law.c * 0.4, rho=law.rho)
    wet = LinearWheelsetModel(base.matrices, replace(base.params, adhesion=wet_law), modes=16)
    runs = []
    for model, scale in ((base, 0.4), (wet, 1.0)):
        sim = CoSimulation(model, 0.009, V40, A, contact_model="nonlinear",
                           discretisation=method)
        sim.set_inputs(adhesion_scale=scale, vertical_force_left=2000.0)
        rows = [sim.outputs().complete()]
        for k in range(60):
            sim.set_inputs(v=V40 + 1e-3 * k, torque_excitation=300.0 * np.sin(0.05 * k))
            sim.step(1e-3)
            rows.append(sim.outputs().complete())
        runs.append(np.array([[float(r[n]) for n in sorted(r)] for r in rows]))
    got, ref = runs
    peaks = np.maximum(np.abs(ref).max(axis=0), 1e-300)
    assert (np.abs(got - ref).max(axis=0) <= 1e-9 * peaks + 1e-12).all(), (
        np.abs(got - ref).max(axis=0) / peaks)
    # before any step (x = 0): the wet law's force at s0, 0.4 times the dry one
    force = sorted(rows[0]).index("adhesion_force_left")
    dry = base.params.normal_load * adhesion_coefficient(0.009, V40, law)
    assert got[0, force] == pytest.approx(0.4 * dry, rel=1e-12)


def _run(model, method, steps, scale, contact_model="nonlinear", drift=(5e-7, 1e-3), h=1e-3,
         s_start=0.009):
    """s0 from ``s_start`` and v moving by ``drift`` a step (the default: v at 1 m/s²), a torque
    sinusoid and ``scale(k)`` as adhesion_scale at step k: the outputs at every step and the
    simulation."""
    sim = CoSimulation(model, s_start, V40, contact_model=contact_model, discretisation=method)
    rows = []
    for k in range(steps):
        sim.set_inputs(s0=s_start + drift[0] * k, v=V40 + drift[1] * k, adhesion_scale=scale(k),
                       torque_excitation=200.0 * np.sin(40.0 * k * h),
                       vertical_force_left=100.0)
        sim.step(h)
        out = sim.outputs().complete()
        rows.append([float(out[n]) for n in sorted(out)])
    return sorted(out), np.array(rows), sim


def _falling(k):  # 1 -> 0.5 over 300 steps: a new value at every step
    return 1.0 - 0.5 * min(k, 300) / 300


def _creeping(k):  # 1e-5 a step
    return 1.0 - 1e-5 * k


#: s0 and v moving slowly enough (v at 0.1 m/s²) for boxes over the scale to pay
SLOW = (1e-7, 1e-4)


@pytest.mark.parametrize("preset", ["paper", "full"])
def test_nonlinear_fast_takes_the_scale_at_every_step(models, preset):
    """Nonlinear contact, ``fast``, the scale falling at every step: every output within
    1e-6 of its peak of the exact discretisation, ``stable`` identical; the substep maps'
    boxes are those of the same run on a dry rail (the scale enters the law alone) and the
    outputs' discretiser builds no box over a scale that moves this fast (each box would
    serve fewer steps than twice its nodes): it discretises those points exactly."""
    model = models[preset]
    names, exact, _ = _run(model, "exact", 320, _falling)
    _, fast, sim = _run(model, "fast", 320, _falling)
    _assert_agree(names, exact, fast)
    _, _, dry = _run(model, "fast", 320, lambda k: 1.0)
    maps = [sum(f.boxes_built for f in s._nonlinear._families.values()) for s in (sim, dry)]
    assert maps[0] == maps[1] > 0
    boxes = [lb.box for bx in sim.discretiser._boxes.values() for lb in bx]
    assert boxes and all(b.degree[2] == 1 for b in boxes)
    assert sim.discretiser.exact_points >= 300  # one per value of the ramp


@pytest.mark.parametrize("contact_model, s_start", [("linear", 0.009), ("nonlinear", 0.009),
                                                     ("linear", 0.012)])
def test_boxes_interpolate_over_a_slowly_moving_scale(models, contact_model, s_start):
    """The boxes' Python path (linear contact without the C core, and the outputs of the
    nonlinear contact), the scale creeping at every step and s0, v drifting slowly: boxes
    with width in the scale are built (few: no set-up per value) and every output agrees with
    the exact discretisation (within 1e-6 of its peak, ``stable`` identical); from s0 = 0.012,
    past the adhesion peak (linear contact: the nonlinear slip runs away there), the slip pole
    is unstable and moves with the scale (8.6 1/s times it), so ``max_pole_real`` holds the interpolation over the scale to account.  With v at
    1 m/s² instead each box would be left after about 100 steps: none is built over the
    scale, the points are exact."""
    model = models["paper"]
    names, exact, _ = _run(model, "exact", 400, _creeping, contact_model, SLOW, s_start=s_start)
    _, fast, sim = _run(model, "fast", 400, _creeping, contact_model, SLOW, s_start=s_start)
    if s_start > 0.01:
        assert exact[:, names.index("max_pole_real")].min() > 8.0
    assert sim.native() is None  # the boxes step it, not the C core
    _assert_agree(names, exact, fast)
    d = sim.discretiser
    boxes = [lb.box for bx in d._boxes.values() for lb in bx]
    over_scale = [b for b in boxes if b.degree[2] > 1]
    # each serves at least as many steps of the ramp as it has nodes (the rule that built it)
    assert over_scale and all(b.hi[2] - b.lo[2] >= 1e-5 * b.size for b in over_scale)
    assert d.exact_points + d.boxes_built <= 10  # against 400 values of the scale
    _, _, quick = _run(model, "fast", 150, _creeping, contact_model)
    d = quick.discretiser
    assert not [lb for bx in d._boxes.values() for lb in bx if lb.box.degree[2] > 1]
    assert d.exact_points >= 140
