"""FMI 2.0 co-simulation slave: the traction drive of one bogie, two axles under the designed
anti-slip controller.

A thin adapter over :class:`wheelset_model.vehicle.drive.BogieDrive` (bundled in the FMU's
resources): inputs the speed, the torque demand per axle and each axle's slip and drive-side
wheel displacement; outputs the coupling torque to each axle (the wheelsets'
``torque_excitation``) and the motor torques.  Exact zero-order hold of the linear drive lines
over each communication step.  Gains 0 (the defaults): the open loop, motor torque = demand.
"""

import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:  # the bundled wheelset_model comes first
    sys.path.insert(0, _HERE)

from wheelset_model.fmu.table_slave import TableSlave, table_units  # noqa: E402
from wheelset_model.vehicle.fmu_variables import (DRIVE_DEPENDENCIES, DRIVE_INPUTS,  # noqa: E402
                                                  DRIVE_OUTPUTS, DRIVE_PARAMETERS, drive_of)


class BogieDrive(TableSlave):
    """Two motors and flexible couplings with the anti-slip controller, one bogie."""

    author = "wheelset developers"
    description = ("Traction drive of one bogie: two axle drive lines with the designed "
                   "anti-slip controller (tachometer speed and wheel acceleration feedback)")
    PARAMETERS, INPUTS, OUTPUTS = DRIVE_PARAMETERS, DRIVE_INPUTS, DRIVE_OUTPUTS
    UNITS = table_units(DRIVE_PARAMETERS, DRIVE_INPUTS, DRIVE_OUTPUTS)
    DEPENDENCIES = DRIVE_DEPENDENCIES

    def make(self, values):
        return drive_of(values)

    def _inputs(self, drive):
        u = self._u
        return drive.inputs((u["slip_a"], u["slip_b"]),
                            (u["wheel_longitudinal_a"], u["wheel_longitudinal_b"]),
                            u["v"], u["torque_demand"])

    def output(self, drive, name):
        u = self._inputs(drive)
        values = drive.motor_torques(u) if name.startswith("motor") else drive.torques(u)
        return float(values[0 if name.endswith("_a") else 1])

    def refused(self):
        bad = [f"{k} = {x!r}" for k, x in self._u.items() if x != x or abs(x) == float("inf")]
        if bad or not self._u["v"] > 0:
            return f"{', '.join(bad) or 'v <= 0'}: inputs must be finite, v > 0"
        return None

    def advance(self, drive, step_size):
        drive.step(self._inputs(drive), step_size)
