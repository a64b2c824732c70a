"""The FMU in a compiled importer, as system-simulation tools load it.

``host.c`` dlopens the FMU binary RTLD_NOW | RTLD_LOCAL into a process without Python, in an
environment of ``PATH=/usr/bin:/bin`` and ``HOME`` only: no LD_PRELOAD, PYTHONPATH or PYTHONHOME.
A ``python3`` that does not work is put first on PATH, so the FMU cannot lean on whatever
interpreter PATH offers. Results must equal ``fmpy.simulate_fmu``'s.
"""

from __future__ import annotations

import shutil
import sys
import zipfile

import numpy as np
import pytest

from conftest import host_table

fmpy = pytest.importorskip("fmpy")

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the compiled host runs the linux64 binary")

RUNS = 20
STEPS, H = 300, 1e-3
STARTS = {"s0": 0.009, "v": 12.5, "torque_excitation": 1000.0, "vertical_force_left": 2000.0}


@pytest.fixture(scope="module")
def unzipped(wheelset_fmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("unzipped")
    with zipfile.ZipFile(wheelset_fmu) as z:
        z.extractall(d)
    return d


@pytest.fixture(scope="module")
def foreign_python(tmp_path_factory):
    """A folder whose ``python3`` is another 'installation' -- one that cannot run at all."""
    d = tmp_path_factory.mktemp("foreign")
    p = d / "python3"
    p.write_text("#!/bin/sh\necho 'not the Python that built the FMU' >&2\nexit 97\n")
    p.chmod(0o755)
    return d


def _copy(unzipped, tmp_path):
    d = tmp_path / "fmu"
    shutil.copytree(unzipped, d)
    return d


#: fmpy.simulate_fmu in a process of its own, as a user's script runs it (the reference below)
FMPY_SCRIPT = """
import sys, numpy as np, fmpy
fmu, out, starts, steps, h = sys.argv[1], sys.argv[2], eval(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
r = fmpy.simulate_fmu(fmu, start_values=starts, stop_time=steps * h, step_size=h, output_interval=h)
np.save(out, r)
"""


def _fmpy_in_its_own_process(fmu, tmp_path):
    import subprocess

    out = tmp_path / "fmpy.npy"
    proc = subprocess.run([sys.executable, "-c", FMPY_SCRIPT, str(fmu), str(out), repr(STARTS),
                           str(STEPS), repr(H)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return np.load(out)


def test_20_runs_in_a_minimal_environment_equal_fmpy(c_host, unzipped, wheelset_fmu,
                                                      foreign_python, tmp_path):
    """The reference is fmpy in a process of its own: in the test process, which has imported
    every test module and run the session's fixtures, the FMU's Python code shares that
    interpreter, and the two once differed by 1.1e-9 and 1.9e-9 of the twist's peak (first test
    of a full run; 3.6e-14 whenever run alone or in a process of its own).  Likely cause, found
    later: the fitted track realisation (``rail.track_fit``, least squares ending on its ftol in
    a flat valley) differs between processes on the same input in about one of three, and with
    it the reduced model; the host and the reference each build their own."""
    env = c_host.clean_env(path_first=foreign_python)
    runs = c_host.run(unzipped, "WheelsetRail", STEPS, H, runs=RUNS, env=env, **STARTS)
    assert [r.returncode for r in runs] == [0] * RUNS, runs[0].stderr[-3000:]
    tables = [host_table(r.stdout) for r in runs]
    ref = _fmpy_in_its_own_process(wheelset_fmu, tmp_path)
    host = tables[0]
    assert len(host["time"]) == len(ref) == STEPS + 1
    np.testing.assert_allclose(host["time"], ref["time"], rtol=0, atol=1e-12)
    for name in host:
        if name == "time":
            continue
        peak = np.abs(ref[name]).max()
        assert peak > 0 or name == "max_pole_real", name
        err = np.abs(host[name] - ref[name]).max()
        assert err <= 1e-9 * max(peak, 1e-300), (name, err, peak)
        for t in tables[1:]:  # every run gives the same numbers
            assert np.array_equal(t[name], host[name]), name


def _gone_libpython(text):
    return "\n".join("libpython=/nonexistent/libpython.so" if ln.startswith("libpython=") else ln
                     for ln in text.splitlines()) + "\n"


def _gone_stdlib(text):
    kept = [ln for ln in text.splitlines() if not ln.startswith("path=")]
    return "\n".join(kept + ["path=/nonexistent/lib/python3"]) + "\n"


BROKEN = {  # edit of the environment file -> what fmi2Instantiate must say
    "gone libpython": (_gone_libpython, ["the Python that built this FMU is gone "
                                         "(/nonexistent/libpython.so not found)",
                                         "wheelset build-fmu"]),
    "missing package": (lambda t: t + "module=no_such_package_for_wheelset\n",
                        ["cannot import 'no_such_package_for_wheelset'",
                         "No module named 'no_such_package_for_wheelset'", "wheelset build-fmu"]),
    "gone standard library": (_gone_stdlib, ["standard library", "is gone",
                                             "wheelset build-fmu"]),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_a_broken_environment_fails_instantiate_with_a_message(c_host, unzipped, tmp_path, case):
    edit, expected = BROKEN[case]
    d = _copy(unzipped, tmp_path)
    cfg = d / "binaries" / "linux64" / "WheelsetRail.python"
    cfg.write_text(edit(cfg.read_text()))
    (r,) = c_host.run(d, "WheelsetRail", 1, H)
    assert r.returncode == 3 and "fmi2Instantiate returned NULL" in r.stderr, r.stderr
    for text in expected:
        assert text in r.stderr, (text, r.stderr)


def test_python_hosts_check_the_environment_too(unzipped, tmp_path):
    """In a Python host the running interpreter is used: another version is refused, and so
    is a missing package, with the same messages (fmpy sees fmi2Instantiate fail)."""
    import subprocess

    for edit, expected in ((lambda t: t.replace("version=", "version=9."), "built for Python 9."),
                           (lambda t: t + "module=no_such_package_for_wheelset\n",
                            "cannot import 'no_such_package_for_wheelset'")):
        d = _copy(unzipped, tmp_path / expected[:8].replace(" ", "_"))
        cfg = d / "binaries" / "linux64" / "WheelsetRail.python"
        cfg.write_text(edit(cfg.read_text()))
        # a fresh process: the loader sets itself up once per process
        script = (f"import fmpy\nmsgs = []\n"
                  f"try:\n    fmpy.simulate_fmu({str(d)!r}, stop_time=0.01, "
                  f"logger=lambda *a: msgs.append(a[-1].decode()))\n"
                  f"except Exception as e:\n    print('FAILED', e)\nprint('|'.join(msgs))\n")
        r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           timeout=120, cwd=tmp_path)
        assert "FAILED" in r.stdout and expected in r.stdout, (r.stdout, r.stderr)


def test_libcosim_c_api_host_in_a_minimal_environment(c_host, wheelset_fmu, tmp_path,
                                                       foreign_python):
    """libcosim (C++) through its C API, in a program without Python, in the minimal
    environment: five processes exit 0 and give fmpy's values at the stop time."""
    import subprocess
    from pathlib import Path

    libcosimpy = pytest.importorskip("libcosimpy")
    lib = Path(libcosimpy.__file__).parent / "libcosimc"
    src = Path(__file__).resolve().parent / "cosim_host.c"
    exe = tmp_path / "cosim_host"
    subprocess.run(["cc", "-O1", "-o", str(exe), str(src), f"-L{lib}", "-l:libcosimc.so",
                    f"-Wl,-rpath,{lib}"], check=True)
    shutil.copy(wheelset_fmu, tmp_path / "WheelsetRail.fmu")
    start = {"s0": 0.009, "torque_excitation": 1000.0}
    (tmp_path / "OspSystemStructure.xml").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<OspSystemStructure xmlns="http://'
        'opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1"><BaseStepSize>0.001'
        '</BaseStepSize><Algorithm>fixedStep</Algorithm><Simulators><Simulator name="ws" '
        'source="WheelsetRail.fmu"><InitialValues>' + "".join(
            f'<InitialValue variable="{k}"><Real value="{v!r}"/></InitialValue>'
            for k, v in start.items()) + "</InitialValues></Simulator></Simulators>"
        "</OspSystemStructure>\n")
    md = fmpy.read_model_description(str(wheelset_fmu))
    names = ["wheel_twist", "slip_left", "adhesion_force_left", "wheel_vertical_left"]
    vrs = [str(v.valueReference) for n in names for v in md.modelVariables if v.name == n]
    ref = fmpy.simulate_fmu(str(wheelset_fmu), start_values=start, stop_time=0.2,
                            step_size=1e-3, output=names)
    env = c_host.clean_env(path_first=foreign_python)
    for _ in range(5):
        r = subprocess.run([str(exe), str(tmp_path), "0.2", "0", *vrs], env=env,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        got = [float(x) for x in r.stdout.split(",")]
        for name, value in zip(names, got):
            peak = np.abs(ref[name]).max()
            assert abs(value - ref[name][-1]) <= 1e-9 * peak, (name, value, ref[name][-1])


BLAS_PROBE = '''
import numpy as np
from pythonfmu import Fmi2Slave, Fmi2Causality, Real


class BlasProbe(Fmi2Slave):
    description = "reports the BLAS thread count the FMU runs with"
    UNITS = {"blas_threads": "1", "cores": "1"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.blas_threads = self.cores = 0.0
        self.register_variable(Real("blas_threads", causality=Fmi2Causality.output,
                                    description="largest num_threads of the BLAS pools"))
        self.register_variable(Real("cores", causality=Fmi2Causality.output,
                                    description="CPUs of the process"))

    def do_step(self, t, h):
        import os
        from threadpoolctl import threadpool_info
        np.linalg.eigvals(np.eye(3))
        self.blas_threads = float(max(p["num_threads"] for p in threadpool_info()
                                      if p["user_api"] == "blas"))
        self.cores = float(len(os.sched_getaffinity(0)))
        return True
'''


def test_blas_runs_on_one_thread_in_a_compiled_host(c_host, tmp_path):
    from wheelset_model.fmu import build_fmu

    src = tmp_path / "src" / "blas_probe.py"
    src.parent.mkdir()
    src.write_text(BLAS_PROBE)
    fmu = build_fmu(src, tmp_path / "out", project_files=())
    d = tmp_path / "x"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    (r,) = c_host.run(d, "BlasProbe", 1, H)
    assert r.returncode == 0, r.stderr[-2000:]
    table = host_table(r.stdout)
    assert table["blas_threads"][-1] == 1.0, table
    if table["cores"][-1] < 2:
        pytest.skip("one CPU: a BLAS pool of one thread proves nothing here")
