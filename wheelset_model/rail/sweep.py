"""Sweeps over operating points: stability map, critical slip, Campbell diagram, root loci.

All sweeps use :class:`~wheelset_model.rail.poles.ReducedRailModel` (a Ritz basis of 20
modes plus static corrections; leading poles within 1e-6 of the full model, tested).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment, minimize_scalar

from wheelset_model.rail.adhesion import adhesion_slope, peak_slip
from wheelset_model.axle.assembly import SystemMatrices
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.poles import PoleResult, ReducedRailModel
from wheelset_model.rail.terms import OperatingPoint, RailParameters
from wheelset_model.units import KMH_PER_MS, ms_to_kmh


#: Speeds per sweep task: one reduced model is built per task, and the model matrices are
#: sent to a worker once per task rather than once per speed.
MAP_CHUNK = 8


def _map_rows(args):
    """Rows of the stability map for a block of speeds (one reduced model per block)."""
    from wheelset_model._threads import blas_threads

    matrices, params, modes, slips, speeds = args
    with blas_threads(1):
        red = ReducedRailModel(matrices, params, modes)
        return [[red.max_real(OperatingPoint(float(s), float(v))) for s in slips]
                for v in speeds]


@dataclass(frozen=True)
class StabilityMap:
    """Largest Re λ [1/s] over a grid: ``max_real[i, j]`` at ``slips[j]``, ``speeds[i]`` [m/s]
    (the free rotation λ = 0 left out: see :meth:`ReducedRailModel.max_real`)."""

    slips: np.ndarray
    speeds: np.ndarray
    max_real: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """No pole with Re λ > 0 besides the marginal free rotation λ = 0."""
        return self.max_real <= 0.0

    def to_csv(self) -> str:
        lines = ["speed_kmh," + ",".join(f"s0={s:.6g}" for s in self.slips)]
        for v, row in zip(self.speeds, self.max_real):
            lines.append(f"{v * KMH_PER_MS:.6g}," + ",".join(f"{x:.9g}" for x in row))
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        return {"slips": self.slips.tolist(), "speeds_kmh": (self.speeds * KMH_PER_MS).tolist(),
                "max_pole_real": self.max_real.tolist()}


def stability_map(matrices: SystemMatrices, params: RailParameters, slips, speeds,
                  modes: int = 20, executor=None, progress=None) -> StabilityMap:
    """Largest real part of the poles over a (s0, v) grid.

    Parameters
    ----------
    slips : array_like
        Slips s0 [1].
    speeds : array_like
        Speeds v [m/s].
    modes : int
        Undamped modes of the reduction basis.
    executor : concurrent.futures.Executor-like, optional
        Anything with ``map(fn, iterable)``; one task per :data:`MAP_CHUNK` speeds.  ``None``
        runs serially.
        Results are identical whichever executor runs them.
    progress : callable, optional
        Called with the number of finished rows.
    """
    slips = np.asarray(slips, float)
    speeds = np.asarray(speeds, float)
    for v in speeds:
        OperatingPoint(float(slips[0]), float(v)).check()
    tasks = [(matrices, params, modes, slips, speeds[i:i + MAP_CHUNK])
             for i in range(0, len(speeds), MAP_CHUNK)]
    rows = []
    for block in (map if executor is None else executor.map)(_map_rows, tasks):
        rows += block
        if progress:
            progress(len(block))
    return StabilityMap(slips, speeds, np.array(rows))


def torsion_pole(result: PoleResult):
    """The first torsion pole of a result (lowest Im among poles of kind ``torsion``)."""
    for p in result.poles:
        if p.kind == "torsion" and p.imag_hz > 0:
            return p
    raise WheelsetError(["no oscillating torsion pole found"], "mode tracking")


def critical_slip(reduced: ReducedRailModel, speed: float, s_max: float = 0.5) -> float | None:
    """Slip s0 [1] at which the torsion mode's real part crosses zero at ``speed`` [m/s].

    The torsion mode is damped by the structure and, while dμ/ds > 0, by adhesion; it
    can turn unstable only on the falling branch of μ(s).  The crossing is bracketed
    between the adhesion peak and the slip of the most negative slope and found with
    Brent's method (xtol 1e-12).  Returns ``None`` when the torsion mode stays stable on
    the whole falling branch up to ``s_max``.
    """
    law = reduced.params.adhesion

    def re(s):
        return torsion_pole(reduced.solve(OperatingPoint(s, speed))).real_hz

    s_peak = peak_slip(speed, law)
    res = minimize_scalar(lambda s: adhesion_slope(s, speed, law), bounds=(s_peak, s_max),
                          method="bounded", options={"xatol": 1e-10})
    s_steep = float(res.x)
    if re(s_peak) >= 0:
        raise WheelsetError([f"speed = {speed!r} m/s: torsion mode unstable already at the "
                             "adhesion peak (no bracket)"], "critical slip")
    if re(s_steep) < 0:
        return None
    return float(brentq(re, s_peak, s_steep, xtol=1e-12, rtol=1e-12))


@dataclass(frozen=True)
class CriticalSlipCurve:
    """Two thresholds per speed [m/s]: ``slips`` where the torsion mode crosses Re λ = 0 (NaN
    where it stays stable on the whole falling branch) and ``onset`` where the slip pole of the
    free rotation crosses zero — the adhesion peak dμ/ds = 0, where the wheelset first turns
    unstable (slip run-away)."""

    speeds: np.ndarray
    slips: np.ndarray
    onset: np.ndarray

    def to_csv(self) -> str:
        return "speed_kmh,critical_slip_torsion,slip_pole_onset\n" + "".join(
            f"{v * KMH_PER_MS:.6g},{s:.12g},{o:.12g}\n"
            for v, s, o in zip(self.speeds, self.slips, self.onset))

    def to_dict(self) -> dict:
        return {"speeds_kmh": (self.speeds * KMH_PER_MS).tolist(),
                "critical_slip": [None if np.isnan(s) else s for s in self.slips],
                "slip_pole_onset": self.onset.tolist()}


def critical_slip_curve(matrices, params, speeds, modes: int = 20, progress=None):
    """:func:`critical_slip` (torsion) and the slip-pole onset (adhesion peak) for each speed
    [m/s]."""
    red = ReducedRailModel(matrices, params, modes)
    out, onset = [], []
    for v in np.asarray(speeds, float):
        s = critical_slip(red, float(v))
        out.append(np.nan if s is None else s)
        onset.append(peak_slip(float(v), params.adhesion))
        if progress:
            progress(1)
    return CriticalSlipCurve(np.asarray(speeds, float), np.array(out), np.array(onset))


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion matrix between the columns of ``a`` and ``b`` [1]."""
    num = np.abs(a.conj().T @ b) ** 2
    return num / np.outer(np.sum(np.abs(a) ** 2, 0), np.sum(np.abs(b) ** 2, 0))


