"""Ballasted track under each wheel: rail on pads, sleepers, ballast (the vertical terms of
eq 28: effective rail mass m_R, damping b_R and stiffness k_R).

Source of the default track (``docs/rail.md``): *Study on Transmission Characteristics of
Vertical Rail Vibrations in Ballast Track*, Mathematical Problems in Engineering 2017,
article 5872419, Table 1 — a UIC 60 rail (A = 7.745e-3 m², ρ = 7750 kg/m³,
I = 3.217e-5 m⁴, E = 210 GPa) on rail pads of 225 kN/mm (loss factor 0.25), half sleepers
of 170 kg every 0.55 m and ballast of 20 kN/mm per half sleeper (loss factor 1).

Reduction to the point model of eq 28 (our interpretation, ``docs/rail.md``).  The rail is
an Euler–Bernoulli beam on the pads/sleepers/ballast smeared along the rail (foundation
per unit length s(λ) = k_support(λ)/d).  Its point dynamic stiffness is exact for that
model (Hetényi; Knothe and Grassie 1993):

    K_T(λ) = 8·EI·κ³,   κ⁴ = (s(λ) + m'·λ²)/(4·EI),   Re κ > 0,

with k_support(λ) = [1/(k_p + c_p λ) + 1/(k_b + c_b λ + m_s λ²)]⁻¹.  Expanded to second
order in λ — the track in series with the Hertz spring k_H — it gives k_R, b_R, m_R
(:func:`equivalent_track`), exact for slow motion (to O(λ³)).  The loss factors become viscous
dampers at the sleeper-on-ballast resonance ω_b = √(k_b/m_s): c = η·k/ω_b.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wheelset_model.axle.track import TRACK_FIELDS, TrackParameters  # noqa: F401 - re-exported




def support_stiffness(track: TrackParameters, lam=0.0):
    """Dynamic stiffness of one rail seat, pad in series with sleeper on ballast [N/m] at the
    Laplace variable λ [1/s] (λ = iω for harmonic motion; scalar or array)."""
    pad = track.pad_stiffness + track.pad_damping * lam
    bed = track.ballast_stiffness + track.ballast_damping * lam + track.sleeper_mass * lam**2
    return pad * bed / (pad + bed)


def track_wavenumber(track: TrackParameters, lam=0.0):
    """κ(λ) = ((s(λ) + m'λ²)/(4EI))^¼ of the rail on the smeared supports [1/m], the principal
    root (Re κ > 0: decaying waves); scalar or array λ [1/s]."""
    S = support_stiffness(track, lam) / track.sleeper_spacing + track.rail_mass_per_length * lam**2
    return (np.asarray(S, complex) / (4.0 * track.rail_bending_stiffness)) ** 0.25


def track_point_stiffness(track: TrackParameters, lam=0.0):
    """K_T(λ) = 8·EI·κ³ of the rail on the smeared supports, at the loaded point [N/m].

    Parameters
    ----------
    track : TrackParameters
    lam : complex or array of complex
        Laplace variable [1/s]; 0 gives the static track stiffness 2·s/β.

    Returns
    -------
    complex, or ndarray for an array ``lam``
    """
    K = 8.0 * track.rail_bending_stiffness * track_wavenumber(track, lam) ** 3
    return complex(K) if K.ndim == 0 else K


def in_series(hertz_stiffness: float, track_stiffness):
    """K_w = [1/k_H + 1/K_T]⁻¹ [N/m]: the track seen by the wheel through the Hertz spring."""
    return 1.0 / (1.0 / hertz_stiffness + 1.0 / np.asarray(track_stiffness))


@dataclass(frozen=True)
class EquivalentTrack:
    """The track at the wheel as eq 28 has it: ``N = N0 − k_R v − b_R v̇ − m_R v̈``.

    ``stiffness`` k_R [N/m] (track in series with the Hertz spring), ``damping`` b_R
    [N·s/m], ``mass`` m_R [kg]; ``track_stiffness`` K0, ``track_damping`` C0,
    ``track_mass`` M0 of the track alone (second-order expansion of K_T)."""

    stiffness: float
    damping: float
    mass: float
    track_stiffness: float
    track_damping: float
    track_mass: float


def taylor_coefficients(stiffness, radius: float, order: int = 2, points: int = 64) -> np.ndarray:
    """First Taylor coefficients ``c_0 … c_order`` at λ = 0 of an analytic dynamic stiffness
    ``stiffness(λ)`` [N/m, N·s/m, kg, …] by Cauchy's integral on the circle |λ| = ``radius``
    [1/s] (trapezoidal rule, ``points`` nodes: spectrally accurate when the radius is well
    inside the nearest singularity)."""
    theta = 2.0 * np.pi * np.arange(points) / points
    z = radius * np.exp(1j * theta)
    values = np.array([stiffness(x) for x in z])
    return np.array([np.mean(values * np.exp(-1j * n * theta)) / radius**n
                     for n in range(order + 1)]).real


def equivalent_track(track: TrackParameters, hertz_stiffness: float) -> EquivalentTrack:
    """k_R, b_R, m_R of one wheel: the second-order Taylor expansion in λ of the exact
    dynamic stiffness at the wheel, ``[1/k_H + 1/K_T(λ)]⁻¹ ≈ k_R + b_R λ + m_R λ²``, and
    likewise ``K_T(λ) ≈ K0 + C0 λ + M0 λ²`` of the track alone.

    The expansion is exact to O(λ³): k_R = k_H K0/(k_H + K0) and, to first order,
    C0 = ¾·K0·s1/s0 (from K_T ∝ S^{3/4}, S = s0 + s1 λ + …); the λ² coefficient holds the
    rail and sleeper inertia (¾·K0·s2/s0 for an undamped track) less a damping correction.
    The coefficients come from :func:`taylor_coefficients` on a circle of radius
    ω_b/10.

    Parameters
    ----------
    track : TrackParameters
    hertz_stiffness : float
        Linearised Hertz contact stiffness k_H [N/m] (> 0).
    """
    track.check()
    radius = 0.1 * track.ballast_resonance
    K0, C0, M0 = taylor_coefficients(lambda z: track_point_stiffness(track, z), radius)
    kR, bR, mR = taylor_coefficients(
        lambda z: wheel_track_stiffness(track, hertz_stiffness, z), radius)
    return EquivalentTrack(float(kR), float(bR), float(mR), float(K0), float(C0), float(M0))


def wheel_track_stiffness(track: TrackParameters, hertz_stiffness: float, lam) -> complex:
    """Exact dynamic stiffness at the wheel of the beam-on-supports track in series with the
    Hertz spring, ``[1/k_H + 1/K_T(λ)]⁻¹`` [N/m] (the reference :func:`equivalent_track`
    is checked against)."""
    return complex(in_series(hertz_stiffness, track_point_stiffness(track, lam)))


__all__ = ["EquivalentTrack", "TRACK_FIELDS", "TrackParameters", "equivalent_track",
           "in_series", "support_stiffness", "taylor_coefficients", "track_point_stiffness",
           "track_wavenumber", "wheel_track_stiffness"]

