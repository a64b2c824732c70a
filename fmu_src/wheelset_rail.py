"""FMI 2.0 co-simulation slave of the linearised wheelset–rail model.

A thin adapter: every number comes from ``wheelset_model`` (bundled in the FMU's
resources, so the FMU runs where the package is not installed).  The slave maps FMI
variables to :class:`wheelset_model.fmu_runtime.CoSimulation`, rebuilds the model
in ``exit_initialization_mode`` and turns library errors into fmi2Error with a log
message naming the variable, its value and the allowed range.
"""

import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:  # the bundled wheelset_model comes first
    sys.path.insert(0, _HERE)

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from wheelset_model import fmu_interface as spec  # noqa: E402


class WheelsetRail(Fmi2Slave):
    """Linearised wheelset on the rail (paper eqs 20–33): inputs s0, v, A and excitations;
    outputs twist, slips, adhesion forces, wheel-centre displacements and stability."""

    author = "wheelset developers"
    description = ("Railway wheelset on a rail, linearised about the steady running state "
                   "(slip s0, speed v, viscosity A): exact zero-order-hold state-space model")
    #: name -> (unit, display unit or None); read by the build step into UnitDefinitions
    UNITS = spec.UNITS

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = type(self).author
        self.description = type(self).description
        self._values = dict(spec.defaults())
        self._refused = {}
        self._init_error = None
        self._sim = None
        self._y = dict(spec.initial_outputs())
        for var in spec.VARIABLES:
            self._register(var)

    # -- registration -----------------------------------------------------------------------

    def _register(self, var):
        name, kind, causality = var.name, var.kind, var.causality
        cls = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}[kind]
        caus = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
                "parameter": Fmi2Causality.parameter}[causality]
        kw = {"causality": caus, "description": var.description}
        if causality == "output":
            kw["variability"] = (Fmi2Variability.discrete if kind == "Boolean"
                                 else Fmi2Variability.continuous)
            kw["getter"] = lambda n=name: self._y[n]
        else:
            kw["variability"] = (Fmi2Variability.continuous if causality == "input"
                                 else Fmi2Variability.fixed)
            kw["getter"] = lambda n=name: self._values[n]
            kw["setter"] = lambda value, n=name: self._set(n, value)
        self.register_variable(cls(name, **kw), nested=False)

    # No Python exception may reach pythonfmu 0.7's wrapper: it does not release the GIL
    # state on that path, which breaks a Python host (fmpy) after a few errors.  A bad value
    # is refused (the previous value stays) and logged at once; every following fmi2DoStep
    # returns False -- fmi2Error after the build's patch -- with the same message, until the
    # value is corrected (docs/fmu.md, "Errors").

    def _set(self, name, value):
        if value == self._values[name] and name not in self._refused:
            return  # unchanged (masters set every input at every step)
        problem = spec.check_value(name, value, self._values)
        if problem:
            self._refused[name] = problem
            self.log(f"refused: {problem}", Fmi2Status.error)
            return
        self._refused.pop(name, None)
        self._values[name] = value
        if self._sim is not None and name in spec.RUNTIME_INPUTS:
            self._sim.set_inputs(**{spec.RUNTIME_INPUTS[name]: value})

    # -- life cycle -------------------------------------------------------------------------

    def exit_initialization_mode(self):
        self._init_error = None
        try:
            self._sim = spec.build_simulation(self._values, self.resources)
            self._y = self._sim.outputs()
        except Exception as exc:  # WheelsetError carries the field/value/range message
            self._sim = None
            self._init_error = f"initialisation failed: {exc}"
            self.log(self._init_error, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        problem = "; ".join(self._refused.values()) or self._init_error
        if problem is None and self._sim is None:
            problem = "the model is not initialised"
        if problem:
            self.log(f"doStep at t = {current_time:g} s refused: {problem}", Fmi2Status.error)
            return False
        try:
            self._sim.step(step_size)
            self._y = self._sim.outputs()
        except Exception as exc:
            self.log(f"doStep at t = {current_time:g} s failed: {exc}", Fmi2Status.error)
            return False
        return True

    # -- state (fmi2GetFMUstate / SetFMUstate / Serialize) ------------------------------------

    def _get_fmu_state(self):
        return spec.pack_state(self._values, self._sim)

    @staticmethod
    def _fmu_state_to_bytes(state):
        return spec.state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(data):
        return spec.state_from_bytes(data)

    def _set_fmu_state(self, state):
        if "invalid" in state:
            self._init_error = state["invalid"]
            self.log(state["invalid"], Fmi2Status.error)
            return
        self._values = dict(state["values"])
        if state.get("runtime") is not None:
            if self._sim is None:
                self._sim = spec.build_simulation(self._values, self.resources)
            spec.unpack_state(self._sim, state["runtime"])
            self._y = self._sim.outputs()
