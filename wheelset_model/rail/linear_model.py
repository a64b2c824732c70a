"""The linearised wheelset–rail model as an input/output state-space system.

This is what the FMU integrates and what :func:`to_statespace` hands to
python-control.  The structure is reduced to a Ritz basis Φ (undamped modes plus
static corrections, :func:`~wheelset_model.rail.statespace.ritz_basis`), ``q = Φ η``,
state ``x = [η̇; η]``:

    ẋ = A(s0, v, A_visc) x + B u,      y = C x + D u + y0

Inputs ``u`` (all perturbations about the steady running state):

* ``torque_excitation`` [N·m]: drive-torque perturbation on the axle at
  ``torque_position`` (default 0.6 m from the left end: a gear seat inboard of the
  left wheel; mid-span would not excite the antisymmetric torsion mode);
* ``vertical_force_left``, ``vertical_force_right`` [N]: rail/wheel vertical force
  perturbation at the wheel centres (+ along v).

Outputs ``y``:

* ``wheel_twist`` = φ_left − φ_right [rad];
* ``slip_left``, ``slip_right`` = s0 + (r φ̇_i − ẇ_i)/v [1] (eq 24);
* ``adhesion_force_left``, ``adhesion_force_right`` = μ0 N0 + b11 c_i (+ μ0 ΔN_i) [N]
  (eq 27), with the creep velocity c_i = r φ̇_i − ẇ_i of the dynamics (``r φ̇_i`` in the
  paper preset, where b11 acts on φ only) and, in ``full``, the normal-load change
  ΔN_i = −k_R v_i − b_R v̇_i (eq 23; ``normal_load_coupling``);
* ``wheel_vertical_left/right`` (v), ``wheel_longitudinal_left/right`` (w) [m]: wheel
  centre displacements.

Viscoelastic shaft (input ``A`` > 0): the frozen complex modulus has no causal time
domain form.  The model is realised so that every oscillating mode has exactly the
*direct complex eigenvalue of the frozen solution* (the physical root of the frozen
eigenproblem, ``λ = −iω`` of eq 14 and its conjugate), while real poles (rigid
rotation, overdamped modes) keep those of the storage-modulus system:

    A_visc = A' + Σ_k 2 Re[(λ*_k − λ'_k) v_k w_kᴴ]

with A' the system with the storage modulus Re(E*), (λ'_k, v_k, w_k) its oscillating
eigen-triplets and λ*_k the matched physical roots of the complex system.  Spectral
projectors commute, so the eigenvalues of A_visc are exactly λ*_k (tested).  A = 0
is the elastic shaft.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

from wheelset_model.axle.assembly import SystemMatrices
from wheelset_model.errors import WheelsetError
from wheelset_model.axle.parameters import require_wheels
from wheelset_model.rail.poles import stability_margin
from wheelset_model.rail.terms import OperatingPoint, RailParameters, contact_constants, contact_terms
from wheelset_model.rail.statespace import (contact_dofs, first_order, rail_basis, rail_model,
                                           track_dofs)
from wheelset_model.material.viscoelastic import Kernel, ViscoelasticMaterial
from wheelset_model.material.modes import Freezing

INPUTS = ("torque_excitation", "vertical_force_left", "vertical_force_right")
OUTPUTS = ("wheel_twist", "slip_left", "slip_right", "adhesion_force_left",
           "adhesion_force_right", "wheel_vertical_left", "wheel_vertical_right",
           "wheel_longitudinal_left", "wheel_longitudinal_right")
INPUT_UNITS = {"torque_excitation": "N.m", "vertical_force_left": "N", "vertical_force_right": "N"}
OUTPUT_UNITS = {"wheel_twist": "rad", "slip_left": "1", "slip_right": "1",
                "adhesion_force_left": "N", "adhesion_force_right": "N",
                "wheel_vertical_left": "m", "wheel_vertical_right": "m",
                "wheel_longitudinal_left": "m", "wheel_longitudinal_right": "m"}

#: Torque input position default [m from the left end].
DEFAULT_TORQUE_POSITION = 0.6
#: A mode of the viscoelastic realisation oscillates where Im λ > OSCILLATING·|λ| [1]
#: (ζ < 0.9999995): only those move to their frozen roots (the native runtime's rule too).
OSCILLATING = 1e-3


@dataclass(frozen=True)
class OperatingModel:
    """State-space matrices at one operating point (SI).

    Attributes
    ----------
    A, B, C, D : ndarray
        ``ẋ = A x + B u``, ``y = C x + D u + y0``.
    y0 : ndarray
        Output at x = 0, u = 0: steady slips s0 and forces μ0·N0 [1, N].
    poles : ndarray
        Eigenvalues of A [1/s] (physical frozen roots for a viscoelastic shaft); computed
        on first use, like ``max_real`` [1/s] and ``stable``.
    gamma_star : float or None
        Γ* of the kernel (None for the elastic shaft).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    y0: np.ndarray
    gamma_star: float | None
    operating_point: OperatingPoint
    viscosity: float

    # the poles are computed when first asked for: a master that changes s0 and v at every
    # step but never reads max_pole_real/stable does not pay for an eigen-solution

    @cached_property
    def poles(self) -> np.ndarray:
        from wheelset_model._threads import one_blas_thread

        with one_blas_thread():  # read at a step, in a host's process: a small matrix
            return sla.eigvals(self.A)

    @cached_property
    def max_real(self) -> float:
        return float(self.poles.real.max())

    @cached_property
    def stable(self) -> bool:
        return stability_margin(self.poles)[1]


