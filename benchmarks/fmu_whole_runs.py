"""The Python FMU over whole runs as a user's fmpy script pays them: 200 untimed steps, then
1500 timed steps of 1 ms while the ramps go on (nothing restarted, boxes or set-up the inputs
trigger during the timed steps included), every output read, side by side with an empty
pythonfmu FMU of the same interface: at every step the empty FMU's calls, then ours, each timed,
so that both see the same load.  Then the worst single step of a 10 s run accelerating at 1 m/s²
with s0 ramping, and fast against exact on the same runs.  Part of ``python benchmarks/run.py``
(``--only fmu_whole_runs``)."""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
V40 = 40.0 / 3.6
#: timed steps after the untimed ones [1 ms]
WARM, TIMED = 200, 1500


def _linear(k):
    """s0 0.005 -> 0.007 and v +1 km/h over the 1.7 s run, a 500 N·m torque sinusoid."""
    t = k * 1e-3
    return 0.005 + 0.002 * t / 1.7, V40 + (1 / 3.6) * t / 1.7, 500 * math.sin(2 * math.pi * 15 * t)


def _nonlinear(k):
    """s0 = 0.009 held, v +1 km/h over the run, the torque sinusoid."""
    t = k * 1e-3
    return 0.009, V40 + (1 / 3.6) * t / 1.7, 500 * math.sin(2 * math.pi * 15 * t)


def _constant(k):
    return 0.009, V40, 10.0


def _accelerating(k):
    """1 m/s² from 40 km/h with s0 ramping 0.005 -> 0.007 over 10 s, the torque sinusoid."""
    t = k * 1e-3
    return 0.005 + 0.0002 * t, V40 + t, 500 * math.sin(2 * math.pi * 15 * t)


#: name -> (start values, inputs at step k)
RUNS = {"linear contact, s0 and v changing": ({"preset": "full"}, _linear),
        "nonlinear contact, v and torque changing": ({"preset": "full",
                                                      "contact_model": "nonlinear"}, _nonlinear),
        "constant inputs": ({"preset": "full"}, _constant)}


def _instance(fmu, where, start, inputs):
    """An initialised instance whose start values are the run's first inputs (as the native
    FMU's benchmark: set-up is initialisation, a jump of the inputs would be a step's)."""
    from run import _Instance

    inst = _Instance(fmu, where, start, reals=dict(zip(("s0", "v", "torque_excitation"),
                                                        inputs(0))))
    return inst


def _step(inst, inputs, k, h=1e-3):
    f = inst.f
    s0, v, tq = inputs(k)
    t0 = time.perf_counter()
    f.setReal(inst.vin, [s0, v, 0.0, tq])
    f.doStep(currentCommunicationPoint=inst.t, communicationStepSize=h)
    y = f.getReal(inst.vout)
    stable = f.getBoolean(inst.vstable)[0]
    inst.t += h
    return time.perf_counter() - t0, y, stable


def whole_run(ours, empty, inputs):
    """(our mean step, the empty FMU's mean step) over the timed steps [s], side by side."""
    a, b = [], []
    for k in range(WARM + TIMED):
        te, _, _ = _step(empty, inputs, k)
        to, _, _ = _step(ours, inputs, k)
        if k >= WARM:
            a.append(to)
            b.append(te)
    return statistics.fmean(a), statistics.fmean(b)


def record(inst, inputs, n):
    """Outputs (10 Real), stable and the time of every step of an n-step run."""
    y, st, dt = np.empty((n, len(inst.vout))), np.empty(n, bool), np.empty(n)
    for k in range(n):
        dt[k], y[k], st[k] = _step(inst, inputs, k)
    return y, st, dt


def agreement(fast, exact):
    """Largest |fast - exact| over each Real output's peak (the displacements sharing one scale),
    max_pole_real's largest difference [1/s], the steps where stable differs."""
    (yf, sf, _), (ye, se, _) = fast, exact
    peak = np.abs(ye[:, :-1]).max(axis=0)
    peak[5:9] = peak[5:9].max()
    rel = np.abs(yf[:, :-1] - ye[:, :-1]).max(axis=0) / np.maximum(peak, 1e-300)
    return float(rel.max()), float(np.abs(yf[:, -1] - ye[:, -1]).max()), int((sf != se).sum())


def fmu_whole_runs(quick: bool) -> None:
    from wheelset_model.fmu import build_fmu, slave_source

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        wfmu = build_fmu(slave_source(), tmp / "w")
        efmu = build_fmu(HERE / "empty_slave.py", tmp / "e")
        print(f"whole runs: {WARM} untimed steps, then {TIMED} timed steps of 1 ms with the ramps "
              "going on, every output read; mean step, ours beside the empty FMU step by step")
        for i, (name, (start, inputs)) in enumerate(RUNS.items()):
            ours = _instance(wfmu, tmp / f"o{i}", start, inputs)
            empty = _instance(efmu, tmp / f"e{i}", {}, inputs)
            a, b = whole_run(ours, empty, inputs)
            print(f"  {name:<42} ours {a * 1e6:8.1f} µs   empty {b * 1e6:6.1f} µs   ratio "
                  f"{a / b:5.2f}")
            ours.close()
            empty.close()
        n = 3000 if quick else 10000
        runs = {}
        for method in ("fast", "exact"):
            inst = _instance(wfmu, tmp / f"acc{method}", {"preset": "full",
                                                          "discretisation": method}, _accelerating)
            runs[method] = record(inst, _accelerating, n if method == "fast" else 1000)
            inst.close()
        dt = runs["fast"][2]
        print(f"accelerating at 1 m/s² with s0 ramping, {n} steps of 1 ms, fast: median "
              f"{np.median(dt) * 1e6:.1f} µs, mean {dt.mean() * 1e6:.1f} µs, worst "
              f"{dt.max() * 1e6:.0f} µs (step {int(dt.argmax())}), worst/median "
              f"{dt.max() / np.median(dt):.1f}")
        fast = tuple(r[:1000] for r in runs["fast"])
        rel, pole, differ = agreement(fast, runs["exact"])
        print(f"fast vs exact on its first 1000 steps: {rel:.1e} of each output's peak, "
              f"max_pole_real {pole:.1e} 1/s, stable differs at {differ} steps")