@dataclass(frozen=True)
class TrackedPoles:
    """Poles tracked by shape along a parameter: ``values[i, k]`` = λ_k/2π [Hz] at
    ``parameter[i]``.  Track k continues the undamped mode of the axle at rest with
    frequency ``rest_hz[k]`` [Hz], ``kinds[k]`` and ``planes[k]``; ``names[k]`` says so in
    words, unique per track (e.g. ``"1st bending, vertical — 57.8 Hz at rest"``).  A track
    may be real (Im = 0) where its mode is overdamped; it is never dropped."""

    parameter: np.ndarray
    values: np.ndarray
    kinds: tuple[str, ...]
    planes: tuple[str, ...]
    label: str
    mac_min: np.ndarray | None = None  #: smallest MAC between neighbours, per track
    names: tuple[str, ...] = ()
    rest_hz: tuple[float, ...] = ()

    def to_csv(self) -> str:
        head = [self.label] + [f"{k}{i + 1}_re_hz,{k}{i + 1}_im_hz"
                               for i, k in enumerate(self.kinds)]
        rows = [",".join(head)]
        for p, vals in zip(self.parameter, self.values):
            rows.append(f"{p:.9g}," + ",".join(f"{z.real:.9g},{z.imag:.9g}" for z in vals))
        return "\n".join(rows) + "\n"

    def to_dict(self) -> dict:
        return {"parameter": self.parameter.tolist(), "label": self.label,
                "kinds": list(self.kinds), "planes": list(self.planes),
                "names": list(self.names), "rest_hz": list(self.rest_hz),
                "real_hz": self.values.real.tolist(), "imag_hz": self.values.imag.tolist()}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)


def _ordinal(n: int) -> str:
    return f"{n}{'th' if 10 <= n % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(n % 10, 'th')}"


def mode_names(modes) -> tuple[str, ...]:
    """Unique names of undamped modes (``Mode`` objects): ordinal per kind and plane, plane,
    and the frequency at rest, e.g. ``"2nd bending, longitudinal — 163.6 Hz at rest"``."""
    seen: dict[tuple[str, str], int] = {}
    names = []
    for m in modes:
        key = (m.kind, m.plane)
        seen[key] = seen.get(key, 0) + 1
        plane = f", {m.plane}" if m.plane != "-" else ""
        names.append(f"{_ordinal(seen[key])} {m.kind}{plane} — {m.frequency_hz:.1f} Hz at rest")
    return tuple(names)


def rest_modes(matrices: SystemMatrices, count: int = 8):
    """The lowest ``count`` elastic undamped modes of the axle at rest, completed to whole
    degenerate pairs (a bending pair is tracked with both members or not at all)."""
    from wheelset_model.axle.modal import CLUSTER_TOLERANCE, solve_modes

    modes = [m for m in solve_modes(matrices, count + 8).modes if m.kind != "rigid"]
    n = min(count, len(modes))
    while n < len(modes) and abs(modes[n].frequency_hz / modes[n - 1].frequency_hz - 1) < \
            1e3 * CLUSTER_TOLERANCE:
        n += 1
    return modes[:n]


