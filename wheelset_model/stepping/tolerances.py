"""Tolerances and norms of the interpolated ("fast") discretisation
(:mod:`wheelset_model.stepping.discretisation` explains them)."""

from __future__ import annotations

import numpy as np

DISCRETISATIONS = ("exact", "fast")
#: Relative error of the interpolated step map [Φ Γ] (energy-weighted Frobenius norm).
TOL_STEP = 1e-10
#: Relative error of each interpolated output row [C D y0].
TOL_OUTPUT = 1e-10
#: Absolute error of the interpolated real parts of the rightmost poles [1/s].
TOL_POLE = 1e-7
#: Where a pole branch comes this close to the free rotation's λ = 0 [1/s] the two form a
#: nearly defective pair whose computed eigenvalues split by rounding (±5e-5 1/s measured at
#: the adhesion peak): the poles are then computed exactly.
ZERO_BAND = 1e-3
#: Exactly discretised points and boxes kept per step size.
CACHE_SIZE = 8
#: Initial box half-widths: relative to |s0| (at least MIN_SLIP_WIDTH) and to v.
SLIP_WIDTH, MIN_SLIP_WIDTH, SPEED_WIDTH = 0.0125, 1e-3, 0.005
#: Box half-width in adhesion_scale c relative to c, once c moves from step to step.
SCALE_WIDTH = 0.005
#: A box with width in adhesion_scale is built only when it is expected to serve this many
#: times as many steps as it would have nodes: a node costs an exact step and its share of the
#: fit, a box that must be shrunk first costs more, a clamped one serves fewer steps.
SCALE_BOX_MARGIN = 2.0
#: A box along v alone (s0 still at its first value: a speed sweep) is this many times wider
#: in v: its nodes cost one model evaluation each instead of one per s0 node, and a vehicle
#: that accelerates at 1 m/s² then needs a new box every 0.4 s instead of every 0.1 s
#: (measured: real-time factor 0.84 instead of 1.7 with nonlinear contact, 40 km/h).
SPEED_ONLY_WIDENING = 4.0
#: Halvings of a box before a point is discretised exactly instead.
MAX_SHRINK = 6



def energy_weights(A: np.ndarray) -> np.ndarray:
    """Row weights of the state x = [η̇; η] in which errors are measured.

    Parameters
    ----------
    A : ndarray (n, n)
        State matrix [1/s] of the first-order form ``[[−M⁻¹B, −M⁻¹K], [I, 0]]``.

    Returns
    -------
    ndarray (n,)
        1 on η̇; on η the square root of the column norm of the stiffness block (≈ the Ritz
        frequency [rad/s]: undamped motion is then an isometry).  All ones when A does not
        have the second-order structure.
    """
    n = A.shape[0]
    m = n // 2
    w = np.ones(n)
    if n % 2 == 0 and np.array_equal(A[m:, :m], np.eye(m)) and not A[m:, m:].any():
        w[m:] = np.sqrt(np.maximum(np.linalg.norm(A[:m, m:], axis=0), 1.0))
    return w


def column_weights(M: np.ndarray, w: np.ndarray, n: int) -> np.ndarray:
    """Column weights of a stacked map ``[E | other maps]`` (E: n × n, the state map) with
    row weights ``w``: 1/w on E's columns (the weighted E is ``W E W⁻¹``), unit weighted
    norm for every other column."""
    rest = np.linalg.norm(w[:, None] * M[:, n:], axis=0)
    return np.r_[1.0 / w[:n], 1.0 / np.maximum(rest, 1e-300)]
