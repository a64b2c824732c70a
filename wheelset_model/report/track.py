"""The report's section on the track under each wheel: the exact track and its realisation as
states side by side (``docs/rail.md``, *Track states*)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def track_section(S, out: Path, step) -> list[str]:
    """Markdown lines and ``track_receptance.png`` in ``out`` for the assembled model ``S``
    (the model file's track, or the default one) under the ``full`` preset."""
    from wheelset_model.plotting.rail import plot_track_receptance
    from wheelset_model.rail.terms import contact_constants, rail_preset, track_of
    from wheelset_model.rail.track_states import receptances

    step("track states")
    params = rail_preset("full")
    real = contact_constants(S, params).tracks[0]
    track = track_of(S, params)
    f = np.geomspace(1.0, 500.0, 300)
    exact, model = receptances(real, track, f)
    plot_track_receptance(f, exact, model, out / "track_receptance.png", real.states)
    picked = (1.0, 20.0, 57.8, 143.7, 300.0, 500.0)
    rows = [f"| {x:g} | {abs(e):.4e} | {np.degrees(np.angle(e)):.2f} | {abs(m):.4e} | "
            f"{np.degrees(np.angle(m)):.2f} | {abs(m - e) / abs(e):.1e} |"
            for x, e, m in zip(picked, *receptances(real, track, picked))]
    err = float(np.max(np.abs(model - exact) / np.abs(exact)))
    return ["## The track under each wheel: exact and as states", "",
            f"The state space carries the track (rail on pads, sleepers, ballast) behind the "
            f"Hertz spring k_H = {real.hertz_stiffness:.4g} N/m as {real.states} states per "
            f"wheel (`wheelset track-receptance`); largest relative error of the receptance "
            f"at the wheel on 1–500 Hz: {err:.2e} (required: 1 %).", "",
            "| f [Hz] | exact [m/N] | phase [deg] | states [m/N] | phase [deg] | error |",
            "|---|---|---|---|---|---|", *rows, "",
            "![track receptance](track_receptance.png)", ""]
