"""Poles and stability of the wheelset on the rail (eqs 31–33, Table 2)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from wheelset_model.axle.assembly import SystemMatrices
from wheelset_model.axle.modal import RIGID_TOLERANCE_HZ, classify, energy_fractions, separate_planes
from wheelset_model import published as _published
from wheelset_model.axle.parameters import require_wheels
from wheelset_model.rail.terms import OperatingPoint, RailParameters, contact_constants, contact_terms
from wheelset_model.rail.statespace import first_order, rail_model

TWO_PI = 2.0 * np.pi

#: A real pole is a rigid-body motion when its shape stores less strain energy than a
#: 5 Hz oscillation of the same kinetic energy would (no wheelset mode lies below ~50 Hz).
RIGID_STRAIN_HZ = 5.0

#: Table 2 of the paper (kept importable here; the one source is :mod:`.published`).
TABLE2 = _published.TABLE2


@dataclass(frozen=True)
class Pole:
    """One pole λ, reported like the paper as λ/2π.

    Attributes
    ----------
    real_hz, imag_hz : float
        Re λ / 2π and Im λ / 2π [Hz].
    damping : float
        The paper's damping coefficient −Re/Im for oscillating poles; for real poles
        −sign(Re) (1 decaying, −1 growing, 0 for λ = 0).
    kind : str
        ``rigid``, ``bending``, ``torsion`` or ``axial`` (from the mode shape's energy).
    plane : str
        Bending plane (``vertical``, ``longitudinal``, ``mixed``) or ``-``.
    shape : ndarray
        Displacement part of the eigenvector, n_nodes × 6, complex.
    """

    real_hz: float
    imag_hz: float
    damping: float
    kind: str
    plane: str
    shape: np.ndarray

    @property
    def value(self) -> complex:
        """λ [1/s]."""
        return TWO_PI * complex(self.real_hz, self.imag_hz)

    def to_dict(self) -> dict:
        return {"real_hz": float(self.real_hz), "imag_hz": float(self.imag_hz),
                "damping": float(self.damping), "kind": self.kind, "plane": self.plane}


@dataclass(frozen=True)
class PoleResult:
    """Poles at one operating point, upper half-plane, ordered by Im then |Re|.

    ``stable`` is true when no pole has Re λ > :data:`STABILITY_TOLERANCE` ·
    max |λ| (the free rotation λ = 0 is marginal, not unstable).
    """

    poles: tuple[Pole, ...]
    operating_point: OperatingPoint
    preset: str
    max_real: float
    stable: bool
    eigenvalues: np.ndarray

    @property
    def real_poles(self) -> tuple[Pole, ...]:
        """Real rigid-body poles other than λ = 0: the slip (run-away) pole of the free
        rotation under adhesion, which the paper's table does not list."""
        return tuple(p for p in self.poles if p.kind == "rigid" and p.imag_hz == 0
                     and abs(p.value) >= ZERO_POLE)

    def to_dict(self, count: int | None = None) -> dict:
        ps = self.poles if count is None else self.poles[:count]
        return {"preset": self.preset, "s0": self.operating_point.slip,
                "speed_kmh": self.operating_point.speed_kmh,
                "speed_m_s": self.operating_point.speed,
                "poles": [p.to_dict() for p in ps],
                "real_poles": [p.to_dict() for p in self.real_poles],
                "stable": bool(self.stable),
                "max_pole_real": float(self.max_real),
                "max_pole_real_hz": float(self.max_real / TWO_PI)}

    def to_json(self, count: int | None = None) -> str:
        return json.dumps(self.to_dict(count), indent=2)

    def table(self, count: int | None = 8) -> str:
        lines = [f"{'#':>3}  {'Re/2pi [Hz]':>12}  {'Im/2pi [Hz]':>12}  {'damping':>8}  {'kind':<8} plane",
                 "-" * 64]
        for i, p in enumerate(self.poles[:count] if count else self.poles, 1):
            lines.append(f"{i:>3}  {p.real_hz:12.4f}  {p.imag_hz:12.4f}  {p.damping:8.4f}  "
                         f"{p.kind:<8} {p.plane}")
        for p in self.real_poles:
            lines.append(f"real pole (slip, free rotation under adhesion): {p.real_hz:+.4f} Hz")
        lines.append(f"stable: {self.stable}   (max Re λ = {self.max_real:.6g} 1/s)")
        return "\n".join(lines)


#: Poles smaller than this [1/s] are the free rotation λ = 0 (round-off ~1e-7 1/s).
ZERO_POLE = 1e-5

#: Relative tolerance on Re λ (times the spectral radius) below which a pole is marginal.
STABILITY_TOLERANCE = 1e-10


def track_participation(A: np.ndarray, track: np.ndarray):
    """Eigen-decomposition of the state matrix ``A`` and each pole's participation in the
    states ``track`` (boolean mask): Σ_track |l_j r_j| / Σ_all |l_j r_j| over its left and
    right eigenvectors [1] (Pérez-Arriaga et al. 1982).  A pole of the track that only drives
    the wheelset (the normal load's one-way coupling into torsion) participates in it with
    its own states, however far its eigenvector moves the wheelset.

    Returns
    -------
    lam, vecs, share : ndarray
        Eigenvalues [1/s], right eigenvectors (columns), track participation per pole.
    """
    lam, left, vecs = sla.eig(A, left=True)
    p = np.abs(left.conj() * vecs)
    return lam, vecs, p[track].sum(0) / p.sum(0)


def track_states(n: int, n_axle: int) -> np.ndarray:
    """Mask of the track's states in ``[q̇; q]`` of n coordinates, the first ``n_axle`` the
    wheelset's."""
    track = np.arange(n) >= n_axle
    return np.r_[track, track]


def _track_kinetic(M, q, na: int) -> float:
    """Share of the track in the kinetic energy of the track and the wheelset's vertical
    DOFs (v, ψ) of the mode shape ``q`` [1] (0 without track DOFs)."""
    if q.size == na:
        return 0.0
    e = np.real(np.conj(q) * (M @ q))
    vertical = np.isin(np.arange(na) % 6, (1, 5))
    return float(e[na:].sum() / (e[na:].sum() + e[:na][vertical].sum()))


def _pole_list(lam, vecs, M, K, n_dof, n_axle=None, share=None):
    """Classify the upper-half-plane poles and order them like the paper's Table 2: the free
    rotation λ = 0 and the oscillating poles (Im ≥ |Re|) by Im then |Re| (the paper's rows);
    then real rigid-body poles (the slip pole, not in the paper); then strongly damped
    elastic poles (|Re| > Im, the paper lists none), by |λ|; last the track's own poles
    (kind ``track``: participation ``share`` in the track states above ½,
    :func:`track_participation`, and more kinetic energy in the track than in the
    wheelset's vertical motion), by |λ|.  The first ``n_axle`` DOFs are the wheelset's,
    ``K`` its stiffness (n_axle × n_axle)."""
    na = n_dof if n_axle is None else n_axle
    scale = max(np.abs(lam).max(), 1.0)
    keep = np.where(lam.imag >= -1e-9 * scale)[0]
    lam = lam[keep]
    vecs = separate_planes(M, lam, vecs[:, keep], n_dof, tol=1e-7, groups=na)
    share = np.zeros(len(keep)) if share is None else share[keep]
    poles, keys = [], []
    Ma = M[:na, :na]
    for k in range(len(lam)):
        q_all = vecs[n_dof:, k]
        q = q_all[:na]
        l = lam[k]
        if share[k] > 0.5 and _track_kinetic(M, q_all, na) > 0.5:
            im_hz = max(l.imag / TWO_PI, 0.0)
            damping = -l.real / l.imag if l.imag > 0 else float(-np.sign(l.real))
            keys.append((3, 0.0, abs(l)))
            poles.append(Pole(l.real / TWO_PI, im_hz, float(damping), "track", "vertical",
                              q.reshape(-1, 6)))
            continue
        fr = energy_fractions(Ma, q)
        im_hz = l.imag / TWO_PI
        oscillating = abs(im_hz) >= RIGID_TOLERANCE_HZ
        kind, plane = classify(fr, im_hz if oscillating else 0.0)
        if kind == "rigid":
            # a real pole of an elastic mode (overdamped) is not a rigid-body motion
            ratio = np.real(np.vdot(q, K @ q)) / np.real(np.vdot(q, Ma @ q))
            if ratio > (TWO_PI * RIGID_STRAIN_HZ) ** 2:
                kind, plane = classify(fr, 1.0)
        if oscillating:
            damping = -l.real / l.imag
        else:
            damping = float(-np.sign(l.real)) if abs(l.real) > 1e-9 * scale else 0.0
            im_hz = 0.0
        strongly_damped = kind != "rigid" and (not oscillating or abs(l.real) > abs(l.imag))
        if strongly_damped:
            keys.append((2, 0.0, abs(l)))
        elif kind == "rigid" and abs(l) >= ZERO_POLE:  # the slip pole: after the paper's rows
            keys.append((1, 0.0, abs(l)))
        else:
            keys.append((0, round(im_hz, 6), abs(l.real)))
        poles.append(Pole(l.real / TWO_PI, im_hz, float(damping), kind, plane, q.reshape(-1, 6)))
    return [poles[i] for i in sorted(range(len(poles)), key=keys.__getitem__)]


def stability_margin(lam: np.ndarray) -> tuple[float, bool]:
    """Largest Re λ [1/s] and the stable verdict (see :class:`PoleResult`)."""
    mr = float(lam.real.max())
    return mr, bool(mr <= STABILITY_TOLERANCE * max(np.abs(lam).max(), 1.0))


def solve_poles(matrices: SystemMatrices, params: RailParameters, op: OperatingPoint,
                e_factor: complex = 1.0, g_factor: complex = 1.0) -> PoleResult:
    """Poles of eq 32 at one operating point, from the full model.

    Parameters
    ----------
    matrices : SystemMatrices
        Assembled wheelset.
    params : RailParameters
        Contact and damping parameters (a preset from :data:`wheelset_model.rail.terms.PRESETS`).
    op : OperatingPoint
        Slip s0 [1] and speed v [m/s].
    e_factor, g_factor : complex
        Complex-modulus ratios E*/E, G*/G (viscoelastic shaft); 1 for elastic.
    """
    params.check()
    require_wheels(matrices.model)
    constants = contact_constants(matrices, params)
    terms = contact_terms(matrices, params, op, constants)
    M, B, K = rail_model(matrices, params, constants).system(terms, params, e_factor, g_factor)
    lam, vecs, share = track_participation(first_order(M, B, K),
                                           track_states(M.shape[0], matrices.n_dof))
    mr, stable = stability_margin(lam)
    # kinds from the structure's strain energy (shaft and bearings), as in the reduced
    # model: contact terms (creep, the non-symmetric yaw stiffness) are not strain
    Ks = np.real(matrices.stiffness(e_factor, g_factor))
    poles = _pole_list(lam, vecs, M, Ks, M.shape[0], matrices.n_dof, share)
    return PoleResult(tuple(poles), op, params.name, mr, stable, lam)


class ReducedRailModel:
    """The wheelset–rail model projected on its lowest undamped modes, for sweeps.

    Only the contact coefficients, ω0 and the modulus factors change across
    operating points (:class:`~wheelset_model.rail.statespace.AffineModel`), so the
    projection is done once.  Accuracy is checked against the full model in the
    tests and in ``docs/performance.md``.

    Parameters
    ----------
    matrices : SystemMatrices
    params : RailParameters
    modes : int
        Number of undamped modes kept (default 20), enriched with static correction
        shapes (:func:`~wheelset_model.rail.statespace.ritz_basis`).
    """

    def __init__(self, matrices: SystemMatrices, params: RailParameters, modes: int = 20):
        from wheelset_model.rail.statespace import contact_dofs, rail_basis

        params.check()
        require_wheels(matrices.model)
        self.matrices, self.params = matrices, params
        self.constants = c = contact_constants(matrices, params)
        full = rail_model(matrices, params, c)
        self.basis = rail_basis(matrices, modes, contact_dofs(params), c.tracks)
        self.reduced = full.project(self.basis)
        self._M_full = full.M

    def eigenvalues(self, op: OperatingPoint, e_factor=1.0, g_factor=1.0) -> np.ndarray:
        """All eigenvalues λ [1/s] of the reduced model at ``op``."""
        terms = contact_terms(self.matrices, self.params, op, self.constants)
        M, B, K = self.reduced.system(terms, self.params, e_factor, g_factor)
        return sla.eigvals(first_order(M, B, K))

    def max_real(self, op: OperatingPoint, e_factor=1.0, g_factor=1.0) -> float:
        """Largest Re λ [1/s] at ``op``, leaving out the marginal free rotation λ = 0
        (|λ| < :data:`ZERO_POLE`), so that a stable point reads negative."""
        lam = self.eigenvalues(op, e_factor, g_factor)
        return float(lam[np.abs(lam) >= ZERO_POLE].real.max())

    def solve(self, op: OperatingPoint, e_factor=1.0, g_factor=1.0) -> PoleResult:
        """Poles at ``op`` with shapes mapped back to the full DOFs."""
        terms = contact_terms(self.matrices, self.params, op, self.constants)
        M, B, K = self.reduced.system(terms, self.params, e_factor, g_factor)
        tracks = self.constants.tracks or ()
        lam, vecs, share = track_participation(
            first_order(M, B, K), track_states(M.shape[0], M.shape[0] - sum(t.dof for t in tracks)))
        m = M.shape[0]
        Phi = self.basis
        full_vecs = np.vstack([Phi @ vecs[:m], Phi @ vecs[m:]])
        Kfull = self.matrices.stiffness()
        poles = _pole_list(lam, full_vecs, self._M_full, Kfull, Phi.shape[0],
                           self.matrices.n_dof, share)
        mr, stable = stability_margin(lam)
        return PoleResult(tuple(poles), op, self.params.name, mr, stable, lam)
