"""The designed loop verified in time: the controller as an FMU co-simulated with WheelsetRail.fmu,
and the closed-loop poles of python-control against the poles identified from the co-simulation.

The master is a *runner* (:class:`Runner`): a callable from :class:`CosimSetup` to
:class:`CosimRecord`; :class:`FmpyRunner` is a fixed-step master on fmpy, libcosim plugs in alike.

Checks (:func:`verify_cosimulation`), at one operating point:

* run-away: a motor-torque pulse, nonlinear contact, 2 s: the wheelset FMU must not stop
  (it stops with fmi2Error when |s| ≥ 1) and the slip must return to s0;
* torsion: the wheel twist's envelope over the last 10 % of the run below 10 % of its peak;
* poles: a small pulse, with both signs on the nonlinear contact (the odd part of the response
  is its linearisation), ERA (``control.era``, order from the Hankel singular values) on the free
  response of slip, twist and coupling torque, each predicted pole that the pulse excites
  compared with the nearest identified one, |Δλ|/|λ|, and with the nearest pole of the
  co-simulation's own discrete model (:mod:`~.cosim_poles`): identification vs coupling error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from wheelset_model.analysis.cosim_poles import (compare_poles, cosim_discrete_model,  # noqa: F401
                                                 discrete_poles, excited_poles, identify_poles)
from wheelset_model.analysis.drive_loop import TWO_PI, AntiSlipController, DriveParameters, closed_loop_statespace


@dataclass(frozen=True)
class Connection:
    """Output ``source.output`` feeds input ``target.input`` (FMU instance names)."""

    source: str
    output: str
    target: str
    input: str


@dataclass(frozen=True)
class CosimSetup:
    """Everything a master needs: FMU files by instance name, start values, connections (in
    the order a Gauss–Seidel master resolves them), piecewise-constant stimuli
    ``(instance, input, function of t)``, recorded ``(instance, variable)``, stop time and
    fixed communication step [s]."""

    fmus: dict
    start_values: dict
    connections: tuple
    stimuli: tuple
    record: tuple
    stop_time: float
    step: float


@dataclass
class CosimRecord:
    """Recorded signals ``"instance.variable"`` at ``time`` [s]; ``error``: ``{"time",
    "message"}`` when an FMU refused a step (the run stops there), else None."""

    time: np.ndarray
    signals: dict
    error: dict | None = None

    def __getitem__(self, key) -> np.ndarray:
        return self.signals[key]


class Runner(Protocol):
    """A co-simulation master.  A master that hands each output to its input after the step
    (libcosim's fixed-step exchange) says so with ``late_feedthrough = True``: then the
    co-simulation's own discrete poles are compared too (:class:`CosimVerification`)."""

    def __call__(self, setup: CosimSetup) -> CosimRecord: ...


class FmpyRunner:
    """Fixed-step master on fmpy ``FMU2Slave`` (through
    :class:`~wheelset_model.analysis.identification.FmuSession`).  Per step: connections in order
    (an input is set before the next output is read, so a feed-through output sees it),
    stimuli, record, then every FMU steps over h."""

    name = "fmpy"
    #: the drive torque reaches the wheelset computed from the same step's slip (Gauss–Seidel)
    late_feedthrough = False

    def __init__(self, work_dir=None):
        self.work_dir = work_dir

    def __call__(self, setup: CosimSetup) -> CosimRecord:
        from fmpy.fmi1 import FMICallException

        from wheelset_model.analysis.identification import FmuSession

        sessions = {}
        rec = {f"{i}.{v}": [] for i, v in setup.record}
        times, error = [], None
        try:
            for name, path in setup.fmus.items():
                unzip = None if self.work_dir is None else f"{self.work_dir}/{name}"
                try:
                    sessions[name] = FmuSession(path, setup.start_values.get(name, {}),
                                                setup.step, unzip, name)
                except FMICallException as exc:  # refused in initialisation
                    return CosimRecord(np.array([]), {k: np.array([]) for k in rec},
                                       {"time": 0.0, "message": f"{name}: {exc}"})
            n = int(round(setup.stop_time / setup.step))
            for k in range(n + 1):
                t = k * setup.step
                for c in setup.connections:
                    sessions[c.target].set(c.input, sessions[c.source].get(c.output))
                for inst, var, f in setup.stimuli:
                    sessions[inst].set(var, f(t))
                times.append(t)
                for inst, var in setup.record:
                    rec[f"{inst}.{var}"].append(sessions[inst].get(var))
                if k == n:
                    break
                try:
                    for s in sessions.values():
                        s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=setup.step)
                except FMICallException as exc:
                    error = {"time": t, "message": str(exc)}
                    break
        finally:
            for s in sessions.values():
                s.close()
        return CosimRecord(np.array(times), {k: np.array(v) for k, v in rec.items()}, error)


