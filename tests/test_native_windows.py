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
    fmu3 = export.build_native_fmu(tmp / "fmu", fmi=3)
    d, d3 = tmp / "x", tmp / "x3"
    for f, to in ((fmu, d), (fmu3, d3)):
        with zipfile.ZipFile(f) as z:
            z.extractall(to)
    exe = tmp / "timed_host.exe"
    subprocess.run([export.MINGW_CC, "-O2", "-o", str(exe), str(HOST)], check=True)
    linux = tmp / "timed_host"
    subprocess.run([shutil.which("cc") or "gcc", "-O2", "-o", str(linux), str(HOST), "-ldl", "-lm"],
                   check=True)
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp), "WINEPREFIX": str(tmp / "wine"),
           "WINEDEBUG": "-all"}
    return {"fmu": fmu, "fmu3": fmu3, "dir": d, "dir3": d3, "exe": exe, "linux": linux, "env": env,
            "tmp": tmp}


def _run(windows, *args, win=True, fmi=2):
    argv = ([_wine(), str(windows["exe"])] if win else [str(windows["linux"])])
    d = windows["dir" if fmi == 2 else "dir3"]
    return subprocess.run(argv + [str(d), "WheelsetRailNative", *args],
                          capture_output=True, text=True, timeout=600, env=windows["env"])


def test_dll_imports_only_windows_dlls(windows):
    import fmpy

    dll = windows["dir"] / "binaries" / "win64" / "WheelsetRailNative.dll"
    assert set(export.dll_imports(dll)) <= export.WINDOWS_DLLS
    assert {"linux64", "win64"} <= set(fmpy.supported_platforms(str(windows["fmu"])))
    dll3 = windows["dir3"] / "binaries" / "x86_64-windows" / "WheelsetRailNative.dll"
    assert set(export.dll_imports(dll3)) <= export.WINDOWS_DLLS


RUNS = {"ramp": ("ramp", ()), "sweep": ("sweep", ()),
        "nonlinear": ("speed", ("contact_model=nonlinear",)),
        "viscous": ("ramp", ("A=0.02",))}


@pytest.mark.parametrize("name", list(RUNS))
def test_win64_under_wine_equals_linux64_at_every_step(windows, name):
    """Inputs changing at every step: s0 and v ramping, s0 across the peak, the full adhesion
    law with v ramping, and a viscoelastic shaft (realised at every step); the FMI 2.0 and the
    FMI 3.0 FMU on both platforms (one importer, timed_host.c, reads either)."""
    scenario, starts = RUNS[name]
    out = {}
    for fmi in (2, 3):
        for win in (True, False):
            csv = windows["tmp"] / f"{name}-{fmi}-{'win' if win else 'linux'}.csv"
            r = _run(windows, scenario, "300", "0.001", "--csv", str(csv), *starts, win=win,
                     fmi=fmi)
            assert r.returncode == 0, r.stdout + r.stderr[-2000:]
            out[fmi, win] = np.loadtxt(csv, delimiter=",")
    b = out[2, False]
    assert b.shape == (300, 12)
    peak = np.maximum(np.abs(b[:, 1:11]).max(axis=0), 1e-300)
    for (fmi, win), a in out.items():
        ref = out[2, win] if fmi == 3 else b  # FMI 3.0 against FMI 2.0 on the same platform
        tol = 1e-13 if fmi == 3 else 1e-9
        assert a.shape == b.shape
        assert (np.abs(a[:, 1:11] - ref[:, 1:11]).max(axis=0) / peak).max() <= tol, (fmi, win)
        np.testing.assert_array_equal(a[:, 11], b[:, 11])  # stable
    if name == "sweep":
        assert set(b[:, 11]) == {0.0, 1.0}


@pytest.mark.parametrize("fmi", [2, 3])
def test_win64_bad_input_is_fmi2error_with_the_message(windows, fmi):
    r = _run(windows, "constant", "10", "0.001", "s0=1.5", fmi=fmi)
    assert r.returncode == 3
    assert "refused: s0 = 1.5: must be |s0| < 1" in r.stderr
