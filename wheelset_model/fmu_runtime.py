"""Time integration of the linearised wheelset–rail model for the FMU (and scripts).

:class:`CoSimulation` holds the state and advances it *exactly* for piecewise-constant
inputs: over a communication step h the inputs are held (zero-order hold) and

    x(t + h) = Φ x(t) + Γ u,   Φ = e^{A h},   Γ = ∫₀ʰ e^{A τ} dτ B

(:func:`~wheelset_model.linear_model.discretise`).  Φ and Γ depend on the operating
point (s0, v, A) and on h only; they are recomputed when one of those changes and
taken from a small cache otherwise.  The FMU slave in ``fmu_src/`` is a thin adapter
over this class.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from .errors import WheelsetError
from .linear_model import INPUTS, OUTPUTS, LinearWheelsetModel, OperatingModel, discretise
from .units import KMH_PER_MS

#: Operating points kept in the cache of discretised models.
CACHE_SIZE = 8


@dataclass
class RuntimeState:
    """Everything that evolves: the FMU state of get/set/serialise."""

    time: float
    x: np.ndarray
    s0: float
    v: float
    A: float
    u: np.ndarray


class CoSimulation:
    """Exact ZOH stepping of :class:`LinearWheelsetModel`.

    Parameters
    ----------
    model : LinearWheelsetModel
    s0, v, A : float
        Initial operating point: slip [1], speed [m/s], viscosity [1] (0: elastic).
    """

    def __init__(self, model: LinearWheelsetModel, s0: float = 0.009,
                 v: float = 40.0 / KMH_PER_MS, A: float = 0.0):
        self.model = model
        self._cache: OrderedDict = OrderedDict()
        self._op_cache: OrderedDict = OrderedDict()
        self.state = RuntimeState(0.0, np.zeros(2 * model.m), s0, v, A, np.zeros(len(INPUTS)))
        self.operating_model()  # validates the initial point

    # -- operating point ------------------------------------------------------------------

    def operating_model(self) -> OperatingModel:
        """The state-space model at the current (s0, v, A), cached."""
        st = self.state
        key = (st.s0, st.v, st.A)
        om = self._op_cache.get(key)
        if om is None:
            om = self.model.at(st.s0, st.v, st.A)
            self._op_cache[key] = om
            if len(self._op_cache) > CACHE_SIZE:
                self._op_cache.popitem(last=False)
        else:
            self._op_cache.move_to_end(key)
        return om

    def set_inputs(self, s0=None, v=None, A=None, **excitations) -> None:
        """Set operating point [1, m/s, 1] and excitations (names of ``INPUTS``, SI).

        Values are checked when the next step (or output) needs them; a non-finite
        excitation is refused at once.
        """
        st = self.state
        for name, val in excitations.items():
            if name not in INPUTS:
                raise WheelsetError([f"{name}: unknown input (allowed: {', '.join(INPUTS)})"],
                                    "input")
            if not math.isfinite(val):
                raise WheelsetError([f"{name} = {val!r}: must be a finite number"], "input")
            st.u[INPUTS.index(name)] = float(val)
        if s0 is not None:
            st.s0 = float(s0)
        if v is not None:
            st.v = float(v)
        if A is not None:
            st.A = float(A)

    # -- stepping -------------------------------------------------------------------------

    def _discrete(self, h: float):
        st = self.state
        key = (st.s0, st.v, st.A, h)
        hit = self._cache.get(key)
        if hit is None:
            om = self.operating_model()
            hit = discretise(om.A, om.B, h)
            self._cache[key] = hit
            if len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return hit

    def step(self, h: float) -> None:
        """Advance by ``h`` [s] with the inputs held constant.

        Raises
        ------
        WheelsetError
            For h ≤ 0 or non-finite, an invalid operating point, or a state that is no
            longer finite (the state is then left unchanged).
        """
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
            raise WheelsetError([f"step size = {h!r} s: must be a finite number > 0"], "doStep")
        Phi, Gam = self._discrete(float(h))
        x = Phi @ self.state.x + Gam @ self.state.u
        if not np.all(np.isfinite(x)):
            raise WheelsetError([f"state is no longer finite after the step at t = "
                                 f"{self.state.time:g} s (growth beyond floating point range)"],
                                "doStep")
        om = self.operating_model()
        slips = om.C[1:3] @ x + om.y0[1:3]
        if np.any(np.abs(slips) >= 1.0):
            raise WheelsetError([f"slip run-away at t = {self.state.time + h:g} s: slip_left = "
                                 f"{slips[0]:.6g}, slip_right = {slips[1]:.6g}; the linearised "
                                 "model is valid only for |s| < 1 (the state is left at the "
                                 "start of the step)"], "doStep")
        self.state.x = x
        self.state.time += h

    def outputs(self) -> dict[str, float]:
        """Current outputs (``OUTPUTS`` names, SI) plus ``max_pole_real`` [1/s] and ``stable``."""
        om = self.operating_model()
        y = om.C @ self.state.x + om.D @ self.state.u + om.y0
        out = dict(zip(OUTPUTS, map(float, y)))
        out["max_pole_real"] = om.max_real
        out["stable"] = om.stable
        return out

    # -- state ------------------------------------------------------------------------------

    def get_state(self) -> RuntimeState:
        """A deep copy of the state."""
        st = self.state
        return RuntimeState(st.time, st.x.copy(), st.s0, st.v, st.A, st.u.copy())

    def set_state(self, state: RuntimeState) -> None:
        if state.x.shape != self.state.x.shape:
            raise WheelsetError([f"state has {state.x.size} entries, this model needs "
                                 f"{self.state.x.size}"], "setFMUstate")
        self.state = RuntimeState(state.time, state.x.copy(), state.s0, state.v, state.A,
                                  state.u.copy())

    def reset(self, s0=None, v=None, A=None) -> None:
        """Back to t = 0, x = 0, u = 0 (operating point kept unless given)."""
        st = self.state
        self.state = RuntimeState(0.0, np.zeros_like(st.x), st.s0 if s0 is None else s0,
                                  st.v if v is None else v, st.A if A is None else A,
                                  np.zeros_like(st.u))
