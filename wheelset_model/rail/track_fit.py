"""A passive network of a few coordinates fitted to the track's dynamic stiffness at the wheel.

The projection of :mod:`~wheelset_model.rail.track_states` is passive by construction but
needs many coordinates (11 for the default track to reach 0.3 %): a Galerkin projection
matches the response only at its sample frequencies.  Here the matrices themselves are the
unknowns.  With lower-triangular factors,

    M = L_M L_Mᵀ,   C = L_C L_Cᵀ,   K = L_K L_Kᵀ,

every candidate is symmetric positive semi-definite, hence a passive and stable mechanical
system (the mean power a harmonic force puts in is ½ω²·qᴴCq ≥ 0), whatever the optimiser does.
Nonlinear least squares (Levenberg–Marquardt) fits the relative error of the dynamic
stiffness in series with the Hertz spring, K_w(iω) = [1/k_H + 1/K_T(iω)]⁻¹, on a log grid of
the band, plus its static value; the start is a projection of the finite elements, in
coordinates where its interior is modal (unit modal mass), so that every factor entry has a
scale near one.  Coordinate 0 stays the rail deflection under the wheel (the force acts
there and the condensed stiffness is taken there).  Finally K is scaled so that the static
stiffness is the closed form's exactly.

All units SI: [kg], [N·s/m], [N/m], frequencies [Hz].
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.optimize as so

from wheelset_model.rail.track import in_series

#: Weight of the static stiffness's relative error beside each frequency's [1].
STATIC_WEIGHT = 10.0
#: Function evaluations allowed to one fit (each a few hundred r × r solves).
MAX_EVALUATIONS = 600


def condensed_stiffness(M, C, K, freqs_hz) -> np.ndarray:
    """Dynamic stiffness at coordinate 0, 1/[D(iω)⁻¹]_00 with D = K + iωC − ω²M [N/m]."""
    w = 2 * np.pi * np.atleast_1d(np.asarray(freqs_hz, float))[:, None, None]
    rhs = np.zeros((w.shape[0], M.shape[0], 1))
    rhs[:, 0] = 1.0
    return 1.0 / np.linalg.solve(K + 1j * w * C - w * w * M, rhs)[:, 0, 0]


def _modal_start(M, C, K):
    """The start in coordinates (q_0, η): interior fixed-interface modes of unit modal mass."""
    w2, phi = sla.eigh(K[1:, 1:], M[1:, 1:])
    T = sla.block_diag(np.eye(1), phi / np.sqrt(np.einsum("ij,ij->j", phi, M[1:, 1:] @ phi)))
    return tuple(T.T @ X @ T for X in (M, C, K))


def _factor(X):
    """Lower-triangular L with L Lᵀ = X (X symmetric PSD; a round-off floor on the diagonal)."""
    d = np.abs(np.diag(X)).max()
    return np.linalg.cholesky(0.5 * (X + X.T) + 1e-10 * d * np.eye(X.shape[0]))


def fit_network(start, hertz_stiffness: float, freqs_hz, exact_kw, static_kt: float):
    """Fit (M, C, K) to ``exact_kw`` from ``start``; returns ``(M, C, K, max_error)``.

    Parameters
    ----------
    start : (M, C, K)
        Symmetric PSD start [kg, N·s/m, N/m], coordinate 0 the rail under the wheel.
    hertz_stiffness : float
        k_H [N/m].
    freqs_hz, exact_kw : array
        The grid [Hz] and the exact K_w(iω) there [N/m].
    static_kt : float
        The exact static track stiffness K_T(0) [N/m].

    Returns
    -------
    M, C, K : ndarray
        Symmetric PSD; ``K`` scaled to the exact static stiffness.
    max_error : float
        max |K_w − exact| / |exact| on the grid [1]; ``inf`` when the fit's mass matrix is
        singular (a coordinate without mass: no state-space model).
    """
    starts = _modal_start(*start)
    r = starts[0].shape[0]
    il = np.tril_indices(r)
    size = len(il[0])
    scale = [np.sqrt(np.abs(np.diag(X)).max()) for X in starts]
    x0 = np.concatenate([_factor(X)[il] / s for X, s in zip(starts, scale)])
    kw_static = in_series(hertz_stiffness, static_kt)

    def unpack(x):
        out = []
        for k in range(3):
            L = np.zeros((r, r))
            L[il] = x[k * size:(k + 1) * size] * scale[k]
            out.append(L @ L.T)
        return out

    def residual(x):
        M, C, K = unpack(x)
        e = in_series(hertz_stiffness, condensed_stiffness(M, C, K, freqs_hz)) / exact_kw - 1.0
        k0 = 1.0 / np.linalg.solve(K, np.eye(r)[:, 0])[0]
        return np.r_[e.real, e.imag, STATIC_WEIGHT * (in_series(hertz_stiffness, k0)
                                                       / kw_static - 1.0)]

    sol = so.least_squares(residual, x0, method="lm", max_nfev=MAX_EVALUATIONS)
    M, C, K = unpack(sol.x)
    K = K * (static_kt * np.linalg.solve(K, np.eye(r)[:, 0])[0])
    mass = np.linalg.eigvalsh(M)
    if not mass.min() > 1e-9 * mass.max():
        return M, C, K, np.inf
    err = np.abs(in_series(hertz_stiffness, condensed_stiffness(M, C, K, freqs_hz)) / exact_kw - 1)
    return M, C, K, float(err.max())


__all__ = ["condensed_stiffness", "fit_network"]
