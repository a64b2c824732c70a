"""CLI commands of the wheelset–rail model: poles, stability-map, critical-slip,
campbell, track-receptance, figure adhesion.  Registered by :mod:`wheelset_model.cli.main`."""

from __future__ import annotations

import json

import numpy as np

from wheelset_model.cli.common import (out_dir, progress, rail_matrices, rail_params, range_arg,
                                       speed_arg, track_options)
from wheelset_model.errors import WheelsetError


def cmd_poles(args) -> int:
    from wheelset_model.rail.poles import solve_poles
    from wheelset_model.rail.terms import OperatingPoint

    problems = []
    try:
        v = speed_arg(args.speed_kmh)
    except WheelsetError as e:
        problems += e.problems
        v = None
    op = OperatingPoint(args.s0, v if v is not None else 1.0)
    problems += [p for p in op.validate() if p.startswith("s0")]
    try:
        params = rail_params(args)
    except WheelsetError as e:
        problems += e.problems
    if problems:
        raise WheelsetError(problems, "invalid operating point")
    res = solve_poles(rail_matrices(args), params, op)
    if args.json:
        print(res.to_json(args.count))
    else:
        print(f"Poles λ/2π of the wheelset on the rail, preset '{res.preset}', "
              f"s0 = {op.slip:g}, v = {op.speed_kmh:g} km/h")
        print(res.table(args.count))
    return 0


def cmd_stability_map(args) -> int:
    from wheelset_model.rail.sweep import stability_map
    from wheelset_model.units import kmh_to_ms, ms_to_kmh

    slips = range_arg(args.s0_range, "--s0-range")
    speeds = kmh_to_ms(range_arg(args.speed_range_kmh, "--speed-range-kmh"))
    speed_arg(float(ms_to_kmh(speeds[0])), "--speed-range-kmh")
    S, P = rail_matrices(args), rail_params(args)
    with progress(args, len(speeds), "stability map") as bar:
        from wheelset_model.executors import make_executor

        with make_executor(args.workers, args.scheduler) as ex:
            smap = stability_map(S, P, slips, speeds, executor=ex, progress=bar)
    out = out_dir(args)
    csv, png = out / "stability_map.csv", out / "stability_map.png"
    csv.write_text(smap.to_csv())
    from wheelset_model.plotting.rail import plot_stability_map

    plot_stability_map(smap, png)
    info = {"csv": str(csv), "png": str(png), "unstable_fraction": float(1 - smap.stable.mean()),
            "max_pole_real": float(smap.max_real.max())}
    print(json.dumps(info, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in info.items()))
    return 0


def cmd_critical_slip(args) -> int:
    from wheelset_model.rail.sweep import critical_slip_curve
    from wheelset_model.units import kmh_to_ms, ms_to_kmh

    speeds = kmh_to_ms(range_arg(args.speed_range_kmh, "--speed-range-kmh"))
    speed_arg(float(ms_to_kmh(speeds[0])), "--speed-range-kmh")
    with progress(args, len(speeds), "critical slip") as bar:
        curve = critical_slip_curve(rail_matrices(args), rail_params(args), speeds, progress=bar)
    out = out_dir(args)
    csv, png = out / "critical_slip.csv", out / "critical_slip.png"
    csv.write_text(curve.to_csv())
    from wheelset_model.plotting.rail import plot_critical_slip

    plot_critical_slip(curve, png)
    if args.json:
        print(json.dumps({**curve.to_dict(), "csv": str(csv), "png": str(png)}, indent=2))
    else:
        print(f"{'v [km/h]':>9}  {'slip-pole onset':>15}  {'torsion s0_crit':>15}")
        for v, s, o in zip(ms_to_kmh(curve.speeds), curve.slips, curve.onset):
            tors = "never (stable)" if np.isnan(s) else f"{s:.6f}"
            print(f"{v:9.2f}  {o:15.6f}  {tors:>15}")
        print("slip-pole onset: the adhesion peak, where the wheelset first turns unstable "
              "(slip run-away); torsion s0_crit: where the torsion mode crosses Re = 0")
        print(f"csv: {csv}\npng: {png}")
    return 0


