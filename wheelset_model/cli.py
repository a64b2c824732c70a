"""Command-line interface ``wheelset``: a thin layer over the library.

Friendly units live here (km/h, Hz); the library is SI.  Every command prints a
readable table by default and one JSON object with ``--json``.  Bad input exits
with status 2 and lists every problem with the field name.
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import WheelsetError


def _load(args):
    from .modelfile import load_model

    return load_model(args.model)


def cmd_modes(args) -> int:
    from .assembly import assemble
    from .modal import solve_modes

    model = _load(args)
    res = solve_modes(assemble(model), count=args.count)
    if args.json:
        d = res.to_dict()
        d["model"] = model.name
        print(json.dumps(d, indent=2))
    else:
        print(f"Natural frequencies of '{model.name}' (non-rotating, elastic material)")
        print(res.table())
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wheelset", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp):
        sp.add_argument("--model", metavar="FILE", help="model file (TOML); default: the paper's wheelset")
        sp.add_argument("--json", action="store_true", help="print one JSON object")

    m = sub.add_parser("modes", help="natural frequencies, mode kinds and planes")
    common(m)
    m.add_argument("--count", type=int, default=12, metavar="N", help="number of modes (default 12)")
    m.set_defaults(func=cmd_modes)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "count", 1) is not None and getattr(args, "count", 1) < 1:
        parser.error(f"--count = {args.count}: must be an integer >= 1")
    try:
        return args.func(args)
    except WheelsetError as exc:
        print(f"wheelset {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
