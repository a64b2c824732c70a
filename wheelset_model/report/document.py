"""``wheelset report``: the paper end to end, each table beside the published values.

Writes ``report.md`` with PNG figures and CSV data into one folder.  Sections: Table 1
(elastic and viscoelastic), Fig. 2, Figs 3–4, Table 2 (paper preset and full model),
mode shapes, stability map, critical slip, Campbell diagram, root loci (direct and
identified from the FMU), the FMU build and checks, and the traction-drive control.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from wheelset_model.published import (TABLE1_ELASTIC, TABLE1_ROWS, TABLE1_VISCOELASTIC, TABLE2, TABLE2_STABLE,
                        TABLE2_SPEED_KMH)
from wheelset_model.units import kmh_to_ms, ms_to_kmh
from wheelset_model.report.native import native_fmu_section
from wheelset_model.report.track import track_section
from wheelset_model.report.vehicle import vehicle_section


def _md_table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


class _Steps:
    def __init__(self, quiet):
        self.quiet, self.t0 = quiet, time.perf_counter()

    def __call__(self, what):
        if not self.quiet:
            import sys

            print(f"[{time.perf_counter() - self.t0:6.1f} s] {what}", file=sys.stderr, flush=True)


def write_adhesion_figure(out: Path) -> dict:
    """Figs 3–4: μ(s) and dμ/ds for v = 40 … 200 km/h at ρ_ad = 0.01 (paper), CSV and PNG
    in ``out``; returns the paths written."""
    from wheelset_model.rail.adhesion import adhesion_coefficient, adhesion_law, adhesion_slope
    from wheelset_model.plotting.rail import plot_adhesion

    law = adhesion_law("paper", rho=0.01)
    slips = np.linspace(0.0, 0.2, 801)
    speeds = np.array([40.0, 80.0, 120.0, 160.0, 200.0])
    mu = np.array([adhesion_coefficient(slips, kmh_to_ms(v), law) for v in speeds])
    d = np.array([adhesion_slope(slips, kmh_to_ms(v), law) for v in speeds])
    csv = out / "fig3_fig4_adhesion.csv"
    head = "slip," + ",".join(f"mu_{v:g}kmh" for v in speeds) + "," + ",".join(
        f"dmu_ds_{v:g}kmh" for v in speeds)
    rows = np.column_stack([slips, mu.T, d.T])
    csv.write_text(head + "\n" + "\n".join(",".join(f"{x:.9g}" for x in r) for r in rows) + "\n")
    png = out / "fig3_fig4_adhesion.png"
    plot_adhesion(slips, speeds, mu, d, png, rho=law.rho)
    return {"csv": str(csv), "png": str(png)}


def write_report(out: str | Path, model_file=None, quick: bool = False, quiet: bool = False,
                 fmu: bool = True) -> Path:
    """Compute everything and write ``out/report.md``; returns its path.

    ``quick`` uses coarser sweeps (for tests); ``fmu=False`` skips building the FMU.
    """
    from wheelset_model.axle.assembly import assemble
    from wheelset_model.axle.modelfile import load_model
    from wheelset_model.axle.parameters import require_wheels

    step = _Steps(quiet)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model = require_wheels(load_model(model_file), "the report (Table 2, sweeps, FMU)",
                           source=model_file)
    S = assemble(model)
    md = [f"# wheelset report: {model.name}", "",
          "Every table shows the paper's published value beside ours. Units: Hz unless stated.",
          ""]
    lines, picked = _table1_elastic(S, model, out, step)
    md += lines + _table1_viscoelastic(S, picked, step) + _fig2(S, out, quick, step)
    step("Figs 3–4")
    write_adhesion_figure(out)
    md += ["## Figs 3–4: adhesion law and its slope (ρ_ad = 0.01)", "",
           "![Figs 3-4](fig3_fig4_adhesion.png)", ""]
    md += _table2(S, step) + track_section(S, out, step) + _sweeps(S, out, quick, step)
    lines, ident, ident_v = _fmu_section(out, model_file, quick, step) if fmu else ([], None, None)
    md += lines + _root_loci(S, out, quick, ident, ident_v, step)
    md += native_fmu_section(out, model_file, step) if fmu else []
    md += control_section(out, model_file, quick=quick, fmu=fmu, step=step)
    path = out / "report.md"
    path.write_text("\n".join(md) + "\n")
    step(f"wrote {path}")
    return path


def _table1_elastic(S, model, out: Path, step):
    from wheelset_model.axle.modal import solve_modes
    from wheelset_model.plotting import rail as pr

    step("Table 1: modes")
    modal = solve_modes(S, 12)
    el = [m for m in modal.modes if m.kind != "rigid"]
    picked = [el[0], el[2], el[3], el[5]]
    rows = [["1 (rigid rotation)", "0", f"{modal.modes[0].frequency_hz:.4f}", "—", "rigid"]]
    for (f, kind), m, label in zip(TABLE1_ELASTIC, picked, TABLE1_ROWS):
        rows.append([label, f"{f:g}", f"{m.frequency_hz:.4f}",
                     f"{100 * (m.frequency_hz / f - 1):+.4f} %", f"{m.kind} ({kind})"])
    md = ["## Table 1, elastic column", "",
           _md_table(["mode", "paper", "ours", "difference", "kind (paper)"], rows), "",
           f"Next mode: {el[7].frequency_hz:.2f} Hz ({el[7].kind}); the layout is calibrated "
           "(docs/calibration.md).", ""]
    pr.plot_mode_shapes(modal, out / "mode_shapes.png", 8, model)
    md += ["![mode shapes](mode_shapes.png)", ""]
    return md, picked


def _table1_viscoelastic(S, picked, step) -> list[str]:
    import warnings

    from wheelset_model.material.modes import Freezing, solve_viscoelastic_modes

    step("Table 1: viscoelastic")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vpaper = solve_viscoelastic_modes(S, freezing=Freezing(), count=12)
        vmode = solve_viscoelastic_modes(S, freezing=Freezing.per_mode(), count=12)
    vp = [m for m in vpaper.modes if m.kind != "rigid"]
    vm = [m for m in vmode.modes if m.kind != "rigid"]
    rows = []
    for (fr, fi), a, b, e, label, (f_el_paper, _) in zip(
            TABLE1_VISCOELASTIC, [vp[0], vp[2], vp[3], vp[5]], [vm[0], vm[2], vm[3], vm[5]],
            picked, TABLE1_ROWS, TABLE1_ELASTIC):
        r_paper, r_ours = fr / f_el_paper, a.frequency_hz / e.frequency_hz
        rows.append([label, f"{fr:.4f} − {fi:.4f}i", f"{a.frequency_hz:.4f} − {a.damping_hz:.4f}i",
                     f"{100 * (r_ours / r_paper - 1):+.4f} %", f"{2 * np.pi * fi / fr:.4f}",
                     f"{a.decrement:.4f}", f"{b.frequency_hz:.3f} − {b.damping_hz:.3f}i",
                     f"{b.decrement:.4f}"])
    return ["## Table 1, viscoelastic column (A = 0.35, α = 0.4, β = 0.05)", "",
           f"Γ* = {vpaper.gamma_star:.4f} ≥ 1: the relaxed modulus is negative; the kernel is "
           "not admissible for a causal time-domain model (frequency-domain results only).", "",
           _md_table(["mode", "paper", "ours (`paper` freezing)", "ω_R/f_el vs paper",
                      "δ paper", "δ ours", "per-mode freezing", "δ per-mode"], rows), "",
           "docs/viscoelastic.md explains the `paper` freezing frequency and why per-mode "
           "freezing gives 7–14× more damping.", ""]


def _fig2(S, out: Path, quick: bool, step) -> list[str]:
    from wheelset_model.material.sweep import damping_vs_viscosity
    from wheelset_model.plotting.base import plot_damping_vs_A

    step("Fig. 2")
    sweep = damping_vs_viscosity(S, A_values=np.linspace(0.1, 1.0, 4 if quick else 10))
    sweep.to_csv(out / "fig2_damping_vs_A.csv")
    plot_damping_vs_A(sweep, out / "fig2_damping_vs_A.png")
    lin = sweep.linearity("paper")
    return ["## Fig. 2: damping coefficient versus A", "",
           "![Fig. 2](fig2_damping_vs_A.png)", "",
           f"Deviation from a straight line (fixed/paper freezing): max "
           f"{100 * float(np.max(lin)):.3f} % of the largest D_v; the paper says 'linear'. "
           "D_v grows with mode frequency in both strategies.", ""]


def _table2(S, step) -> list[str]:
    from wheelset_model.rail.poles import solve_poles
    from wheelset_model.rail.terms import OperatingPoint, rail_preset

    md = []
    step("Table 2")
    v = kmh_to_ms(TABLE2_SPEED_KMH)
    md += [f"## Table 2 (v = {TABLE2_SPEED_KMH:g} km/h), λ/2π", ""]
    for s0 in (0.009, 0.014):
        res = solve_poles(S, rail_preset("paper"), OperatingPoint(s0, v))
        full = solve_poles(S, rail_preset("full"), OperatingPoint(s0, v))
        ours = [p for p in res.poles if p.kind != "rigid"][:7]
        rows = [["1 rigid", f"{TABLE2[s0][0][1]:.3g}", f"{res.poles[0].real_hz:.2e}", "—"]]
        for k, (p, (kind, re, im)) in enumerate(zip(ours, [r for r in TABLE2[s0] if r[0] != "rigid"])):
            rows.append([f"{k + 2} {kind}", f"{re:.2f} ± {im:.2f}i",
                         f"{p.real_hz:.3f} ± {p.imag_hz:.3f}i",
                         f"ΔRe {p.real_hz - re:+.3f}, ΔIm {100 * (p.imag_hz / im - 1):+.3f} %"])
        slip = [p for p in res.poles if p.kind == "rigid" and abs(p.real_hz) > 1e-3]
        md += [f"### s0 = {s0}: paper preset, stable = {res.stable} (paper: "
               f"{'stable' if TABLE2_STABLE[s0] else 'unstable'})", "",
               _md_table(["row", "paper", "ours", "difference"], rows), "",
               f"Not in the paper: the slip pole (free rotation under adhesion) at "
               f"{slip[0].real_hz:+.2f} Hz (real)." if slip else "", "",
               f"Full model (every term of eq 28, Kalker's yaw term, the ballasted track, "
               f"the actual normal load, gyroscopics; no spin softening): stable = {full.stable}; "
               "first poles: " + ", ".join(f"{p.real_hz:.2f} ± {p.imag_hz:.2f}i ({p.kind})"
                                           for p in full.poles[1:7]), ""]
    md += ["Assumptions behind the paper preset and the discussion of the full model: "
           "docs/rail.md.", ""]
    return md


def _sweeps(S, out: Path, quick: bool, step) -> list[str]:
    from wheelset_model.plotting import rail as pr
    from wheelset_model.rail.sweep import campbell, critical_slip_curve, stability_map
    from wheelset_model.rail.terms import rail_preset

    md = []
    step("stability map")
    n = 12 if quick else 40
    slips = np.linspace(0.001, 0.03, n)
    speeds = kmh_to_ms(np.linspace(10, 200, n))
    P = rail_preset("paper")
    smap = stability_map(S, P, slips, speeds)
    (out / "stability_map.csv").write_text(smap.to_csv())
    step("critical slip")
    crit = critical_slip_curve(S, P, kmh_to_ms(np.linspace(10, 200, 5 if quick else 12)))
    (out / "critical_slip.csv").write_text(crit.to_csv())
    pr.plot_stability_map(smap, out / "stability_map.png", crit)
    pr.plot_critical_slip(crit, out / "critical_slip.png")
    rows = [[f"{ms_to_kmh(vv):.0f}", f"{o:.6f}", f"{s:.6f}"]
            for vv, s, o in zip(crit.speeds, crit.slips, crit.onset)]
    md += ["## Stability map and critical slip (paper preset)", "",
           "![stability map](stability_map.png)", "",
           _md_table(["v [km/h]", "slip-pole onset (adhesion peak)",
                      "critical slip of the torsion mode"], rows), "",
           "The whole falling branch of μ(s) is unstable through the slip pole; the torsion "
           "mode follows at the critical slip (white dashed line).", ""]
    step("Campbell diagram")
    camp = campbell(S, rail_preset("full"), kmh_to_ms(np.linspace(5, 200, 8 if quick else 30)))
    (out / "campbell.csv").write_text(camp.to_csv())
    pr.plot_tracked(camp, out / "campbell.png", title="Campbell diagram (full model, s0 = 0.009)")
    md += ["## Campbell diagram (full model)", "", "![Campbell](campbell.png)", ""]
    return md


def _fmu_section(out: Path, model_file, quick: bool, step):
    """The FMU's build, validation and pole checks; FMU-identified poles for the root loci."""
    from wheelset_model.analysis.identification import compare_fmu_poles
    from wheelset_model.fmu import build_fmu, slave_source, validate

    v = kmh_to_ms(TABLE2_SPEED_KMH)
    md = []
    step("FMU: build and check")
    path = build_fmu(slave_source(), out, model_file=model_file)
    problems = validate(path)
    rows = []
    for s0 in (0.009, 0.014):
        for method in ("era", "linearise"):
            c = compare_fmu_poles(path, {"s0": s0, "v": v, "preset": "paper"}, method=method)
            rows.append([f"{s0}", method, f"{len(c.direct)}", f"{c.max_relative_error:.2e}"])
    md += ["## The FMU", "", f"`{path.name}`: fmpy validation: "
           f"{'no problems' if not problems else problems}.", "",
           _md_table(["s0", "method", "poles compared (< 250 Hz)", "max relative error"], rows),
           ""]
    step("root loci (direct and from the FMU)")
    rl_slips = np.linspace(0.0, 0.03, 5 if quick else 13)
    ident = []
    for s in rl_slips:
        c = compare_fmu_poles(path, {"s0": float(s), "v": v, "preset": "paper"})
        ident += [(s, z) for z in c.identified]
    ident_v = []
    for vv in kmh_to_ms(np.linspace(10, 200, 4 if quick else 10)):
        c = compare_fmu_poles(path, {"s0": 0.014, "v": float(vv), "preset": "paper"})
        ident_v += [(vv, z) for z in c.identified]
    return md, ident, ident_v


