"""CLI command ``wheelset design-antislip``: the traction-drive anti-slip controller designed
and checked on a grid of operating points.  Registered by :mod:`wheelset_model.cli.main`."""

from __future__ import annotations

import numpy as np

from wheelset_model.errors import WheelsetError


def _pair(vals, name, lo=None):
    a, b = vals
    problems = []
    if not (np.isfinite(a) and np.isfinite(b) and a < b):
        problems.append(f"{name} = {a!r} {b!r}: need finite MIN < MAX")
    elif lo is not None and a < lo[0]:
        problems.append(f"{name} = {a!r} {b!r}: MIN must be >= {lo[0]:g} {lo[1]}")
    return problems


def cmd_design_antislip(args) -> int:
    import json
    import time

    from wheelset_model.analysis.antislip_design import default_grid, design_antislip, fmu_linear_model
    from wheelset_model.axle.modal import reference_eigh_seconds

    problems = _pair(args.s0_range, "--s0-range")
    if not problems and not max(abs(x) for x in args.s0_range) < 1:
        problems.append(f"--s0-range = {args.s0_range[0]!r} {args.s0_range[1]!r}: "
                        "must satisfy |s0| < 1")
    problems += _pair(args.speed_range_kmh, "--speed-range-kmh", (1.0, "km/h (creep damping "
                                                                  "f_ij/v is unbounded at "
                                                                  "standstill)"))
    problems += [f"--grid = {n!r}: each count must be an integer >= 2" for n in args.grid if n < 2]
    if args.speed_bands < 1:
        problems.append(f"--speed-bands = {args.speed_bands!r}: must be an integer >= 1")
    if args.workers is not None and args.workers < 1:
        problems.append(f"--workers = {args.workers!r}: must be an integer >= 1")
    if problems:
        raise WheelsetError(problems, "invalid design grid")
    slips, speeds = default_grid(tuple(args.s0_range), tuple(args.speed_range_kmh), *args.grid)
    eigh = reference_eigh_seconds()  # measured here, just before: the machine's unit of time
    start = time.perf_counter()
    model = fmu_linear_model(args.model, args.preset)
    import os

    from wheelset_model.cli.common import progress

    workers = args.workers or os.cpu_count() or 1
    with progress(args, args.speed_bands, "anti-slip design, speed bands") as bar:
        design = design_antislip(model, slips, speeds, bands=args.speed_bands, workers=workers,
                                 progress=bar)
    seconds = time.perf_counter() - start
    if args.json:
        out = json.loads(design.to_json(points=args.points))
        out.update(seconds=seconds, eigh_seconds=eigh)
        print(json.dumps(out, indent=2))
    else:
        print(f"Anti-slip controller for preset '{args.preset}', s0 = {slips[0]:g} … "
              f"{slips[-1]:g}, v = {args.speed_range_kmh[0]:g} … {args.speed_range_kmh[1]:g} "
              f"km/h ({len(slips)} × {len(speeds)} points)")
        print(design.table())
        print(f"design time {seconds:.1f} s = {seconds / eigh:.0f} × one bare eigh of the "
              f"default 210-DOF model ({eigh * 1e3:.2f} ms here)")
    return 0 if design.meets_requirements else 1


def register(sub, common) -> dict:
    """Add ``design-antislip`` to the ``wheelset`` parser; returns no extra figures."""
    p = sub.add_parser("design-antislip", help="design the traction-drive anti-slip controller "
                       "on a grid of operating points and check it (stability, damping, margins)")
    common(p)
    p.add_argument("--preset", choices=("paper", "full"), default="full",
                   help="contact/damping model (default full)")
    p.add_argument("--s0-range", nargs=2, type=float, default=[0.001, 0.03],
                   metavar=("MIN", "MAX"), help="steady slips of the grid (default 0.001 0.03)")
    p.add_argument("--speed-range-kmh", nargs=2, type=float, default=[10.0, 200.0],
                   metavar=("MIN", "MAX"), help="speeds of the grid [km/h] (default 10 200)")
    p.add_argument("--grid", nargs=2, type=int, default=[12, 12], metavar=("NS0", "NV"),
                   help="grid points in s0 and in v (default 12 12)")
    p.add_argument("--speed-bands", type=int, default=3, metavar="N",
                   help="speed bands of the gain schedule, each designed on its grid speeds "
                        "(default 3; at most one band per grid speed)")
    p.add_argument("--points", action="store_true", help="with --json: every grid point's check")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local processes the speed bands are designed in (default: every core); "
                        "the result is the same whatever N")
    p.set_defaults(func=cmd_design_antislip)
    return {}
