"""FMI 2.0 co-simulation slave: the traction drive of one bogie, two axles under the designed
anti-slip controller.

A thin adapter over :class:`wheelset_model.vehicle.drive.BogieDrive` (bundled in the FMU's
resources): inputs the speed, the torque demand per axle and each axle's slip and drive-side
wheel displacement; outputs the coupling torque to each axle (the wheelsets'
``torque_excitation``) and the motor torques.  Exact zero-order hold of the linear drive lines
over each communication step.  Gains 0 (the defaults): the open loop, motor torque = demand.
"""

import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:  # the bundled wheelset_model comes first
    sys.path.insert(0, _HERE)

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from wheelset_model.vehicle.fmu_variables import (DRIVE_DEPENDENCIES, DRIVE_INPUTS,  # noqa: E402
                                                  DRIVE_OUTPUTS, DRIVE_PARAMETERS, drive_of)


class BogieDrive(Fmi2Slave):
    """Two motors and flexible couplings with the anti-slip controller, one bogie."""

    author = "wheelset developers"
    description = ("Traction drive of one bogie: two axle drive lines with the designed "
                   "anti-slip controller (tachometer speed and wheel acceleration feedback)")
    UNITS = {n: u for n, (_, u, _) in {**DRIVE_PARAMETERS, **DRIVE_INPUTS,
                                       **DRIVE_OUTPUTS}.items() if u}
    DEPENDENCIES = DRIVE_DEPENDENCIES

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author, self.description = type(self).author, type(self).description
        self._p = {n: start for n, (start, _, _) in DRIVE_PARAMETERS.items()}
        self._u = {n: start for n, (start, _, _) in DRIVE_INPUTS.items()}
        self._drive, self._problem = None, None
        for n, (_, _, desc) in DRIVE_PARAMETERS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=desc,
                                        getter=lambda n=n: self._p[n],
                                        setter=lambda x, n=n: self._set_parameter(n, x)))
        for n, (_, _, desc) in DRIVE_INPUTS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.input, description=desc,
                                        getter=lambda n=n: self._u[n],
                                        setter=lambda x, n=n: self._u.__setitem__(n, x)))
        for n, (_, _, desc) in DRIVE_OUTPUTS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.output, description=desc,
                                        getter=lambda n=n: self._output(n)))

    def _set_parameter(self, name, value):
        self._p[name] = value
        self._drive = self._problem = None  # made again from the new values when needed

    def _made(self):
        """The drive of the parameters set so far (None, logged, when they are refused)."""
        if self._drive is None and self._problem is None:
            try:
                self._drive = drive_of(self._p)
            except Exception as exc:  # WheelsetError names field, value and range
                self._problem = f"initialisation failed: {exc}"
        if self._problem:
            self.log(self._problem, Fmi2Status.error)
        return self._drive

    def _inputs(self, drive):
        u = self._u
        return drive.inputs((u["slip_a"], u["slip_b"]),
                            (u["wheel_longitudinal_a"], u["wheel_longitudinal_b"]),
                            u["v"], u["torque_demand"])

    def _output(self, name):
        drive = self._made()
        if drive is None:
            return float("nan")  # the error is logged: the getter returns fmi2Error
        u = self._inputs(drive)
        values = drive.motor_torques(u) if name.startswith("motor") else drive.torques(u)
        return float(values[0 if name.endswith("_a") else 1])

    def exit_initialization_mode(self):
        self._made()

    def do_step(self, current_time, step_size):
        drive = self._made()
        if drive is None:
            return False
        bad = [f"{k} = {x!r}" for k, x in self._u.items() if x != x or abs(x) == float("inf")]
        if bad or not self._u["v"] > 0:
            self.log(f"doStep at t = {current_time:g} s refused: {', '.join(bad) or 'v <= 0'}: "
                     "inputs must be finite, v > 0", Fmi2Status.error)
            return False
        try:
            drive.step(self._inputs(drive), step_size)
        except Exception as exc:
            self.log(f"doStep at t = {current_time:g} s failed: {exc}", Fmi2Status.error)
            return False
        return True
