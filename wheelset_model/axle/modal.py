"""Undamped modal analysis of the non-rotating wheelset (eqs 18–19, elastic material)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from wheelset_model.axle.assembly import SystemMatrices
from wheelset_model.axle.mesh import DOF_NAMES, NDOF

#: Modes below this frequency are rigid-body modes [Hz]. The elastic spectrum of a
#: wheelset starts at tens of Hz; round-off puts the free rotation at ~1e-3 Hz.
RIGID_TOLERANCE_HZ = 0.5

#: Eigenvalues closer than this (relative) form one degenerate cluster (bending pairs).
CLUSTER_TOLERANCE = 1e-6

_GROUPS = {
    "axial": [0],
    "vertical": [1, 5],  # v, psi  (x-y plane)
    "longitudinal": [2, 4],  # w, theta (x-z plane)
    "torsion": [3],
}


def energy_fractions(M: np.ndarray, shape: np.ndarray) -> dict[str, float]:
    """Share of the kinetic energy ``½ q̇ᴴ M q̇`` of a mode in each DOF group.

    Groups: ``axial`` (u), ``vertical`` (v, psi), ``longitudinal`` (w, theta), ``torsion`` (phi).
    Cross terms between groups are split evenly.
    """
    n = M.shape[0]
    e = np.real(np.conj(shape) * (M @ shape))
    total = e.sum()
    local = np.arange(n) % NDOF
    return {g: float(e[np.isin(local, idx)].sum() / total) for g, idx in _GROUPS.items()}


def classify(fractions: dict[str, float], frequency_hz: float) -> tuple[str, str]:
    """Mode kind (``rigid``/``bending``/``torsion``/``axial``) and plane.

    The plane is ``vertical``, ``longitudinal``, ``mixed`` (a bending mode with
    energy in both planes, e.g. a gyroscopic whirl) or ``-`` for other kinds.
    """
    bend = fractions["vertical"] + fractions["longitudinal"]
    dominant = max(("bending", bend), ("torsion", fractions["torsion"]),
                   ("axial", fractions["axial"]), key=lambda t: t[1])[0]
    kind = "rigid" if abs(frequency_hz) < RIGID_TOLERANCE_HZ else dominant
    if dominant != "bending":
        return kind, "-"
    if fractions["vertical"] > 0.9 * bend:
        return kind, "vertical"
    if fractions["longitudinal"] > 0.9 * bend:
        return kind, "longitudinal"
    return kind, "mixed"


@dataclass(frozen=True)
class Mode:
    """One mode: ``frequency_hz`` [Hz], ``kind``, ``plane``, energy ``fractions`` and
    ``shape`` (n_nodes × 6, DOF order u, v, w, phi, theta, psi; max-abs normalised)."""

    index: int
    frequency_hz: float
    kind: str
    plane: str
    fractions: dict
    shape: np.ndarray

    def to_dict(self) -> dict:
        return {"index": self.index, "frequency_hz": self.frequency_hz, "kind": self.kind,
                "plane": self.plane,
                "energy_fractions": {k: round(v, 6) for k, v in self.fractions.items()}}


@dataclass(frozen=True)
class ModalResult:
    """Sorted modes of a wheelset with node positions ``x`` [m]."""

    modes: tuple[Mode, ...]
    x: np.ndarray

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    def to_dict(self) -> dict:
        return {"modes": [m.to_dict() for m in self.modes]}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def table(self) -> str:
        lines = [f"{'#':>3}  {'frequency [Hz]':>15}  {'kind':<8} {'plane':<12}",
                 f"{'-'*3}  {'-'*15}  {'-'*8} {'-'*12}"]
        for m in self.modes:
            lines.append(f"{m.index:>3}  {m.frequency_hz:15.4f}  {m.kind:<8} {m.plane:<12}")
        return "\n".join(lines)


def separate_planes(M: np.ndarray, lam: np.ndarray, Q: np.ndarray, n_dof: int | None = None,
                    tol: float = CLUSTER_TOLERANCE, groups: int | None = None) -> np.ndarray:
    """Within each cluster of equal eigenvalues, rotate the eigenvectors so that each
    is, as far as possible, in one bending plane (a solver returns an arbitrary basis of
    a double root).  ``lam`` may be complex; ``Q`` holds eigenvectors as columns whose
    first ``n_dof`` rows (default: all) are displacements; only the first ``groups`` of them
    (default: all) are wheelset DOFs, the rest (a track under the wheels) move vertically.
    Returns a new array.
    """
    n = M.shape[0] if n_dof is None else n_dof
    Q = Q.copy()
    vert = np.isin(np.arange(M.shape[0]) % NDOF, _GROUPS["vertical"])
    if groups is not None:
        vert[groups:] = True
    Mv = M[np.ix_(vert, vert)]
    rows = np.arange(Q.shape[0])
    disp = rows[(rows >= Q.shape[0] - n)] if Q.shape[0] != n else rows
    idx = disp[vert]
    done = np.zeros(len(lam), bool)
    for i in range(len(lam)):
        if done[i]:
            continue
        members = np.where(~done & (np.abs(lam - lam[i]) <= tol * max(abs(lam[i]), 1.0)))[0]
        done[members] = True
        if len(members) > 1:
            B = Q[:, members]
            Bv, Bd = B[idx], B[disp]
            # generalised: vertical kinetic energy over total, so non-orthonormal bases work
            _, V = sla.eigh(Bv.conj().T @ Mv @ Bv, Bd.conj().T @ M @ Bd)
            Q[:, members] = B @ V[:, ::-1]  # vertical-most first
    return Q


def mode_shape(vector: np.ndarray) -> np.ndarray:
    """Nodal mode shape (n_nodes × 6) normalised to a max-abs entry of 1 [-]."""
    s = np.asarray(vector).reshape(-1, NDOF)
    k = np.argmax(np.abs(s))
    return s / s.flat[k]


def solve_modes(matrices: SystemMatrices, count: int | None = None) -> ModalResult:
    """Natural frequencies and modes of the non-rotating elastic wheelset (eq 19, real).

    Parameters
    ----------
    matrices : SystemMatrices
        Assembled model.
    count : int, optional
        Number of lowest modes to return (all when omitted).

    Returns
    -------
    ModalResult
    """
    K = matrices.stiffness()
    M = matrices.M
    n = M.shape[0]
    # two extra modes so that a degenerate pair is never cut at the end of the list
    sub = None if count is None or count + 2 >= n else [0, count + 1]
    lam, Q = sla.eigh(K, M, subset_by_index=sub)
    Q = separate_planes(M, lam, Q)
    if count is not None:
        lam, Q = lam[:count], Q[:, :count]
    modes = []
    for k, (l, q) in enumerate(zip(lam, Q.T)):
        f = float(np.sqrt(max(l, 0.0)) / (2 * np.pi))
        fr = energy_fractions(M, q)
        kind, plane = classify(fr, f)
        modes.append(Mode(k + 1, 0.0 if kind == "rigid" else f, kind, plane, fr, mode_shape(q)))
    return ModalResult(tuple(modes), matrices.mesh.x.copy())


__all__ = ["DOF_NAMES", "ModalResult", "Mode", "classify", "energy_fractions",
           "reference_eigh_seconds", "solve_modes"]


def reference_eigh_seconds(repeat: int = 20) -> float:
    """Median time [s] of one bare ``scipy.linalg.eigh`` of the default 210-DOF model (its 12
    lowest modes, as ``benchmarks/run.py --only modal_solve`` times it): the unit in which the
    design's time is read on any machine (``docs/control.md``)."""
    import time

    from wheelset_model.axle.assembly import assemble
    from wheelset_model.axle.modelfile import default_model

    S = assemble(default_model())
    K, M = S.stiffness(), S.M
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        sla.eigh(K, M, subset_by_index=[0, 11])
        times.append(time.perf_counter() - t)
    return float(np.median(times))
