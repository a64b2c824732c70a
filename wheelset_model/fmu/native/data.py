"""The native FMU's model data, taken out of :class:`~wheelset_model.rail.linear_model.LinearWheelsetModel`.

Across operating points (s0 [1], v [m/s]) the reduced second-order system of eq 31,
``M̄ η̈ + B(p) η̇ + K(p) η = F u``, changes only through a few scalars (``rail.statespace``):

    B(p) = B_0 + b11·B_b11 + (1/v)·B_lat + μ0·B_N + ω0·B_G
    K(p) = K_0 + μ0·K_N + ω0²·K_spin

with ``b11 = N0·dμ/ds(s0, v)/v`` and ``μ0 = μ(s0, v)`` from the adhesion law (eqs 20, 21, 26,
27), ``ω0 = v/r̄``; the lateral creep terms are Kalker's f_ij/v.  The pieces are found by
evaluating the library's own :meth:`~wheelset_model.rail.statespace.AffineModel.system` with
one coefficient switched on at a time, so the physics has one source;
:func:`native_model` then rebuilds ``A(p)`` from them at several operating points and refuses
to export when it differs from ``LinearWheelsetModel.at`` by more than round-off.

The outputs ``y = C(p) x + y0(p)`` (``x = [η̇; η]``) split the same way: fixed rows (twist,
displacements), the kinematic slip rows times 1/v, the creep rows times b11 and the
normal-load rows times μ0 (eq 27 with the actual normal load, ``docs/nonlinear.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from wheelset_model.errors import WheelsetError
from wheelset_model.rail.adhesion import AdhesionLaw, adhesion_coefficient, adhesion_slope
from wheelset_model.rail.linear_model import LinearWheelsetModel
from wheelset_model.rail.nonlinear import NonlinearWheelsetModel
from wheelset_model.rail.statespace import first_order
from wheelset_model.rail.terms import OperatingPoint, contact_terms
from wheelset_model.units import KMH_PER_MS

#: Operating points at which the rebuilt A(p), B, C(p), y0(p) are checked (s0 [1], v [m/s]).
CHECK_POINTS = ((0.009, 40.0 / KMH_PER_MS), (0.002, 5.0 / KMH_PER_MS), (-0.02, 120.0 / KMH_PER_MS),
                (0.05, 300.0 / KMH_PER_MS))
#: Largest relative difference accepted between the rebuilt and the library's matrices.
CHECK_TOLERANCE = 1e-11


@dataclass(frozen=True)
class NativeModel:
    """Everything the C runtime needs, SI.

    Attributes
    ----------
    m : int
        Reduced coordinates (state ``x = [η̇; η]`` has ``2m`` entries).
    M : ndarray (m, m)
        M̄ of eq 31 (constant) [kg].
    B0, B_b11, B_lat, B_N, B_G : ndarray (m, m)
        Pieces of B(p) (coefficients 1, b11 [N·s/m], 1/v [s/m], μ0 [1], ω0 [rad/s]).
    K0, K_N, K_spin : ndarray (m, m)
        Pieces of K(p) (coefficients 1, μ0, ω0²).
    F : ndarray (m, 3)
        Generalised forces of the inputs ``torque_excitation``, ``vertical_force_left/right``.
    C_fixed : ndarray (5, 2m)
        Rows of ``wheel_twist`` and the four wheel-centre displacements.
    C_kin, C_creep, C_normal : ndarray (2, 2m)
        Slip rows (times 1/v), creep-force rows (times b11), normal-load rows (times μ0).
    law : dict
        Adhesion law (eqs 20–21): ``a``, ``c`` [1], ``b`` per m/s of slip velocity [s/m],
        ``rho`` [1] (the FMU parameter ``rho_ad``).
    normal_load : float
        N0 [N].
    spin_per_speed : float
        ω0/v = 1/r̄ [1/m].
    constants : dict
        The build-time parameters (FMU variable name -> value) fixed in this model.
    transform : ndarray (2m, 2m)
        T with ``x_native = T x_library``: the native coordinates have M̄ = I (``q' = Lᵀ q``,
        ``M̄ = L Lᵀ``), which saves a product with M̄⁻¹ in every stage of the step.
    Fc : ndarray (m, 2)
        Nonlinear contact (:mod:`wheelset_model.rail.nonlinear`): generalised forces of the
        two wheel-force deviations f_c [N]; the creeps are ``C_creep x`` and the load
        deviations ``C_normal x``.
    coupling_norm : float
        ‖C_c B_c‖₂ [1/kg], the substep rule's factor.
    contact_active, loads : bool
        The longitudinal contact term is on; the actual normal load N0 + C_normal x enters
        the wheel force (``normal_load_coupling``).
    B_visc, K_visc : ndarray (m, m)
        The shaft's parts of B (Rayleigh b·K_s) and K (K_s) that scale with the complex modulus
        E*/E of a viscoelastic shaft.
    visc_factor : complex
        d with E*/E = 1 + A·d at the freezing frequency (the kernel transforms are linear in A).
    freezing_frequency : float
        The build's freezing frequency [rad/s].
    """

    m: int
    M: np.ndarray
    B0: np.ndarray
    B_b11: np.ndarray
    B_lat: np.ndarray
    B_N: np.ndarray
    B_G: np.ndarray
    K0: np.ndarray
    K_N: np.ndarray
    K_spin: np.ndarray
    F: np.ndarray
    C_fixed: np.ndarray
    C_kin: np.ndarray
    C_creep: np.ndarray
    C_normal: np.ndarray
    law: dict
    normal_load: float
    spin_per_speed: float
    constants: dict
    transform: np.ndarray
    Fc: np.ndarray
    coupling_norm: float
    contact_active: bool
    loads: bool
    B_visc: np.ndarray
    K_visc: np.ndarray
    visc_factor: complex
    freezing_frequency: float

    # -- the model rebuilt from the pieces (what the C code computes) -----------------------

    def coefficients(self, s0: float, v: float, rho: float | None = None) -> dict:
        """μ0, dμ/ds [1], b11 [N·s/m], 1/v [s/m], ω0 [rad/s] at (s0 [1], v [m/s]): the
        library's adhesion law (eqs 20, 26) with this model's constants."""
        law = AdhesionLaw(a=self.law["a"], b=self.law["b"] / KMH_PER_MS, c=self.law["c"],
                          rho=self.law["rho"] if rho is None else rho)
        mu, slope = float(adhesion_coefficient(s0, v, law)), float(adhesion_slope(s0, v, law))
        return {"mu0": mu, "slope": slope, "b11": self.normal_load * slope / v,
                "inv_v": 1.0 / v, "omega0": self.spin_per_speed * v}

    def system(self, s0: float, v: float):
        """(M̄, B(p), K(p)) rebuilt from the pieces."""
        c = self.coefficients(s0, v)
        B = (self.B0 + c["b11"] * self.B_b11 + c["inv_v"] * self.B_lat + c["mu0"] * self.B_N
             + c["omega0"] * self.B_G)
        K = self.K0 + c["mu0"] * self.K_N + c["omega0"] ** 2 * self.K_spin
        return self.M, B, K

    def state_matrix(self, s0: float, v: float) -> np.ndarray:
        return first_order(*self.system(s0, v))

    def structure_matrix(self, s0: float, v: float) -> np.ndarray:
        """A0 of the nonlinear contact: the state matrix without the b11 and μ0·ΔN terms,
        which f_c carries (what the C runtime integrates with ``contact_model = nonlinear``)."""
        c = self.coefficients(s0, v)
        B = self.B0 + c["inv_v"] * self.B_lat + c["omega0"] * self.B_G
        return first_order(self.M, B, self.K0 + c["omega0"] ** 2 * self.K_spin)

    def viscous_state_matrix(self, s0: float, v: float, A: float) -> np.ndarray:
        """The realised state matrix of a viscoelastic shaft (A > 0 [1]), built from the pieces
        by the library's realisation (``LinearWheelsetModel._realise``): the reference of the
        C runtime's ``wsn_realise``."""
        M, B, K = self.system(s0, v)
        e = 1.0 + A * self.visc_factor
        storage = first_order(M, B + (e.real - 1) * self.B_visc, K + (e.real - 1) * self.K_visc)
        ec = np.conj(e) - 1.0
        frozen = first_order(M, B + ec * self.B_visc, K + ec * self.K_visc)
        return LinearWheelsetModel._realise(storage, frozen)

    def input_matrix(self) -> np.ndarray:
        MF = np.linalg.solve(self.M, self.F)
        return np.vstack([MF, np.zeros_like(MF)])

    def output(self, s0: float, v: float):
        """(C(p), y0(p)) in the order of ``rail.linear_model.OUTPUTS``."""
        c = self.coefficients(s0, v)
        kin = self.C_kin / v
        force = c["b11"] * self.C_creep + c["mu0"] * self.C_normal
        C = np.vstack([self.C_fixed[:1], kin, force, self.C_fixed[1:]])
        F0 = c["mu0"] * self.normal_load
        return C, np.array([0.0, s0, s0, F0, F0, 0.0, 0.0, 0.0, 0.0])


