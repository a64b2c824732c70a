"""The native FMU's time integrator: a restricted rational approximation of the exponential.

Over a communication step h the inputs are held, so the exact step is ``e^{hA}`` applied to the
state augmented by the constant input.  The native runtime applies

    R(z) = P(z) / (1 − γ z)^k,      P = the degree k−1 truncation of e^z (1 − γ z)^k

N times with z = (h/N)·A (N = ⌈h / MAX_SUBSTEP⌉).  With γ a root of the Laguerre condition
(the coefficient of z^k of e^z (1 − γz)^k vanishes) R matches e^z to order k; deg P < k makes it
L-stable (R(−∞) = 0), so the stiff contact coordinates (poles down to −1.8e5 1/s and a
170 kHz pair, ``docs/fmu.md``) relax to their quasi-static response as in the exact solution.
One real pole means one factorisation per step; with the second-order structure it is of
``M + cB + c²K`` (m × m) instead of the 2m × 2m ``I − cA``.  In partial fractions,
``R(z) = Σ_j c_j (1 − γz)^{−j}`` (:func:`partial_fractions`), a substep is k solves with that
factorisation and no product with A.

Chosen here: k = 8 and the A-stable root γ = 0.234373159605… (|R(iy)| ≤ 1 checked on a grid by
:func:`restricted_approximation`; orders 7 and 9–12 have no A-stable root), with substeps of
0.5 ms: on the poles below 500 Hz of the ``full`` model over its operating grid the pole of
R(hs·λ) is as near e^{hs·λ} as with k = 5 and 0.2 ms (3.2e-5 against 3.5e-5, relative) for
16 solves per 1 ms step instead of 25.  The nonlinear contact, whose substeps are at most
0.1 ms, keeps k = 5 (:data:`NONLINEAR_ORDER`).  Measured against the exact zero-order hold
(tests and ``docs/fmu.md``) for the ``full`` model with s0 and v changing at every step: see
``docs/fmu.md``.
"""

from __future__ import annotations

import math

import numpy as np

#: Order k of the approximation.
ORDER = 8
#: Largest substep [s] (h = 1 ms takes 2 substeps).
MAX_SUBSTEP = 5.0e-4
#: Order of the nonlinear contact's substeps (at most 0.1 ms each, ``rail.nonlinear``: there
#: order 5 is far below the contact's own splitting error, and 5 solves cost less than 8).
NONLINEAR_ORDER = 5


def laguerre_roots(k: int) -> np.ndarray:
    """Real roots γ of Σ_j C(k, j) (−γ)^j / (k − j)! = 0 (order k), ascending."""
    coef = [math.comb(k, j) * (-1) ** j / math.factorial(k - j) for j in range(k + 1)]
    roots = np.roots(coef[::-1])
    return np.sort(roots[np.abs(roots.imag) < 1e-12].real)


def numerator(k: int, gamma: float) -> np.ndarray:
    """Coefficients p_0 … p_{k−1} (ascending) of P(z)."""
    q = [math.comb(k, j) * (-gamma) ** j for j in range(k + 1)]
    e = [1.0 / math.factorial(j) for j in range(k + 1)]
    return np.convolve(e, q)[:k]


def stability(z, k: int, gamma: float):
    """R(z) [1] for complex z."""
    p = numerator(k, gamma)
    return np.polyval(p[::-1], z) / (1.0 - gamma * z) ** k


def restricted_approximation(k: int = ORDER) -> tuple[float, np.ndarray]:
    """(γ, P coefficients) of the A-stable order-k approximation with the smallest error
    constant.

    Raises
    ------
    ValueError
        When no root of the Laguerre condition gives an A-stable approximation.
    """
    y = np.concatenate([np.linspace(0.0, 100.0, 20001), np.geomspace(100.0, 1e9, 2000)])
    best = None
    for g in laguerre_roots(k):
        if g <= 0 or np.abs(stability(1j * y, k, g)).max() > 1.0 + 1e-12:
            continue
        # error constant: the z^{k+1} coefficient of e^z (1 − γz)^k − P(z)
        q = [math.comb(k, j) * (-g) ** j for j in range(k + 1)]
        err = abs(sum(q[j] / math.factorial(k + 1 - j) for j in range(k + 1)))
        if best is None or err < best[0]:
            best = (err, g)
    if best is None:
        raise ValueError(f"no A-stable restricted approximation of order {k}")
    return float(best[1]), numerator(k, best[1])


def partial_fractions(k: int, gamma: float) -> np.ndarray:
    """c_1 … c_k with R(z) = Σ_j c_j (1 − γz)^{−j}: the form the runtime applies (k solves with
    one factorisation, no products with A).  Σ c_j = R(0) = 1."""
    M = np.zeros((k, k))
    for j in range(1, k + 1):
        M[:k - j + 1, j - 1] = [math.comb(k - j, i) * (-gamma) ** i for i in range(k - j + 1)]
    return np.linalg.solve(M, numerator(k, gamma))


def substeps(h: float) -> int:
    """N for a communication step ``h`` [s] (the C runtime's rule)."""
    return max(1, math.ceil(h / MAX_SUBSTEP * (1.0 - 1e-12)))
