"""The traction drive of one bogie: two axle drive lines (motor, flexible coupling) under the
designed anti-slip controller, stepped exactly for inputs held over a communication step.

Each drive line is the drive loop of :mod:`wheelset_model.analysis.drive_loop`: motor inertia
J_m, coupling ``T_c = k_c·θ + d_c·(ω_m − Ω_w)``, the controller
:class:`~wheelset_model.analysis.drive_loop.AntiSlipController` on the tachometer speed, and
the motor torque ``T_e = T_d + K(s)·[Ω_w, w_L]`` with the demand T_d of the traction
characteristic.  In the vehicle the wheelset FMUs run with ``s0 = 0`` and the full adhesion law
(``contact_model = nonlinear``): their states are then the motion relative to rolling at the
body speed v, their slip output is the actual slip s, ``torque_excitation`` is the whole axle
torque, and the drive's wheel speed is ``Ω_w = v·s/r`` (the speed above rolling).  Written in
Ω_w instead of Δs, the matrices do not depend on v (v enters the drive loop only through
v·Δs/r), so one exact zero-order-hold map per step size serves the whole run.

Neglected, with their size on the default vehicle (``docs/vehicle.md``): the torque that
accelerates the rolling reference frame, (J_wheelset + J_m)·v̇/r, about 0.5 % of the demand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from wheelset_model.analysis.drive_loop import AntiSlipController, DriveParameters
from wheelset_model.errors import WheelsetError

#: Inputs of one drive line, in order: wheel speed above rolling Ω_w [rad/s], longitudinal
#: displacement of the drive-side wheel centre w_L [m], torque demand T_d [N·m].
LINE_INPUTS = ("wheel_speed", "wheel_longitudinal", "torque_demand")


@dataclass(frozen=True)
class DriveLine:
    """``ż = A z + B u``, ``T_c = C z + D u`` (u: :data:`LINE_INPUTS`; z: ``[ω_m, θ]`` and
    the controller's nine states), SI."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @classmethod
    def of(cls, drive: DriveParameters, controller: AntiSlipController | None,
           radius: float) -> "DriveLine":
        """The drive line of ``drive`` under ``controller`` (None: the open loop, T_e = T_d)
        for wheels of rolling ``radius`` [m]."""
        drive.check()
        J, k, d = drive.motor_inertia, drive.coupling_stiffness, drive.coupling_damping
        if controller is None:
            Ak, Bk, Ck, Dk = np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.zeros((1, 2))
        else:  # at speed = radius the controller's input v·Δs/r is Ω_w itself
            Ak, Bk, Ck, Dk = controller.check().matrices(radius, radius)
        nk = Ak.shape[0]
        A = np.zeros((2 + nk, 2 + nk))
        B = np.zeros((2 + nk, 3))
        A[0, :2] = [-d / J, -k / J]               # J ω̇_m = T_e − T_c
        A[1, 0] = 1.0                              # θ̇ = ω_m − Ω_w
        A[0, 2:] = Ck[0] / J                       # T_e = T_d + C_k x_k + D_k [Ω_w, w_L]
        B[0, :2] = Dk[0] / J
        B[0, 0] += d / J
        B[0, 2] = 1.0 / J
        B[1, 0] = -1.0
        A[2:, 2:], B[2:, :2] = Ak, Bk
        C = np.zeros((1, 2 + nk))
        C[0, :2] = [d, k]
        D = np.array([[-d, 0.0, 0.0]])
        return cls(A, B, C, D)

    def step_map(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Φ, Γ)`` of the exact zero-order hold over ``h`` [s]."""
        n, m = self.B.shape
        M = np.zeros((n + m, n + m))
        M[:n, :n], M[:n, n:] = self.A * h, self.B * h
        E = sla.expm(M)
        return E[:n, :n], E[:n, n:]


class BogieDrive:
    """Two drive lines (axles ``a`` and ``b`` of one bogie) sharing the torque demand of the
    traction characteristic; the state ``z`` of both, ``step`` and ``torques`` (SI)."""

    def __init__(self, drive: DriveParameters, controller: AntiSlipController | None,
                 radius: float):
        if not (np.isfinite(radius) and radius > 0):
            raise WheelsetError([f"r = {radius!r} m: must be > 0"], "bogie drive")
        self.line = DriveLine.of(drive, controller, radius)
        self.radius = float(radius)
        n = self.line.A.shape[0]
        self.z = np.zeros((2, n))
        self._maps: dict = {}

    def inputs(self, slips, wheel_longitudinal, speed: float, demand: float) -> np.ndarray:
        """Rows of :data:`LINE_INPUTS` for the two axles from their slips [1], drive-side
        wheel displacements [m], the speed [m/s] and the torque demand per axle [N·m]."""
        u = np.empty((2, 3))
        u[:, 0] = speed * np.asarray(slips, float) / self.radius
        u[:, 1] = wheel_longitudinal
        u[:, 2] = demand
        return u

    def torques(self, u: np.ndarray) -> np.ndarray:
        """Coupling torques to the two axles [N·m] at the current state and inputs ``u``."""
        L = self.line
        return self.z @ L.C[0] + u @ L.D[0]

    def motor_torques(self, u: np.ndarray) -> np.ndarray:
        """Electrical motor torques T_e = J_m·ω̇_m + T_c [N·m] at the current state and inputs
        ``u`` (J_m = 1/B[0, 2], the demand's input column)."""
        L = self.line
        return (self.z @ L.A[0] + u @ L.B[0]) / L.B[0, 2] + self.torques(u)

    def step(self, u: np.ndarray, h: float) -> None:
        """Advance both drive lines by ``h`` [s] with the inputs ``u`` held."""
        m = self._maps.get(h)
        if m is None:
            if not (np.isfinite(h) and h > 0):
                raise WheelsetError([f"step size = {h!r} s: must be > 0"], "bogie drive")
            m = self._maps[h] = self.line.step_map(h)
        Phi, Gam = m
        self.z = self.z @ Phi.T + u @ Gam.T
