"""Write ``examples/vehicle/Vehicle.ssp``: the vehicle example as an SSP package (four native
wheelset FMUs, two bogie drives with the designed anti-slip controller, the train's body),
and run it once on libcosim.

The package is not kept in the repository: the car body and bogie drive FMUs are pythonfmu
FMUs, bound to the Python environment that built them (docs/vehicle.md); this script makes it
on the machine that uses it.

usage: python examples/vehicle/make_vehicle_ssp.py [--stop-time T] [--no-control]
       [--controller FILE]   (FILE: a 'wheelset design-antislip --json' output)
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from wheelset_model.cli.main import main  # noqa: E402


def run(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", default="10")
    ap.add_argument("--no-control", action="store_true")
    ap.add_argument("--controller")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        args = ["vehicle", "--stop-time", a.stop_time, "--out", tmp]
        args += ["--no-control"] if a.no_control else []
        args += ["--controller", a.controller] if a.controller else []
        status = main(args)
        if status == 0:
            (HERE / "Vehicle.ssp").write_bytes((Path(tmp) / "Vehicle.ssp").read_bytes())
            (HERE / "vehicle.png").write_bytes((Path(tmp) / "vehicle.png").read_bytes())
            print(f"wrote {HERE / 'Vehicle.ssp'} and {HERE / 'vehicle.png'}")
    return status


if __name__ == "__main__":
    sys.exit(run())
