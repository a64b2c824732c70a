"""The FMU's variables, checks, model construction and state: everything the thin slave
in ``fmu_src/`` needs, kept in the library so it is tested without building an FMU.

Variable names, units and defaults are a contract (``docs/fmu.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from wheelset_model.errors import WheelsetError
from wheelset_model.rail.linear_model import DEFAULT_TORQUE_POSITION, INPUT_UNITS, INPUTS, OUTPUT_UNITS, OUTPUTS
from wheelset_model.rail.adhesion import MAX_ADHESION_SCALE
from wheelset_model.rail.terms import MIN_SPEED
from wheelset_model.units import KMH_PER_MS
from wheelset_model.material.modes import PAPER_FREEZING_FREQUENCY

#: Model file the build step copies into the FMU's resources.
MODEL_RESOURCE = "model.toml"


@dataclass(frozen=True)
class Variable:
    name: str
    kind: str  # Real, Integer, Boolean, String
    causality: str  # input, output, parameter
    start: object
    unit: str | None
    description: str
    display_unit: str | None = None


_IN = [
    Variable("s0", "Real", "input", 0.009, "1", "steady longitudinal slip of both wheels, |s0| < 1 (eq 24)"),
    Variable("v", "Real", "input", 40.0 / KMH_PER_MS, "m/s",
             f"vehicle speed, >= {MIN_SPEED:.6g} m/s (1 km/h)", "km/h"),
    Variable("A", "Real", "input", 0.0, "1",
             "viscosity parameter of the Koltunov-Rzhanitsyn kernel (eq 16); 0: elastic shaft"),
    Variable("torque_excitation", "Real", "input", 0.0, INPUT_UNITS["torque_excitation"],
             "drive-torque perturbation on the axle at torque_position"),
    Variable("vertical_force_left", "Real", "input", 0.0, INPUT_UNITS["vertical_force_left"],
             "vertical rail/wheel force perturbation at the left wheel centre"),
    Variable("vertical_force_right", "Real", "input", 0.0, INPUT_UNITS["vertical_force_right"],
             "vertical rail/wheel force perturbation at the right wheel centre"),
]
_OUT_DESC = {
    "wheel_twist": "relative torsion of the wheels, phi_left - phi_right",
    "slip_left": "slip of the left wheel s0 + (r phi' - w')/v (eq 24)",
    "slip_right": "slip of the right wheel s0 + (r phi' - w')/v (eq 24)",
    "adhesion_force_left": "longitudinal adhesion force of the left wheel, linearised eq 27",
    "adhesion_force_right": "longitudinal adhesion force of the right wheel, linearised eq 27",
    "wheel_vertical_left": "vertical displacement of the left wheel centre",
    "wheel_vertical_right": "vertical displacement of the right wheel centre",
    "wheel_longitudinal_left": "longitudinal displacement of the left wheel centre",
    "wheel_longitudinal_right": "longitudinal displacement of the right wheel centre",
}
_OUT = [Variable(n, "Real", "output", 0.0, OUTPUT_UNITS[n], _OUT_DESC[n]) for n in OUTPUTS] + [
    Variable("max_pole_real", "Real", "output", 0.0, "1/s",
             "largest real part of the poles at the current operating point"),
    Variable("stable", "Boolean", "output", True, None,
             "true when no pole has a positive real part"),
]
#: The model file's [track] fields as FMU parameters: (field, unit, description)
_TRACK_VARIABLES = (
    ("rail_mass_per_length", "kg/m", "rail mass per length"),
    ("rail_bending_stiffness", "N.m2", "rail bending stiffness EI"),
    ("pad_stiffness", "N/m", "rail pad stiffness per rail seat"),
    ("pad_loss_factor", "1", "rail pad loss factor"),
    ("sleeper_mass", "kg", "half-sleeper mass"),
    ("sleeper_spacing", "m", "sleeper spacing"),
    ("ballast_stiffness", "N/m", "ballast stiffness per half sleeper"),
    ("ballast_loss_factor", "1", "ballast loss factor"),
)
_PAR = [
    Variable("alpha", "Real", "parameter", 0.4, "1", "kernel singularity parameter, 0 < alpha < 1"),
    Variable("beta", "Real", "parameter", 0.05, "1/s", "kernel damping parameter, > 0"),
    Variable("N0", "Real", "parameter", 1.0e5, "N", "static wheel load, >= 0"),
    Variable("r", "Real", "parameter", 0.0, "m",
             "wheel rolling radius, >= 0; 0 takes the wheel radius of the embedded model file"),
    Variable("rho_ad", "Real", "parameter", 0.005, "1", "adhesion parameter of eq 20, > 0"),
    Variable("rayleigh_a", "Real", "parameter", 0.0, "1/s", "Rayleigh mass factor a, >= 0"),
    Variable("rayleigh_b", "Real", "parameter", 2.0e-4, "s", "Rayleigh stiffness factor b, >= 0"),
    Variable("torque_position", "Real", "parameter", DEFAULT_TORQUE_POSITION, "m",
             "axial position of the torque input from the left shaft end"),
    Variable("freezing_frequency", "Real", "parameter", PAPER_FREEZING_FREQUENCY, "rad/s",
             "freezing frequency of the 'fixed' strategy, > 0"),
    Variable("modes", "Integer", "parameter", 16, None,
             "undamped modes in the reduction basis (plus static corrections), 1 ... 200"),
    Variable("preset", "String", "parameter", "full", None, "contact/damping model: 'full' or 'paper'"),
    Variable("freezing", "String", "parameter", "paper", None,
             "freezing of the complex modulus: 'paper' or 'fixed'"),
    *[Variable(f"track_{f}", "Real", "parameter", 0.0, unit,
               f"track under each wheel: {text}, >= 0; 0 takes the embedded model file's "
               "[track] value (or the default track, docs/rail.md)")
      for f, unit, text in _TRACK_VARIABLES],
    Variable("contact_model", "String", "parameter", "linear", None,
             "longitudinal adhesion force: 'linear' (eq 27) or 'nonlinear' (full law eq 20 "
             "at the actual slips, docs/nonlinear.md)"),
    Variable("discretisation", "String", "parameter", "fast", None,
             "time discretisation: 'fast' (interpolated over operating-point boxes with error "
             "control, docs/performance.md) or 'exact' (recomputed at every new operating "
             "point)"),
]
#: Added after the first release: appended, so that every earlier value reference (the index in
#: VARIABLES) keeps its meaning.
_ADDED = [
    Variable("adhesion_scale", "Real", "input", 1.0, "1",
             f"rail condition: mu(s, v) of eqs 20-21 times this factor (1: the law as given, "
             f"0.4: a wet or leafy patch), 0 < adhesion_scale <= {MAX_ADHESION_SCALE:g}"),
]
VARIABLES = tuple(_IN + _OUT + _PAR + _ADDED)
BY_NAME = {v.name: v for v in VARIABLES}
#: name -> unit, or (unit, display unit): the slave's ``UNITS`` (``fmu.build`` convention)
UNITS = {v.name: ((v.unit, v.display_unit) if v.display_unit else v.unit)
         for v in VARIABLES if v.unit}
#: FMU input name -> keyword of CoSimulation.set_inputs
RUNTIME_INPUTS = {"s0": "s0", "v": "v", "A": "A", "adhesion_scale": "adhesion_scale",
                  **{n: n for n in INPUTS}}

#: Output -> the inputs it depends on *directly* (at the same communication point), for the
#: ModelStructure. y = C(v, s0) x + y0(s0, v) with D = 0 (linear_model): the excitations act
#: through the state only; twist and displacements are fixed rows of C; slips scale by 1/v
#: around s0; the adhesion forces are N0 mu(s0, v) plus b11(s0, v) times the creepage (the
#: full law at the actual slips with contact_model = nonlinear); the poles depend on the whole
#: operating point. tests/test_fmu_structure.py checks each entry both ways on the FMU.
OUTPUT_DEPENDENCIES = {
    "wheel_twist": (), "slip_left": ("s0", "v"), "slip_right": ("s0", "v"),
    "adhesion_force_left": ("s0", "v", "adhesion_scale"),
    "adhesion_force_right": ("s0", "v", "adhesion_scale"),
    "wheel_vertical_left": (), "wheel_vertical_right": (),
    "wheel_longitudinal_left": (), "wheel_longitudinal_right": (),
    "max_pole_real": ("s0", "v", "A", "adhesion_scale"),
    "stable": ("s0", "v", "A", "adhesion_scale"),
}


def defaults() -> dict:
    return {v.name: v.start for v in VARIABLES if v.causality != "output"}


def initial_outputs() -> dict:
    return {v.name: v.start for v in _OUT}


def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


#: name -> (predicate, allowed range as text); checked on every fmi2SetReal
_RULES = {
    "s0": (lambda x: abs(x) < 1, "|s0| < 1"),
    "v": (lambda x: x >= MIN_SPEED, f">= {MIN_SPEED:.6g} m/s (1 km/h); creep damping f_ij/v "
          "is unbounded at standstill"),
    "A": (lambda x: x >= 0, ">= 0 (0: elastic shaft)"),
    "adhesion_scale": (lambda x: 0 < x <= MAX_ADHESION_SCALE,
                       f"in (0, {MAX_ADHESION_SCALE:g}] (1: the law as given; mu(s, v) times "
                       "this factor)"),
    "alpha": (lambda x: 0 < x < 1, "0 < alpha < 1"),
    "beta": (lambda x: x > 0, "> 0 [1/s]"),
    "N0": (lambda x: x >= 0, ">= 0 [N]"),
    "r": (lambda x: x >= 0, ">= 0 [m] (0: the model file's wheel radius)"),
    "rho_ad": (lambda x: x > 0, "> 0"),
    "rayleigh_a": (lambda x: x >= 0, ">= 0 [1/s]"),
    "rayleigh_b": (lambda x: x >= 0, ">= 0 [s]"),
    "freezing_frequency": (lambda x: x > 0, "> 0 [rad/s]"),
    "torque_position": (lambda x: x >= 0, ">= 0 [m] (and on the shaft)"),
    **{f"track_{f}": (lambda x: x >= 0, f">= 0 [{u}] (0: the model file's value)")
       for f, u, _ in _TRACK_VARIABLES},
}


#: runtime Real inputs whose value alone decides (A also needs the material): name ->
#: predicate that is True for an allowed float (NaN and ±inf fail); a value it refuses goes
#: through :func:`check_value` for the message
RUNTIME_CHECKS = {"s0": lambda x: abs(x) < 1.0, "v": lambda x: MIN_SPEED <= x < math.inf,
                  "adhesion_scale": lambda x: 0.0 < x <= MAX_ADHESION_SCALE,
                  **{n: (lambda x: -math.inf < x < math.inf) for n in INPUTS}}


def check_value(name: str, value, values: dict | None = None) -> str | None:
    """The problem with setting ``name`` to ``value`` (None when fine): names the variable,
    the value and the allowed range."""
    var = BY_NAME.get(name)
    if var is None:
        return f"{name}: unknown variable"
    if var.kind == "String":
        allowed = {"preset": ("full", "paper"), "freezing": ("paper", "fixed"),
                   "contact_model": ("linear", "nonlinear"),
                   "discretisation": ("fast", "exact")}[name]
        return None if value in allowed else f"{name} = {value!r}: must be one of {allowed}"
    if var.kind == "Integer":
        ok = isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= 200
        return None if ok else f"{name} = {value!r}: must be an integer in [1, 200]"
    if not _num(value):
        return f"{name} = {value!r}: must be a finite number"
    rule = _RULES.get(name)
    if rule is not None and not rule[0](value):
        return f"{name} = {value!r}: must be {rule[1]}"
    if name == "A" and value > 0 and values is not None:
        return _modulus_problem(value, values)
    return None


def _freezing(values):
    from wheelset_model.material.modes import Freezing

    if values["freezing"] == "fixed":
        return Freezing.fixed(values["freezing_frequency"])
    return Freezing()


def _modulus_problem(A, values) -> str | None:
    from wheelset_model.material.viscoelastic import Kernel, ViscoelasticMaterial

    try:
        ViscoelasticMaterial(Kernel(A, values["alpha"], values["beta"])).modulus_factors(
            _freezing(values).fixed_frequency)
    except WheelsetError as exc:
        return f"A = {A!r}: " + "; ".join(exc.problems)
    return None


def with_wheel_radius(model, r: float):
    """``model`` with every disc's rolling radius set to ``r`` [m]; ``r = 0`` keeps the model
    file's radii."""
    if not r:
        return model
    return replace(model, discs=tuple(replace(d, wheel_radius=r) for d in model.discs))


