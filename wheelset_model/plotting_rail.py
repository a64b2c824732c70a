"""Figures of the wheelset–rail model (Figs 3–4, stability map, critical slip, Campbell,
root loci).  A leaf module: matplotlib is imported inside each function (Agg)."""

from __future__ import annotations

import numpy as np

from .plotting import _pyplot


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
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_stability_map(smap, path=None, critical=None):
    """Largest Re λ/2π [Hz] over (s0, v), with the stability boundary and, optionally,
    the critical-slip curve of the torsion mode."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    z = smap.max_real / (2 * np.pi)
    lim = max(abs(z.min()), abs(z.max()), 1e-9)
    from matplotlib.colors import TwoSlopeNorm

    cs = ax.pcolormesh(smap.slips, smap.speeds * 3.6, z, shading="auto", cmap="RdBu_r",
                       norm=TwoSlopeNorm(0.0, -lim, lim))
    fig.colorbar(cs, ax=ax, label="max Re λ / 2π [Hz]")
    ax.contour(smap.slips, smap.speeds * 3.6, z, levels=[0.0], colors="k", linewidths=1.2)
    if critical is not None:
        ax.plot(critical.slips, critical.speeds * 3.6, "w--", lw=1.5, label="torsion: critical slip")
        ax.legend(loc="upper right", fontsize=8)
    ax.set(xlabel="slip s0 [-]", ylabel="speed v [km/h]", title="Stability map (black: Re λ = 0)")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_critical_slip(curve, path=None):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    ax.plot(curve.speeds * 3.6, curve.slips, "o-")
    ax.set(xlabel="speed v [km/h]", ylabel="critical slip s0_crit [-]",
           title="Torsion mode: onset of instability")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_tracked(tracked, path=None, title="Campbell diagram", xlabel="speed v [km/h]",
                 reference=None):
    """Im λ/2π and Re λ/2π of tracked poles versus the parameter; ``reference`` (another
    TrackedPoles) is drawn with markers on the same axes (e.g. FMU-identified poles)."""
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11.0, 4.2))
    for k, kind in enumerate(tracked.kinds):
        lab = f"{k + 1}: {kind} {tracked.planes[k] if tracked.planes[k] != '-' else ''}".strip()
        a1.plot(tracked.parameter, tracked.values[:, k].imag, label=lab)
        a2.plot(tracked.parameter, tracked.values[:, k].real, label=lab)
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
    a1.legend(fontsize=7)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
