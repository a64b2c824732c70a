"""Poles of a WheelsetRail FMU treated as a black box, through fmpy only, compared with the
direct eigen-solution.

Two methods:

``era``
    Discrete impulse responses: from the initialised state, a unit input held over one
    communication step Δt on one input channel at a time gives the Markov parameters
    ``Y_k = C Φ^(k−1) Γ`` of the FMU's exact zero-order-hold map.  The eigensystem
    realisation algorithm (``control.era``) identifies a discrete model; poles
    ``s = ln(z)/Δt``.
``linearise``
    The one-step map through the FMU state: the FMU serialises its state (the documented
    JSON, or the native FMU's binary layout, with the state vector ``x``); perturbing each
    entry of ``x``, restoring it and taking one fmi2DoStep with zero excitation gives the
    columns of Φ; poles ``s = ln(eig Φ)/Δt``.  Only poles with ``|Im s| < π/(4Δt)`` count.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from wheelset_model.analysis.drive_loop import ZERO_POLE
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.linear_model import INPUTS, OUTPUTS


class FmuSession:
    """An instantiated and initialised FMU (fmpy ``FMU2Slave``) with variables by name.

    Parameters
    ----------
    fmu_path : path
        The FMU.
    start_values : dict
        Variable values set during initialisation.
    step : float
        Communication step of :meth:`do_step` [s].
    unzip_dir : path, optional
        Where to extract the FMU (kept); default a temporary folder removed by :meth:`close`.
    name : str
        Instance name.
    """

    def __init__(self, fmu_path, start_values: dict, step: float, unzip_dir=None,
                 name: str = "identification"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self._own_dir = unzip_dir is None
        self.dir = extract(str(fmu_path), None if unzip_dir is None else str(unzip_dir))
        md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name_, value in start_values.items():
            self.set(name_, value)
        self.fmu.exitInitializationMode()
        self.step, self.time = step, 0.0
        self.start = self.fmu.getFMUstate()

    def set(self, name, value):
        from .cosim import set_variable

        set_variable(self.fmu, self.types[name], self.vr[name], value)

    def get(self, name) -> float:
        """A Real variable's value."""
        return self.fmu.getReal([self.vr[name]])[0]

    def outputs(self) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in OUTPUTS]))

    def do_step(self):
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=self.step)
        self.time += self.step

    def restore(self):
        self.fmu.setFMUstate(self.start)
        self.time = 0.0

    def serialized(self) -> dict:
        """The FMU state as ``{"runtime": {"time", "x", ...}, ...}`` (either FMU's format)."""
        from wheelset_model.fmu.native.state import state_as_dict

        st = self.fmu.getFMUstate()
        data = bytes(self.fmu.serializeFMUstate(st))
        self.fmu.freeFMUstate(st)
        return state_as_dict(data)

    def load(self, state: dict):
        from wheelset_model.fmu.native.state import state_as_bytes

        st = self.fmu.deSerializeFMUstate(state_as_bytes(state))
        self.fmu.setFMUstate(st)
        self.fmu.freeFMUstate(st)

    def close(self):
        self.fmu.freeFMUstate(self.start)
        self.fmu.terminate()
        self.fmu.freeInstance()
        if self._own_dir:
            import shutil

            shutil.rmtree(self.dir, ignore_errors=True)


def markov_parameters(session: FmuSession, n_steps: int, noise: float = 0.0, seed: int = 0,
                      amplitude: float = 1.0):
    """Impulse responses ``Y[k]`` (outputs × inputs × time), k = 0 … n_steps [SI/(SI·s)].

    Each input channel in turn is held at ``amplitude`` over the first step and zero after,
    so ``Y[:, j, k] = (y_k − y0)/amplitude`` is the discrete Markov parameter ``C Φ^(k−1) Γ_j``
    (the model is linear: a small amplitude keeps the slip run-away of unstable points
    inside the model's validity without changing the result).  ``noise`` adds white measurement noise of that standard deviation relative to
    each output's peak.
    """
    rng = np.random.default_rng(seed)
    Y = np.zeros((len(OUTPUTS), len(INPUTS), n_steps + 1))
    for j, name in enumerate(INPUTS):
        session.restore()
        y0 = session.outputs()
        amp = amplitude
        session.set(name, amp)
        session.do_step()
        session.set(name, 0.0)
        Y[:, j, 1] = session.outputs() - y0
        for k in range(2, n_steps + 1):
            session.do_step()
            Y[:, j, k] = session.outputs() - y0
        Y[:, j, :] /= amp
    if noise:
        peak = np.abs(Y).max(axis=2, keepdims=True)
        Y = Y + noise * peak * rng.standard_normal(Y.shape)
    session.restore()
    return Y


