"""Anti-slip control design: the grid of state-space models, the loop's assembly, margins and
mode checks against independent computations, and the design's properties on a grid."""

import json
from dataclasses import replace

import numpy as np
import pytest

control = pytest.importorskip("control")

from wheelset_model.analysis.antislip import LoopPoint, Requirements  # noqa: E402
from wheelset_model.analysis.antislip_design import (design_antislip, fmu_linear_model,  # noqa: E402
                                                     grid_points, speed_bands)
from wheelset_model.analysis.drive_loop import (AntiSlipController, DriveParameters,  # noqa: E402
                                                closed_loop_statespace)
from wheelset_model.analysis.loop_check import (energy_operators, exact_margins,  # noqa: E402
                                                loop_response, margins, sampled_margins)
from wheelset_model.errors import WheelsetError  # noqa: E402
from wheelset_model.units import kmh_to_ms  # noqa: E402

#: a controller of the designed structure (rounded values of the default-grid design's
#: lowest speed band)
CTRL = AntiSlipController(speed_gain=2.681e4, speed_filter=1.083e-2, inertia_gain=116.2,
                          torsion_filter=3.69e-3, notch_frequency=427.5,
                          notch_zero_damping=0.0358, notch_pole_damping=0.159,
                          lead_zero=2.66e-3, lead_pole=7.84e-4, high_notch_frequency=1057.9,
                          high_notch_zero_damping=0.243, high_notch_pole_damping=0.672)


@pytest.fixture(scope="module")
def full():
    return fmu_linear_model(preset="full")


@pytest.fixture(scope="module")
def point(full):
    v = kmh_to_ms(40)
    return LoopPoint(full.to_statespace(0.014, v), 0.014, v, full, energy_operators(full))


def test_statespace_grid_is_to_statespace_at_every_point(full):
    slips, speeds = [0.005, 0.014], kmh_to_ms(np.array([20.0, 80.0, 160.0]))
    grid = full.statespace_grid(slips, speeds)
    assert grid.shape == (2, 3)
    for i, s0 in enumerate(slips):
        for j, v in enumerate(speeds):
            ref = full.to_statespace(s0, v)
            ss = grid[i, j]
            assert np.array_equal(ss.A, ref.A) and np.array_equal(ss.C, ref.C)
            assert ss.input_labels == ref.input_labels and ss.output_labels == ref.output_labels
    assert len({grid[i, j].name for i in range(2) for j in range(3)}) == 6
    assert len(list(grid.points())) == 6


def test_statespace_grid_names_every_bad_value(full):
    with pytest.raises(WheelsetError) as e:
        full.statespace_grid([0.01, 1.5], [0.1, 10.0])
    text = str(e.value)
    assert "s0 = 1.5" in text and "v = 0.1" in text


def test_controller_realisation_matches_its_transfer_functions():
    v, r = kmh_to_ms(100), 0.5
    w = np.logspace(0, 4, 60)
    closed_form = CTRL.frequency_response(w, v, r)
    ss = CTRL.statespace(v, r)
    for k in range(2):
        resp = control.frequency_response(ss[0, k], w)
        z = np.asarray(resp.magnitude) * np.exp(1j * np.asarray(resp.phase))
        np.testing.assert_allclose(z.ravel(), closed_form[:, k], rtol=1e-9)


