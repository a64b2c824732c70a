"""Nonlinear longitudinal contact: the full adhesion law μ(s_i, v) in the time domain.

The structure stays linear; only the longitudinal adhesion force of each wheel is taken
from eq 20 at the *actual* slip instead of its linearisation (eqs 26–27).  On the reduced
state ``x = [η̇; η]`` of :class:`~wheelset_model.rail.linear_model.LinearWheelsetModel`:

    ẋ = A0 x + B u + B_c f_c(x),      f_c,i = N0·[μ(s_i, v) − μ(s0, v)]     (eqs 20, 24)
    s_i = s0 + c_i / v,               c_i = C_c,i x = r φ̇_i − ẇ_i         (eq 24)

``f_c`` is the deviation of the two wheel forces from the steady μ0·N0 (the steady part is
balanced by the steady drive torque, eq 22).  A wheel force acts on the wheel's w with +1
and on its φ with the lever −r (eq 25); with ``longitudinal = "torsion"`` (paper preset) on
φ only and ``c_i = r φ̇_i``, as in the linear model.  ``A0`` is the linear model's A without
the b11 term, ``A0 = A − b11·B_c·C_c``, so the linearisation of this model about x = 0 is
the linear model *exactly* (also for a viscoelastic shaft, whose realisation is kept).
With the vertical terms and ``normal_load_coupling`` (``full``) the wheel force is
N_i·μ(s_i, v) − N0·μ0 with the actual normal load N_i = N0 + ΔN_i (eq 23: through the Hertz
spring to the rail under the wheel, ΔN_i = −k_H (v_i − y_i), with the track as states;
−k_R v_i − b_R v̇_i in the point form), whose linearisation is the linear model's μ0·ΔN term; otherwise
N_i = N0 (eq 27's assumption, paper preset).  The lateral/vertical contact terms stay linear.

Integrator: ETD2RK (Cox & Matthews 2002), an exponential Runge–Kutta method of order 2.
The linear part is propagated exactly (φ-functions from one augmented matrix exponential),
the contact force is interpolated linearly over each substep:

    a      = e^{hA0} x + h φ1(hA0) (B u + B_c f_c(x))
    x_new  = a + h φ2(hA0) B_c (f_c(a) − f_c(x))

Local error O(h³) in the contact force's variation only; constant forcing and the linear
model (f_c linear) are reproduced exactly.  Substeps are at most ``max_substep`` (1e-4 s)
and small enough that ``h·κ ≤ 0.1`` with ``κ = N0·|dμ/ds|/v·‖C_c B_c‖`` (the rate of the
explicitly treated contact damping).  Measured error and order: ``docs/nonlinear.md``.

Validity: the step stops with :class:`~wheelset_model.errors.WheelsetError` when a wheel's
slip reaches |s| ≥ 1 (s ≤ −1: the wheel turns backwards) or the state is not finite.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace

import numpy as np

from wheelset_model.rail.adhesion import adhesion_slope
from wheelset_model.axle.elements.shaft import hollow_section
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.linear_model import LinearWheelsetModel
from wheelset_model.rail.terms import OperatingPoint, contact_terms
from wheelset_model.units import KMH_PER_MS

#: Largest substep of the exponential integrator [s] (error: docs/nonlinear.md).
MAX_SUBSTEP = 1.0e-4
#: Bound on h·κ for the explicitly treated contact damping [1].
MAX_CONTACT_RATE_STEP = 0.1


def _mu(s: float, v: float, law) -> float:
    """Eq 20 for one slip with the math module: the same formula as
    :func:`~wheelset_model.rail.adhesion.adhesion_coefficient` (tested), ~20× faster on scalars."""
    x = s / law.rho
    f = law.a * math.exp(-law.b * (v * KMH_PER_MS) * abs(s)) + law.c
    return 2.0 / math.pi * f * (math.atan(x) + x / (1.0 + x * x))


@dataclass(frozen=True)
class NonlinearOperatingModel:
    """The split model at one operating point (SI).

    Attributes
    ----------
    A0 : ndarray (n, n)
        Structure without the b11 term [1/s].
    B : ndarray (n, p)
        Inputs (``INPUTS``) as in the linear model.
    Bc : ndarray (n, 2)
        Wheel-force deviations [N] → ẋ.
    Cc : ndarray (2, n)
        Creep velocities c_i = r φ̇_i (− ẇ_i) [m/s] of the dynamics.
    slip, speed : float
        s0 [1], v [m/s].
    mu0, b11 : float
        μ(s0, v) [1] and N0·dμ/ds/v [N·s/m] (eq 27).
    Cn : ndarray (2, n) or None
        The actual normal loads N_i = N0 + Cn x = N0 − k_R v_i − b_R v̇_i (eq 23, the load
        through the track, ``docs/rail.md``); ``None`` keeps N_i = N0 (eq 27's assumption,
        and the paper preset).
    """

    A0: np.ndarray
    B: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    slip: float
    speed: float
    mu0: float
    b11: float
    normal_load: float
    law: object
    active: bool
    Cn: np.ndarray | None = None

    @property
    def observations(self) -> np.ndarray:
        """Rows the contact force needs from the state: the creeps C_c, then (with the
        normal-load coupling) the load deviations C_n."""
        return self.Cc if self.Cn is None else np.vstack([self.Cc, self.Cn])

    def slips(self, x: np.ndarray) -> np.ndarray:
        """Slips s_i of the dynamics (eq 24) [1]."""
        return self.slip + (self.Cc @ x) / self.speed

    def contact_force(self, sl: float, sr: float, x: np.ndarray) -> np.ndarray:
        """f_c = N_i·μ(s_i) − N0·μ0 [N] at the slips ``sl``, ``sr`` of state ``x``."""
        N0, mu0, v, law = self.normal_load, self.mu0, self.speed, self.law
        mu = np.array([_mu(sl, v, law), _mu(sr, v, law)])
        if self.Cn is None:
            return N0 * (mu - mu0)
        return mu * (N0 + self.Cn @ x) - N0 * mu0

    def force_deviation(self, x: np.ndarray) -> np.ndarray:
        """f_c [N] (:meth:`contact_force`; zero when the longitudinal term is off)."""
        if not self.active:
            return np.zeros(2)
        sl, sr = self.slips(x)
        return self.contact_force(sl, sr, x)

    def normal_loads(self, x: np.ndarray) -> np.ndarray:
        """Actual wheel loads N_i [N] (N0 when the normal load is not coupled)."""
        if self.Cn is None or not self.active:
            return np.full(2, self.normal_load)
        return self.normal_load + self.Cn @ x

    def rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ẋ [1/s · state]."""
        return self.A0 @ x + self.B @ u + self.Bc @ self.force_deviation(x)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂ẋ/∂x; at x = 0 it is the linear model's A."""
        if not self.active:
            return self.A0.copy()
        slope = adhesion_slope(self.slips(x), self.speed, self.law) / self.speed
        dfdx = (self.normal_loads(x) * slope)[:, None] * self.Cc
        if self.Cn is not None:
            sl, sr = self.slips(x)
            mu = np.array([_mu(sl, self.speed, self.law), _mu(sr, self.speed, self.law)])
            dfdx = dfdx + mu[:, None] * self.Cn
        return self.A0 + self.Bc @ dfdx

    def contact_rate(self, slips) -> float:
        """κ = N0·max|dμ/ds|/v·‖C_c B_c‖ [1/s] at the given slips."""
        d = np.max(np.abs(adhesion_slope(np.asarray(slips), self.speed, self.law)))
        return float(self.normal_load * d / self.speed * np.linalg.norm(self.Cc @ self.Bc, 2))


