"""The traction-drive loop around the linear wheelset model: plant, anti-slip controller,
closed loop, mode classification and loop margins (python-control).

Plant (SI, motor quantities referred to the axle).  The wheelset model
(:meth:`~wheelset_model.rail.linear_model.LinearWheelsetModel.to_statespace`, input
``torque_excitation``) carries the coupling torque ``T_c = k_c·θ + d_c·(ω_m − Ω_w)`` of a
flexible coupling (``d_c = 2·ζ_c·√(k_c·J_m)``) to a motor rotor of inertia ``J_m``:

    J_m ω̇_m = T_e − T_c,    θ̇ = ω_m − Ω_w,    Ω_w = v·Δs/r

Ω_w is the drive-side wheel's speed deviation as a tachometer gives it, Δs = slip_left − s0
(eq 24).  This is the mechanics of ``examples/traction_drive``.  The controller closes the
loop from Δs to the electrical torque T_e; the loop is broken there for the margins
(negative feedback, ``L = −K(s)·P(s)``, P: T_e → Δs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from wheelset_model.errors import Checked

TWO_PI = 2.0 * np.pi

#: Modes above this frequency [Hz] are outside the requirements (the model's band).
BAND_HZ = 400.0

#: Poles smaller than this [1/s] are the free rotation angle (λ = 0).
ZERO_POLE = 1e-5


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class DriveParameters(Checked):
    """Mechanics of the traction drive (the defaults of ``examples/traction_drive``).

    Attributes
    ----------
    motor_inertia : float
        J_m, rotor inertia referred to the axle [kg·m²], > 0.
    coupling_stiffness : float
        k_c, torsional stiffness of the flexible coupling [N·m/rad], > 0.
    coupling_damping_ratio : float
        ζ_c, coupling damping ``d_c = 2·ζ_c·√(k_c·J_m)`` [1], >= 0.
    """

    _check_context = "drive parameters"

    motor_inertia: float = 20.0
    coupling_stiffness: float = 1.0e6
    coupling_damping_ratio: float = 0.5

    def validate(self) -> list[str]:
        p = []
        for name, positive in (("motor_inertia", True), ("coupling_stiffness", True),
                               ("coupling_damping_ratio", False)):
            x = getattr(self, name)
            if not (_finite(x) and (x > 0 if positive else x >= 0)):
                p.append(f"{name} = {x!r}: must be a finite number {'> 0' if positive else '>= 0'}")
        return p

    @property
    def coupling_damping(self) -> float:
        """d_c [N·m·s/rad]."""
        return 2.0 * self.coupling_damping_ratio * math.sqrt(self.coupling_stiffness
                                                             * self.motor_inertia)

    def to_dict(self) -> dict:
        return {"J_m": self.motor_inertia, "k_c": self.coupling_stiffness,
                "zeta_c": self.coupling_damping_ratio}


@dataclass(frozen=True)
class AntiSlipController(Checked):
    """Anti-slip controller on the drive-side wheel's rotation speed.

    Measurement: the tachometer speed Ω_t = φ̇_L = (v·Δs + ẇ_L)/r, here rebuilt from the
    wheelset's ``slip_left`` (Δs = s − s0) and ``wheel_longitudinal_left`` (w_L), through
    a sensor filter 1/(τ_m s + 1) (the derivative of w_L is the filtered one).  The slip
    itself is not used: it contains ẇ_L, the longitudinal bending of the axle at the
    wheel, and feeding it back takes damping from the 55 Hz longitudinal bending mode.

    Control law (negative feedback):

        T_e = −K_Ω/(τ_Ω s + 1)·Ω_f − K_a·s/(τ_a s + 1)·N(s)·N_h(s)·Λ(s)·Ω_f,
        N(s) = (s² + 2ζ_z ω_n s + ω_n²)/(s² + 2ζ_p ω_n s + ω_n²),
        N_h(s) = (s² + 2ζ_hz ω_h s + ω_h²)/(s² + 2ζ_hp ω_h s + ω_h²),
        Λ(s) = (τ_z s + 1)/(τ_p s + 1)

    * slip-speed branch: a damper K_Ω on the wheel speed against the negative adhesion
      damping 2·N0·r²·μ'/v of the falling branch (eq 27), which in these units changes
      little with v, so one K_Ω holds the slip pole on the whole speed range;
    * torsion branch: feedback of the wheel's angular acceleration (a virtual inertia K_a)
      for the 80 Hz torsion mode, which the motor reaches through the coupling about 90°
      late; the notch N between the longitudinal bending (≈ 55 Hz) and the torsion
      (≈ 80 Hz) mode lags below and leads above its frequency, so that the branch damps
      the torsion without taking damping from the bending mode;
    * the lead Λ (τ_z > τ_p) on the torsion branch gives back phase at the torsion
      frequency that the acceleration filter τ_a takes, so that τ_a can roll the branch off
      below the torsion (where the drive-line mode and the slip loop's crossover are) while the
      branch still acts on the torsion mode with the phase it needs (τ_z = τ_p: no lead);
    * the second notch N_h at the 163 Hz longitudinal bending mode takes back the gain the
      lead adds there (ζ_hz = ζ_hp: no notch).

    Attributes
    ----------
    speed_gain : float
        K_Ω [N·m·s/rad], >= 0.
    speed_filter : float
        τ_Ω [s], > 0.
    inertia_gain : float
        K_a [kg·m²], >= 0.
    torsion_filter : float
        τ_a [s], > 0.
    notch_frequency : float
        ω_n [rad/s], > 0.
    notch_zero_damping, notch_pole_damping : float
        ζ_z, ζ_p [1], >= 0 and > 0.
    sensor_filter : float
        τ_m [s], > 0.
    lead_zero, lead_pole : float
        τ_z, τ_p of the torsion branch's lead [s], > 0 (equal: no lead).
    high_notch_frequency : float
        ω_h [rad/s], > 0.
    high_notch_zero_damping, high_notch_pole_damping : float
        ζ_hz, ζ_hp [1], >= 0 and > 0 (equal: no notch).
    """

    _check_context = "anti-slip controller"

    speed_gain: float
    speed_filter: float
    inertia_gain: float
    torsion_filter: float
    notch_frequency: float
    notch_zero_damping: float
    notch_pole_damping: float
    sensor_filter: float = 5.0e-4
    lead_zero: float = 1.0e-3
    lead_pole: float = 1.0e-3
    high_notch_frequency: float = 1000.0
    high_notch_zero_damping: float = 0.5
    high_notch_pole_damping: float = 0.5

    _POSITIVE = ("speed_filter", "torsion_filter", "notch_frequency", "notch_pole_damping",
                 "sensor_filter", "lead_zero", "lead_pole", "high_notch_frequency",
                 "high_notch_pole_damping")

    def validate(self) -> list[str]:
        p = []
        for name in ("speed_gain", "inertia_gain", "notch_zero_damping",
                     "high_notch_zero_damping") + self._POSITIVE:
            x = getattr(self, name)
            strict = name in self._POSITIVE
            if not (_finite(x) and (x > 0 if strict else x >= 0)):
                p.append(f"{name} = {x!r}: must be a finite number {'> 0' if strict else '>= 0'}")
        return p

    def scaled(self, factor: float) -> "AntiSlipController":
        """The controller with both gains multiplied by ``factor`` [1]."""
        return replace(self, speed_gain=self.speed_gain * factor,
                       inertia_gain=self.inertia_gain * factor)

    def matrices(self, speed: float, radius: float):
        """``(A, B, C, D)`` from ``[Δs [1], w_L [m]]`` to T_e [N·m] at speed [m/s] and
        rolling radius [m].  States ``[y, x, z, a, n_1, n_2, m_1, m_2, l]``: sensor filter of
        v·Δs/r and of w_L, speed filter, acceleration filter, notch, second notch, lead."""
        tm, tO, ta = self.sensor_filter, self.speed_filter, self.torsion_filter
        w, zz, zp = self.notch_frequency, self.notch_zero_damping, self.notch_pole_damping
        wh, hz, hp = (self.high_notch_frequency, self.high_notch_zero_damping,
                      self.high_notch_pole_damping)
        tz, tp = self.lead_zero, self.lead_pole
        e = np.eye(9)
        c_om = e[0] - e[1] / (radius * tm)          # Ω_f = c_om·X + d_om·U
        d_om = np.array([0.0, 1.0 / (radius * tm)])
        c_acc, d_acc = (c_om - e[3]) / ta, d_om / ta  # s/(τ_a s + 1)·Ω_f
        c_n = c_acc + 2 * (zz - zp) * w * e[5]        # N(s)·(the above), feed-through d_acc
        c_h = c_n + 2 * (hz - hp) * wh * e[7]         # N_h(s)·N(s)·(...), the same
        A = np.vstack([-e[0] / tm, -e[1] / tm, (c_om - e[2]) / tO, (c_om - e[3]) / ta, e[5],
                       -w * w * e[4] - 2 * zp * w * e[5] + c_acc, e[7],
                       -wh * wh * e[6] - 2 * hp * wh * e[7] + c_n, (c_h - e[8]) / tp])
        B = np.vstack([[speed / (radius * tm), 0.0], [0.0, 1.0 / tm], d_om / tO, d_om / ta,
                       [0.0, 0.0], d_acc, [0.0, 0.0], d_acc, d_acc / tp])
        C = -self.speed_gain * e[2] - self.inertia_gain * (tz / tp * c_h + (1 - tz / tp) * e[8])
        D = -self.inertia_gain * tz / tp * d_acc
        return A, B, C[None, :], D[None, :]

    def statespace(self, speed: float, radius: float):
        """``control.StateSpace`` named ``controller``: inputs ``slip_deviation`` (Δs) and
        ``wheel_longitudinal_left`` (w_L), output ``motor_torque`` (T_e)."""
        import control

        return control.ss(*self.matrices(speed, radius),
                          inputs=["slip_deviation", "wheel_longitudinal_left"],
                          outputs=["motor_torque"],
                          states=["y", "x", "z", "a", "n_1", "n_2", "m_1", "m_2", "l"],
                          name="controller")

    def frequency_response(self, omega: np.ndarray, speed: float, radius: float) -> np.ndarray:
        """K(jω), shape (len(omega), 2): T_e per Δs and per w_L at ``omega`` [rad/s], from the
        transfer functions of the class docstring (closed form; the state-space realisation
        of :meth:`matrices` is tested against it)."""
        s = 1j * np.asarray(omega, float)
        F = self.speed_feedback(omega) / radius
        return np.column_stack([F * speed, F * s])

    def speed_feedback(self, omega: np.ndarray) -> np.ndarray:
        """H(jω) = −G(jω)/(τ_m jω + 1): T_e [N·m] per tachometer speed Ω_t [rad/s] at
        ``omega`` [rad/s] (:meth:`frequency_response` is H·[v, jω]/r)."""
        s = 1j * np.asarray(omega, float)
        w, zz, zp = self.notch_frequency, self.notch_zero_damping, self.notch_pole_damping
        notch = (s * s + 2 * zz * w * s + w * w) / (s * s + 2 * zp * w * s + w * w)
        wh, hz, hp = (self.high_notch_frequency, self.high_notch_zero_damping,
                      self.high_notch_pole_damping)
        notch = notch * (s * s + 2 * hz * wh * s + wh * wh) / (s * s + 2 * hp * wh * s + wh * wh)
        lead = (self.lead_zero * s + 1) / (self.lead_pole * s + 1)
        G = (self.speed_gain / (self.speed_filter * s + 1)
             + self.inertia_gain * s * notch * lead / (self.torsion_filter * s + 1))
        return -G / (self.sensor_filter * s + 1)

    @classmethod
    def from_dict(cls, d: dict) -> "AntiSlipController":
        """Inverse of :meth:`to_dict` (a band of ``design-antislip --json``; extra keys are
        ignored).

        Raises
        ------
        WheelsetError
            A missing key, or a value :meth:`validate` refuses.
        """
        from wheelset_model.errors import WheelsetError

        keys = {"speed_gain": "K_speed", "speed_filter": "tau_speed",
                "inertia_gain": "K_accel", "torsion_filter": "tau_accel",
                "notch_zero_damping": "notch_zero_damping",
                "notch_pole_damping": "notch_pole_damping", "sensor_filter": "tau_sensor",
                "lead_zero": "tau_lead_zero", "lead_pole": "tau_lead_pole",
                "high_notch_zero_damping": "high_notch_zero_damping",
                "high_notch_pole_damping": "high_notch_pole_damping"}
        hz = {"notch_frequency": "notch_frequency_hz",
              "high_notch_frequency": "high_notch_frequency_hz"}
        missing = [k for k in [*keys.values(), *hz.values()] if k not in d]
        if missing:
            raise WheelsetError([f"{k}: missing" for k in missing], "anti-slip controller")
        return cls(**{f: d[k] for f, k in keys.items()},
                   **{f: TWO_PI * d[k] for f, k in hz.items()}).check()

    def to_dict(self) -> dict:
        """Parameters in SI (the notch frequency also in Hz)."""
        return {"structure": "tachometer-speed feedback + wheel-acceleration feedback with "
                             "two notches and a lead",
                "K_speed": self.speed_gain, "tau_speed": self.speed_filter,
                "K_accel": self.inertia_gain, "tau_accel": self.torsion_filter,
                "notch_frequency_hz": self.notch_frequency / TWO_PI,
                "notch_zero_damping": self.notch_zero_damping,
                "notch_pole_damping": self.notch_pole_damping,
                "tau_sensor": self.sensor_filter,
                "tau_lead_zero": self.lead_zero, "tau_lead_pole": self.lead_pole,
                "high_notch_frequency_hz": self.high_notch_frequency / TWO_PI,
                "high_notch_zero_damping": self.high_notch_zero_damping,
                "high_notch_pole_damping": self.high_notch_pole_damping}


def drive_statespace(drive: DriveParameters, speed: float, radius: float):
    """The drive mechanics as a ``control.StateSpace`` named ``drive``: inputs
    ``slip_deviation`` (Δs, from the wheelset), ``motor_torque`` (T_e, from the controller)
    and ``torque_disturbance`` (added to T_e), output ``torque`` (T_c, to the wheelset's
    ``torque_excitation``)."""
    import control

    J, k, d = drive.motor_inertia, drive.coupling_stiffness, drive.coupling_damping
    g = speed / radius
    A = [[-d / J, -k / J], [1.0, 0.0]]
    B = [[d * g / J, 1 / J, 1 / J], [-g, 0.0, 0.0]]
    return control.ss(A, B, [[d, k]], [[-d * g, 0.0, 0.0]], states=["w_m", "theta"],
                      inputs=["slip_deviation", "motor_torque", "torque_disturbance"],
                      outputs=["torque"], name="drive")


def closed_loop_statespace(wheelset, controller: AntiSlipController | None,
                           drive: DriveParameters, speed: float, radius: float):
    """Wheelset + drive (+ controller) with ``control.interconnect``: input
    ``torque_disturbance`` [N·m], outputs ``slip_left`` (Δs), ``wheel_twist`` [rad] and the
    coupling ``torque`` [N·m].  An independent assembly of :meth:`LoopPlant.closed_loop`."""
    import warnings

    import control

    systems = [wheelset, drive_statespace(drive, speed, radius)]
    conn = [["drive.slip_deviation", f"{wheelset.name}.slip_left"],
            [f"{wheelset.name}.torque_excitation", "drive.torque"]]
    if controller is not None:
        systems.append(controller.statespace(speed, radius))
        conn += [["controller.slip_deviation", f"{wheelset.name}.slip_left"],
                 ["controller.wheel_longitudinal_left",
                  f"{wheelset.name}.wheel_longitudinal_left"],
                 ["drive.motor_torque", "controller.motor_torque"]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the wheelset's unused inputs and outputs
        return control.interconnect(
            systems, connections=conn, inplist=["drive.torque_disturbance"],
            outlist=[f"{wheelset.name}.slip_left", f"{wheelset.name}.wheel_twist",
                     "drive.torque"], inputs=["torque_disturbance"],
            outputs=["slip_left", "wheel_twist", "torque"], name="closed_loop")


@dataclass(frozen=True)
class LoopPlant:
    """Wheelset + drive mechanics at one operating point, input T_e [N·m].

    States: the wheelset's ``[η̇; η]`` (2m), then ``[ω_m, θ]``.  ``C`` rows: Δs [1], the left
    wheel's longitudinal displacement w_L [m] (the controller's inputs) and the wheel twist
    [rad].  Build with :meth:`from_wheelset`.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    slip: float
    speed: float
    radius: float
    drive: DriveParameters
    n_wheelset: int

    @classmethod
    def from_wheelset(cls, wheelset, slip: float, speed: float, radius: float,
                      drive: DriveParameters = DriveParameters()) -> "LoopPlant":
        """From a wheelset ``control.StateSpace`` with the FMU's names (its y0 is not in the
        LTI model, so ``slip_left`` is already Δs)."""
        drive.check()
        A, B, C = np.asarray(wheelset.A), np.asarray(wheelset.B), np.asarray(wheelset.C)
        b = B[:, list(wheelset.input_labels).index("torque_excitation")]
        outs = list(wheelset.output_labels)
        cs, cw, ct = (C[outs.index(k)] for k in ("slip_left", "wheel_longitudinal_left",
                                                  "wheel_twist"))
        n = A.shape[0]
        J, k, d = drive.motor_inertia, drive.coupling_stiffness, drive.coupling_damping
        g = speed / radius
        Ap = np.zeros((n + 2, n + 2))
        Ap[:n, :n] = A - d * g * np.outer(b, cs)
        Ap[:n, n], Ap[:n, n + 1] = d * b, k * b
        Ap[n, :n], Ap[n, n], Ap[n, n + 1] = d * g * cs / J, -d / J, -k / J
        Ap[n + 1, :n], Ap[n + 1, n] = -g * cs, 1.0
        Bp = np.zeros((n + 2, 1))
        Bp[n, 0] = 1 / J
        Cp = np.zeros((3, n + 2))
        Cp[0, :n], Cp[1, :n], Cp[2, :n] = cs, cw, ct
        return cls(Ap, Bp, Cp, float(slip), float(speed), float(radius), drive, n)

    def closed_loop(self, controller: AntiSlipController | None) -> np.ndarray:
        """State matrix with the controller (states appended); ``None``: T_e = 0."""
        if controller is None:
            return self.A
        Ac, Bc, Cc, Dc = controller.matrices(self.speed, self.radius)
        N, m = self.A.shape[0], Ac.shape[0]
        cy = self.C[:2]
        A = np.zeros((N + m, N + m))
        A[:N, :N] = self.A + self.B @ Dc @ cy
        A[:N, N:] = self.B @ Cc
        A[N:, :N] = Bc @ cy
        A[N:, N:] = Ac
        return A

    def modal_residues(self, modal=None):
        """``(λ, R)``: poles [1/s] and residues ``R[k, i]`` of T_e → output i (modal form
        P_i(s) = Σ_k R[k, i]/(s − λ_k); the plant has no feed-through); ``modal``: ``(λ, V)``
        of ``A`` when already known."""
        lam, V = modal if modal is not None else np.linalg.eig(self.A)
        right = np.linalg.solve(V, self.B[:, 0])
        return lam, (self.C @ V).T * right[:, None]

    def frequency_response(self, omega: np.ndarray, residues=None) -> np.ndarray:
        """P(jω), shape (len(omega), 3): T_e → Δs, w_L, twist at ``omega`` [rad/s]."""
        lam, R = residues if residues is not None else self.modal_residues()
        s = 1j * np.asarray(omega, float)
        return (1.0 / (s[:, None] - lam[None, :])) @ R