def test_equal_lead_times_are_no_lead():
    """τ_z = τ_p and ζ_hz = ζ_hp: lead and second notch are 1, the law is the notched
    acceleration feedback alone; its closed form (independent of the class) is
    K_Ω/(τ_Ω s + 1) + K_a s N(s)/(τ_a s + 1)."""
    c = replace(CTRL, lead_zero=1.7e-3, lead_pole=1.7e-3, high_notch_zero_damping=0.3,
                high_notch_pole_damping=0.3)
    v, r = kmh_to_ms(60), 0.5
    w = np.logspace(0, 4, 50)
    s = 1j * w
    wn, zz, zp = c.notch_frequency, c.notch_zero_damping, c.notch_pole_damping
    notch = (s**2 + 2 * zz * wn * s + wn**2) / (s**2 + 2 * zp * wn * s + wn**2)
    G = (c.speed_gain / (c.speed_filter * s + 1)
         + c.inertia_gain * s * notch / (c.torsion_filter * s + 1))
    F = -G / (r * (c.sensor_filter * s + 1))
    np.testing.assert_allclose(c.frequency_response(w, v, r), np.column_stack([F * v, F * s]),
                               rtol=1e-12)
    # and the lead of CTRL is a lead: phase added between its corners
    lead = (CTRL.lead_zero * s + 1) / (CTRL.lead_pole * s + 1)
    k = np.argmin(np.abs(w - 1 / np.sqrt(CTRL.lead_zero * CTRL.lead_pole)))
    ratio = CTRL.frequency_response(w, v, r)[:, 0] / replace(
        CTRL, lead_zero=1e-3, lead_pole=1e-3).frequency_response(w, v, r)[:, 0]
    assert np.angle(lead[k]) > 0.4  # rad, the lead at the corners' geometric mean
    assert abs(ratio[0] - 1) < 1e-3  # the speed branch dominates at low frequency


def test_controller_rejects_bad_lead():
    with pytest.raises(WheelsetError, match="lead_pole"):
        replace(CTRL, lead_pole=0.0).check()


def test_numpy_loop_equals_control_interconnect(full, point):
    p = point.plant
    cl = closed_loop_statespace(full.to_statespace(p.slip, p.speed), CTRL, DriveParameters(),
                                p.speed, p.radius)
    a = np.sort_complex(np.linalg.eigvals(p.closed_loop(CTRL)))
    b = np.sort_complex(cl.poles())
    np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-6)
    # the plant's modal frequency response against python-control's (T_e = disturbance)
    ol = closed_loop_statespace(full.to_statespace(p.slip, p.speed), None, DriveParameters(),
                                p.speed, p.radius)
    w = np.array([3.0, 60.0, 300.0, 500.0, 1500.0])
    resp = control.frequency_response(ol[0, 0], w)
    z = (np.asarray(resp.magnitude) * np.exp(1j * np.asarray(resp.phase))).ravel()
    np.testing.assert_allclose(p.frequency_response(w)[:, 0], z, rtol=1e-7)


def test_margins_agree_and_mark_the_critical_gain(point):
    L = loop_response(point.plant, CTRL, point.omega, point.response)
    gm, pm = margins(L, point.omega)  # python-control, on a spline through the samples
    gs, ps = sampled_margins(L, point.omega)
    ge, pe = exact_margins(lambda w: point.loop_response(CTRL, w), point.omega, L)
    assert 0 < gm < 40 and 0 < pm < 180
    assert gs == pytest.approx(gm, rel=0.01) and ps == pytest.approx(pm, rel=0.01)
    assert ge == pytest.approx(gm, rel=1e-5) and pe == pytest.approx(pm, rel=1e-5)
    assert point.check(CTRL).gain_margin_db == ge  # the check's margins are the exact ones

    def stable(f):
        lam = np.linalg.eigvals(point.plant.closed_loop(CTRL.scaled(f)))
        return lam.real.max() < 1e-6

    inside = [10 ** (s * 0.999 * ge / 20) for s in (1, -1)]
    beyond = [10 ** (s * 1.001 * ge / 20) for s in (1, -1)]
    assert all(stable(f) for f in inside)
    assert not all(stable(f) for f in beyond)  # the margin is where stability ends


def test_paper_preset_bending_modes_are_out_of_reach():
    paper = fmu_linear_model(preset="paper")
    v = kmh_to_ms(40)
    pt = LoopPoint(paper.to_statespace(0.014, v), 0.014, v, paper, energy_operators(paper))
    res = pt.check(CTRL)
    assert res.bending, "the paper preset has bending modes below 400 Hz"
    for name, zo, zc in res.bending:  # decoupled from torsion: unchanged to round-off
        assert zc == pytest.approx(zo, abs=1e-9), name


