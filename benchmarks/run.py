"""Benchmarks: one command, ratios measured side by side in one run.

    python benchmarks/run.py [--quick] [--only NAME ...]

Each benchmark times the project's path and a reference on the same data in
the same process, alternating, and prints the median of each and their ratio.
Record the figures in docs/performance.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

BENCHMARKS = {}


def benchmark(fn):
    BENCHMARKS[fn.__name__] = fn
    return fn


def timeit(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def side_by_side(label, ours, ref, repeat, ref_label="reference"):
    """Alternate the two callables ``repeat`` times; print medians and the ratio."""
    a, b = [], []
    for _ in range(repeat):
        a.append(timeit(ours, 1))
        b.append(timeit(ref, 1))
    ma, mb = statistics.median(a), statistics.median(b)
    print(f"{label:<44} ours {ma * 1e3:9.3f} ms   {ref_label} {mb * 1e3:9.3f} ms   "
          f"ratio {ma / mb:6.2f}")
    return ma, mb


@benchmark
def modal_solve(quick):
    import scipy.linalg as sla

    from wheelset_model import assemble, solve_modes
    from wheelset_model.axle.modelfile import default_model

    model = default_model()
    S = assemble(model)
    K, M = S.stiffness(), S.M
    side_by_side("default model: build + modes (12)", lambda: solve_modes(assemble(model), 12),
                 lambda: sla.eigh(K, M, subset_by_index=[0, 11]), 5 if quick else 20,
                 "bare eigh")
    side_by_side("default model: modes (12) on built matrices", lambda: solve_modes(S, 12),
                 lambda: sla.eigh(K, M, subset_by_index=[0, 11]), 5 if quick else 20,
                 "bare eigh")


@benchmark
def stability_map(quick):
    """100 x 100 (s0, v) map on 2 processes with the reduced model, beside the same number
    of points extrapolated from the full eigen-solution of one point."""
    import numpy as np

    from wheelset_model import assemble
    from wheelset_model.executors import make_executor
    from wheelset_model.axle.modelfile import default_model
    from wheelset_model.rail.poles import solve_poles
    from wheelset_model.rail.terms import OperatingPoint, rail_preset
    from wheelset_model.rail.sweep import stability_map as smap
    from wheelset_model.units import kmh_to_ms

    S = assemble(default_model())
    n = 30 if quick else 100
    slips = np.linspace(0.001, 0.03, n)
    speeds = kmh_to_ms(np.linspace(10, 200, n))
    for preset in ("paper", "full"):
        P = rail_preset(preset)
        t = time.perf_counter()
        with make_executor(2) as ex:
            smap(S, P, slips, speeds, executor=ex)
        t_map = time.perf_counter() - t
        t_full = timeit(lambda: solve_poles(S, P, OperatingPoint(0.01, 11.0)), 3)
        print(f"stability map {n}x{n} ({preset}), 2 processes      {t_map:8.2f} s   "
              f"full eigen-solution x {n * n} points would take {t_full * n * n:8.1f} s   "
              f"ratio {t_map / (t_full * n * n):6.3f}")


@benchmark
def modal_solve_vs_ross(quick):
    """Our modal solve of the default model beside ROSS's run_modal on the same rotor."""
    from wheelset_model import assemble, solve_modes
    from wheelset_model.analysis.crosscheck_ross import RossNotInstalledError, import_ross, ross_rotor
    from wheelset_model.axle.modelfile import default_model

    try:
        import_ross()
    except RossNotInstalledError as exc:
        print(f"modal_solve_vs_ross skipped: {exc}")
        return
    model = default_model()
    S, rotor = assemble(model), ross_rotor(model)
    count = 13  # ROSS reports num_modes // 2 frequencies

    def ross_modes(sparse):
        rotor.run_modal.cache_clear()  # ROSS memoises run_modal per rotor
        rotor.run_modal(speed=0, num_modes=2 * count, sparse=sparse)

    ross_modes(False)  # warm-up: ROSS's first run_modal is several times slower
    repeat = 3 if quick else 10
    side_by_side(f"default model: build + modes ({count})", lambda: solve_modes(assemble(model), count),
                 lambda: ross_rotor(model).run_modal(speed=0, num_modes=2 * count, sparse=False),
                 repeat, "ROSS eig")
    side_by_side(f"default model: modes ({count}) on built model", lambda: solve_modes(S, count),
                 lambda: ross_modes(False), repeat, "ROSS eig")
    side_by_side(f"default model: modes ({count}), ROSS ARPACK", lambda: solve_modes(S, count),
                 lambda: ross_modes(True), 1 if quick else 3, "ROSS arpack")


