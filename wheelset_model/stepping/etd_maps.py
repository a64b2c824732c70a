"""The substep maps of the nonlinear contact's ETD2RK integrator and the constants of its
wheel-force law (:mod:`wheelset_model.stepping.nonlinear_integrator`).

The maps come from the split model's linear part (A0, B, B_c and the observation rows), which
with the elastic shaft holds no term of μ: the rail condition adhesion_scale enters the law
alone (:meth:`~wheelset_model.rail.nonlinear.NonlinearWheelsetModel.with_adhesion_scale`)."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from wheelset_model.rail.nonlinear import NonlinearOperatingModel
from wheelset_model.units import KMH_PER_MS


def phi_functions(A: np.ndarray, B: np.ndarray, h: float):
    """``(e^{hA}, h φ1(hA) B, h φ2(hA) B)`` from one exponential of
    ``[[hA, hB, 0], [0, 0, I], [0, 0, 0]]`` (A may be singular)."""
    n, q = B.shape
    Z = np.zeros((n + 2 * q, n + 2 * q))
    Z[:n, :n] = A * h
    Z[:n, n:n + q] = B * h
    Z[n:n + q, n + q:] = np.eye(q)
    E = sla.expm(Z)
    return E[:n, :n], E[:n, n:n + q], E[:n, n + q:]


def stacked_maps(nom: NonlinearOperatingModel, h: float) -> np.ndarray:
    """The maps of one substep h [s] of the ETD2RK recursion, stacked in one matrix (the
    form the fast discretisation interpolates) and stored transposed, the layout of
    :func:`~wheelset_model.stepping.kernels.advance_step`:

        Gᵀ with G = [[E, E·P2c, P1c, P1u, P2c], [O·(same)]]      E = e^{hA0},
                                    P1 = hφ1(hA0)[B B_c],  P2c = hφ2(hA0) B_c

    O are the q rows the contact force reads from the state (the creeps C_c; with the
    normal-load coupling also the load deviations C_n).  ``G[:, :n+4+p]`` maps
    z = [a; Δg; f; u] to the next predictor and its observations; the last two columns
    correct the predictor and its observations for the corrector's force difference."""
    p = nom.B.shape[1]
    E, P1, P2 = phi_functions(nom.A0, np.hstack([nom.B, nom.Bc]), h)
    P2c = P2[:, p:]
    top = np.hstack([E, E @ P2c, P1[:, p:], P1[:, :p], P2c])
    return np.ascontiguousarray(np.vstack([top, nom.observations @ top]).T)


def law_vector(nom: NonlinearOperatingModel) -> np.ndarray:
    """The constants of the wheel-force law at an operating point, as the compiled kernel
    takes them: (s0 [1], v [m/s], N0 [N], μ0 [1], ρ, a, c, b·v [v in km/h], active)."""
    law = nom.law
    return np.array([nom.slip, nom.speed, nom.normal_load, nom.mu0, law.rho, law.a, law.c,
                     law.b * (nom.speed * KMH_PER_MS), 1.0 if nom.active else 0.0])
