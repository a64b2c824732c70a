"""The FMU as masters see it: outputs in Initialization Mode, the declared output
dependencies (ModelStructure) against the model, and restored states that are checked."""

from __future__ import annotations

import json
import random
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402

from wheelset_model.fmu import interface as spec  # noqa: E402
from wheelset_model.rail.adhesion import adhesion_coefficient  # noqa: E402

from test_fmu_runs import Fmu  # noqa: E402

#: s0 past the adhesion peak (0.01378 at 40 km/h): there the slip pole is the rightmost and
#: max_pole_real depends on s0 and v; below it the free rotation's zero pole is, which the C
#: core behind fast linear steps counts as exactly 0 (docs/fmu.md), unchanged by s0.
INPUT_VALUES = {"s0": (0.0142, 0.0145), "v": (11.0, 11.5), "A": (0.0, 0.02),
                "torque_excitation": (500.0, 700.0), "vertical_force_left": (800.0, 900.0),
                "vertical_force_right": (0.0, -800.0), "adhesion_scale": (1.0, 0.7)}


def test_outputs_in_initialization_mode_are_real(wheelset_fmu, tmp_path):
    fmu = Fmu.__new__(Fmu)
    Fmu.__init__(fmu, wheelset_fmu, tmp_path, name="init")  # exits init with defaults
    fmu.close()
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu.dir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=fmu.dir, modelIdentifier="WheelsetRail",
                  instanceName="b")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setReal([vr["s0"], vr["v"]], [0.012, 15.0])
    slip, force, pole = f.getReal([vr["slip_left"], vr["adhesion_force_left"],
                                   vr["max_pole_real"]])
    assert slip == 0.012
    sim = spec.build_simulation({**spec.defaults(), "s0": 0.012, "v": 15.0})
    mu = adhesion_coefficient(0.012, 15.0, sim.model.params.adhesion)
    assert force == pytest.approx(sim.model.params.normal_load * mu, rel=1e-12)
    assert pole == pytest.approx(sim.operating_model().max_real, rel=1e-9)
    f.setReal([vr["s0"]], [0.002])  # a later value is seen at once
    assert f.getReal([vr["slip_left"]]) == [0.002]
    f.exitInitializationMode()
    f.terminate()
    f.freeInstance()


def _declared(fmu_path) -> dict:
    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    svs = list(root.find("ModelVariables"))
    name = {i: sv.get("name") for i, sv in enumerate(svs, 1)}
    out = {}
    for u in root.find("ModelStructure/Outputs"):
        deps = u.get("dependencies")
        out[name[int(u.get("index"))]] = (None if deps is None
                                          else {name[int(k)] for k in deps.split()})
    return out


@pytest.mark.parametrize("preset,contact", [("full", "linear"), ("paper", "linear"),
                                            ("full", "nonlinear")])
def test_declared_dependencies_are_exact(wheelset_fmu, tmp_path, preset, contact):
    declared = _declared(wheelset_fmu)
    assert declared == {k: set(v) for k, v in spec.OUTPUT_DEPENDENCIES.items()}
    start = {k: v0 for k, (v0, _) in INPUT_VALUES.items()}
    fmu = Fmu(wheelset_fmu, tmp_path, preset=preset, contact_model=contact,
              **{**start, "torque_excitation": 500.0, "vertical_force_left": 800.0})
    fmu.step(1e-3, 20)  # a state away from rest
    outputs = list(declared)
    base = fmu.get(*[o for o in outputs if o != "stable"])
    for name, (v0, v1) in INPUT_VALUES.items():
        fmu.set(name, v1)
        moved = fmu.get(*[o for o in outputs if o != "stable"])
        fmu.set(name, v0)
        assert np.array_equal(fmu.get(*[o for o in outputs if o != "stable"]), base)
        reals = [o for o in outputs if o != "stable"]
        disp = max(abs(b) for o, b in zip(reals, base) if o.startswith("wheel_") and
                   o != "wheel_twist")  # the four displacements share one scale (docs/fmu.md)
        for o, b, m in zip(reals, base, moved):
            listed = name in declared[o]
            scale = max(abs(b), abs(m), disp if o.startswith("wheel_") and o != "wheel_twist"
                        else 0.0)
            # unchanged when not listed, up to the round-off of another numerical path (fast
            # linear steps run in the C core, A > 0 on the exact path: an output row that does
            # not depend on A is then computed by other code)
            changed = abs(m - b) > 8 * np.finfo(float).eps * scale
            assert changed == listed, (o, name, b, m)