def with_track(model, values: dict):
    """``model`` with the non-zero ``track_*`` FMU parameters over its ``[track]`` (or the
    default track); all zero keeps the model as it is."""
    from wheelset_model.rail.track import TrackParameters

    given = {f: float(values[f"track_{f}"]) for f, _, _ in _TRACK_VARIABLES
             if values.get(f"track_{f}", 0.0)}
    if not given:
        return model
    return replace(model, track=replace(model.track or TrackParameters(), **given))


def build_simulation(values: dict, resources: str | None = None):
    """The :class:`~wheelset_model.fmu.runtime.CoSimulation` of the variable ``values``.

    The model file is ``resources/model.toml`` when present, else the default wheelset.
    """
    from wheelset_model._threads import blas_threads
    from wheelset_model.axle.assembly import assemble
    from wheelset_model.fmu.runtime import CoSimulation
    from wheelset_model.rail.linear_model import LinearWheelsetModel
    from wheelset_model.axle.modelfile import load_model
    from wheelset_model.rail.terms import rail_preset

    problems = [p for n, v in values.items() if (p := check_value(n, v, values))]
    if problems:
        raise WheelsetError(problems, "invalid FMU variables")
    path = Path(resources) / MODEL_RESOURCE if resources else None
    model = load_model(path if path is not None and path.exists() else None)
    model = with_track(with_wheel_radius(model, values["r"]), values)
    params = rail_preset(values["preset"], normal_load=values["N0"], rho=values["rho_ad"],
                         rayleigh_a=values["rayleigh_a"], rayleigh_b=values["rayleigh_b"])
    with blas_threads(1):
        lin = LinearWheelsetModel(assemble(model), params, modes=values["modes"],
                                  alpha=values["alpha"], beta=values["beta"],
                                  freezing=_freezing(values),
                                  torque_position=values["torque_position"])
        sim = CoSimulation(lin, values["s0"], values["v"], values["A"],
                           contact_model=values.get("contact_model", "linear"),
                           discretisation=values.get("discretisation", "fast"))
        sim.set_inputs(adhesion_scale=values["adhesion_scale"], **{n: values[n] for n in INPUTS})
        if (values.get("discretisation", "fast"), values.get("contact_model", "linear")) == (
                "fast", "linear"):  # the native FMU's C core steps it, made when first needed
            from wheelset_model.fmu.native.stepper import for_model

            sim.use_stepper(lambda: for_model(lin, resources))
    return sim


