"""Design of the anti-slip controller on a grid of operating points (s0, v).

Method: a fixed-structure controller (:class:`~.drive_loop.AntiSlipController`, twelve
parameters) tuned by direct search (Nelder–Mead on the logarithms of the parameters) for the
largest worst-case score over the grid (:meth:`~.antislip.LoopPoint.score`: damping, margins
and bending modes against their requirements), started from values computed from the model:

* K_Ω: 2.5 times the largest negative adhesion damping 2·N0·r²·(−μ')/v on the grid (eq 27):
  the slip pole is stable for K_Ω above it, 2.5 leaves more than 6 dB of gain reduction;
* K_a: the torsion branch's first-order pole shift −K(jω_t)·R_t (R_t the torsion mode's
  residue from the motor torque to the wheel speed) that lifts the least damped torsion
  mode to ζ = 0.06;
* ω_n: between the highest bending and the lowest torsion frequency below 400 Hz;
* τ_a = 2/ω_t (the acceleration branch rolls off below the torsion ω_t), the lead's zero
  at 1.2/ω_t and its pole a factor 3 higher (it gives back the phase τ_a takes);
* ω_h: the first longitudinal bending mode above the torsion (163 Hz), a shallow notch
  (ζ_hz = 0.25, ζ_hp = 0.5): the lead raises the branch's gain there.

The controller acts where the adhesion slope at the set point is below ``slope_on``
(:class:`Activation`): the rising branch of μ(s) damps the slip and torsion modes by itself,
and there the large creep damping couples the longitudinal bending mode to the drive, which
the controller would take damping from.  ``slope_on`` lies between the largest slope where
the open loop misses the damping requirement and the next larger one on the grid.

The gains are scheduled by speed (:class:`SpeedSchedule`): the grid speeds are split into
bands and each band's controller is designed on that band's points alone (one set for all
speeds cannot hold the margins at the corner s0 = max, v = min and the bending modes reached
at higher speeds at once, docs/control.md).  Each band's design runs in rounds: tuned on a
subset of its active points, checked on all of them, the failing ones added.  The final check
uses the full closed loop, eigenvectors for the mode kinds and the margins at the loop's exact
crossings; the search's score takes its poles from the modally reduced plant
(:mod:`~.loop_reduction`) and runs on every core (:class:`~.score_pool.ScorePool`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

import numpy as np

from wheelset_model.rail.adhesion import AdhesionLaw, adhesion_slope
from wheelset_model.units import kmh_to_ms, ms_to_kmh
from wheelset_model.analysis.antislip import LoopPoint, PointResult, Requirements
from wheelset_model.analysis.drive_loop import TWO_PI, AntiSlipController, DriveParameters
from wheelset_model.analysis.loop_check import energy_operators
from wheelset_model.analysis.score_pool import ScorePool, build_points

#: Bounds of the notch dampings in the search [1].
_ZETA_BOUNDS = {"notch_zero_damping": (1e-3, 1.0), "notch_pole_damping": (0.06, 1.5),
                "high_notch_zero_damping": (1e-3, 1.0), "high_notch_pole_damping": (0.06, 1.5)}
_NAMES = ("speed_gain", "speed_filter", "inertia_gain", "torsion_filter", "notch_frequency",
          "notch_zero_damping", "notch_pole_damping", "lead_zero", "lead_pole",
          "high_notch_frequency", "high_notch_zero_damping", "high_notch_pole_damping")


@dataclass(frozen=True)
class Activation:
    """The controller acts where dμ/ds(s0, v) < ``slope_on`` [1] (adhesion ``law``)."""

    slope_on: float
    law: AdhesionLaw

    def active(self, slip: float, speed: float) -> bool:
        return bool(adhesion_slope(slip, speed, self.law) < self.slope_on)

    def to_dict(self) -> dict:
        return {"rule": "active where the adhesion slope dmu/ds(s0, v) < slope_on",
                "slope_on": float(self.slope_on) if np.isfinite(self.slope_on) else None}


@dataclass(frozen=True)
class SpeedSchedule:
    """Gain scheduling with the speed: ``controllers[i]`` acts up to ``edges[i]`` [m/s], the
    last one above ``edges[-1]``; ``bands``: the grid speeds [m/s] each was designed on."""

    controllers: tuple
    edges: tuple
    bands: tuple

    def at(self, speed: float) -> AntiSlipController:
        """The controller for speed [m/s]."""
        return self.controllers[int(np.searchsorted(self.edges, speed))]

    def to_list(self) -> list:
        return [{"speed_kmh": [ms_to_kmh(min(b)), ms_to_kmh(max(b))],
                 "switch_speeds_kmh": [ms_to_kmh(e) if e is not None else None for e in
                                       ((self.edges[i - 1] if i else None),
                                        (self.edges[i] if i < len(self.edges) else None))],
                 **c.to_dict()} for i, (c, b) in enumerate(zip(self.controllers, self.bands))]


def speed_bands(speeds, n: int) -> SpeedSchedule:
    """``n`` bands of consecutive grid speeds [m/s] (as equal in count as possible), switching
    halfway between the bands' neighbouring speeds; controllers still unset (None)."""
    v = np.unique(np.asarray(speeds, float))
    groups = [g for g in np.array_split(v, max(1, min(int(n), len(v)))) if len(g)]
    edges = tuple(float(0.5 * (a[-1] + b[0])) for a, b in zip(groups[:-1], groups[1:]))
    return SpeedSchedule((None,) * len(groups), edges, tuple(tuple(map(float, g)) for g in groups))