def _state_bytes(fmu) -> bytes:
    st = fmu.f.getFMUstate()
    data = bytes(fmu.f.serializeFMUstate(st))
    fmu.f.freeFMUstate(st)
    return data


def _mutations(data: bytes, rng: random.Random):
    """100 malformed or out-of-range states: byte damage, then JSON-level edits."""
    doc = json.loads(data)
    yield from (b"", data[:len(data) // 2], b"\xff\xfe" + data, data.replace(b"{", b"[", 1))
    for _ in range(16):
        b = bytearray(data)
        b[rng.randrange(len(b))] = rng.randrange(256)
        yield bytes(b)

    def edit(fn):
        d = json.loads(json.dumps(doc))
        fn(d)
        return json.dumps(d).encode()

    rt = lambda d: d["runtime"]  # noqa: E731
    fixed = [
        lambda d: d["values"].__setitem__("s0", 5.0),
        lambda d: d["values"].__setitem__("v", 0.0),
        lambda d: d["values"].__setitem__("A", -1.0),
        lambda d: d["values"].__setitem__("alpha", 1.5),
        lambda d: d["values"].__setitem__("modes", 0),
        lambda d: d["values"].__setitem__("modes", True),
        lambda d: d["values"].__setitem__("preset", "fast"),
        lambda d: d["values"].__setitem__("contact_model", 3),
        lambda d: d["values"].pop("N0"),
        lambda d: d["values"].__setitem__("unknown", 1.0),
        lambda d: d.pop("values"),
        lambda d: d.pop("runtime"),
        lambda d: d.__setitem__("values", []),
        lambda d: rt(d).__setitem__("x", rt(d)["x"][:-1]),
        lambda d: rt(d).__setitem__("x", rt(d)["x"] + [0.0]),
        lambda d: rt(d).__setitem__("x", "zeros"),
        lambda d: rt(d).__setitem__("u", [0.0]),
        lambda d: rt(d).__setitem__("time", "now"),
        lambda d: rt(d).__setitem__("s0", 2.0),
        lambda d: rt(d).__setitem__("v", -3.0),
        lambda d: rt(d).pop("A"),
        lambda d: rt(d).__setitem__("extra", 1),
        lambda d: rt(d).__setitem__("adhesion_scale", 0.0),
        lambda d: rt(d).__setitem__("adhesion_scale", 1.6),
        lambda d: rt(d).pop("adhesion_scale"),
        lambda d: d["values"].__setitem__("adhesion_scale", -0.4),
    ]
    yield from (edit(fn) for fn in fixed)
    yield data.replace(b'"time": ', b'"time": NaN, "t": ', 1)  # JSON with a NaN literal
    keys = ["s0", "v", "A", "alpha", "beta", "N0", "r", "rho_ad", "rayleigh_a", "rayleigh_b",
            "freezing_frequency", "torque_position"]
    bad = [float("inf"), -1e300, "1", None, [1.0], {"v": 1}]
    while True:  # random field/value pairs for the rest
        k, v = rng.choice(keys), rng.choice(bad)
        if v in (-1e300,) and k in ("torque_position",):
            continue
        yield edit(lambda d, k=k, v=v: d["values"].__setitem__(k, v)).replace(
            b"Infinity", b"1e999")


def test_100_mutated_states_are_refused_with_fmi2error(wheelset_fmu, tmp_path):
    fmu = Fmu(wheelset_fmu, tmp_path, s0=0.009, torque_excitation=300.0)
    fmu.step(1e-3, 5)
    good = _state_bytes(fmu)
    before = fmu.get("wheel_twist", "slip_left")
    rng = random.Random(11)
    count = refused = 0
    for data in _mutations(good, rng):
        if count == 100:
            break
        count += 1
        try:
            st = fmu.f.deSerializeFMUstate(data)
        except FMICallException as exc:
            assert exc.status == 3  # fmi2Error, not fmi2Fatal
            refused += 1
        else:  # harmless byte damage (e.g. inside a digit) may still be a valid state
            assert spec.state_problems(spec.state_from_bytes(data)) == [], data[:200]
            fmu.f.setFMUstate(st)
            fmu.f.freeFMUstate(st)
            st = fmu.f.deSerializeFMUstate(good)
            fmu.f.setFMUstate(st)
            fmu.f.freeFMUstate(st)
        assert np.array_equal(fmu.get("wheel_twist", "slip_left"), before)
    assert count == 100 and refused >= 90, refused
    fmu.step(1e-3)  # still usable
    fmu.close()
