"""Time integration of the linearised wheelset–rail model for the FMU (and scripts).

:class:`CoSimulation` holds the state and advances it for piecewise-constant inputs:
over a communication step h the inputs are held (zero-order hold) and

    x(t + h) = Φ x(t) + Γ u,   Φ = e^{A h},   Γ = ∫₀ʰ e^{A τ} dτ B

(:func:`~wheelset_model.rail.linear_model.discretise`).  Φ and Γ depend on the operating
point (s0, v, A) and on h only; :class:`~wheelset_model.stepping.discretisation.Discretiser`
provides them, exactly at every point (``discretisation = "exact"``) or interpolated
over boxes of operating points with error control (``"fast"``, the default).  The FMU
slave in ``fmu_src/`` is a thin adapter over this class.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from wheelset_model._threads import one_blas_thread
from wheelset_model.stepping.discretisation import BoxStep, Discretiser, check_discretisation
from wheelset_model.stepping.step_maps import outputs_of
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.adhesion import check_adhesion_scale
from wheelset_model.rail.linear_model import INPUTS, OUTPUTS, LinearWheelsetModel, OperatingModel
from wheelset_model.rail.terms import MIN_SPEED, OperatingPoint
from wheelset_model.units import KMH_PER_MS

_INPUT_INDEX = {n: i for i, n in enumerate(INPUTS)}
#: Operating models kept in the cache.
CACHE_SIZE = 8


class Outputs(dict):
    """Output values by name; ``max_pole_real`` and ``stable`` are filled in on first read
    (from ``poles``: an :class:`OperatingModel` or a discretised model, which compute them
    when first asked)."""

    def __init__(self, items, poles):
        super().__init__(items)
        self._om = poles

    def __missing__(self, key):
        if key == "max_pole_real":
            value = self._om.max_real
        elif key == "stable":
            value = self._om.stable
        else:
            raise KeyError(key)
        self[key] = value
        return value

    def complete(self) -> dict:
        """A plain dict with every output."""
        self["max_pole_real"], self["stable"]  # noqa: B018 - fill the lazy entries
        return dict(self)


class _NativePoles:
    """``max_real`` and ``stable`` of the native stepper at the point it was prepared for (read
    right after the step, as :class:`Outputs` does)."""

    def __init__(self, stepper):
        self._stepper, self._point, self._value = stepper, stepper.point, None

    def _poles(self):
        if self._value is None:
            if self._stepper.point != self._point:
                self._stepper.prepare(*self._point)
            self._value = self._stepper.poles()
        return self._value

    @property
    def max_real(self) -> float:
        return self._poles()[0]

    @property
    def stable(self) -> bool:
        return self._poles()[1]


@dataclass
class RuntimeState:
    """Everything that evolves: the FMU state of get/set/serialise."""

    time: float
    x: np.ndarray
    s0: float
    v: float
    A: float
    u: np.ndarray
    scale: float = 1.0  # adhesion_scale [1]: μ(s, v) times this factor


class CoSimulation:
    """ZOH stepping of :class:`LinearWheelsetModel`.

    Parameters
    ----------
    model : LinearWheelsetModel
    s0, v, A : float
        Initial operating point: slip [1], speed [m/s], viscosity [1] (0: elastic).
    contact_model : str
        ``linear`` (exact ZOH of eq 27) or ``nonlinear`` (the full adhesion law at the
        actual slips, exponential substeps: :mod:`wheelset_model.stepping.nonlinear_integrator`).
    discretisation : str
        ``fast`` (default) or ``exact`` (:mod:`wheelset_model.stepping.discretisation`).

    The rail condition ``adhesion_scale`` (μ(s, v) times a factor, :meth:`set_input`) is an
    input like s0 and v: the native core takes it at every step, the boxes of ``fast``
    interpolate over it as over s0 and v (a third coordinate,
    :mod:`wheelset_model.stepping.discretisation`), and the nonlinear contact's integrator
    takes it into its force law at every step (with the elastic shaft its substep maps hold
    no term of μ).
    """

    def __init__(self, model: LinearWheelsetModel, s0: float = 0.009,
                 v: float = 40.0 / KMH_PER_MS, A: float = 0.0, contact_model: str = "linear",
                 discretisation: str = "fast"):
        if contact_model not in ("linear", "nonlinear"):
            raise WheelsetError([f"contact_model = {contact_model!r}: must be 'linear' or "
                                 "'nonlinear'"], "contact model")
        self._contact, self._method = contact_model, check_discretisation(discretisation)
        self.model, self.discretiser = model, Discretiser(model, self._method)
        self._nonlinear = None
        if contact_model == "nonlinear":
            from wheelset_model.rail.nonlinear import NonlinearWheelsetModel
            from wheelset_model.stepping.nonlinear_integrator import NonlinearIntegrator

            self._nonlinear = NonlinearIntegrator(NonlinearWheelsetModel(model),
                                                  discretisation=self._method)
        self._stepper = None  # the C core (fmu.native.stepper), or a factory of it, or None
        self._poles_view = None  # the stepper's poles at its current point (_native_poles)
        self._op_cache: OrderedDict = OrderedDict()
        self._last = None  # (key, discretised model) of the last step
        self._y = None  # ((s0, v, A, scale), discretised model, y) after the last step
        self.state = RuntimeState(0.0, np.zeros(2 * model.m), s0, v, A, np.zeros(len(INPUTS)))
        self.operating_model()  # validates the initial point

    # -- operating point ------------------------------------------------------------------

    def operating_model(self) -> OperatingModel:
        """The state-space model at the current (s0, v, A) and adhesion_scale, cached."""
        st = self.state
        key = (st.s0, st.v, st.A, st.scale)
        om = self._op_cache.get(key)
        if om is None:
            with one_blas_thread():  # set-up in a host's process: small matrices
                om = self.model.with_adhesion_scale(st.scale).at(st.s0, st.v, st.A)
            self._op_cache[key] = om
            if len(self._op_cache) > CACHE_SIZE:
                self._op_cache.popitem(last=False)
        else:
            self._op_cache.move_to_end(key)
        return om

    def set_inputs(self, s0=None, v=None, A=None, adhesion_scale=None, **excitations) -> None:
        """Set operating point [1, m/s, 1], rail condition ``adhesion_scale`` [1] and
        excitations (names of ``INPUTS``, SI).

        Values are checked when the next step (or output) needs them; a non-finite
        excitation or an adhesion_scale outside (0, 1.5] is refused at once.
        """
        st = self.state
        if adhesion_scale is not None:
            st.scale = check_adhesion_scale(adhesion_scale)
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

    def set_input(self, name: str, value: float) -> None:
        """Set one input (FMU name: ``s0``, ``v``, ``A``, ``adhesion_scale`` or a name of
        ``INPUTS``; SI) that the caller has checked: the per-step path of the FMU."""
        st = self.state
        if name == "adhesion_scale":
            st.scale = value
        elif name == "s0":
            st.s0 = value
        elif name == "v":
            st.v = value
        elif name == "A":
            st.A = value
        else:
            st.u[_INPUT_INDEX[name]] = value

    def use_stepper(self, stepper) -> None:
        """Step through the native C core (:class:`~wheelset_model.fmu.native.stepper.
        NativeStepper`, or a callable making it when first needed): ``fast`` with linear
        contact and the elastic shaft (A = 0), ``docs/fmu.md``."""
        self._stepper, self._y = stepper, None
        self._rho = self.model.params.adhesion.rho

    def native(self):
        """The native stepper when this run uses one (made now if it was deferred), else None."""
        stp = self._stepper
        if stp is not None and not hasattr(stp, "step"):
            stp = self._stepper = stp()  # None when the library cannot be had: boxes then
        return stp

    def _native_poles(self, stp):
        """The poles view of the stepper's point, kept while the point stays (constant inputs
        then read them once)."""
        view = self._poles_view
        if view is None or view._point != stp.point:
            view = self._poles_view = _NativePoles(stp)
        return view

    def _native_point(self, stp):
        """Validate the operating point (as ``LinearWheelsetModel.at`` does) and prepare it (the
        elastic shaft: a viscoelastic one is discretised exactly, as ``fast`` always did)."""
        st = self.state
        point = (st.s0, st.v, self._rho, st.A, st.scale)
        if point != stp.point:
            if not (abs(st.s0) < 1.0 and MIN_SPEED <= st.v < math.inf):
                raise WheelsetError(OperatingPoint(st.s0, st.v).validate(),
                                    "invalid operating point")
            stp.prepare(*point)
        return stp

    # -- stepping -------------------------------------------------------------------------

    def _discrete(self, h: float):
        """The discretised model (``advance``, ``output``, ``max_real``, ``stable``) for the
        current inputs and step ``h``; the last one is kept aside so that constant inputs
        cost one tuple comparison."""
        st = self.state
        key = (st.s0, st.v, st.A, h, st.scale)
        last = self._last
        if last is not None and last[0] == key:
            return last[1]
        dm = self.discretiser.step_map(st.s0, st.v, st.A, h, st.scale)
        self._last = (key, dm)
        return dm

    def step(self, h: float) -> None:
        """Advance by ``h`` [s] with the inputs held constant.

        Raises
        ------
        WheelsetError
            For h ≤ 0 or non-finite, an invalid operating point, a state that is no longer
            finite, or a slip run-away beyond |s| < 1 (the state is then left unchanged).
        """
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
            raise WheelsetError([f"step size = {h!r} s: must be a finite number > 0"], "doStep")
        st = self.state
        dm, x, y, finite = self._advance(float(h))
        if not (finite and abs(y[1]) < 1.0 and abs(y[2]) < 1.0):
            if not finite:
                raise WheelsetError([f"state is no longer finite after the step at t = "
                                     f"{st.time:g} s (growth beyond floating point range)"],
                                    "doStep")
            raise WheelsetError([f"slip run-away at t = {st.time + h:g} s: slip_left = "
                                 f"{y[1]:.6g}, slip_right = {y[2]:.6g}; the linearised "
                                 "model is valid only for |s| < 1 (the state is left at the "
                                 "start of the step)"], "doStep")
        st.x = x
        st.time += h
        self._y = ((st.s0, st.v, st.A, st.scale), dm, y)

    def _advance(self, h: float):
        """(poles view, new state, outputs, finite) of a step h [s] from the current state."""
        st = self.state
        stp = self.native() if st.A == 0.0 else None
        if stp is not None:  # the C core (linear contact, fast, elastic shaft)
            stp = self._native_point(stp)
            x, y = stp.step(st.x, st.u, h)  # raises on a state that is not finite
            return self._native_poles(stp), x, y, True
        dm = self._discrete(h)
        if self._nonlinear is not None:  # raises WheelsetError on slip run-away
            # interpolated outputs come from the integrator's kernel; exact ones as C x + D u +
            # y0 here, the same arithmetic as outputs() at a point not stepped yet
            box = isinstance(dm, BoxStep)
            x = self._nonlinear.advance(st.x, st.u, st.s0, st.v, st.A, h, st.time, None,
                                        dm if box else None, st.scale)
            y = self._nonlinear.last_output if box else dm.output(x, st.u)
            return dm, x, y, True  # the integrator raises on a state that is not finite
        x, y = dm.advance(st.x, st.u)
        return dm, x, y, math.isfinite(x @ x)  # one BLAS call: inf or NaN anywhere makes it so

    def outputs(self) -> "Outputs":
        """Current outputs (``OUTPUTS`` names, SI) plus ``max_pole_real`` [1/s] and ``stable``
        (these two are computed when first read)."""
        st = self.state
        cached = self._y
        if cached is not None and cached[0] == (st.s0, st.v, st.A, st.scale):
            dm, y = cached[1], cached[2]
        elif st.A == 0.0 and self.native() is not None:  # the C core, a point not stepped yet
            stp = self._native_point(self.native())
            dm, y = self._native_poles(stp), stp.outputs(st.x)
        else:  # no step at this operating point yet
            dm = self.operating_model()
            y = outputs_of(dm, st.x, st.u)
        out = Outputs(zip(OUTPUTS, y.tolist()), dm)
        if self._nonlinear is not None:  # the full law at the actual slips (eq 23)
            st = self.state
            out["adhesion_force_left"], out["adhesion_force_right"] = (
                self._nonlinear.wheel_forces(st.x, st.s0, st.v, st.A, st.scale))
        return out

    # -- state ------------------------------------------------------------------------------

    def get_state(self) -> RuntimeState:
        """A deep copy of the state."""
        self._forget()
        st = self.state
        return RuntimeState(st.time, st.x.copy(), st.s0, st.v, st.A, st.u.copy(), st.scale)

    def set_state(self, state: RuntimeState) -> None:
        if state.x.shape != self.state.x.shape:
            raise WheelsetError([f"state has {state.x.size} entries, this model needs "
                                 f"{self.state.x.size}"], "setFMUstate")
        self.state = RuntimeState(state.time, state.x.copy(), state.s0, state.v, state.A,
                                  state.u.copy(), state.scale)
        self._y = None
        self._forget()

    def reset(self, s0=None, v=None, A=None) -> None:
        """Back to t = 0, x = 0, u = 0 (operating point kept unless given)."""
        st = self.state
        self.state = RuntimeState(0.0, np.zeros_like(st.x), st.s0 if s0 is None else s0,
                                  st.v if v is None else v, st.A if A is None else A,
                                  np.zeros_like(st.u), st.scale)
        self._y = None
        self._forget()

    def _forget(self) -> None:
        """Saved, restored and reset states: the native stepper's steps after them take the
        same path (:meth:`~wheelset_model.fmu.native.stepper.NativeStepper.forget`)."""
        stp = self._stepper
        if stp is not None and hasattr(stp, "forget"):
            stp.forget()
