"""``modelDescription.xml`` of the native FMU in FMI 3.0, derived from its FMI 2.0 description.

The FMI 3.0 FMU has the FMI 2.0 FMU's variables (names, value references, units, causality,
variability, start values, descriptions) in the FMI 3 types — ``Real`` → ``Float64``,
``Integer`` → ``Int32``, ``Boolean``, ``String`` (its start as a ``<Start>`` element) — plus the
independent variable ``time`` that FMI 3.0 requires, at the value reference after the pythonfmu
FMU's variables.  The model structure is the same, with FMI 3.0's value references in place of FMI 2.0's
1-based variable indices.  The C sources are listed in ``sources/buildDescription.xml``
(:func:`build_description`), where FMI 3.0 keeps them.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

#: FMI 2.0 element -> FMI 3.0 element of a variable.
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
#: Name of the independent variable.
TIME = "time"


def _cosimulation(cs2: ET.Element) -> dict:
    return {"modelIdentifier": cs2.get("modelIdentifier"), "needsExecutionTool": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canGetAndSetFMUState": cs2.get("canGetAndSetFMUstate", "false"),
            "canSerializeFMUState": cs2.get("canSerializeFMUstate", "false"),
            "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "providesIntermediateUpdate": "false", "canReturnEarly": "false",
            "hasEventMode": "false"}


def _variable(parent: ET.Element, sv: ET.Element) -> None:
    (typed,) = list(sv)
    attrs = {k: sv.get(k) for k in ("name", "valueReference", "description", "causality",
                                    "variability", "initial") if sv.get(k) is not None}
    kind = TYPES[typed.tag]
    start = typed.get("start")
    for k in ("unit", "displayUnit"):
        if typed.get(k) is not None:
            attrs[k] = typed.get(k)
    if start is not None and kind != "String":
        attrs["start"] = start
    el = ET.SubElement(parent, kind, attrs)
    if start is not None and kind == "String":
        ET.SubElement(el, "Start", value=start)


def _structure(parent: ET.Element, ms2: ET.Element, vr_of_index: dict) -> None:
    def vrs(text):
        return " ".join(vr_of_index[int(i)] for i in (text or "").split())

    for section, tag in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for u in ms2.findall(f"{section}/Unknown"):
            attrs = {"valueReference": vr_of_index[int(u.get("index"))]}
            if u.get("dependencies") is not None:
                attrs["dependencies"] = vrs(u.get("dependencies"))
                if u.get("dependenciesKind") is not None and attrs["dependencies"]:
                    attrs["dependenciesKind"] = u.get("dependenciesKind")
            ET.SubElement(parent, tag, attrs)


def model_description3(xml2: str, token: str, time_vr: int) -> str:
    """The FMI 3.0 description for the FMI 2.0 description ``xml2`` of the native FMU, with
    instantiation token ``token`` and ``time`` at value reference ``time_vr`` (the runtime's
    ``VR_TIME``, one past the pythonfmu FMU's variables)."""
    root2 = ET.fromstring(xml2)
    attrs = {k: v for k, v in root2.attrib.items()
             if k in ("modelName", "description", "author", "generationTool")}
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0", **attrs,
                                              "instantiationToken": token})
    ET.SubElement(root, "CoSimulation", _cosimulation(root2.find("CoSimulation")))
    for tag in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        el = root2.find(tag)
        if el is not None:
            root.append(el)
    mv = ET.SubElement(root, "ModelVariables")
    variables = root2.findall("ModelVariables/ScalarVariable")
    vr_of_index = {i + 1: sv.get("valueReference") for i, sv in enumerate(variables)}
    if any(int(sv.get("valueReference")) == time_vr for sv in variables):
        raise ValueError(f"value reference {time_vr} of time is taken")
    ET.SubElement(mv, "Float64", {"name": TIME, "valueReference": str(time_vr),
                                  "causality": "independent", "variability": "continuous",
                                  "unit": "s", "description": "simulation time"})
    for sv in variables:
        _variable(mv, sv)
    _structure(ET.SubElement(root, "ModelStructure"), root2.find("ModelStructure"), vr_of_index)
    ET.indent(root, "  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


def time_value_reference(xml3: str) -> int:
    """The value reference of ``time`` in an FMI 3.0 description."""
    for v in ET.fromstring(xml3).find("ModelVariables"):
        if v.get("name") == TIME:
            return int(v.get("valueReference"))
    raise ValueError("no independent variable 'time'")


def build_description(model_identifier: str, sources) -> str:
    """``sources/buildDescription.xml`` (FMI 3.0): one build configuration, C99, the sources."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    conf = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    fs = ET.SubElement(conf, "SourceFileSet", language="C99")
    for f in sources:
        ET.SubElement(fs, "SourceFile", name=f)
    ET.indent(root, "  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")