class NonlinearWheelsetModel:
    """Splits a :class:`LinearWheelsetModel` into structure and nonlinear contact.

    Parameters
    ----------
    linear : LinearWheelsetModel
    """

    def __init__(self, linear: LinearWheelsetModel):
        self.linear = lin = linear
        params = lin.params
        d, (rL, rR) = lin._disp, lin.radius
        eq28 = params.longitudinal == "eq28"
        zero = np.zeros(lin.m)
        # creep rows on η̇; the wheel force's generalised force is −(creep row) (collocated)
        self._creep = np.array([rL * d["phiL"] - (d["wL"] if eq28 else zero),
                                rR * d["phiR"] - (d["wR"] if eq28 else zero)])
        self.active = params.longitudinal != "off"
        self._axle = self._axle_torque_row()
        self._rigid = self._rigid_rotation()

    def _axle_torque_row(self) -> np.ndarray:
        """Row on η of the torsional moment G·Jp·∂φ/∂x at mid-span between the wheels [N·m]
        (central difference over the two elements at the node nearest mid-span)."""
        mat, mesh, model = self.linear.matrices, self.linear.matrices.mesh, self.linear.matrices.model
        L_, R_ = mesh.disc_nodes[0], mesh.disc_nodes[-1]
        k = int(np.argmin(np.abs(mesh.x - 0.5 * (mesh.x[L_] + mesh.x[R_]))))
        el = [e for e in mesh.elements if k in (e[0], e[1])]
        seg = model.segments[int(el[0][2])]
        GJp = model.material.G * hollow_section(seg.outer_diameter, seg.inner_diameter).polar
        Phi = self.linear.basis
        self.axle_section = float(mesh.x[k])
        self.axle_stiffness = float(GJp)
        del mat
        return GJp * (Phi[6 * (k + 1) + 3] - Phi[6 * (k - 1) + 3]) / (mesh.x[k + 1] - mesh.x[k - 1])

    def _rigid_rotation(self):
        """Reduced direction ρ = Φᵀ M R of the rigid rotation R (φ = 1 everywhere) and its
        polar inertia I_R = Rᵀ M R [kg·m²]."""
        M = self.linear.matrices.M
        R = np.zeros(M.shape[0])
        R[3::6] = 1.0
        rho = self.linear.basis[:M.shape[0]].T @ (M @ R)  # the wheelset's rows (no track)
        return rho, float(R @ M @ R)

    def with_adhesion_scale(self, scale: float) -> "NonlinearWheelsetModel":
        """This model on another rail condition: μ(s, v) times ``scale`` [1]
        (:meth:`~wheelset_model.rail.linear_model.LinearWheelsetModel.with_adhesion_scale`);
        a light copy sharing the creep rows and the axle's torque row.  With the elastic shaft
        (A = 0) the split's linear part (A0, B, B_c, C_c, C_n of :meth:`at`) holds no term of
        μ, so it is the same on every rail; the law, μ0 and b11 scale.  (A viscoelastic
        shaft's realisation moves with b11: its A0 differs slightly from rail to rail.)
        ``scale = 1`` returns this model.

        Raises
        ------
        WheelsetError
            For a scale outside (0, 1.5].
        """
        linear = self.linear.with_adhesion_scale(scale)
        if linear is self.linear:
            return self
        out = copy.copy(self)
        out.linear = linear
        return out

    @property
    def polar_inertia(self) -> float:
        """Polar moment of inertia of the whole wheelset [kg·m²]."""
        return self._rigid[1]

    def at(self, s0: float, v: float, A_visc: float = 0.0,
           speed_hold: float | None = None) -> NonlinearOperatingModel:
        """Split model at (s0 [1], v [m/s], A [1]).

        ``speed_hold`` [s]: optional time constant τ of an idealised drive that holds the
        mean wheel speed with the torque −(I_R/τ)·Ω, distributed like the polar inertia
        (so it acts on the rigid rotation only and feeds no elastic mode).  ``None``:
        constant drive torque (the FMU's case).
        """
        lin = self.linear
        om = lin.at(s0, v, A_visc)  # validates
        op = OperatingPoint(s0, v)
        terms = contact_terms(lin.matrices, lin.params, op, lin.constants)
        # the structure's M̄ without the normal-load coupling (that part is in f_c here)
        M, _, _ = lin.reduced.system(terms, replace(lin.params, normal_load_coupling=False))
        m = lin.m
        Fc = -self._creep.T  # (m, 2)
        Bc = np.vstack([np.linalg.solve(M, Fc), np.zeros((m, 2))])
        Cc = np.hstack([self._creep, np.zeros((2, m))])
        b11 = terms.b11 if self.active else 0.0
        A0, Cn = om.A - b11 * (Bc @ Cc), None
        if self.active and lin.normal_load_coupled:  # linear: f = b11 c + μ0 ΔN; remove both
            Cn = lin.normal_load_rows(terms)
            A0 = A0 - terms.mu0 * (Bc @ Cn)
        if speed_hold is not None:
            if not (math.isfinite(speed_hold) and speed_hold > 0):
                raise WheelsetError([f"speed_hold = {speed_hold!r} s: must be a finite time "
                                     "constant > 0 (or None: constant drive torque)"], "speed hold")
            rho, I_R = self._rigid
            A0 = A0.copy()
            A0[:m, :m] -= np.linalg.solve(M, np.outer(rho, rho)) / (I_R * speed_hold)
        return NonlinearOperatingModel(A0, om.B, Bc, Cc, float(s0), float(v), terms.mu0,
                                       float(b11), lin.params.normal_load,
                                       lin.params.adhesion, self.active, Cn)

    def structure(self, s0: float, v: float):
        """Reduced (M, B0, K) of the elastic structure without the b11 term and without the
        normal-load coupling, both of which are in f_c here (for checks)."""
        lin = self.linear
        terms = contact_terms(lin.matrices, lin.params, OperatingPoint(s0, v), lin.constants)
        return lin.reduced.system(replace(terms, b11=0.0),
                                  replace(lin.params, normal_load_coupling=False))

    def axle_torque(self, x: np.ndarray) -> np.ndarray:
        """Dynamic torsional moment at mid-span [N·m] for state(s) ``x`` (…, n)."""
        return np.asarray(x)[..., self.linear.m:] @ self._axle

    def twist(self, x: np.ndarray) -> np.ndarray:
        d = self.linear._disp
        return np.asarray(x)[..., self.linear.m:] @ (d["phiL"] - d["phiR"])
