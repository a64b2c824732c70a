"""Checks of the traction-drive loop at one operating point: closed-loop modes with their
kinds (slip, torsion, bending) and damping, the bending modes against the open loop, and the
loop's stability margins (at the exact crossings of the loop, and with
``control.stability_margins`` on its samples).

Mode kinds come from the share of kinetic energy of each closed-loop eigenvector in the DOF
groups of :func:`wheelset_model.axle.modal.energy_fractions` (the reduced coordinates mapped back
by the Ritz basis); the motor's kinetic energy counts as torsion (it is the drive line's
rotation).  ``open loop`` is the wheelset with the drive mechanics and a constant motor
torque (T_e = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from wheelset_model.axle.modal import _GROUPS, NDOF, classify
from wheelset_model.rail.poles import track_participation
from wheelset_model.analysis.drive_loop import BAND_HZ, TWO_PI, ZERO_POLE, AntiSlipController, LoopPlant

#: A closed-loop bending pole further than this (relative to |λ|) from every open-loop
#: bending pole is not the same mode: it has to meet the damping requirement.
BENDING_MATCH = 0.1


def energy_operators(model) -> dict:
    """Φᵀ·P_g·M·Φ per DOF group g of a :class:`~wheelset_model.rail.linear_model.LinearWheelsetModel`
    (P_g selects the group's DOFs): ``Re(ηᴴ G_g η)`` is the group's share of ``qᴴ M q``.  With
    the track as states a group ``track`` holds its DOFs (after the wheelset's)."""
    na = model.matrices.n_dof
    Phi, M = model.basis, model.full_mass
    local = np.arange(M.shape[0]) % NDOF
    axle = np.arange(M.shape[0]) < na
    ops = {g: Phi.T @ ((np.isin(local, idx) & axle)[:, None] * M) @ Phi
           for g, idx in _GROUPS.items()}
    if M.shape[0] > na:
        ops["track"] = Phi.T @ ((~axle)[:, None] * M) @ Phi
    return ops


def damping_ratio(lam) -> np.ndarray:
    """ζ = −Re λ/|λ| [1] (1 for a decaying real pole, −1 for a growing one)."""
    lam = np.asarray(lam)
    return -lam.real / np.maximum(np.abs(lam), 1e-300)


@dataclass(frozen=True)
class LoopMode:
    """One pole λ [1/s] of the loop with its kind (``rigid`` = slip/rotation, ``torsion``,
    ``bending``, ``axial``) and bending plane."""

    value: complex
    kind: str
    plane: str

    @property
    def damping(self) -> float:
        return float(damping_ratio(self.value))

    @property
    def frequency_hz(self) -> float:
        return float(abs(self.value.imag) / TWO_PI)

    @property
    def name(self) -> str:
        if self.kind == "bending":
            return f"{self.plane} bending {self.frequency_hz:.1f} Hz"
        if self.kind == "rigid":
            return f"slip pole {self.value.real / TWO_PI:+.2f} Hz (real)"
        return f"{self.kind} {self.frequency_hz:.1f} Hz"


def loop_modes(A: np.ndarray, plant: LoopPlant, energy: dict) -> list[LoopMode]:
    """Modes of state matrix ``A`` (plant states first) below :data:`BAND_HZ`, Im λ ≥ 0,
    without the free rotation angle (|λ| < :data:`ZERO_POLE`)."""
    return classified_modes(A, plant.n_wheelset // 2, energy, plant.drive.motor_inertia)


def classified_modes(A: np.ndarray, m: int, energy: dict,
                     motor_inertia: float = 0.0) -> list[LoopMode]:
    """Modes of ``A`` whose first 2m states are the wheelset's ``[η̇; η]`` (then, with
    ``motor_inertia`` [kg·m²] > 0, the motor speed), classified by kinetic energy; with an
    ``energy["track"]`` operator, a mode that lives in the track states (participation above
    ½, more kinetic energy in the track than in the wheelset's vertical DOFs) is ``track``,
    as in :func:`~wheelset_model.rail.poles.track_participation`."""
    track = energy.get("track")
    if track is None:
        lam, V = np.linalg.eig(A)
    else:
        coords = np.abs(np.diag(track)) > 0
        states = np.zeros(A.shape[0], bool)
        states[:2 * m] = np.r_[coords, coords]
        lam, V, share = track_participation(A, states)
    keep = (lam.imag >= -1e-9) & (np.abs(lam) > ZERO_POLE) & (np.abs(lam) < TWO_PI * BAND_HZ)
    out = []
    for k in np.nonzero(keep)[0]:
        eta = V[m:2 * m, k]
        e = {g: float(np.real(np.conj(eta) @ G @ eta)) for g, G in energy.items()}
        e_track = e.pop("track", 0.0)
        if track is not None and share[k] > 0.5 and e_track > e["vertical"]:
            out.append(LoopMode(complex(lam[k]), "track", "vertical"))
            continue
        if motor_inertia:
            e["torsion"] += motor_inertia * abs(V[2 * m, k]) ** 2 / abs(lam[k]) ** 2
        total = sum(e.values()) or 1.0
        kind, plane = classify({g: x / total for g, x in e.items()}, lam[k].imag / TWO_PI)
        out.append(LoopMode(complex(lam[k]), kind, plane))
    return sorted(out, key=lambda md: abs(md.value))


#: Mode kinds the controller must leave alone (their damping must not drop), not raise to the
#: damping requirement: the bending modes.  The track's own poles (kind ``track``, ζ 0.2–0.46
#: open loop) are held to the damping requirement like every other mode: they stand for the
#: track's continuous spectrum, whose damping ratio the controller may move as long as it
#: stays above the requirement (held to "no loss" the design cannot meet its margins at low
#: speed: the left and right tracks' poles at 83.8 and 83.9 Hz, 4 Hz from the torsion, are
#: reached through the lateral creep and gyroscopic coupling, docs/control.md).
PASSIVE_KINDS = ("bending",)


def match_bending(closed: list[LoopMode], open_: list[LoopMode]):
    """Pairs (closed, open) of bending modes (:data:`PASSIVE_KINDS`; nearest by |Δλ|, one to
    one, within :data:`BENDING_MATCH`) and the closed-loop modes that have to meet the damping
    requirement (all others, the track's own poles included)."""
    cb = [md for md in closed if md.kind in PASSIVE_KINDS]
    ob = [md for md in open_ if md.kind in PASSIVE_KINDS]
    pairs = []
    if cb and ob:
        cost = np.abs(np.array([c.value for c in cb])[:, None] - np.array([o.value for o in ob]))
        for i, j in zip(*linear_sum_assignment(cost)):
            if cost[i, j] < BENDING_MATCH * abs(ob[j].value):
                pairs.append((cb[i], ob[j]))
    paired = {id(c) for c, _ in pairs}
    return pairs, [md for md in closed if id(md) not in paired]


def loop_frequencies(plant_poles: np.ndarray, f_min: float = 0.01, f_max: float = 2000.0,
                     n: int = 1500) -> np.ndarray:
    """Angular frequencies [rad/s] for the loop's frequency response: a log grid from
    ``f_min`` to ``f_max`` [Hz], refined within ±4 half-widths of every lightly damped plant
    resonance (the narrow features of the Nyquist plot)."""
    w = [np.logspace(np.log10(TWO_PI * f_min), np.log10(TWO_PI * f_max), n)]
    for lam in plant_poles:
        if TWO_PI * 1.0 < lam.imag < TWO_PI * f_max and abs(lam.real) < 0.3 * lam.imag:
            w.append(lam.imag + abs(lam.real) * np.linspace(-4, 4, 41))
    w = np.unique(np.concatenate(w))
    return w[w > 0]


def loop_response(plant: LoopPlant, controller: AntiSlipController, omega: np.ndarray,
                  P: np.ndarray | None = None) -> np.ndarray:
    """Loop transfer L(jω) = −K(jω)·P(jω) broken at the motor torque (negative-feedback
    convention of ``control.stability_margins``); ``P``: the plant's response at ``omega``
    (:meth:`LoopPlant.frequency_response`) when already known."""
    P = (plant.frequency_response(omega) if P is None else P)[:, :2]
    K = controller.frequency_response(omega, plant.speed, plant.radius)
    return -(K * P).sum(axis=1)


def _dc_gain_margin(L: np.ndarray) -> float | None:
    """The gain margin of the ω → 0 crossing: an unstable slip pole makes L(0) real and
    negative (the loop tolerates a gain *reduction* down to 1/|L(0)|); sampled frequency
    data start above 0 and do not see it."""
    z = L[0]
    return 1.0 / abs(z) if z.real < 0 and abs(z.imag) < 0.05 * abs(z) else None


def margins(L: np.ndarray, omega: np.ndarray) -> tuple[float, float]:
    """``(gain margin [dB], phase margin [deg])`` of the loop from its frequency response with
    ``control.stability_margins`` (all crossings), each the smallest in magnitude: the gain
    margin is |20·log10 g| of the critical gain g nearest to 1 (above or below)."""
    import control

    gm, pm, *_ = control.stability_margins((np.abs(L), np.angle(L, deg=True), omega),
                                           returnall=True)
    gms = [g for g in np.atleast_1d(gm) if np.isfinite(g) and g > 0]
    g0 = _dc_gain_margin(L)
    if g0 is not None:
        gms.append(g0)
    gm_db = min((abs(20 * np.log10(g)) for g in gms), default=np.inf)
    pms = [abs(p) for p in np.atleast_1d(pm) if np.isfinite(p)]
    return float(gm_db), float(min(pms, default=np.inf))


def exact_margins(loop, omega: np.ndarray, L: np.ndarray | None = None) -> tuple[float, float]:
    """The margins of :func:`margins` at the crossings of the exact loop transfer function:
    each crossing (Im L = 0 for the gain margin, |L| = 1 for the phase margin) bracketed
    between two samples of ``omega`` [rad/s] and refined by Brent's method on
    ``loop(ω) = L(jω)`` (a callable on arrays of ω) to round-off; ``L``: its samples when
    already known.  A spline through the samples (``control.stability_margins``, as
    :func:`margins`) is not needed where the loop can be evaluated anywhere."""
    from scipy.optimize import brentq

    L = loop(omega) if L is None else L

    def at(w):
        return loop(np.array([w]))[0]

    def refine(f, k):
        a, b = omega[k], omega[k + 1]
        return at(brentq(f, a, b, xtol=1e-13 * a, rtol=4 * np.finfo(float).eps))

    gms = []
    for k in np.nonzero(np.sign(L.imag[:-1]) != np.sign(L.imag[1:]))[0]:
        z = refine(lambda w: at(w).imag, k)
        if z.real < 0:
            gms.append(1.0 / abs(z.real))
    g0 = _dc_gain_margin(L)
    if g0 is not None:
        gms.append(g0)
    mag = np.abs(L)
    pms = [abs(180.0 - abs(np.angle(refine(lambda w: abs(at(w)) - 1.0, k), deg=True)))
           for k in np.nonzero(np.sign(mag[:-1] - 1) != np.sign(mag[1:] - 1))[0]]
    gm_db = min((abs(20 * np.log10(g)) for g in gms), default=np.inf)
    return float(gm_db), float(min(pms, default=np.inf))


def sampled_margins(L: np.ndarray, omega: np.ndarray) -> tuple[float, float]:
    """The same margins as :func:`margins` by linear interpolation between the samples (fast;
    used inside the design loop, checked against :func:`margins`)."""
    re, im = L.real, L.imag
    sg = np.sign(im)
    k = (sg[:-1] != sg[1:]).nonzero()[0]
    t = im[k] / (im[k] - im[k + 1])
    re_x = re[k] + t * (re[k + 1] - re[k])
    gm_db = np.abs(20 * np.log10(np.abs(re_x[re_x < 0]))).min(initial=np.inf)  # |20 lg 1/g|
    g0 = _dc_gain_margin(L)
    if g0 is not None:
        gm_db = min(gm_db, abs(20 * np.log10(g0)))
    mag = np.abs(L)
    sg = np.sign(mag - 1)
    k = (sg[:-1] != sg[1:]).nonzero()[0]
    t = (1 - mag[k]) / (mag[k + 1] - mag[k])
    z = L[k] + t * (L[k + 1] - L[k])
    pms = np.abs(180.0 - np.abs(np.degrees(np.arctan2(z.imag, z.real))))
    return float(gm_db), float(pms.min(initial=np.inf))