def _root_loci(S, out: Path, quick: bool, ident, ident_v, step) -> list[str]:
    from wheelset_model.plotting import rail as pr
    from wheelset_model.rail.poles import ReducedRailModel
    from wheelset_model.rail.sweep import root_locus_slip, root_locus_speed
    from wheelset_model.rail.terms import OperatingPoint, rail_preset

    v, P = kmh_to_ms(TABLE2_SPEED_KMH), rail_preset("paper")
    step("root locus")
    rl_s = np.linspace(0.0, 0.03, 12 if quick else 61)
    rl = root_locus_slip(S, P, rl_s, v)
    red = ReducedRailModel(S, P)
    slip_poles = []
    for s in rl_s:
        lam = red.eigenvalues(OperatingPoint(float(s), v))
        real = lam[(np.abs(lam.imag) < 1e-6) & (np.abs(lam) > 1e-5) & (np.abs(lam) < 2 * np.pi * 100)]
        slip_poles.append(real[np.argmax(real.real)] if len(real) else np.nan)
    pr.plot_root_locus(rl, ident, out / "root_locus.png", real_poles=slip_poles,
                       title="Root locus versus slip s0 = 0 … 0.03 (40 km/h, paper preset)")
    step("root locus versus speed")
    rv = root_locus_speed(S, P, kmh_to_ms(np.linspace(10, 200, 10 if quick else 39)), 0.014)
    pr.plot_root_locus(rv, ident_v, out / "root_locus_speed.png",
                       title="Root locus versus speed v = 10 … 200 km/h (s0 = 0.014, paper preset)")
    return ["## Root loci", "",
           "Lines: direct solution (tracked by mode shape); crosses: poles identified from the "
           "FMU as a black box (one-step linearisation through its states).", "",
           "![root locus](root_locus.png)", "", "![root locus versus speed](root_locus_speed.png)",
           ""]