@dataclass(frozen=True)
class AntiSlipDesign:
    """A designed (speed-scheduled) controller and its check on every grid point."""

    schedule: SpeedSchedule
    activation: Activation
    drive: DriveParameters
    requirements: Requirements
    points: tuple[PointResult, ...]
    rounds: int

    @property
    def controller(self) -> AntiSlipController:
        """The lowest speed band's controller (the band of the corner s0 = max, v = min)."""
        return self.schedule.controllers[0]

    @property
    def worst(self) -> PointResult:
        return min(self.points, key=lambda p: p.worst_damping)

    @property
    def gain_margin_db(self) -> float:
        return min((p.gain_margin_db for p in self.points if p.active), default=np.inf)

    @property
    def phase_margin_deg(self) -> float:
        return min((p.phase_margin_deg for p in self.points if p.active), default=np.inf)

    @property
    def bending_change(self) -> float:
        return min(p.bending_change for p in self.points)

    @property
    def meets_requirements(self) -> bool:
        return all(p.meets(self.requirements) for p in self.points)

    def controller_at(self, slip: float, speed: float) -> AntiSlipController | None:
        """The controller at (s0 [1], v [m/s]); None where it is inactive."""
        return self.schedule.at(speed) if self.activation.active(slip, speed) else None

    def to_dict(self, points: bool = False) -> dict:
        w = self.worst
        bend = min(self.points, key=lambda p: p.bending_change)
        d = {"controller": {**self.controller.to_dict(),
                            "schedule": "by speed: the parameters above are the lowest band's; "
                                        "bands lists every band's",
                            "bands": self.schedule.to_list(),
                            "activation": self.activation.to_dict(),
                            "drive": self.drive.to_dict()},
             "worst_damping": w.worst_damping,
             "worst_point": {"s0": w.slip, "speed_kmh": ms_to_kmh(w.speed)},
             "gain_margin_db": _num(self.gain_margin_db),
             "phase_margin_deg": _num(self.phase_margin_deg),
             "worst_mode": w.worst_mode,
             "requirements_met": self.meets_requirements,
             "stable_everywhere": all(p.stable for p in self.points),
             "bending": {"modes": sorted({n.split(" bending")[0] + " bending"
                                          for p in self.points for n, _, _ in p.bending}),
                         "worst_change": bend.bending_change,
                         "worst_point": {"s0": bend.slip, "speed_kmh": ms_to_kmh(bend.speed)},
                         "at_worst_point": [{"mode": n, "open_loop_damping": o,
                                             "closed_loop_damping": c}
                                            for n, o, c in bend.bending]},
             "grid": {"s0": sorted({p.slip for p in self.points}),
                      "speed_kmh": sorted({ms_to_kmh(p.speed) for p in self.points}),
                      "active_points": sum(p.active for p in self.points)},
             "design_rounds": self.rounds}
        if points:
            d["points"] = [p.to_dict() for p in self.points]
        return d

    def to_json(self, points: bool = False) -> str:
        return json.dumps(self.to_dict(points), indent=2)

    def table(self) -> str:
        d = self.to_dict()
        lines = [f"controller: {d['controller']['structure']}, scheduled by speed"]
        for band, c in zip(d["controller"]["bands"], self.schedule.controllers):
            lo, hi = band["speed_kmh"]
            lines += [f"  band {lo:.1f} … {hi:.1f} km/h:",
                      f"    K_speed = {c.speed_gain:.4g} N·m·s/rad, tau_speed = "
                      f"{c.speed_filter:.4g} s; K_accel = {c.inertia_gain:.4g} kg·m², "
                      f"tau_accel = {c.torsion_filter:.4g} s",
                      f"    notch {c.notch_frequency / TWO_PI:.2f} Hz, zeta_z = "
                      f"{c.notch_zero_damping:.4g}, zeta_p = {c.notch_pole_damping:.4g}; lead "
                      f"tau_z = {c.lead_zero:.4g} s, tau_p = {c.lead_pole:.4g} s",
                      f"    second notch {c.high_notch_frequency / TWO_PI:.2f} Hz, zeta_z = "
                      f"{c.high_notch_zero_damping:.4g}, zeta_p = {c.high_notch_pole_damping:.4g}"
                      f"; tau_sensor = {c.sensor_filter:.3g} s"]
        lines += [f"  active where dmu/ds < {self.activation.slope_on:.4g} "
                  f"({d['grid']['active_points']} of {len(self.points)} grid points)",
                  f"worst damping (slip, torsion): {d['worst_damping']:.4f} at s0 = "
                  f"{d['worst_point']['s0']:.4g}, {d['worst_point']['speed_kmh']:.1f} km/h "
                  f"({d['worst_mode']})",
                  f"gain margin {self.gain_margin_db:.2f} dB, phase margin "
                  f"{self.phase_margin_deg:.2f} deg (worst over the active points)",
                  f"bending modes ({', '.join(d['bending']['modes'])}): worst change of damping "
                  f"{self.bending_change:+.2e}",
                  f"requirements met on the whole grid: {self.meets_requirements}"]
        return "\n".join(lines)


