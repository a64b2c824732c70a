"""FMI 2.0 co-simulation slave of the linearised wheelset–rail model.

A thin adapter: every number comes from ``wheelset_model`` (bundled in the FMU's
resources, so the FMU runs where the package is not installed).  The slave maps FMI
variables to :class:`wheelset_model.fmu.runtime.CoSimulation`, built when first needed (so
outputs read in Initialization Mode are those of the values set so far), and turns library
errors into log messages naming the variable, its value and the allowed range: the FMU's
loader returns fmi2Error from any call during which an error was logged.
"""

import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:  # the bundled wheelset_model comes first
    sys.path.insert(0, _HERE)

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from wheelset_model.fmu import interface as spec  # noqa: E402


class WheelsetRail(Fmi2Slave):
    """Linearised wheelset on the rail (paper eqs 20–33): inputs s0, v, A and excitations;
    outputs twist, slips, adhesion forces, wheel-centre displacements and stability."""

    author = "wheelset developers"
    description = ("Railway wheelset on a rail, linearised about the steady running state "
                   "(slip s0, speed v, viscosity A): exact zero-order-hold state-space model")
    #: name -> (unit, display unit or None); read by the build step into UnitDefinitions
    UNITS = spec.UNITS
    #: output -> inputs it depends on directly; read by the build step into ModelStructure
    DEPENDENCIES = spec.OUTPUT_DEPENDENCIES

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = type(self).author
        self.description = type(self).description
        self._values = dict(spec.defaults())
        self._refused = {}
        self._sim = None
        self._stale = True  # parameters changed since the simulation was built
        self._build_error = None
        self._y = None  # outputs of the current state and inputs, None when to be computed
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
            kw["getter"] = lambda n=name: self._y[n] if self._y is not None else self._output(n)
        else:
            kw["variability"] = (Fmi2Variability.continuous if causality == "input"
                                 else Fmi2Variability.fixed)
            kw["getter"] = lambda n=name: self._values[n]
            kw["setter"] = lambda value, n=name: self._set(n, value)
        self.register_variable(cls(name, **kw), nested=False)

    # No Python exception may reach pythonfmu 0.7's wrapper: it does not release the GIL
    # state on that path, which breaks a Python host (fmpy) after a few errors.  A bad value
    # is refused (the previous value stays) and logged, which makes the setter return
    # fmi2Error; a host that goes on gets fmi2Error from every fmi2DoStep until the value is
    # corrected (docs/fmu.md, "Errors").

    def _set(self, name, value):
        if value == self._values[name] and name not in self._refused:
            return  # unchanged (masters set every input at every step)
        ok = spec.RUNTIME_CHECKS.get(name)
        if ok is not None and type(value) is float and ok(value) and not self._refused:
            self._values[name] = value  # a valid operating input: the fast path of every step
            self._y = None
            if self._sim is not None:
                self._sim.set_input(name, value)
            return
        problem = spec.check_value(name, value, self._values)
        if problem:
            self._refused[name] = problem
            self.log(f"refused: {problem}", Fmi2Status.error)
            return
        self._refused.pop(name, None)
        self._values[name] = value
        self._y = None
        if name not in spec.RUNTIME_INPUTS:
            self._stale = True
        elif self._sim is not None:
            self._sim.set_inputs(**{spec.RUNTIME_INPUTS[name]: value})

    def _simulation(self):
        """The simulation of the current values, built when first needed; None (error
        logged) when they do not make a model."""
        if self._stale:
            self._stale = False
            state = self._sim.get_state() if self._sim is not None else None
            try:
                self._sim = spec.build_simulation(self._values, self.resources)
                self._build_error = None
            except Exception as exc:  # WheelsetError carries the field/value/range message
                self._sim = None
                self._build_error = f"initialisation failed: {exc}"
            if self._sim is not None and state is not None and state.time > 0:
                self._build_error = "parameters changed after the start of the run"
        if self._build_error:
            self.log(self._build_error, Fmi2Status.error)
        return self._sim if not self._build_error else None

    def _output(self, name):
        if self._y is None:
            sim = self._simulation()
            try:
                self._y = None if sim is None else sim.outputs()
            except Exception as exc:  # never into the wrapper: logged, the getter fails
                self.log(f"outputs unavailable: {exc}", Fmi2Status.error)
            if self._y is None:  # the error is logged: the getter returns fmi2Error
                return False if name == "stable" else float("nan")
        return self._y[name]

    # -- life cycle -------------------------------------------------------------------------

    def exit_initialization_mode(self):
        sim = self._simulation()  # logs why, when the values do not make a model
        if sim is not None:  # the native stepper (fast, linear contact) and the poles of the
            try:             # start point are set up here, not in the first step
                if sim.native() is not None:
                    sim.outputs().complete()
            except Exception as exc:
                self._build_error = f"initialisation failed: {exc}"
                self.log(self._build_error, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        sim = self._sim
        if self._refused or self._stale or self._build_error or sim is None:
            problem = "; ".join(self._refused.values())
            sim = None if problem else self._simulation()
            if problem or sim is None:
                self.log(f"doStep at t = {current_time:g} s refused: "
                         f"{problem or self._build_error}", Fmi2Status.error)
                return False
        try:
            sim.step(step_size)
            self._y = sim.outputs()
        except Exception as exc:
            self.log(f"doStep at t = {current_time:g} s failed: {exc}", Fmi2Status.error)
            return False
        return True

    # -- state (fmi2GetFMUstate / SetFMUstate / Serialize) ------------------------------------

    def _get_fmu_state(self):
        return spec.pack_state(self._values, self._sim if not self._stale else None)

    @staticmethod
    def _fmu_state_to_bytes(state):
        return spec.state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(data):
        return spec.state_from_bytes(data)

    def _set_fmu_state(self, state):
        """Restore ``state`` when every value in it passes the setters' checks; otherwise log
        why (fmi2Error) and keep the current state."""
        try:
            problems = spec.state_problems(state)
            sim = None
            if not problems and state["runtime"] is not None:
                sim = (self._sim if state["values"] == self._values and not self._stale
                       else spec.build_simulation(state["values"], self.resources))
                problems = spec.state_problems(state, sim.state.x.size)
        except Exception as exc:
            problems = [f"FMU state refused: {exc}"]
        if problems:
            self.log("setFMUstate refused: " + "; ".join(problems), Fmi2Status.error)
            return
        self._values, self._refused = dict(state["values"]), {}
        self._sim, self._stale, self._build_error, self._y = sim, sim is None, None, None
        if sim is not None:
            spec.unpack_state(sim, state["runtime"])