class LibcosimRunner:
    """libcosim's fixed-step algorithm (:func:`~wheelset_model.analysis.cosim.
    run_libcosim_system`): every FMU steps over h, then each output goes to its connected input
    for the next step (the inputs of a feed-through output see the previous step's values).
    Stimuli are input overrides, set at each communication point where their value changes.
    Recorded values are those after each step, at t = h, 2h, ..."""

    name = "libcosim"
    #: the drive torque reaches the wheelset computed from the previous step's slip
    late_feedthrough = True

    def __call__(self, setup: CosimSetup) -> CosimRecord:
        from wheelset_model.analysis.cosim import System, run_libcosim_system

        n = int(round(setup.stop_time / setup.step))
        events, last = [], {}
        for k in range(n):
            t = k * setup.step
            for inst, var, f in setup.stimuli:
                value = float(f(t))
                if last.get((inst, var)) != value:
                    events.append((t, inst, var, value))
                    last[(inst, var)] = value
        system = System(dict(setup.fmus), setup.step,
                        {k: dict(v) for k, v in setup.start_values.items()},
                        tuple((c.source, c.output, c.target, c.input)
                              for c in setup.connections))
        record: dict = {}
        for inst, var in setup.record:
            record.setdefault(inst, []).append(var)
        res = run_libcosim_system(system, setup.stop_time, record, events)
        signals = {f"{i}.{v}": res[f"{i}.{v}"] for i, v in setup.record}
        return CosimRecord(res["time"], signals, res["error"])


def default_runner():
    """libcosim when libcosimpy is installed (the test extra has it), else the fmpy master."""
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        return FmpyRunner()
    return LibcosimRunner()


def controller_start_values(controller: AntiSlipController | None, drive: DriveParameters,
                            slip: float, speed: float, radius: float) -> dict:
    """Parameters of ``examples/antislip_drive`` (AntiSlipDrive.fmu); None: gains 0."""
    sv = {"J_m": drive.motor_inertia, "k_c": drive.coupling_stiffness,
          "zeta_c": drive.coupling_damping_ratio, "s0": slip, "v": speed, "r": radius,
          "c_speed": 0.0, "K_accel": 0.0}
    if controller is not None:
        sv.update({"c_speed": controller.speed_gain / radius**2, "tau_speed": controller.speed_filter,
                   "K_accel": controller.inertia_gain, "tau_accel": controller.torsion_filter,
                   "omega_notch": controller.notch_frequency,
                   "zeta_notch_zero": controller.notch_zero_damping,
                   "zeta_notch_pole": controller.notch_pole_damping,
                   "tau_sensor": controller.sensor_filter,
                   "tau_lead_zero": controller.lead_zero, "tau_lead_pole": controller.lead_pole,
                   "omega_notch2": controller.high_notch_frequency,
                   "zeta_notch2_zero": controller.high_notch_zero_damping,
                   "zeta_notch2_pole": controller.high_notch_pole_damping})
    return sv


def loop_setup(wheelset_fmu, drive_fmu, slip, speed, controller, drive, radius, *,
               preset="full", contact_model="nonlinear", pulse=2000.0, pulse_time=5e-3,
               stop_time=2.0, step=1e-4) -> CosimSetup:
    """The two-FMU loop: ``slip_left`` and ``wheel_longitudinal_left`` to the drive, its
    ``torque`` to ``torque_excitation``; a motor-torque pulse of ``pulse`` N·m over
    ``pulse_time`` s at t = 0."""
    return CosimSetup(
        fmus={"wheelset": wheelset_fmu, "drive": drive_fmu},
        start_values={"wheelset": {"preset": preset, "s0": slip, "v": speed,
                                   "contact_model": contact_model},
                      "drive": controller_start_values(controller, drive, slip, speed, radius)},
        connections=(Connection("wheelset", "slip_left", "drive", "wheel_slip"),
                     Connection("wheelset", "wheel_longitudinal_left", "drive",
                                "wheel_longitudinal"),
                     Connection("drive", "torque", "wheelset", "torque_excitation")),
        stimuli=(("drive", "torque_disturbance",
                  lambda t: pulse if t < pulse_time - 1e-12 else 0.0),),
        record=(("wheelset", "slip_left"), ("wheelset", "wheel_twist"), ("drive", "torque")),
        stop_time=stop_time, step=step)


