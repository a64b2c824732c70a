"""Input/output state-space model, exact ZOH stepping, viscoelastic realisation, FMU interface."""

import json

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.signal import cont2discrete

from wheelset_model import WheelsetError
from wheelset_model.fmu import interface as spec
from wheelset_model.fmu.runtime import CoSimulation
from wheelset_model.rail.linear_model import INPUTS, OUTPUTS, LinearWheelsetModel, discretise
from wheelset_model.rail.poles import solve_poles
from wheelset_model.rail.statespace import second_order_system
from wheelset_model.rail.terms import OperatingPoint, rail_preset
from wheelset_model.rail.statespace import first_order
from wheelset_model.units import kmh_to_ms

V40 = kmh_to_ms(40)


@pytest.fixture(scope="module")
def paper_model(default_matrices):
    return LinearWheelsetModel(default_matrices, rail_preset("paper"), modes=20)


def test_discretise_matches_cont2discrete(paper_model):
    om = paper_model.at(0.014, V40)
    h = 1e-3
    Phi, Gam = discretise(om.A, om.B, h)
    Ad, Bd, *_ = cont2discrete((om.A, om.B, om.C, om.D), h, method="zoh")
    assert np.max(np.abs(Phi - Ad)) <= 1e-10 * np.max(np.abs(Ad))
    assert np.max(np.abs(Gam - Bd)) <= 1e-10 * np.max(np.abs(Bd))


def test_stepping_equals_expm_reference(paper_model):
    sim = CoSimulation(paper_model, 0.014, V40)
    sim.set_inputs(torque_excitation=250.0, vertical_force_left=1e3)
    for _ in range(50):
        sim.step(2e-3)
    om = paper_model.at(0.014, V40)
    u = np.array([250.0, 1e3, 0.0])
    # independent reference: x(t) = ∫0^t e^{A s} ds B u via a larger augmented exponential
    n = om.A.shape[0]
    Z = np.zeros((n + 1, n + 1))
    Z[:n, :n] = om.A
    Z[:n, n] = om.B @ u
    x_ref = sla.expm(Z * 0.1)[:n, n]
    assert np.max(np.abs(sim.state.x - x_ref)) <= 1e-10 * np.max(np.abs(x_ref))


def test_poles_match_direct_full_solution(default_matrices, paper_model):
    for s0 in (0.009, 0.014):
        om = paper_model.at(s0, V40)
        direct = solve_poles(default_matrices, rail_preset("paper"), OperatingPoint(s0, V40))
        assert om.stable is direct.stable
        for p in direct.poles[:10]:
            lam = p.value
            if abs(lam) > 1e-3:
                assert np.min(np.abs(om.poles - lam)) / abs(lam) < 1e-6


@pytest.mark.parametrize("preset, tol", [("paper", 5e-8), ("full", 5e-6)])
def test_fmu_reduction_16_modes_matches_full_model(default_matrices, preset, tol):
    """The FMU's basis (16 modes + static shapes) against the full model, every pole below
    400 Hz in both directions, both slips.  Measured 4.3e-9 (paper) and 4.7e-7 (full);
    asserted at about 10x."""
    from wheelset_model.fmu.interface import defaults

    modes = defaults()["modes"]
    assert modes == 16
    lin = LinearWheelsetModel(default_matrices, rail_preset(preset), modes=modes)
    band = lambda z: z[(np.abs(z) < 2 * np.pi * 400) & (np.abs(z) > 1e-3)]  # noqa: E731
    for s0 in (0.009, 0.014):
        red = lin.at(s0, V40).poles
        full = solve_poles(default_matrices, rail_preset(preset),
                           OperatingPoint(s0, V40)).eigenvalues
        assert len(band(red)) == len(band(full)) >= 17
        for a, b in ((band(full), red), (band(red), full)):
            err = max(np.min(np.abs(b - z)) / abs(z) for z in a)
            assert err < tol, (preset, s0, err)


