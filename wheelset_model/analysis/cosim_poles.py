"""Closed-loop poles of the co-simulated loop: which poles a pulse shows, the discrete-time
model of the co-simulation itself, and their identification from the records.

The co-simulation is a linear time-invariant *discrete* system at small amplitude: over each
communication step h the wheelset FMU advances its linear model exactly with the drive torque
held (zero-order hold), the drive FMU advances its equations with classical RK4 substeps with
the wheelset outputs held, and libcosim's Jacobi exchange hands each output to its input after
the step, so the drive torque -- which has feed-through from the slip -- reaches the wheelset
computed from the slip of one step earlier.  :func:`cosim_discrete_model` builds that system
from the python-control models (not from the FMUs); its poles, log(z)/h, are what an exact
identification of the records must return, and their distance from the continuous poles is
the error of the explicit coupling (it shrinks in proportion to h).
"""

from __future__ import annotations

import math

import numpy as np

from wheelset_model.analysis.drive_loop import (TWO_PI, ZERO_POLE, AntiSlipController,
                                               DriveParameters)
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.linear_model import discretise

#: Largest RK4 substep of the drive FMU (``examples/antislip_drive``) [s].
DRIVE_SUBSTEP = 1e-5
#: Hankel singular values above this fraction of the largest are signal
#: (:func:`identify_poles`).
ORDER_FLOOR = 1e-11


def excited_poles(cl, fmax_hz: float = 150.0, rtol: float = 1e-2) -> np.ndarray:
    """Poles of ``cl`` (Im ≥ 0, 0 < |λ| < 2π·fmax) whose modal residue from the input to the
    outputs (each scaled to unit norm) exceeds ``rtol`` of the largest: the modes a pulse
    shows in the outputs.  The defaults select the modes the drive torque reaches in the
    band of the torsion and slip loops; they are not set by what the identification can
    find: at the co-simulated points of ``docs/control.md``, ``rtol`` = 1e-4 and 400 Hz
    (13–14 poles, among them the overdamped 1st vertical bending, −11.7 Hz at 40 km/h with
    residue 1.3e-3, and modes up to 373 Hz) all agree within 0.5 % too (identification
    error ≤ 3e-3 of |λ|)."""
    A, B, C = np.asarray(cl.A), np.asarray(cl.B), np.asarray(cl.C)
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    Cn = C / np.linalg.norm(C, axis=1, keepdims=True)
    res = np.linalg.norm(Cn @ V, axis=0) * np.abs(W @ B[:, 0])
    keep = ((lam.imag >= -1e-9) & (np.abs(lam) > ZERO_POLE) & (np.abs(lam) < TWO_PI * fmax_hz)
            & (res > rtol * res.max()))
    p = lam[keep]
    return p[np.argsort(np.abs(p))]


