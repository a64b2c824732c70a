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
    from wheelset_model.modelfile import default_model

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
    from wheelset_model.modelfile import default_model
    from wheelset_model.poles import solve_poles
    from wheelset_model.rail import OperatingPoint, rail_preset
    from wheelset_model.sweep import stability_map as smap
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
    from wheelset_model.crosscheck_ross import RossNotInstalledError, import_ross, ross_rotor
    from wheelset_model.modelfile import default_model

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
