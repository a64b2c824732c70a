"""Co-simulation of FMUs on libcosim, the Open Simulation Platform's engine, from an OSP
system-structure file -- and the same system on a small fmpy master, as a cross-check.

An OSP file (``OspSystemStructure.xml``) names the simulators (``source`` FMU paths relative to
the file), the base step, initial values and the variable connections. :func:`run_libcosim`
runs it with libcosim's fixed-step algorithm: every simulator steps from t to t + h, then each
connected output is copied to its input for the next step (a Jacobi exchange; in
Initialization Mode the outputs are copied to the inputs before the first step).
:func:`run_fmpy` does exactly that with fmpy's low-level API, so both give the same numbers
(to round-off) -- a check of the engine set-up, not a second engine.

``events``: ``(time [s], simulator, variable, value)``: the input is held at ``value`` (an
override, like libcosim's override manipulator) from the first communication point at or
after ``time`` until the next event on the same variable.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wheelset_model.errors import WheelsetError

_NS = "{http://opensimulationplatform.com/MSMI/OSPSystemStructure}"


@dataclass(frozen=True)
class System:
    """An OSP system structure: simulators, step [s], initial values, connections."""

    simulators: dict  # name -> FMU path
    step: float
    initial: dict = field(default_factory=dict)  # name -> {variable: value}
    connections: tuple = ()  # (out simulator, out variable, in simulator, in variable)


def _tag(e: ET.Element) -> str:
    return e.tag.replace(_NS, "")


def read_osp(path: str | Path) -> System:
    """Read an ``OspSystemStructure.xml`` (the subset this project writes: Simulators with
    InitialValues of Real/Integer/Boolean/String, VariableConnections, BaseStepSize).

    Raises
    ------
    WheelsetError
        File missing or not parsable, a simulator without FMU, a connection to an unknown one.
    """
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise WheelsetError([f"{path}: {exc}"], "OSP system structure") from None
    sims, initial, problems = {}, {}, []
    for sim in root.iter(f"{_NS}Simulator"):
        name, source = sim.get("name"), sim.get("source")
        fmu = (path.parent / source).resolve() if source else None
        if fmu is None or not fmu.exists():
            problems.append(f"simulator {name!r}: FMU {source!r} not found")
        sims[name] = fmu
        for iv in sim.iter(f"{_NS}InitialValue"):
            (typed,) = list(iv)
            raw = typed.get("value")
            kind = _tag(typed)
            value = {"Real": float, "Integer": int, "Boolean": lambda s: s == "true",
                     "String": str}[kind](raw)
            initial.setdefault(name, {})[iv.get("variable")] = value
    conns = []
    for c in root.iter(f"{_NS}VariableConnection"):
        a, b = list(c)
        conns.append((a.get("simulator"), a.get("name"), b.get("simulator"), b.get("name")))
        problems += [f"connection to unknown simulator {s!r}" for s in (conns[-1][0], conns[-1][2])
                     if s not in sims]
    step = root.find(f"{_NS}BaseStepSize")
    if step is None:
        problems.append("no BaseStepSize")
    if problems:
        raise WheelsetError(problems, f"OSP system structure {path}")
    return System(sims, float(step.text), initial, tuple(conns))


def _steps(stop_time: float, step: float) -> int:
    n = int(round(stop_time / step))
    if n < 1 or abs(n * step - stop_time) > 1e-9 * stop_time:
        raise WheelsetError([f"stop time {stop_time} s is not a multiple of the step {step} s"],
                            "co-simulation")
    return n


def _event_table(events, n: int, step: float) -> dict:
    """communication point index -> [(simulator, variable, value)]"""
    table: dict[int, list] = {}
    for t, sim, var, value in sorted(events):
        k = int(np.ceil(t / step - 1e-9))
        if k <= n:
            table.setdefault(k, []).append((sim, var, value))
    return table


def _libcosim_variables(ex, index: dict) -> dict:
    """simulator -> {variable name: (value reference, type)}"""
    return {name: {v.name.decode(): (v.reference, v.type) for v in ex.slave_variables(i)}
            for name, i in index.items()}


def _drive(ex, index: dict, refs: dict, n: int, step: float, record: dict, table: dict,
           progress=None) -> dict:
    """Step ``ex`` ``n`` times with the input overrides of ``table``; record after each step;
    ``progress(done, n)`` after each step when given."""
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    manip = CosimManipulator.create_override()
    ex.add_manipulator(manip)
    out = {"time": step * np.arange(1, n + 1)}
    out.update({f"{s}.{v}": np.empty(n) for s, vs in record.items() for v in vs})
    wanted = {sim: [refs[sim][v][0] for v in names] for sim, names in record.items()}
    error, k = None, n
    for k in range(n):
        for sim, var, value in table.get(k, ()):
            manip.slave_real_values(index[sim], [refs[sim][var][0]], [value])
        if not ex.step():
            error = {"time": k * step, "message": get_last_error_message()}
            break
        for sim, names in record.items():
            for v, x in zip(names, obs.last_real_values(index[sim], wanted[sim])):
                out[f"{sim}.{v}"][k] = x
        if progress is not None:
            progress(k + 1, n)
    return _truncate(out, k if error else n, error)


def _quiet():
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)


def quiet_libcosim() -> None:
    """libcosim logs warnings and errors only (call before making an execution)."""
    _quiet()


def run_execution(ex, simulators, step: float, stop_time: float, record: dict, events=(),
                  progress=None) -> dict:
    """Step a libcosim execution ``ex`` made from any system file (OSP, SSP) whose simulators
    are named ``simulators``, fixed step ``step`` [s], to ``stop_time`` [s]; ``record``,
    ``events`` and the result as :func:`run_libcosim`; ``progress(done, total)`` after each
    step when given."""
    n = _steps(stop_time, step)
    index = {name: ex.slave_index_from_instance_name(name) for name in simulators}
    return _drive(ex, index, _libcosim_variables(ex, index), n, step, record,
                  _event_table(events, n, step), progress)


def run_libcosim(osp_file: str | Path, stop_time: float, record: dict,
                 events=()) -> dict:
    """Run an OSP system on libcosim's fixed-step algorithm.

    Parameters
    ----------
    osp_file : path
        ``OspSystemStructure.xml``.
    stop_time : float
        End time [s], a multiple of the base step.
    record : dict
        Simulator name -> output (or input) names to record.
    events : iterable of (float, str, str, float)
        Input overrides, see the module docstring.

    Returns
    -------
    dict
        ``time`` [s] (the communication points after each step) and ``"sim.variable"`` arrays,
        up to the last completed step; ``error``: None, or ``{"time", "message"}`` when a
        simulator failed a step (e.g. the wheelset's slip run-away).
    """
    from libcosimpy.CosimExecution import CosimExecution

    _quiet()
    system = read_osp(osp_file)
    n = _steps(stop_time, system.step)
    ex = CosimExecution.from_osp_config_file(str(Path(osp_file).parent))
    index = {name: ex.slave_index_from_instance_name(name) for name in system.simulators}
    return _drive(ex, index, _libcosim_variables(ex, index), n, system.step, record,
                  _event_table(events, n, system.step))


def run_libcosim_system(system: System, stop_time: float, record: dict, events=()) -> dict:
    """:func:`run_libcosim` for a :class:`System` built in memory (no file): the simulators
    are added to a fixed-step execution, their initial values set and the connections made
    through libcosim's API."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    _quiet()
    n = _steps(stop_time, system.step)
    ex = CosimExecution.from_step_size(int(round(system.step * 1e9)))
    index = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name=name))
             for name, fmu in system.simulators.items()}
    refs = _libcosim_variables(ex, index)
    setters = {0: ex.real_initial_value, 1: ex.integer_initial_value,
               2: ex.string_initial_value, 3: ex.boolean_initial_value}
    for sim, values in system.initial.items():
        for var, value in values.items():
            if var not in refs[sim]:
                raise WheelsetError([f"{sim}: no variable {var!r}"], "co-simulation")
            ref, kind = refs[sim][var]
            setters[kind](index[sim], ref, value)
    for a, av, b, bv in system.connections:
        ex.connect_real_variables(index[a], refs[a][av][0], index[b], refs[b][bv][0])
    return _drive(ex, index, refs, n, system.step, record, _event_table(events, n, system.step))


