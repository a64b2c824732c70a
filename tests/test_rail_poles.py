"""Wheelset on the rail: eq 28, Table 2 (paper preset), the full model, reduction, sweeps, CLI."""

import json

import numpy as np
import pytest

from wheelset_model import WheelsetError
from wheelset_model.cli.main import main
from wheelset_model.rail.poles import ReducedRailModel, solve_poles
from wheelset_model.published import TABLE2, TABLE2_STABLE
from wheelset_model.rail.terms import OperatingPoint, adhesion_node_matrix, rail_preset
from wheelset_model.rail.sweep import (campbell, critical_slip, root_locus_slip, stability_map,
                                  torsion_pole)
from wheelset_model.units import kmh_to_ms

V40 = kmh_to_ms(40)


@pytest.fixture(scope="module")
def paper_poles(default_matrices):
    return {s0: solve_poles(default_matrices, rail_preset("paper"), OperatingPoint(s0, V40))
            for s0 in (0.009, 0.014)}


@pytest.fixture(scope="module")
def full_poles(default_matrices):
    return {s0: solve_poles(default_matrices, rail_preset("full"), OperatingPoint(s0, V40))
            for s0 in (0.009, 0.014)}


def test_eq28_matrix_literal():
    b11, b22, b23, b33, bR, r = 2.0, 3.0, 5.0, 7.0, 11.0, 0.5
    B = adhesion_node_matrix(b11, b22, b23, b33, bR, r)
    expected = np.array([
        [b22, 0, 0, 0, b23, r * b22],
        [0, bR, 0, 0, 0, 0],
        [0, 0, b11, -r * b11, 0, 0],
        [0, 0, -r * b11, r * r * b11, 0, 0],
        [-b23, 0, 0, 0, b33, -r * b23],
        [r * b22, 0, 0, 0, r * b23, r * r * b22],
    ])
    np.testing.assert_array_equal(B, expected)
    T = adhesion_node_matrix(b11, 0, 0, 0, 0, r, longitudinal="torsion")
    assert T[3, 3] == r * r * b11 and np.count_nonzero(T) == 1


def test_rayleigh_bending_rows_follow_closed_form(paper_poles):
    """With B_s = b·K_s and a ≈ rigid support, an elastic mode at f has Re λ/2π = −π b f².
    Measured 9.3e-6 (the stiff, undamped bearings make B not quite proportional to K)."""
    p = paper_poles[0.009].poles
    bend = [x for x in p if x.kind == "bending"][:2]
    f = np.hypot(bend[0].real_hz, bend[0].imag_hz)
    assert bend[0].real_hz == pytest.approx(-np.pi * 2e-4 * f**2, rel=1e-4)


@pytest.mark.parametrize("s0", [0.009, 0.014])
def test_table2_paper_preset(paper_poles, s0):
    res = paper_poles[s0]
    ours = [p for p in res.poles if p.kind != "rigid"][:7]
    paper = [row for row in TABLE2[s0] if row[0] != "rigid"]
    for p, (kind, re, im) in zip(ours, paper):
        assert p.kind == kind
        # a calibration check (N0, ρ_ad and b were fitted to this table): the verification
        # table's tolerances, then what the fit achieves (Im ≤ 1.8e-4, Re ≤ 0.068 Hz)
        assert p.imag_hz == pytest.approx(im, rel=1e-2)
        assert abs(p.real_hz - re) < 0.5
        assert p.imag_hz == pytest.approx(im, rel=1e-3)
        assert abs(p.real_hz - re) < 0.1
    # the paper's central claim: the torsion mode itself turns unstable
    tors = [p for p in res.poles if p.kind == "torsion"][0]
    assert (tors.real_hz > 0) is not TABLE2_STABLE[s0]
    # rows 1-8 in the paper's order: λ = 0, then by Im
    assert res.poles[0].kind == "rigid" and abs(res.poles[0].real_hz) < 1e-6
    assert [p.kind for p in res.poles[1:8]] == [k for k, *_ in paper]
    assert res.stable is TABLE2_STABLE[s0]


