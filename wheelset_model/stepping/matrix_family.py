"""A matrix-valued function of the operating point with the ``discretisation`` choice of
:mod:`wheelset_model.stepping.discretisation`: exact at every point, or interpolated over boxes of
operating points with the same error control (used for the substep maps of the nonlinear
contact's exponential integrator, which do not depend on the rail condition: the boxes hold
adhesion_scale fixed)."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from wheelset_model._threads import one_blas_thread
from wheelset_model.stepping.chebyshev import BoxFailed, Group, build_box
from wheelset_model.stepping.discretisation import (CACHE_SIZE, MAX_SHRINK, MIN_SLIP_WIDTH, SLIP_WIDTH, SPEED_WIDTH,
                             TOL_STEP, box_bounds, check_discretisation)


class MatrixFamily:
    """A matrix-valued function of the operating point, ``evaluate(s0, v) -> (r, c)``,
    exact at the first point and at constant inputs, interpolated over boxes once the
    point moves (``fast``), or exact at every point (``exact``); used for the maps of the
    exponential integrator of the nonlinear contact.

    ``row_weights(M)``/``col_weights(M)`` give the norm in which the relative tolerance
    ``TOL_STEP`` holds (as for the step map: energy-weighted).
    """

    def __init__(self, evaluate, method: str, row_weights, col_weights):
        self.evaluate, self.method = evaluate, check_discretisation(method)
        self._row_w, self._col_w = row_weights, col_weights
        self._points: OrderedDict = OrderedDict()
        self._boxes: list = []
        self._widths = None
        self._last = self._buffers = None
        self.boxes_built = 0

    def box_at(self, s0: float, v: float):
        """``(box, buffer, scratch)`` when the value at (s0, v) is interpolated on the box in
        use — ``buffer`` (the value's shape) and ``scratch`` (the box's basis) for a kernel
        that forms it (:func:`~wheelset_model.stepping.kernels.advance_interpolated`) —
        else None (then call the family)."""
        boxes = self._boxes
        if boxes and self._last is not None:
            box, shape = boxes[0]
            if box.contains(s0, v) and (s0, v) not in self._points:
                self._last = (s0, v)
                buffers = self._buffers
                if buffers is None or buffers[0] is not box:  # entries off the support: the mean
                    buffers = self._buffers = (box, box.coef[0].reshape(shape).copy(),
                                               np.empty(box.size))
                return buffers
        return None

    def __call__(self, s0: float, v: float) -> np.ndarray:
        key = (s0, v)
        last, self._last = self._last or key, key
        hit = self._points.get(key)
        if hit is not None:
            return hit
        if self.method == "fast" and self._points:
            for i, (box, shape) in enumerate(self._boxes):
                if box.contains(s0, v):
                    if i:  # the box in use first
                        self._boxes.insert(0, self._boxes.pop(i))
                    return np.dot(box.weights(s0, v), box.coef).reshape(shape)
            with one_blas_thread():  # set-up in a host's process: small matrices
                made = self._new_box(s0, v, last)
            if made is not None:
                box, shape = made
                return (box.weights(s0, v) @ box.coef).reshape(shape)
        with one_blas_thread():
            value = self.evaluate(s0, v)
        self._points[key] = value
        if len(self._points) > CACHE_SIZE:
            self._points.popitem(last=False)
        return value

    def _new_box(self, s0, v, last):
        first = next(iter(self._points.values()))
        rw, cw = self._row_w(first), self._col_w(first)
        tol = TOL_STEP * np.linalg.norm(rw[:, None] * first * cw)
        group = Group("maps", slice(0, first.size), np.outer(rw, cw).ravel(), tol)
        ws, wv = self._widths or (SLIP_WIDTH * max(abs(s0), MIN_SLIP_WIDTH), SPEED_WIDTH * v)
        for _ in range(MAX_SHRINK):
            lo, hi = box_bounds(s0, v, ws, wv, s0 - last[0], v - last[1],
                                next(iter(self._points)))
            try:
                # the maps do not depend on the rail condition: c held at 1 (one node)
                box = build_box(lambda s, vv, _c: self.evaluate(s, vv).ravel(), lo, hi,
                                [group])
            except BoxFailed as exc:
                ws, wv = (0.5 * ws, wv) if exc.direction == 0 else (ws, 0.5 * wv)
                continue
            # the half of the tolerance the box leaves to its user: half of it for entries
            # too small to matter (the kernel then forms only the entries that vary)
            box.drop_entries(group, 0.25 * tol)
            self._widths = (ws, wv)
            self._boxes.insert(0, (box, first.shape))
            del self._boxes[CACHE_SIZE:]
            self.boxes_built += 1
            return box, first.shape
        return None