def _pieces(lin: LinearWheelsetModel):
    """The operating-point pieces of (M̄, B, K), from ``AffineModel.system``."""
    params, red = lin.params, lin.reduced
    terms = contact_terms(lin.matrices, params, OperatingPoint(0.0, 1.0), lin.constants)
    zero = tuple(0.0 for _ in terms.b22)
    base = replace(terms, mu0=0.0, slope=0.0, b11=0.0, b22=zero, b23=zero, b33=zero, omega0=0.0)
    M, B0, K0 = red.system(base, params)

    def diff(**change):
        Mx, Bx, Kx = red.system(replace(base, **change), params)
        if np.abs(Mx - M).max() > 0:
            raise WheelsetError(["native export: the mass matrix depends on the operating point"],
                                "native FMU")
        return Bx - B0, Kx - K0

    Bs, Ks = red.system(base, params, 2.0, 2.0)[1:]  # the shaft's modulus-scaled parts
    B_visc, K_visc = Bs - B0, Ks - K0
    B_b11, _ = diff(b11=1.0)
    B_lat, _ = diff(b22=terms.b22, b23=terms.b23, b33=terms.b33)  # f_ij/v at v = 1 m/s
    B_N, K_N = diff(mu0=1.0)
    B_G, K_spin = diff(omega0=1.0)  # B is linear, K quadratic in ω0 (eq 12)
    return M, B0, B_b11, B_lat, B_N, B_G, K0, K_N, K_spin, B_visc, K_visc


