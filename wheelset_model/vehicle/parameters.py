"""Parameters of the vehicle example: a four-axle electric locomotive (Bo'Bo') hauling a train,
a wet-rail patch, and the traction characteristic.

Sources of the defaults (``docs/vehicle.md`` has the derivations):

* tractive effort 300 kN up to the speed where 6.4 MW is reached, then constant power: the
  published figures of the Siemens Vectron AC locomotive (Siemens Mobility data sheet, 6.4 MW,
  300 kN starting tractive effort);
* mass: the locomotive's weight on its eight wheels is the wheelset model's static wheel load
  N0 = 100 kN, so 8·N0/g = 81.6 t (a Vectron weighs 80–90 t); trailing train 400 t;
* running resistance: W. J. Davis, *The tractive resistance of electric locomotives and cars*,
  General Electric Review 29 (1926) 685–708, ``R = 1.3 + 29/w + b·V + C·A·V²/(w·n)`` [lbf per
  short ton], w tons per axle, n axles, V [mph], A [ft²]; b = 0.03, C = 0.0024 for the
  locomotive, b = 0.03, C = 0.00034 for trailing passenger cars; converted to SI;
* axle positions: bogie centres 9.9 m apart, 3.0 m axle base in each bogie (a typical Bo'Bo'
  locomotive, assumed);
* the drive: :class:`~wheelset_model.analysis.drive_loop.DriveParameters` per axle (the motor
  inertia referred to the axle, e.g. a 0.8 kg·m² rotor through a 1 : 5 gear).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wheelset_model.errors import Checked

#: Standard gravity [m/s²].
GRAVITY = 9.80665
#: Axles of the vehicle example.
AXLES = 4
_LBF = 4.4482216152605  # N per pound-force
_MPH = 0.44704          # m/s per mph
_SHORT_TON = 907.18474  # kg


def davis_coefficients(mass: float, axles: int, area_ft2: float, b: float, C: float):
    """``(a [N], b [N·s/m], c [N·s²/m²])`` of ``R = a + b·v + c·v²`` from Davis's formula
    (module docstring) for a vehicle of ``mass`` [kg] on ``axles`` axles with frontal area
    ``area_ft2`` [ft²] and Davis's constants ``b`` [lbf/(short ton·mph)], ``C``."""
    tons = mass / _SHORT_TON
    w = tons / axles
    a = (1.3 + 29.0 / w) * tons * _LBF
    return a, b * tons * _LBF / _MPH, C * area_ft2 / (w * axles) * tons * _LBF / _MPH ** 2


def _default_resistance():
    loco = davis_coefficients(8 * 1.0e5 / GRAVITY, 4, 110.0, 0.03, 0.0024)
    car = davis_coefficients(50.0e3, 4, 120.0, 0.03, 0.00034)  # each of eight 50 t cars
    return tuple(x + 8 * y for x, y in zip(loco, car))


_A, _B, _C = _default_resistance()


