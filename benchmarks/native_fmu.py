"""The native FMU beside the Python FMU in one compiled importer, whole runs timed from the first
step (``c_importer/timed_host.c``: inputs set at every step, every output read; no warm-up, no
ramp restarted).  Part of ``python benchmarks/run.py`` (``--only native_fmu``)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: scenario -> what it runs (timed_host.c); steps of 1 ms
SCENARIOS = {"ramp": ("ramp", (), "linear contact, s0 and v ramping (1 m/s²), torque and "
                     "vertical force"),
             "nonlinear": ("speed", ("contact_model=nonlinear",),
                           "nonlinear contact, v ramping (1 m/s²), torque sinusoid"),
             "constant": ("constant", (), "linear contact, every input held")}


#: Alternating rounds of each run: the machine is shared, and a burst of other work in one run
#: lifts its mean (every step counts) without being the FMU's cost; the lowest of three is.
ROUNDS = 3


def _build(tmp: Path) -> dict:
    from wheelset_model.fmu import build_fmu, slave_source
    from wheelset_model.fmu.native import build_native_fmu

    out = {"native": (build_native_fmu(tmp / "native"), "WheelsetRailNative"),
           "python": (build_fmu(slave_source(), tmp / "python"), "WheelsetRail")}
    dirs = {}
    for k, (fmu, ident) in out.items():
        d = tmp / f"{k}_x"
        with zipfile.ZipFile(fmu) as z:
            z.extractall(d)
        dirs[k] = (d, ident)
    return dirs


def _run(host, d, ident, scenario, steps, h=1e-3, starts=()) -> dict:
    r = subprocess.run([str(host), str(d), ident, scenario, str(steps), repr(h), *starts],
                       capture_output=True, text=True, timeout=3600,
                       env={"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/")})
    if r.returncode != 0:
        raise RuntimeError(f"{ident} {scenario}: {r.stderr[-2000:]}")
    return {k: float(v) for k, v in re.findall(r"(\w+)=([-0-9.e+]+)", r.stdout)}


def native_fmu(quick: bool) -> None:
    cc = shutil.which(os.environ.get("CC", "cc"))
    if cc is None:
        print("native_fmu: no C compiler, skipped")
        return
    steps = 3000 if quick else 10000
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        host = tmp / "timed_host"
        subprocess.run([cc, "-O2", "-o", str(host), str(HERE / "c_importer" / "timed_host.c"),
                        "-ldl", "-lm"], check=True)
        dirs = _build(tmp)
        print(f"whole runs of {steps} steps of 1 ms in one compiled importer, every step timed "
              f"from the first [us]; native and Python alternating, {ROUNDS} rounds: of each, the "
              "run of the lowest mean (the others' figures: the same run), its median the "
              "lowest median")
        for name, (scenario, starts, what) in SCENARIOS.items():
            res = {"native": [], "python": []}
            for _ in range(ROUNDS):
                for k in ("native", "python"):
                    res[k].append(_run(host, *dirs[k], scenario, steps, starts=starts))
            best = {k: dict(min(v, key=lambda r: r["mean"]),
                            median=min(r["median"] for r in v)) for k, v in res.items()}
            n, p = best["native"], best["python"]
            print(f"  {name} ({what}):")
            for k, r in best.items():
                print(f"    {k:<7} median {r['median'] * 1e6:9.2f}  mean {r['mean'] * 1e6:10.2f}  "
                      f"p99 {r['p99'] * 1e6:10.2f}  max {r['max'] * 1e6:10.1f}  "
                      f"first {r['first'] * 1e6:10.1f}")
            print(f"    native/python: median {n['median'] / p['median']:.3f}, mean "
                  f"{n['mean'] / p['mean']:.4f}; native worst/median {n['max'] / n['median']:.1f}")
