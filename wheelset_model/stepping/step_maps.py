"""The discretised linear model at one operating point and step: exact (:class:`ExactStep`)
or interpolated on a box of operating points (:class:`LinearBox`, :class:`BoxStep`), the two
kinds :class:`~wheelset_model.stepping.discretisation.Discretiser` returns.  Method, error
control and tolerances: :mod:`wheelset_model.stepping.discretisation`."""

from __future__ import annotations

import math

import numpy as np

from wheelset_model._threads import one_blas_thread
from wheelset_model.rail.linear_model import discretise
from wheelset_model.stepping import kernels
from wheelset_model.stepping.chebyshev import Group, build_box
from wheelset_model.stepping.pole_branches import PoleBranches
from wheelset_model.stepping.tolerances import TOL_OUTPUT, TOL_POLE, TOL_STEP, ZERO_BAND, energy_weights


#: geometry of no box, and no pole branches (:meth:`BoxStep.output_parts`)
NO_GEOMETRY, NO_POLES = np.zeros(6), np.zeros((0, 0))


def output_matrices(om):
    """(C, D, y0) of an operating model, C-contiguous (the kernels' layout)."""
    return tuple(np.ascontiguousarray(a, float) for a in (om.C, om.D, om.y0))


def outputs_of(om, x, u) -> np.ndarray:
    """y = C x + D u + y0 of an operating model at state x and inputs u, with the arithmetic
    of every step's outputs (so that outputs an input cannot reach keep their bits)."""
    y = np.empty(om.C.shape[0])
    kernels.dense_output(*output_matrices(om), np.ascontiguousarray(x, float),
                         np.ascontiguousarray(u, float), y)
    return y


class ExactStep:
    """Discretised model at one operating point (``exact``, and ``fast`` at its first point)."""

    __slots__ = ("om", "Phi", "Gam", "_out")

    def __init__(self, om, h: float):
        self.om = om
        self.Phi, self.Gam = (np.ascontiguousarray(a) for a in discretise(om.A, om.B, h))
        self._out = output_matrices(om)

    def advance(self, x, u):
        """(state, outputs) after the step from x, u."""
        xn = np.empty(self.Phi.shape[0])
        kernels.dense_step(self.Phi, self.Gam, x, u, xn)
        return xn, self.output(xn, u)

    def output(self, x, u):
        """Outputs y = C x + D u + y0 (:func:`outputs_of`)."""
        y = np.empty(self._out[0].shape[0])
        kernels.dense_output(*self._out, x, u, y)
        return y

    @property
    def max_real(self) -> float:
        return self.om.max_real

    @property
    def stable(self) -> bool:
        return self.om.stable


