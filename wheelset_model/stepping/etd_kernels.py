"""Compiled kernels of the nonlinear contact's exponential integrator: the substep loop, the
substep rule and the wheel forces (eq 20 at the actual slips and loads).

One communication step of :class:`~wheelset_model.stepping.nonlinear_integrator.NonlinearIntegrator`
is ``n`` ETD2RK substeps; each is one product with the stacked substep map and four
evaluations of the adhesion law (eq 20).  Written as interpreted Python, the evaluations and
the loop cost about 5 µs per substep, ten times the arithmetic; compiled by Numba (LLVM) the
whole step is one call.  The functions here are plain Python in Numba's subset: with
``WHEELSET_NO_JIT=1`` in the environment (or without Numba) they run interpreted, the same
source, which the tests compare with the compiled code.

Status codes returned by :func:`advance_step` (the caller raises the error):
``0`` done, ``1`` slip run-away or a non-finite state during a substep (slips and time
returned), ``2`` the final state is not finite, ``3`` the substep count given is not the one
the substep rule asks for (that count returned in place of slip_left; nothing was done).
"""

from __future__ import annotations

import math

import numpy as np

from wheelset_model.stepping.jit import JIT
from wheelset_model.stepping.kernels import box_basis, form_on_support, low_rank_apply

_TWO_OVER_PI = 2.0 / math.pi


@JIT(cache=True)
def adhesion(s, rho, a, c, bv):
    """μ(s, v) of eq 20 [1] for a slip s [1]; ``bv`` = b·v with v in km/h (the law's units)."""
    x = s / rho
    return _TWO_OVER_PI * (a * math.exp(-bv * abs(s)) + c) * (math.atan(x) + x / (1.0 + x * x))


@JIT(cache=True)
def adhesion_slope(s, rho, a, c, bv):
    """dμ/ds of eq 20 [1] (the formula of :func:`wheelset_model.rail.adhesion.adhesion_slope`)."""
    x = s / rho
    shape = math.atan(x) + x / (1.0 + x * x)
    dshape = 2.0 / (1.0 + x * x) ** 2 / rho
    e = math.exp(-bv * abs(s))
    df = 0.0
    if s != 0.0:
        df = -a * bv * math.copysign(1.0, s) * e
    return _TWO_OVER_PI * (df * shape + (a * e + c) * dshape)


@JIT(cache=True)
def wheel_forces(o, law, loads, out):
    """Wheel-force deviations N_i·μ(s_i) − N0·μ0 [N] into ``out[0:2]`` for observations
    ``o`` (creeps [m/s], with ``loads`` also load deviations [N]); False when a slip is
    outside |s| < 1 or not finite (``out[2:4]`` then hold the slips).
    ``law`` = (s0, v, N0, μ0, ρ, a, c, b·v_kmh, active)."""
    s0, v, n0, mu0 = law[0], law[1], law[2], law[3]
    sl, sr = s0 + o[0] / v, s0 + o[1] / v
    if not (abs(sl) < 1.0 and abs(sr) < 1.0):  # also false for NaN
        out[2], out[3] = sl, sr
        return False
    if law[8] == 0.0:
        out[0], out[1] = 0.0, 0.0
        return True
    mul = adhesion(sl, law[4], law[5], law[6], law[7])
    mur = adhesion(sr, law[4], law[5], law[6], law[7])
    if loads:
        out[0], out[1] = (n0 + o[2]) * mul - n0 * mu0, (n0 + o[3]) * mur - n0 * mu0
    else:
        out[0], out[1] = n0 * (mul - mu0), n0 * (mur - mu0)
    return True


@JIT(cache=True)
def state_forces(O, x, law, loads, out):
    """:func:`wheel_forces` at the state x (observations O x, summed as in
    :func:`advance_step`, so the two give the same bits)."""
    o = np.empty(O.shape[0])
    _observe(O, x, o)
    return wheel_forces(o, law, loads, out)