@pytest.mark.parametrize("s0, measured", [(0.009, 9.3e-6), (0.014, 9.4e-7)])
def test_slip_pole_closed_form(default_matrices, paper_poles, s0, measured):
    """The free rotation under adhesion (paper preset: r²·b11 on φ at each wheel).

    For the rigid rotation φ(x) = Φ the shaft and bearings store nothing (K_s Φ = K_B Φ = 0,
    so the Rayleigh term b·K_s Φ = 0 too), and projecting eq 31 on it leaves
    I_p Φ̈ + 2 r² b11 Φ̇ = 0: λ = −2 r² b11 / I_p, with I_p the polar moment of inertia of
    the whole wheelset about its axis (both wheels and the shaft, ρ·π(D⁴ − d⁴)/32 per metre;
    111.41 kg·m², of which the shaft is 2.03).  The damping also couples Φ to the symmetric
    elastic torsion modes, which moves λ by a second-order amount ~(λ/ω)²: measured 9.3e-6
    (s0 = 0.009, λ = −164 1/s) and 9.4e-7 (0.014, λ = +53.6 1/s); asserted at 10x."""
    from wheelset_model.rail.terms import contact_terms

    model = default_matrices.model
    I_p = sum(d.polar_inertia for d in model.discs) + sum(
        model.material.density * np.pi * (s.outer_diameter**4 - s.inner_diameter**4) / 32
        * s.length for s in model.segments)
    op = OperatingPoint(s0, V40)
    b11 = contact_terms(default_matrices, rail_preset("paper"), op).b11
    closed = -sum(d.wheel_radius**2 for d in model.discs) * b11 / I_p
    (slip,) = paper_poles[s0].real_poles
    assert slip.imag_hz == 0.0
    assert abs(slip.value.real - closed) < 10 * measured * abs(closed)
    # stable before the adhesion peak (dμ/ds > 0), run-away after it
    assert (slip.value.real > 0) is (s0 == 0.014)


def test_full_model_differs_as_documented(full_poles):
    f9 = full_poles[0.009]
    bend = [p for p in f9.poles if p.kind == "bending"]
    # the lateral creep couples the planes: the first pair is split (one member overdamped)
    first = [p for p in bend if 50 < p.imag_hz < 65]
    assert len(first) == 1
    assert torsion_pole(f9).real_hz < 0 and torsion_pole(full_poles[0.014]).real_hz > 0
    assert full_poles[0.014].stable is False and f9.stable is True


def test_reduced_model_matches_full_to_1e6(default_matrices, paper_poles, full_poles):
    for preset, ref in (("paper", paper_poles), ("full", full_poles)):
        red = ReducedRailModel(default_matrices, rail_preset(preset))
        for s0 in (0.009, 0.014):
            a = [p.value for p in ref[s0].poles[:10]]
            b = [p.value for p in red.solve(OperatingPoint(s0, V40)).poles[:10]]
            for x, y in zip(a, b):
                if abs(x) > 1e-3:  # λ = 0: round-off only
                    assert abs(x - y) / abs(x) < 1e-6, (preset, s0, x, y)


def test_critical_slip_brackets_table2(default_matrices):
    red = ReducedRailModel(default_matrices, rail_preset("paper"))
    s = critical_slip(red, V40)
    assert 0.009 < s < 0.014
    assert abs(torsion_pole(red.solve(OperatingPoint(s, V40))).real_hz) < 1e-8
    # and it is not a grid read-off: moving 1e-6 either side flips the sign
    assert torsion_pole(red.solve(OperatingPoint(s - 1e-6, V40))).real_hz < 0
    assert torsion_pole(red.solve(OperatingPoint(s + 1e-6, V40))).real_hz > 0


def test_stability_map_agrees_with_direct_solution(default_matrices):
    slips = np.array([0.005, 0.009, 0.014, 0.02])
    speeds = kmh_to_ms(np.array([40.0, 120.0]))
    smap = stability_map(default_matrices, rail_preset("paper"), slips, speeds)
    assert smap.max_real.shape == (2, 4)
    direct = solve_poles(default_matrices, rail_preset("paper"), OperatingPoint(0.014, V40))
    assert smap.max_real[0, 2] == pytest.approx(direct.max_real, rel=1e-6)
    assert smap.stable[0, 1] and not smap.stable[0, 2]


