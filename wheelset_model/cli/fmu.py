"""``wheelset build-fmu`` and ``wheelset fmu-poles``: the FMU and the poles identified from it."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

from wheelset_model.cli.common import output_dir, speed_arg
from wheelset_model.errors import WheelsetError


def cmd_build_fmu(args) -> int:
    from wheelset_model.fmu import validate

    if args.runtime == "native":
        from wheelset_model.fmu.native import build_native_fmu

        fmu = build_native_fmu(output_dir(args.out), model_file=args.model, preset=args.preset,
                               modes=args.modes, check=False, fmi=args.fmi)
    else:
        from wheelset_model.fmu import build_fmu, slave_source

        if args.preset is not None or args.modes is not None:
            raise WheelsetError(["--preset and --modes fix the model of the native FMU "
                                 "(--runtime native); the Python FMU takes them as parameters "
                                 "'preset' and 'modes' at run time"], "build-fmu")
        if args.fmi != 2:
            raise WheelsetError([f"--fmi {args.fmi}: the Python FMU is FMI 2.0 only (pythonfmu); "
                                 "FMI 3.0 is built with --runtime native"], "build-fmu")
        fmu = build_fmu(slave_source(), output_dir(args.out), model_file=args.model)
    problems = validate(fmu)
    print(fmu)
    print("validation: " + ("no problems" if not problems else f"{len(problems)} problem(s)"))
    for p in problems:
        print(f"  - {p}")
    return 0 if not problems else 1


def cmd_fmu_poles(args) -> int:
    from wheelset_model.analysis.identification import compare_fmu_poles

    v = speed_arg(args.speed_kmh)
    start = {"s0": args.s0, "v": v, "preset": args.preset}
    fmu = Path(args.fmu)
    if not fmu.is_file():
        raise WheelsetError([f"FMU = {args.fmu!r}: no such file"], "invalid FMU")
    if not zipfile.is_zipfile(fmu):
        raise WheelsetError([f"FMU = {args.fmu!r}: not an FMU (an FMU is a zip archive)"],
                            "invalid FMU")
    cmp = compare_fmu_poles(fmu, start, method=args.method, dt=args.dt, noise=args.noise)
    if args.json:
        print(json.dumps(cmp.to_dict(), indent=2))
    else:
        print(f"Poles of {fmu.name} (black box, {args.method}) against the direct eigen-solution; "
              f"preset {args.preset}, s0 = {args.s0:g}, v = {args.speed_kmh:g} km/h")
        print(cmp.table())
    return 0


def register(sub, common) -> dict:
    """Add ``build-fmu`` and ``fmu-poles``; no figures."""
    b = sub.add_parser("build-fmu", help="build and validate WheelsetRail.fmu (FMI 2.0 "
                       "co-simulation) or the native FMU (FMI 2.0 or 3.0)")
    b.add_argument("--model", metavar="FILE", help="model file (TOML) to embed; default: the paper wheelset")
    b.add_argument("--out", metavar="DIR", default=".", help="output folder (default: current)")
    b.add_argument("--runtime", choices=("python", "native"), default="python",
                   help="python (default): WheelsetRail.fmu, pythonfmu, every parameter live, bound "
                   "to this Python environment; native: WheelsetRailNative.fmu, a C runtime that "
                   "needs nothing but the C library (docs/fmu.md, 'Which FMU')")
    b.add_argument("--preset", choices=("paper", "full"), default=None,
                   help="native only: the contact/damping preset built in (default full)")
    b.add_argument("--modes", type=int, default=None,
                   help="native only: undamped modes of the reduction basis (default 16)")
    b.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version (default 2); 3: WheelsetRailNative-fmi3.fmu, FMI 3.0 "
                   "co-simulation from the same C core (native only)")
    b.set_defaults(func=cmd_build_fmu)
    p = sub.add_parser("fmu-poles", help="poles identified from an FMU beside the direct ones")
    p.add_argument("fmu", metavar="FMU", help="WheelsetRail.fmu")
    p.add_argument("--s0", type=float, required=True, help="slip s0 [-]")
    p.add_argument("--speed-kmh", type=float, required=True, help="speed v [km/h]")
    p.add_argument("--preset", choices=("paper", "full"), default="full")
    p.add_argument("--method", choices=("era", "linearise"), default="linearise")
    p.add_argument("--dt", type=float, default=5e-4, help="communication step [s] (default 5e-4)")
    p.add_argument("--noise", type=float, default=0.0,
                   help="relative measurement noise added for ERA (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_fmu_poles)
    return {}
