"""The vehicle example: four wheelsets, two bogie drives and the train's body as an SSP package,
and the wet-rail scenario run on libcosim (or the fmpy master).

System (``docs/vehicle.md``): ``wheelset_1 … _4`` (the native wheelset FMU four times, the full
adhesion law, ``s0 = 0``: their states are the motion relative to rolling at the body speed,
``torque_excitation`` the whole axle torque), ``drive_1`` (axles 1, 2) and ``drive_2`` (axles
3, 4), ``body``.  The body's speed is every wheelset's and drive's ``v``; the sum of the eight
adhesion forces drives the body; the body gives each axle the rail condition of the track
under it and each drive the torque demand of the traction characteristic.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wheelset_model.analysis.drive_loop import AntiSlipController
from wheelset_model.errors import WheelsetError
from wheelset_model.units import kmh_to_ms, ms_to_kmh
from wheelset_model.vehicle.fmu_variables import controller_values
from wheelset_model.vehicle.parameters import AXLES
from wheelset_model.vehicle.ssp import SspSystem, run_ssp_fmpy, run_ssp_libcosim, write_ssp

WHEELSETS = tuple(f"wheelset_{i + 1}" for i in range(AXLES))
DRIVES = ("drive_1", "drive_2")
#: A slip beyond this [1] has run away (the FMU stops the run at |s| = 1 in any case).
RUNAWAY_SLIP = 0.5
#: Scenarios: name -> the body's patch parameters and the start speed [km/h].
SCENARIOS = {"wet-rail": {"speed_kmh": 20.0, "patch_start": 15.0, "patch_length": 500.0,
                          "patch_scale": 0.4}}


def build_vehicle_fmus(out_dir: str | Path, preset: str = "full", runtime: str = "native") -> dict:
    """``{"wheelset", "body", "drive"}`` -> FMU files built into ``out_dir``: the wheelset FMU
    of ``preset`` (``runtime`` ``native``, or ``python``: the pythonfmu FMU, ``discretisation
    = fast``), the car body and bogie drive FMUs."""
    from wheelset_model.fmu import build_fmu, slave_source, vehicle_slave
    from wheelset_model.fmu.native import build_native_fmu

    out = Path(out_dir)
    if runtime not in ("native", "python"):
        raise WheelsetError([f"runtime = {runtime!r}: must be 'native' or 'python'"], "vehicle")
    wheelset = (build_native_fmu(out / "wheelset", preset=preset) if runtime == "native"
                else build_fmu(slave_source(), out / "wheelset"))
    return {"wheelset": wheelset,
            "body": build_fmu(vehicle_slave("car_body"), out / "body"),
            "drive": build_fmu(vehicle_slave("bogie_drive"), out / "drive")}


def _connections() -> tuple:
    c = []
    for i, ws in enumerate(WHEELSETS):
        drive, ab = DRIVES[i // 2], "ab"[i % 2]
        c += [("body", "v", ws, "v"), ("body", f"adhesion_scale_{i + 1}", ws, "adhesion_scale"),
              (ws, "adhesion_force_left", "body", f"adhesion_force_{i + 1}_left"),
              (ws, "adhesion_force_right", "body", f"adhesion_force_{i + 1}_right"),
              (ws, "slip_left", drive, f"slip_{ab}"),
              (ws, "wheel_longitudinal_left", drive, f"wheel_longitudinal_{ab}"),
              (drive, f"torque_{ab}", ws, "torque_excitation")]
    for d in DRIVES:
        c += [("body", "v", d, "v"), ("body", "torque_demand", d, "torque_demand")]
    return tuple(c)


def vehicle_system(fmus: dict, controller: AntiSlipController | None, scenario: str = "wet-rail",
                   step: float = 1e-3, stop_time: float = 10.0, preset: str = "full") -> SspSystem:
    """The vehicle of ``fmus`` (:func:`build_vehicle_fmus`) with the anti-slip ``controller``
    in both drives (None: gains 0, the open loop) in ``scenario``."""
    if scenario not in SCENARIOS:
        raise WheelsetError([f"scenario = {scenario!r}: must be one of {sorted(SCENARIOS)}"],
                            "vehicle")
    sc = SCENARIOS[scenario]
    v0 = kmh_to_ms(sc["speed_kmh"])
    gains = (controller_values(controller) if controller is not None
             else {"K_speed": 0.0, "K_accel": 0.0})
    params = {ws: {"contact_model": "nonlinear", "s0": 0.0, "v": v0} for ws in WHEELSETS}
    if Path(fmus["wheelset"]).stem == "WheelsetRail":  # the Python FMU: its preset is a parameter
        for ws in WHEELSETS:
            params[ws]["preset"] = preset
    params.update({d: dict(gains) for d in DRIVES})
    params["body"] = {"speed_start": v0, **{k: sc[k] for k in ("patch_start", "patch_length",
                                                               "patch_scale")}}
    comps = {**{ws: fmus["wheelset"] for ws in WHEELSETS}, **{d: fmus["drive"] for d in DRIVES},
             "body": fmus["body"]}
    return SspSystem("Vehicle", comps, params, _connections(), step, stop_time)


def record_variables() -> dict:
    """What a vehicle run records: simulator -> variables."""
    rec = {ws: ["slip_left", "slip_right", "adhesion_force_left", "adhesion_force_right",
                "adhesion_scale", "torque_excitation"] for ws in WHEELSETS}
    rec.update({d: ["motor_torque_a", "motor_torque_b"] for d in DRIVES})
    rec["body"] = ["v", "position", "torque_demand"]
    return rec


@dataclass(frozen=True)
class VehicleRun:
    """A vehicle run: per axle the largest |slip| and whether it ran away; the body's speeds;
    the time reached [s]; the FMU's message when a step failed; the records (SI)."""

    max_slips: tuple
    runaways: tuple
    speed_start: float
    speed_end: float
    stop_time: float
    message: str | None
    controlled: bool
    record: dict = field(repr=False, default_factory=dict)

    @property
    def runaway(self) -> bool:
        return any(self.runaways)

    def to_dict(self) -> dict:
        return {"axles": [{"name": n, "max_slip": float(s), "runaway": bool(r)}
                          for n, s, r in zip(WHEELSETS, self.max_slips, self.runaways)],
                "runaway": self.runaway, "speed_start_kmh": ms_to_kmh(self.speed_start),
                "speed_end_kmh": ms_to_kmh(self.speed_end), "stop_time": self.stop_time,
                "control": self.controlled, "message": self.message}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def table(self) -> str:
        rows = [f"{'axle':<12}{'max |slip|':>12}  runaway"]
        rows += [f"{n:<12}{s:>12.4g}  {'yes' if r else 'no'}"
                 for n, s, r in zip(WHEELSETS, self.max_slips, self.runaways)]
        rows.append(f"speed {ms_to_kmh(self.speed_start):.2f} -> {ms_to_kmh(self.speed_end):.2f}"
                    f" km/h over {self.stop_time:g} s"
                    + (f"; stopped: {self.message}" if self.message else ""))
        return "\n".join(rows)


