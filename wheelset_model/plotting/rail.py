"""Figures of the wheelset–rail model (Figs 3–4, stability map, critical slip, Campbell,
root loci).  A leaf module: matplotlib is imported inside each function (Agg)."""

from __future__ import annotations

import numpy as np

from wheelset_model.plotting.base import _finish, _pyplot
from wheelset_model.units import ms_to_kmh


def plot_adhesion(slips, speeds_kmh, mu, slope, path=None, rho=None):
    """Figs 3 and 4: μ(s) and dμ/ds for several speeds; ``mu[i, j]`` at speed i, slip j."""
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.5, 4.0))
    for v, m, d in zip(speeds_kmh, mu, slope):
        a1.plot(slips, m, label=f"v = {v:g} km/h")
        a2.plot(slips, d, label=f"v = {v:g} km/h")
    a1.set(xlabel="relative slip s [-]", ylabel="adhesion coefficient μ [-]",
           title=f"Fig. 3: adhesion characteristic (ρ_ad = {rho:g})" if rho else "Fig. 3")
    a2.set(xlabel="relative slip s [-]", ylabel="dμ/ds [-]",
           title="Fig. 4: slope of the adhesion characteristic")
    a2.axhline(0.0, color="k", lw=0.8)
    a2.fill_between(slips, np.minimum(slope.min(), 0), 0, color="tab:red", alpha=0.07,
                    label="dμ/ds < 0: unstable region")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return _finish(fig, path)