@benchmark
def fmu_dostep(quick):
    """Steady state: doStep of WheelsetRail.fmu beside an empty pythonfmu FMU with the same
    interface and the same call sequence (set 4 inputs, doStep, get the 10 Real outputs and
    ``stable``), interleaved rounds in one process after a warm-up, ramps restarted per block,
    at h = 1 ms and 0.1 ms; then the real-time factor of a 100 s run at 1 kHz (wall time /
    simulated time).  Whole runs, nothing warmed up or restarted: ``fmu_whole_runs``."""
    import tempfile

    from wheelset_model.fmu import build_fmu

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        wfmu = build_fmu(root / "fmu_src" / "wheelset_rail.py", Path(tmp) / "w")
        efmu = build_fmu(Path(__file__).with_name("empty_slave.py"), Path(tmp) / "e")
        empty = _Instance(efmu, Path(tmp) / "empty", {})
        rounds = 10 if quick else 40
        for h in (1e-3, 1e-4):
            for case in CASES:
                for method in ("fast", "exact"):
                    m = 200 if method == "fast" else 20
                    # one folder per instance: re-extracting over a loaded FMU binary crashes
                    inst = _Instance(wfmu, Path(tmp) / f"c{list(CASES).index(case)}{method}"
                                     f"{int(h * 1e5)}",
                                     {**CASES[case][0], "discretisation": method})
                    inst.run(CASES[case][1], 600 if method == 'fast' else m, h)  # warm-up: first boxes, caches
                    ours, ref, ratio = [], [], []
                    for _ in range(rounds):  # short interleaved blocks: the load changes
                        ref.append(empty.run(CASES[case][1], m, h))
                        ours.append(inst.run(CASES[case][1], m, h))
                        ratio.append(ours[-1] / ref[-1])
                    a, b = statistics.median(ours), statistics.median(ref)
                    print(f"steady state: FMU doStep h = {h * 1e3:g} ms, {case:<34} {method:<5}  ours "
                          f"{a * 1e6:8.1f} µs   empty FMU {b * 1e6:6.1f} µs   ratio "
                          f"{statistics.median(ratio):6.2f}")
                    inst.close()
        for h in (1e-3, 1e-4):
            for case in {**CASES, **BOUNDARY}:
                _agreement(wfmu, Path(tmp), case, h, 300 if quick else 1000)
        for case in ("linear, s0 and v change every step", "nonlinear, v and torque change"):
            inst = _Instance(wfmu, Path(tmp) / f"rt{len(case)}", {**CASES[case][0]})
            steps = 10000 if quick else 100000
            t = time.perf_counter()
            inst.run(CASES[case][1], steps, 1e-3)
            wall = time.perf_counter() - t
            print(f"100 s at 1 kHz ({'10 s' if quick else '100 s'} run), {case}, fast: wall "
                  f"{wall:.2f} s, real-time factor {wall / (steps * 1e-3):.3f}, boxes built "
                  f"on first use included")
            inst.close()
        from wheelset_model.units import KMH_PER_MS

        for case in ("linear", "nonlinear"):  # a vehicle accelerating: new boxes all along
            inst = _Instance(wfmu, Path(tmp) / f"acc{case}", {"preset": "full",
                                                          "contact_model": case})
            steps = 5000 if quick else 10000  # to 76 km/h; beyond ~100 km/h s0 = 0.009 is
            t = time.perf_counter()            # past the adhesion peak: the slip runs away
            inst.run(_accelerating, steps, 1e-3)
            wall = time.perf_counter() - t
            print(f"{case} contact, s0 = 0.009, v from 40 km/h at 1 m/s² for {steps // 1000} s "
                  f"(to {(11.11 + steps * 1e-3) * KMH_PER_MS:.0f} km/h), torque changing, fast: wall "
                  f"{wall:.2f} s, real-time factor {wall / (steps * 1e-3):.3f}")
            inst.close()
        empty.close()


def _agreement(fmu, tmp, case, h, steps):
    """fast against exact over one run of the case: the largest difference of each output
    relative to its peak (the four displacements sharing one scale; ``max_pole_real``:
    absolute, in 1/s), ``stable`` compared at every step."""
    import numpy as np

    out = {}
    start, inputs = {**CASES, **BOUNDARY}[case]
    for method in ("fast", "exact"):
        inst = _Instance(fmu, tmp / f"a{method}{len(case)}{int(h * 1e5)}",
                         {**start, "discretisation": method})
        out[method] = inst.record(inputs, steps, h)
        inst.close()
    (yf, sf), (ye, se) = out["fast"], out["exact"]
    peak = np.abs(ye[:, :-1]).max(axis=0)
    peak[5:9] = peak[5:9].max()  # the displacements share one scale (tests, docs/fmu.md)
    rel = np.abs(yf[:, :-1] - ye[:, :-1]).max(axis=0) / np.maximum(peak, 1e-300)
    pole = np.abs(yf[:, -1] - ye[:, -1]).max()
    print(f"fast vs exact, h = {h * 1e3:g} ms, {case:<34} {steps} steps: largest output "
          f"difference {rel.max():.1e} of its peak, max_pole_real {pole:.1e} 1/s (peak "
          f"{np.abs(ye[:, -1]).max():.3g}), stable differs at {int((sf != se).sum())} steps, "
          f"changes sign {int((np.diff(se.astype(int)) != 0).sum())} times")


