"""SSP 1.0 packages (System Structure and Parameterization, Modelica Association): write one
from FMUs, parameter sets and connections, read it back, and run it on libcosim or on the
fmpy master of :mod:`wheelset_model.analysis.cosim`.

The package (a zip): ``SystemStructure.ssd`` (one system: a component per FMU instance with
its input and output connectors, units and a parameter binding; the connections; the units'
SI exponents; the default experiment with the OSP fixed-step annotation libcosim reads),
``resources/<component>.ssv`` (each instance's start values) and ``resources/*.fmu`` (each
FMU once, however many instances use it).  :func:`read_ssp` reads it with ``fmpy.ssp``, which
validates the description and the parameter sets against the standard's schemas.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from wheelset_model.analysis.cosim import System
from wheelset_model.errors import WheelsetError
from wheelset_model.fmu.model_description import BASE_UNITS

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
FMU_TYPE = "application/x-fmu-sharedlibrary"


@dataclass(frozen=True)
class SspSystem:
    """What a package holds: ``components`` name -> FMU file, ``parameters`` name ->
    {variable: value} (float, int, bool or str), ``connections`` (start component, output,
    end component, input), fixed ``step`` and ``stop_time`` [s]."""

    name: str
    components: dict
    parameters: dict = field(default_factory=dict)
    connections: tuple = ()
    step: float = 1e-3
    stop_time: float = 1.0


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _kind(value) -> str:
    return ("Boolean" if isinstance(value, bool) else "Integer" if isinstance(value, int)
            else "String" if isinstance(value, str) else "Real")


def _text(value) -> str:
    kind = _kind(value)
    return (str(value).lower() if kind == "Boolean" else repr(float(value)) if kind == "Real"
            else str(value))


def _connectors(fmu: Path) -> list:
    """(name, kind, type, unit) of every input and output of ``fmu`` (its description)."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    return [(v.name, v.causality, v.type, v.unit) for v in md.modelVariables
            if v.causality in ("input", "output")]


def _parameter_set(name: str, values: dict) -> bytes:
    root = ET.Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name})
    params = ET.SubElement(root, _q("ssv", "Parameters"))
    for var, value in values.items():
        p = ET.SubElement(params, _q("ssv", "Parameter"), name=var)
        ET.SubElement(p, _q("ssv", _kind(value)), value=_text(value))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def _component(elements, name: str, source: str, connectors, bound: bool, units: set):
    comp = ET.SubElement(elements, _q("ssd", "Component"),
                         {"name": name, "type": FMU_TYPE, "source": source})
    cons = ET.SubElement(comp, _q("ssd", "Connectors"))
    for var, kind, typ, unit in connectors:
        c = ET.SubElement(cons, _q("ssd", "Connector"), name=var, kind=kind)
        t = ET.SubElement(c, _q("ssc", typ if typ in ("Real", "Integer", "Boolean", "String")
                                else "Real"))
        if typ == "Real" and unit:
            t.set("unit", unit)
            units.add(unit)
    if bound:
        pb = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
        ET.SubElement(pb, _q("ssd", "ParameterBinding"), source=f"resources/{name}.ssv")


def _description(system: SspSystem, sources: dict, connectors: dict) -> bytes:
    for p, uri in NS.items():
        ET.register_namespace(p, uri)
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": system.name})
    sysel = ET.SubElement(root, _q("ssd", "System"), name=system.name)
    elements = ET.SubElement(sysel, _q("ssd", "Elements"))
    units: set = set()
    for name in system.components:
        _component(elements, name, sources[name], connectors[name],
                   bool(system.parameters.get(name)), units)
    conns = ET.SubElement(sysel, _q("ssd", "Connections")) if system.connections else None
    for a, av, b, bv in system.connections:  # (the schema wants none rather than an empty one)
        ET.SubElement(conns, _q("ssd", "Connection"), startElement=a, startConnector=av,
                      endElement=b, endConnector=bv)
    ud = ET.SubElement(root, _q("ssd", "Units"))
    for unit in sorted(units):
        u = ET.SubElement(ud, _q("ssc", "Unit"), name=unit)
        ET.SubElement(u, _q("ssc", "BaseUnit"), {k: str(v) for k, v in BASE_UNITS[unit].items()})
    de = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                       startTime="0.0", stopTime=repr(float(system.stop_time)))
    ann = ET.SubElement(ET.SubElement(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                        type="com.opensimulationplatform")
    alg = ET.SubElement(ann, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(float(system.step)))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def write_ssp(system: SspSystem, path: str | Path) -> Path:
    """Write ``system`` as an SSP package at ``path`` (``.ssp``); returns the path.

    Raises
    ------
    WheelsetError
        A connection that names an unknown component or connector, a wrong direction, or a
        unit without SI exponents.
    """
    path = Path(path)
    fmus = {name: Path(f) for name, f in system.components.items()}
    sources, packed = {}, {}
    for name, f in fmus.items():
        packed.setdefault(f.resolve(), f"resources/{f.name}")
        sources[name] = packed[f.resolve()]
    connectors = {name: _connectors(f) for name, f in fmus.items()}
    _check(system, connectors)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _description(system, sources, connectors))
        for name, values in system.parameters.items():
            if values:
                z.writestr(f"resources/{name}.ssv", _parameter_set(name, values))
        for f, arc in packed.items():
            z.write(f, arc)
    return path