def _output_rows(lin: LinearWheelsetModel):
    rows = lin._rows
    terms = contact_terms(lin.matrices, lin.params, OperatingPoint(0.0, 1.0), lin.constants)
    normal = (lin.normal_load_rows(terms) if lin.normal_load_coupled
              else np.zeros((2, 2 * lin.m)))
    return (np.vstack([rows["twist"], rows["disp"]]), np.vstack([rows["kinL"], rows["kinR"]]),
            np.vstack([rows["creepL"], rows["creepR"]]), normal)


def native_model(lin: LinearWheelsetModel, constants: dict | None = None) -> NativeModel:
    """The native FMU's data for ``lin`` (elastic shaft), checked against ``lin.at``.

    Raises
    ------
    WheelsetError
        When the rebuilt model differs from the library's at any of :data:`CHECK_POINTS`
        by more than :data:`CHECK_TOLERANCE` (relative), naming the matrix and the point.
    """
    M, *BK = _pieces(lin)
    if lin.params.longitudinal == "off":
        BK[1] = np.zeros_like(BK[1])
    # coordinates with M̄ = I: q = L⁻ᵀ q', M̄ = L Lᵀ (Cholesky); X -> L⁻¹ X L⁻ᵀ
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    B0, B_b11, B_lat, B_N, B_G, K0, K_N, K_spin, B_visc, K_visc = (Li @ X @ Li.T for X in BK)
    T_inv = np.kron(np.eye(2), Li.T)  # x = T⁻¹ x'
    C_fixed, C_kin, C_creep, C_normal = (C @ T_inv for C in _output_rows(lin))
    law = lin.params.adhesion
    nl = NonlinearWheelsetModel(lin).at(*CHECK_POINTS[0])
    nm = NativeModel(
        m=lin.m, M=np.eye(lin.m), B0=B0, B_b11=B_b11, B_lat=B_lat, B_N=B_N, B_G=B_G, K0=K0,
        K_N=K_N, K_spin=K_spin, F=Li @ lin._Fu, C_fixed=C_fixed, C_kin=C_kin, C_creep=C_creep,
        C_normal=C_normal, transform=np.kron(np.eye(2), L.T),
        law={"a": law.a, "b": law.b * KMH_PER_MS, "c": law.c, "rho": law.rho},
        normal_load=float(lin.params.normal_load),
        spin_per_speed=float(contact_terms(lin.matrices, lin.params, OperatingPoint(0.0, 1.0),
                                           lin.constants).omega0),
        constants=dict(constants or {}), Fc=(np.kron(np.eye(2), L.T) @ nl.Bc)[:lin.m],
        coupling_norm=float(np.linalg.norm(nl.Cc @ nl.Bc, 2)), contact_active=bool(nl.active),
        loads=nl.Cn is not None, B_visc=B_visc, K_visc=K_visc,
        visc_factor=complex(lin.modulus_factor(1.0)) - 1.0,
        freezing_frequency=float(lin.freezing.fixed_frequency))
    problems = check_native_model(nm, lin)
    if problems:
        raise WheelsetError(problems, "native FMU export")
    return nm