def _num(x):
    return float(x) if np.isfinite(x) else None


def grid_points(model, slips, speeds, drive: DriveParameters, workers: int = 1):
    """:class:`LoopPoint` at every (s0 [1], v [m/s]) from :meth:`statespace_grid`, built in
    ``workers`` local processes (:func:`~.score_pool.build_points`)."""
    grid = model.statespace_grid(slips, speeds)
    energy = energy_operators(model)
    points = build_points(_loop_point, [(ss, s0, v, model, energy, drive)
                                         for s0, v, ss in grid.points()], workers)
    for p in points:  # one set of energy operators, not one sent back per point
        p.energy = energy
    return points


def _loop_point(*job) -> LoopPoint:
    """A :class:`LoopPoint` of ``job`` without its energy operators (set where it is used)."""
    p = LoopPoint(*job)
    p.energy = None
    return p


def choose_activation(points: list[LoopPoint], law: AdhesionLaw, req: Requirements):
    """:class:`Activation` just above the grid points that need the controller: ``slope_on``
    halfway between the largest slope where the open loop misses ``req.min_damping`` and the
    next larger slope on the grid (where it meets it)."""
    slopes = np.array([adhesion_slope(p.slip, p.speed, law) for p in points])
    ok = np.array([p.open_loop_damping() >= req.min_damping for p in points])
    if ok.all():
        return Activation(-np.inf, law)
    worst = slopes[~ok].max()
    above = slopes[ok & (slopes > worst)]
    return Activation(float(0.5 * (worst + above.min())) if len(above) else np.inf, law)