@pytest.fixture(scope="module")
def full_campbell(default_matrices):
    # 10, 17.5, ... 40, ... 205 km/h: from where adhesion overdamps the torsion mode
    return campbell(default_matrices, rail_preset("full"), kmh_to_ms(np.linspace(10, 205, 27)))


def test_campbell_tracks_by_shape_through_crossings(full_campbell):
    tr = full_campbell
    assert tr.values.shape == (27, 9)  # 8 modes asked, completed to whole pairs
    assert tr.kinds[2] == "torsion"
    # each branch keeps its shape from speed to speed: the lightly damped tracks (|Re| < Im
    # at every speed) with MAC > 0.95 (smallest 0.960); the track the creep overdamps at low
    # speed (torsion) changes shape with speed, measured 0.979.  The 1st vertical bending on
    # the track states continues through 145 km/h, where its pole is classified ``track``
    # (sweep.TRACK_PENALTY), with MAC 0.964
    light = np.all(np.abs(tr.values.real) < tr.values.imag, axis=0)
    assert light.sum() == 8 and tr.mac_min[light].min() > 0.95
    assert tr.mac_min[~light].min() > 0.9
    # ... while branches cross: the order by frequency is not the same at both ends
    assert list(np.argsort(tr.values[0].imag)) != list(np.argsort(tr.values[-1].imag))


def test_campbell_loses_and_leaves_out_no_track(default_matrices, full_campbell):
    """Every mode of the axle at rest up to the 4th bending pair has a track over the whole
    sweep, with a unique name, and every lightly damped pole below 300 Hz (|Re| < Im/2) is
    on a track: heavily damped poles that higher modes and the static shapes bring down are
    not what a reader reads off a Campbell diagram."""
    tr = full_campbell
    assert tr.names[0] == "1st bending, vertical — 57.8 Hz at rest"
    assert tr.names[2] == "1st torsion — 80.1 Hz at rest"
    assert len(set(tr.names)) == len(tr.names) == tr.values.shape[1]
    assert np.all(np.isfinite(tr.values))
    red = ReducedRailModel(default_matrices, rail_preset("full"))
    for v, row in zip(tr.parameter, tr.values):
        assert len(set(np.round(row, 9))) == len(row)  # one pole per track
        res = red.solve(OperatingPoint(0.009, kmh_to_ms(v)))
        for p in res.poles:
            if p.kind not in ("rigid", "track") and 2 * abs(p.real_hz) < p.imag_hz < 300:
                assert np.min(np.abs(row - complex(p.real_hz, p.imag_hz))) < 1e-9, (v, p)
    # the torsion pole at 40 km/h, from the direct full-model solution, is on the torsion track
    k = tr.kinds.index("torsion")
    i40 = int(np.flatnonzero(np.isclose(tr.parameter, 40.0))[0])
    at40 = torsion_pole(solve_poles(default_matrices, rail_preset("full"),
                                    OperatingPoint(0.009, V40)))
    assert tr.values[i40, k] == pytest.approx(complex(at40.real_hz, at40.imag_hz), rel=1e-6)
    assert at40.imag_hz == pytest.approx(78.64, abs=0.01)


def test_root_locus_torsion_crosses_zero(default_matrices):
    tr = root_locus_slip(default_matrices, rail_preset("paper"), np.linspace(0.009, 0.02, 12), V40)
    k = tr.kinds.index("torsion")
    re = tr.values[:, k].real
    assert re[0] < 0 and re[-1] > 0


