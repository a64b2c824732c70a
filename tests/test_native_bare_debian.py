"""The native FMU on a machine that is not ours: a bare Debian (``debootstrap --variant=minbase``,
no Python), the FMU run there by a minimal compiled importer through ``chroot`` with an empty
environment.

The Debian tree is made once and kept in ``~/.cache/wheelset-tests/`` (it takes a few minutes
and about 200 MB); it needs root, ``debootstrap`` (installed with apt-get when missing) and the
Debian package archive this machine's apt uses.  Under ``CI`` the test must run, not skip.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import host_table

ROOT = Path(__file__).resolve().parents[1]
CACHE = Path.home() / ".cache" / "wheelset-tests" / "debian-bookworm-minbase"
RUNS = 20


def _unavailable(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"the bare-Debian test must run under CI: {reason}")
    pytest.skip(reason)


def _apt_mirror() -> str | None:
    """The Debian archive this machine's apt uses (deb822 or one-line sources)."""
    deb822 = Path("/etc/apt/sources.list.d/debian.sources")
    if deb822.exists():
        m = re.search(r"^URIs:\s*(\S+)", deb822.read_text(), re.M)
        if m:
            return m.group(1)
    classic = Path("/etc/apt/sources.list")
    if classic.exists():
        m = re.search(r"^deb\s+(?:\[[^\]]*\]\s+)?(\S+)\s+\S+\s+main", classic.read_text(), re.M)
        if m:
            return m.group(1)
    return None


@pytest.fixture(scope="module")
def bare_debian():
    if not sys.platform.startswith("linux") or os.geteuid() != 0:
        _unavailable("needs Linux and root (chroot, debootstrap)")
    if (CACHE / "etc" / "debian_version").exists():
        return CACHE
    if shutil.which("debootstrap") is None and shutil.which("apt-get"):
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True)
        subprocess.run(["apt-get", "install", "-y", "-qq", "debootstrap"], capture_output=True)
    if shutil.which("debootstrap") is None:
        _unavailable("debootstrap is not available")
    tmp = CACHE.with_name(CACHE.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.parent.mkdir(parents=True, exist_ok=True)
    mirror = _apt_mirror()
    cmd = ["debootstrap", "--variant=minbase", "bookworm", str(tmp)] + ([mirror] if mirror else [])
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    if r.returncode != 0:
        _unavailable(f"debootstrap failed: {r.stderr[-1500:]}")
    tmp.rename(CACHE)
    return CACHE


def test_runs_in_a_bare_debian_without_python(bare_debian, native_fmus, tmp_path):
    assert not any((bare_debian / p).exists() for p in ("usr/bin/python3", "usr/lib/python3"))
    cc = shutil.which(os.environ.get("CC", "cc"))
    work = bare_debian / "opt" / f"wheelset-{os.getpid()}"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    try:
        with zipfile.ZipFile(native_fmus["full"]) as z:
            z.extractall(work / "fmu")
        subprocess.run([cc, "-O1", "-o", str(work / "host"), str(ROOT / "tests" / "c_host" / "host.c"),
                        "-ldl"], check=True)
        inside = "/" + str(work.relative_to(bare_debian))
        chroot = shutil.which("chroot") or "/usr/sbin/chroot"
        argv = [chroot, str(bare_debian), f"{inside}/host", f"{inside}/fmu", "WheelsetRailNative",
                "300", "0.001", "torque_excitation=1000.0", "vertical_force_left=2000.0"]
        runs = [subprocess.run(argv, env={}, capture_output=True, text=True, timeout=120)
                for _ in range(RUNS)]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    assert [r.returncode for r in runs] == [0] * RUNS, runs[0].stderr[-2000:]
    tables = [host_table(r.stdout) for r in runs]
    for t in tables:
        assert len(t["time"]) == 301
        assert all(np.all(np.isfinite(v)) for v in t.values())
        np.testing.assert_array_equal(t["slip_left"], tables[0]["slip_left"])
    assert np.abs(tables[0]["wheel_twist"]).max() > 0  # it moved