@JIT(cache=True)
def substep_count(O, x, law, nmin, rate):
    """Substeps of a step: the smallest ``nmin·2^k`` ≥ ``rate``·max|dμ/ds| over the slips
    s0 + c_i/v (creeps c = O[:2] x) and s0; ``rate`` = h·N0·‖C_c B_c‖/(v·0.1) [1]
    (:meth:`~wheelset_model.stepping.nonlinear_integrator.NonlinearIntegrator.substeps`)."""
    n = nmin
    if law[8] == 0.0 or rate == 0.0:
        return n
    s0, v = law[0], law[1]
    d = abs(adhesion_slope(s0, law[4], law[5], law[6], law[7]))
    for i in range(2):
        c = 0.0
        for j in range(x.shape[0]):
            c += O[i, j] * x[j]
        d = max(d, abs(adhesion_slope(s0 + c / v, law[4], law[5], law[6], law[7])))
    need = rate * d
    while n < need:
        n *= 2
    return n


@JIT(cache=True)
def advance_step(Gt, O, x, u, nsub, hs, t, law, loads, out, nmin, rate, C0, U, V, index,
                 basis, yout):
    """ETD2RK over ``nsub`` substeps of ``hs`` [s] (module docstring of
    :mod:`wheelset_model.rail.nonlinear`).

    ``Gt`` is the stacked substep map transposed, ``(ncols + 2, m + q)``: rows
    ``[0, ncols)`` map z = [a; Δg; f; u] to the predictor and its q observations, the last two
    rows hold ``[P2c | O·P2c]`` (the corrector).  ``O`` (q, m): the observation rows.
    ``out`` (at least m + 2) receives the new state and the wheel-force deviations; returns
    (status, slip_left, slip_right, time) — see the module docstring.  With ``rate`` > 0
    the substep rule (:func:`substep_count` from ``nmin``) is checked first: status 3 and
    the count it needs (in place of slip_left) when ``nsub`` is not that count.  The output
    map (C0, U, V, index, basis) of :func:`low_rank_apply` is applied to [x_new; u; 1] into
    ``yout`` (``yout`` of length 0 skips it).
    """
    if rate > 0.0:
        need = substep_count(O, x, law, nmin, rate)
        if need != nsub:
            return 3, float(need), 0.0, t
    ncols = Gt.shape[0] - 2
    m = x.shape[0]
    q = O.shape[0]
    rows = m + q
    z = np.empty(ncols)
    z[:m] = x
    z[m] = 0.0
    z[m + 1] = 0.0
    z[m + 4:] = u
    y = np.empty(rows)
    o = np.empty(q)
    fo = np.empty(4)
    _observe(O, x, o)
    if not wheel_forces(o, law, loads, fo):
        return 1, fo[2], fo[3], t
    f1, f2 = fo[0], fo[1]
    d1, d2 = 0.0, 0.0
    tk = t
    for k in range(nsub):
        tk = t + (k + 1) * hs
        z[m + 2] = f1
        z[m + 3] = f2
        _apply_transposed(Gt, ncols, z, y)
        for i in range(q):
            o[i] = y[m + i]
        if not wheel_forces(o, law, loads, fo):
            return 1, fo[2], fo[3], tk
        d1, d2 = fo[0] - f1, fo[1] - f2
        for i in range(q):  # observations of the corrected state: + O·P2c·d
            o[i] = y[m + i] + Gt[ncols, m + i] * d1 + Gt[ncols + 1, m + i] * d2
        if not wheel_forces(o, law, loads, fo):
            return 1, fo[2], fo[3], tk
        f1, f2 = fo[0], fo[1]
        for j in range(m):
            z[j] = y[j]
        z[m] = d1
        z[m + 1] = d2
    ss = 0.0
    for j in range(m):
        xj = y[j] + Gt[ncols, j] * d1 + Gt[ncols + 1, j] * d2
        out[j] = xj
        ss += xj * xj
    if not math.isfinite(ss):
        return 2, 0.0, 0.0, tk
    _observe(O, out, o)  # the forces at the new state from the state itself
    if not wheel_forces(o, law, loads, fo):
        return 1, fo[2], fo[3], tk
    out[m], out[m + 1] = fo[0], fo[1]
    if yout.shape[0] > 0:
        _outputs(C0, U, V, index, basis, out, m, u, yout)
    return 0, 0.0, 0.0, tk


