"""The native FMU's win64 binary, tested here: cross-compiled with mingw-w64, its import table
read with pefile, and run under wine by a win64 importer (LoadLibrary/GetProcAddress,
``benchmarks/c_importer/timed_host.c`` cross-compiled in the test) against the linux64 binary.

mingw-w64 and wine come from Debian's packages (installed with apt-get when missing and the
test runs as root).  Under ``CI`` the test must run, not skip.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from wheelset_model.fmu.native import export

ROOT = Path(__file__).resolve().parents[1]
HOST = ROOT / "benchmarks" / "c_importer" / "timed_host.c"
PACKAGES = ("gcc-mingw-w64-x86-64", "wine64")


def _unavailable(reason):
    if os.environ.get("CI"):
        pytest.fail(f"the win64 test must run under CI: {reason}")
    pytest.skip(reason)


def _wine():
    return shutil.which("wine") or shutil.which("wine64")


@pytest.fixture(scope="module")
def windows(tmp_path_factory):
    if not sys.platform.startswith("linux"):
        _unavailable("cross-compiles and runs wine on Linux")
    if (shutil.which(export.MINGW_CC) is None or _wine() is None) and os.geteuid() == 0 \
            and shutil.which("apt-get"):
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, env=env)
        subprocess.run(["apt-get", "install", "-y", "-qq", *PACKAGES], capture_output=True, env=env)
    if shutil.which(export.MINGW_CC) is None or _wine() is None:
        _unavailable(f"needs {export.MINGW_CC} and wine ({' '.join(PACKAGES)})")
    tmp = tmp_path_factory.mktemp("win64")
    fmu = export.build_native_fmu(tmp / "fmu")
    d = tmp / "x"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    exe = tmp / "timed_host.exe"
    subprocess.run([export.MINGW_CC, "-O2", "-o", str(exe), str(HOST)], check=True)
    linux = tmp / "timed_host"
    subprocess.run([shutil.which("cc") or "gcc", "-O2", "-o", str(linux), str(HOST), "-ldl", "-lm"],
                   check=True)
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp), "WINEPREFIX": str(tmp / "wine"),
           "WINEDEBUG": "-all"}
    return {"fmu": fmu, "dir": d, "exe": exe, "linux": linux, "env": env, "tmp": tmp}


def _run(windows, *args, win=True):
    argv = ([_wine(), str(windows["exe"])] if win else [str(windows["linux"])])
    return subprocess.run(argv + [str(windows["dir"]), "WheelsetRailNative", *args],
                          capture_output=True, text=True, timeout=600, env=windows["env"])


def test_dll_imports_only_windows_dlls(windows):
    import fmpy

    dll = windows["dir"] / "binaries" / "win64" / "WheelsetRailNative.dll"
    assert set(export.dll_imports(dll)) <= export.WINDOWS_DLLS
    assert {"linux64", "win64"} <= set(fmpy.supported_platforms(str(windows["fmu"])))


RUNS = {"ramp": ("ramp", ()), "sweep": ("sweep", ()),
        "nonlinear": ("speed", ("contact_model=nonlinear",)),
        "viscous": ("ramp", ("A=0.02",))}


@pytest.mark.parametrize("name", list(RUNS))
def test_win64_under_wine_equals_linux64_at_every_step(windows, name):
    """Inputs changing at every step: s0 and v ramping, s0 across the peak, the full adhesion
    law with v ramping, and a viscoelastic shaft (realised at every step)."""
    scenario, starts = RUNS[name]
    out = {}
    for win in (True, False):
        csv = windows["tmp"] / f"{name}-{'win' if win else 'linux'}.csv"
        r = _run(windows, scenario, "300", "0.001", "--csv", str(csv), *starts, win=win)
        assert r.returncode == 0, r.stdout + r.stderr[-2000:]
        out[win] = np.loadtxt(csv, delimiter=",")
    a, b = out[True], out[False]
    assert a.shape == b.shape == (300, 12)
    peak = np.maximum(np.abs(b[:, 1:11]).max(axis=0), 1e-300)
    assert (np.abs(a[:, 1:11] - b[:, 1:11]).max(axis=0) / peak).max() <= 1e-9
    np.testing.assert_array_equal(a[:, 11], b[:, 11])  # stable
    if scenario == "sweep":
        assert set(b[:, 11]) == {0.0, 1.0}


def test_win64_bad_input_is_fmi2error_with_the_message(windows):
    r = _run(windows, "constant", "10", "0.001", "s0=1.5")
    assert r.returncode == 3
    assert "refused: s0 = 1.5: must be |s0| < 1" in r.stderr