def pack_state(values: dict, sim) -> dict:
    """JSON-serialisable FMU state (arrays as lists of floats: exact round trip)."""
    rt = None
    if sim is not None:
        st = sim.get_state()
        rt = {"time": st.time, "x": st.x.tolist(), "s0": st.s0, "v": st.v, "A": st.A,
              "adhesion_scale": st.scale, "u": st.u.tolist()}
    return {"values": dict(values), "runtime": rt}


def unpack_state(sim, rt: dict) -> None:
    from wheelset_model.fmu.runtime import RuntimeState

    sim.set_state(RuntimeState(rt["time"], np.array(rt["x"], float), rt["s0"], rt["v"], rt["A"],
                               np.array(rt["u"], float), rt["adhesion_scale"]))


def _finite_list(x, n: int | None) -> bool:
    return (isinstance(x, list) and (n is None or len(x) == n)
            and all(_num(e) for e in x))


def state_problems(state, state_size: int | None = None) -> list[str]:
    """Every problem of an FMU state to be restored (empty when it can be set).

    The values pass the same checks as the setters (:func:`check_value`); the runtime part
    must have a finite time, a state vector of ``state_size`` finite numbers (any length when
    None), an operating point that passes the setters' checks and finite excitations.
    """
    if not isinstance(state, dict) or "invalid" in state:
        return [state.get("invalid") if isinstance(state, dict) else "not a wheelset state"]
    values, rt = state.get("values"), state.get("runtime", "missing")
    if not isinstance(values, dict):
        return ["FMU state: 'values' missing or not a table"]
    names = {v.name for v in VARIABLES if v.causality != "output"}
    problems = [f"FMU state: {n} missing" for n in sorted(names - set(values))]
    problems += [f"FMU state: unknown variable {n!r}" for n in sorted(set(values) - names)]
    problems += [f"FMU state: {p}" for n in sorted(names & set(values))
                 if (p := check_value(n, values[n], values))]
    if rt is None or problems:
        return problems
    if not isinstance(rt, dict) or set(rt) != {"time", "x", "s0", "v", "A", "adhesion_scale",
                                               "u"}:
        return problems + ["FMU state: 'runtime' must have exactly time, x, s0, v, A, "
                           "adhesion_scale, u"]
    if not _num(rt["time"]):
        problems.append(f"FMU state: time = {rt['time']!r}: must be a finite number")
    if not _finite_list(rt["x"], state_size):
        problems.append(f"FMU state: x must be a list of {state_size or 'some'} finite numbers")
    if not _finite_list(rt["u"], len(INPUTS)):
        problems.append(f"FMU state: u must be a list of {len(INPUTS)} finite numbers")
    problems += [f"FMU state: runtime {p}" for n in ("s0", "v", "A", "adhesion_scale")
                 if (p := check_value(n, rt[n], values))]
    return problems


def state_to_bytes(state: dict) -> bytes:
    """Serialise a :func:`pack_state` dict: JSON (floats by ``repr``: exact round trip; no
    code is run when a host's bytes are read back)."""
    import json

    return json.dumps(state, sort_keys=True, allow_nan=False).encode("utf-8")


def state_from_bytes(data: bytes) -> dict:
    """Inverse of :func:`state_to_bytes`.  Never raises (the FMU wrapper cannot take an
    exception): bytes that are not a wheelset state give ``{"invalid": message}``."""
    import json

    def refuse(token):
        raise ValueError(f"{token} is not a finite number")

    try:
        state = json.loads(bytes(data).decode("utf-8"), parse_constant=refuse)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        return {"invalid": f"serialized FMU state: not JSON ({exc})"}
    if not (isinstance(state, dict) and "values" in state and "runtime" in state):
        return {"invalid": "serialized FMU state: not a wheelset state"}
    return state