def test_root_loci_keep_every_track_over_the_whole_sweep(default_matrices):
    """From s0 = 0, where adhesion overdamps the torsion mode, to 0.03: the torsion track is
    there from the first point; the bending tracks above 300 Hz are tracked at every point
    (the paper preset does not couple bending to the slip, so they stay where they are)."""
    from wheelset_model.rail.sweep import root_locus_speed

    slips = np.linspace(0.0, 0.03, 13)
    tr = root_locus_slip(default_matrices, rail_preset("paper"), slips, V40)
    assert len(tr.names) == 9 and np.all(np.isfinite(tr.values))
    k = tr.kinds.index("torsion")
    assert tr.values[0, k].imag == 0.0 and tr.values[-1, k].imag > 70  # overdamped at s0 = 0
    direct = solve_poles(default_matrices, rail_preset("paper"), OperatingPoint(0.03, V40))
    ref = torsion_pole(direct)
    assert tr.values[-1, k] == pytest.approx(complex(ref.real_hz, ref.imag_hz), rel=1e-6)
    high = [j for j, f in enumerate(tr.rest_hz) if f > 300]
    assert len(high) == 4
    for j in high:
        assert np.ptp(tr.values[:, j].imag) < 1e-6 and tr.values[0, j].imag > 300
    rv = root_locus_speed(default_matrices, rail_preset("paper"),
                          kmh_to_ms(np.linspace(10, 200, 8)), 0.014)
    assert rv.names == tr.names and np.all(np.isfinite(rv.values))
    assert rv.parameter[0] == pytest.approx(10.0) and rv.label == "speed_kmh"


def test_operating_point_errors():
    with pytest.raises(WheelsetError) as e:
        OperatingPoint(1.2, 0.0).check()
    assert "s0 = 1.2" in str(e.value) and "v = 0.0 m/s" in str(e.value)
    with pytest.raises(WheelsetError, match="N0 = -1"):
        rail_preset("paper", normal_load=-1.0)
    with pytest.raises(WheelsetError, match="preset = 'x'"):
        rail_preset("x")


def test_cli_poles_table2(capsys):
    for s0, stable in ((0.009, True), (0.014, False)):
        assert main(["poles", "--s0", str(s0), "--speed-kmh", "40", "--preset", "paper",
                     "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["stable"] is stable
        assert set(out["poles"][0]) >= {"real_hz", "imag_hz", "damping", "kind"}
        tors = [p for p in out["poles"] if p["kind"] == "torsion"][0]
        paper = [row for row in TABLE2[s0] if row[0] == "torsion"][0]
        assert tors["imag_hz"] == pytest.approx(paper[2], rel=1e-2)


def test_cli_bad_input_lists_all(capsys):
    assert main(["poles", "--s0", "1.5", "--speed-kmh", "-3", "--N0", "-1"]) == 2
    err = capsys.readouterr().err
    assert "--speed-kmh = -3.0" in err and "s0 = 1.5" in err and "N0 = -1.0" in err
    assert main(["poles", "--s0", "nan", "--speed-kmh", "40"]) == 2
    assert "s0 = nan" in capsys.readouterr().err


def test_cli_sweeps_write_files(tmp_path, capsys):
    assert main(["stability-map", "--preset", "paper", "--s0-range", "0.005", "0.02", "4",
                 "--speed-range-kmh", "20", "60", "3", "--out", str(tmp_path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (tmp_path / "stability_map.csv").read_text().count("\n") == 4
    assert 0 < info["unstable_fraction"] < 1
    assert main(["critical-slip", "--preset", "paper", "--speed-range-kmh", "20", "60", "3",
                 "--out", str(tmp_path), "--json"]) == 0
    cs = json.loads(capsys.readouterr().out)
    assert len(cs["critical_slip"]) == 3 and all(0 < s < 0.05 for s in cs["critical_slip"])
    # the slip pole turns unstable first, at the adhesion peak
    from wheelset_model.rail.adhesion import peak_slip

    for v, onset, crit in zip(cs["speeds_kmh"], cs["slip_pole_onset"], cs["critical_slip"]):
        assert onset == pytest.approx(peak_slip(kmh_to_ms(v), rail_preset("paper").adhesion))
        assert onset < crit
    assert main(["figure", "adhesion", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig3_fig4_adhesion.png").stat().st_size > 10_000