def test_viscoelastic_realisation_has_frozen_eigenvalues(default_matrices, paper_model):
    A_visc = 0.35
    om = paper_model.at(0.014, V40, A_visc)
    assert om.gamma_star == pytest.approx(2.573, rel=1e-3)
    e = paper_model.modulus_factor(A_visc)
    M, B, K, _ = second_order_system(default_matrices, rail_preset("paper"),
                                     OperatingPoint(0.014, V40), np.conj(e), np.conj(e))
    lam = sla.eigvals(first_order(M, B, K))
    phys = lam[(lam.imag > 0) & (lam.imag > np.abs(lam.real)) & (lam.imag < 2 * np.pi * 400)]
    for z in phys:  # every oscillating frozen root below 400 Hz is a pole of the realisation
        assert np.min(np.abs(om.poles - z)) / abs(z) < 1e-6
    assert np.isrealobj(om.A)
    # the hysteretic part adds damping: the torsion root moves left but stays unstable
    el = paper_model.at(0.014, V40)
    tors = lambda P: P[np.argmin(np.abs(P - 2 * np.pi * (0.28 + 80.07j)))]
    assert tors(om.poles).real < tors(el.poles).real
    assert om.max_real > 0


def test_outputs_and_steady_values(paper_model):
    sim = CoSimulation(paper_model, 0.009, V40)
    out = sim.outputs().complete()
    assert set(out) == set(OUTPUTS) | {"max_pole_real", "stable"}
    assert out["stable"] is True and out["max_pole_real"] < 1e-6  # λ = 0: marginal
    assert out["slip_left"] == 0.009 and out["wheel_twist"] == 0.0
    from wheelset_model.rail.adhesion import adhesion_coefficient

    mu0 = adhesion_coefficient(0.009, V40, rail_preset("paper").adhesion)
    assert out["adhesion_force_left"] == pytest.approx(mu0 * 1e5)
    # a static torque twists the axle: the twist has the sign of the torque
    sim.set_inputs(torque_excitation=1000.0)
    for _ in range(400):
        sim.step(1e-3)
    assert sim.outputs()["wheel_twist"] > 0


def test_state_roundtrip_is_exact(paper_model):
    sim = CoSimulation(paper_model, 0.012, V40)
    sim.set_inputs(torque_excitation=100.0)
    for _ in range(10):
        sim.step(1e-3)
    st = json.loads(json.dumps(spec.pack_state(spec.defaults(), sim)))
    ref = sim.get_state()
    for _ in range(7):
        sim.step(1e-3)
    after = sim.state.x.copy()
    spec.unpack_state(sim, st["runtime"])
    np.testing.assert_array_equal(sim.state.x, ref.x)
    for _ in range(7):
        sim.step(1e-3)
    np.testing.assert_array_equal(sim.state.x, after)


def test_bad_inputs_named(paper_model):
    sim = CoSimulation(paper_model, 0.009, V40)
    with pytest.raises(WheelsetError, match="step size = 0"):
        sim.step(0.0)
    sim.set_inputs(s0=1.0)
    with pytest.raises(WheelsetError, match=r"s0 = 1.0: must be a finite number with \|s0\| < 1"):
        sim.step(1e-3)
    with pytest.raises(WheelsetError, match="torque_excitation = nan"):
        sim.set_inputs(torque_excitation=float("nan"))
    assert spec.check_value("v", 0.0).startswith("v = 0.0: must be >= 0.277778 m/s")
    assert spec.check_value("A", -0.1).startswith("A = -0.1: must be >= 0")
    assert "A = 100.0" in spec.check_value("A", 100.0, spec.defaults())  # Re(E*/E) = -0.24
    assert spec.check_value("preset", "x").startswith("preset = 'x'")


