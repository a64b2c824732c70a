"""Tensor Chebyshev interpolation of matrix-valued functions on a box, with error estimates.

Used by :mod:`wheelset_model.stepping.discretisation` to represent the discretised model as a
function of the operating point and rail condition p = (s0, v, c) (c: ``adhesion_scale``) over
a box ``lo ≤ p ≤ hi``:

    f(p) ≈ Σ_(i,j,k) c_ijk T_i(ŝ) T_j(v̂) T_k(ĉ),        ŝ, v̂, ĉ ∈ [−1, 1]

A coordinate of zero width (held fixed on the box) has one node: the box is then one of
fewer dimensions, and its values are bit for bit those of that lower-dimensional box.

Nodes are Chebyshev–Lobatto points (nested: 3, 5, 9, 17 per direction, values are reused
when a direction is refined).  The coefficients come from a DCT-I along each axis.

Error control, per *group* of entries (a matrix, one output row, one pole branch) with a
tolerance of its own:

* **interpolation error** — estimated from the last two coefficient rows of each direction
  (for an analytic function the coefficients decay geometrically, and the neglected tail is
  below the last computed ones once the decay is visible; the standard a-posteriori
  estimate of Chebyshev technology);  a direction is refined until its estimate is below
  a quarter of the tolerance;
* **truncation** — coefficients whose norms add up to at most a quarter of the tolerance
  are dropped; since |T_k| ≤ 1 on the box this part of the error is bounded rigorously.

The remaining half of the tolerance is left to the caller (low-rank compression of the
coefficients in :mod:`wheelset_model.stepping.discretisation`).

The estimate is checked against direct evaluation at random points of the box in
``tests/test_discretisation.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.fft import dct

from wheelset_model.stepping import kernels

#: Node counts per direction (nested Chebyshev–Lobatto sets).
LEVELS = (5, 9, 17)


def lobatto(n: int) -> np.ndarray:
    """Chebyshev–Lobatto points cos(πk/(n−1)), k = 0…n−1, on [−1, 1] (descending); the
    centre for n = 1 (a direction held fixed)."""
    if n == 1:
        return np.zeros(1)
    return np.cos(np.pi * np.arange(n) / (n - 1))


def chebyshev_coefficients(values: np.ndarray, axis: int) -> np.ndarray:
    """Chebyshev coefficients along ``axis`` of values at :func:`lobatto` points (one node:
    the value itself, the constant T_0)."""
    n = values.shape[axis]
    if n == 1:
        return np.array(values, dtype=float, copy=True)
    c = dct(values, type=1, axis=axis) / (n - 1)
    idx = [slice(None)] * values.ndim
    for k in (0, n - 1):
        idx[axis] = k
        c[tuple(idx)] *= 0.5
    return c


#: Coordinates of a box: s0 [1], v [m/s], adhesion_scale [1].
DIMENSIONS = 3


def tail_norm(norms: np.ndarray, axis: int) -> float:
    """Sum of the last two coefficient rows along ``axis`` of an array of coefficient norms
    on the grid (its first :data:`DIMENSIONS` axes, summed; the largest over any further
    axis): the interpolation error estimate in that direction; 0 for a direction with one
    node (held fixed: nothing to interpolate)."""
    if norms.shape[axis] == 1:
        return 0.0
    return float(np.abs(np.take(norms, [-2, -1], axis=axis)).sum(
        axis=tuple(range(DIMENSIONS))).max())


def grid_coefficients(values: np.ndarray) -> np.ndarray:
    """Tensor Chebyshev coefficients of values on the grid (its first :data:`DIMENSIONS`
    axes)."""
    for axis in range(DIMENSIONS):
        values = chebyshev_coefficients(values, axis)
    return values


@dataclass
class Group:
    """A slice of the flattened function value with its norm weights and tolerance.

    ``weights`` multiply the entries before the Frobenius norm is taken; ``tol`` is absolute
    in that weighted norm.
    """

    name: str
    index: slice
    weights: np.ndarray
    tol: float


class BoxFailed(Exception):
    """The function cannot be resolved on the box with the allowed nodes; ``direction`` is
    the coordinate (0: s0, 1: v, 2: adhesion_scale) that needs more."""

    def __init__(self, message, direction):
        super().__init__(message)
        self.direction = direction


@dataclass
class ChebyshevBox:
    """Interpolant on ``lo ≤ p ≤ hi`` (coordinates s0, v, adhesion_scale).

    Attributes
    ----------
    lo, hi : ndarray (3,)
        Box corners.
    kept : list of (i, j, k)
        Coefficients kept after truncation.
    coef : ndarray (len(kept), L)
        Kept coefficients of the flattened value.
    degree : tuple
        Node counts used per direction.
    estimate : dict
        Group name -> error estimate (interpolation + truncation) in the group's norm.
    nodes : list
        ((s, v, c), value) at every node, row by row (s index outer, c inner).
    """

    lo: np.ndarray
    hi: np.ndarray
    kept: list
    coef: np.ndarray
    degree: tuple
    estimate: dict
    nodes: list

    def __post_init__(self):
        ns, nv, nc = self.degree
        self.kept_flat = np.array([(i * nv + j) * nc + k for i, j, k in self.kept], int)
        lo, hi = self.lo.tolist(), self.hi.tolist()
        self._centre = [0.5 * (a + b) for a, b in zip(lo, hi)]
        self._scale = [0.0 if b == a else 2.0 / (b - a) for a, b in zip(lo, hi)]
        self._lo, self._hi = lo, hi
        #: (centres, then 2/widths) for :func:`~wheelset_model.stepping.kernels.box_basis`
        self.geometry = np.array(self._centre + self._scale)
        self.kept_flat = np.ascontiguousarray(self.kept_flat, np.int64)
        self.coef = np.ascontiguousarray(self.coef)
        #: entries of the value that vary over the box (all, unless :meth:`drop_entries`),
        #: the kept coefficients restricted to them and how many entries each one reaches (for
        #: :func:`~wheelset_model.stepping.kernels.form_on_support`)
        self.support = np.arange(self.coef.shape[1], dtype=np.int64)
        self.support_coef = self.coef
        self.support_lengths = np.full(self.coef.shape[0], self.coef.shape[1], np.int64)

    def drop_entries(self, group: Group, budget: float) -> None:
        """Set to zero the entries of the higher coefficients (all but the mean) that are
        negligible in ``group``'s norm: for each coefficient the smallest weighted entries
        whose norm adds up to at most ``budget``/(number of higher coefficients).  Since
        |T_k| ≤ 1 on the box the interpolant moves by at most ``budget`` in that norm (added
        to :attr:`estimate`).  Entries left with the mean alone are constant over the box:
        :attr:`support` lists the others."""
        c = self.coef.copy()
        higher = c.shape[0] - 1  # 0: the mean alone, nothing varies over the box
        dropped = 0.0
        for k in range(1, c.shape[0]):
            a = (group.weights * c[k, group.index]) ** 2
            order = np.argsort(a)
            n = int(np.searchsorted(np.sqrt(np.cumsum(a[order])), budget / higher, "right"))
            c[k, np.arange(c.shape[1])[group.index][order[:n]]] = 0.0
            dropped += float(np.sqrt(a[order[:n]].sum()))
        self.coef = c
        # entries by the last coefficient they need, deepest first: coefficient k then
        # applies to the first support_lengths[k] entries of the support
        nonzero = c[1:] != 0.0
        depth = (np.where(nonzero.any(axis=0), c.shape[0] - np.argmax(nonzero[::-1], axis=0), 0)
                 if higher else np.zeros(c.shape[1], int))
        order = np.argsort(-depth, kind="stable")
        self.support = np.ascontiguousarray(order[depth[order] > 0], np.int64)
        self.support_coef = np.ascontiguousarray(c[:, self.support])
        self.support_lengths = np.array([len(self.support)] + [
            int(np.sum(depth >= k + 1)) for k in range(1, c.shape[0])], np.int64)
        self.estimate[group.name] += dropped

    @property
    def size(self) -> int:
        """Nodes of the grid (the length of :meth:`basis`)."""
        ns, nv, nc = self.degree
        return ns * nv * nc

    def contains(self, s: float, v: float, c: float = 1.0) -> bool:
        """Whether (s [1], v [m/s], c [1]) lies in the box."""
        lo, hi = self._lo, self._hi
        return lo[0] <= s <= hi[0] and lo[1] <= v <= hi[1] and lo[2] <= c <= hi[2]

    def basis(self, s: float, v: float, c: float = 1.0) -> np.ndarray:
        """T_i(ŝ)·T_j(v̂)·T_k(ĉ) for every node index (i, j, k), flattened row by row
        (T_k(x) = cos(k·arccos x))."""
        out = np.empty(self.size)
        kernels.box_basis(self.geometry, *self.degree, s, v, c, out)
        return out

    def weights(self, s: float, v: float, c: float = 1.0) -> np.ndarray:
        """Weights of the kept coefficients at (s, v, c)."""
        return self.basis(s, v, c)[self.kept_flat]

    def __call__(self, s: float, v: float, c: float = 1.0) -> np.ndarray:
        """The interpolated flattened value at (s, v, c)."""
        return self.weights(s, v, c) @ self.coef



def build_box(evaluate, lo, hi, groups, max_nodes: int = 85) -> ChebyshevBox:
    """Interpolate a function of the operating point and rail condition on a box.

    Refines the direction with the largest error estimate until every group's estimate is
    below a quarter of its tolerance.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(s0, v, c) -> 1-D array`` (the flattened value; s0 [1], v [m/s],
        c = adhesion_scale [1]).
    lo, hi : array_like (3,)
        Box corners (s0, v, c); a coordinate with lo = hi is held fixed (one node).
    groups : list of Group
        Slices of the value with their norm weights and absolute tolerances.
    max_nodes : int
        Largest grid in (s0, v) allowed; a box that varies in c too may have
        ``LEVELS[0]`` (5) times as many nodes.

    Returns
    -------
    ChebyshevBox

    Raises
    ------
    BoxFailed
        When the tolerance needs more nodes (the caller then shrinks the box).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    cache = {}
    # a direction of zero width (the operating point has not moved along it) has one node
    levels = [(1,) if hi[d] == lo[d] else LEVELS for d in range(DIMENSIONS)]
    limit = max_nodes * (LEVELS[0] if len(levels[2]) > 1 and min(map(len, levels[:2])) > 1
                         else 1)

    def value(index, level):
        # index on the finest grid, so nested nodes are evaluated once
        key = tuple(i * (lv[-1] - 1) // max(lv[lev] - 1, 1)
                    for i, lv, lev in zip(index, levels, level))
        if key not in cache:
            p = tuple(0.5 * (lo[d] + hi[d]) + 0.5 * (hi[d] - lo[d])
                      * lobatto(levels[d][level[d]])[index[d]] for d in range(DIMENSIONS))
            cache[key] = (p, evaluate(*p))
        return cache[key]

    level = [0] * DIMENSIONS
    while True:
        shape = tuple(levels[d][level[d]] for d in range(DIMENSIONS))
        if np.prod(shape) > limit:
            raise BoxFailed(f"more than {limit} nodes needed on the box {lo}..{hi}",
                            int(np.argmax(level)))
        nodes = [value(index, level) for index in np.ndindex(*shape)]
        F = np.array([nd[1] for nd in nodes]).reshape(shape + (-1,))
        C = grid_coefficients(F)
        norms = {g.name: np.sqrt(np.sum((C[..., g.index] * g.weights) ** 2, axis=-1))
                 for g in groups}
        tail = [max(tail_norm(nrm, d) / g.tol for g, nrm in zip(groups, norms.values()))
                for d in range(DIMENSIONS)]
        if max(tail) <= 0.25:
            break
        d = int(np.argmax(tail))
        lv = levels[d]
        if level[d] + 1 >= len(lv) or lv[level[d] + 1] * np.prod(shape) // shape[d] > limit:
            raise BoxFailed(f"direction {d} not resolved with {limit} nodes on the box "
                            f"{lo}..{hi}", d)
        level[d] += 1
    kept, estimate = _truncate(norms, groups, shape)
    coef = np.array([C[ijk] for ijk in kept])
    return ChebyshevBox(lo, hi, kept, coef, shape, estimate, nodes)


def _truncate(norms: dict, groups, shape: tuple):
    """``(kept, estimate)``: the coefficient indices needed by some group (the smallest ones
    whose norms add up to at most a quarter of its tolerance dropped; the mean always kept,
    first) and each group's error estimate (interpolation tail plus what was dropped)."""
    keep = np.zeros(shape, bool)
    estimate = {}
    for g in groups:
        nrm = norms[g.name]
        order = np.argsort(nrm, axis=None)
        dropped = np.cumsum(nrm.ravel()[order]) <= 0.25 * g.tol
        need = np.ones(nrm.size, bool)
        need[order[dropped]] = False
        keep |= need.reshape(shape)
        estimate[g.name] = float(max(tail_norm(nrm, d) for d in range(DIMENSIONS))
                                 + nrm[~need.reshape(shape)].sum())
    keep[0, 0, 0] = True  # the mean comes first (callers rely on it)
    return [tuple(int(i) for i in ijk) for ijk in zip(*np.nonzero(keep))], estimate
