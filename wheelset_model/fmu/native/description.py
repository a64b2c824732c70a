"""``modelDescription.xml`` of the native FMU.

Inputs and outputs are the pythonfmu FMU's (``fmu.interface.VARIABLES``): names, value
references (the index in that list), units, causality, start values and output dependencies.
The parameters that need the finite-element model rebuilt are constants of this FMU, listed
with the values it was built with (causality ``local``, variability ``constant``); ``rho_ad``
(it enters only the adhesion law) and ``contact_model`` stay parameters.  ``discretisation``
does not apply (the native integrator is described in ``docs/fmu.md``) and is left out.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from wheelset_model.fmu.interface import OUTPUT_DEPENDENCIES, UNITS, VARIABLES, _TRACK_VARIABLES
from wheelset_model.errors import WheelsetError
from wheelset_model.fmu.model_description import fix_model_description

#: Parameters of the pythonfmu FMU that stay parameters here.
TUNABLE = ("rho_ad", "contact_model")
#: Parameters of the pythonfmu FMU without meaning here.
LEFT_OUT = ("discretisation",)


def build_constants(lin, values: dict) -> dict:
    """FMU variable name -> the value this build fixes (floats, ints and strings)."""
    from wheelset_model.rail.track import TrackParameters

    params, model = lin.params, lin.matrices.model
    track = params.track or getattr(model, "track", None) or TrackParameters()
    radii = {d.wheel_radius for d in model.discs}
    out = {"alpha": float(values["alpha"]), "beta": float(values["beta"]),
           "N0": float(params.normal_load),
           "r": float(radii.pop()) if len(radii) == 1 else 0.0,
           "rayleigh_a": float(params.rayleigh_a), "rayleigh_b": float(params.rayleigh_b),
           "torque_position": float(lin.torque_position),
           "freezing_frequency": float(values["freezing_frequency"]),
           "modes": int(lin.modes), "preset": str(values["preset"]),
           "freezing": str(values["freezing"])}
    out.update({f"track_{f}": float(getattr(track, f)) for f, _, _ in _TRACK_VARIABLES})
    return out


def _fmt(x) -> str:
    return repr(float(x))


def _variable(parent, vr: int, var, constants: dict, rho: float):
    attrs = {"name": var.name, "valueReference": str(vr), "description": var.description}
    start = var.start
    if var.causality == "input":
        attrs.update(causality="input", variability="continuous")
    elif var.causality == "output":
        attrs.update(causality="output",
                     variability="discrete" if var.kind == "Boolean" else "continuous")
        start = None
    elif var.name in TUNABLE:
        attrs.update(causality="parameter", variability="fixed")
        start = rho if var.name == "rho_ad" else start
    else:
        attrs.update(causality="local", variability="constant")
        start = constants[var.name]
        attrs["description"] += " (fixed when this FMU was built)"
    sv = ET.SubElement(parent, "ScalarVariable", attrs)
    t = ET.SubElement(sv, var.kind)
    if start is not None:
        t.set("start", _fmt(start) if var.kind == "Real" else
              (str(start).lower() if var.kind == "Boolean" else str(start)))


def model_description(nm, guid: str, model_identifier: str, sources) -> str:
    """The description of the native FMU built from ``nm`` (:class:`~.data.NativeModel`)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_identifier, "guid": guid,
        "description": ("Railway wheelset on a rail, linearised about the steady running state "
                        "(slip s0, speed v): native runtime, no Python needed"),
        "author": "wheelset developers", "generationTool": "wheelset (native export)",
        "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false",
        "providesDirectionalDerivative": "false"})
    sf = ET.SubElement(cs, "SourceFiles")
    for f in sources:
        ET.SubElement(sf, "File", name=f)
    cats = ET.SubElement(root, "LogCategories")
    for name, text in (("logStatusError", "errors: refused values, failed steps"),
                       ("logAll", "everything else (with debug logging on)")):
        ET.SubElement(cats, "Category", name=name, description=text)
    mv = ET.SubElement(root, "ModelVariables")
    for vr, var in enumerate(VARIABLES):
        if var.name not in LEFT_OUT:
            _variable(mv, vr, var, nm.constants, nm.law["rho"])
    ET.SubElement(root, "ModelStructure")
    xml = ET.tostring(root, encoding="unicode")
    units = {k: v for k, v in UNITS.items() if k not in LEFT_OUT}
    return fix_model_description(xml, units, dependencies=OUTPUT_DEPENDENCIES,
                                 can_get_and_set_state=True, can_serialize_state=True)


def split_constants(fmu_path, start_values: dict) -> tuple[dict, dict]:
    """(values to set, the FMU's constants): a native FMU has its model's parameters built in
    (variability ``constant``); a start value for one must equal it.

    Raises
    ------
    WheelsetError
        Naming every start value that differs from the FMU's constant.
    """
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    consts = {}
    for v in md.modelVariables:
        if v.variability == "constant" and v.start is not None:
            consts[v.name] = {"Real": float, "Integer": int}.get(v.type, str)(v.start)
    problems = [f"{k} = {val!r}: this FMU was built with {k} = {consts[k]!r} (a constant; "
                "rebuild it to change)" for k, val in start_values.items()
                if k in consts and val != consts[k]]
    if problems:
        raise WheelsetError(problems, "FMU constants")
    return {k: v for k, v in start_values.items() if k not in consts}, consts
