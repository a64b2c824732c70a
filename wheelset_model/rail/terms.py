"""Wheelset on the rail: operating point, contact parameters, adhesion damping (eq 28),
Rayleigh damping and the second-order system of eq 31.

Presets
-------
``paper``
    Reproduces Table 2 (see ``docs/rail.md`` for the evidence behind each choice):
    N0 = 100 kN, ρ_ad = 0.005, Rayleigh a = 0, b = 2e-4 s, the longitudinal
    adhesion term b11 acting on the torsion DOF φ only (``r²·b11``), no lateral,
    spin or vertical contact terms, no gyroscopic or spin-softening terms.
``full``
    Every term of eq 28 (b11 on w and φ, Kalker's b22, b23, b33 from a Hertz ellipse,
    the vertical b_R, k_R, m_R) and the gyroscopic ω0·G of eq 12.  No spin softening:
    in the inertial frame of the contact an axisymmetric rotor has none
    (``docs/theory.md``).  The default for users.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from wheelset_model.rail.adhesion import AdhesionLaw, adhesion_coefficient, adhesion_slope
from wheelset_model.axle.assembly import SystemMatrices
from wheelset_model.rail.contact import CreepCoefficients, HertzContact, creep_coefficients, hertz_contact
from wheelset_model.errors import Checked, WheelsetError
from wheelset_model.rail.track import TrackParameters, equivalent_track
from wheelset_model.rail.track_states import track_realisation
from wheelset_model.units import KMH_PER_MS

#: Lowest vehicle speed accepted [m/s] (1 km/h).  The creep damping b_ij = f_ij/v
#: grows without bound as v -> 0: the linear creep theory does not hold at standstill.
MIN_SPEED = 1.0 / KMH_PER_MS

LONGITUDINAL_MODES = ("torsion", "eq28", "off")


@dataclass(frozen=True)
class OperatingPoint(Checked):
    """Steady running state.

    Attributes
    ----------
    slip : float
        Longitudinal relative slip s0 of both wheels (eq 24) [1], |s0| < 1.
    speed : float
        Vehicle speed v [m/s], >= :data:`MIN_SPEED`.
    """

    _check_context = "operating point"

    slip: float
    speed: float

    def validate(self) -> list[str]:
        p = []
        s, v = self.slip, self.speed
        if not (isinstance(s, (int, float)) and math.isfinite(s) and abs(s) < 1):
            p.append(f"s0 = {s!r}: must be a finite number with |s0| < 1")
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= MIN_SPEED):
            p.append(f"v = {v!r} m/s: must be a finite number >= {MIN_SPEED:.6g} m/s (1 km/h); "
                     "b_ij = f_ij/v is unbounded at standstill")
        return p


    @property
    def speed_kmh(self) -> float:
        return self.speed * KMH_PER_MS


@dataclass(frozen=True)
class RailParameters(Checked):
    """Contact, damping and model switches of the wheelset–rail model (eqs 20–31).

    Attributes
    ----------
    normal_load : float
        Static wheel load N0 [N] (not given by the paper for Table 2; 100 kN fits it).
    adhesion : AdhesionLaw
        μ(s, v) of eqs 20–21 with its ρ_ad.
    rayleigh_a : float
        Mass-proportional Rayleigh factor a [1/s] of ``B_s = a·M_s + b·K_s``.
    rayleigh_b : float
        Stiffness-proportional Rayleigh factor b [s].
    rail_crown_radius : float
        Transverse radius of the rail head for the Hertz ellipse [m] (UIC 60: 0.3).
    creep : CreepCoefficients or None
        Kalker's f_ij given directly; ``None`` computes them from the Hertz ellipse.
    longitudinal : str
        ``"torsion"``: b11 on φ only (paper preset); ``"eq28"``: b11 on w and φ as in
        eq 28; ``"off"``.
    lateral : bool
        Lateral creep and spin terms b22, b23, b33 of eq 28.
    lateral_yaw : bool
        The yaw-angle part of Kalker's lateral creepage, ξ_y = (u̇ + r ψ̇)/v − ϑ: the
        stiffness terms f22·ϑ (lateral force) and f23·ϑ (spin moment) that eq 28 leaves
        out (``docs/rail.md``).  Acts with ``lateral``.
    vertical : bool
        Vertical rail terms b_R, k_R, m_R of eq 28.
    normal_load_coupling : bool
        Linearise the longitudinal force T = μ(s)·N with the actual normal load
        N = N0 − k_R v − b_R v̇ (eq 23 without the rail-inertia term, ``docs/rail.md``):
        ΔT = N0·μ'·Δs + μ0·ΔN.  Eq 27 assumes N = N0 and drops μ0·ΔN; with it the linear
        model is the linearisation of the nonlinear contact (``docs/nonlinear.md``).
        Acts with ``vertical`` and ``longitudinal``.
    track : TrackParameters or None
        Ballasted track under each wheel, in series with the Hertz spring, carried as states
        (:mod:`wheelset_model.rail.track_states`); ``None`` takes the model file's ``[track]``
        table, or the default track when the file has none.
    rigid_track : bool
        No track: k_R is the Hertz contact stiffness alone, m_R = b_R = 0.
    rail_damping, rail_stiffness, rail_mass : float or None
        b_R [N·s/m], k_R [N/m], m_R [kg] given directly (same for both wheels): eq 28's
        point form instead of the track states, any left ``None`` from the track's
        second-order expansion (:func:`~wheelset_model.rail.track.equivalent_track`).  All
        ``None`` (default): the track as states.
    gyroscopic : bool
        ω0·G of eq 12.
    spin_softening : bool
        −ω0²·Kd of eq 12, the centrifugal term of a *co-rotating* description.  Off in
        both presets: the model is written in the inertial frame (the contact does not
        rotate), where an axisymmetric rotor has no such term; kept only to reproduce
        the effect of adding it.
    name : str
        Preset label.
    """

    _check_context = "rail parameters"

    normal_load: float = 1.0e5
    adhesion: AdhesionLaw = field(default_factory=lambda: AdhesionLaw(rho=0.005))
    rayleigh_a: float = 0.0
    rayleigh_b: float = 2.0e-4
    rail_crown_radius: float = 0.3
    creep: CreepCoefficients | None = None
    longitudinal: str = "eq28"
    lateral: bool = True
    lateral_yaw: bool = True
    vertical: bool = True
    normal_load_coupling: bool = True
    track: TrackParameters | None = None
    rigid_track: bool = False
    rail_damping: float | None = None
    rail_stiffness: float | None = None
    rail_mass: float | None = None
    gyroscopic: bool = True
    spin_softening: bool = False
    name: str = "full"

    def validate(self) -> list[str]:
        p = self.adhesion.validate()
        N0 = self.normal_load
        if not (isinstance(N0, (int, float)) and math.isfinite(N0) and N0 >= 0):
            p.append(f"N0 = {N0!r} N: must be a finite number >= 0")
        for k in ("rayleigh_a", "rayleigh_b"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                p.append(f"{k} = {v!r}: must be a finite number >= 0")
        for k in ("rail_damping", "rail_stiffness", "rail_mass"):
            v = getattr(self, k)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                p.append(f"{k} = {v!r}: must be a finite number >= 0, or None (from the track)")
        if self.track is not None:
            p += self.track.validate()
        if not (math.isfinite(self.rail_crown_radius) and self.rail_crown_radius > 0):
            p.append(f"rail_crown_radius = {self.rail_crown_radius!r} m: must be > 0")
        if self.longitudinal not in LONGITUDINAL_MODES:
            p.append(f"longitudinal = {self.longitudinal!r}: must be one of {LONGITUDINAL_MODES}")
        if self.creep is not None:
            p += self.creep.validate()
        return p


    def replace(self, **changes) -> "RailParameters":
        """Copy with some fields changed (``rho`` changes the adhesion law's ρ_ad)."""
        if "rho" in changes:
            changes["adhesion"] = self.adhesion.with_rho(changes.pop("rho"))
        return replace(self, **changes).check()


PRESETS = {
    "paper": RailParameters(longitudinal="torsion", lateral=False, lateral_yaw=False,
                            vertical=False, normal_load_coupling=False, gyroscopic=False, spin_softening=False, name="paper"),
    "full": RailParameters(),
}


def rail_preset(name: str, **changes) -> RailParameters:
    """A named preset (``paper`` or ``full``), optionally with fields changed."""
    if name not in PRESETS:
        raise WheelsetError([f"preset = {name!r}: must be one of {sorted(PRESETS)}"], "rail model")
    return PRESETS[name].replace(**changes) if changes else PRESETS[name]


def adhesion_node_matrix(b11, b22, b23, b33, bR, r, longitudinal="eq28"):
    """Adhesion damping matrix ``B_i,ad`` of one wheel node, eq 28 [N·s/m, N·s, N·m·s].

    DOF order ``[u, v, w, phi, theta, psi]``.  ``longitudinal="torsion"`` keeps only the
    ``r²·b11`` entry on φ (the paper-preset interpretation, ``docs/rail.md``).
    """
    B = np.zeros((6, 6))
    if longitudinal == "eq28":
        B[2, 2], B[2, 3], B[3, 2], B[3, 3] = b11, -r * b11, -r * b11, r * r * b11
    elif longitudinal == "torsion":
        B[3, 3] = r * r * b11
    B[0, 0], B[0, 4], B[0, 5] = b22, b23, r * b22
    B[1, 1] = bR
    B[4, 0], B[4, 4], B[4, 5] = -b23, b33, -r * b23
    B[5, 0], B[5, 4], B[5, 5] = r * b22, r * b23, r * r * b22
    return B


def normal_load_node_matrix(r, longitudinal="eq28"):
    """Where the longitudinal force change μ0·ΔN of one wheel acts: rows w (+1) and φ (−r)
    of column v (eq 25: T on w, −T·r on φ; ``longitudinal="torsion"``: φ only).  Multiplied
    by μ0·k_R and μ0·b_R it goes into K and B of eq 31 (non-symmetric)."""
    P = np.zeros((6, 6))
    if longitudinal == "eq28":
        P[2, 1] = 1.0
    if longitudinal in ("eq28", "torsion"):
        P[3, 1] = -r
    return P


def yaw_node_matrix(f22, f23, r):
    """Stiffness of the yaw-angle part of the lateral creepage at one wheel node [N, N·m].

    Kalker's lateral creepage of a wheel yawed by ϑ (rotation about the vertical v) while
    rolling along +w is ξ_y = (u̇ + r ψ̇)/v − ϑ.  Eq 23 has ``A = f22 ξ_y + f23 φ_spin`` and
    ``M = −f23 ξ_y + f33 φ_spin``; the −ϑ part gives, on the left of eq 31,
    ``K[u, ϑ] = −f22``, ``K[ψ, ϑ] = −r f22``, ``K[ϑ, ϑ] = f23`` (non-symmetric, speed
    independent).  DOF order ``[u, v, w, phi, theta, psi]``.
    """
    K = np.zeros((6, 6))
    K[0, 4], K[5, 4], K[4, 4] = -f22, -r * f22, f23
    return K


def rayleigh_damping(M: np.ndarray, K: np.ndarray, a: float, b: float) -> np.ndarray:
    """Rayleigh damping ``B_s = a·M_s + b·K_s`` (before eq 32).

    Parameters
    ----------
    M, K : ndarray
        Shaft mass [kg] and stiffness [N/m] (complex K gives a complex B).
    a : float
        Mass factor [1/s].
    b : float
        Stiffness factor [s].
    """
    return a * M + b * K


@dataclass(frozen=True)
class ContactTerms:
    """Coefficients at an operating point (SI forms of eqs 24, 27); per wheel (tuples, disc
    order) where the wheels' Hertz ellipses may differ.

    ``mu0`` [1], ``slope`` dμ/ds [1], ``b11 = N0·slope/v`` [N·s/m] (both wheels);
    per wheel ``b22 = f22/v`` [N·s/m], ``b23 = f23/v`` [N·s], ``b33 = f33/v`` [N·m²·s],
    the yaw stiffnesses ``k22 = f22`` [N], ``k23 = f23`` [N·m], ``bR`` [N·s/m], ``kR``
    [N/m], ``mR`` [kg]; wheel spin ``omega0 = v/r̄`` [rad/s] (r̄: mean rolling radius).
    """

    mu0: float
    slope: float
    b11: float
    b22: tuple
    b23: tuple
    b33: tuple
    bR: tuple
    kR: tuple
    mR: tuple
    omega0: float
    k22: tuple = ()
    k23: tuple = ()


@dataclass(frozen=True)
class ContactConstants:
    """The operating-point independent contact quantities, per wheel (disc order): the Hertz
    ellipses, Kalker's f_ij (``None`` when the lateral terms are off) and the vertical
    k_R [N/m], b_R [N·s/m], m_R [kg] (0 when the vertical terms are off).  ``tracks``: the
    track under each wheel as states (:mod:`~wheelset_model.rail.track_states`), with
    k_R the Hertz spring between wheel and rail and b_R = m_R = 0; ``None`` for the point
    forms (rigid track, or k_R, b_R, m_R given)."""

    hertz: tuple
    creep: tuple | None
    rail_stiffness: tuple
    rail_damping: tuple
    rail_mass: tuple
    tracks: tuple | None = None


def track_of(matrices: SystemMatrices, params: RailParameters) -> TrackParameters | None:
    """The track under the wheels: ``params.track``, else the model file's, else the default;
    ``None`` on a rigid track."""
    if params.rigid_track:
        return None
    if params.track is not None:
        return params.track
    return getattr(matrices.model, "track", None) or TrackParameters()


def contact_constants(matrices: SystemMatrices, params: RailParameters) -> ContactConstants:
    """Per wheel: the Hertz ellipse of its own rolling radius, Kalker's f_ij (given, or from
    the ellipse) and the vertical terms: the track as states behind the linearised Hertz
    spring k_H = 1.5·N0/δ, or the point form k_R, b_R, m_R (given; rigid track: k_H);
    sweeps compute them once."""
    mat = matrices.model.material
    radii = [d.wheel_radius for d in matrices.model.discs]
    ellipses: dict[float, HertzContact] = {}
    for r in radii:
        if r not in ellipses:
            ellipses[r] = hertz_contact(max(params.normal_load, 1e-9), r,
                                        params.rail_crown_radius, mat.E, mat.poisson)
    hertz = tuple(ellipses[r] for r in radii)
    creep = None
    if params.lateral:
        creep = tuple(params.creep if params.creep is not None
                      else creep_coefficients(h, mat.G, mat.poisson) for h in hertz)
    n = len(radii)
    kR = bR = mR = (0.0,) * n
    tracks = None
    if params.vertical:
        track = track_of(matrices, params)
        given = (params.rail_stiffness, params.rail_damping, params.rail_mass)
        if track is not None and all(g is None for g in given):
            tracks = tuple(track_realisation(track, float(h.stiffness)) for h in hertz)
            return ContactConstants(hertz, creep, tuple(float(h.stiffness) for h in hertz),
                                    (0.0,) * n, (0.0,) * n, tracks)
        # the point forms: the Hertz spring alone (rigid track), or eq 28's k_R, b_R, m_R
        # given, any left out from the track's second-order expansion (docs/rail.md)
        eq = [equivalent_track(track, h.stiffness) if track is not None else None for h in hertz]
        kR = tuple(float(h.stiffness if e is None else e.stiffness) for h, e in zip(hertz, eq))
        bR = tuple(0.0 if e is None else float(e.damping) for e in eq)
        mR = tuple(0.0 if e is None else float(e.mass) for e in eq)
        kR = kR if params.rail_stiffness is None else (float(params.rail_stiffness),) * n
        bR = bR if params.rail_damping is None else (float(params.rail_damping),) * n
        mR = mR if params.rail_mass is None else (float(params.rail_mass),) * n
    return ContactConstants(hertz, creep, kR, bR, mR)


def contact_terms(matrices: SystemMatrices, params: RailParameters, op: OperatingPoint,
                  constants: ContactConstants | None = None) -> ContactTerms:
    """Evaluate the contact coefficients of eqs 24–28 at ``op``; ``constants`` from
    :func:`contact_constants` (computed here when omitted)."""
    op.check()
    c = contact_constants(matrices, params) if constants is None else constants
    v = op.speed
    radii = [d.wheel_radius for d in matrices.model.discs]
    n = len(radii)
    law = params.adhesion
    slope = float(adhesion_slope(op.slip, v, law))
    b11 = params.normal_load * slope / v if params.longitudinal != "off" else 0.0
    zero = (0.0,) * n
    b22 = b23 = b33 = k22 = k23 = zero
    if params.lateral:
        b22 = tuple(f.f22 / v for f in c.creep)
        b23 = tuple(f.f23 / v for f in c.creep)
        b33 = tuple(f.f33 / v for f in c.creep)
        if params.lateral_yaw:
            k22 = tuple(float(f.f22) for f in c.creep)
            k23 = tuple(float(f.f23) for f in c.creep)
    kR, bR, mR = (c.rail_stiffness, c.rail_damping, c.rail_mass) if params.vertical \
        else (zero, zero, zero)
    return ContactTerms(float(adhesion_coefficient(op.slip, v, law)), slope, b11, b22, b23, b33,
                        bR, kR, mR, v / float(np.mean(radii)), k22, k23)