@JIT(cache=True, fastmath={"contract"})
def _apply_transposed(Gt, ncols, z, y):
    """y = M z for M = Gt[:ncols]ᵀ, four columns of M (rows of Gt) at a time (one load and
    store of y per four columns: the product is bound by memory traffic; fused multiply-adds
    allowed, nothing else of fast-math, so non-finite values still propagate)."""
    rows = y.shape[0]
    for r in range(rows):
        y[r] = 0.0
    c = 0
    while c + 3 < ncols:
        z1, z2, z3, z4 = z[c], z[c + 1], z[c + 2], z[c + 3]
        for r in range(rows):
            y[r] += (Gt[c, r] * z1 + Gt[c + 1, r] * z2) + (Gt[c + 2, r] * z3 + Gt[c + 3, r] * z4)
        c += 4
    while c < ncols:
        zc = z[c]
        for r in range(rows):
            y[r] += Gt[c, r] * zc
        c += 1


@JIT(cache=True)
def _observe(O, x, o):
    """o = O x[:O.shape[1]]."""
    for i in range(O.shape[0]):
        acc = 0.0
        for j in range(O.shape[1]):
            acc += O[i, j] * x[j]
        o[i] = acc


@JIT(cache=True)
def _outputs(C0, U, V, index, basis, out, m, u, yout):
    """The output map applied to [out[:m]; u; 1]."""
    p = u.shape[0]
    zo = np.empty(m + p + 1)
    zo[:m] = out[:m]
    zo[m:m + p] = u
    zo[m + p] = 1.0
    low_rank_apply(C0, U, V, index, basis, zo, yout)


@JIT(cache=True)
def advance_interpolated(coef, support, lengths, kept, geo, ns, nv, nc, scratch, Gt, O, x, u,
                         nsub, hs, t, law, loads, out, nmin, rate, C0, U, V, index, lgeo, lns,
                         lnv, lnc, basis, yout, s0, v, c, pcoef):
    """:func:`advance_step` with the substep map interpolated at (s0, v, c) first — formed into
    ``Gt`` from the kept coefficients ``coef``/``kept`` of a box of geometry ``geo`` and
    ``ns``×``nv``×``nc`` nodes (``scratch``: its basis), restricted to the entries ``support``
    that vary over the box (``lengths``: :func:`~wheelset_model.stepping.kernels.form_on_support`;
    ``Gt`` holds the mean coefficient elsewhere) — and the basis of the output map's box
    (``lgeo``, ``lns``×``lnv``×``lnc``) computed into ``basis`` (c: the rail condition
    adhesion_scale [1]): the whole interpolated step in one
    call, and with it the largest interpolated pole real part max_j (basis·pcoef)_j into
    ``out[m + 2]`` (NaN when not computed).  The map is formed only when the substep count
    is right (status 3 otherwise)."""
    if rate > 0.0:
        need = substep_count(O, x, law, nmin, rate)
        if need != nsub:
            return 3, float(need), 0.0, t
    box_basis(geo, ns, nv, nc, s0, v, c, scratch)
    form_on_support(coef, support, lengths, kept, scratch, Gt)
    m = x.shape[0]
    out[m + 2] = np.nan
    if lns > 0:
        box_basis(lgeo, lns, lnv, lnc, s0, v, c, basis)
        if pcoef.shape[1] > 0:
            best = -np.inf
            for j in range(pcoef.shape[1]):
                acc = 0.0
                for i in range(pcoef.shape[0]):
                    acc += basis[i] * pcoef[i, j]
                best = max(best, acc)
            out[m + 2] = best
    return advance_step(Gt, O, x, u, nsub, hs, t, law, loads, out, nmin, 0.0, C0, U, V,
                        index, basis, yout)