def test_python_control_export(default_matrices, paper_model):
    """The exported ``control.StateSpace`` against an independent reference: the frequency
    response of the full, unreduced second-order system (eq 31) solved directly,
    (−ω²M + iωB + K) q = F.  Measured max relative error 6.7e-8 (torque → wheel twist, 5–70 Hz;
    the 20-mode reduction is the only difference), asserted at 7e-7."""
    import control

    sys = paper_model.to_statespace(0.009, V40)
    assert list(sys.input_labels) == list(INPUTS) and list(sys.output_labels) == list(OUTPUTS)
    M, B, K, terms = second_order_system(default_matrices, rail_preset("paper"),
                                         OperatingPoint(0.009, V40))
    mesh = default_matrices.mesh
    node = int(np.argmin(np.abs(mesh.x - paper_model.torque_position)))
    left, right = mesh.disc_nodes[0], mesh.disc_nodes[-1]
    r = default_matrices.model.discs[0].wheel_radius
    w = 2 * np.pi * np.array([5.0, 30.0, 70.0])
    H = control.frequency_response(sys, w).frdata
    F = np.zeros(M.shape[0])
    F[6 * node + 3] = 1.0
    for k, wk in enumerate(w):
        q = np.linalg.solve(-wk**2 * M + 1j * wk * B + K, F)
        twist = q[6 * left + 3] - q[6 * right + 3]
        creep = 1j * wk * r * q[6 * left + 3]  # paper preset: creep velocity r·φ̇ (eq 24)
        ref = {"wheel_twist": twist, "slip_left": creep / V40,
               "adhesion_force_left": terms.b11 * creep}
        for name, z in ref.items():
            got = H[OUTPUTS.index(name), INPUTS.index("torque_excitation"), k]
            assert abs(got - z) / abs(z) < 7e-7, (name, wk)


@pytest.mark.parametrize("preset", ["paper", "full"])
def test_adhesion_scale_equals_a_model_built_on_the_scaled_law(default_matrices, preset):
    """adhesion_scale k: μ(s, v) times k.  Against a model built from scratch on the law with
    a and c of eq 21 times k: the same matrices at an operating point, and a run of the
    runtime with the scale switched on equals the independent model's run."""
    from dataclasses import replace

    from wheelset_model.rail.adhesion import AdhesionLaw, adhesion_coefficient

    params = rail_preset(preset)
    base = LinearWheelsetModel(default_matrices, params, modes=12)
    law = params.adhesion
    wet_law = AdhesionLaw(a=law.a * 0.4, b=law.b, c=law.c * 0.4, rho=law.rho)
    wet = LinearWheelsetModel(default_matrices, replace(params, adhesion=wet_law), modes=12)
    got, ref = base.with_adhesion_scale(0.4).at(0.012, V40), wet.at(0.012, V40)
    for a, b in ((got.A, ref.A), (got.C, ref.C), (got.y0, ref.y0), (got.B, ref.B)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.abs(b).max())
    assert got.y0[3] == pytest.approx(0.4 * params.normal_load
                                      * adhesion_coefficient(0.012, V40, law), rel=1e-13)
    assert base.with_adhesion_scale(1.0) is base
    assert not np.allclose(base.at(0.012, V40).A, got.A)  # the scale acts
    sim, ref_sim = CoSimulation(base, 0.012, V40, discretisation="exact"), CoSimulation(
        wet, 0.012, V40, discretisation="exact")
    sim.set_inputs(adhesion_scale=0.4, torque_excitation=500.0)
    ref_sim.set_inputs(torque_excitation=500.0)
    for _ in range(50):
        sim.step(1e-3)
        ref_sim.step(1e-3)
    np.testing.assert_allclose(sim.state.x, ref_sim.state.x, rtol=1e-10,
                               atol=1e-10 * np.abs(ref_sim.state.x).max())
    assert sim.get_state().scale == 0.4
    with pytest.raises(WheelsetError, match=r"adhesion_scale = 0: must be a number in \(0, 1.5\]"):
        sim.set_inputs(adhesion_scale=0)
    with pytest.raises(WheelsetError, match="adhesion_scale = 1.7"):
        base.with_adhesion_scale(1.7)