def _truncate(out: dict, done: int, error) -> dict:
    out = {key: a[:done] for key, a in out.items()}
    out["error"] = error
    return out


def write_system(template: str | Path, folder: str | Path, fmus: dict, initial: dict | None = None,
                 step: float | None = None) -> Path:
    """Copy the FMUs into ``folder`` under the names ``template`` gives them and write the
    system file there, with ``initial`` (simulator -> {variable: value}) added to or replacing
    the template's initial values and ``step`` [s] as the base step. Returns the new file."""
    import shutil

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tree = ET.parse(template)
    ET.register_namespace("", _NS.strip("{}"))
    for sim in tree.getroot().iter(f"{_NS}Simulator"):
        name = sim.get("name")
        if name in fmus:
            shutil.copy(fmus[name], folder / sim.get("source"))
        values = (initial or {}).get(name, {})
        ivs = sim.find(f"{_NS}InitialValues")
        if ivs is None:
            ivs = ET.SubElement(sim, f"{_NS}InitialValues")
        for iv in [iv for iv in ivs if iv.get("variable") in values]:
            ivs.remove(iv)
        for var, value in values.items():
            iv = ET.SubElement(ivs, f"{_NS}InitialValue", variable=var)
            kind = ("String" if isinstance(value, str) else "Boolean" if isinstance(value, bool)
                    else "Integer" if isinstance(value, int) else "Real")
            text = str(value).lower() if kind == "Boolean" else (
                repr(float(value)) if kind == "Real" else str(value))
            ET.SubElement(iv, f"{_NS}{kind}", value=text)
    if step is not None:
        tree.getroot().find(f"{_NS}BaseStepSize").text = repr(float(step))
    dest = folder / "OspSystemStructure.xml"
    tree.write(dest, encoding="utf-8", xml_declaration=True)
    return dest


