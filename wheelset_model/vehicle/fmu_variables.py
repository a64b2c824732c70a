"""Variables of the vehicle example's two small FMUs (the car body and the bogie drive) and the
library objects they are thin adapters over.

Tables: name -> (start, unit, description).  The slaves in ``examples/vehicle/`` register
exactly these; the SSP writer (:mod:`.ssp`) takes their causality and units from here too.
"""

from __future__ import annotations

import math

from wheelset_model.analysis.drive_loop import AntiSlipController, DriveParameters
from wheelset_model.errors import WheelsetError
from wheelset_model.units import kmh_to_ms
from wheelset_model.vehicle.body import CarBody
from wheelset_model.vehicle.drive import BogieDrive
from wheelset_model.vehicle.parameters import AXLES, VehicleParameters, WetPatch

_VP, _PATCH = VehicleParameters(), WetPatch()

BODY_PARAMETERS = {
    "locomotive_mass": (_VP.locomotive_mass, "kg", "locomotive mass (the wheelsets' static load)"),
    "trailing_mass": (_VP.trailing_mass, "kg", "mass of the hauled train"),
    "resistance_a": (_VP.resistance_a, "N", "running resistance a of a + b v + c v^2 (Davis)"),
    "resistance_b": (_VP.resistance_b, "N.s/m", "running resistance b"),
    "resistance_c": (_VP.resistance_c, "N.s2/m2", "running resistance c"),
    "gradient": (_VP.gradient, "1", "rise over run, + uphill, |gradient| < 0.1"),
    "tractive_effort": (_VP.tractive_effort, "N", "largest tractive effort of the four axles"),
    "power": (_VP.power, "W", "traction power at the rails"),
    "wheel_radius": (_VP.wheel_radius, "m", "rolling radius"),
    **{f"axle_position_{i + 1}": (_VP.axle_positions[i], "m",
                                  f"distance of axle {i + 1} behind the leading axle")
       for i in range(1, AXLES)},
    "demand_ramp_time": (_VP.demand_ramp_time, "s", "the torque demand rises from 0 over this "
                         "time, >= 0"),
    "speed_start": (kmh_to_ms(20.0), "m/s", "speed at t = 0, > 0"),
    "patch_start": (_PATCH.start, "m", "where the low-adhesion patch begins, from the leading "
                    "axle's start position"),
    "patch_length": (_PATCH.length, "m", "length of the patch, > 0"),
    "patch_scale": (_PATCH.scale, "1", "adhesion_scale on the patch, in (0, 1.5]"),
}
BODY_INPUTS = {f"adhesion_force_{i + 1}_{side}": (0.0, "N", f"adhesion force of axle {i + 1}, "
                                                  f"{side} wheel")
               for i in range(AXLES) for side in ("left", "right")}
BODY_OUTPUTS = {
    "v": (kmh_to_ms(20.0), "m/s", "train speed"),
    "position": (0.0, "m", "leading axle's distance from its start position"),
    "torque_demand": (0.0, "N.m", "motor torque demand per axle (traction characteristic)"),
    **{f"adhesion_scale_{i + 1}": (1.0, "1", f"rail condition under axle {i + 1}")
       for i in range(AXLES)},
}

DRIVE_PARAMETERS = {
    "J_m": (20.0, "kg.m2", "motor rotor inertia referred to the axle, > 0"),
    "k_c": (1.0e6, "N.m", "coupling torsional stiffness [N.m/rad], > 0"),
    "zeta_c": (0.5, "1", "coupling damping ratio, >= 0"),
    "r": (0.5, "m", "rolling radius, > 0"),
    "K_speed": (0.0, "N.m.s", "slip-speed gain K_Omega [N.m.s/rad], >= 0 (0: no control)"),
    "tau_speed": (7.5e-3, "s", "slip-speed filter, > 0"),
    "K_accel": (0.0, "kg.m2", "wheel-acceleration gain, >= 0 (0: no control)"),
    "tau_accel": (1.4e-3, "s", "acceleration filter, > 0"),
    "omega_notch": (400.0, "rad/s", "notch frequency, > 0"),
    "zeta_notch_zero": (0.08, "1", "notch zero damping, >= 0"),
    "zeta_notch_pole": (0.2, "1", "notch pole damping, > 0"),
    "tau_sensor": (5.0e-4, "s", "tachometer filter, > 0"),
    "omega_notch2": (1000.0, "rad/s", "second notch frequency, > 0"),
    "zeta_notch2_zero": (0.5, "1", "second notch zero damping, >= 0"),
    "zeta_notch2_pole": (0.5, "1", "second notch pole damping, > 0"),
    "tau_lead_zero": (1.0e-3, "s", "lead zero of the acceleration branch, > 0"),
    "tau_lead_pole": (1.0e-3, "s", "lead pole of the acceleration branch, > 0"),
}
DRIVE_INPUTS = {
    "v": (kmh_to_ms(20.0), "m/s", "train speed, > 0"),
    "torque_demand": (0.0, "N.m", "motor torque demand per axle"),
    **{f"{q}_{a}": (0.0, u, f"{text} of axle {a}") for a in ("a", "b") for q, u, text in (
        ("slip", "1", "slip of the drive-side wheel"),
        ("wheel_longitudinal", "m", "longitudinal displacement of the drive-side wheel centre"))},
}
DRIVE_OUTPUTS = {
    **{f"torque_{a}": (0.0, "N.m", f"coupling torque to axle {a}") for a in ("a", "b")},
    **{f"motor_torque_{a}": (0.0, "N.m", f"electrical torque of motor {a}") for a in ("a", "b")},
}
#: Output -> inputs with direct feed-through (the coupling's damping on the wheel speed; the
#: motor torque also through the controller's feed-through).
DRIVE_DEPENDENCIES = {f"{q}_{a}": ("v", f"slip_{a}", f"wheel_longitudinal_{a}", "torque_demand")
                      for q in ("torque", "motor_torque") for a in ("a", "b")}