def initial_controller(points: list[LoopPoint], model) -> AntiSlipController:
    """Start values from the model (see the module docstring)."""
    N0, r = model.params.normal_load, model.radius[0]
    law = model.params.adhesion
    c_ad = max(2 * N0 * r * r * max(0.0, -float(adhesion_slope(p.slip, p.speed, law))) / p.speed
               for p in points)
    tors = [(m, p) for p in points for m in p.open_modes
            if m.kind == "torsion" and m.frequency_hz > 40]
    m_t, p_t = min(tors, key=lambda t: t[0].damping)
    lam, R = p_t.residues
    k = int(np.argmin(np.abs(lam - m_t.value)))
    R_speed = (p_t.speed * R[k, 0] + lam[k] * R[k, 1]) / r  # T_e -> wheel speed φ̇_L
    w_t = abs(m_t.value)
    shift = max(0.06 - m_t.damping, 0.02) * w_t
    f_t = min(m.frequency_hz for m, _ in tors)
    bending = [m for p in points for m in p.open_modes if m.kind == "bending"]
    f_b = max((m.frequency_hz for m in bending if m.frequency_hz < f_t), default=0.7 * f_t)
    f_h = min((m.frequency_hz for m in bending
               if m.plane == "longitudinal" and m.frequency_hz > f_t), default=2 * f_t)
    unit = AntiSlipController(
        speed_gain=0.0, speed_filter=5.0 / w_t, inertia_gain=1.0, torsion_filter=2.0 / w_t,
        notch_frequency=TWO_PI * (f_b + 0.3 * (f_t - f_b)), notch_zero_damping=0.03,
        notch_pole_damping=0.15, lead_zero=1.2 / w_t, lead_pole=0.4 / w_t,
        high_notch_frequency=TWO_PI * f_h, high_notch_zero_damping=0.25,
        high_notch_pole_damping=0.5)
    # |K_a-branch(jω_t)| per unit K_a, from Δs and w_L to T_e as the plant's residue sees them
    branch = abs(unit.frequency_response(np.array([w_t]), p_t.speed, r)[0, 1] / (1j * w_t)) * r
    return replace(unit, speed_gain=2.5 * max(c_ad, 1.0),
                   inertia_gain=float(shift / (branch * abs(R_speed))))


def _from_x(x, base: AntiSlipController) -> AntiSlipController:
    vals = dict(zip(_NAMES, np.exp(x)))
    for k, (lo, hi) in _ZETA_BOUNDS.items():
        vals[k] = float(np.clip(vals[k], lo, hi))
    return AntiSlipController(**{k: float(v) for k, v in vals.items()},
                              sensor_filter=base.sensor_filter)


def tune(pool, chosen, start: AntiSlipController, req: Requirements,
         max_evaluations: int = 200, restarts: int = 3) -> AntiSlipController:
    """Nelder–Mead on log-parameters maximising the worst :meth:`LoopPoint.score` over the
    points ``chosen`` (indices) of ``pool`` (:class:`~.score_pool.ScorePool`);
    ``restarts`` runs of ``max_evaluations`` each, every one from the best point so far with
    a fresh simplex (the worst-case score is not smooth; a fresh simplex escapes the
    creases a collapsed one gets stuck on)."""
    from scipy.optimize import minimize

    def cost(x):
        return -min(pool.scores(_from_x(x, start), req, chosen))

    x = np.log([getattr(start, k) for k in _NAMES])
    for _ in range(restarts):
        res = minimize(cost, x, method="Nelder-Mead",
                       options={"maxfev": max_evaluations, "xatol": 1e-4, "fatol": 1e-5,
                                "adaptive": True, "initial_simplex": _simplex(x)})
        x = res.x
    return _from_x(x, start)


def _simplex(x, step: float = 0.15):
    """A simplex around ``x``: each log-parameter moved by ``step`` (15 %)."""
    return np.vstack([x] + [x + step * e for e in np.eye(len(x))])


