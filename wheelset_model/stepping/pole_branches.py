"""Real parts of the rightmost pole branches of the state matrix over a box of operating points,
interpolated on the box's Chebyshev grid (used by :mod:`wheelset_model.stepping.discretisation` for
``max_pole_real`` and ``stable``)."""

from __future__ import annotations

import numpy as np

from wheelset_model.stepping.chebyshev import DIMENSIONS, grid_coefficients, tail_norm


class PoleBranches:
    """Real parts of the pole branches that can be the rightmost in a box, matched from
    node to node and interpolated on the box's grid; ``ok`` is False when the matching or
    the interpolation cannot be trusted (then the poles are computed exactly).

    An eigenvalue at the origin at every node (the free rotation: λ = 0 up to rounding) is
    taken out of the matching as the constant branch 0 (``zero``): the slip pole crosses it
    at the adhesion peak, where nearest-neighbour matching could not tell the two apart.
    """

    def __init__(self, box, eigs, tol: float):
        shape = box.degree
        self.ok = False
        scales = [float(np.abs(lam).max()) for lam in eigs]
        eigs, self.zero = _without_structural_zero(eigs, scales)
        half = [np.sort_complex(lam[lam.imag >= 0]) for lam in eigs]
        self.thr_lo = 1e-10 * max(0.5 * min(scales), 1.0)
        self.thr_hi = 1e-10 * max(2.0 * max(scales), 1.0)
        if len({len(h) for h in half}) != 1:
            return
        grid = np.array(half).reshape(shape + (len(half[0]),))  # nodes in the box's order
        matched = _match_grid(grid)
        if matched is None:
            return
        re = matched.real
        grid_axes = tuple(range(DIMENSIONS))
        node_max = re.max(axis=DIMENSIONS, keepdims=True)
        spread = np.zeros(re.shape[DIMENSIONS])
        for ax in grid_axes:
            if re.shape[ax] > 1:
                spread = np.maximum(spread, np.abs(np.diff(re, axis=ax)).max(axis=grid_axes))
        margin = np.maximum(1.0, 0.05 * np.abs(node_max))
        cand = np.nonzero(((re + spread) >= node_max - margin).any(axis=grid_axes))[0]
        C = grid_coefficients(re[..., cand])
        tail = max(tail_norm(C, ax) for ax in grid_axes)
        self.estimate = float(tail)
        if tail > tol:
            return
        self.coef = C.reshape(box.size, len(cand))
        self.ok = True


def _without_structural_zero(eigs, scales):
    """(eigenvalues without the one at the origin, True) when every node has exactly one
    eigenvalue within rounding of 0 (|λ| ≤ 1e-9·max|λ|, the next one at least 100 times
    farther); else (eigs, False)."""
    out = []
    for lam, scale in zip(eigs, scales):
        order = np.argsort(np.abs(lam))
        near, nxt = np.abs(lam[order[0]]), np.abs(lam[order[1]])
        if not (near <= 1e-9 * scale and nxt >= 100.0 * near + 1e-12):
            return eigs, False
        out.append(np.delete(lam, order[0]))
    return out, True


def _towards(index, centre):
    """The grid neighbour of ``index`` one step nearer ``centre``: along the first coordinate
    that differs from the centre's."""
    for d, (i, c) in enumerate(zip(index, centre)):
        if i != c:
            return index[:d] + (i + (1 if i < c else -1),) + index[d + 1:]
    return index


def _match_grid(grid):
    """Order the eigenvalues of every node like those of its neighbour towards the centre
    (nearest assignment); None when an assignment is not clear-cut."""
    from scipy.optimize import linear_sum_assignment

    shape = grid.shape[:DIMENSIONS]
    out = grid.copy()
    centre = tuple(n // 2 for n in shape)
    order = sorted(np.ndindex(*shape),
                   key=lambda ijk: sum(abs(i - c) for i, c in zip(ijk, centre)))
    for index in order[1:]:
        ref = out[_towards(index, centre)]
        cost = np.abs(ref[:, None] - grid[index][None, :])
        rows, cols = linear_sum_assignment(cost)
        d = cost[rows, cols]
        # the assigned eigenvalue must be clearly the nearest one
        second = np.sort(cost, axis=1)[:, 1] if cost.shape[1] > 1 else np.inf
        if np.any(d > 0.5 * second + 1e-9 * np.abs(ref)):
            return None
        out[index + (rows,)] = grid[index][cols]
    return out