def control_section(out: Path, model_file=None, quick: bool = False, fmu: bool = True,
                    step=None) -> list[str]:
    """Markdown lines of the control section: frequency responses torque → slip and
    torque → twist over the operating envelope (full preset, resonances marked), the
    anti-slip design on the grid, and (with ``fmu``) its co-simulation check."""
    import os

    from wheelset_model.analysis.antislip_design import default_grid, design_antislip, fmu_linear_model
    from wheelset_model.analysis.responses import frequency_responses
    from wheelset_model.axle.modal import reference_eigh_seconds
    from wheelset_model.plotting.control import plot_frequency_responses
    from wheelset_model.units import ms_to_kmh

    step = step or (lambda what: None)
    step("control: frequency responses")
    model = fmu_linear_model(model_file, "full")
    resp = frequency_responses(model, [0.005, 0.014, 0.03], kmh_to_ms(np.array([40.0, 200.0])))
    plot_frequency_responses(resp, out / "frequency_responses.png",
                             "Drive torque → slip and → twist (full preset)")
    rows = [[f"{s0:g}", f"{ms_to_kmh(v):.0f}"]
            + ([f"{f:.2f}", f"{z:+.4f}"] if np.isfinite(f) else ["overdamped (real poles)", "—"])
            + [f"{sp:+.2f}"] for s0, v, f, z, sp in resp.table_rows()]
    md = ["## Traction-drive control (full preset)", "",
          "Frequency responses from `torque_excitation` (python-control, the FMU's linear "
          "model); dashed: torsion resonance, dotted: corner frequency of the slip pole.", "",
          "![frequency responses](frequency_responses.png)", "",
          _md_table(["s0", "v [km/h]", "torsion [Hz]", "torsion ζ", "slip pole Re/2π [Hz]"],
                    rows), ""]
    step("control: anti-slip design")
    n = 5 if quick else 12
    slips, speeds = default_grid(n_slip=n, n_speed=n)
    workers = os.cpu_count() or 1
    eigh = reference_eigh_seconds()  # the machine's unit of time, measured just before
    start = time.perf_counter()
    d = design_antislip(model, slips, speeds, workers=workers)
    seconds = time.perf_counter() - start
    js = d.to_dict()
    md += [f"Anti-slip controller designed on the {n} × {n} grid s0 = 0.001 … 0.03, "
           "v = 10 … 200 km/h (`wheelset design-antislip`, docs/control.md):", "",
           "```", d.table(), "```", "",
           f"Design time {seconds:.1f} s on {workers} processes = {seconds / eigh:.0f} × one "
           f"bare eigh of the default 210-DOF model ({eigh * 1e3:.2f} ms here).", ""]
    if fmu:
        md += _control_cosim(out, model, d, js, step)
        md += vehicle_section(out, d, step, quick)
    return md


