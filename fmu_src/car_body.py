"""FMI 2.0 co-simulation slave: the train's longitudinal dynamics and the rail under its axles.

A thin adapter over :class:`wheelset_model.vehicle.body.CarBody` (bundled in the FMU's
resources): inputs the eight wheels' adhesion forces, outputs the speed (every wheelset's and
drive's ``v``), the leading axle's position, the torque demand per axle of the traction
characteristic and the rail condition ``adhesion_scale_i`` under each axle (a wet patch).
"""

import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:  # the bundled wheelset_model comes first
    sys.path.insert(0, _HERE)

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from wheelset_model.vehicle.fmu_variables import BODY_INPUTS, BODY_OUTPUTS, BODY_PARAMETERS, body_of  # noqa: E402


class CarBody(Fmi2Slave):
    """Train mass, running resistance (Davis), gradient, traction characteristic, wet patch."""

    author = "wheelset developers"
    description = ("Longitudinal dynamics of a train hauled by a four-axle locomotive: speed "
                   "from the adhesion forces, torque demand per axle, rail condition per axle")
    UNITS = {n: u for n, (_, u, _) in {**BODY_PARAMETERS, **BODY_INPUTS, **BODY_OUTPUTS}.items()
             if u}
    DEPENDENCIES = {n: () for n in BODY_OUTPUTS}  # every output follows from the state

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author, self.description = type(self).author, type(self).description
        self._p = {n: start for n, (start, _, _) in BODY_PARAMETERS.items()}
        self._u = {n: start for n, (start, _, _) in BODY_INPUTS.items()}
        self._body, self._problem = None, None
        for n, (_, _, desc) in BODY_PARAMETERS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=desc,
                                        getter=lambda n=n: self._p[n],
                                        setter=lambda x, n=n: self._set_parameter(n, x)))
        for n, (_, _, desc) in BODY_INPUTS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.input, description=desc,
                                        getter=lambda n=n: self._u[n],
                                        setter=lambda x, n=n: self._u.__setitem__(n, x)))
        for n, (_, _, desc) in BODY_OUTPUTS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.output, description=desc,
                                        getter=lambda n=n: self._output(n)))

    def _set_parameter(self, name, value):
        self._p[name] = value
        self._body = self._problem = None  # made again from the new values when needed

    def _made(self):
        """The body of the parameters set so far (None, logged, when they are refused)."""
        if self._body is None and self._problem is None:
            try:
                self._body = body_of(self._p)
            except Exception as exc:  # WheelsetError names field, value and range
                self._problem = f"initialisation failed: {exc}"
        if self._problem:
            self.log(self._problem, Fmi2Status.error)
        return self._body

    def _output(self, name):
        body = self._made()
        if body is None:
            return float("nan")  # the error is logged: the getter returns fmi2Error
        if name == "v":
            return body.v
        if name == "position":
            return body.x
        if name == "torque_demand":
            return body.torque_demand()
        return body.adhesion_scales()[int(name[-1]) - 1]  # adhesion_scale_1 ... _4

    def exit_initialization_mode(self):
        self._made()

    def do_step(self, current_time, step_size):
        body = self._made()
        if body is None:
            return False
        try:
            body.step(sum(self._u.values()), step_size)
        except Exception as exc:
            self.log(f"doStep at t = {current_time:g} s failed: {exc}", Fmi2Status.error)
            return False
        return True
