"""The ballasted track under each wheel: closed forms, the reduction to eq 28's m_R, b_R,
k_R against the rail-on-supports model it comes from, and the wiring (model file, CLI, FMU).

Measured (default model and track, s0 = 0.009, 40 km/h, lateral creep off so that the
vertical bending stays oscillating, N = N0): first vertical bending on the track −7.72 ± 59.40i Hz;
the same wheelset on the exact beam-on-supports track (nonlinear eigenproblem, Newton):
−11.68 ± 57.76i Hz — frequency 2.8 % apart, decay rate 34 % (a second-order expansion in λ
of a track whose sleeper-on-ballast resonance, 54.6 Hz, lies at the mode).  Track alone,
receptance peak: 51.87 Hz for the reduced track, 48.56 Hz for the source's parameters with
their hysteretic loss factors (+6.8 %).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

from wheelset_model.cli.main import main
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.poles import solve_poles
from wheelset_model.rail.terms import OperatingPoint, contact_constants, contact_terms, rail_preset
from wheelset_model.rail.statespace import AffineModel
from wheelset_model.rail.track import (TrackParameters, equivalent_track, track_point_stiffness,
                                  wheel_track_stiffness)
from wheelset_model.units import kmh_to_ms

V40 = kmh_to_ms(40.0)
TRACK = TrackParameters()


def test_static_track_stiffness_is_hetenyis():
    t = TRACK
    ks = t.pad_stiffness * t.ballast_stiffness / (t.pad_stiffness + t.ballast_stiffness)
    s = ks / t.sleeper_spacing
    beta = (s / (4 * t.rail_bending_stiffness)) ** 0.25
    K0 = 2 * s / beta  # point load on a Winkler beam: w0 = P·β/(2s)
    assert track_point_stiffness(t).real == pytest.approx(K0, rel=1e-12)
    assert K0 == pytest.approx(6.3347e7, rel=1e-4)  # 63 kN/mm: a soft ballasted track


def test_second_order_expansion_converges_cubically():
    kH = 1.46e9
    eq = equivalent_track(TRACK, kH)
    err, err_w = [], []
    for f in (2.0, 1.0, 0.5):
        lam = 2j * math.pi * f
        exact = track_point_stiffness(TRACK, lam)
        err.append(abs(exact - (eq.track_stiffness + eq.track_damping * lam
                                + eq.track_mass * lam**2)))
        exact = wheel_track_stiffness(TRACK, kH, lam)
        err_w.append(abs(exact - (eq.stiffness + eq.damping * lam + eq.mass * lam**2)))
    # the λ³ term dominates: halving the frequency divides the error by 8
    for e in (err, err_w):
        assert e[0] / e[1] == pytest.approx(8, rel=0.02)
        assert e[1] / e[2] == pytest.approx(8, rel=0.02)


def test_in_series_with_hertz_and_first_order_closed_form():
    t, kH = TRACK, 1.46e9
    eq = equivalent_track(t, kH)
    kp, kb, d = t.pad_stiffness, t.ballast_stiffness, t.sleeper_spacing
    s0 = kp * kb / (kp + kb) / d
    s1 = (t.pad_damping * kb**2 + t.ballast_damping * kp**2) / (kp + kb) ** 2 / d
    assert eq.track_damping == pytest.approx(0.75 * eq.track_stiffness * s1 / s0, rel=1e-10)
    assert eq.stiffness == pytest.approx(1 / (1 / kH + 1 / eq.track_stiffness), rel=1e-12)
    share = kH / (kH + eq.track_stiffness)
    assert eq.damping == pytest.approx(share**2 * eq.track_damping, rel=1e-10)
    # undamped track: the λ² coefficient is the inertia ¾·K0·s2/s0 (rail + sleeper share)
    und = replace(t, pad_loss_factor=0.0, ballast_loss_factor=0.0)
    e0 = equivalent_track(und, kH)
    s2 = t.sleeper_mass * (kp / (kp + kb)) ** 2 / d + t.rail_mass_per_length
    assert e0.track_mass == pytest.approx(0.75 * e0.track_stiffness * s2 / s0, rel=1e-10)
    assert e0.mass == pytest.approx(share**2 * e0.track_mass, rel=1e-10)


def _receptance_peak(stiffness, f):
    return f[int(np.argmax([abs(1 / stiffness(2j * math.pi * x)) for x in f]))]


def test_track_resonance_against_the_source_parameters():
    """Receptance peak of the track alone: the reduced track vs the source's parameter set
    as a rail on smeared supports with its hysteretic loss factors (k(1 + iη))."""
    t = TRACK
    f = np.linspace(20.0, 100.0, 8001)

    def source(lam):
        om2 = -(lam**2)
        kp = t.pad_stiffness * (1 + 1j * t.pad_loss_factor)
        bed = t.ballast_stiffness * (1 + 1j * t.ballast_loss_factor) - t.sleeper_mass * om2
        S = kp * bed / (kp + bed) / t.sleeper_spacing - t.rail_mass_per_length * om2
        return 8 * t.rail_bending_stiffness * (S / (4 * t.rail_bending_stiffness)) ** 0.75

    eq = equivalent_track(t, 1.46e9)
    ours = _receptance_peak(lambda s: eq.track_stiffness + eq.track_damping * s
                            + eq.track_mass * s**2, f)
    theirs = _receptance_peak(source, f)
    assert theirs == pytest.approx(48.56, abs=0.02) and ours == pytest.approx(51.87, abs=0.02)
    assert abs(ours / theirs - 1) < 0.07  # measured 6.8 %: the reduction, not round-off


def _mac(a, b):
    return abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real)


def _exact_track_pole(S, params, op, start):
    """The wheelset-on-track pole nearest ``start`` (a Pole) of the nonlinear eigenproblem
    T(λ) = λ²M + λB + K + K_w(λ) at the wheels, K_w the closed form (Newton along the branch)."""
    terms = contact_terms(S, params, op)
    zero = (0.0,) * len(S.model.discs)
    M, B, K = AffineModel.from_matrices(S, params.longitudinal).system(
        replace(terms, kR=zero, bR=zero, mR=zero), params)
    kH = [h.stiffness for h in contact_constants(S, params).hertz]
    dofs = [6 * n + 1 for n in S.mesh.disc_nodes]

    def branch(lam, shape):  # eigenvalue of T(λ) on the tracked mode
        T = lam**2 * M + lam * B + K + 0j
        for d, k in zip(dofs, kH):
            T[d, d] += wheel_track_stiffness(TRACK, k, lam)
        w, V = sla.eig(T)
        k = int(np.argmax([_mac(shape, V[:, j]) for j in range(len(w))]))
        return w[k], V[:, k]

    lam, shape = start.value, start.shape.ravel()
    for _ in range(20):  # Newton on det T(λ) = 0 along the branch
        mu, shape = branch(lam, shape)
        h = 1e-6 * abs(lam)
        step = mu * h / (branch(lam + h, shape)[0] - mu)
        lam -= step
        if abs(step) < 1e-10 * abs(lam):
            break
    return lam / (2 * math.pi)


def test_wheelset_on_track_against_the_exact_track(default_matrices):
    """The first vertical bending on the track states against the exact track (nonlinear
    eigenproblem): within 0.5 % in frequency and 5 % in decay; the old second-order point
    form (k_R, b_R, m_R given: what this test keeps it for) was 2.8 % and 34 % off."""
    S = default_matrices
    # the track alone: no lateral creep (which overdamps the mode) and N = N0 (the exact
    # reference has no μ0·ΔN coupling either)
    params = rail_preset("full", lateral=False, normal_load_coupling=False)
    op = OperatingPoint(0.009, V40)

    def first_vertical(p):
        return [q for q in solve_poles(S, p, op).poles
                if q.kind == "bending" and q.plane == "vertical" and q.imag_hz > 1][0]

    p = first_vertical(params)
    exact = _exact_track_pole(S, params, op, p)
    assert exact.imag == pytest.approx(57.76, abs=0.01) and exact.real == pytest.approx(-11.68, abs=0.01)
    assert abs(p.imag_hz / exact.imag - 1) < 0.005
    assert abs(p.real_hz / exact.real - 1) < 0.05
    eq = equivalent_track(TRACK, contact_constants(S, params).hertz[0].stiffness)
    old = first_vertical(params.replace(rail_stiffness=eq.stiffness, rail_damping=eq.damping,
                                        rail_mass=eq.mass))
    assert old.imag_hz == pytest.approx(59.40, abs=0.01)
    assert abs(old.imag_hz / exact.imag - 1) > 0.025 and abs(old.real_hz / exact.real - 1) > 0.3


def test_track_softens_the_wheel_support(default_matrices):
    """Rigid track (Hertz spring alone): lowest vertical oscillating pole 261 Hz; on the
    ballasted track (states) 213.8 Hz, the exact track's pole; statically the wheel sees
    61 MN/m instead of 1.46 GN/m.  (The old second-order point form put this pole at
    143.6 Hz: its −m_R ω² had turned the track into a mass at these frequencies.)"""
    S = default_matrices
    op = OperatingPoint(0.009, V40)

    def lowest_vertical(params):
        return min((q for q in solve_poles(S, params, op).poles if q.plane == "vertical"
                    and q.kind != "track" and q.imag_hz > abs(q.real_hz)),
                   key=lambda q: q.imag_hz)

    # the previous full model: rigid track and N = N0
    rigid = lowest_vertical(rail_preset("full", rigid_track=True, normal_load_coupling=False))
    params = rail_preset("full", normal_load_coupling=False)
    ballasted = lowest_vertical(params)
    assert rigid.imag_hz == pytest.approx(261.18, abs=0.01)
    assert ballasted.imag_hz == pytest.approx(213.79, abs=0.01)
    exact = _exact_track_pole(S, params, op, ballasted)
    assert abs(ballasted.imag_hz / exact.imag - 1) < 0.005
    assert abs(ballasted.real_hz / exact.real - 1) < 0.05
    assert lowest_vertical(rail_preset("full")).imag_hz == pytest.approx(213.86, abs=0.01)
    c = contact_constants(S, rail_preset("full"))
    assert c.rail_stiffness[0] == pytest.approx(c.hertz[0].stiffness)  # k_R: Hertz alone
    assert c.tracks[0].wheel_stiffness([0.0])[0].real == pytest.approx(6.07e7, rel=1e-3)


def test_paper_preset_ignores_the_track(default_matrices):
    op = OperatingPoint(0.014, V40)
    a = solve_poles(default_matrices, rail_preset("paper"), op).eigenvalues
    b = solve_poles(default_matrices, rail_preset("paper", track=replace(TRACK, pad_stiffness=1e7)),
                    op).eigenvalues
    assert np.array_equal(np.sort_complex(a), np.sort_complex(b))


def test_track_validation_lists_every_problem():
    with pytest.raises(WheelsetError) as e:
        replace(TRACK, pad_stiffness=-1.0, sleeper_spacing=0.0, ballast_loss_factor=float("nan")).check()
    msg = str(e.value)
    for name in ("track.pad_stiffness = -1.0", "track.sleeper_spacing = 0.0",
                 "track.ballast_loss_factor = nan"):
        assert name in msg


def test_model_file_track_table(tmp_path, capsys):
    from wheelset_model.axle.modelfile import default_model, dump_model, load_model

    path = tmp_path / "soft.toml"
    path.write_text(dump_model(replace(default_model(), track=replace(TRACK, ballast_stiffness=1e7))))
    assert load_model(path).track.ballast_stiffness == 1e7
    base = ["poles", "--s0", "0.009", "--speed-kmh", "40", "--json", "--count", "30"]
    assert main(base + ["--model", str(path)]) == 0
    soft = json.loads(capsys.readouterr().out)
    # the same track from the CLI flag gives the same poles
    assert main(base + ["--track-ballast-stiffness", "1e7"]) == 0
    assert json.loads(capsys.readouterr().out)["poles"] == soft["poles"]
    assert main(base) == 0
    assert json.loads(capsys.readouterr().out)["poles"] != soft["poles"]
    bad = path.read_text().replace("pad_stiffness = 225000000.0", "pad_stiffness = -2.0")
    bad = bad.replace("sleeper_mass = 170.0", "sleeper_mass = 'heavy'")
    path.write_text(bad)
    assert main(base + ["--model", str(path)]) == 2
    err = capsys.readouterr().err
    assert "track.pad_stiffness = -2.0" in err and "track.sleeper_mass = 'heavy'" in err


def test_fmu_track_parameters():
    from wheelset_model.fmu import interface as fi
    from wheelset_model.analysis.identification import direct_poles

    names = [v.name for v in fi.VARIABLES if v.name.startswith("track_")]
    assert len(names) == 8 and all(fi.BY_NAME[n].start == 0.0 for n in names)
    assert "track_pad_stiffness = -1.0: must be >= 0" in fi.check_value("track_pad_stiffness", -1.0)
    from wheelset_model.axle.modelfile import default_model

    model = fi.with_track(default_model(), {**fi.defaults(), "track_ballast_stiffness": 1e7})
    assert model.track == replace(TRACK, ballast_stiffness=1e7)
    assert fi.with_track(default_model(), fi.defaults()).track is None
    # the FMU's own model with a softer ballast has the poles of the direct solution with it
    values = {**fi.defaults(), "track_ballast_stiffness": 1e7}
    sim = fi.build_simulation(values)
    ours = sim.operating_model().poles
    direct = direct_poles(values)
    low = direct[(np.abs(direct) > 1e-3) & (np.abs(direct) < 2 * np.pi * 200)]
    # (16-mode reduction: measured 4.4e-8 on the 13 poles below 200 Hz)
    assert max(np.min(np.abs(ours - z)) / abs(z) for z in low) < 5e-7
    base = direct_poles(fi.defaults())
    assert max(np.min(np.abs(base - z)) / abs(z) for z in low) > 0.05  # measured 0.107
