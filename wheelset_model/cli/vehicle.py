"""CLI command ``wheelset vehicle``: the vehicle example (four wheelsets, two bogie drives with
the anti-slip controller, the train's body) as an SSP package run on libcosim.  Registered by
:mod:`wheelset_model.cli.main`."""

from __future__ import annotations

import json
import math
from pathlib import Path

from wheelset_model.errors import WheelsetError


def _controller(args):
    """The drives' controller: from ``--controller FILE`` (a ``design-antislip --json``
    output) or designed now on the default grid; the band of the scenario's start speed."""
    from wheelset_model.units import kmh_to_ms
    from wheelset_model.vehicle.scenario import SCENARIOS, controller_from_design

    speed = kmh_to_ms(SCENARIOS[args.scenario]["speed_kmh"])
    if args.controller:
        try:
            data = json.loads(Path(args.controller).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise WheelsetError([f"--controller = {args.controller!r}: not a readable JSON file "
                                 f"({exc})"], "vehicle") from None
        return controller_from_design(data, speed)
    import os

    from wheelset_model.analysis.antislip_design import default_grid, design_antislip, fmu_linear_model
    from wheelset_model.cli.common import progress

    with progress(args, 3, "anti-slip design, speed bands") as bar:
        design = design_antislip(fmu_linear_model(preset="full"), *default_grid(),
                                 workers=os.cpu_count() or 1, progress=bar)
    return design.schedule.at(speed)


def cmd_vehicle(args) -> int:
    from wheelset_model.cli.common import output_dir, progress
    from wheelset_model.vehicle.scenario import build_vehicle_fmus, wet_rail

    step = args.step
    if not (math.isfinite(args.stop_time) and args.stop_time > 0):
        raise WheelsetError([f"--stop-time = {args.stop_time!r} s: must be > 0"], "vehicle")
    if not (math.isfinite(step) and 0 < step <= 0.01):
        raise WheelsetError([f"--step = {step!r} s: must be in (0, 0.01]"], "vehicle")
    n = round(args.stop_time / step)
    if abs(n * step - args.stop_time) > 1e-9 * args.stop_time:
        raise WheelsetError([f"--stop-time = {args.stop_time!r} s: must be a multiple of "
                             f"--step = {step!r} s"], "vehicle")
    out = output_dir(args.out)
    controller = None if args.no_control else _controller(args)
    fmus = build_vehicle_fmus(out / "fmus", runtime=args.wheelset_runtime)
    with progress(args, n, f"vehicle on {args.engine}, {args.stop_time:g} s") as bar:
        run = wet_rail(out, controller, args.stop_time, step, fmus, args.engine,
                       progress=lambda done, total: bar(1))
    from wheelset_model.plotting.vehicle import plot_vehicle_run

    plot_vehicle_run(run, out / "vehicle.png")
    if args.json:
        print(run.to_json())
    else:
        print(run.table())
        print(f"SSP package {out / 'Vehicle.ssp'}, figure {out / 'vehicle.png'}")
    return 0


def register(sub, common) -> dict:
    """Add ``vehicle`` to the ``wheelset`` parser; returns no extra figures."""
    p = sub.add_parser("vehicle", help="a train on four wheelsets with two anti-slip drives "
                       "meeting a wet-rail patch: an SSP package run on libcosim")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--scenario", choices=("wet-rail",), default="wet-rail",
                   help="wet-rail: from 20 km/h on dry rail into a patch of adhesion_scale 0.4, "
                        "the leading axle first")
    p.add_argument("--stop-time", type=float, default=10.0, metavar="T",
                   help="simulated time [s] (default 10)")
    p.add_argument("--step", type=float, default=1e-3, metavar="H",
                   help="communication step [s] (default 1e-3)")
    p.add_argument("--no-control", action="store_true",
                   help="anti-slip gains 0 (the motor torque is the demand)")
    p.add_argument("--controller", metavar="FILE",
                   help="the controller from a 'design-antislip --json' output (default: "
                        "designed now on the default grid)")
    p.add_argument("--engine", choices=("libcosim", "fmpy"), default="libcosim",
                   help="co-simulation master (default libcosim)")
    p.add_argument("--wheelset-runtime", choices=("native", "python"), default="native",
                   help="the wheelset FMU: native (default) or the pythonfmu FMU (far slower "
                        "with the full adhesion law, docs/vehicle.md)")
    p.add_argument("--out", default="vehicle_out", metavar="DIR",
                   help="folder for the FMUs, Vehicle.ssp and vehicle.png (default vehicle_out)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_vehicle)
    return {}
