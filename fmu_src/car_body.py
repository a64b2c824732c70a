"""FMI 2.0 co-simulation slave: the train's longitudinal dynamics and the rail under its axles.

A thin adapter over :class:`wheelset_model.vehicle.body.CarBody` (bundled in the FMU's
resources): inputs the eight wheels' adhesion forces, outputs the speed (every wheelset's and
drive's ``v``), the leading axle's position, the torque demand per axle of the traction
characteristic and the rail condition ``adhesion_scale_i`` under each axle (a wet patch).
"""

import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:  # the bundled wheelset_model comes first
    sys.path.insert(0, _HERE)

from wheelset_model.fmu.table_slave import TableSlave, table_units  # noqa: E402
from wheelset_model.vehicle.fmu_variables import BODY_INPUTS, BODY_OUTPUTS, BODY_PARAMETERS, body_of  # noqa: E402


class CarBody(TableSlave):
    """Train mass, running resistance (Davis), gradient, traction characteristic, wet patch."""

    author = "wheelset developers"
    description = ("Longitudinal dynamics of a train hauled by a four-axle locomotive: speed "
                   "from the adhesion forces, torque demand per axle, rail condition per axle")
    PARAMETERS, INPUTS, OUTPUTS = BODY_PARAMETERS, BODY_INPUTS, BODY_OUTPUTS
    UNITS = table_units(BODY_PARAMETERS, BODY_INPUTS, BODY_OUTPUTS)
    DEPENDENCIES = {n: () for n in BODY_OUTPUTS}  # every output follows from the state

    def make(self, values):
        return body_of(values)

    def output(self, body, name):
        if name == "v":
            return body.v
        if name == "position":
            return body.x
        if name == "torque_demand":
            return body.torque_demand()
        return body.adhesion_scales()[int(name[-1]) - 1]  # adhesion_scale_1 ... _4

    def advance(self, body, step_size):
        body.step(sum(self._u.values()), step_size)
