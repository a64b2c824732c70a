"""The pythonfmu slave of the vehicle's small FMUs (``fmu_src/car_body.py``,
``fmu_src/bogie_drive.py``): Real parameters, inputs and outputs from three tables, and the
library object their parameters make.

A subclass gives the tables (name -> (start, unit, description)) and three hooks: ``make``
(the object from the parameter values, raising a WheelsetError that names every bad value),
``output`` and ``advance`` (one communication step), and may refuse inputs (``refused``).
The object is made again after any parameter changes; a refusal is logged with fmi2Error
(``initialisation failed: ...``), never raised into the wrapper.
"""

from __future__ import annotations

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


def table_units(*tables) -> dict:
    """name -> unit of every variable of ``tables`` that has one (the slaves' ``UNITS``)."""
    return {n: u for t in tables for n, (_, u, _) in t.items() if u}


class TableSlave(Fmi2Slave):
    """Variables of ``PARAMETERS``, ``INPUTS`` and ``OUTPUTS``; the object made by ``make``."""

    PARAMETERS: dict = {}
    INPUTS: dict = {}
    OUTPUTS: dict = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author, self.description = type(self).author, type(self).description
        self._p = {n: start for n, (start, _, _) in self.PARAMETERS.items()}
        self._u = {n: start for n, (start, _, _) in self.INPUTS.items()}
        self._model, self._problem = None, None
        for n, (_, _, desc) in self.PARAMETERS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=desc,
                                        getter=lambda n=n: self._p[n],
                                        setter=lambda x, n=n: self._set_parameter(n, x)))
        for n, (_, _, desc) in self.INPUTS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.input, description=desc,
                                        getter=lambda n=n: self._u[n],
                                        setter=lambda x, n=n: self._u.__setitem__(n, x)))
        for n, (_, _, desc) in self.OUTPUTS.items():
            self.register_variable(Real(n, causality=Fmi2Causality.output, description=desc,
                                        getter=lambda n=n: self._output(n)))

    # -- the hooks --------------------------------------------------------------------------

    def make(self, values: dict):
        """The library object of the parameter ``values`` (SI)."""
        raise NotImplementedError

    def output(self, model, name: str) -> float:
        """Output ``name`` of ``model`` at the current inputs."""
        raise NotImplementedError

    def advance(self, model, step_size: float) -> None:
        """One communication step of ``model`` [s] with the inputs held."""
        raise NotImplementedError

    def refused(self) -> str | None:
        """Why the current inputs cannot be stepped (None: they can)."""
        return None

    # -- the plumbing -----------------------------------------------------------------------

    def _set_parameter(self, name, value):
        self._p[name] = value
        self._model = self._problem = None  # made again from the new values when needed

    def _made(self):
        """The object of the parameters set so far (None, logged, when they are refused)."""
        if self._model is None and self._problem is None:
            try:
                self._model = self.make(self._p)
            except Exception as exc:  # WheelsetError names field, value and range
                self._problem = f"initialisation failed: {exc}"
        if self._problem:
            self.log(self._problem, Fmi2Status.error)
        return self._model

    def _output(self, name):
        model = self._made()
        if model is None:
            return float("nan")  # the error is logged: the getter returns fmi2Error
        return self.output(model, name)

    def exit_initialization_mode(self):
        self._made()

    def do_step(self, current_time, step_size):
        model = self._made()
        if model is None:
            return False
        why = self.refused()
        if why:
            self.log(f"doStep at t = {current_time:g} s refused: {why}", Fmi2Status.error)
            return False
        try:
            self.advance(model, step_size)
        except Exception as exc:
            self.log(f"doStep at t = {current_time:g} s failed: {exc}", Fmi2Status.error)
            return False
        return True