def live_channels(Y: np.ndarray, units=None, floor: float = 1e-6) -> np.ndarray:
    """Drop output channels that carry only round-off: an output whose peak is below
    ``floor`` times the largest peak among outputs of the same unit (e.g. the longitudinal
    wheel displacement when nothing excites the longitudinal plane).  Scaling such a channel
    up for ERA would turn round-off into a full-rank Hankel matrix."""
    from wheelset_model.rail.linear_model import OUTPUT_UNITS

    units = units or [OUTPUT_UNITS[n] for n in OUTPUTS]
    peak = np.abs(Y).max(axis=(1, 2))
    keep = [i for i, u in enumerate(units)
            if peak[i] > floor * max(peak[k] for k, uu in enumerate(units) if uu == u)]
    return Y[keep]


def era_poles(Y: np.ndarray, dt: float, order: int | None = None, rtol: float = 1e-13):
    """Continuous poles [1/s] identified with ERA from Markov parameters ``Y``.

    ``order`` defaults to the number of Hankel singular values above ``rtol`` times the
    largest (the numerically significant states).
    """
    import control

    Y = live_channels(Y)
    # scale channels: forces (~1e5 N) and displacements (~1e-9 m) would otherwise leave the
    # displacement-observed modes below the singular-value threshold
    so = np.sqrt(np.mean(Y**2, axis=(1, 2)))
    si = np.sqrt(np.mean(Y**2, axis=(0, 2)))
    so[so == 0] = 1.0
    si[si == 0] = 1.0
    Y = Y / so[:, None, None] / si[None, :, None]
    n = Y.shape[2]
    m = (n - 1) // 2
    if order is None:
        from control.modelsimp import _block_hankel

        H = _block_hankel(Y, m, m)
        s = np.linalg.svd(H, compute_uv=False)
        order = int(np.sum(s > rtol * s[0]))
    sysd, _ = control.era(Y, r=order, m=m, n=m, dt=dt)
    z = np.linalg.eigvals(sysd.A)
    z = z[np.abs(z) > 1e-300]
    return np.log(z.astype(complex)) / dt, order


def linearised_poles(session: FmuSession, size: float = 1e-7):
    """Continuous poles [1/s] from the FMU's one-step map (state perturbation).

    The map is linear, so the perturbation ``size`` only has to keep the perturbed state
    inside the model's validity (|slip| < 1); the columns are divided by it.
    """
    session.restore()
    base = session.serialized()
    x0 = np.array(base["runtime"]["x"], float)
    session.do_step()
    x1 = np.array(session.serialized()["runtime"]["x"], float)
    n = len(x0)
    Phi = np.zeros((n, n))
    for i in range(n):
        st = copy.deepcopy(base)
        x = x0.copy()
        x[i] += size
        st["runtime"]["x"] = x.tolist()
        session.load(st)
        session.time = base["runtime"]["time"]
        session.do_step()
        Phi[:, i] = (np.array(session.serialized()["runtime"]["x"], float) - x1) / size
    session.restore()
    z = np.linalg.eigvals(Phi)
    z = z[np.abs(z) > 1e-300]
    return np.log(z.astype(complex)) / session.step


def below_quarter_nyquist(poles, dt):
    """Poles in the compared band: |s| < π/(4Δt) (a quarter of the Nyquist frequency; real
    poles beyond it decay within a few steps and cannot be identified), Im s >= 0."""
    p = np.asarray(poles)
    return p[(p.imag >= -1e-9) & (np.abs(p) < np.pi / (4 * dt))]