@dataclass(frozen=True)
class VehicleParameters(Checked):
    """The train's longitudinal dynamics and traction characteristic (SI).

    Attributes
    ----------
    locomotive_mass : float
        [kg], > 0: the four wheelsets' static load (8·N0/g for N0 = 100 kN).
    trailing_mass : float
        [kg], >= 0: the train behind it (accelerated with it, no powered axles).
    resistance_a, resistance_b, resistance_c : float
        Running resistance ``a + b·v + c·v²`` [N, N·s/m, N·s²/m²], >= 0 (Davis, module).
    gradient : float
        Rise over run [1] (+ uphill), |gradient| < 0.1.
    tractive_effort : float
        Largest tractive effort at the rails of the four axles [N], > 0.
    power : float
        Traction power at the rails [W], > 0: above ``power / tractive_effort`` the effort is
        ``power / v``.
    wheel_radius : float
        Rolling radius [m], > 0 (the wheelset FMU's).
    axle_positions : tuple of 4 floats
        Distance of each axle behind the leading one [m], the first 0, increasing.
    demand_ramp_time : float
        The torque demand rises linearly from 0 over this time [s] from t = 0 (the driver
        notching up), >= 0 (0: the full demand at once).
    """

    _check_context = "vehicle parameters"

    locomotive_mass: float = 8 * 1.0e5 / GRAVITY
    trailing_mass: float = 400.0e3
    resistance_a: float = _A
    resistance_b: float = _B
    resistance_c: float = _C
    gradient: float = 0.0
    tractive_effort: float = 300.0e3
    power: float = 6.4e6
    wheel_radius: float = 0.5
    axle_positions: tuple = (0.0, 3.0, 9.9, 12.9)
    demand_ramp_time: float = 1.0

    def validate(self) -> list[str]:
        p = []
        for name, lo, strict in (("locomotive_mass", 0, True), ("trailing_mass", 0, False),
                                 ("resistance_a", 0, False), ("resistance_b", 0, False),
                                 ("resistance_c", 0, False), ("tractive_effort", 0, True),
                                 ("power", 0, True), ("wheel_radius", 0, True),
                                 ("demand_ramp_time", 0, False)):
            x = getattr(self, name)
            ok = isinstance(x, (int, float)) and math.isfinite(x) and (x > lo if strict else x >= lo)
            if not ok:
                p.append(f"{name} = {x!r}: must be a finite number {'>' if strict else '>='} {lo}")
        g = self.gradient
        if not (isinstance(g, (int, float)) and math.isfinite(g) and abs(g) < 0.1):
            p.append(f"gradient = {g!r}: must be a number with |gradient| < 0.1 (rise over run)")
        pos = self.axle_positions
        if not (len(pos) == AXLES and pos[0] == 0.0
                and all(math.isfinite(b) and b > a for a, b in zip(pos, pos[1:]))):
            p.append(f"axle_positions = {pos!r}: must be {AXLES} increasing distances [m] "
                     "behind the leading axle, the first 0")
        return p

    @property
    def mass(self) -> float:
        """Accelerated mass [kg]."""
        return self.locomotive_mass + self.trailing_mass

    def tractive_effort_at(self, speed: float) -> float:
        """The traction characteristic [N] at ``speed`` [m/s]: ``min(F_max, P/v)``."""
        return min(self.tractive_effort, self.power / max(speed, 1e-9))

    def axle_torque_demand(self, speed: float, time: float = math.inf) -> float:
        """Motor torque demand per axle referred to the axle [N·m] at ``speed`` [m/s] and
        ``time`` [s] (the ramp of ``demand_ramp_time``)."""
        ramp = 1.0 if time >= self.demand_ramp_time else time / self.demand_ramp_time
        return ramp * self.tractive_effort_at(speed) * self.wheel_radius / AXLES

    def resistance(self, speed: float) -> float:
        """Running resistance plus the gradient's force [N] at ``speed`` [m/s] (>= 0)."""
        v = abs(speed)
        return (self.resistance_a + self.resistance_b * v + self.resistance_c * v * v
                + self.mass * GRAVITY * self.gradient / math.sqrt(1.0 + self.gradient ** 2))


@dataclass(frozen=True)
class WetPatch(Checked):
    """A stretch of low adhesion: ``adhesion_scale`` = ``scale`` on ``[start, start + length)``
    [m] of track (measured from where the leading axle starts), 1 elsewhere."""

    _check_context = "wet patch"

    start: float = 5.0
    length: float = 500.0
    scale: float = 0.4

    def validate(self) -> list[str]:
        p = []
        if not (math.isfinite(self.start) and self.start >= 0):
            p.append(f"patch_start = {self.start!r} m: must be >= 0")
        if not (math.isfinite(self.length) and self.length > 0):
            p.append(f"patch_length = {self.length!r} m: must be > 0")
        if not (math.isfinite(self.scale) and 0 < self.scale <= 1.5):
            p.append(f"patch_scale = {self.scale!r}: the adhesion_scale on the patch must be in "
                     "(0, 1.5]")
        return p

    def scale_at(self, position: float) -> float:
        """adhesion_scale [1] of the rail at ``position`` [m]."""
        return self.scale if self.start <= position < self.start + self.length else 1.0