def body_of(values: dict) -> CarBody:
    """The :class:`~.body.CarBody` of the car body FMU's parameter ``values`` (SI).

    Raises
    ------
    WheelsetError
        Naming every bad value and its allowed range.
    """
    _finite(values, BODY_PARAMETERS, "car body")
    params = VehicleParameters(**{k: values[k] for k in (
        "locomotive_mass", "trailing_mass", "resistance_a", "resistance_b", "resistance_c",
        "gradient", "tractive_effort", "power", "wheel_radius", "demand_ramp_time")},
        axle_positions=(0.0,) + tuple(values[f"axle_position_{i + 1}"] for i in range(1, AXLES)))
    patch = WetPatch(values["patch_start"], values["patch_length"], values["patch_scale"])
    return CarBody(params, values["speed_start"], patch)


#: The drive FMU's controller parameters -> the AntiSlipController fields they set.
CONTROLLER_PARAMETERS = {
    "K_speed": "speed_gain", "tau_speed": "speed_filter", "K_accel": "inertia_gain",
    "tau_accel": "torsion_filter", "omega_notch": "notch_frequency",
    "zeta_notch_zero": "notch_zero_damping", "zeta_notch_pole": "notch_pole_damping",
    "tau_sensor": "sensor_filter", "tau_lead_zero": "lead_zero", "tau_lead_pole": "lead_pole",
    "omega_notch2": "high_notch_frequency", "zeta_notch2_zero": "high_notch_zero_damping",
    "zeta_notch2_pole": "high_notch_pole_damping"}


def controller_of(values: dict) -> AntiSlipController:
    """The :class:`AntiSlipController` of the bogie drive FMU's parameter ``values``."""
    return AntiSlipController(**{f: values[k] for k, f in CONTROLLER_PARAMETERS.items()})


def controller_values(c: AntiSlipController) -> dict:
    """Inverse of :func:`controller_of`: the drive FMU's controller parameters of ``c``."""
    return {k: getattr(c, f) for k, f in CONTROLLER_PARAMETERS.items()}


def drive_of(values: dict) -> BogieDrive:
    """The :class:`~.drive.BogieDrive` of the bogie drive FMU's parameter ``values`` (SI).

    Raises
    ------
    WheelsetError
        Naming every bad value and its allowed range.
    """
    _finite(values, DRIVE_PARAMETERS, "bogie drive")
    drive = DriveParameters(values["J_m"], values["k_c"], values["zeta_c"])
    controller = controller_of(values)
    names = {**{f: k for k, f in CONTROLLER_PARAMETERS.items()},
             "motor_inertia": "J_m", "coupling_stiffness": "k_c",
             "coupling_damping_ratio": "zeta_c"}
    problems = [_renamed(p, names) for p in drive.validate() + controller.validate()]
    if not values["r"] > 0:
        problems.append(f"r = {values['r']!r} m: must be > 0")
    if problems:  # named as the FMU names them
        raise WheelsetError(problems, "bogie drive")
    return BogieDrive(drive, controller, values["r"])


def _renamed(problem: str, names: dict) -> str:
    field, _, rest = problem.partition(" = ")
    return f"{names.get(field, field)} = {rest}" if rest else problem


def _finite(values: dict, table: dict, context: str) -> None:
    bad = [f"{k} = {values.get(k)!r}: must be a finite number" for k in table
           if not (isinstance(values.get(k), (int, float)) and math.isfinite(values[k]))]
    if bad:
        raise WheelsetError(bad, context)
