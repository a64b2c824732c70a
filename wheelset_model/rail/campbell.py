"""Campbell diagram of the axle: damped natural frequencies and whirl versus spin speed.

Two supports:

``bearings``
    The free axle on its bearings, no rail: ``M q̈ + ω0 G q̇ + (K_s + K_B) q = 0``
    (eq 12 in the inertial frame, where an axisymmetric rotor has no spin-softening
    term; ``docs/theory.md``).  This is the classical rotordynamic Campbell diagram and is
    cross-checked against ROSS (``tests/test_campbell.py``).
``rail``
    The wheelset on the rail (eq 31 with the contact of a preset, default ``full``) at
    the vehicle speed ``v = ω0·r̄`` that makes the wheels spin at ``ω0`` (r̄: mean rolling
    radius of the discs); only oscillating poles (Im ≥ |Re|) are listed.

Frequencies are the imaginary parts of the poles above
:data:`~wheelset_model.axle.modal.RIGID_TOLERANCE_HZ` (0.5 Hz), ascending.  The whirl of a
bending mode is the sense in which the wheel/shaft centres orbit in the (v, w) plane,
weighted by the mass matrix: ``forward`` with the spin, ``backward`` against it, ``-``
for torsion and axial modes, for planar motion (|h| below :data:`PLANAR_WHIRL` of the
kinetic energy) and at standstill, where the bending pairs are degenerate and any
orbit is a combination of the two.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from wheelset_model.axle.assembly import SystemMatrices
from wheelset_model.errors import WheelsetError
from wheelset_model.axle.mesh import NDOF
from wheelset_model.axle.modal import RIGID_TOLERANCE_HZ, classify, energy_fractions
from wheelset_model.rail.statespace import first_order
from wheelset_model.units import rad_s_to_rpm

SUPPORTS = ("bearings", "rail")

#: Below this |h|/E (orbital angular momentum over kinetic energy, 1 for a circular orbit)
#: a bending mode is planar and has no whirl sense [1].
PLANAR_WHIRL = 0.05


@dataclass(frozen=True)
class CampbellPoint:
    """One spin speed: ``speed_rpm`` [rev/min], ``frequencies_hz`` (ascending damped natural
    frequencies [Hz]) and per frequency ``whirl`` and ``kinds``."""

    speed_rpm: float
    frequencies_hz: tuple[float, ...]
    whirl: tuple[str, ...]
    kinds: tuple[str, ...]

    def to_dict(self) -> dict:
        return {"speed_rpm": float(self.speed_rpm),
                "frequencies_hz": [float(f) for f in self.frequencies_hz],
                "whirl": list(self.whirl), "kinds": list(self.kinds)}


@dataclass(frozen=True)
class CampbellDiagram:
    """Points of a Campbell diagram on one ``support`` (``bearings`` or ``rail``)."""

    points: tuple[CampbellPoint, ...]
    support: str

    def to_dict(self) -> dict:
        return {"points": [p.to_dict() for p in self.points]}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def table(self, count: int = 10) -> str:
        lines = [f"Campbell diagram on the {self.support} (frequencies [Hz], whirl F/B/-)"]
        for p in self.points:
            cells = [f"{f:9.3f} {w[0].upper() if w != '-' else '-'}"
                     for f, w in zip(p.frequencies_hz[:count], p.whirl[:count])]
            lines.append(f"{p.speed_rpm:8.1f} rpm: " + " ".join(cells))
        return "\n".join(lines)


def whirl_of(M: np.ndarray, q: np.ndarray, kind: str, spin: float) -> str:
    """Whirl sense of the displacement eigenvector ``q`` (complex, full DOFs) of a pole in
    the upper half-plane.

    The orbital angular momentum about the axle, ``h = Im(q_vᴴ M_vw q_w)`` summed over the
    translations (v, w) and over the bending rotations (ψ, −ϑ), is compared with the
    kinetic-energy norm ``qᴴ M q``: ``h < 0`` is an orbit from v towards w, the sense of a
    positive spin about the axle (u) in the (u, v, w) frame [1].
    """
    if kind != "bending" or spin == 0.0:
        return "-"
    n = q.shape[0]
    loc = np.arange(n) % NDOF
    y = np.zeros(n, complex)  # the in-plane partner: v <- w, psi <- -theta
    y[loc == 1] = q[loc == 2]
    y[loc == 5] = -q[loc == 4]
    x = np.where(np.isin(loc, (1, 5)), q, 0)
    h = float(np.imag(np.vdot(x, M @ y)))
    energy = float(np.real(np.vdot(q, M @ q)))
    if abs(h) < PLANAR_WHIRL * energy:
        return "-"
    return "forward" if h * np.sign(spin) < 0 else "backward"


def _point(lam, vecs, M, n, spin, count):
    f = lam.imag / (2.0 * np.pi)
    idx = [k for k in np.argsort(f) if f[k] > RIGID_TOLERANCE_HZ][:count]
    freqs, whirl, kinds = [], [], []
    for k in idx:
        q = vecs[n:, k]
        kind, _ = classify(energy_fractions(M, q), f[k])
        freqs.append(float(f[k]))
        kinds.append(kind)
        whirl.append(whirl_of(M, q, kind, spin))
    return CampbellPoint(float(rad_s_to_rpm(spin)), tuple(freqs), tuple(whirl), tuple(kinds))


def _check_speeds(speeds) -> np.ndarray:
    w = np.asarray(speeds, float).ravel()
    bad = [f"speed = {float(x)!r} rad/s: must be a finite number >= 0" for x in w
           if not (np.isfinite(x) and x >= 0)]
    if bad or not len(w):
        raise WheelsetError(bad or ["speeds: at least one speed is required"], "Campbell diagram")
    return w


def bearing_campbell(matrices: SystemMatrices, speeds, count: int = 20) -> CampbellDiagram:
    """Campbell diagram of the free axle on its bearings (no rail).

    Parameters
    ----------
    matrices : SystemMatrices
        Assembled wheelset.
    speeds : array_like
        Spin speeds ω0 [rad/s], >= 0.
    count : int
        Frequencies kept per speed (lowest first).
    """
    M, G, K = matrices.M, matrices.G, matrices.stiffness()
    n = M.shape[0]
    pts = []
    for w in _check_speeds(speeds):
        lam, vecs = sla.eig(first_order(M, w * G, K))
        pts.append(_point(lam, vecs, M, n, float(w), count))
    return CampbellDiagram(tuple(pts), "bearings")


def mean_rolling_radius(matrices: SystemMatrices) -> float:
    """Mean rolling radius r̄ of the discs [m] (spin ω0 = v/r̄)."""
    return float(np.mean([d.wheel_radius for d in matrices.model.discs]))


def rail_campbell(matrices: SystemMatrices, params, speeds, slip: float = 0.009,
                  count: int = 20) -> CampbellDiagram:
    """Campbell diagram of the wheelset on the rail at slip ``slip`` [1]: at each spin speed
    ω0 [rad/s] the vehicle speed is ``v = ω0·r̄`` (must be >= 1 km/h)."""
    from wheelset_model.rail.poles import solve_poles
    from wheelset_model.rail.terms import MIN_SPEED, OperatingPoint

    w = _check_speeds(speeds)
    r = mean_rolling_radius(matrices)
    low = [f"speed = {rad_s_to_rpm(x):.6g} rpm: on the rail the vehicle speed v = ω0·r̄ must be "
           f">= 1 km/h, i.e. >= {rad_s_to_rpm(MIN_SPEED / r):.6g} rpm" for x in w if x * r < MIN_SPEED]
    if low:
        raise WheelsetError(low, "Campbell diagram")
    pts = []
    for x in w:
        res = solve_poles(matrices, params, OperatingPoint(slip, float(x * r)))
        # oscillating poles only (Im >= |Re|, the paper's rows): at low speed the creep
        # damping f_ij/v makes some elastic branches strongly damped
        ps = sorted((p for p in res.poles if p.kind != "track"
                     and p.imag_hz > RIGID_TOLERANCE_HZ and p.imag_hz >= abs(p.real_hz)),
                    key=lambda p: p.imag_hz)[:count]
        M = matrices.M
        pts.append(CampbellPoint(float(rad_s_to_rpm(x)), tuple(float(p.imag_hz) for p in ps),
                                 tuple(whirl_of(M, p.shape.ravel(), p.kind, float(x)) for p in ps),
                                 tuple(p.kind for p in ps)))
    return CampbellDiagram(tuple(pts), "rail")


__all__ = ["CampbellDiagram", "CampbellPoint", "SUPPORTS", "bearing_campbell",
           "mean_rolling_radius", "rail_campbell", "whirl_of"]