def match(direct, identified):
    """Pair each direct pole with the nearest identified one; relative errors."""
    ident = np.asarray(identified)
    errs, pairs = [], []
    for d in direct:
        k = int(np.argmin(np.abs(ident - d)))
        pairs.append((d, ident[k]))
        errs.append(abs(ident[k] - d) / max(abs(d), 1e-12))
    return pairs, np.array(errs)


@dataclass(frozen=True)
class FmuPoleComparison:
    """Direct vs FMU-identified poles [1/s] in the band below quarter Nyquist."""

    method: str
    dt: float
    direct: np.ndarray
    identified: np.ndarray
    relative_errors: np.ndarray
    order: int | None = None

    @property
    def max_relative_error(self) -> float:
        return float(self.relative_errors.max()) if len(self.relative_errors) else 0.0

    def to_dict(self) -> dict:
        tp = 2 * np.pi
        return {"method": self.method, "dt": self.dt,
                "direct": [{"real_hz": z.real / tp, "imag_hz": z.imag / tp} for z in self.direct],
                "identified": [{"real_hz": z.real / tp, "imag_hz": z.imag / tp}
                               for z in self.identified],
                "relative_errors": self.relative_errors.tolist(),
                "max_relative_error": self.max_relative_error,
                "order": self.order}

    def table(self) -> str:
        tp = 2 * np.pi
        lines = [f"method {self.method}, Δt = {self.dt:g} s, band |Im λ|/2π < "
                 f"{1 / (8 * self.dt):g} Hz",
                 f"{'direct Re/2π':>13} {'Im/2π':>10}   {'FMU Re/2π':>13} {'Im/2π':>10}   rel. error"]
        for d, i, e in zip(self.direct, self.identified, self.relative_errors):
            lines.append(f"{d.real / tp:13.6f} {d.imag / tp:10.4f}   {i.real / tp:13.6f} "
                         f"{i.imag / tp:10.4f}   {e:.2e}")
        lines.append(f"max relative error: {self.max_relative_error:.3e}")
        return "\n".join(lines)


def fmu_model(fmu_path):
    """The wheelset embedded in an FMU (``resources/model.toml``)."""
    import tomllib
    import zipfile

    from wheelset_model.fmu.interface import MODEL_RESOURCE
    from wheelset_model.axle.modelfile import parse_model

    with zipfile.ZipFile(fmu_path) as z:
        try:
            text = z.read(f"resources/{MODEL_RESOURCE}").decode("utf-8")
        except KeyError:
            raise WheelsetError([f"{fmu_path}: no resources/{MODEL_RESOURCE} (not a WheelsetRail "
                                 "FMU)"], "fmu-poles") from None
    return parse_model(tomllib.loads(text), f"{fmu_path}!resources/{MODEL_RESOURCE}")


def direct_poles(start_values: dict, model=None) -> np.ndarray:
    """Direct eigen-solution of the full model (all DOFs) for FMU variable values [1/s].

    ``model`` is the wheelset (a :class:`~wheelset_model.axle.parameters.Wheelset`, a model-file
    path, or None for the default); use :func:`fmu_model` for the one inside an FMU.
    """
    from wheelset_model.axle.assembly import assemble
    from wheelset_model.fmu.interface import defaults, with_track, with_wheel_radius
    from wheelset_model.axle.modelfile import load_model
    from wheelset_model.axle.parameters import Wheelset
    from wheelset_model.rail.poles import solve_poles
    from wheelset_model.rail.terms import OperatingPoint, rail_preset

    v = {**defaults(), **start_values}
    model = model if isinstance(model, Wheelset) else load_model(model)
    model = with_track(with_wheel_radius(model, v["r"]), v)
    params = rail_preset(v["preset"], normal_load=v["N0"], rho=v["rho_ad"],
                         rayleigh_a=v["rayleigh_a"], rayleigh_b=v["rayleigh_b"])
    if v["A"] != 0:
        raise WheelsetError(["A != 0: the direct comparison covers the elastic shaft"],
                            "fmu-poles")
    res = solve_poles(assemble(model), params, OperatingPoint(v["s0"], v["v"]))
    return res.eigenvalues


