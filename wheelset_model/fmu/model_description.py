"""Repair and check pythonfmu's ``modelDescription.xml``.

pythonfmu 0.7.0 writes a description that does not pass ``fmpy.validation.validate_fmu``, has no
units and no output dependencies. :func:`fix_model_description` rewrites it from what the slave
class declares (``UNITS``, ``DEPENDENCIES``, state capabilities); :func:`validate` lists every
remaining problem.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Mapping, Sequence

from wheelset_model.units import KMH_PER_MS
from wheelset_model.fmu.binary import FmuBuildError

#: FMI 2.0 exponents of the SI base units, per unit name (Modelica spelling).
BASE_UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1},
    "rad/s": {"rad": 1, "s": -1},
    "1/s": {"s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "kg/m3": {"kg": 1, "m": -3},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m": {"kg": 1, "m": -1},
    "N.m2": {"kg": 1, "m": 3, "s": -2},
    "N.s2/m2": {"kg": 1, "m": -1},
    "N.m.s": {"kg": 1, "m": 2, "s": -1},
    "W": {"kg": 1, "m": 2, "s": -3},
}

#: Display units per unit: name -> ``factor`` with ``display = factor * value`` (FMI 2.0
#: schema: "DisplayUnit_value = factor*Unit_value + offset"; offsets are not needed here).
DISPLAY_UNITS: dict[str, dict[str, float]] = {
    "m/s": {"km/h": KMH_PER_MS},
    "rad": {"deg": 180.0 / math.pi},
    "rad/s": {"rpm": 30.0 / math.pi},
    "m": {"mm": 1e3},
    "N": {"kN": 1e-3},
    "N.m": {"kN.m": 1e-3},
    "Pa": {"MPa": 1e-6},
    "1": {"%": 100.0},
}

#: DefaultExperiment written when the slave declares none: (startTime, stopTime, stepSize) in s.
DEFAULT_EXPERIMENT = (0.0, 1.0, 1e-3)

_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
# fmiModelDescription children in schema order
_ROOT_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions",
               "LogCategories", "DefaultExperiment", "VendorAnnotations", "ModelVariables",
               "ModelStructure")


def _type_element(sv: ET.Element) -> ET.Element:
    for child in sv:
        if child.tag in _TYPES:
            return child
    raise FmuBuildError(f"variable {sv.get('name')!r} has no type element", "modelDescription")


def _normalise_units(units: Mapping[str, object] | None, names: set[str],
                     problems: list[str]) -> dict[str, tuple[str, str | None]]:
    out = {}
    for name, spec in (units or {}).items():
        if isinstance(spec, str):
            unit, display = spec, None
        else:
            if len(spec) != 2:
                problems.append(f"UNITS[{name!r}] = {spec!r}: must be 'unit' or ('unit', "
                                "'display unit')")
                continue
            unit, display = spec
        if name not in names:
            problems.append(f"UNITS[{name!r}]: no variable of that name")
        if unit not in BASE_UNITS:
            problems.append(f"UNITS[{name!r}]: unknown unit {unit!r} (known: "
                            f"{', '.join(BASE_UNITS)})")
        elif display is not None and display not in DISPLAY_UNITS.get(unit, {}):
            problems.append(f"UNITS[{name!r}]: unknown display unit {display!r} for {unit!r} "
                            f"(known: {', '.join(DISPLAY_UNITS.get(unit, {})) or 'none'})")
        out[name] = (unit, display)
    return out


def _check_dependencies(deps: Mapping[str, Sequence[str]] | None, svs: list[ET.Element],
                        problems: list[str]) -> None:
    causality = {sv.get("name"): sv.get("causality", "local") for sv in svs}
    for out, knowns in (deps or {}).items():
        if causality.get(out) != "output":
            problems.append(f"DEPENDENCIES[{out!r}]: not an output")
        for k in knowns:
            if causality.get(k) != "input":
                problems.append(f"DEPENDENCIES[{out!r}]: {k!r} is not an input")


def _fmt(x: float) -> str:
    return repr(float(x))  # shortest string that reads back as the same double


def _fix_variables(svs: list[ET.Element], unit_of: dict) -> dict[str, set[str]]:
    """Variability, initial, start formatting and units of each variable; returns the units
    used with their display units."""
    used: dict[str, set[str]] = {}
    for sv in svs:
        t = _type_element(sv)
        causality = sv.get("causality", "local")
        variability = sv.get("variability")
        if causality in ("parameter", "calculatedParameter"):
            if variability in (None, "continuous", "discrete"):
                sv.set("variability", "fixed")
        elif t.tag != "Real" and variability in (None, "continuous"):
            sv.set("variability", "discrete")
        if causality == "output" and sv.get("initial") is None and t.get("start") is None:
            sv.set("initial", "calculated")
        if t.tag != "Real":
            continue
        if t.get("start") is not None:
            t.set("start", _fmt(float(t.get("start"))))
        if sv.get("name") in unit_of:
            unit, display = unit_of[sv.get("name")]
            t.set("unit", unit)
            used.setdefault(unit, set())
            if display is not None:
                t.set("displayUnit", display)
                used[unit].add(display)
    return used


def _unit_definitions(used: dict[str, set[str]]) -> ET.Element | None:
    if not used:
        return None
    ud = ET.Element("UnitDefinitions")
    for unit in sorted(used):
        u = ET.SubElement(ud, "Unit", name=unit)
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[unit].items()})
        for d in sorted(used[unit]):
            ET.SubElement(u, "DisplayUnit", name=d, factor=_fmt(DISPLAY_UNITS[unit][d]))
    return ud


def _unknown(parent: ET.Element, index: int, knowns: list[int] | None) -> None:
    attrs = {"index": str(index)}
    if knowns is not None:  # no attribute: depends on every known
        attrs["dependencies"] = " ".join(map(str, knowns))
        if knowns:
            attrs["dependenciesKind"] = " ".join(["dependent"] * len(knowns))
    ET.SubElement(parent, "Unknown", attrs)


def _model_structure(svs: list[ET.Element],
                     deps: Mapping[str, Sequence[str]] | None) -> ET.Element:
    """Outputs and InitialUnknowns, in variable order. An output listed in ``deps`` depends on
    exactly those inputs at a communication point; in Initialization Mode also on every
    parameter (each one may change the operating point's outputs)."""
    index = {sv.get("name"): i for i, sv in enumerate(svs, 1)}
    params = [i for i, sv in enumerate(svs, 1) if sv.get("causality") == "parameter"]
    ms = ET.Element("ModelStructure")
    outputs = [sv for sv in svs if sv.get("causality") == "output"]
    initial = [sv for sv in svs
               if (sv.get("causality") == "output"
                   and sv.get("initial", "calculated") in ("calculated", "approx"))
               or sv.get("causality") == "calculatedParameter"]

    def knowns(sv, at_init):
        if deps is None or sv.get("name") not in deps:
            return None
        inputs = sorted(index[k] for k in deps[sv.get("name")])
        return sorted(inputs + params) if at_init else inputs

    if outputs:
        o = ET.SubElement(ms, "Outputs")
        for sv in outputs:
            _unknown(o, index[sv.get("name")], knowns(sv, False))
    if initial:
        iu = ET.SubElement(ms, "InitialUnknowns")
        for sv in initial:
            _unknown(iu, index[sv.get("name")], knowns(sv, True))
    return ms


def _replace(root: ET.Element, tag: str, new: ET.Element | None) -> None:
    old = root.find(tag)
    if old is not None:
        root.remove(old)
    if new is not None:
        root.append(new)


def fix_model_description(xml: str, units: Mapping[str, object] | None = None, *,
                          dependencies: Mapping[str, Sequence[str]] | None = None,
                          can_get_and_set_state: bool = False,
                          can_serialize_state: bool = False,
                          default_experiment: tuple[float, float, float] | None
                          = DEFAULT_EXPERIMENT) -> str:
    """Rewrite a pythonfmu 0.7.0 ``modelDescription.xml`` so that it conforms to FMI 2.0.

    What pythonfmu 0.7.0 gets wrong, and the fix (measured with ``fmpy.validation``):

    - Boolean/Integer/String variables without ``variability`` default to ``continuous``,
      which FMI forbids for non-Real types -> ``discrete`` (``fixed`` for parameters);
      parameters without variability -> ``fixed``;
    - ``ModelStructure`` has no ``InitialUnknowns`` and no dependencies -> rebuilt, with the
      declared ``dependencies`` of each output (outputs not declared depend on everything);
      outputs without start get ``initial="calculated"``;
    - no units -> ``unit``/``displayUnit`` from ``units`` and ``UnitDefinitions``;
    - no ``DefaultExperiment`` unless the slave declares one -> ``default_experiment``;
    - Real start values with 16 significant digits (0.009 -> 0.008999999999999999) ->
      shortest round-trip repr;
    - ``canGetAndSetFMUstate``/``canSerializeFMUstate`` always ``false`` -> the given flags.

    Parameters
    ----------
    xml : str
        modelDescription.xml as written by pythonfmu.
    units : mapping, optional
        Variable name -> ``"unit"`` or ``("unit", "display unit")`` (the slave's ``UNITS``).
    dependencies : mapping, optional
        Output name -> the inputs it depends on directly (the slave's ``DEPENDENCIES``).
    can_get_and_set_state, can_serialize_state : bool
        Capability flags of the CoSimulation element.
    default_experiment : (float, float, float) or None
        (startTime, stopTime, stepSize) in s, used only if the description has none.

    Returns
    -------
    str
        The fixed description (UTF-8 XML text with declaration).

    Raises
    ------
    FmuBuildError
        Listing every bad ``units`` or ``dependencies`` entry.
    """
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables")
    svs = list(variables) if variables is not None else []
    problems: list[str] = []
    unit_of = _normalise_units(units, {sv.get("name") for sv in svs}, problems)
    _check_dependencies(dependencies, svs, problems)
    if problems:
        raise FmuBuildError(problems, "modelDescription declarations")

    used = _fix_variables(svs, unit_of)
    cs = root.find("CoSimulation")
    if cs is not None:
        cs.set("canGetAndSetFMUstate", str(bool(can_get_and_set_state)).lower())
        cs.set("canSerializeFMUstate", str(bool(can_serialize_state)).lower())
    _replace(root, "UnitDefinitions", _unit_definitions(used))
    if root.find("DefaultExperiment") is None and default_experiment is not None:
        t0, t1, h = default_experiment
        root.append(ET.Element("DefaultExperiment", startTime=_fmt(t0), stopTime=_fmt(t1),
                               stepSize=_fmt(h)))
    _replace(root, "ModelStructure", _model_structure(svs, dependencies))

    children = sorted(root, key=lambda e: _ROOT_ORDER.index(e.tag)
                      if e.tag in _ROOT_ORDER else len(_ROOT_ORDER))
    for c in list(root):
        root.remove(c)
    root.extend(children)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode", xml_declaration=False).join(
        ('<?xml version="1.0" encoding="UTF-8"?>\n', "\n"))


