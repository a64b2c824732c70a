"""The vehicle example on libcosim at h = 1 ms: its real-time factor and its cost per simulated
second against four times one wheelset (the native wheelset FMU alone, the same contact, on
libcosim).  Whole runs timed: the package read, the FMUs unpacked and instantiated, every step.
Part of ``python benchmarks/run.py`` (``--only vehicle``)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def vehicle(quick: bool) -> None:
    import numpy as np

    from wheelset_model.analysis.antislip_design import design_antislip, fmu_linear_model
    from wheelset_model.units import kmh_to_ms
    from wheelset_model.vehicle.scenario import build_vehicle_fmus, run_vehicle, vehicle_system
    from wheelset_model.vehicle.ssp import SspSystem, run_ssp_libcosim, write_ssp

    T = 2.0 if quick else 5.0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        fmus = build_vehicle_fmus(tmp / "fmus")
        # the controller of a small-grid design (its gains, not its cost, differ from the
        # default grid's; the run's cost does not depend on them)
        d = design_antislip(fmu_linear_model(preset="full"), np.array([0.006, 0.014, 0.03]),
                            kmh_to_ms(np.array([10.0, 40.0])))
        ssp = write_ssp(vehicle_system(fmus, d.schedule.at(kmh_to_ms(20.0)), stop_time=T),
                        tmp / "Vehicle.ssp")
        one = write_ssp(SspSystem("Wheelset", {"wheelset": fmus["wheelset"]},
                                  {"wheelset": {"contact_model": "nonlinear", "s0": 0.0,
                                                "v": kmh_to_ms(20.0),
                                                "torque_excitation": 3.6e4}},
                                  (), 1e-3, T), tmp / "One.ssp")
        rec = {"wheelset": ["slip_left", "adhesion_force_left"]}
        runs = {"vehicle": [], "one": []}
        for _ in range(2):  # alternating
            runs["vehicle"].append(_timed(lambda: run_vehicle(ssp, T)))
            runs["one"].append(_timed(lambda: run_ssp_libcosim(one, T, rec)))
        v, o = min(runs["vehicle"]), min(runs["one"])
        print(f"vehicle on libcosim, h = 1 ms, {T:g} s simulated, whole runs (best of 2):")
        print(f"  vehicle (4 native wheelsets, 2 bogie drives, body): {v:7.2f} s = "
              f"{v / T:.3f} s per simulated s, real-time factor {T / v:.2f}")
        print(f"  one native wheelset alone:                          {o:7.2f} s = "
              f"{o / T:.3f} s per simulated s")
        print(f"  vehicle / (4 x one wheelset): {v / (4 * o):.2f}")