def _campbell_points(args) -> int:
    """``campbell --speeds-rpm`` (or ``--support bearings``): frequencies and whirl per speed."""
    from wheelset_model.rail.campbell import bearing_campbell, rail_campbell
    from wheelset_model.units import rpm_to_rad_s

    rpm = np.asarray(args.speeds_rpm if args.speeds_rpm is not None
                     else np.linspace(0.0, 2000.0, 21), float)
    bad = [f"--speeds-rpm = {float(x)!r}: must be a finite speed >= 0" for x in rpm
           if not (np.isfinite(x) and x >= 0)]
    if bad:
        raise WheelsetError(bad, "invalid speeds")
    S, count = rail_matrices(args), args.count or 20
    if args.support == "bearings":
        cd = bearing_campbell(S, rpm_to_rad_s(rpm), count=count)
    else:
        cd = rail_campbell(S, rail_params(args), rpm_to_rad_s(rpm), slip=args.s0, count=count)
    print(cd.to_json() if args.json else cd.table(count))
    return 0


def cmd_campbell(args) -> int:
    from wheelset_model.rail.sweep import campbell
    from wheelset_model.units import kmh_to_ms, ms_to_kmh

    if args.support == "bearings" or args.speeds_rpm is not None:
        return _campbell_points(args)
    speeds = kmh_to_ms(range_arg(args.speed_range_kmh, "--speed-range-kmh"))
    speed_arg(float(ms_to_kmh(speeds[0])), "--speed-range-kmh")
    tr = campbell(rail_matrices(args), rail_params(args), speeds, slip=args.s0, count=args.count or 8)
    out = out_dir(args)
    csv, png = out / "campbell.csv", out / "campbell.png"
    csv.write_text(tr.to_csv())
    from wheelset_model.plotting.rail import plot_tracked

    plot_tracked(tr, png, title=f"Campbell diagram (s0 = {args.s0:g}, preset {args.preset})")
    print(json.dumps({**tr.to_dict(), "csv": str(csv), "png": str(png)}) if args.json
          else f"csv: {csv}\npng: {png}")
    return 0


def figure_adhesion(args, out) -> dict:
    """Figs 3–4 (``wheelset figure adhesion``)."""
    from wheelset_model.report.document import write_adhesion_figure

    return write_adhesion_figure(out)


def track_receptance(args) -> dict:
    """The ``track-receptance`` JSON: receptance at the wheel [m/N], 1/K_w(iω), of the exact
    track and of its realisation (the left wheel's Hertz spring), side by side."""
    from wheelset_model.rail.terms import contact_constants

    params = rail_params(args)
    freqs = np.asarray(args.freqs_hz if args.freqs_hz else np.geomspace(1.0, 500.0, 100), float)
    bad = [f"--freqs-hz {float(f)!r}: must be a finite frequency > 0 Hz" for f in freqs
           if not (np.isfinite(f) and f > 0)]
    if params.rigid_track or not params.vertical:
        bad.append("--rigid-track: there is no track to show (drop the flag)")
    if bad:
        raise WheelsetError(bad, "track receptance")
    from wheelset_model.rail.terms import track_of
    from wheelset_model.rail.track_states import receptances

    matrices = rail_matrices(args)
    c = contact_constants(matrices, params)
    real = c.tracks[0]
    exact, model = receptances(real, track_of(matrices, params), freqs)
    return {"frequencies_hz": freqs.tolist(),
            "exact": [[z.real, z.imag] for z in exact],
            "model": [[z.real, z.imag] for z in model],
            "max_relative_error": float(np.max(np.abs(model - exact) / np.abs(exact))),
            "states": real.states, "states_per_wheelset": 2 * sum(t.dof for t in c.tracks),
            "hertz_stiffness_n_m": real.hertz_stiffness,
            "band_max_relative_error": real.max_relative_error}


def cmd_track_receptance(args) -> int:
    out = track_receptance(args)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print("Receptance at the wheel 1/K_w [m/N]: exact track and its realisation as states "
          f"({out['states']} states per wheel, k_H = {out['hertz_stiffness_n_m']:.4g} N/m)")
    print(f"{'f [Hz]':>9}  {'|exact|':>11}  {'phase':>7}  {'|model|':>11}  {'phase':>7}  {'error':>8}")
    for f, a, b in zip(out["frequencies_hz"], out["exact"], out["model"]):
        za, zb = complex(*a), complex(*b)
        print(f"{f:9.3f}  {abs(za):11.4e}  {np.degrees(np.angle(za)):7.2f}  {abs(zb):11.4e}  "
              f"{np.degrees(np.angle(zb)):7.2f}  {abs(zb - za) / abs(za):8.2e}")
    print(f"max relative error: {out['max_relative_error']:.3e} here, "
          f"{out['band_max_relative_error']:.3e} on 1-500 Hz")
    return 0