def summarise(rec: dict, speed_start: float, controlled: bool) -> VehicleRun:
    """:class:`VehicleRun` of a recorded run (``run_ssp_*`` result)."""
    err = rec.get("error")
    slips = np.array([np.max(np.abs(np.r_[rec[f"{ws}.slip_left"], rec[f"{ws}.slip_right"],
                                          0.0])) for ws in WHEELSETS])
    run = slips >= RUNAWAY_SLIP
    if err is not None:  # a step refused: the wheelset the message names (both engines name
        # the simulator), else the one slipping most at the last completed step
        named = [i for i, ws in enumerate(WHEELSETS) if err["message"].startswith(ws + ":")
                 or f" {ws}:" in err["message"]]
        last = [max(abs(rec[f"{ws}.slip_left"][-1]), abs(rec[f"{ws}.slip_right"][-1]))
                if len(rec["time"]) else 0.0 for ws in WHEELSETS]
        run[named[0] if named else int(np.argmax(last))] = True
    v = rec["body.v"]
    return VehicleRun(tuple(slips.tolist()), tuple(run.tolist()), speed_start,
                      float(v[-1]) if len(v) else speed_start,
                      round(float(rec["time"][-1]), 9) if len(rec["time"]) else 0.0,
                      None if err is None else err["message"].strip(), controlled, rec)


def controller_from_design(data: dict, speed: float) -> AntiSlipController:
    """The controller of the speed band that ``speed`` [m/s] lies in, from a
    ``design-antislip --json`` output ``data`` (band i acts above its lower switch speed and up
    to its upper one, as :meth:`~wheelset_model.analysis.antislip_design.SpeedSchedule.at`).

    Raises
    ------
    WheelsetError
        ``data`` has no ``controller.bands``, or a band is not a controller.
    """
    try:
        bands = data["controller"]["bands"]
    except (KeyError, TypeError):
        raise WheelsetError(["controller.bands: missing (not a 'design-antislip --json' "
                             "output)"], "controller") from None
    kmh = ms_to_kmh(speed)
    for band in bands:
        lo, hi = band.get("switch_speeds_kmh", [None, None])
        if (lo is None or kmh > lo) and (hi is None or kmh <= hi):
            return AntiSlipController.from_dict(band)
    raise WheelsetError([f"controller.bands: none covers {kmh:g} km/h"], "controller")


def run_vehicle(ssp: str | Path, stop_time: float, engine: str = "libcosim",
                progress=None) -> dict:
    """Run the package ``ssp`` to ``stop_time`` [s] on ``engine`` (``libcosim`` or ``fmpy``);
    the records of :func:`record_variables`."""
    if engine == "libcosim":
        return run_ssp_libcosim(ssp, stop_time, record_variables(), progress=progress)
    if engine == "fmpy":
        return run_ssp_fmpy(ssp, stop_time, record_variables(), progress=progress)
    raise WheelsetError([f"engine = {engine!r}: must be 'libcosim' or 'fmpy'"], "vehicle")


def wet_rail(out_dir: str | Path, controller: AntiSlipController | None, stop_time: float = 10.0,
             step: float = 1e-3, fmus: dict | None = None, engine: str = "libcosim",
             progress=None) -> VehicleRun:
    """The wet-rail scenario (:data:`SCENARIOS`): build the FMUs (unless ``fmus``), write
    ``out_dir/Vehicle.ssp``, run it, summarise."""
    out = Path(out_dir)
    fmus = fmus or build_vehicle_fmus(out / "fmus")
    system = vehicle_system(fmus, controller, "wet-rail", step, stop_time)
    ssp = write_ssp(system, out / "Vehicle.ssp")
    rec = run_vehicle(ssp, stop_time, engine, progress)
    return summarise(rec, kmh_to_ms(SCENARIOS["wet-rail"]["speed_kmh"]), controller is not None)
