"""WheelsetRailNative-fmi3.fmu: the native FMU in FMI 3.0 co-simulation, from the same C core as
the FMI 2.0 one. Its description against the FMI 2.0 FMU's variables, its binary, whole runs
through ``fmpy.simulate_fmu`` against the FMI 2.0 FMU, errors and the FMU state through FMI 3.0.
(win64 under wine: ``tests/test_native_windows.py``.)"""

from __future__ import annotations

import io
import math
import sys
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from wheelset_model.fmu import interface as spec  # noqa: E402
from wheelset_model.fmu.native import description3  # noqa: E402
from wheelset_model.rail.linear_model import OUTPUTS  # noqa: E402
from wheelset_model.units import kmh_to_ms  # noqa: E402

on_linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="linux binary")
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def test_validates_and_has_the_fmi2_fmus_variables(native_fmu3, native_fmus):
    assert validate_fmu(str(native_fmu3)) == []
    md3, md2 = read_model_description(str(native_fmu3)), read_model_description(
        str(native_fmus["full"]))
    assert md3.fmiVersion == "3.0" and md3.coSimulation.modelIdentifier == "WheelsetRailNative"
    assert md3.guid == md2.guid  # the same data: the token is the data's hash
    v3 = {v.name: v for v in md3.modelVariables}
    for v in md2.modelVariables:
        w = v3[v.name]
        assert (w.valueReference, w.causality, w.variability, w.type) == (
            v.valueReference, v.causality, v.variability, TYPES[v.type])
        assert (w.unit, w.start, w.description) == (v.unit, v.start, v.description)
    time = v3["time"]
    assert time.causality == "independent" and time.valueReference == len(spec.VARIABLES)
    deps3 = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md3.outputs}
    deps2 = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md2.outputs}
    assert deps3 == deps2 == {k: sorted(v) for k, v in spec.OUTPUT_DEPENDENCIES.items()}
    with zipfile.ZipFile(native_fmu3) as z:
        names = set(z.namelist())
        build = z.read("sources/buildDescription.xml").decode()
    sources = [f for b in md3.buildConfigurations for fs in b.sourceFileSets
               for f in fs.sourceFiles]
    assert sources and all(f"sources/{s}" in names for s in sources), build
    assert "binaries/x86_64-linux/WheelsetRailNative.so" in names
    assert "linux64" in fmpy.supported_platforms(str(native_fmu3))


@on_linux
def test_binary_needs_only_the_c_library_and_exports_fmi3(native_fmu3):
    from elftools.elf.dynamic import DynamicSection
    from elftools.elf.elffile import ELFFile

    with zipfile.ZipFile(native_fmu3) as z:
        elf = ELFFile(io.BytesIO(z.read("binaries/x86_64-linux/WheelsetRailNative.so")))
        needed = [t.needed for s in elf.iter_sections() if isinstance(s, DynamicSection)
                  for t in s.iter_tags() if t.entry.d_tag == "DT_NEEDED"]
        exported = {s.name for s in elf.get_section_by_name(".dynsym").iter_symbols()
                    if s["st_shndx"] != "SHN_UNDEF" and s.name
                    and s["st_info"]["bind"] == "STB_GLOBAL"}
    assert set(needed) <= {"libc.so.6", "libm.so.6"}
    assert exported and all(n.startswith("fmi3") for n in exported)
    for name in ("fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3GetFloat64",
                 "fmi3SerializeFMUState", "fmi3EnterEventMode", "fmi3GetClock"):
        assert name in exported  # every function of the standard, unsupported ones included