def test_open_loop_is_unstable_on_the_falling_branch(point):
    res = point.check(None)
    assert not res.stable and res.worst_damping < 0
    assert res.gain_margin_db == np.inf  # no loop


def test_design_meets_the_requirements_on_its_grid(full):
    slips = np.array([0.002, 0.012, 0.03])
    speeds = kmh_to_ms(np.array([10.0, 90.0, 200.0]))
    d = design_antislip(full, slips, speeds, design_points=9, bands=2)
    req = Requirements()
    assert d.meets_requirements, d.table()
    for p in d.points:
        assert p.stable and p.worst_damping >= req.min_damping
        assert p.bending_change >= -req.bending_tolerance
        if p.active:
            assert p.gain_margin_db >= 6 and p.phase_margin_deg >= 30
    # the rising branch is left to the adhesion: inactive there, active beyond the peak
    assert not d.activation.active(0.002, kmh_to_ms(10))
    assert d.activation.active(0.03, kmh_to_ms(200))
    assert d.controller_at(0.002, kmh_to_ms(10)) is None
    # scheduled by speed: 10 and 90 km/h in the low band, 200 km/h in the high one
    low, high = d.schedule.controllers
    assert d.controller_at(0.03, kmh_to_ms(90)) is low and d.controller_at(0.03, speeds[-1]) is high
    assert low != high
    js = json.loads(d.to_json())
    for key in ("controller", "worst_damping", "worst_point", "gain_margin_db",
                "phase_margin_deg"):
        assert key in js
    assert set(js["worst_point"]) == {"s0", "speed_kmh"}
    assert js["worst_damping"] == pytest.approx(min(p.worst_damping for p in d.points))


def test_speed_bands_split_the_grid_speeds_and_switch_halfway():
    v = kmh_to_ms(np.linspace(10.0, 200.0, 12))
    sched = speed_bands(v, 2)
    assert [len(b) for b in sched.bands] == [6, 6]
    assert sched.edges == pytest.approx([0.5 * (v[5] + v[6])])
    sched = replace(sched, controllers=("low", "high"))
    assert [sched.at(x) for x in (v[0], v[5], v[6], v[-1])] == ["low", "low", "high", "high"]
    assert len(speed_bands(v, 1).bands) == 1 and len(speed_bands(v[:3], 5).bands) == 3


def test_grid_points_reject_bad_drive(full):
    with pytest.raises(WheelsetError, match="motor_inertia"):
        grid_points(full, [0.01], [10.0], DriveParameters(motor_inertia=-1.0))


def test_frequency_responses_peak_at_the_marked_torsion_resonance(full, tmp_path):
    from wheelset_model.analysis.responses import frequency_responses
    from wheelset_model.plotting.control import plot_frequency_responses

    f = np.linspace(60.0, 100.0, 4001)
    resp = frequency_responses(full, [0.014], [kmh_to_ms(40)], f)
    tors = [r for r in resp.resonances[0] if r.kind == "torsion"]
    slip = [r for r in resp.resonances[0] if r.kind == "slip"]
    assert len(tors) == 1 and len(slip) == 1
    assert slip[0].pole.real > 0  # falling branch: the slip pole is unstable
    # lightly damped torsion: |twist/torque| peaks at the damped frequency Im λ/2π
    f_peak = f[np.argmax(resp.twist[0])]
    assert f_peak == pytest.approx(tors[0].frequency_hz, abs=0.05)
    # the same model's pole, independently: python-control's poles of the grid system
    lam = full.to_statespace(0.014, kmh_to_ms(40)).poles()
    assert np.min(np.abs(lam - tors[0].pole)) < 1e-9 * abs(tors[0].pole)
    plot_frequency_responses(resp, tmp_path / "fr.png")
    assert (tmp_path / "fr.png").stat().st_size > 1000