@dataclass
class CosimVerification:
    """Result at one operating point (SI; poles in 1/s).  ``predicted``: the python-control
    poles compared; ``identified`` (``_linear``: linear-contact FMU): the nearest identified
    pole to each; ``discrete``: the nearest pole of the co-simulation's own discrete model
    (:func:`~wheelset_model.analysis.cosim_poles.cosim_discrete_model`, as log(z)/h), which
    splits each error into identification (identified vs discrete) and explicit coupling
    (discrete vs predicted)."""

    slip: float
    speed: float
    runner: str
    runaway: dict | None
    final_slip_deviation: float
    peak_slip_deviation: float
    twist_decay: float
    predicted: np.ndarray
    identified: np.ndarray
    relative_errors: np.ndarray
    identified_linear: np.ndarray
    relative_errors_linear: np.ndarray
    open_loop_runaway: dict | None = None
    discrete: np.ndarray | None = None

    @property
    def max_relative_error(self) -> float:
        return float(self.relative_errors.max()) if len(self.relative_errors) else np.nan

    @property
    def oscillatory(self) -> np.ndarray:
        """Mask of the compared poles that are complex (|Im λ| > 1e-6·|λ|)."""
        return np.abs(self.predicted.imag) > 1e-6 * np.abs(self.predicted)

    def _max(self, errors, mask) -> float | None:
        e = errors[mask]
        return float(e.max()) if len(e) else None

    @property
    def max_relative_error_oscillatory(self) -> float:
        """Largest |Δλ|/|λ| over the complex poles (nonlinear contact)."""
        e = self._max(self.relative_errors, self.oscillatory)
        return np.nan if e is None else e

    @property
    def coupling_errors(self) -> np.ndarray:
        """|discrete − predicted|/|λ|: the pole shift of the explicit coupling (NaN when the
        master's exchange has no discrete model here: ``late_feedthrough`` not set)."""
        if self.discrete is None:
            return np.full(len(self.predicted), np.nan)
        return np.abs(self.discrete - self.predicted) / np.abs(self.predicted)

    def identification_errors(self, linear: bool = False) -> np.ndarray:
        """|identified − discrete|/|λ|: the identification's own error (NaN: as above)."""
        if self.discrete is None:
            return np.full(len(self.predicted), np.nan)
        ident = self.identified_linear if linear else self.identified
        return np.abs(ident - self.discrete) / np.abs(self.predicted)

    def passed(self, pole_tolerance: float = 0.01) -> bool:
        """No run-away, decay, and every compared pole within ``pole_tolerance`` on both
        contact models."""
        return bool(self.runaway is None and self.twist_decay < 0.1
                    and self.final_slip_deviation < 0.1 * self.peak_slip_deviation
                    and len(self.predicted) > 0
                    and self.max_relative_error < pole_tolerance
                    and self.relative_errors_linear.max() < pole_tolerance)

    def to_dict(self) -> dict:
        from wheelset_model.units import ms_to_kmh

        real, lin = ~self.oscillatory, self.relative_errors_linear
        coupling = self.coupling_errors if self.discrete is not None else None
        poles = []
        for k, (p, i, e) in enumerate(zip(self.predicted, self.identified,
                                          self.relative_errors)):
            row = {"predicted_hz": [p.real / TWO_PI, p.imag / TWO_PI],
                   "identified_hz": [i.real / TWO_PI, i.imag / TWO_PI],
                   "relative_error": float(e), "relative_error_linear_contact": float(lin[k])}
            if coupling is not None:
                d = self.discrete[k]
                row.update({"cosim_discrete_hz": [d.real / TWO_PI, d.imag / TWO_PI],
                            "coupling_error": float(coupling[k]),
                            "identification_error": float(self.identification_errors()[k])})
            poles.append(row)
        out = {"s0": self.slip, "speed_kmh": ms_to_kmh(self.speed), "runner": self.runner,
               "runaway": self.runaway, "peak_slip_deviation": self.peak_slip_deviation,
               "final_slip_deviation": self.final_slip_deviation,
               "twist_decay": self.twist_decay,
               "open_loop_runaway": self.open_loop_runaway, "poles": poles,
               "max_relative_error": self.max_relative_error,
               "max_relative_error_oscillatory": self.max_relative_error_oscillatory,
               "max_relative_error_oscillatory_linear_contact": self._max(lin, self.oscillatory),
               "max_relative_error_linear_contact": self._max(lin, np.ones(len(lin), bool)),
               "max_relative_error_real": self._max(self.relative_errors, real),
               "max_relative_error_real_linear_contact": self._max(lin, real),
               "passed": self.passed()}
        if coupling is not None:
            out["max_coupling_error"] = float(coupling.max())
            out["max_identification_error"] = float(max(self.identification_errors().max(),
                                                        self.identification_errors(True).max()))
        return out


