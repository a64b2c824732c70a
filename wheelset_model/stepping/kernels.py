"""Compiled kernels of the linear time stepping: zero-order-hold steps and outputs, exact and
interpolated (low-rank Chebyshev factors), the Chebyshev basis of a box and the forming of an
interpolated matrix on the entries that vary.  Plain Python in Numba's subset (:mod:`wheelset_model.stepping.jit`);
interpreted with ``WHEELSET_NO_JIT=1``, the same source, which the tests compare."""

from __future__ import annotations

import numpy as np

from wheelset_model.stepping.jit import JIT

#: Fast-math flags of the matrix–vector kernels: the sums may be reassociated (so that they
#: vectorise; each sum is otherwise one chain of dependent additions) and multiply-adds
#: fused.  No other flag: NaN and inf still propagate to the finiteness checks.  The results
#: differ from the interpreted source by round-off (tests/test_kernels.py).
REDUCTION = {"reassoc", "contract"}


@JIT(cache=True)
def _chebyshev_row(x, n, out):
    """T_k(x) [1] for k < n into ``out`` by the three-term recurrence
    T_{k+1} = 2x T_k − T_{k−1} (x ∈ [−1, 1])."""
    out[0] = 1.0
    if n > 1:
        out[1] = x
    for k in range(2, n):
        out[k] = 2.0 * x * out[k - 1] - out[k - 2]


@JIT(cache=True)
def tensor_basis(xs, xv, xc, ns, nv, nc, out):
    """T_i(x̂s)·T_j(x̂v)·T_k(x̂c) [1] for i < ns, j < nv, k < nc into ``out`` (flattened, i
    outer, k inner), by the three-term recurrence T_{k+1} = 2x T_k − T_{k−1} (x̂ ∈ [−1, 1]).
    With nc = 1 (a third coordinate held fixed) the entries are T_i·T_j, bit for bit."""
    tv, tc = np.empty(nv), np.empty(nc)
    _chebyshev_row(xv, nv, tv)
    _chebyshev_row(xc, nc, tc)
    ti, tprev = 1.0, 0.0
    for i in range(ns):
        if i == 1:
            ti, tprev = xs, 1.0
        elif i > 1:
            ti, tprev = 2.0 * xs * ti - tprev, ti
        for j in range(nv):
            tij = ti * tv[j]
            for k in range(nc):
                out[(i * nv + j) * nc + k] = tij * tc[k]


@JIT(cache=True)
def box_basis(geo, ns, nv, nc, s, v, c, out):
    """:func:`tensor_basis` at the point (s, v, c) of a box of geometry ``geo`` = (centre s,
    centre v, centre c, 2/width s, 2/width v, 2/width c) (coordinates clamped to [−1, 1];
    a width of zero has 0 in place of 2/width)."""
    xs = min(max((s - geo[0]) * geo[3], -1.0), 1.0)
    xv = min(max((v - geo[1]) * geo[4], -1.0), 1.0)
    xc = min(max((c - geo[2]) * geo[5], -1.0), 1.0)
    tensor_basis(xs, xv, xc, ns, nv, nc, out)


@JIT(cache=True)
def form_on_support(coef, support, lengths, kept, basis, out):
    """An interpolated matrix Σ_k basis[kept[k]]·coef_k from its kept Chebyshev coefficients,
    formed into ``out`` (flattened) on the entries ``support`` only: ``coef`` are the kept
    coefficients restricted to them, coefficient k reaching the first ``lengths[k]`` of them
    (zero beyond); the other entries are left as they are (the caller has set them to the
    mean coefficient: constant over the box).  The sum runs in the order of k, so a full
    support (all entries, all lengths) forms every entry as the dense sum would."""
    flat = out.reshape(-1)
    n = support.shape[0]
    acc = np.empty(n)
    w0 = basis[kept[0]]
    for i in range(n):
        acc[i] = w0 * coef[0, i]
    for k in range(1, coef.shape[0]):
        wk = basis[kept[k]]
        for i in range(lengths[k]):
            acc[i] += wk * coef[k, i]
    for i in range(n):
        flat[support[i]] = acc[i]


@JIT(cache=True, fastmath=REDUCTION)
def low_rank_apply(C0, U, V, index, basis, z, out):
    """``out = C0 z + U (basis[index] ⊙ (V z))``: an interpolated matrix (mean coefficient
    dense, the others as low-rank factors) applied to ``z``."""
    r = V.shape[0]
    w = np.empty(r)
    for k in range(r):
        acc = 0.0
        for j in range(z.shape[0]):
            acc += V[k, j] * z[j]
        w[k] = acc * basis[index[k]]
    for i in range(C0.shape[0]):
        acc = 0.0
        for j in range(z.shape[0]):
            acc += C0[i, j] * z[j]
        for k in range(r):
            acc += U[i, k] * w[k]
        out[i] = acc


@JIT(cache=True, fastmath=REDUCTION)
def dense_step(Phi, Gam, x, u, xout):
    """xout = Φ x + Γ u (a zero-order-hold step)."""
    for i in range(Phi.shape[0]):
        acc = 0.0
        for j in range(x.shape[0]):
            acc += Phi[i, j] * x[j]
        for j in range(u.shape[0]):
            acc += Gam[i, j] * u[j]
        xout[i] = acc


@JIT(cache=True, fastmath=REDUCTION)
def dense_output(C, D, y0, x, u, yout):
    """yout = C x + D u + y0 (the outputs of a state)."""
    dense_step(C, D, x, u, yout)
    for i in range(yout.shape[0]):
        yout[i] += y0[i]


@JIT(cache=True, fastmath=REDUCTION)
def low_rank_step(SU, SV, OU, OV, gather, split, basis, x, u, xout, yout):
    """One step of an interpolated linear model: with w = basis[gather],
    xout = SU (w[:split] ⊙ (SV [x; u])) and yout = OU (w[split:] ⊙ (OV [xout; u; 1])) (the
    mean coefficients are folded into the factors with weight 1)."""
    n, p = x.shape[0], u.shape[0]
    t = np.empty(SV.shape[0])
    for k in range(SV.shape[0]):
        acc = 0.0
        for j in range(n):
            acc += SV[k, j] * x[j]
        for j in range(p):
            acc += SV[k, n + j] * u[j]
        t[k] = acc * basis[gather[k]]
    for i in range(n):
        acc = 0.0
        for k in range(SV.shape[0]):
            acc += SU[i, k] * t[k]
        xout[i] = acc
    t = np.empty(OV.shape[0])
    for k in range(OV.shape[0]):
        acc = OV[k, n + p]
        for j in range(n):
            acc += OV[k, j] * xout[j]
        for j in range(p):
            acc += OV[k, n + j] * u[j]
        t[k] = acc * basis[gather[split + k]]
    for i in range(yout.shape[0]):
        acc = 0.0
        for k in range(OV.shape[0]):
            acc += OU[i, k] * t[k]
        yout[i] = acc
