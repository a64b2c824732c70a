"""Command-line interface ``wheelset``: a thin layer over the library.

Friendly units live here (km/h, Hz); the library is SI.  Every command prints a
readable table by default and one JSON object with ``--json``.  Bad input exits
with status 2 and lists every problem with the field name.
"""

from __future__ import annotations

import argparse
import json
import sys

from wheelset_model.errors import WheelsetError


#: ``wheelset figure NAME``: name -> function(args, out_dir) returning what was written;
#: filled by the command modules' ``register``.
FIGURES: dict = {}


def cmd_figure(args) -> int:
    from wheelset_model.cli.common import output_dir

    info = FIGURES[args.name](args, output_dir(args.out))
    if args.json:
        print(json.dumps({"figure": args.name, **info}, indent=2))
    else:
        for k, v in info.items():
            print(f"{k}: {v}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from wheelset_model.cli import axle, control, fmu, nonlinear, rail, report, vehicle
    from wheelset_model.cli.common import common_options

    p = argparse.ArgumentParser(prog="wheelset", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    for group in (axle, rail, fmu, nonlinear, control, vehicle, report):  # the order of --help
        FIGURES.update(group.register(sub, common_options))
    f = sub.add_parser("figure", help="write a figure of the paper as CSV and PNG")
    f.add_argument("name", choices=sorted(FIGURES), help="which figure")
    common_options(f)
    f.add_argument("--out", default=".", metavar="DIR", help="output directory (default: current)")
    f.set_defaults(func=cmd_figure)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "count", 1) is not None and getattr(args, "count", 1) < 1:
        parser.error(f"--count = {args.count}: must be an integer >= 1")
    from wheelset_model._threads import blas_threads

    try:
        with blas_threads(1):
            return args.func(args)
    except WheelsetError as exc:
        print(f"wheelset {args.command}: error: {exc.one_line()}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
