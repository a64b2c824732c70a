"""Longitudinal dynamics of the train and the rail condition under each axle.

    m·v̇ = Σ F_i − R(v),   ẋ = v,

``F_i``: the eight wheels' adhesion forces (the wheelset FMUs' ``adhesion_force_left/right``),
R: running resistance and gradient (:meth:`~.parameters.VehicleParameters.resistance`).  The
forces are held over a communication step; v and x are advanced by classical RK4 in substeps
of at most :data:`MAX_SUBSTEP` (the resistance is smooth and the time constant m/b is
about 50 min: RK4's error is far below the round-off of a 1 ms step).  ``x`` is the leading
axle's distance from where it started; axle i is at ``x − axle_positions[i]``.
"""

from __future__ import annotations

import math

from wheelset_model.errors import WheelsetError
from wheelset_model.vehicle.parameters import AXLES, VehicleParameters, WetPatch

#: Largest RK4 substep [s].
MAX_SUBSTEP = 1e-3


class CarBody:
    """The train's speed ``v`` [m/s], the leading axle's position ``x`` [m], the time ``t``
    [s]."""

    def __init__(self, params: VehicleParameters, speed: float, patch: WetPatch | None = None):
        params.check()
        if patch is not None:
            patch.check()
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise WheelsetError([f"v = {speed!r} m/s: the start speed must be > 0"], "car body")
        self.params, self.patch = params, patch
        self.v, self.x, self.t = float(speed), 0.0, 0.0

    def acceleration(self, v: float, force: float) -> float:
        """v̇ [m/s²] at speed ``v`` [m/s] with the wheels' total force ``force`` [N]."""
        p = self.params
        return (force - p.resistance(v)) / p.mass

    def step(self, force: float, h: float) -> None:
        """Advance by ``h`` [s] with the total adhesion force ``force`` [N] held."""
        if not (math.isfinite(force) and math.isfinite(h) and h > 0):
            raise WheelsetError([f"force = {force!r} N, step = {h!r} s: must be finite, the "
                                 "step > 0"], "car body")
        n = max(1, math.ceil(h / MAX_SUBSTEP - 1e-9))
        dt = h / n
        v, x = self.v, self.x
        a = self.acceleration
        for _ in range(n):
            k1 = a(v, force)
            k2 = a(v + 0.5 * dt * k1, force)
            k3 = a(v + 0.5 * dt * k2, force)
            k4 = a(v + dt * k3, force)
            x += dt * (v + dt / 6.0 * (k1 + k2 + k3))
            v += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.v, self.x, self.t = v, x, self.t + h

    def torque_demand(self) -> float:
        """Motor torque demand per axle [N·m] now (traction characteristic and ramp)."""
        return self.params.axle_torque_demand(self.v, self.t)

    def adhesion_scales(self) -> tuple:
        """The rail condition ``adhesion_scale`` [1] under each of the four axles."""
        if self.patch is None:
            return (1.0,) * AXLES
        return tuple(self.patch.scale_at(self.x - d) for d in self.params.axle_positions)