def _fmpy_instance(name, fmu, work: Path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    d = extract(str(fmu), str(work / name))
    md = read_model_description(d)
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    variables = {v.name: v for v in md.modelVariables}
    return f, variables


def set_variable(fmu, kind: str, vr: int, value) -> None:
    """Set one variable of an fmpy ``FMU2Slave`` by its type name (``Real``, ``Integer``,
    ``Boolean``, ``String``), converting the value to that type."""
    if kind == "Real":
        fmu.setReal([vr], [float(value)])
    elif kind == "Integer":
        fmu.setInteger([vr], [int(value)])
    elif kind == "Boolean":
        fmu.setBoolean([vr], [bool(value)])
    else:
        fmu.setString([vr], [str(value)])


def _set(f, var, value):
    set_variable(f, var.type, var.valueReference, value)


def run_fmpy(system: System, stop_time: float, record: dict, events=(),
             work_dir: str | Path | None = None, progress=None) -> dict:
    """The system of :func:`run_libcosim` on fmpy's low-level API, with the same exchange
    (initial values, one output-to-input transfer in Initialization Mode, then per step: step
    every simulator, transfer). Same arguments and result; ``work_dir`` holds the unzipped
    FMUs (a temporary folder by default); ``progress(done, total)`` after each step."""
    import tempfile

    n = _steps(stop_time, system.step)
    table = _event_table(events, n, system.step)
    with tempfile.TemporaryDirectory(prefix="wheelset_cosim_") as tmp:
        work = Path(work_dir or tmp)
        inst = {name: _fmpy_instance(name, fmu, work) for name, fmu in system.simulators.items()}

        def transfer():  # read every connected output first, then set the inputs
            values = [inst[a][0].getReal([inst[a][1][av].valueReference])[0]
                      for a, av, _, _ in system.connections]
            for (_, _, b, bv), x in zip(system.connections, values):
                _set(inst[b][0], inst[b][1][bv], x)

        for name, (f, variables) in inst.items():
            f.instantiate()
            f.setupExperiment(startTime=0.0)
            for var, value in system.initial.get(name, {}).items():
                _set(f, variables[var], value)
            f.enterInitializationMode()
        transfer()
        for f, _ in inst.values():
            f.exitInitializationMode()
        out = {"time": system.step * np.arange(1, n + 1)}
        out.update({f"{s}.{v}": np.empty(n) for s, vs in record.items() for v in vs})
        from fmpy.fmi1 import FMICallException

        error, done = None, n
        try:
            for k in range(n):
                for sim, var, value in table.get(k, ()):
                    _set(inst[sim][0], inst[sim][1][var], value)
                try:
                    for name, (f, _) in inst.items():
                        f.doStep(currentCommunicationPoint=k * system.step,
                                 communicationStepSize=system.step)
                except FMICallException as exc:  # named as libcosim names the simulator
                    error, done = {"time": k * system.step, "message": f"{name}: {exc}"}, k
                    break
                for sim, names in record.items():  # inputs as used in the step, as libcosim
                    f, variables = inst[sim]
                    vals = f.getReal([variables[v].valueReference for v in names])
                    for v, x in zip(names, vals):
                        out[f"{sim}.{v}"][k] = x
                transfer()
                if progress is not None:
                    progress(k + 1, n)
        finally:
            for f, _ in inst.values():
                if error is None:
                    f.terminate()
                f.freeInstance()
    return _truncate(out, done, error)