def compare_fmu_poles(fmu_path, start_values: dict, method: str = "linearise",
                      dt: float = 5e-4, n_steps: int = 100, noise: float = 0.0,
                      model_file=None) -> FmuPoleComparison:
    """Identify the FMU's poles and compare them with the direct eigen-solution.

    Parameters
    ----------
    fmu_path : path
        WheelsetRail.fmu.
    start_values : dict
        FMU variable values (e.g. ``{"s0": 0.014, "v": 11.11, "preset": "paper"}``).
    method : {"linearise", "era"}
    dt : float
        Communication step [s]; the compared band is |Im λ|/2π < 1/(8Δt).
    n_steps : int
        Length of the impulse responses (ERA).
    noise : float
        Relative measurement noise for ERA.
    model_file : path or Wheelset, optional
        The wheelset of the direct solution; default: the one embedded in the FMU.
    """
    if method not in ("linearise", "era"):
        raise WheelsetError([f"method = {method!r}: must be 'era' or 'linearise'"], "fmu-poles")
    model = fmu_model(fmu_path) if model_file is None else model_file
    from wheelset_model.fmu.native.description import split_constants

    start_values, built_in = split_constants(fmu_path, start_values)
    direct = below_quarter_nyquist(direct_poles({**start_values, **built_in}, model), dt)
    direct = direct[np.abs(direct) > ZERO_POLE]  # λ = 0 (free rotation; up to 1.4e-6 1/s here)
    direct = direct[np.argsort(direct.imag + 1e-9 * np.abs(direct.real))]
    session = FmuSession(fmu_path, start_values, dt)
    try:
        if method == "era":
            ident, order = era_poles(markov_parameters(session, n_steps, noise), dt)
        else:
            ident, order = linearised_poles(session), None
    finally:
        session.close()
    pairs, errs = match(direct, ident)
    return FmuPoleComparison(method, dt, direct, np.array([p[1] for p in pairs]), errs, order)


def _torsion(poles, reference):
    """The pole nearest the reference torsion pole (black box: the FMU gives no mode kinds)."""
    p = np.asarray(poles)
    return p[int(np.argmin(np.abs(p - reference)))]


def fmu_critical_slip(fmu_path, speed: float, start_values: dict | None = None,
                      dt: float = 5e-4) -> float | None:
    """Critical slip [1] of the torsion mode from FMU-identified poles (``linearise``).

    Same bracket as :func:`wheelset_model.rail.sweep.critical_slip` (adhesion peak … steepest
    negative slope); the torsion pole is picked, at each slip, as the identified pole
    nearest the direct solution's torsion pole.
    """
    from scipy.optimize import brentq, minimize_scalar

    from wheelset_model.rail.adhesion import adhesion_slope, peak_slip
    from wheelset_model.fmu.interface import defaults
    from wheelset_model.rail.terms import rail_preset

    sv = {**(start_values or {}), "v": speed}
    vals = {**defaults(), **sv}
    law = rail_preset(vals["preset"], rho=vals["rho_ad"]).adhesion

    model = fmu_model(fmu_path)

    def re(s):
        point = {**sv, "s0": s}
        direct = direct_poles(point, model)
        osc = direct[(direct.imag > 2 * np.pi * 60) & (direct.imag < 2 * np.pi * 100)]
        session = FmuSession(fmu_path, point, dt)
        try:
            ident = linearised_poles(session)
        finally:
            session.close()
        return float(_torsion(ident, osc[np.argmin(np.abs(osc.imag - 2 * np.pi * 80))]).real)

    s_peak = peak_slip(speed, law)
    s_steep = float(minimize_scalar(lambda s: adhesion_slope(s, speed, law),
                                    bounds=(s_peak, 0.5), method="bounded").x)
    if re(s_steep) < 0:
        return None
    return float(brentq(re, s_peak, s_steep, xtol=1e-12, rtol=1e-12))