class LinearBox:
    """Step map, output map and pole branches interpolated over one box (see module
    docstring).  Built by :meth:`Discretiser.step_map`.

    The step map's Chebyshev coefficients beyond the constant one are stored as truncated
    singular value decompositions (in the energy-weighted norm): their numerical rank is
    far below n (measured: 174 instead of 29·48 on a typical box of the paper preset), so a
    step costs ~R·(2n + p) multiplications for a total rank R.
    """

    def __init__(self, model, h: float, lo, hi, evaluate):
        self.model, self.h = model, h
        centre = evaluate(*(0.5 * (np.asarray(lo, float) + np.asarray(hi, float))).tolist())
        om = centre[2]
        n, p = om.B.shape
        q = om.C.shape[0]
        self.n, self.p, self.q = n, p, q
        w = energy_weights(om.A)
        Phi, Gam = centre[1]
        g = 1.0 / np.maximum(np.linalg.norm(w[:, None] * Gam, axis=0), 1e-300)
        col = np.r_[1.0 / w, g]
        tol_s = TOL_STEP * np.linalg.norm(w[:, None] * np.hstack([Phi, Gam]) * col)
        O = np.hstack([om.C, om.D, om.y0[:, None]])
        Wo = np.r_[col, 1.0]  # y0 in its own unit: each row relative to max(‖C_i W⁻¹‖, |y0_i|)
        ns = n * (n + p)
        groups = [Group("step", slice(0, ns), np.outer(w, col).ravel(), tol_s)]
        for i in range(q):
            row = slice(ns + i * (n + p + 1), ns + (i + 1) * (n + p + 1))
            scale = np.linalg.norm(Wo * O[i])
            groups.append(Group(f"output {i}", row, Wo, max(TOL_OUTPUT * scale, 1e-300)))
        self.box = box = build_box(lambda s, v, c: evaluate(s, v, c)[0], lo, hi, groups)
        K = len(box.kept)
        self._S = _compress(box.coef[:, :ns].reshape(K, n, n + p), w, col, 0.5 * tol_s)
        box.estimate["step"] += self._S[4]
        tol_o = np.array([g.tol for g in groups[1:]])
        row_o = np.where(tol_o > 1e-300, 1.0 / tol_o, 1.0)
        self._O = _compress(box.coef[:, ns:].reshape(K, q, n + p + 1), row_o, Wo, 0.5)
        self.rank = (self._S[1].shape[1], self._O[1].shape[1])
        # the weight of each low-rank factor, as an index into the box's full basis
        self._S_index = box.kept_flat[self._S[3]]
        self._O_index = np.ascontiguousarray(box.kept_flat[self._O[3]], np.int64)
        self._S0, self._SU, self._SV = self._S[:3]
        self._O0, self._OU, self._OV = (np.ascontiguousarray(a) for a in self._O[:3])
        # for a step: the mean coefficient folded into the factors (its basis value is
        # T0·T0 = 1, index 0) and one gather of all weights -- fewer numpy calls per step
        self._step_V = np.vstack([self._S0, self._SV])
        self._step_U = np.hstack([np.eye(n), self._SU])
        self._out_V = np.vstack([self._O0, self._OV])
        self._out_U = np.hstack([np.eye(q), self._OU])
        self._gather = np.r_[np.zeros(n, np.int64), self._S_index, np.zeros(q, np.int64),
                             self._O_index].astype(np.int64)
        self._split = n + len(self._S_index)
        self._poles = PoleBranches(box, [evaluate(*nd[0])[3] for nd in box.nodes], TOL_POLE)
        #: the pole branches' coefficients for the integrator's kernel (none when not trusted)
        self.pole_coef = (np.ascontiguousarray(self._poles.coef) if self._poles.ok
                          else NO_POLES)

    def advance(self, basis, x, u):
        """(state, outputs) after the step from x, u, at the point of ``basis``
        (:meth:`ChebyshevBox.basis`)."""
        xn, y = np.empty(self.n), np.empty(self.q)
        kernels.low_rank_step(self._step_U, self._step_V, self._out_U, self._out_V,
                              self._gather, self._split, basis, x, u, xn, y)
        return xn, y

    def output(self, basis, x, u):
        """Outputs y = C x + D u + y0 at the point of ``basis``."""
        out = np.empty(self.q)
        kernels.low_rank_apply(self._O0, self._OU, self._OV, self._O_index, basis,
                               np.concatenate((x, u, (1.0,))), out)
        return out


def _compress(coefs, row_w, col_w, budget):
    """``(C0, U, V, rep, dropped)``: the first coefficient dense, the others as truncated
    SVDs in the weighted norm ``‖diag(row_w) X diag(col_w)‖_F``; ``Σ_k w_k C_k z = C0 z +
    U (w[rep] * (V z))`` (w_0 = 1).  One threshold τ for all coefficients, the largest for
    which the dropped parts add up to at most ``budget`` (|w_k| ≤ 1: a bound on the error)."""
    K = coefs.shape[0]
    svds = [np.linalg.svd(row_w[:, None] * coefs[k] * col_w, full_matrices=False)
            for k in range(1, K)]

    def dropped(tau):
        return sum(float(np.sqrt(np.sum(sv[sv < tau] ** 2))) for _, sv, _ in svds)

    lo, hi = 0.0, max((sv[0] for _, sv, _ in svds if sv.size), default=0.0) * 1.01
    for _ in range(50):  # bisection: dropped(τ) grows with τ
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if dropped(mid) <= budget else (lo, mid)
    U, V, rep = [], [], []
    for k, (u_, sv, vt) in enumerate(svds, start=1):
        r = int(np.sum(sv >= lo))
        U.append(u_[:, :r] * sv[:r] / row_w[:, None])
        V.append(vt[:r] / col_w)
        rep += [k] * r
    n, c = coefs.shape[1:]
    return (coefs[0], np.hstack(U) if U else np.zeros((n, 0)),
            np.vstack(V) if V else np.zeros((0, c)), np.array(rep, int), dropped(lo))