def _check(system: SspSystem, connectors: dict) -> None:
    kinds = {n: {c[0]: c[1] for c in cs} for n, cs in connectors.items()}
    problems = []
    for a, av, b, bv in system.connections:
        for comp, var, want in ((a, av, "output"), (b, bv, "input")):
            got = kinds.get(comp, {}).get(var)
            if got != want:
                problems.append(f"connection {a}.{av} -> {b}.{bv}: {comp}.{var} is "
                                f"{got or 'not a connector'}, must be an {want}")
    units = {c[3] for cs in connectors.values() for c in cs if c[3]}
    problems += [f"unit {u!r}: no SI exponents known" for u in sorted(units - set(BASE_UNITS))]
    if problems:
        raise WheelsetError(problems, "SSP package")


def _value(p):
    return {"Real": float, "Integer": int, "Boolean": lambda x: x in ("true", "1"),
            "String": str}[p.type](p.value)


def read_ssp(path: str | Path, work_dir: str | Path) -> System:
    """The package at ``path`` as a :class:`~wheelset_model.analysis.cosim.System` (FMUs
    extracted into ``work_dir``), read and schema-validated by ``fmpy.ssp``; the step from
    the OSP annotation."""
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(path), validate=True)
    work = Path(work_dir)
    with zipfile.ZipFile(path) as z:
        z.extractall(work)
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    step = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                     "osp:FixedStepAlgorithm", NS)
    sims, initial = {}, {}
    for comp in ssd.system.elements:
        sims[comp.name] = work / comp.source
        initial[comp.name] = {p.name: _value(p) for b in comp.parameterBindings
                              for ps in b.parameterValues for p in ps.parameters}
    conns = tuple((c.startElement, c.startConnector, c.endElement, c.endConnector)
                  for c in ssd.system.connections)
    return System(sims, float(step.get("baseStepSize")), initial, conns)


def run_ssp_libcosim(path: str | Path, stop_time: float, record: dict, events=(),
                     progress=None) -> dict:
    """Run the package on libcosim (``CosimExecution.from_ssp_file``, the package's fixed
    step); arguments and result as :func:`~wheelset_model.analysis.cosim.run_libcosim`,
    ``progress(done, total)`` after each step."""
    from libcosimpy.CosimExecution import CosimExecution

    from wheelset_model.analysis.cosim import quiet_libcosim, run_execution

    with tempfile.TemporaryDirectory(prefix="wheelset_ssp_") as tmp:
        system = read_ssp(path, tmp)
        quiet_libcosim()
        ex = CosimExecution.from_ssp_file(str(tmp), int(round(system.step * 1e9)))
        out = run_execution(ex, system.simulators, system.step, stop_time, record, events,
                            progress)
        del ex  # the FMUs are unloaded before their folder goes
    return out


def run_ssp_fmpy(path: str | Path, stop_time: float, record: dict, events=(),
                 progress=None) -> dict:
    """The package on the fmpy master (:func:`~wheelset_model.analysis.cosim.run_fmpy`: the
    exchange libcosim makes); same result."""
    from wheelset_model.analysis.cosim import run_fmpy

    with tempfile.TemporaryDirectory(prefix="wheelset_ssp_") as tmp:
        return run_fmpy(read_ssp(path, tmp), stop_time, record, events, progress=progress)