def house_problems(xml: str) -> list[str]:
    """Our own rules beyond FMI: every interface variable has a description, every Real one a
    unit. Returns one line per problem (empty if none)."""
    root = ET.fromstring(xml)
    fmi3 = root.get("fmiVersion", "").startswith("3")
    problems = []
    for sv in root.find("ModelVariables") or []:
        name, causality = sv.get("name"), sv.get("causality", "local")
        if causality == "local":
            continue
        if not sv.get("description"):
            problems.append(f'variable "{name}": no description')
        if fmi3:  # the variable element is typed itself (Float64, ...)
            if sv.tag == "Float64" and sv.get("unit") is None:
                problems.append(f'variable "{name}": no unit')
        elif _type_element(sv).tag == "Real" and sv.find("Real").get("unit") is None:
            problems.append(f'variable "{name}": no unit (add it to the slave\'s UNITS)')
    return problems


def validate(fmu: str | Path) -> list[str]:
    """Every conformance problem of an FMU: ``fmpy.validation.validate_fmu`` plus
    :func:`house_problems`. Empty list if none."""
    from fmpy.validation import validate_fmu

    problems = list(validate_fmu(str(fmu)))
    with zipfile.ZipFile(fmu) as z:
        problems += house_problems(z.read("modelDescription.xml").decode("utf-8"))
    return problems
