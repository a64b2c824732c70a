"""Discretised models for time stepping: exactly at every operating point, or interpolated.

Two methods (the FMU parameter ``discretisation``):

``exact``
    Every new operating point (s0, v) costs one matrix exponential of the reduced model
    (:func:`~wheelset_model.rail.linear_model.discretise`) and, when the pole outputs are read,
    one dense eigen-solution.  A cache of 8 points makes constant inputs cheap.
``fast`` (default)
    The first operating point is discretised exactly as above.  When the operating point
    moves, a *box* around the new point is built once: the discretised model — step map
    [Φ Γ], output map [C D y0], the real parts of the rightmost pole branches — is
    evaluated exactly at Chebyshev–Lobatto nodes of the box and represented by its tensor
    Chebyshev series in (s0, v) (:mod:`wheelset_model.stepping.chebyshev`), with a-posteriori error
    control: the series is refined until its estimated error is below ``TOL_STEP``
    (relative, in the energy-weighted norm of the step map), ``TOL_OUTPUT`` (relative, per
    output row) and ``TOL_POLE`` (absolute, 1/s).  Every later step inside the box costs a
    few matrix–vector products.  ``stable`` is decided from the interpolated
    ``max_pole_real`` only when the estimate cannot change the decision; otherwise (near
    the stability boundary) the poles are computed exactly at that step.

The rail condition ``adhesion_scale`` c (μ(s, v) times c) is a third coordinate of the boxes,
handled like s0 and v: while c is held a box has no width in it (one node: the box is the
(s0, v) box at that c, bit for bit); once c moves from step to step a box has width in c too,
when it pays: a box that varies in c has at least five times the nodes of one that does not
(each node one exact discretisation and eigen-solution), so it is built only when the point
moves slowly enough — in c, and in s0 and v, which leave the box as well — for the box to
serve :data:`SCALE_BOX_MARGIN` times as many steps as it would have nodes (estimated from the
node counts per direction of the last boxes, 5 before any; the widths those of the last box).
Otherwise the point is discretised exactly, as a new point of ``exact`` is: a jump of c (a wet
patch met at one step) and a fast ramp cost one exact discretisation per step, a slow drift of
the whole point a box now and then.  While c moves, s0 or v that did not move at this step
get no width (one node: a box over c alone costs 5 nodes, not 405).

Nothing here knows which entries depend on the operating point: the boxes are built from
the model's own :meth:`~wheelset_model.rail.linear_model.LinearWheelsetModel.at`, so any change
of the physics (new terms, new states) is picked up.  A viscoelastic shaft (A > 0) is
always discretised exactly (its realisation is not smooth in (s0, v): spectral matching).
Measurements and the choice of this method: ``docs/performance.md``.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import scipy.linalg as sla

from wheelset_model._threads import one_blas_thread
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.adhesion import MAX_ADHESION_SCALE
from wheelset_model.rail.linear_model import discretise
from wheelset_model.rail.terms import MIN_SPEED
from wheelset_model.stepping.chebyshev import LEVELS, BoxFailed
from wheelset_model.stepping.step_maps import NO_GEOMETRY, BoxStep, ExactStep, LinearBox
from wheelset_model.stepping.tolerances import (CACHE_SIZE, DISCRETISATIONS, MAX_SHRINK,
                                                MIN_SLIP_WIDTH, SCALE_BOX_MARGIN, SCALE_WIDTH,
                                                SLIP_WIDTH,
                                                SPEED_ONLY_WIDENING, SPEED_WIDTH, TOL_OUTPUT,
                                                TOL_POLE, TOL_STEP, ZERO_BAND, column_weights,
                                                energy_weights)

#: the discretised models and tolerances live in step_maps / tolerances; named here too
__all__ = ["BoxStep", "CACHE_SIZE", "DISCRETISATIONS", "Discretiser", "ExactStep", "LinearBox",
           "MAX_SHRINK", "MIN_SLIP_WIDTH", "NO_GEOMETRY", "SCALE_BOX_MARGIN", "SCALE_WIDTH", "SLIP_WIDTH",
           "SPEED_WIDTH",
           "TOL_OUTPUT", "TOL_POLE", "TOL_STEP", "ZERO_BAND", "box_bounds",
           "check_discretisation", "column_weights", "energy_weights"]


def check_discretisation(name: str) -> str:
    """``name`` when it is one of :data:`DISCRETISATIONS`.

    Raises
    ------
    WheelsetError
        Naming the value and the allowed ones.
    """
    if name not in DISCRETISATIONS:
        raise WheelsetError([f"discretisation = {name!r}: must be one of {DISCRETISATIONS}"],
                            "discretisation")
    return name


class Discretiser:
    """Discretised models of a :class:`~wheelset_model.rail.linear_model.LinearWheelsetModel` by
    operating point and step size, ``exact`` or ``fast`` (module docstring).

    Attributes
    ----------
    boxes_built, exact_points : int
        Counters (for benchmarks and tests).
    """

    def __init__(self, model, method: str = "fast"):
        self.model, self.method = model, check_discretisation(method)
        self._points: OrderedDict = OrderedDict()
        self._boxes: dict = {}
        self._widths = {}
        self._degrees = {}  # nodes per direction of the last boxes that varied in it
        self._last = {}
        self._origin = None  # the first operating point (box_bounds)
        self.boxes_built = self.exact_points = 0

    def step_map(self, s0: float, v: float, A: float, h: float, c: float = 1.0):
        """The discretised model at an operating point.

        Parameters
        ----------
        s0, v, A : float
            Slip [1], speed [m/s], viscosity [1].
        h : float
            Step [s].
        c : float
            Rail condition adhesion_scale [1] (μ(s, v) times c).

        Returns
        -------
        ExactStep or BoxStep
            ``advance(x, u) -> (x, y)``, ``output(x, u) -> y``, ``max_real`` [1/s],
            ``stable``.

        Raises
        ------
        WheelsetError
            For an invalid operating point (from the model).
        """
        key = (s0, v, A, h, c)
        last = self._last.get(h) or (s0, v, c)
        moved = c != last[2]  # the rail condition changed at this step
        self._last[h] = (s0, v, c)
        if self._origin is None:
            self._origin = (s0, v)
        hit = self._points.get(key)
        if hit is not None:
            self._points.move_to_end(key)
            return hit
        if self.method == "fast" and A == 0.0:
            boxes = self._boxes.get(h)
            if boxes is not None:  # a second point: interpolate
                for i, lb in enumerate(boxes):
                    if lb.box.contains(s0, v, c):
                        if i:  # the box in use first
                            boxes.insert(0, boxes.pop(i))
                        return BoxStep(lb, s0, v, c)
                if not moved or self._scale_box_pays(h, (s0, v, c), last):
                    with one_blas_thread():  # set-up in a host's process: small matrices
                        lb = self._new_box(s0, v, c, h, last, moved)
                    if lb is not None:
                        return BoxStep(lb, s0, v, c)
            else:
                self._boxes[h] = []
        with one_blas_thread():
            step = ExactStep(self.model.with_adhesion_scale(c).at(s0, v, A), h)
        self.exact_points += 1
        self._points[key] = step
        if len(self._points) > CACHE_SIZE:
            self._points.popitem(last=False)
        return step

    def _widths_at(self, h: float, s0: float, v: float) -> tuple:
        """Half-widths (s0 [1], v [m/s], adhesion_scale relative to it) of the next box of
        step h: those of the last box built (halved where it needed), else the initial ones."""
        return self._widths.get(h, (SLIP_WIDTH * max(abs(s0), MIN_SLIP_WIDTH), SPEED_WIDTH * v,
                                    SCALE_WIDTH))

    def _scale_box_pays(self, h: float, point: tuple, last: tuple) -> bool:
        """Whether a box with width in adhesion_scale, built now, would serve
        :data:`SCALE_BOX_MARGIN` times as many steps as it would have nodes, were (s0, v, c)
        to move on at their last rates: the box is left once any coordinate leaves it
        (module docstring)."""
        ws, wv, wc = self._widths_at(h, point[0], point[1])
        ahead = (1.8 * ws, 1.8 * wv, 1.8 * wc * point[2])  # the box is shifted 0.8 widths
        moving = [p != q for p, q in zip(point, last)]
        served = min((a / abs(p - q) for a, p, q, m in zip(ahead, point, last, moving) if m),
                     default=math.inf)
        degrees = self._degrees.get(h, (LEVELS[0],) * 3)
        nodes = math.prod(n for n, m in zip(degrees, moving) if m)
        return served >= SCALE_BOX_MARGIN * nodes

    def _new_box(self, s0, v, c, h, last, moved):
        self.model.with_adhesion_scale(c).at(s0, v, 0.0)  # validates the point (raises)
        ws, wv, wc = self._widths_at(h, s0, v)
        evaluations = {}

        def evaluate(s, vv, cc):
            hit = evaluations.get((s, vv, cc))
            if hit is None:
                om = self.model.with_adhesion_scale(cc).at(s, vv, 0.0)  # a light copy
                Phi, Gam = discretise(om.A, om.B, h)
                flat = np.concatenate([np.hstack([Phi, Gam]).ravel(),
                                       np.hstack([om.C, om.D, om.y0[:, None]]).ravel()])
                hit = evaluations[(s, vv, cc)] = (flat, (Phi, Gam), om, sla.eigvals(om.A))
            return hit

        for _ in range(MAX_SHRINK):
            # while c moves, a coordinate that did not move at this step gets no width
            lo, hi = box_bounds(s0, v, ws if s0 != last[0] or not moved else 0.0,
                                wv if v != last[1] or not moved else 0.0, s0 - last[0],
                                v - last[1], self._origin, c, wc * c if moved else 0.0,
                                c - last[2])
            try:
                lb = LinearBox(self.model, h, lo, hi, evaluate)
            except BoxFailed as exc:
                if exc.direction == 0:
                    ws *= 0.5
                elif exc.direction == 1:
                    wv *= 0.5
                else:
                    wc *= 0.5
                continue
            self._widths[h] = (ws, wv, wc)
            self._degrees[h] = tuple(n if n > 1 else old for n, old in zip(
                lb.box.degree, self._degrees.get(h, (LEVELS[0],) * 3)))
            boxes = self._boxes[h]
            boxes.insert(0, lb)
            del boxes[CACHE_SIZE:]
            self.boxes_built += 1
            return lb
        return None


def box_bounds(s0: float, v: float, ws: float, wv: float, ds: float = 0.0, dv: float = 0.0,
               origin=None, c: float = 1.0, wc: float = 0.0, dc: float = 0.0):
    """Box of half-widths (ws, wv, wc) containing (s0, v, c) (c: adhesion_scale [1]),
    shifted by 0.8 half-widths in the direction (ds, dv, dc) the point last moved (a ramp
    stays inside longer), inside the valid operating range (0 < c ≤ 1.5: c within half its
    value below) and on one side of s0 = 0 (the adhesion law has a kink).  ``wc = 0``: the
    box holds c fixed.

    ``origin``: the first operating point (s0, v) of the run.  A coordinate still at its value
    there (a speed sweep at constant s0, a slip sweep at constant v) gets zero width: the box
    is one-dimensional in (s0, v), one node instead of 5–17 in that direction (a new box is
    built once that coordinate moves); along v alone it is :data:`SPEED_ONLY_WIDENING` times
    wider."""
    if origin is not None and (s0 == origin[0]) != (v == origin[1]):
        d = 0 if s0 == origin[0] else 1
        lo, hi = box_bounds(s0, v, ws, wv * (SPEED_ONLY_WIDENING if d == 0 else 1.0), ds, dv,
                            None, c, wc, dc)
        lo[d] = hi[d] = (s0, v)[d]
        return lo, hi
    cs = s0 + math.copysign(0.8 * ws, ds) if ds else s0
    cv = v + math.copysign(0.8 * wv, dv) if dv else v
    if s0 > 0 or (s0 == 0 and math.copysign(1.0, s0) > 0):
        s_lo, s_hi = max(cs - ws, 0.0), min(cs + ws, 1.0 - 1e-9)
    else:
        s_lo, s_hi = max(cs - ws, -1.0 + 1e-9), min(cs + ws, 0.0)
    c_lo = c_hi = c
    if wc > 0.0:
        cc = c + math.copysign(0.8 * wc, dc) if dc else c
        c_lo, c_hi = max(cc - wc, 0.5 * c), min(cc + wc, MAX_ADHESION_SCALE)
    return (np.array([s_lo, max(cv - wv, MIN_SPEED), c_lo]),
            np.array([s_hi, cv + wv, c_hi]))
