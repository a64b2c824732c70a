import os

import pytest

from wheelset_model._threads import blas_threads


@pytest.fixture(autouse=True, scope="session")
def _single_threaded_blas():
    with blas_threads(1):
        yield

from wheelset_model import Material, Segment, Wheelset


def uniform_beam(length=10.0, D=0.05, d=0.0, n=20, bearings=(), discs=(), material=None):
    """A uniform shaft split into ``n`` elements."""
    mat = material or Material()
    return Wheelset(mat, (Segment(length, D, d, n),), tuple(discs), tuple(bearings), name="beam")


@pytest.fixture
def beam():
    return uniform_beam


@pytest.fixture(scope="session")
def default_matrices():
    from wheelset_model import assemble
    from wheelset_model.axle.modelfile import default_model

    return assemble(default_model())


@pytest.fixture(scope="session")
def default_modes(default_matrices):
    from wheelset_model import solve_modes

    return solve_modes(default_matrices, count=12)


@pytest.fixture(scope="session")
def wheelset_fmu(tmp_path_factory):
    """WheelsetRail.fmu built once for the session (into a temporary folder)."""
    pytest.importorskip("pythonfmu")
    from pathlib import Path

    from wheelset_model.fmu import build_fmu

    slave = Path(__file__).resolve().parents[1] / "fmu_src" / "wheelset_rail.py"
    return build_fmu(slave, tmp_path_factory.mktemp("fmu"))


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """WheelsetRailNative.fmu of both presets, built once for the session: {preset: path}."""
    import shutil

    if shutil.which(os.environ.get("CC", "cc")) is None:
        pytest.skip("no C compiler on this system")
    from wheelset_model.fmu.native import build_native_fmu

    return {p: build_native_fmu(tmp_path_factory.mktemp(f"native_{p}"), preset=p)
            for p in ("full", "paper")}


@pytest.fixture(scope="session")
def native_fmu3(tmp_path_factory):
    """WheelsetRailNative-fmi3.fmu (FMI 3.0, preset full), built once for the session."""
    import shutil

    if shutil.which(os.environ.get("CC", "cc")) is None:
        pytest.skip("no C compiler on this system")
    from wheelset_model.fmu.native import build_native_fmu

    return build_native_fmu(tmp_path_factory.mktemp("native_fmi3"), fmi=3)


class FmuInstance:
    """An FMU of either runtime under fmpy's low-level API, initialised with ``start`` values,
    variables by name; :meth:`step` keeps the communication time."""

    def __init__(self, path, tmp, name="a", **start):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.dir = extract(str(path), str(tmp / name))
        md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.f = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.f.instantiate()
        self.f.setupExperiment(startTime=0.0)
        self.f.enterInitializationMode()
        for k, v in start.items():
            self.set(k, v)
        self.f.exitInitializationMode()
        self.t = 0.0

    def set(self, name, value):
        from wheelset_model.analysis.cosim import set_variable

        set_variable(self.f, self.types[name], self.vr[name], value)

    def get(self, *names):
        import numpy as np

        return np.array(self.f.getReal([self.vr[n] for n in names]))

    def stable(self) -> bool:
        return bool(self.f.getBoolean([self.vr["stable"]])[0])

    def step(self, h=1e-3, n=1):
        for _ in range(n):
            self.f.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            self.t += h

    def close(self):
        self.f.terminate()
        self.f.freeInstance()


# -- a compiled FMI host ----------------------------------------------------------------------

class CHost:
    """``tests/c_host/host.c``, compiled: a Python-less importer that dlopens the FMU binary
    RTLD_NOW | RTLD_LOCAL. :meth:`run` starts it in a minimal environment
    (``PATH=/usr/bin:/bin``, ``HOME``; nothing else) unless ``env`` is given."""

    def __init__(self, exe, home):
        self.exe, self.home = exe, home

    def clean_env(self, path_first=None) -> dict:
        path = "/usr/bin:/bin" if path_first is None else f"{path_first}:/usr/bin:/bin"
        return {"PATH": path, "HOME": str(self.home)}

    def run(self, fmu_dir, model, steps, h, runs=1, env=None, **starts):
        import subprocess
        from concurrent.futures import ThreadPoolExecutor

        argv = [str(self.exe), str(fmu_dir), model, str(steps), repr(h)]
        argv += [f"{k}={v!r}" for k, v in starts.items()]

        def once(_):
            return subprocess.run(argv, env=self.clean_env() if env is None else env,
                                  capture_output=True, text=True, timeout=300)

        with ThreadPoolExecutor(max_workers=2) as pool:
            return list(pool.map(once, range(runs)))


def host_table(stdout: str) -> dict:
    """The host's CSV output as ``{column: numpy array}``."""
    import numpy as np

    lines = stdout.strip().splitlines()
    names = lines[0].split(",")
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


@pytest.fixture(scope="session")
def c_host(tmp_path_factory):
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this system")
    if not sys.platform.startswith("linux"):
        pytest.skip("the C host runs the linux64 binary")
    tmp = tmp_path_factory.mktemp("c_host")
    exe = tmp / "host"
    src = Path(__file__).resolve().parent / "c_host" / "host.c"
    subprocess.run([cc, "-O1", "-o", str(exe), str(src), "-ldl"], check=True)
    (tmp / "home").mkdir()
    return CHost(exe, tmp / "home")


_LIVE_CALLBACKS = []


@pytest.fixture(autouse=True)
def _fmpy_logger_proxy_stays_valid():
    """fmpy formats FMI log messages through one native proxy per process, which calls the
    logger of the *last* callbacks registered with it (``fmpy.logging.addLoggerProxy``).  A
    logger given to ``simulate_fmu`` is freed when that call returns, and the next FMU that
    logs -- ours logs every error, whatever loggingOn says -- would call freed memory.  After
    each test the proxy is pointed back at a logger that lives as long as the process."""
    yield
    try:
        from ctypes import byref

        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, printLogMessage
        from fmpy.logging import addLoggerProxy
    except ImportError:
        return
    if not _LIVE_CALLBACKS:
        _LIVE_CALLBACKS.append(fmi2CallbackLoggerTYPE(printLogMessage))
    cb = fmi2CallbackFunctions()  # a fresh struct: the proxy replaces its logger field
    cb.logger = _LIVE_CALLBACKS[0]
    _LIVE_CALLBACKS.append(cb)
    addLoggerProxy(byref(cb))