def plot_stability_map(smap, path=None, critical=None):
    """Largest Re λ/2π [Hz] over (s0, v), with the stability boundary and, optionally,
    the critical-slip curve of the torsion mode."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    z = smap.max_real / (2 * np.pi)
    lim = max(abs(z.min()), abs(z.max()), 1e-9)
    from matplotlib.colors import TwoSlopeNorm

    cs = ax.pcolormesh(smap.slips, ms_to_kmh(smap.speeds), z, shading="auto", cmap="RdBu_r",
                       norm=TwoSlopeNorm(0.0, -lim, lim))
    fig.colorbar(cs, ax=ax, label="max Re λ / 2π [Hz]")
    ax.contour(smap.slips, ms_to_kmh(smap.speeds), z, levels=[0.0], colors="k", linewidths=1.2)
    if critical is not None:
        ax.plot(critical.slips, ms_to_kmh(critical.speeds), "w--", lw=1.5, label="torsion: critical slip")
        ax.legend(loc="upper right", fontsize=8)
    ax.set(xlabel="slip s0 [-]", ylabel="speed v [km/h]", title="Stability map (black: Re λ = 0)")
    return _finish(fig, path)


def plot_critical_slip(curve, path=None):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    ax.plot(ms_to_kmh(curve.speeds), curve.slips, "o-", label="torsion mode crosses Re λ = 0")
    ax.plot(ms_to_kmh(curve.speeds), curve.onset, "s--", label="slip pole crosses 0 (adhesion peak)")
    ax.set(xlabel="speed v [km/h]", ylabel="slip s0 [-]",
           title="Onset of instability versus speed")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return _finish(fig, path)


def track_labels(tracked) -> list[str]:
    """Legend text per track: its unique name, or kind and plane for unnamed tracks."""
    if tracked.names:
        return list(tracked.names)
    return [f"{k + 1}: {kind} {plane if plane != '-' else ''}".strip()
            for k, (kind, plane) in enumerate(zip(tracked.kinds, tracked.planes))]


def _merged_tracks(tracked):
    """Groups of tracks that coincide over the whole sweep (degenerate pairs), each drawn
    once with the names joined."""
    groups: list[list[int]] = []
    for k in range(tracked.values.shape[1]):
        for g in groups:
            if np.allclose(tracked.values[:, k], tracked.values[:, g[0]], rtol=1e-9, atol=1e-9):
                g.append(k)
                break
        else:
            groups.append([k])
    labels = track_labels(tracked)
    out = []
    for g in groups:
        lab = labels[g[0]]
        if len(g) > 1:  # "1st bending, vertical + longitudinal — 57.8 Hz at rest"
            planes = [tracked.planes[k] for k in g]
            joined = " + ".join(planes)
            lab = (lab.replace(f", {planes[0]}", f", {joined}", 1) if tracked.names
                   else " = ".join(labels[k] for k in g))
        out.append((g, lab))
    return out


def plot_tracked(tracked, path=None, title="Campbell diagram", xlabel="speed v [km/h]",
                 reference=None):
    """Im λ/2π and Re λ/2π of every tracked pole versus the parameter, over the whole sweep
    (Im = 0 where a mode is overdamped); ``reference`` (another TrackedPoles) is drawn with
    markers on the same axes (e.g. FMU-identified poles)."""
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12.0, 5.6))
    styles = ["-", "--", ":", "-."]
    for n, (group, lab) in enumerate(_merged_tracks(tracked)):
        k = group[0]
        kw = dict(ls=styles[(n // 10) % 4], color=f"C{n % 10}", lw=1.4)
        a1.plot(tracked.parameter, tracked.values[:, k].imag, label=lab, **kw)
        a2.plot(tracked.parameter, tracked.values[:, k].real, label=lab, **kw)
    if reference is not None:
        for k in range(reference.values.shape[1]):
            a1.plot(reference.parameter, reference.values[:, k].imag, "k.", ms=4,
                    label="identified" if k == 0 else None)
            a2.plot(reference.parameter, reference.values[:, k].real, "k.", ms=4)
    a1.set(xlabel=xlabel, ylabel="Im λ / 2π [Hz]", title=title)
    a2.set(xlabel=xlabel, ylabel="Re λ / 2π [Hz]", title="real parts (> 0: unstable)")
    a2.axhline(0.0, color="k", lw=0.8)
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    handles, labels = a1.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7)
    rows = -(-len(labels) // 3)
    return _finish(fig, path, rect=(0, 0.03 + 0.035 * rows, 1, 1))


def plot_mode_shapes(modal, path=None, count: int = 8, model=None):
    """Mode shapes along the shaft: the dominant DOF of each mode (v or w for bending,
    φ for torsion, u for axial), normalised; wheel and bearing positions marked."""
    plt = _pyplot()
    modes = [m for m in modal.modes if m.kind != "rigid"][:count]
    fig, axes = plt.subplots(len(modes), 1, figsize=(8, 1.35 * len(modes) + 0.6), sharex=True)
    dof = {"vertical": (1, "v"), "longitudinal": (2, "w"), "-": (3, "φ")}
    for ax, m in zip(np.atleast_1d(axes), modes):
        k, name = (0, "u") if m.kind == "axial" else dof.get(m.plane, (3, "φ"))
        y = np.real(m.shape[:, k])
        y = y / np.max(np.abs(y))
        ax.plot(modal.x, y, "-", lw=1.6)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel(name, rotation=0, labelpad=10)
        ax.text(0.01, 0.8, f"{m.frequency_hz:.2f} Hz {m.kind} {m.plane if m.plane != '-' else ''}",
                transform=ax.transAxes, fontsize=8)
        ax.set_ylim(-1.3, 1.3)
        if model is not None:
            for d in model.discs:
                ax.axvline(d.position, color="tab:orange", lw=0.8)
            for b in model.bearings:
                ax.axvline(b.position, color="tab:green", lw=0.8, ls="--")
    np.atleast_1d(axes)[-1].set_xlabel("position along the axle x [m] (orange: wheels, green: bearings)")
    np.atleast_1d(axes)[0].set_title("Mode shapes of the non-rotating wheelset")
    return _finish(fig, path)


def plot_root_locus(tracked, identified=None, path=None, title="Root locus", real_poles=None):
    """Every tracked direct pole over the whole sweep (lines with dots; a mode the parameter
    does not move is one dot, marked "fixed" in the legend) and FMU-identified poles (crosses),
    λ/2π plane; ``real_poles`` (λ [1/s] per parameter value) adds the direct real poles."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 7.0))
    for n, (group, lab) in enumerate(_merged_tracks(tracked)):
        z = tracked.values[:, group[0]]
        still = np.ptp(z.real) + np.ptp(z.imag) <= 1e-6 * max(np.abs(z).max(), 1.0)
        ax.plot(z.real, z.imag, "o" if still else ".-", lw=1.2, ms=6 if still else 4,
                color=f"C{n % 10}", label=f"{lab}{' (fixed)' if still else ''}")
    if real_poles is not None:
        rp = np.asarray(real_poles)
        ax.plot(rp.real / (2 * np.pi), np.zeros(len(rp)), ".-", color="tab:gray", ms=4,
                label="slip pole (real, free rotation under adhesion)")
    if identified is not None:
        for i, (p, z) in enumerate(identified):
            ax.plot(z.real / (2 * np.pi), z.imag / (2 * np.pi), "k+", ms=6,
                    label="identified from the FMU" if i == 0 else None)
    ax.axvline(0, color="k", lw=0.8)
    ax.set(xlabel="Re λ / 2π [Hz]", ylabel="Im λ / 2π [Hz]", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.12), ncol=2)
    return _finish(fig, path)


def plot_track_receptance(freqs_hz, exact, model, path=None, states=None):
    """Receptance at the wheel 1/K_w [m/N] of the exact track and of its realisation as
    states: magnitude, phase and relative error over frequency [Hz]."""
    plt = _pyplot()
    exact, model = np.asarray(exact), np.asarray(model)
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7.0, 7.5), sharex=True)
    a1.loglog(freqs_hz, np.abs(exact), "k-", lw=2.0, label="exact (rail on supports, closed form)")
    label = "track states" + (f" ({states} per wheel)" if states else "")
    a1.loglog(freqs_hz, np.abs(model), "--", color="tab:orange", label=label)
    a2.semilogx(freqs_hz, np.degrees(np.angle(exact)), "k-", lw=2.0)
    a2.semilogx(freqs_hz, np.degrees(np.angle(model)), "--", color="tab:orange")
    a3.loglog(freqs_hz, np.abs(model - exact) / np.abs(exact), color="tab:blue")
    a3.axhline(0.01, color="tab:red", lw=0.8, label="1 %")
    a1.set(ylabel="|1/K_w| [m/N]", title="Receptance at the wheel (Hertz spring and track)")
    a2.set(ylabel="phase [deg]")
    a3.set(xlabel="frequency [Hz]", ylabel="relative error [-]")
    for ax in (a1, a2, a3):
        ax.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
    a3.legend(fontsize=8)
    return _finish(fig, path)
