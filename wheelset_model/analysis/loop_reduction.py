"""Modal reduction of the loop plant for the design's search: the poles that matter to the
requirements at a fraction of the cost.

The design's score (:meth:`~wheelset_model.analysis.antislip.LoopPoint.score`) needs only
the closed-loop poles below :data:`~wheelset_model.analysis.drive_loop.BAND_HZ`, but the
plant (:class:`~wheelset_model.analysis.drive_loop.LoopPlant`, 70 states) carries contact and
high axle modes up to 1.7e5 Hz; the eigenvalues of the full closed loop were two thirds of
the design's time.  Here the plant is cut to the modes that can move a pole in the band:

* the plant in its real modal form: a 2 × 2 block ``[[a, b], [−b, a]]`` per complex pair
  ``a ± ib`` (basis ``[Re v, Im v]``), a 1 × 1 block per real pole;
* a mode is kept when it lies in the band (|λ| < 1.15 · 2π · BAND_HZ) or when its static
  correction is not exact enough there: with residues ``R_ik`` (T_e → output i) the error of
  replacing ``R_ik/(s − λ_k)`` by its value at ``s = 0``, ``−R_ik/λ_k``, is
  ``|R_ik|·|s| / (|λ_k|·|s − λ_k|)``; it is taken at its largest over ``|s| ≤`` 1.15 · 2π ·
  BAND_HZ on three rays of the s-plane (the imaginary axis, 135° and the negative real
  axis), relative to the largest ``|P_i(jω)|`` there, and a mode is dropped only below
  ``tolerance`` (default 1e-7) for both outputs;
* the dropped modes enter as their exact static response (a feed-through
  ``D = −C_h A_h⁻¹ B_h``), so the plant's steady state is kept exactly.

On the default grid this keeps 29–42 of the 70 states (median 31); over 21 of its points and
ten controllers around the designed one, the closed-loop poles in the band agree with the full
closed loop's to 2e-6 (relative) and the design's score to 3e-6 (tested on three points).  The
search alone uses it: the final check of every grid point runs on the full closed loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wheelset_model.analysis.drive_loop import BAND_HZ, TWO_PI, ZERO_POLE, LoopPlant

#: Modes up to this multiple of the band's edge are always kept [1].
BAND_MARGIN = 1.15

#: Relative error of a dropped mode's static correction in the band (see the module) [1].
TOLERANCE = 1e-7


@dataclass(frozen=True)
class ReducedPlant:
    """``ẋ = A x + B u``, ``y = C x + D u``: T_e [N·m] → Δs [1], w_L [m] (real modal form).

    ``kept``: the plant poles kept [1/s]; ``n_full``: the plant's states.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    kept: np.ndarray
    n_full: int

    def closed_loop(self, matrices) -> np.ndarray:
        """State matrix with the controller ``matrices`` ``(A, B, C, D)`` (of
        :meth:`~.drive_loop.AntiSlipController.matrices` at this point's speed and radius)
        closing T_e = K(s)·y, its states appended, the two feed-throughs solved exactly."""
        Ac, Bc, Cc, Dc = matrices
        g = 1.0 / (1.0 - float((Dc @ self.D)[0, 0]))
        N, m = self.A.shape[0], Ac.shape[0]
        BD = g * self.B @ Dc                    # u = g (Cc xc + Dc C x)
        BcD = Bc @ self.D
        A = np.empty((N + m, N + m))
        A[:N, :N] = self.A + BD @ self.C
        A[:N, N:] = g * self.B @ Cc
        A[N:, :N] = Bc @ self.C + BcD @ (g * Dc @ self.C)
        A[N:, N:] = Ac + g * BcD @ Cc
        return A


def _real_basis(lam: np.ndarray, V: np.ndarray):
    """``(T, which)``: the real modal basis (columns ``Re v, Im v`` per pair, Im λ > 0 first,
    ``v`` per real pole) and, per basis column, the index of a pole in ``lam`` (a pair's two
    columns: the pair's two poles)."""
    cols, which = [], []
    i = 0
    while i < len(lam):
        if lam[i].imag != 0.0:  # LAPACK: a pair is consecutive, Im > 0 first
            cols += [V[:, i].real, V[:, i].imag]
            which += [i, i + 1]
            i += 2
        else:
            cols.append(V[:, i].real)
            which.append(i)
            i += 1
    return np.column_stack(cols), np.array(which)


def _static_error(lam: np.ndarray, R: np.ndarray, edge: float) -> np.ndarray:
    """Per pole: the largest relative error of its static correction for |s| ≤ ``edge``
    [rad/s] on three rays (module docstring); ``R``: residues (outputs × poles)."""
    r = np.linspace(0.0, edge, 200)[1:]
    s = np.concatenate([r * np.exp(1j * a) for a in (np.pi / 2, 3 * np.pi / 4, np.pi)])
    with np.errstate(divide="ignore", invalid="ignore"):
        P = np.abs(R @ (1.0 / (s[None, :] - lam[:, None])))[:, : len(r)]   # jω: outputs × r
        scale = np.maximum(P.max(axis=1), 1e-300)
        gain = np.abs(s)[None, :] / (np.abs(lam)[:, None] * np.abs(s[None, :] - lam[:, None]))
        err = (np.abs(R)[:, :, None] * gain[None]).max(axis=2) / scale[:, None]
    return np.nan_to_num(err, nan=np.inf).max(axis=0)


def reduce_plant(plant: LoopPlant, tolerance: float = TOLERANCE, modal=None) -> ReducedPlant:
    """The plant cut to the modes that matter in the band (module docstring).

    Parameters
    ----------
    plant : LoopPlant
    tolerance : float
        Largest relative error of a dropped mode's static correction [1], > 0.
    modal : tuple, optional
        ``(λ, V)`` of ``plant.A`` when already known (``numpy.linalg.eig``).
    """
    if not (tolerance > 0):
        raise ValueError(f"tolerance = {tolerance!r}: must be > 0")
    A, B, C = plant.A, plant.B, plant.C[:2]
    lam, V = modal if modal is not None else np.linalg.eig(A)
    R = (C @ V) * np.linalg.solve(V, B[:, 0])[None, :]
    edge = BAND_MARGIN * TWO_PI * BAND_HZ
    keep_pole = (np.abs(lam) < edge) | (np.abs(lam) < ZERO_POLE)
    keep_pole |= _static_error(lam, R, edge) >= tolerance
    T, which = _real_basis(lam, V)
    first = np.where(lam[which].imag < 0, which - 1, which)  # a pair is kept or dropped whole
    keep = keep_pole[first] | keep_pole[np.where(lam[first].imag > 0, first + 1, first)]
    W = np.linalg.inv(T)
    Tk, Th, Wk, Wh = T[:, keep], T[:, ~keep], W[keep], W[~keep]
    D = -(C @ Th) @ np.linalg.solve(Wh @ A @ Th, Wh @ B) if (~keep).any() else np.zeros((2, 1))
    kept = lam[which[keep]]
    return ReducedPlant(Wk @ A @ Tk, Wk @ B, C @ Tk, D, kept, A.shape[0])