#: ``--track-*`` flags: field -> (metavar, help) in SI units, as in the model file's [track]
def register(sub, common) -> dict:
    """Add the rail commands to the ``wheelset`` parser; return the extra figures."""

    def rail_options(sp, default_preset="full"):
        common(sp)
        sp.add_argument("--preset", choices=("paper", "full"), default=default_preset,
                        help=f"contact/damping model (default {default_preset})")
        sp.add_argument("--N0", type=float, metavar="N", help="wheel load N0 [N] (default 1e5)")
        sp.add_argument("--rho", type=float, metavar="RHO", help="adhesion parameter ρ_ad (default 0.005)")
        sp.add_argument("--rayleigh-a", type=float, metavar="A", help="Rayleigh mass factor a [1/s]")
        sp.add_argument("--rayleigh-b", type=float, metavar="B", help="Rayleigh stiffness factor b [s]")
        track_options(sp)

    p = sub.add_parser("poles", help="poles λ/2π and stability at one operating point (Table 2)")
    rail_options(p)
    p.add_argument("--s0", type=float, required=True, help="slip s0 [-], |s0| < 1")
    p.add_argument("--speed-kmh", type=float, required=True, help="speed v [km/h], >= 1")
    p.add_argument("--count", type=int, default=10, help="number of poles listed (default 10)")
    p.set_defaults(func=cmd_poles)

    for name, fn, helptext in [("stability-map", cmd_stability_map, "largest Re λ over (s0, v)"),
                               ("critical-slip", cmd_critical_slip, "critical slip of the torsion mode vs speed"),
                               ("campbell", cmd_campbell, "Campbell diagram: poles tracked vs speed")]:
        sp = sub.add_parser(name, help=helptext)
        rail_options(sp)
        sp.add_argument("--out", default=".", metavar="DIR", help="output directory")
        sp.add_argument("--quiet", action="store_true", help="no progress bar")
        sp.set_defaults(func=fn)
        if name == "stability-map":
            sp.add_argument("--s0-range", nargs=3, type=float, default=[0.001, 0.03, 100],
                            metavar=("MIN", "MAX", "N"))
            sp.add_argument("--speed-range-kmh", nargs=3, type=float, default=[10, 200, 100],
                            metavar=("MIN", "MAX", "N"))
            sp.add_argument("--workers", type=int, default=1, help="local processes (default 1)")
            sp.add_argument("--scheduler", metavar="ADDRESS",
                            help="dask.distributed scheduler address (needs the 'dask' extra)")
        elif name == "critical-slip":
            sp.add_argument("--speed-range-kmh", nargs=3, type=float, default=[10, 200, 20],
                            metavar=("MIN", "MAX", "N"))
        else:
            sp.add_argument("--speed-range-kmh", nargs=3, type=float, default=[1, 200, 40],
                            metavar=("MIN", "MAX", "N"))
            sp.add_argument("--s0", type=float, default=0.009, help="slip s0 [-] (default 0.009)")
            sp.add_argument("--count", type=int, default=None,
                            help="lowest modes at rest tracked, completed to whole pairs "
                            "(default 8); with --speeds-rpm: frequencies per speed (default 20)")
            sp.add_argument("--support", choices=("rail", "bearings"), default="rail",
                            help="rail (default): the wheelset on the rail; bearings: the free "
                            "axle on its bearings, no rail")
            sp.add_argument("--speeds-rpm", nargs="+", type=float, metavar="RPM",
                            help="wheel spin speeds [rev/min]: print frequencies and whirl per "
                            "speed (JSON: {\"points\": [...]}) instead of tracking poles over "
                            "--speed-range-kmh; on the rail v = spin x mean rolling radius")
    p = sub.add_parser("track-receptance",
                       help="receptance at the wheel: the exact track and its states side by side")
    common(p)
    p.add_argument("--N0", type=float, metavar="N", help="wheel load N0 [N] (sets the Hertz "
                   "spring; default 1e5)")
    track_options(p)
    p.add_argument("--freqs-hz", nargs="+", type=float, metavar="F",
                   help="frequencies [Hz] (default 100 log-spaced on 1-500 Hz)")
    p.set_defaults(func=cmd_track_receptance, preset="full")
    return {"adhesion": figure_adhesion}


