"""First-order (state-space) form of eq 31 (eqs 32–33) and its affine parameter structure.

Across operating points only the contact coefficients (b11, b22, b23, b33, b_R, k_R,
m_R and the yaw stiffnesses k22, k23), the wheel spin ω0 and the complex-modulus factors
change.  Every matrix of eq 31 is an affine combination of fixed matrices with those
scalars as weights, one weight per wheel (``_i``) where the wheels may differ:

    M̄ = M + Σ_i m_R,i·P_M,i
    B  = a·M_s + b·(e·K_E + g·K_G) + Σ_i Σ_k b_k,i·P_k,i + ω0·G
    K  = e·K_E + g·K_G + K_B + Σ_i (k_R,i·P_K,i + k22,i·P_k22,i + k23,i·P_k23,i) − ω0²·Kd

plus the normal-load coupling μ0·(b_R, k_R)·P_N,i in B, K (non-symmetric).

With the track as states (:mod:`~wheelset_model.rail.track_states`, the default) each wheel's
reduced track is appended after the wheelset's DOFs: its mass and stiffness go into M and
K_B, its damping into ``C_T`` (added to B), k_R is the Hertz spring alone and ``P_K,i``
couples the wheel's v to the rail under it; ``P_N,i`` takes the load through that spring,
ΔN = −k_H (v − y_rail).  Without track states (rigid track, or k_R, b_R, m_R given) the
track DOFs are absent and ``C_T`` is zero.

:class:`AffineModel` keeps those pieces (per-wheel pieces stacked, shape (wheels, n, n)),
full or projected on a modal basis (:meth:`AffineModel.project`), so sweeps and the FMU
rebuild a point cheaply.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import scipy.linalg as sla

from wheelset_model.axle.assembly import SystemMatrices
from wheelset_model.rail.terms import (ContactTerms, OperatingPoint, RailParameters,
                                       adhesion_node_matrix, contact_constants, contact_terms,
                                       normal_load_node_matrix, rayleigh_damping,
                                       yaw_node_matrix)

_DAMPING_KEYS = ("b11", "b22", "b23", "b33", "bR")
_YAW_KEYS = ("k22", "k23")


def _weights(value, wheels: int) -> np.ndarray:
    """Per-wheel weights from a scalar (both wheels alike) or a per-wheel sequence."""
    w = np.broadcast_to(np.asarray(value, float) if np.size(value) else 0.0, (wheels,))
    return np.ascontiguousarray(w)


@dataclass(frozen=True)
class AffineModel:
    """Pieces of eq 31 (see module docstring); square, same size (full or reduced); the
    ``P_*`` pieces are stacked per wheel, shape (wheels, n, n)."""

    M: np.ndarray
    P_M: np.ndarray
    M_s: np.ndarray
    K_E: np.ndarray
    K_G: np.ndarray
    K_B: np.ndarray
    P_K: np.ndarray
    G: np.ndarray
    Kd: np.ndarray
    P_b11: np.ndarray
    P_b22: np.ndarray
    P_b23: np.ndarray
    P_b33: np.ndarray
    P_bR: np.ndarray
    P_k22: np.ndarray
    P_k23: np.ndarray
    P_N: np.ndarray
    C_T: np.ndarray

    @property
    def n(self) -> int:
        return self.M.shape[0]

    @classmethod
    def from_matrices(cls, matrices: SystemMatrices, longitudinal: str = "eq28",
                      tracks: tuple | None = None) -> "AffineModel":
        """Split the assembled model; ``longitudinal`` as in :class:`RailParameters`.  Each
        wheel's pieces use its own rolling radius.  ``tracks``: one
        :class:`~wheelset_model.rail.track_states.TrackRealisation` per wheel (disc order),
        appended as DOFs (:func:`track_dofs`), or ``None``."""
        na = matrices.n_dof
        rail = track_dofs(matrices, tracks)
        n = na + sum(t.dof for t in tracks) if tracks else na
        nodes = matrices.mesh.disc_nodes
        w = len(nodes)
        keys = _DAMPING_KEYS + _YAW_KEYS + ("M", "K", "N")
        unit = {k: np.zeros((w, n, n)) for k in keys}
        for i, (d, node) in enumerate(zip(matrices.model.discs, nodes)):
            sl = slice(6 * node, 6 * node + 6)
            for k in _DAMPING_KEYS:
                args = {kk: (1.0 if kk == k else 0.0) for kk in _DAMPING_KEYS}
                unit[k][i, sl, sl] += adhesion_node_matrix(**args, r=d.wheel_radius,
                                                           longitudinal=longitudinal)
            unit["k22"][i, sl, sl] += yaw_node_matrix(1.0, 0.0, d.wheel_radius)
            unit["k23"][i, sl, sl] += yaw_node_matrix(0.0, 1.0, d.wheel_radius)
            PN = normal_load_node_matrix(d.wheel_radius, longitudinal)
            unit["N"][i, sl, sl] += PN
            v = 6 * node + 1
            unit["M"][i, v, v] += 1.0
            unit["K"][i, v, v] += 1.0
            if rail:  # the Hertz spring between the wheel and the rail under it
                r = rail[i]
                unit["K"][i, r, r] += 1.0
                unit["K"][i, v, r] -= 1.0
                unit["K"][i, r, v] -= 1.0
                unit["N"][i, sl, r] -= PN[:, 1]
        pad = lambda X: _padded(X, n)  # noqa: E731
        M, K_B, C_T = pad(matrices.M), pad(matrices.K_B), np.zeros((n, n))
        for t, r in zip(tracks or (), rail):
            blk = slice(r, r + t.dof)
            M[blk, blk], K_B[blk, blk], C_T[blk, blk] = t.M, t.K, t.C
        return cls(M=M, M_s=pad(matrices.M_shaft), K_E=pad(matrices.K_E), K_G=pad(matrices.K_G),
                   K_B=K_B, G=pad(matrices.G), Kd=pad(matrices.Kd), C_T=C_T,
                   **{f"P_{k}": unit[k] for k in keys})

    def project(self, basis: np.ndarray) -> "AffineModel":
        """Galerkin projection ``Φᵀ X Φ`` of every piece on the columns of ``basis``."""
        return AffineModel(**{f.name: basis.T @ getattr(self, f.name) @ basis
                              for f in fields(self)})

    def _sum(self, name: str, value) -> np.ndarray | None:
        P = getattr(self, f"P_{name}")
        w = _weights(value, P.shape[0])
        return np.tensordot(w, P, axes=1) if w.any() else None

    def system(self, terms: ContactTerms, params: RailParameters,
               e_factor: complex = 1.0, g_factor: complex = 1.0):
        """``(M̄, B, K)`` of eq 31 for the contact ``terms`` and switches of ``params``."""
        Ks = e_factor * self.K_E + g_factor * self.K_G
        M = self.M
        B = rayleigh_damping(self.M_s, Ks, params.rayleigh_a, params.rayleigh_b)
        K = Ks + self.K_B
        for name, target in [("mR", "M"), ("kR", "K"), ("k22", "k22"), ("k23", "k23")]:
            X = self._sum(target, getattr(terms, name))
            if X is not None:
                if target == "M":
                    M = M + X
                else:
                    K = K + X
        for k in _DAMPING_KEYS:
            X = self._sum(k, getattr(terms, k))
            if X is not None:
                B = B + X
        if params.normal_load_coupling and params.vertical and params.longitudinal != "off":
            # ΔT = μ0·ΔN, ΔN = −(k_R v + b_R v̇) (the load through the track; docs/rail.md)
            for name, coef in (("bR", "B"), ("kR", "K")):
                X = self._sum("N", terms.mu0 * np.asarray(getattr(terms, name), float))
                if X is not None:
                    B, K = (B + X, K) if coef == "B" else (B, K + X)
        if self.C_T.any():
            B = B + self.C_T
        if params.gyroscopic:
            B = B + terms.omega0 * self.G
        if params.spin_softening:
            K = K - terms.omega0**2 * self.Kd
        return M, B, K


def _padded(X: np.ndarray, n: int) -> np.ndarray:
    """``X`` in the top-left corner of an n × n zero matrix."""
    out = np.zeros((n, n), X.dtype)
    out[:X.shape[0], :X.shape[1]] = X
    return out


def track_dofs(matrices: SystemMatrices, tracks: tuple | None) -> tuple[int, ...]:
    """Index of the rail DOF under each wheel (the first of its track's DOFs) after the
    wheelset's ``6·nodes`` DOFs; ``()`` without track states."""
    if not tracks:
        return ()
    starts = matrices.n_dof + np.cumsum([0] + [t.dof for t in tracks[:-1]])
    return tuple(int(r) for r in starts)


def first_order(M: np.ndarray, B: np.ndarray, K: np.ndarray) -> np.ndarray:
    """State matrix for ``u = [q̇; q]`` (eqs 32–33): ``u̇ = [[−M⁻¹B, −M⁻¹K], [I, 0]] u``.

    Equivalent to the paper's pencil ``λ S + A`` with S = [[0, M], [M, B]] and
    A = [[−M, 0], [0, K]], but as a standard eigenproblem.
    """
    n = M.shape[0]
    cho = sla.cho_factor(M) if np.isrealobj(M) else None
    solve = (lambda X: sla.cho_solve(cho, X)) if cho else (lambda X: np.linalg.solve(M, X))
    top = -solve(np.hstack([B, K]))
    dtype = np.result_type(top, float)
    A = np.zeros((2 * n, 2 * n), dtype)
    A[:n] = top
    A[n:, :n] = np.eye(n)
    return A


def contact_dofs(params) -> tuple[int, ...]:
    """Local wheel DOFs (0..5 = u, v, w, phi, theta, psi) on which the contact terms of
    ``params`` act (eq 28, the yaw term, and their switches)."""
    dofs = set()
    if params.longitudinal == "eq28":
        dofs |= {2, 3}
    elif params.longitudinal == "torsion":
        dofs |= {3}
    if params.lateral:
        dofs |= {0, 4, 5}
    if params.vertical:
        dofs |= {1}
    return tuple(sorted(dofs))


def ritz_basis(matrices: SystemMatrices, modes: int = 20, static: bool = True,
               wheel_dofs: tuple[int, ...] = tuple(range(6))) -> np.ndarray:
    """M-orthonormal reduction basis: the lowest undamped modes of ``(K_s + K_B, M)``
    enriched with static correction shapes.

    The contact terms act at the wheel nodes and the Rayleigh term ``b·K_s`` leaves
    out the (very stiff) bearings, so both couple the kept modes to high ones; plain
    modal truncation converges slowly (1.5e-5 relative on the Table 2 poles even
    with 80 modes).  Adding the static deformation shapes for unit loads on every
    wheel DOF and on the bearing DOFs (u, v, w), then a Rayleigh–Ritz step, gives
    1e-7 with 20 modes (``docs/performance.md``).

    Parameters
    ----------
    matrices : SystemMatrices
    modes : int
        Number of undamped modes.
    static : bool
        Add the static correction shapes.
    wheel_dofs : tuple of int
        Local wheel DOFs that get a static shape (default all six; :func:`contact_dofs`
        gives the ones a contact model acts on).

    Returns
    -------
    ndarray, shape (n_dof, modes [+ 6·wheels + 3·bearings])
        Columns M-orthonormal, ordered by Ritz frequency.
    """
    K = matrices.K_E + matrices.K_G + matrices.K_B
    M = matrices.M
    n = M.shape[0]
    modes = min(modes, n)
    _, Phi = sla.eigh(K, M, subset_by_index=[0, modes - 1])
    if not static or modes == n:
        return Phi
    mesh = matrices.mesh
    dofs = [6 * j + k for j in mesh.disc_nodes for k in wheel_dofs]
    dofs += [6 * j + k for j in mesh.bearing_nodes for k in range(3)]
    F = np.zeros((n, len(dofs)))
    F[dofs, np.arange(len(dofs))] = 1.0
    # small mass shift: K is singular (free rotation); the shift only regularises
    shift = (2 * np.pi * 1.0) ** 2
    X = sla.solve(K + shift * M, F, assume_a="pos")
    X -= Phi @ (Phi.T @ (M @ X))
    Bm = np.hstack([Phi, X])
    _, V = sla.eigh(Bm.T @ K @ Bm, Bm.T @ M @ Bm)
    return Bm @ V


def rail_basis(matrices: SystemMatrices, modes: int, wheel_dofs: tuple[int, ...],
               tracks: tuple | None) -> np.ndarray:
    """:func:`ritz_basis` of the wheelset, and with track states each track's own undamped
    modes (all of them: the realisation is already reduced), block-diagonal; M-orthonormal."""
    Phi = ritz_basis(matrices, modes, wheel_dofs=wheel_dofs)
    if not tracks:
        return Phi
    return sla.block_diag(Phi, *(sla.eigh(t.K, t.M)[1] for t in tracks))


def rail_model(matrices: SystemMatrices, params: RailParameters, constants=None) -> AffineModel:
    """The full-size :class:`AffineModel` of ``params`` (track states when the contact
    constants have them, :func:`~wheelset_model.rail.terms.contact_constants`)."""
    c = contact_constants(matrices, params) if constants is None else constants
    return AffineModel.from_matrices(matrices, params.longitudinal, c.tracks)


def second_order_system(matrices: SystemMatrices, params: RailParameters, op: OperatingPoint,
                        e_factor: complex = 1.0, g_factor: complex = 1.0):
    """Matrices ``(M̄, B, K, terms)`` of eq 31 at ``op`` (full size, track DOFs after the
    wheelset's when the track is carried as states).

    ``B = B_ad + B_s + C_T (+ ω0 G)``, ``K = K_s + K_B + k_R (+ K_yaw) (− ω0² Kd)``;
    ``e_factor``, ``g_factor`` are complex-modulus ratios E*/E, G*/G (eq 6); the Rayleigh term
    uses the same complex shaft stiffness.
    """
    params.check()
    constants = contact_constants(matrices, params)
    terms = contact_terms(matrices, params, op, constants)
    M, B, K = rail_model(matrices, params, constants).system(terms, params, e_factor, g_factor)
    return M, B, K, terms
