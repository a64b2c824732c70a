"""The anti-slip loop at the operating points of a grid: requirements, one point's check, and
the check of a (scheduled) controller over the whole grid.

The requirements (:class:`Requirements`): closed loop stable; the slip pole and every mode
that is not a bending mode below 400 Hz (torsion of the axle and of the drive line, slip,
filters) with damping ratio ζ ≥ 0.05; bending modes (which the drive reaches only through
the contact, weakly) not less damped than in open loop; loop margins ≥ 6 dB and 30°.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgeev

from wheelset_model.units import ms_to_kmh
from wheelset_model.analysis.drive_loop import AntiSlipController, DriveParameters, LoopPlant
from wheelset_model.analysis.loop_check import (damping_ratio, exact_margins, loop_frequencies,
                                                PASSIVE_KINDS, loop_modes, loop_response,
                                                match_bending,
                                                sampled_margins)
from wheelset_model.analysis.loop_reduction import reduce_plant


#: The design aims this much (relative) above each requirement, so that the check on the
#: grid points it was not tuned on still passes.
DESIGN_ROOM = 0.03

#: The design score counts a loss of bending damping beyond half the tolerance (the room the
#: design keeps for the grid points it was not tuned on) in units of this [1]: a loss of one
#: tolerance (1e-6) weighs as much as 5 % of the damping requirement.
BENDING_SCALE = 1e-5


@dataclass(frozen=True)
class Requirements:
    """What the loop has to meet at every grid point.

    Attributes
    ----------
    min_damping : float
        ζ of the slip pole and of every non-bending mode below 400 Hz [1].
    gain_margin_db, phase_margin_deg : float
        Loop margins [dB], [deg].
    bending_tolerance : float
        Allowed loss of damping ratio of a bending mode against the open loop [1]; 1e-6
        absorbs round-off of the eigen-solutions.
    """

    min_damping: float = 0.05
    gain_margin_db: float = 6.0
    phase_margin_deg: float = 30.0
    bending_tolerance: float = 1e-6


@dataclass(frozen=True)
class PointResult:
    """The loop at one operating point (s0 [1], v [m/s]).

    ``worst_mode``/``worst_damping``: the least damped mode that has to meet ``min_damping``;
    ``bending``: ``(name, ζ open loop, ζ closed loop)`` per bending mode below 400 Hz;
    margins are ``inf`` where the controller is inactive (no loop).
    """

    slip: float
    speed: float
    active: bool
    stable: bool
    worst_damping: float
    worst_mode: str
    bending: tuple
    gain_margin_db: float
    phase_margin_deg: float

    @property
    def bending_change(self) -> float:
        """Smallest ζ_closed − ζ_open over the bending modes [1] (0 without any)."""
        return min((c - o for _, o, c in self.bending), default=0.0)

    def meets(self, req: Requirements) -> bool:
        return (self.stable and self.worst_damping >= req.min_damping
                and self.bending_change >= -req.bending_tolerance
                and self.gain_margin_db >= req.gain_margin_db
                and self.phase_margin_deg >= req.phase_margin_deg)

    def to_dict(self) -> dict:
        def num(x):
            return float(x) if np.isfinite(x) else None

        return {"s0": self.slip, "speed_kmh": ms_to_kmh(self.speed), "active": self.active,
                "stable": self.stable, "worst_damping": self.worst_damping,
                "worst_mode": self.worst_mode, "gain_margin_db": num(self.gain_margin_db),
                "phase_margin_deg": num(self.phase_margin_deg),
                "bending_change": self.bending_change,
                "bending": [{"mode": n, "open_loop_damping": o, "closed_loop_damping": c}
                            for n, o, c in self.bending]}


def _log_grid() -> np.ndarray:
    """The frequency grid every point's grid contains (:func:`loop_frequencies` without
    refinements) [rad/s]."""
    return loop_frequencies(np.empty(0))


class Candidate:
    """A controller made ready to be scored at many points of one model (one evaluation of
    the design's search): its matrices' speed-independent part and its tachometer feedback
    H(jω) on the common log grid and on the refinements of ``points``, each computed once
    (one call on all the frequencies).

    Parameters
    ----------
    controller : AntiSlipController
    radius : float
        Rolling radius [m] of the model the points belong to.
    points : sequence of LoopPoint, optional
        The points it will be scored at (others compute their refinements' H when scored).
    """

    def __init__(self, controller: AntiSlipController, radius: float, points=()):
        self.controller = controller
        A, B0, C, D = controller.matrices(0.0, radius)
        self._matrices = (A, B0, C, D)
        self._dB = controller.matrices(1.0, radius)[1] - B0  # B is affine in the speed
        log = _log_grid()
        ends = np.cumsum([len(log)] + [len(p.refined_omega) for p in points])
        H = controller.speed_feedback(np.concatenate([log] + [p.refined_omega for p in points]))
        self.log_feedback = H[:len(log)]
        self._refined = {id(p): H[a:b] for p, a, b in zip(points, ends[:-1], ends[1:])}

    def matrices(self, speed: float):
        """The controller's ``(A, B, C, D)`` at speed [m/s]."""
        A, B0, C, D = self._matrices
        return A, B0 + speed * self._dB, C, D

    def refined_feedback(self, point) -> np.ndarray:
        """H(jω) at ``point``'s refinements of the log grid (``point.refined_omega``)."""
        H = self._refined.get(id(point))
        return H if H is not None else self.controller.speed_feedback(point.refined_omega)


class LoopPoint:
    """Plant, open-loop modes and frequency grid at one operating point, built once; checks
    any controller there.

    Parameters
    ----------
    wheelset : control.StateSpace
        The wheelset at (s0, v) (:meth:`LinearWheelsetModel.statespace_grid`).
    slip, speed : float
        s0 [1], v [m/s].
    model : LinearWheelsetModel
        For the rolling radius and the mode classification.
    energy : dict
        :func:`~wheelset_model.analysis.loop_check.energy_operators` of ``model``.
    drive : DriveParameters
    """

    def __init__(self, wheelset, slip, speed, model, energy, drive=DriveParameters()):
        self.plant = LoopPlant.from_wheelset(wheelset, slip, speed, model.radius[0], drive)
        self.energy = energy
        modal = np.linalg.eig(self.plant.A)
        self.residues = self.plant.modal_residues(modal)
        self.reduced = reduce_plant(self.plant, modal=modal)
        self.omega = loop_frequencies(self.residues[0])
        self.response = self.plant.frequency_response(self.omega, self.residues)
        r, P = self.plant.radius, self.response
        # the plant from T_e to the tachometer speed Ω_t = (v·Δs + ẇ_L)/r: L = −H·(that)
        self._tacho = (self.speed * P[:, 0] + 1j * self.omega * P[:, 1]) / r
        # ω = the common log grid and this point's refinements: H(jω) of both, merged
        log = _log_grid()
        on_log = np.isin(self.omega, log)
        self.refined_omega = self.omega[~on_log]
        self._merge = np.empty(len(self.omega), int)
        self._merge[on_log] = np.searchsorted(log, self.omega[on_log])
        self._merge[~on_log] = len(log) + np.arange(len(self.refined_omega))
        self.open_modes = loop_modes(self.plant.A, self.plant, energy)
        self.open_bending = np.array([m.value for m in self.open_modes
                                      if m.kind in PASSIVE_KINDS])
        self._open_bending_abs = np.abs(self.open_bending)
        self._open_bending_damping = damping_ratio(self.open_bending).tolist()

    @property
    def slip(self) -> float:
        return self.plant.slip

    @property
    def speed(self) -> float:
        return self.plant.speed

    @property
    def radius(self) -> float:
        return self.plant.radius

    def loop_response(self, controller: AntiSlipController, omega=None) -> np.ndarray:
        """L(jω) = −K(jω)·P(jω) with ``controller`` at ``omega`` [rad/s] (default: the
        point's frequency grid, whose plant response is kept)."""
        if omega is None:
            return loop_response(self.plant, controller, self.omega, self.response)
        return loop_response(self.plant, controller, omega,
                             self.plant.frequency_response(omega, self.residues))

    def open_loop_damping(self) -> float:
        """Smallest ζ of the open loop's modes other than bending (:data:`PASSIVE_KINDS`) [1]."""
        return min((m.damping for m in self.open_modes if m.kind not in PASSIVE_KINDS),
                   default=1.0)

    def check(self, controller: AntiSlipController | None) -> PointResult:
        """Full check: mode kinds from eigenvectors, margins at the exact crossings of the
        loop (:func:`~.loop_check.exact_margins`; ``control.stability_margins`` on the
        sampled loop agrees, tested)."""
        A = self.plant.closed_loop(controller)
        lam = np.linalg.eigvals(A)
        stable = bool(lam.real.max() <= 1e-9 * max(np.abs(lam).max(), 1.0))
        modes = loop_modes(A, self.plant, self.energy)
        pairs, rest = match_bending(modes, self.open_modes)
        worst = min(rest, key=lambda m: m.damping, default=None)
        gm = pm = np.inf
        if controller is not None:
            gm, pm = exact_margins(lambda w: self.loop_response(controller, w), self.omega,
                                   self.loop_response(controller))
        bending = tuple(sorted(((o.name, o.damping, c.damping) for c, o in pairs),
                               key=lambda t: t[0]))
        return PointResult(self.slip, self.speed, controller is not None, stable,
                           worst.damping if worst else 1.0, worst.name if worst else "-",
                           bending, gm, pm)

    def score(self, controller: AntiSlipController | Candidate, req: Requirements) -> float:
        """Fast design score (> 0: every requirement met with :data:`DESIGN_ROOM`): the
        smallest of ζ/ζ_req − 1, gm/gm_req − 1, pm/pm_req − 1 (each requirement raised by the
        room) and (bending change + half its tolerance) / :data:`BENDING_SCALE`.
        Bending poles are recognised by their distance to the open-loop ones (no
        eigenvectors); a growing real pole counts by its rate (continuous through 0).  The
        poles are those of the reduced plant (:mod:`~.loop_reduction`), the margins the full
        plant's."""
        cand = controller if isinstance(controller, Candidate) else Candidate(
            controller, self.plant.radius)
        wr, wi, *_, info = dgeev(self.reduced.closed_loop(cand.matrices(self.speed)),
                                 compute_vl=0, compute_vr=0, overwrite_a=1)
        if info != 0:
            return -np.inf  # the eigenvalues did not converge: no candidate to keep
        lam = wr + 1j * wi
        a = np.abs(lam)
        keep = (lam.imag >= -1e-9) & (a > 1e-5) & (a < 2 * np.pi * 400)
        lam, a = lam[keep], a[keep]
        zeta = -lam.real / np.maximum(a, 1e-300)
        real_up = (np.abs(lam.imag) < 1e-9) & (lam.real > 0)
        zeta[real_up] = -lam.real[real_up] / np.maximum(a[real_up], 2 * np.pi * 10)
        bend_change = 0.0
        is_bend = np.zeros(len(lam), bool)
        if len(self.open_bending) and len(lam):
            d = np.abs(lam[:, None] - self.open_bending[None, :])
            nearest = d.argmin(axis=0)
            reach = d[nearest, np.arange(len(nearest))] < 0.1 * self._open_bending_abs
            for j, i in enumerate(nearest.tolist()):
                if reach[j] and not is_bend[i]:
                    is_bend[i] = True
                    bend_change = min(bend_change, zeta[i] - self._open_bending_damping[j])
        z_min = zeta[~is_bend].min() if (~is_bend).any() else 1.0
        H = np.concatenate((cand.log_feedback, cand.refined_feedback(self)))
        gm, pm = sampled_margins(-H[self._merge] * self._tacho, self.omega)
        room = 1.0 + DESIGN_ROOM
        return float(min(z_min / (room * req.min_damping) - 1,
                         min(gm, 60) / (room * req.gain_margin_db) - 1,
                         min(pm, 180) / (room * req.phase_margin_deg) - 1,
                         (bend_change + 0.5 * req.bending_tolerance) / BENDING_SCALE))
