"""The track as states (wheelset_model.rail.track_states): the realisation against Thompson's
closed form for the same track, its passivity and stability, and the finite elements under
it converging to the closed form on their own."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

from wheelset_model.cli.main import main
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.statespace import first_order
from wheelset_model.rail.track import TrackParameters, track_point_stiffness
from wheelset_model.rail.track_states import (check_passive, exact_track_stiffness, in_series,
                                              track_fe_matrices, track_realisation)

TRACK = TrackParameters()
KH = 1.4624e9  # the default wheel's linearised Hertz spring [N/m]
#: the default track and the tracks of the tests (soft ballast, soft pads)
TRACKS = {"default": TRACK, "soft ballast": replace(TRACK, ballast_stiffness=1e7),
          "soft pads": replace(TRACK, pad_stiffness=1e7)}
DENSE = np.geomspace(1.0, 500.0, 3001)  # not the fitting grid


def _error(real, track, freqs):
    exact = in_series(real.hertz_stiffness, exact_track_stiffness(track, freqs))
    return np.abs(real.wheel_stiffness(freqs) - exact) / np.abs(exact)


@pytest.mark.parametrize("name", TRACKS)
def test_realisation_matches_the_exact_track_on_the_band(name):
    track = TRACKS[name]
    real = track_realisation(track, KH)
    err = _error(real, track, DENSE)
    assert err.max() < 0.01  # the requirement; fitted to 0.5 %
    assert err.max() == pytest.approx(real.max_relative_error, rel=0.2)
    assert real.states == 2 * real.dof
    # statics are those of the finite elements (the constraint mode of the rail under the
    # wheel is in the basis), within 1e-6 of the closed form (measured 4e-8 by default)
    assert real.wheel_stiffness([1e-6])[0].real == pytest.approx(
        in_series(KH, track_point_stiffness(track, 0.0)).real, rel=1e-6)


def test_default_track_states_and_error():
    real = track_realisation(TRACK, KH)
    assert real.fitted and real.dof == 3 and real.states == 6
    assert _error(real, TRACK, DENSE).max() == pytest.approx(4.30e-3, rel=0.02)


@pytest.mark.parametrize("name", ["default", "soft ballast"])
def test_projection_alone_meets_the_tolerance_with_more_states(name):
    """The fallback (projection, greedy samples): within the tolerance too, with more
    coordinates than the fitted network (11 against 3 for the default track)."""
    track = TRACKS[name]
    proj, net = track_realisation(track, KH, network=False), track_realisation(track, KH)
    assert not proj.fitted and proj.dof > net.dof
    assert _error(proj, track, DENSE).max() < 0.01
    # the two realisations, built differently, agree with each other on the band
    rel = np.abs(proj.wheel_stiffness(DENSE) / net.wheel_stiffness(DENSE) - 1)
    assert rel.max() < 2 * 5e-3


def test_exact_stiffness_is_the_closed_form():
    f = np.array([1.0, 57.8, 143.7, 400.0])
    ours = exact_track_stiffness(TRACK, f)
    ref = [track_point_stiffness(TRACK, 2j * np.pi * x) for x in f]
    assert np.allclose(ours, ref, rtol=1e-13)


@pytest.mark.parametrize("name", TRACKS)
def test_realisation_is_passive_and_stable(name):
    real = track_realisation(TRACKS[name], KH)
    f = np.geomspace(0.01, 20000.0, 6000)
    K = real.wheel_stiffness(f)
    assert np.all(K.imag >= 0)  # the wheel never gets power back from the track
    assert check_passive(real) >= 0
    assert sla.eigvalsh(real.C).min() >= -1e-9 * sla.eigvalsh(real.C).max()
    assert sla.eigvalsh(real.M).min() > 0 and sla.eigvalsh(real.K).min() > 0
    lam = np.linalg.eigvals(first_order(real.M, real.C, real.K))
    assert lam.real.max() < 0


def test_finite_elements_converge_to_the_closed_form():
    """The FE under the realisation, refined, approaches the closed form independently of
    the projection: an independent check of that formula (measured 1.2e-5 and 1.4e-6)."""
    f = np.geomspace(1.0, 500.0, 40)
    exact = in_series(KH, exact_track_stiffness(TRACK, f))
    errs = []
    for length, elements in ((6.0, 30), (15.0, 60), (20.0, 120)):
        M, C, K = (X.toarray() for X in track_fe_matrices(TRACK, length, elements))
        e0 = np.zeros(M.shape[0])
        e0[0] = 1.0
        KT = np.array([1.0 / np.linalg.solve(K + 2j * np.pi * x * C - (2 * np.pi * x) ** 2 * M,
                                             e0)[0] for x in f])
        errs.append(np.max(np.abs(in_series(KH, KT) - exact) / np.abs(exact)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[1] < 3e-5 and errs[2] < 3e-6


def test_bad_hertz_stiffness_is_named():
    with pytest.raises(WheelsetError, match="hertz_stiffness = -1.0 N/m"):
        track_realisation(TRACK, -1.0)


def test_cli_track_receptance_json(capsys):
    assert main(["track-receptance", "--json", "--freqs-hz", "20", "57.8", "300"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"frequencies_hz", "exact", "model", "max_relative_error", "states"} <= set(out)
    assert out["frequencies_hz"] == [20.0, 57.8, 300.0] and out["states"] == 6
    exact = [complex(*z) for z in out["exact"]]
    assert exact[1] == pytest.approx(1 / in_series(KH, track_point_stiffness(TRACK, 2j * np.pi * 57.8)),
                                     rel=1e-3)
    assert 0 < out["max_relative_error"] < 0.01
    # the track flags reach the realisation
    assert main(["track-receptance", "--json", "--track-ballast-stiffness", "1e7"]) == 0
    soft = json.loads(capsys.readouterr().out)
    assert soft["states"] == 6 and len(soft["frequencies_hz"]) == 100


def test_cli_track_receptance_errors(capsys):
    assert main(["track-receptance", "--freqs-hz", "0", "--rigid-track"]) == 2
    err = capsys.readouterr().err
    assert "--freqs-hz 0.0: must be a finite frequency > 0 Hz" in err and "--rigid-track" in err


def test_network_fit_recovers_a_known_network():
    """fit_network on the response of a known passive 3-coordinate network, from a start 30 %
    off: the fitted network has that response (to 1e-7) and exact statics."""
    from wheelset_model.rail.track_fit import condensed_stiffness, fit_network

    rng = np.random.default_rng(3)
    A = [rng.normal(size=(3, 3)) for _ in range(3)]
    scale = (50.0, 2e4, 1e8)  # kg, N·s/m, N/m
    true = [s * (a @ a.T + 0.5 * np.eye(3)) for s, a in zip(scale, A)]
    f = np.geomspace(1.0, 500.0, 200)
    kw = in_series(KH, condensed_stiffness(*true, f))
    static = 1.0 / np.linalg.inv(true[2])[0, 0]
    start = [X * (1.0 + 0.3 * rng.uniform(-1, 1, size=(3, 3))) for X in true]
    start = [0.5 * (X + X.T) + 0.3 * np.abs(X).max() * np.eye(3) for X in start]
    assert np.abs(in_series(KH, condensed_stiffness(*start, f)) / kw - 1).max() > 0.05
    M, C, K, err = fit_network(start, KH, f, kw, static)
    assert err < 1e-7
    assert 1.0 / np.linalg.inv(K)[0, 0] == pytest.approx(static, rel=1e-12)
    assert min(np.linalg.eigvalsh(X).min() for X in (M, C, K)) >= -1e-9 * np.abs(K).max()