def _signals(steps, h, nonlinear):
    """The issue's sequences: s0 and v ramping with torque (linear), v ramping with a torque
    sinusoid (nonlinear), sampled at every communication point."""
    t = np.arange(steps + 1) * h
    T = steps * h
    s0 = np.full_like(t, 0.009) if nonlinear else 0.005 + 0.002 * t / T
    sig = np.zeros(len(t), dtype=[("time", float), ("s0", float), ("v", float),
                                  ("torque_excitation", float), ("vertical_force_left", float)])
    sig["time"], sig["s0"], sig["v"] = t, s0, kmh_to_ms(40) + t
    sig["torque_excitation"] = (800 if nonlinear else 500) * np.sin(2 * math.pi * 15 * t)
    sig["vertical_force_left"] = 2000 * np.sin(2 * math.pi * 60 * t)
    return sig


@pytest.mark.parametrize("contact", ["linear", "nonlinear"])
def test_simulate_fmu_equals_the_fmi2_fmu(native_fmu3, native_fmus, contact):
    h, steps = 1e-3, 300
    sig = _signals(steps, h, contact == "nonlinear")
    out = list(OUTPUTS) + ["max_pole_real", "stable"]
    res = [fmpy.simulate_fmu(str(f), stop_time=steps * h, step_size=h, output_interval=h,
                             start_values={"contact_model": contact}, input=sig, output=out)
           for f in (native_fmus["full"], native_fmu3)]
    a, b = res
    assert len(a) == len(b) > steps
    for name in out:
        np.testing.assert_allclose(b[name], a[name], rtol=1e-13,
                                   atol=1e-13 * max(np.abs(a[name]).max(), 1e-300))
    assert np.ptp(a["slip_left"]) > 1e-4  # the inputs did move the wheelset


class Fmu3:
    def __init__(self, path, tmp, **start):
        from fmpy import extract
        from fmpy.fmi3 import FMU3Slave

        self.dir = extract(str(path), str(tmp / "x3"))
        md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.f = FMU3Slave(guid=md.guid, unzipDirectory=self.dir,
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i3")
        self.f.instantiate()
        for k, v in start.items():
            self.f.setFloat64([self.vr[k]], [v])
        self.f.enterInitializationMode(startTime=0.0)
        self.f.exitInitializationMode()
        self.t = 0.0

    def step(self, n=1, h=1e-3):
        for _ in range(n):
            self.f.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            self.t += h

    def get(self, *names):
        return np.array(self.f.getFloat64([self.vr[n] for n in names]))


def test_state_errors_and_time_through_fmi3(native_fmu3, tmp_path, capsys):
    f = Fmu3(native_fmu3, tmp_path, s0=0.011, torque_excitation=300.0)
    f.step(20)
    assert f.get("time")[0] == pytest.approx(0.02, abs=1e-15)
    st = f.f.getFMUState()
    blob = f.f.serializeFMUState(st)
    f.step(30)
    y = f.get("wheel_twist", "slip_left", "max_pole_real")
    f.f.setFMUState(f.f.deserializeFMUState(blob))
    f.step(30)
    np.testing.assert_array_equal(f.get("wheel_twist", "slip_left", "max_pole_real"), y)
    assert f.f.getBoolean([f.vr["stable"]])[0] in (True, False)
    with pytest.raises(FMICallException):
        f.f.setFloat64([f.vr["s0"]], [1.5])
    with pytest.raises(FMICallException):  # refused until corrected
        f.step()
    f.f.setFloat64([f.vr["s0"]], [0.011])
    f.step()
    with pytest.raises(FMICallException):  # an unsupported function says so
        f.f.enterEventMode()
    with pytest.raises(FMICallException):
        f.f.setFloat64([f.vr["time"]], [1.0])
    f.f.terminate()
    f.f.freeInstance()
    logged = capsys.readouterr().out
    assert "refused: s0 = 1.5: must be |s0| < 1" in logged
    assert "fmi3EnterEventMode: not supported" in logged
    assert "time is the independent variable" in logged


def test_description_conversion_refuses_a_taken_time_reference(native_fmus):
    with zipfile.ZipFile(native_fmus["paper"]) as z:
        xml2 = z.read("modelDescription.xml").decode()
    with pytest.raises(ValueError, match="value reference 0 of time is taken"):
        description3.model_description3(xml2, "{x}", 0)
