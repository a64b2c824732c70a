"""Build WheelsetRail.fmu from ``fmu_src/wheelset_rail.py`` and validate it.

usage: python build_scripts/build_fmu.py [--model FILE] [--out DIR]
                                        [--runtime python|native] [--preset paper|full] [--modes N]
                                        [--fmi 2|3]

The same as ``wheelset build-fmu`` (which it runs), usable from a source tree without
installing. Exit status 0 when the FMU was written and passes
validation, 1 otherwise (every problem is printed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="build_fmu", description=__doc__.splitlines()[0])
    p.add_argument("--model", metavar="FILE", help="model file (TOML) to embed; default: the "
                   "packaged paper wheelset")
    p.add_argument("--out", metavar="DIR", default=".", help="output folder (default: .)")
    p.add_argument("--runtime", choices=("python", "native"), default="python",
                   help="python (default): WheelsetRail.fmu; native: WheelsetRailNative.fmu")
    p.add_argument("--preset", choices=("paper", "full"), help="native only: the preset built in")
    p.add_argument("--modes", type=int, help="native only: modes of the reduction basis")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version (default 2; 3: native only, WheelsetRailNative-fmi3.fmu)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    sys.path.insert(0, str(ROOT))  # run from a source tree without installing
    from wheelset_model.cli.main import main as wheelset

    argv = ["build-fmu", "--out", args.out, "--runtime", args.runtime]
    argv += ["--model", args.model] if args.model else []
    argv += ["--preset", args.preset] if args.preset else []
    argv += ["--modes", str(args.modes)] if args.modes is not None else []
    argv += ["--fmi", str(args.fmi)]
    return wheelset(argv)


if __name__ == "__main__":
    sys.exit(main())
