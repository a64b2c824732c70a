"""WheelsetRailNative.fmu as its users run it: the model description against the Python FMU's
interface, the binary's dependencies, errors, state, instances, a compiled importer in a minimal
environment, the sanitizers, and fmpy under another Python version."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import FmuInstance as Native
from conftest import host_table

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from wheelset_model.fmu import interface as spec  # noqa: E402
from wheelset_model.fmu.native import export  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
on_linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="linux64 binary")


@pytest.fixture(scope="module")
def fmu(native_fmus):
    return native_fmus["full"]


# -- what it is ------------------------------------------------------------------------------------

def test_validates_and_has_the_python_fmus_interface(fmu):
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    assert md.coSimulation.modelIdentifier == "WheelsetRailNative"
    by_name = {v.name: v for v in md.modelVariables}
    for vr, var in enumerate(spec.VARIABLES):
        if var.causality not in ("input", "output"):
            continue
        v = by_name[var.name]
        assert (v.valueReference, v.causality, v.type) == (vr, var.causality, var.kind)
        assert v.unit == var.unit or (var.unit is None and v.unit is None)
        if var.causality == "input":
            assert float(v.start) == var.start
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps == {k: sorted(v) for k, v in spec.OUTPUT_DEPENDENCIES.items()}
    # build-time parameters are constants with their values; rho_ad and contact_model stay
    assert by_name["preset"].variability == "constant" and by_name["preset"].start == "full"
    assert by_name["modes"].variability == "constant" and int(by_name["modes"].start) == 16
    assert by_name["N0"].variability == "constant" and float(by_name["N0"].start) == 1e5
    assert by_name["rho_ad"].causality == "parameter"
    assert by_name["contact_model"].causality == "parameter"
    sources = [f for b in md.buildConfigurations for fs in b.sourceFileSets
               for f in fs.sourceFiles]
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
    assert sources and all(f"sources/{s}" in names for s in sources)
    assert {f"sources/{h}" for h in export.FMI_HEADERS[2]} <= names


@on_linux
def test_binary_needs_only_the_c_library_and_no_build_path(fmu, tmp_path):
    from elftools.elf.dynamic import DynamicSection
    from elftools.elf.elffile import ELFFile

    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path)
        blobs = {n: z.read(n) for n in z.namelist()}
    so = tmp_path / "binaries" / "linux64" / "WheelsetRailNative.so"
    with open(so, "rb") as f:
        elf = ELFFile(f)
        needed = [t.needed for s in elf.iter_sections() if isinstance(s, DynamicSection)
                  for t in s.iter_tags() if t.entry.d_tag == "DT_NEEDED"]
        dynsym = elf.get_section_by_name(".dynsym")
        exported = [s.name for s in dynsym.iter_symbols()
                    if s["st_shndx"] != "SHN_UNDEF" and s.name and s["st_info"]["bind"] == "STB_GLOBAL"]
    assert set(needed) <= {"libc.so.6", "libm.so.6"}, needed
    assert exported and all(n.startswith("fmi2") for n in exported), exported
    for marker in (str(ROOT), sys.prefix, os.path.expanduser("~"), "/tmp/"):
        assert not any(marker.encode() in b for b in blobs.values()), marker
    assert sum(len(b) for b in blobs.values()) < 20e6  # unpacked size


# -- errors ---------------------------------------------------------------------------------------

BAD = [
    ("s0", 1.5, "s0 = 1.5: must be |s0| < 1"),
    ("s0", float("nan"), "s0 = nan: must be a finite number"),
    ("v", 0.0, "v = 0 m/s: must be >= 0.277778 m/s"),
    ("v", float("inf"), "v = inf: must be a finite number"),
    ("A", -0.2, "A = -0.2: must be >= 0"),
    ("A", 100.0, "A = 100: Re(E* / E) = 1 - Gamma_c(w) = -0.24"),
    ("torque_excitation", float("nan"), "torque_excitation = nan: must be a finite number"),
    ("rho_ad", 0.0, "rho_ad = 0: must be > 0"),
    ("contact_model", "cubic", "contact_model = 'cubic': must be one of"),
    ("adhesion_scale", 0.0, "adhesion_scale = 0: must be in (0, 1.5]"),
    ("adhesion_scale", 1.6, "adhesion_scale = 1.6: must be in (0, 1.5]"),
    ("adhesion_scale", float("nan"), "adhesion_scale = nan: must be a finite number"),
]


@pytest.mark.parametrize("name,value,message", BAD, ids=[f"{b[0]}={b[1]}" for b in BAD])
def test_bad_values_give_fmi2error_with_message(fmu, name, value, message):
    msgs = []

    def logger(env, inst, status, cat, msg):
        msgs.append((status, msg.decode()))

    with pytest.raises(FMICallException) as e:
        fmpy.simulate_fmu(str(fmu), stop_time=0.01, step_size=1e-3, start_values={name: value},
                          logger=logger)
    assert e.value.status == 3 and "fmi2Set" in str(e.value), str(e.value)
    assert any(st == 3 and m.startswith("refused: ") and message in m for st, m in msgs), msgs


def test_constants_cannot_be_set(fmu, tmp_path, capsys):
    f = Native(fmu, tmp_path)
    for name in ("N0", "modes", "preset"):
        with pytest.raises(FMICallException) as e:
            vr = [f.vr[name]]
            {"N0": lambda: f.f.setReal(vr, [2e5]), "modes": lambda: f.f.setInteger(vr, [8]),
             "preset": lambda: f.f.setString(vr, ["paper"])}[name]()
        assert e.value.status == 3
    assert "N0 is a constant of this FMU, fixed when it was built" in capsys.readouterr().out
    f.close()


def test_refused_input_stops_steps_until_corrected(fmu, tmp_path):
    f = Native(fmu, tmp_path)
    f.step(1e-3, 3)
    before = f.get("slip_left", "wheel_twist")
    with pytest.raises(FMICallException):
        f.set("v", -1.0)
    with pytest.raises(FMICallException):
        f.step()
    np.testing.assert_array_equal(f.get("slip_left", "wheel_twist"), before)
    f.set("torque_excitation", 10.0)  # another variable's valid value leaves v refused
    with pytest.raises(FMICallException):
        f.step()
    f.set("v", 12.0)
    f.step()
    for h in (-1e-3, 0.0, float("nan")):
        with pytest.raises(FMICallException):
            f.f.doStep(currentCommunicationPoint=f.t, communicationStepSize=h)
    f.step()
    f.close()


@pytest.mark.parametrize("contact", ["linear", "nonlinear"])
def test_slip_runaway_is_an_error_and_the_state_stays(fmu, tmp_path, capsys, contact):
    f = Native(fmu, tmp_path, s0=0.014, contact_model=contact)
    f.set("torque_excitation", 1e4)
    with pytest.raises(FMICallException):
        f.step(1e-3, 3000)
    y = f.get("slip_left", "slip_right", "wheel_twist", "adhesion_force_left")
    assert np.all(np.isfinite(y)) and abs(y[0]) < 1 and abs(y[1]) < 1
    out = capsys.readouterr().out
    assert "slip run-away at t = " in out and "(the state is left at the start of the step)" in out
    if contact == "nonlinear":  # the Python runtime's message: which wheel and why
        assert "the wheel spins up (s >= 1): the adhesion model is valid only for |s| < 1" in out
    f.close()


# -- state, instances, reset ------------------------------------------------------------------------

def test_state_round_trip_is_exact_and_bad_states_are_refused(fmu, tmp_path):
    f = Native(fmu, tmp_path, s0=0.011)
    f.set("torque_excitation", 200.0)
    f.step(1e-3, 20)
    st = f.f.getFMUstate()
    blob = bytes(f.f.serializeFMUstate(st))
    f.step(1e-3, 30)
    y1 = f.get("wheel_twist", "slip_left", "max_pole_real")
    f.f.setFMUstate(st)
    f.step(1e-3, 30)
    np.testing.assert_array_equal(f.get("wheel_twist", "slip_left", "max_pole_real"), y1)
    st2 = f.f.deSerializeFMUstate(blob)
    f.f.setFMUstate(st2)
    f.step(1e-3, 30)
    np.testing.assert_array_equal(f.get("wheel_twist", "slip_left", "max_pole_real"), y1)
    now = f.get("wheel_twist", "slip_left")
    rng = np.random.default_rng(5)
    bad = [blob[:-8], blob + b"\0" * 8, b"\0" * len(blob)]
    for off in (8, 16, len(blob) - 8):  # a double in the inputs / the state vector made NaN
        b = bytearray(blob)
        b[off:off + 8] = np.array([np.nan]).tobytes()
        bad.append(bytes(b))
    for _ in range(30):  # random corruption of the header and the operating point
        b = bytearray(blob)
        i = int(rng.integers(0, 64))
        b[i] ^= 0xFF
        bad.append(bytes(b))
    refused = 0
    for b in bad:
        try:
            s = f.f.deSerializeFMUstate(b)
        except FMICallException:
            refused += 1
            continue
        f.f.setFMUstate(s)  # accepted only when every value passes the setters' checks
        f.f.freeFMUstate(s)
        f.f.setFMUstate(st2)
    assert refused >= 6
    f.f.setFMUstate(st2)
    f.step(1e-3, 30)
    np.testing.assert_array_equal(f.get("wheel_twist", "slip_left", "max_pole_real"), y1)
    del now
    f.f.freeFMUstate(st)
    f.f.freeFMUstate(st2)
    f.close()


def test_instances_are_independent_and_reset_restarts(fmu, tmp_path):
    a = Native(fmu, tmp_path, "a", s0=0.009)
    b = Native(fmu, tmp_path, "b", s0=0.013)
    a.set("torque_excitation", 100.0)
    b.set("torque_excitation", -50.0)
    for _ in range(25):
        a.step()
        b.step()
    ya, yb = a.get("wheel_twist")[0], b.get("wheel_twist")[0]
    b.close()
    solo = Native(fmu, tmp_path, "c", s0=0.009)
    solo.set("torque_excitation", 100.0)
    solo.step(1e-3, 25)
    assert solo.get("wheel_twist")[0] == ya and ya != yb
    solo.close()
    a.f.reset()
    a.f.setupExperiment(startTime=0.0)
    a.f.enterInitializationMode()
    a.f.setReal([a.vr["s0"]], [0.009])
    a.f.exitInitializationMode()
    a.t = 0.0
    assert a.get("wheel_twist")[0] == 0.0
    a.set("torque_excitation", 100.0)
    a.step(1e-3, 25)
    assert a.get("wheel_twist")[0] == ya
    a.close()


def test_outputs_in_initialization_mode(fmu):
    r = fmpy.simulate_fmu(str(fmu), stop_time=0.002, step_size=1e-3,
                          start_values={"s0": 0.007}, output=["slip_left", "adhesion_force_left",
                                                              "stable"])
    from wheelset_model.rail.adhesion import adhesion_coefficient
    from wheelset_model.rail.terms import PRESETS

    assert r["slip_left"][0] == 0.007
    mu = float(adhesion_coefficient(0.007, spec.defaults()["v"], PRESETS["full"].adhesion))
    assert r["adhesion_force_left"][0] == pytest.approx(1e5 * mu, rel=1e-13)
    assert bool(r["stable"][0])


# -- hosts -----------------------------------------------------------------------------------------

STARTS = {"s0": 0.009, "v": 12.5, "torque_excitation": 1000.0, "vertical_force_left": 2000.0}


@on_linux
def test_compiled_host_20_runs_in_a_minimal_environment(c_host, fmu, tmp_path):
    d = tmp_path / "fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    runs = c_host.run(d, "WheelsetRailNative", 300, 1e-3, runs=20, env={}, **STARTS)
    assert [r.returncode for r in runs] == [0] * 20, runs[0].stderr[-2000:]
    tables = [host_table(r.stdout) for r in runs]
    ref = fmpy.simulate_fmu(str(fmu), start_values=STARTS, stop_time=0.3, step_size=1e-3,
                            output=["wheel_twist", "slip_left"])
    for t in tables:
        assert all(np.all(np.isfinite(v)) for v in t.values())
        np.testing.assert_array_equal(t["wheel_twist"], tables[0]["wheel_twist"])
    np.testing.assert_allclose(tables[0]["slip_left"], ref["slip_left"], rtol=1e-12)


@on_linux
@pytest.mark.parametrize("fmi", [2, 3])
def test_runtime_under_address_and_undefined_behaviour_sanitizers(fmu, native_fmu3, tmp_path,
                                                                   fmi):
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("the sanitizers need gcc")
    with zipfile.ZipFile(fmu if fmi == 2 else native_fmu3) as z:
        z.extractall(tmp_path / "fmu")
    src = tmp_path / "fmu" / "sources"
    san = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g", "-O1"]
    so = (tmp_path / "fmu" / "binaries" / export.PLATFORMS[fmi][0] / "WheelsetRailNative.so")
    sources = export.CORE_SOURCES + export.API_SOURCES[fmi]
    files = [str(src / f) for f in sources + (export.DATA_SOURCE,)]
    subprocess.run([cc, "-std=c99", "-fPIC", "-shared", *san, f"-I{src}", *files, "-o", str(so),
                    "-lm"], check=True)
    host = tmp_path / "timed_host"
    subprocess.run([cc, *san, "-o", str(host), str(ROOT / "benchmarks" / "c_importer" / "timed_host.c"),
                    "-ldl", "-lm"], check=True)
    env = {"PATH": "/usr/bin:/bin", "ASAN_OPTIONS": "detect_leaks=1",
           "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1"}
    runs = [("ramp", "400"), ("sweep", "400"), ("constant", "400"),
            ("speed", "200", "contact_model=nonlinear"), ("ramp", "60", "A=0.02"),
            ("speed", "60", "A=0.05", "contact_model=nonlinear")]
    for scenario, steps, *starts in runs:
        r = subprocess.run([str(host), str(tmp_path / "fmu"), "WheelsetRailNative", scenario, steps,
                            "1e-3", *starts], env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode in (0, 3) and "runtime error" not in r.stderr, r.stderr[-3000:]
        assert "ERROR: AddressSanitizer" not in r.stderr and "LeakSanitizer" not in r.stderr
        assert "failed_at=-1" in r.stdout or scenario == "sweep", r.stdout + r.stderr[-2000:]


def _other_python():
    """An interpreter of another minor version than this one (pyenv's, or on PATH)."""
    here = f"{sys.version_info.major}.{sys.version_info.minor}"
    root = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    for v in ("3.12", "3.13", "3.10"):
        if v == here:
            continue
        hits = sorted(root.glob(f"{v}.*/bin/python{v}")) if root.exists() else []
        for exe in [str(h) for h in hits[::-1]] + [shutil.which(f"python{v}")]:
            if exe and subprocess.run([exe, "-c", "import venv"], capture_output=True).returncode == 0:
                return exe
    return None


def test_simulate_fmu_under_another_python(fmu, tmp_path):
    exe = _other_python()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("no Python of another version than this one on the CI machine")
        pytest.skip("no Python of another version on this machine")
    venv = tmp_path / "venv"
    subprocess.run([exe, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "fmpy"], capture_output=True,
                       text=True, timeout=900)
    if r.returncode != 0:
        pytest.skip(f"fmpy could not be installed: {r.stderr[-500:]}")
    code = ("import sys, fmpy; r = fmpy.simulate_fmu(sys.argv[1], stop_time=0.1, step_size=1e-3,"
            " start_values={'torque_excitation': 100.0}, output=['wheel_twist']);"
            " print(sys.version_info[:2], repr(float(r['wheel_twist'][-1])))")
    out = subprocess.run([str(py), "-c", code, str(fmu)], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    here = fmpy.simulate_fmu(str(fmu), stop_time=0.1, step_size=1e-3,
                             start_values={"torque_excitation": 100.0}, output=["wheel_twist"])
    assert float(out.stdout.split()[-1]) == float(here["wheel_twist"][-1])
    assert not out.stdout.startswith(str(tuple(sys.version_info[:2])))


# -- the poles as a black box, the state from Python ------------------------------------------------

def test_fmu_poles_on_the_native_fmu_give_the_direct_poles(fmu):
    from wheelset_model.analysis.identification import compare_fmu_poles
    from wheelset_model.errors import WheelsetError

    # the one-step map is the order-5 rational step: with substeps of 1/3 ms (two of 0.25 ms in
    # the identification's 0.5 ms step) it is 2.8e-6 off, hence 0.2 ms (2.3e-7)
    cmp = compare_fmu_poles(fmu, {"s0": 0.009, "v": 40 / 3.6, "preset": "full"})
    assert len(cmp.direct) >= 6 and cmp.max_relative_error <= 1e-6, cmp.table()
    # beyond the adhesion peak, where the direct free-rotation pole is 1.4e-6 1/s, not 0
    cmp = compare_fmu_poles(fmu, {"s0": 0.014, "v": 40 / 3.6, "preset": "full"})
    assert len(cmp.direct) >= 6 and cmp.max_relative_error <= 1e-6, cmp.table()
    with pytest.raises(WheelsetError, match="built with preset = 'full'"):
        compare_fmu_poles(fmu, {"s0": 0.009, "v": 40 / 3.6, "preset": "paper"})


def test_serialised_state_layout_is_read_and_written_from_python(fmu, tmp_path):
    from wheelset_model.fmu.native.state import decode_state, encode_state

    f = Native(fmu, tmp_path, s0=0.0105)
    f.set("torque_excitation", 300.0)
    f.step(1e-3, 7)
    st = f.f.getFMUstate()
    blob = bytes(f.f.serializeFMUstate(st))
    d = decode_state(blob)
    assert d["s0"] == 0.0105 and d["torque_excitation"] == 300.0
    assert d["time"] == pytest.approx(7e-3, abs=1e-15) and d["x"].size == 80  # 68 + 12 track
    assert d["cache_h"] == 1e-3 and 0 < d["cache_cols"] <= 80 + 3  # the held-input map's progress
    assert encode_state(d) == blob
    d["x"][0] += 1e-6  # a state changed from Python is taken by the FMU
    st2 = f.f.deSerializeFMUstate(encode_state(d))
    f.f.setFMUstate(st2)
    f.f.freeFMUstate(st2)
    back = decode_state(bytes(f.f.serializeFMUstate(f.f.getFMUstate())))
    assert back["x"][0] == d["x"][0]
    f.f.freeFMUstate(st)
    f.close()