def drive_slave(cwd: Path | None = None) -> Path | None:
    """The controller FMU's slave source, ``examples/antislip_drive/antislip_drive.py``: beside
    the package in a source tree, else in the working folder (the package installed from the
    clone the report runs in); None when neither has it."""
    rel = Path("examples") / "antislip_drive" / "antislip_drive.py"
    for root in (Path(__file__).resolve().parents[2], cwd or Path.cwd()):
        if (root / rel).is_file():
            return root / rel
    return None


def _control_cosim(out: Path, model, design, js: dict, step) -> list[str]:
    """Co-simulation rows of :func:`control_section` (needs the example slave)."""
    from wheelset_model.analysis.cosim_check import verify_cosimulation
    from wheelset_model.fmu import build_fmu, slave_source

    slave = drive_slave()
    if slave is None:
        return ["The co-simulation check needs `examples/antislip_drive` (run the report from a "
                "source checkout).", ""]
    step("control: co-simulation (the run without control must end in a slip run-away, "
         "which the co-simulation engine logs as an error)")
    ws = out / "WheelsetRail.fmu"
    ws = ws if ws.exists() else build_fmu(slave_source(), out)
    drive = build_fmu(slave, out / "antislip_drive", project_files=[])
    worst = js["worst_point"]
    rows = []
    for s0, kmh in ((0.014, 40.0), (worst["s0"], worst["speed_kmh"])):
        v = kmh_to_ms(kmh)
        r = verify_cosimulation(ws, drive, model, s0, v, design.controller_at(s0, v))
        rows.append([f"{s0:.4g}", f"{kmh:.1f}", "none" if r.runaway is None else "RUN-AWAY",
                     f"{r.peak_slip_deviation:.2e} → {r.final_slip_deviation:.1e}",
                     f"{r.twist_decay:.1e}",
                     f"{r.open_loop_runaway['time']:.3f} s" if r.open_loop_runaway else "none",
                     f"{len(r.predicted)}",
                     f"{100 * r.max_relative_error_oscillatory:.2f} %",
                     f"{100 * r.max_relative_error:.2f} %",
                     f"{100 * r.relative_errors_linear.max():.2f} %"])
    return [f"Co-simulation ({r.runner} master; AntiSlipDrive.fmu with WheelsetRail.fmu, "
            "nonlinear contact, 2 kN·m motor-torque pulse over 5 ms, 2 s):", "",
            _md_table(["s0", "v [km/h]", "slip run-away", "slip deviation peak → end",
                       "twist envelope end/peak", "open-loop run-away at",
                       "poles compared", "max pole error, complex poles",
                       "max pole error, all (nonlinear)", "(linear contact)"],
                      rows), ""]