#: Candidates for a track stay below this multiple of the highest tracked frequency at rest
#: [1]: the reduction's static shapes bring poles near 170 kHz whose wheel-local shapes can
#: resemble a stub-bending mode on a soft track more than its own pole does.
CANDIDATE_SPAN = 10.0
#: A pole of kind ``track`` continues a branch only where its MAC exceeds that of every
#: wheelset pole by this much [1]: where a wheel mode couples strongly to the track its
#: classification can change along the sweep while its shape continues (the 1st vertical
#: bending on the default track at 145 km/h: MAC 0.995 to the pole now called ``track``,
#: 0.632 to the nearest wheelset pole), but a track pole must not capture an overdamped
#: branch whose shape it resembles (the torsion at 10 → 17.5 km/h: 0.987 to a track pole,
#: 0.979 to its own continuation).
TRACK_PENALTY = 0.25


def _candidates(result: PoleResult, f_max: float = np.inf):
    """Every pole but the rigid ones in the upper half-plane with |λ|/2π <= ``f_max`` [Hz],
    overdamped ones included, and the mask of those of kind ``track``."""
    ps = [p for p in result.poles if p.kind != "rigid" and p.imag_hz >= 0
          and abs(p.value) / (2 * np.pi) <= f_max]
    return ps, np.column_stack([p.shape.ravel() for p in ps]), \
        np.array([p.kind == "track" for p in ps])


def track_poles(results: list[PoleResult], parameter, label: str, count: int = 8,
                reference=None) -> TrackedPoles:
    """Follow modes through ``results`` by shape (MAC with Hungarian matching between
    neighbouring points), so that crossings keep their identity.

    Parameters
    ----------
    results : list of PoleResult
        Poles along the parameter.
    parameter : array_like
        The parameter values (any unit; stored as given).
    label : str
        Name of the parameter (CSV column).
    count : int
        Modes tracked when ``reference`` is omitted: the first ``count`` oscillating poles
        of ``results[0]``.
    reference : sequence of Mode, optional
        Undamped modes to track (:func:`rest_modes`): every one gets a track over the whole
        sweep, whether it oscillates or is overdamped at the first point.
    """
    ps, shapes, _ = _candidates(results[0])
    top = max(m.frequency_hz for m in reference) if reference is not None else \
        max((p.imag_hz for p in ps if p.imag_hz > abs(p.real_hz)), default=np.inf)
    f_max = CANDIDATE_SPAN * top
    ps, shapes, on_track = _candidates(results[0], f_max)
    if reference is None:
        first = [k for k, p in enumerate(ps) if p.imag_hz > abs(p.real_hz)
                 and not on_track[k]][:count]
        kinds, planes = tuple(ps[k].kind for k in first), tuple(ps[k].plane for k in first)
        prev, names, rest = shapes[:, first], (), ()
    else:
        prev = np.column_stack([m.shape.ravel() for m in reference])
        kinds, planes = tuple(m.kind for m in reference), tuple(m.plane for m in reference)
        names, rest = mode_names(reference), tuple(float(m.frequency_hz) for m in reference)
    vals, mac_min = [], np.ones(prev.shape[1])
    for i, r in enumerate(results):
        if i:
            ps, shapes, on_track = _candidates(r, f_max)
        m = mac(prev, shapes)
        rows, cols = linear_sum_assignment(-(m - TRACK_PENALTY * on_track[None, :]))
        order = cols[np.argsort(rows)]
        if i or reference is None:
            mac_min = np.minimum(mac_min, m[np.arange(len(order)), order])
        vals.append([complex(ps[c].real_hz, ps[c].imag_hz) for c in order])
        prev = shapes[:, order]
    return TrackedPoles(np.asarray(parameter, float), np.array(vals), kinds, planes, label,
                        mac_min, names, rest)


def campbell(matrices, params, speeds, modes: int = 20, slip: float = 0.009, count: int = 8):
    """Campbell diagram: the ``count`` lowest modes at rest (whole pairs) tracked versus
    speed [m/s] at fixed slip (parameter in km/h)."""
    red = ReducedRailModel(matrices, params, modes)
    res = [red.solve(OperatingPoint(slip, float(v))) for v in speeds]
    return track_poles(res, ms_to_kmh(np.asarray(speeds, float)), "speed_kmh",
                       reference=rest_modes(matrices, count))


def root_locus_slip(matrices, params, slips, speed, modes: int = 20, count: int = 8):
    """The ``count`` lowest modes at rest (whole pairs) tracked versus slip s0 [1] at fixed
    speed [m/s]."""
    red = ReducedRailModel(matrices, params, modes)
    res = [red.solve(OperatingPoint(float(s), speed)) for s in slips]
    return track_poles(res, slips, "s0", reference=rest_modes(matrices, count))


def root_locus_speed(matrices, params, speeds, slip: float, modes: int = 20, count: int = 8):
    """The ``count`` lowest modes at rest (whole pairs) tracked versus speed [m/s] at fixed
    slip s0 [1] (parameter in km/h)."""
    red = ReducedRailModel(matrices, params, modes)
    res = [red.solve(OperatingPoint(slip, float(v))) for v in speeds]
    return track_poles(res, ms_to_kmh(np.asarray(speeds, float)), "speed_kmh",
                       reference=rest_modes(matrices, count))