def _drive_with_controller(controller, drive, speed, radius):
    """``(A, B, C, D)`` of drive + controller, inputs ``[Δs, w_L, torque_disturbance]``,
    output the coupling torque; states ``[ω_m, θ]`` then the controller's (none for
    ``controller`` None: motor torque 0)."""
    import warnings

    import control

    from wheelset_model.analysis.drive_loop import drive_statespace

    dr = drive_statespace(drive, speed, radius)
    if controller is None:
        B = np.asarray(dr.B, float)
        return (np.asarray(dr.A, float), np.column_stack([B[:, 0], 0 * B[:, 0], B[:, 2]]),
                np.asarray(dr.C, float), np.asarray(dr.D, float)[:, [0, 1, 2]] * [1, 0, 1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sys_ = control.interconnect(
            [dr, controller.statespace(speed, radius)],
            connections=[["drive.motor_torque", "controller.motor_torque"]],
            inplist=[["drive.slip_deviation", "controller.slip_deviation"],
                     ["controller.wheel_longitudinal_left"], ["drive.torque_disturbance"]],
            outlist=["drive.torque"],
            inputs=["slip_deviation", "wheel_longitudinal_left", "torque_disturbance"],
            outputs=["torque"])
    return tuple(np.asarray(m, float) for m in (sys_.A, sys_.B, sys_.C, sys_.D))


def rk4_map(A: np.ndarray, B: np.ndarray, h: float, substep: float = DRIVE_SUBSTEP):
    """``(P, Q)`` with z(t + h) = P z + Q u: classical RK4 on ż = A z + B u, u held,
    over ``ceil(h/substep)`` equal substeps (the drive FMU's ``do_step``)."""
    n = max(1, math.ceil(h / substep))
    M = A * (h / n)
    eye = np.eye(len(A))
    M2 = M @ M
    M3 = M2 @ M
    R = eye + M + M2 / 2 + M3 / 6 + M3 @ M / 24
    S = (eye + M / 2 + M2 / 6 + M3 / 24) @ B * (h / n)
    P, Q = eye, np.zeros_like(B)
    for _ in range(n):
        P, Q = R @ P, R @ Q + S
    return P, Q


def cosim_discrete_model(wheelset, controller: AntiSlipController | None,
                         drive: DriveParameters, speed: float, radius: float, step: float):
    """The libcosim co-simulation of the loop as a discrete system ``(F, G, H)`` over one
    communication step ``step`` [s] (module docstring): state ``[x_k, z_k, Δs_{k−1}]``
    (wheelset, drive + controller, the slip the drive's torque output was last computed
    from), input the motor-torque disturbance, outputs Δs, wheel twist [rad] and the
    coupling torque [N·m] after each step."""
    Aw, Bw, Cw = (np.asarray(m, float) for m in (wheelset.A, wheelset.B, wheelset.C))
    b = Bw[:, list(wheelset.input_labels).index("torque_excitation")][:, None]
    outs = list(wheelset.output_labels)
    c_s, c_w, c_t = (Cw[outs.index(k)] for k in ("slip_left", "wheel_longitudinal_left",
                                                  "wheel_twist"))
    Phi, Gam = discretise(Aw, b, step)
    Ad, Bd, Cd, Dd = _drive_with_controller(controller, drive, speed, radius)
    P, Q = rk4_map(Ad, Bd, step)
    n, m = len(Aw), len(Ad)
    F = np.zeros((n + m + 1, n + m + 1))
    # wheelset over the step: torque = C_d z_k + D_d,slip Δs_{k−1} (read before the exchange)
    F[:n, :n] = Phi
    F[:n, n:n + m] = Gam @ Cd
    F[:n, -1] = Gam[:, 0] * Dd[0, 0]
    # drive over the step: inputs Δs_k, w_L,k held
    F[n:n + m, :n] = np.outer(Q[:, 0], c_s) + np.outer(Q[:, 1], c_w)
    F[n:n + m, n:n + m] = P
    F[-1, :n] = c_s
    G = np.zeros((n + m + 1, 1))
    G[n:n + m, 0] = Q[:, 2]
    H = np.zeros((3, n + m + 1))
    H[0, :n], H[1, :n] = c_s, c_t
    H[2, n:n + m], H[2, -1] = Cd[0], Dd[0, 0]  # read after the step, before the exchange
    return F, G, H


def discrete_poles(F: np.ndarray, step: float) -> np.ndarray:
    """Continuous-equivalent poles log(z)/h [1/s] of a discrete state matrix (z ≠ 0)."""
    z = np.linalg.eigvals(F)
    return np.log(z[np.abs(z) > 1e-300].astype(complex)) / step


def hankel_order(singular_values: np.ndarray, floor: float = ORDER_FLOOR) -> int:
    """ERA order from the Hankel singular values: twice the number above ``floor`` of the
    largest (module docstring of :func:`identify_poles` for why)."""
    S = np.asarray(singular_values)
    return int(2 * np.sum(S > floor * S[0]))


def identify_poles(rec, slip: float, t_from: float, duration: float = 0.08,
                   sample: float = 1e-4, order: int | None = None, minus=None) -> np.ndarray:
    """Continuous-equivalent poles log(z)/Δt [1/s] from ERA (``control.era``) on the free
    response (``t_from`` … + ``duration`` [s], sampled every ``sample`` s) of slip, twist and
    coupling torque, each scaled to unit RMS.

    ``minus``: the record of the same run with the pulse reversed; ERA then works on the
    odd part (rec − minus)/2, in which every even power of the pulse (the quadratic term of
    μ(s) first) cancels, so that a pulse large enough to stand far above round-off still
    shows the contact's linearisation.  ``order`` None: :func:`hankel_order` -- the records
    are deterministic, the Hankel singular values fall to a round-off floor some 3e-13 of
    the largest, and the weak real poles sit just above it (at s0 = 0.014, 40 km/h the
    signal has 33 values above 1e-11: ERA of order 20 or 24 puts the −40.6 Hz real pole
    70 % off, orders 36 … 196 all within 2e-4 of the co-simulation's discrete pole), so
    the order takes every value above the floor and as many again for the noise.
    """
    import control

    for r in (rec, minus):
        if r is not None and r.error:  # a truncated record would give ERA too little
            raise WheelsetError([f"identification run stopped at t = {r.error['time']:.6g} s: "
                                 f"{r.error['message']}"], "co-simulation poles")
    t = rec.time
    decimate = max(1, int(round(sample / (t[1] - t[0]))))
    sel = np.nonzero((t >= t_from - 1e-12) & (t <= t_from + duration + 1e-12))[0][::decimate]

    def signals(r):
        return np.array([r["wheelset.slip_left"][sel] - slip, r["wheelset.wheel_twist"][sel],
                         r["drive.torque"][sel]])

    Y = signals(rec) if minus is None else (signals(rec) - signals(minus)) / 2
    Y = Y / np.sqrt(np.mean(Y**2, axis=1, keepdims=True))
    rows = Y.shape[1] // 3
    cols = Y.shape[1] - rows - 2
    dt = (t[1] - t[0]) * decimate
    if order is None:
        _, S = control.era(Y[:, None, :], r=1, m=rows, n=cols, dt=dt)
        order = min(hankel_order(S), len(S))
    sysd, _ = control.era(Y[:, None, :], r=order, m=rows, n=cols, dt=dt)
    return discrete_poles(np.asarray(sysd.A), dt)


def compare_poles(predicted: np.ndarray, identified: np.ndarray):
    """Nearest identified pole to each predicted one and the relative errors |Δλ|/|λ|."""
    near = np.array([identified[int(np.argmin(np.abs(identified - p)))] for p in predicted])
    return near, np.abs(near - predicted) / np.abs(predicted)