class LinearWheelsetModel:
    """Builds :class:`OperatingModel` for any (s0, v, A).

    Parameters
    ----------
    matrices : SystemMatrices
        Assembled wheelset.
    params : RailParameters
        Contact/damping preset.
    modes : int
        Undamped modes in the Ritz basis (default 20; leading poles within 1e-6 of the
        full model, see ``docs/performance.md``).
    alpha, beta : float
        Kernel singularity [1] and damping [1/s] parameters (used when A > 0).
    freezing : Freezing
        ``paper`` or ``fixed`` (one freezing frequency for the whole model).
    torque_position : float
        Where ``torque_excitation`` acts [m from the left end].
    """

    def __init__(self, matrices: SystemMatrices, params: RailParameters, modes: int = 20,
                 alpha: float = 0.4, beta: float = 0.05, freezing: Freezing | None = None,
                 torque_position: float = DEFAULT_TORQUE_POSITION):
        params.check()
        require_wheels(matrices.model, "the linear model (FMU)")
        self.freezing = (freezing or Freezing()).check()
        if self.freezing.fixed_frequency is None:
            raise WheelsetError([f"freezing = {self.freezing.strategy!r}: the state-space model "
                                 "needs one freezing frequency ('paper' or 'fixed')"], "freezing")
        problems = Kernel(1.0, alpha, beta).validate()
        L = matrices.model.length
        if not (np.isfinite(torque_position) and 0 <= torque_position <= L):
            problems.append(f"torque_position = {torque_position!r} m: must lie on the shaft, "
                            f"in [0, {L:g}] m")
        if not (isinstance(modes, int) and 1 <= modes <= matrices.n_dof):
            problems.append(f"modes = {modes!r}: must be an integer in [1, {matrices.n_dof}]")
        if problems:
            raise WheelsetError(problems, "linear model")
        self.matrices, self.params = matrices, params
        self.alpha, self.beta = float(alpha), float(beta)
        self.modes = modes
        self.constants = c = contact_constants(matrices, params)
        self.basis = Phi = rail_basis(matrices, modes, contact_dofs(params), c.tracks)
        full = rail_model(matrices, params, c)
        self.full_mass = full.M  # wheelset and track DOFs [kg, kg·m²]
        self.reduced = full.project(Phi)
        mesh = matrices.mesh
        n = Phi.shape[0]
        self.m = m = Phi.shape[1]
        tnode = int(np.argmin(np.abs(mesh.x - torque_position)))
        self.torque_position = float(mesh.x[tnode])
        L_, R_ = mesh.disc_nodes[0], mesh.disc_nodes[-1]
        S = np.zeros((n, len(INPUTS)))
        S[6 * tnode + 3, 0] = 1.0
        S[6 * L_ + 1, 1] = 1.0
        S[6 * R_ + 1, 2] = 1.0
        self._Fu = Phi.T @ S  # generalised input forces (m × inputs)
        self.radius = (matrices.model.discs[0].wheel_radius, matrices.model.discs[-1].wheel_radius)

        def row(node, dof):
            return Phi[6 * node + dof]

        self._disp = {"phiL": row(L_, 3), "phiR": row(R_, 3), "vL": row(L_, 1), "vR": row(R_, 1),
                      "wL": row(L_, 2), "wR": row(R_, 2)}
        rail = track_dofs(matrices, c.tracks)  # the rail under each wheel (track states)
        for key, r in zip(("yL", "yR"), rail or (None, None)):
            self._disp[key] = Phi[r] if r is not None else np.zeros(Phi.shape[1])
        self.state_names = tuple([f"eta_dot_{k}" for k in range(m)] + [f"eta_{k}" for k in range(m)])
        self._rows = self._output_rows()
        self._D = np.zeros((len(OUTPUTS), len(INPUTS)))

    def with_adhesion_scale(self, scale: float) -> "LinearWheelsetModel":
        """This model on another rail condition: μ(s, v) times ``scale`` [1]
        (:meth:`~wheelset_model.rail.adhesion.AdhesionLaw.scaled`).  The law enters only at the
        operating point (:func:`~wheelset_model.rail.terms.contact_terms`), so the copy shares
        the assembled and reduced matrices; ``scale = 1`` returns this model."""
        law = self.params.adhesion.scaled(scale)
        if law is self.params.adhesion:
            return self
        out = copy.copy(self)
        out.params = replace(self.params, adhesion=law)
        return out

    # -- pieces ---------------------------------------------------------------------------

    def modulus_factor(self, A_visc: float) -> complex:
        """E*/E = G*/G at the freezing frequency [1] (1 for A = 0)."""
        if A_visc == 0:
            return 1.0
        mat = ViscoelasticMaterial(Kernel(A_visc, self.alpha, self.beta))
        e, _ = mat.modulus_factors(self.freezing.fixed_frequency)
        return e

    def _output_rows(self):
        """Constant parts of C: rows per output before scaling by 1/v and b11."""
        d = self._disp
        rL, rR = self.radius
        eq28 = self.params.longitudinal == "eq28"
        Z = np.zeros(self.m)
        return {
            "twist": np.r_[Z, d["phiL"] - d["phiR"]],
            "kinL": np.r_[rL * d["phiL"] - d["wL"], Z],
            "kinR": np.r_[rR * d["phiR"] - d["wR"], Z],
            "creepL": np.r_[rL * d["phiL"] - (d["wL"] if eq28 else 0.0), Z],
            "creepR": np.r_[rR * d["phiR"] - (d["wR"] if eq28 else 0.0), Z],
            "disp": np.array([np.r_[Z, d[k]] for k in ("vL", "vR", "wL", "wR")]),
        }

    @property
    def normal_load_coupled(self) -> bool:
        """Whether the longitudinal force uses the actual normal load (μ0·ΔN term)."""
        p = self.params
        return p.normal_load_coupling and p.vertical and p.longitudinal != "off"

    def normal_load_rows(self, terms) -> np.ndarray:
        """``Cn`` with ΔN_i = Cn_i x [N], the load change through the contact: with the track
        as states ΔN_i = −k_H (v_i − y_i) (y_i: the rail under the wheel), in the point form
        −k_R v_i − b_R v̇_i (eq 23 without the rail-inertia term, ``docs/rail.md``); rows:
        left, right."""
        d, Z = self._disp, np.zeros(self.m)
        rel = [d[v] - d[y] for v, y in (("vL", "yL"), ("vR", "yR"))]
        return np.array([-terms.kR[i] * np.r_[Z, r] - terms.bR[i] * np.r_[r, Z]
                         for i, r in enumerate(rel)])

    def _output_matrices(self, terms, op):
        rows = self._rows
        C = np.vstack([rows["twist"], rows["kinL"] / op.speed, rows["kinR"] / op.speed,
                       terms.b11 * rows["creepL"], terms.b11 * rows["creepR"], rows["disp"]])
        if self.normal_load_coupled:  # T_i = μ0 N0 + b11 c_i + μ0 ΔN_i
            C[3:5] += terms.mu0 * self.normal_load_rows(terms)
        F0 = terms.mu0 * self.params.normal_load
        y0 = np.array([0.0, op.slip, op.slip, F0, F0, 0.0, 0.0, 0.0, 0.0])
        return C, self._D, y0

    def at(self, s0: float, v: float, A_visc: float = 0.0) -> OperatingModel:
        """State-space model at slip ``s0`` [1], speed ``v`` [m/s], viscosity ``A_visc`` [1].

        Raises
        ------
        WheelsetError
            Naming each bad value and its allowed range (|s0| < 1, v ≥ 1 km/h, A ≥ 0,
            finite numbers, positive storage modulus at the freezing frequency).
        """
        op = OperatingPoint(s0, v)
        problems = op.validate()
        if not (isinstance(A_visc, (int, float)) and np.isfinite(A_visc) and A_visc >= 0):
            problems.append(f"A = {A_visc!r}: must be a finite number >= 0 (0: elastic shaft)")
        if problems:
            raise WheelsetError(problems, "invalid operating point")
        e = self.modulus_factor(A_visc)
        terms = contact_terms(self.matrices, self.params, op, self.constants)
        red = self.reduced
        M, B, K = red.system(terms, self.params, e.real if A_visc else 1.0,
                             e.real if A_visc else 1.0)
        A = first_order(M, B, K)
        Minv_F = np.linalg.solve(M, self._Fu)
        Bin = np.vstack([Minv_F, np.zeros_like(Minv_F)])
        gamma_star = None
        if A_visc:
            gamma_star = Kernel(A_visc, self.alpha, self.beta).gamma_star
            # physical frozen roots: conjugate factor, upper half-plane (see module docstring)
            Mc, Bc, Kc = red.system(terms, self.params, np.conj(e), np.conj(e))
            A = self._realise(A, first_order(Mc, Bc, Kc))
        C, D, y0 = self._output_matrices(terms, op)
        return OperatingModel(A, Bin, C, D, y0, gamma_star, op, float(A_visc))

    @staticmethod
    def _realise(A_storage: np.ndarray, A_complex: np.ndarray) -> np.ndarray:
        lam, V = sla.eig(A_storage)
        tol = 1e-9 * max(np.abs(lam).max(), 1.0)
        # oscillating: Im λ above round-off and above 1e-3 |λ| (ζ < 0.9999995); a pair of
        # nearly equal real poles that the solver returns with a tiny imaginary part
        # (−29 283 ± 0.19i Hz with the track states) is not an oscillation to freeze
        up = np.where((lam.imag > max(tol, 1e-6)) & (lam.imag > OSCILLATING * np.abs(lam)))[0]
        W = np.linalg.inv(V)  # rows: left eigenvectors, W V = I
        target = sla.eigvals(A_complex)
        cand = target[target.imag > 0]
        cost = np.abs(lam[up][:, None] - cand[None, :])
        rows, cols = linear_sum_assignment(cost)
        if len(rows) != len(up):
            raise WheelsetError(["viscoelastic realisation: could not match the frozen roots"],
                                "linear model")
        Ar = A_storage.astype(complex)
        for i, j in zip(rows, cols):
            k = up[i]
            Ar += (cand[j] - lam[k]) * np.outer(V[:, k], W[k])
            Ar += np.conj(cand[j] - lam[k]) * np.outer(np.conj(V[:, k]), np.conj(W[k]))
        return Ar.real

    # -- python-control export --------------------------------------------------------------

    def to_statespace(self, s0: float, v: float, A_visc: float = 0.0):
        """``control.StateSpace`` at (s0 [1], v [m/s], A [1]) with named states, inputs and
        outputs (the FMU's names).  The constant ``y0`` is not part of the LTI model."""
        import control

        om = self.at(s0, v, A_visc)
        return control.ss(om.A, om.B, om.C, om.D, states=list(self.state_names),
                          inputs=list(INPUTS), outputs=list(OUTPUTS),
                          name="wheelset")

    def statespace_grid(self, slips, speeds, A_visc: float = 0.0) -> StateSpaceGrid:
        """``control.StateSpace`` models at every (s0, v) of ``slips`` [1] × ``speeds``
        [m/s] (viscosity ``A_visc`` [1]) in one call, as :meth:`to_statespace` each.

        Raises
        ------
        WheelsetError
            Naming every bad slip or speed (all points are checked before any is built).
        """
        import control

        slips = np.atleast_1d(np.asarray(slips, float))
        speeds = np.atleast_1d(np.asarray(speeds, float))
        problems = [p for s0 in slips for p in OperatingPoint(float(s0), 1.0).validate()]
        problems += [p for v in speeds for p in OperatingPoint(0.0, float(v)).validate()]
        if problems or not (slips.size and speeds.size):
            raise WheelsetError(problems or ["the grid needs at least one slip and one speed"],
                                "invalid operating grid")
        rows = []
        for i, s0 in enumerate(slips):
            row = []
            for j, v in enumerate(speeds):
                om = self.at(float(s0), float(v), A_visc)
                row.append(control.ss(om.A, om.B, om.C, om.D, states=list(self.state_names),
                                      inputs=list(INPUTS), outputs=list(OUTPUTS),
                                      name=f"wheelset_{i}_{j}"))
            rows.append(tuple(row))
        return StateSpaceGrid(slips, speeds, tuple(rows))


