"""Calibrate the unknown layout of the paper's axle against Table 1 (elastic column).

The paper gives the five outer diameters, the bore, the total length, the discs,
the bearings and the material, but not the segment lengths, the order of the
diameters or the disc and bearing positions.  This script searches those unknowns
with differential evolution and a minimax objective on the relative frequency
errors of Table 1, subject to the mode kinds and multiplicities of Table 1 and no
other mode below 360 Hz.

Layout searched (symmetric about mid-span, from each end inwards)::

    journal D1=0.130 | dust guard D4=0.1475 | collar D2=0.165 | wheel seat D5=0.179 | body D3=0.194

with the bearing inside the journal and the wheel disc inside the wheel seat.
Variables (all metres): journal, dust-guard, collar and wheel-seat lengths, the
bearing position from the end as a fraction of the journal, and the disc position
as a fraction of the wheel seat.  The body takes the rest of the half-length.

Run:  python scripts/calibrate_default.py [--layout traction|conventional] [--write FILE]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from wheelset_model import Bearing, Disc, Material, Segment, Wheelset, assemble, solve_modes  # noqa: E402
from wheelset_model.modelfile import dump_model  # noqa: E402

LENGTH = 2.216
BORE = 0.026
TARGET = {"bending": (57.83, 163.6, 354.11), "torsion": (80.07,)}
LAYOUTS = {
    # traction axle: body (gear seat) thickest, wheel seats next
    "traction": (0.13, 0.1475, 0.165, 0.179, 0.194),
    # conventional trailer axle: wheel seats thickest, thinner body
    "conventional": (0.13, 0.1475, 0.165, 0.194, 0.179),
}


def build(p, diameters, per_metre=12):
    j, dg, col, ws, fb, fd = p
    body = LENGTH - 2 * (j + dg + col + ws)
    lengths = (j, dg, col, ws, body, ws, col, dg, j)
    ds = diameters[:4] + (diameters[4],) + diameters[:4][::-1]
    segs = tuple(Segment(L, D, BORE, max(1, int(np.ceil(L * per_metre))))
                 for L, D in zip(lengths, ds))
    xb = fb * j
    xd = j + dg + col + fd * ws
    return Wheelset(Material(), segs, (Disc(xd), Disc(LENGTH - xd)),
                    (Bearing(xb), Bearing(LENGTH - xb)), name="paper-calibrated")


def residuals(model, per_metre=None):
    res = solve_modes(assemble(model), count=12)
    kinds = [m.kind for m in res.modes]
    f = res.frequencies_hz
    expect = ["rigid", "bending", "bending", "torsion"] + ["bending"] * 4
    if kinds[:8] != expect:
        return None, res
    got = np.r_[f[1], f[3], f[4], f[6]]
    tgt = np.r_[57.83, 80.07, 163.6, 354.11]
    return (got - tgt) / tgt, res


def objective(p, diameters):
    if LENGTH - 2 * sum(p[:4]) < 0.2:
        return 10.0
    try:
        r, res = residuals(build(p, diameters, per_metre=6))
    except Exception:
        return 10.0
    if r is None:
        return 5.0
    penalty = max(0.0, (360.0 - res.frequencies_hz[8]) / 360.0)
    return float(np.max(np.abs(r))) + penalty


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layout", choices=sorted(LAYOUTS), default="traction")
    ap.add_argument("--write", type=Path, help="write the calibrated model file here")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--maxiter", type=int, default=150)
    a = ap.parse_args(argv)
    dia = LAYOUTS[a.layout]
    bounds = [(0.10, 0.35), (0.01, 0.15), (0.01, 0.15), (0.10, 0.30), (0.05, 0.95), (0.05, 0.95)]
    out = differential_evolution(objective, bounds, args=(dia,), seed=a.seed, maxiter=a.maxiter,
                                 popsize=20, tol=1e-10, polish=True, updating="deferred",
                                 workers=1)
    model = build(out.x, dia)
    r, res = residuals(model)
    print(f"layout={a.layout} x={np.array2string(out.x, precision=5)} objective={out.fun:.5f}")
    print(res.table())
    if r is not None:
        print("relative residuals [%]:", np.array2string(100 * r, precision=4))
    if a.write:
        a.write.write_text(dump_model(model, header=__doc__.splitlines()[0]))
        print(f"wrote {a.write}")


if __name__ == "__main__":
    main()