def _ramp(k):
    return 0.009 + 1e-6 * (k % 500), 11.11 + 1e-4 * (k % 500), 10.0


def _accelerating(k):
    """1 m/s² from 40 km/h at 1 kHz, the torque of the nonlinear case (never repeats: every
    interpolation box is new)."""
    return 0.009, 11.11 + 1e-3 * k, 10.0 + 50.0 * ((k % 20) - 10)


def _constant(k):
    return 0.009, 11.11, 10.0


def _speed_and_torque(k):
    return 0.009, 11.11 + 1e-4 * (k % 500), 10.0 + 50.0 * ((k % 20) - 10)


#: name -> (start values, inputs (s0, v, torque) at step k)
CASES = {
    "constant inputs, paper": ({"preset": "paper"}, _constant),
    "constant inputs, full": ({"preset": "full"}, _constant),
    "linear, s0 and v change every step": ({"preset": "full"}, _ramp),
    "nonlinear, v and torque change": ({"preset": "full", "contact_model": "nonlinear"},
                                       _speed_and_torque),
}


def _across_the_peak(k):
    """s0 through the adhesion peak at 40 km/h (0.011735, where the slip pole crosses zero)
    and back, 500 steps each way."""
    return 0.011635 + 4e-7 * (k if k < 500 else 1000 - k), 11.11, 10.0


#: agreement only: a run whose ``stable`` changes
BOUNDARY = {"linear, paper, s0 across the adhesion peak": ({"preset": "paper"},
                                                           _across_the_peak)}


class _Instance:
    """One initialised FMU instance (fmpy low-level API) with the benchmark's call sequence.
    ``where``: extraction folder (no spaces or commas: pythonfmu 0.7's wrapper crashes on
    such resource paths)."""

    def __init__(self, path, where, start, reals=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        from wheelset_model.rail.linear_model import OUTPUTS

        d = extract(str(path), str(where))
        md = read_model_description(d)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        self.f = f = FMU2Slave(guid=md.guid, unzipDirectory=d,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=where.name)
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        for name, value in start.items():
            f.setString([vr[name]], [value])
        for name, value in (reals or {}).items():
            f.setReal([vr[name]], [value])
        f.exitInitializationMode()
        self.vin = [vr[n] for n in ("s0", "v", "A", "torque_excitation")]
        self.vout = [vr[n] for n in OUTPUTS] + [vr["max_pole_real"]]
        self.vstable = [vr["stable"]]
        self.t = 0.0

    def run(self, inputs, n, h):
        f, vin, vout, vst = self.f, self.vin, self.vout, self.vstable
        t = self.t
        start = time.perf_counter()
        for k in range(n):
            s0, v, tq = inputs(k)
            f.setReal(vin, [s0, v, 0.0, tq])
            f.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            f.getReal(vout)
            f.getBoolean(vst)
            t += h
        self.t = t
        return (time.perf_counter() - start) / n

    def record(self, inputs, n, h):
        """Outputs (10 Real) and ``stable`` at every step of a run of n steps."""
        import numpy as np

        f, vin, vout, vst = self.f, self.vin, self.vout, self.vstable
        y, st = np.empty((n, len(vout))), np.empty(n, bool)
        for k in range(n):
            s0, v, tq = inputs(k)
            f.setReal(vin, [s0, v, 0.0, tq])
            f.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            y[k], st[k] = f.getReal(vout), f.getBoolean(vst)[0]
            self.t += h
        return y, st

    def close(self):
        self.f.terminate()
        self.f.freeInstance()


@benchmark
def native_fmu(quick):
    from native_fmu import native_fmu as run

    run(quick)


@benchmark
def fmu_whole_runs(quick):
    from fmu_whole_runs import fmu_whole_runs as run

    run(quick)


@benchmark
def design_antislip(quick):
    from design_antislip import design_antislip as run

    run(quick)


@benchmark
def rail_condition(quick):
    from rail_condition import rail_condition as run

    run(quick)


@benchmark
def vehicle(quick):
    from vehicle import vehicle as run

    run(quick)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    ap.add_argument("--only", nargs="*", choices=sorted(BENCHMARKS))
    a = ap.parse_args(argv)
    print(f"python {platform.python_version()} on {platform.machine()}, {os.cpu_count()} cpus, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    for name in a.only or BENCHMARKS:
        BENCHMARKS[name](a.quick)


if __name__ == "__main__":
    main()