def _envelope_ratio(x: np.ndarray, tail: float = 0.1) -> float:
    """max |x| over the last ``tail`` of the record / max |x| overall."""
    n = max(1, int(len(x) * tail))
    peak = np.abs(x).max()
    return float(np.abs(x[-n:]).max() / peak) if peak > 0 else 0.0


#: Width of the identification runs' pulse [s] (same impulse as 5 ms at id_pulse; docs/control.md).
ID_PULSE_WIDTH = 1e-3


def verify_cosimulation(wheelset_fmu, drive_fmu, model, slip: float, speed: float,
                        controller: AntiSlipController | None,
                        drive: DriveParameters = DriveParameters(),
                        runner: Callable[[CosimSetup], CosimRecord] | None = None, *,
                        stop_time: float = 2.0, step: float = 1e-4, pulse: float = 2000.0,
                        id_pulse: float = 0.5, id_step: float = 1e-5,
                        id_duration: float = 0.08, id_sample: float = 2e-5,
                        open_loop: bool = True,
                        preset: str = "full") -> CosimVerification:
    """Co-simulate the loop at (s0 [1], v [m/s]) and check it (module docstring).

    Parameters
    ----------
    wheelset_fmu, drive_fmu : path
        WheelsetRail.fmu and AntiSlipDrive.fmu (``examples/antislip_drive``).
    model : LinearWheelsetModel
        The linear model the prediction uses (the FMU's: same preset and modes).
    controller : AntiSlipController or None
        The controller at this point (None: inactive, the drive without control).
    runner : callable, optional
        The master; default :func:`default_runner` (libcosim).
    stop_time, step : float
        The run-away/decay run [s] and its communication step [s].
    pulse, id_pulse : float
        Motor-torque pulses over 5 ms [N·m]: the 2 s run (a peak slip deviation of some 1e-3)
        and the identification runs (some 3e-6, far above the records' last digit: they carry
        the steady values; over :data:`ID_PULSE_WIDTH` with the same impulse, both signs with
        the nonlinear contact: ERA sees the odd part, :func:`.cosim_poles.identify_poles`).
    id_step : float
        Communication step of the identification runs [s]; the explicit coupling (the drive
        torque comes one step late) shifts the poles in proportion to it
        (:attr:`CosimVerification.coupling_errors`, docs/control.md).
    id_duration, id_sample : float
        The free response ERA works on, from the end of the pulse, and its sampling [s].
    open_loop : bool
        Also run the pulse with the controller off (runs away beyond the peak; not checked).
    """
    runner = runner or default_runner()
    r, pulse_time = model.radius[0], 5e-3

    def run(ctrl, amp, t_end, h, contact="nonlinear", width=pulse_time):
        return runner(loop_setup(wheelset_fmu, drive_fmu, slip, speed, ctrl, drive, r,
                                 preset=preset, contact_model=contact, pulse=amp,
                                 pulse_time=width, stop_time=t_end, step=h))

    long = run(controller, pulse, stop_time, step)
    dev = long["wheelset.slip_left"] - slip
    twist = long["wheelset.wheel_twist"]
    wheelset = model.to_statespace(slip, speed)
    pred = excited_poles(closed_loop_statespace(wheelset, controller, drive, speed, r))
    discrete = None  # the discrete model is that of libcosim's exchange (late_feedthrough)
    if getattr(runner, "late_feedthrough", False):
        discrete, _ = compare_poles(pred, discrete_poles(
            cosim_discrete_model(wheelset, controller, drive, speed, r, id_step)[0], id_step))
    w = ID_PULSE_WIDTH
    t_id = w + id_duration + 2 * id_step
    ident, errs = compare_poles(pred, identify_poles(
        run(controller, id_pulse * pulse_time / w, t_id, id_step, width=w), slip, w,
        id_duration, id_sample, minus=run(controller, -id_pulse * pulse_time / w, t_id, id_step,
                                          width=w)))
    ident_lin, errs_lin = compare_poles(pred, identify_poles(
        run(controller, id_pulse * pulse_time / w, t_id, id_step, "linear", width=w), slip, w,
        id_duration, id_sample))
    res = CosimVerification(slip, speed, getattr(runner, "name", type(runner).__name__),
                            long.error, float(np.abs(dev[-max(1, len(dev) // 10):]).max()),
                            float(np.abs(dev).max()), _envelope_ratio(twist[long.time > 0.02]),
                            pred, ident, errs, ident_lin, errs_lin, discrete=discrete)
    if open_loop:
        res.open_loop_runaway = run(None, pulse, min(stop_time, 0.5), step).error
    return res