class BoxStep:
    """The discretised model at one point (s0 [1], v [m/s], adhesion_scale c [1]) of a
    :class:`LinearBox`."""

    __slots__ = ("lb", "s0", "v", "c", "_basis", "_pole", "_pmax")

    def __init__(self, lb: LinearBox, s0: float, v: float, c: float = 1.0):
        self.lb, self.s0, self.v, self.c = lb, s0, v, c
        self._basis = self._pole = self._pmax = None

    @property
    def basis(self) -> np.ndarray:
        """The box's Chebyshev basis at (s0, v, c) (computed when first needed)."""
        if self._basis is None:
            self._basis = self.lb.box.basis(self.s0, self.v, self.c)
        return self._basis

    def set_basis(self, basis: np.ndarray, pole_max: float = math.nan) -> None:
        """Take the basis at (s0, v) computed elsewhere (by the integrator's kernel), and the
        largest interpolated pole real part [1/s] when it came with it (NaN: not)."""
        if self._basis is None:
            self._basis = basis
            if math.isfinite(pole_max):
                self._pmax = pole_max

    def advance(self, x, u):
        return self.lb.advance(self.basis, x, u)

    def output(self, x, u):
        return self.lb.output(self.basis, x, u)

    def output_parts(self):
        """The interpolated output map at this point for :meth:`NonlinearIntegrator.advance
        <wheelset_model.stepping.nonlinear_integrator.NonlinearIntegrator.advance>`:
        ``(C0, U, V, index, geometry, ns, nv, nc, basis, pole coefficients)``
        (:func:`~wheelset_model.stepping.kernels.low_rank_apply`);
        when the basis is not known yet, ``basis`` is a buffer the kernel fills (``ns > 0``),
        then handed back with :meth:`set_basis`."""
        lb = self.lb
        if self._basis is not None:
            return (lb._O0, lb._OU, lb._OV, lb._O_index, NO_GEOMETRY, 0, 0, 0, self._basis,
                    NO_POLES)
        return (lb._O0, lb._OU, lb._OV, lb._O_index, lb.box.geometry, *lb.box.degree,
                np.empty(lb.box.size), lb.pole_coef)

    def _poles(self):
        if self._pole is None:
            lb, pb = self.lb, self.lb._poles
            if pb.ok:
                m = (self._pmax if self._pmax is not None
                     else max((self.basis @ pb.coef).tolist()))
                e = 10.0 * max(pb.estimate, 1e-12)
                if pb.zero and abs(m) < ZERO_BAND:
                    pass  # a pole meets the free rotation's λ = 0: a near-defective pair
                elif m + e < pb.thr_lo:
                    self._pole = (max(m, 0.0) if pb.zero else m, True)
                elif m - e > pb.thr_hi:
                    self._pole = (m, False)
            if self._pole is None:  # undecided (or no trusted branches): exact poles
                with one_blas_thread():  # set-up in a host's process: small matrices
                    om = lb.model.with_adhesion_scale(self.c).at(self.s0, self.v, 0.0)
                self._pole = (om.max_real, om.stable)
        return self._pole

    @property
    def max_real(self) -> float:
        return self._poles()[0]

    @property
    def stable(self) -> bool:
        return self._poles()[1]