@dataclass(frozen=True)
class StateSpaceGrid:
    """Named ``control.StateSpace`` models over a grid of operating points.

    Attributes
    ----------
    slips : ndarray, shape (n_s,)
        Steady slips s0 [1].
    speeds : ndarray, shape (n_v,)
        Speeds v [m/s].
    systems : tuple of tuple of control.StateSpace
        ``systems[i][j]`` at ``(slips[i], speeds[j])``; each named ``wheelset_i_j``
        (python-control names cannot hold a '.') with the FMU's state, input and output
        names.
    """

    slips: np.ndarray
    speeds: np.ndarray
    systems: tuple

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.slips), len(self.speeds)

    def __getitem__(self, index):
        i, j = index
        return self.systems[i][j]

    def points(self):
        """Iterate over ``(s0 [1], v [m/s], system)``, slip-major."""
        for i, s0 in enumerate(self.slips):
            for j, v in enumerate(self.speeds):
                yield float(s0), float(v), self.systems[i][j]


def discretise(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation over a step ``h`` [s]:
    ``Φ = e^{A h}``, ``Γ = ∫₀ʰ e^{A τ} dτ B`` (one augmented matrix exponential; A may be
    singular)."""
    n, p = B.shape
    Z = np.zeros((n + p, n + p))
    Z[:n, :n] = A * h
    Z[:n, n:] = B * h
    E = sla.expm(Z)
    return E[:n, :n], E[:n, n:]