def check_native_model(nm: NativeModel, lin: LinearWheelsetModel) -> list[str]:
    """Every difference beyond :data:`CHECK_TOLERANCE` between ``nm`` rebuilt and ``lin.at``."""
    problems = []

    def rel(a, b):
        return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))

    T = nm.transform
    Ti = np.linalg.inv(T)
    nonlinear = NonlinearWheelsetModel(lin)
    for s0, v in CHECK_POINTS:
        om, nom = lin.at(s0, v), nonlinear.at(s0, v)
        C, y0 = nm.output(s0, v)
        Bc = np.vstack([nm.Fc, np.zeros_like(nm.Fc)])
        Cn = nom.Cn if nom.Cn is not None else np.zeros_like(nom.Cc)
        for name, mine, ref in (("A", nm.state_matrix(s0, v), T @ om.A @ Ti),
                                ("B", nm.input_matrix(), T @ om.B), ("C", C, om.C @ Ti),
                                ("y0", y0, om.y0), ("A0", nm.structure_matrix(s0, v),
                                                    T @ nom.A0 @ Ti), ("B_c", Bc, T @ nom.Bc),
                                ("C_c", nm.C_creep, nom.Cc @ Ti),
                                ("C_n", nm.C_normal if nm.loads else 0 * nm.C_normal, Cn @ Ti)):
            e = rel(mine, ref)
            if not e <= CHECK_TOLERANCE:
                problems.append(f"{name} at s0 = {s0:g}, v = {v:g} m/s differs by {e:.3g} "
                                f"(relative; allowed {CHECK_TOLERANCE:g})")
    for A in VISC_CHECK:  # E*/E linear in A, and the realisation rebuilt from the pieces
        e = complex(lin.modulus_factor(A))
        if not abs(e - (1.0 + A * nm.visc_factor)) <= 1e-13:
            problems.append(f"E*/E at A = {A:g} is not linear in A ({e} vs "
                            f"{1.0 + A * nm.visc_factor})")
        s0, v = CHECK_POINTS[0]
        e = rel(nm.viscous_state_matrix(s0, v, A), T @ lin.at(s0, v, A).A @ Ti)
        if not e <= VISC_TOLERANCE:
            problems.append(f"the viscoelastic realisation at A = {A:g} differs by {e:.3g} "
                            f"(relative; allowed {VISC_TOLERANCE:g})")
    return problems


#: Viscosities at which the viscoelastic pieces are checked [1], and the tolerance of the
#: realisation (two eigen-decompositions of matrices equal to round-off).
VISC_CHECK = (0.02,)
VISC_TOLERANCE = 1e-8

#: Slips [1] and speeds [km/h] of the build-time pole scan (:func:`pole_scan`).
SCAN_SLIPS = tuple(np.concatenate([-np.geomspace(1e-4, 0.9, 8), [0.0], np.geomspace(1e-4, 0.9, 14)]))
SCAN_SPEEDS_KMH = (1.0, 5.0, 20.0, 40.0, 80.0, 160.0, 300.0)
#: Poles with Re λ above this count as "near the axis" in the scan [1/s].
NEAR_AXIS = -5.0
#: K(p) is singular (the free rotation: a zero pole) when its smallest singular value is below
#: this fraction of the largest.
SINGULAR = 1e-13


@dataclass(frozen=True)
class PoleScan:
    """What the build learns about the poles over the operating grid.

    Attributes
    ----------
    track_radius : float
        Twice the largest |λ| [1/s] of any pole with Re λ > :data:`NEAR_AXIS` on the grid: the
        native runtime tracks every pole inside it.
    candidates : int
        Most poles (without the zero) inside that radius at a point.
    has_zero : bool
        Every point has the free rotation's zero pole: K(p) has a null vector (smallest
        singular value below :data:`SINGULAR` of the largest), so A(p) has λ = 0 exactly;
        numerically it shows as |λ| up to about 3e-5 1/s where the model is stiffest.
    zero_vector : ndarray (m,)
        That null vector (unit; the same at every point, checked), zeros without it.
    """

    track_radius: float
    candidates: int
    has_zero: bool
    zero_vector: np.ndarray


def pole_scan(nm: NativeModel) -> PoleScan:
    """Eigenvalues of ``nm`` over :data:`SCAN_SLIPS` × :data:`SCAN_SPEEDS_KMH`."""
    near, tables = 0.0, []
    has_zero = True
    z0 = np.linalg.svd(nm.system(0.009, 11.0)[2])[2][-1]
    for v_kmh in SCAN_SPEEDS_KMH:
        for s0 in SCAN_SLIPS:
            v = v_kmh / KMH_PER_MS
            K = nm.system(float(s0), v)[2]
            sv = np.linalg.svd(K, compute_uv=False)
            singular = bool(sv[-1] < SINGULAR * sv[0]
                            and np.linalg.norm(K @ z0) < SINGULAR * sv[0])
            has_zero &= singular
            lam = np.linalg.eigvals(nm.state_matrix(float(s0), v))
            if singular:
                lam = np.delete(lam, np.argmin(np.abs(lam)))
            tables.append(lam)
            close = lam[lam.real > NEAR_AXIS]
            if close.size:
                near = max(near, float(np.abs(close).max()))
    radius = 2.0 * max(near, 1.0)
    count = max(int(np.sum(np.abs(lam) <= radius)) for lam in tables)
    return PoleScan(radius, count, has_zero, z0 if has_zero else np.zeros(nm.m))