def design_antislip(model, slips, speeds, drive: DriveParameters = DriveParameters(),
                    req: Requirements = Requirements(), design_points: int = 7,
                    rounds: int = 3, max_evaluations: int = 300,
                    bands: int = 3, workers: int = 1, progress=None) -> AntiSlipDesign:
    """Design the controller for the grid ``slips`` [1] × ``speeds`` [m/s] of ``model``
    (a :class:`~wheelset_model.rail.linear_model.LinearWheelsetModel`) and check it there.

    Parameters
    ----------
    design_points : int
        Active grid points of a speed band the first round is tuned on (evenly picked).
    rounds : int
        Tune–check rounds per band; each adds the failing points to the tuning set and tunes
        again from the last round's optimum (three runs in the first round, one after).
    max_evaluations : int
        Objective evaluations per restart of the direct search.
    bands : int
        Speed bands of the schedule (:func:`speed_bands`), each designed on its grid points.
    workers : int
        Local processes that score and check the grid points (1: here,
        :class:`~.score_pool.ScorePool`); the design is the same whatever the number.
    progress : callable, optional
        Called with 1 as each band is done.
    """
    drive.check()
    points = grid_points(model, slips, speeds, drive, workers)
    act = choose_activation(points, model.params.adhesion, req)
    sched = speed_bands(speeds, bands)
    band_of = [int(np.searchsorted(sched.edges, p.speed)) for p in points]
    controllers, n_round = [], 0
    with ScorePool(points, workers) as pool:
        for k in range(len(sched.bands)):
            band = [i for i, b in enumerate(band_of) if b == k]
            active = [i for i in band if act.active(points[i].slip, points[i].speed)]
            c, n = _design_band(pool, active, band, model, req, design_points, rounds,
                                max_evaluations)
            controllers.append(c)
            n_round = max(n_round, n)
            if progress is not None:
                progress(1)
        sched = replace(sched, controllers=tuple(controllers))
        results = tuple(pool.checks(
            [(i, sched.controllers[b] if act.active(p.slip, p.speed) else None)
             for i, (p, b) in enumerate(zip(points, band_of))]))
    return AntiSlipDesign(sched, act, drive, req, results, n_round)


def _design_band(pool, active, band, model, req, design_points, rounds, max_evaluations):
    """``(controller, rounds used)`` tuned on the ``active`` points (indices into ``pool``)
    of one speed band (from :func:`initial_controller`; untuned where none is active)."""
    controller = initial_controller([pool.points[i] for i in (active or band)], model)
    n_round = 0
    if active:
        idx = np.unique(np.linspace(0, len(active) - 1, min(design_points, len(active))).astype(int))
        chosen = [active[i] for i in idx]
        for n_round in range(1, rounds + 1):  # a later round starts from an optimum: one run
            controller = tune(pool, chosen, controller, req, max_evaluations,
                              restarts=3 if n_round == 1 else 1)
            scores = sorted(zip(pool.scores(controller, req, active), active))
            failing = [i for s, i in scores if s < 0 and i not in chosen]
            if not failing:
                break
            chosen += failing[:4]
    return controller, n_round


def default_grid(s0_range=(0.001, 0.03), speed_range_kmh=(10.0, 200.0), n_slip: int = 12,
                 n_speed: int = 12):
    """``(slips [1], speeds [m/s])`` evenly spaced over the ranges (speeds given in km/h)."""
    return (np.linspace(*s0_range, n_slip),
            kmh_to_ms(np.linspace(*speed_range_kmh, n_speed)))


def fmu_linear_model(model_file=None, preset: str = "full"):
    """The :class:`~wheelset_model.rail.linear_model.LinearWheelsetModel` that WheelsetRail.fmu
    builds from its default variables (``modes``, ``N0``, ``rho_ad``, Rayleigh factors,
    ``torque_position``) for ``preset``: what the design and the co-simulation share."""
    from wheelset_model.fmu.interface import build_simulation, defaults

    if model_file is None:
        return build_simulation({**defaults(), "preset": preset}).model
    from wheelset_model.axle.assembly import assemble
    from wheelset_model.rail.linear_model import LinearWheelsetModel
    from wheelset_model.axle.modelfile import load_model
    from wheelset_model.rail.terms import rail_preset

    v = defaults()
    params = rail_preset(preset, normal_load=v["N0"], rho=v["rho_ad"],
                         rayleigh_a=v["rayleigh_a"], rayleigh_b=v["rayleigh_b"])
    return LinearWheelsetModel(assemble(load_model(model_file)), params, modes=v["modes"],
                               alpha=v["alpha"], beta=v["beta"],
                               torque_position=v["torque_position"])
