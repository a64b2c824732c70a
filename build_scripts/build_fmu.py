"""Build WheelsetRail.fmu from ``fmu_src/wheelset_rail.py`` and validate it.

usage: python build_scripts/build_fmu.py [--model FILE] [--out DIR]

A thin command over :func:`wheelset_model.fmu_build.build_fmu`; ``main(argv)`` is also what
the ``wheelset build-fmu`` subcommand calls. Exit status 0 when the FMU was written and passes
validation, 1 otherwise (every problem is printed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SLAVE = ROOT / "fmu_src" / "wheelset_rail.py"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="build_fmu", description=__doc__.splitlines()[0])
    p.add_argument("--model", metavar="FILE", help="model file (TOML) to embed; default: the "
                   "packaged paper wheelset")
    p.add_argument("--out", metavar="DIR", default=".", help="output folder (default: .)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from wheelset_model.fmu_build import FmuBuildError, build_fmu, validate

    try:
        fmu = build_fmu(SLAVE, args.out, model_file=args.model)
    except FmuBuildError as exc:
        print(exc, file=sys.stderr)
        return 1
    problems = validate(fmu)
    print(fmu)
    print("validation: " + ("no problems" if not problems else f"{len(problems)} problem(s)"))
    for p in problems:
        print(f"  - {p}")
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
