"""The report's section on the vehicle example: the wet-rail run with and without the designed
anti-slip controller (``docs/vehicle.md``)."""

from __future__ import annotations

from pathlib import Path


def vehicle_section(out: Path, design, step, quick: bool = False) -> list[str]:
    """Markdown lines; builds the vehicle's FMUs and writes ``out/vehicle/`` (the packages and
    ``vehicle_control.png``, ``vehicle_no_control.png``)."""
    from wheelset_model.plotting.vehicle import plot_vehicle_run
    from wheelset_model.units import kmh_to_ms
    from wheelset_model.vehicle.scenario import SCENARIOS, build_vehicle_fmus, wet_rail

    step("vehicle: four wheelsets, two bogie drives, the train (SSP on libcosim)")
    folder = out / "vehicle"
    fmus = build_vehicle_fmus(folder / "fmus")
    controller = design.schedule.at(kmh_to_ms(SCENARIOS["wet-rail"]["speed_kmh"]))
    stop = 5.0 if quick else 10.0
    rows = []
    for name, ctl in (("control", controller), ("no_control", None)):
        run = wet_rail(folder / name, ctl, stop_time=stop, fmus=fmus)
        plot_vehicle_run(run, out / f"vehicle_{name}.png")
        slips = ", ".join(f"{s:.4f}" for s in run.max_slips)
        runaway = ", ".join(n for n, r in zip(("1", "2", "3", "4"), run.runaways) if r) or "none"
        rows.append(f"| {'designed controller' if ctl else 'gains 0'} | {slips} | {runaway} | "
                    f"{run.to_dict()['speed_end_kmh']:.2f} | {run.stop_time:g} |")
    return ["## A vehicle: four wheelsets, two anti-slip drives, one train", "",
            "A 480 t train hauled by a Bo'Bo' locomotive (300 kN, 6.4 MW) from 20 km/h into a "
            "wet patch (adhesion_scale 0.4, the leading axle first): the native wheelset FMU "
            "four times (full adhesion law), two bogie drives with the designed controller "
            "(its 20 km/h band), the train's body, as an SSP package on libcosim, h = 1 ms "
            "(`wheelset vehicle`, docs/vehicle.md).", "",
            "| drives | max slip, axles 1–4 | slip runs away | end speed [km/h] | "
            "time reached [s] |", "|---|---|---|---|---|", *rows, "",
            "![with control](vehicle_control.png)", "",
            "![without control](vehicle_no_control.png)", ""]
