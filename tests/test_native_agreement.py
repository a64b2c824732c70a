"""The native FMU's numbers: its C laws against the Python ones, its integrator's order and
stability, its eigenvalues, and whole runs against the pythonfmu FMU's runtime with exact
zero-order hold (``CoSimulation`` with ``discretisation = "exact"``, what WheelsetRail.fmu runs).

Interpretation of "within 1e-5 of each output's peak" (docs/fmu.md): the four wheel-centre
displacements are one quantity and share one scale, the largest of their peaks — in the paper
preset the longitudinal ones are not excited at all (peak 1e-13 m, round-off of the 6e-5 m
vertical motion), so their own peak would compare round-off with round-off.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from conftest import FmuInstance  # noqa: E402
from wheelset_model.fmu import interface as spec  # noqa: E402
from wheelset_model.fmu.native import export, method  # noqa: E402
from wheelset_model.rail.adhesion import ADHESION_PRESETS, adhesion_coefficient, adhesion_slope  # noqa: E402
from wheelset_model.rail.linear_model import OUTPUTS  # noqa: E402
from wheelset_model.units import kmh_to_ms  # noqa: E402

V40 = kmh_to_ms(40)
OUT = OUTPUTS + ("max_pole_real",)
DISPLACEMENTS = slice(5, 9)


def ramp(t, T):
    """s0 and v changing at every step (1 m/s²), torque and vertical forces changing too."""
    return {"s0": 0.005 + 0.002 * t / T, "v": V40 + t,
            "torque_excitation": 500 * math.sin(2 * math.pi * 15 * t),
            "vertical_force_left": 2000 * math.sin(2 * math.pi * 60 * t),
            "vertical_force_right": -800 * math.sin(2 * math.pi * 23 * t)}


def sweep(t, T):
    """s0 swept across the adhesion peak at 40 km/h (the slip pole crosses the axis)."""
    return {"s0": 0.010 + 0.003 * t / T, "v": V40,
            "torque_excitation": 100 * math.sin(2 * math.pi * 15 * t),
            "vertical_force_left": 1000 * math.sin(2 * math.pi * 40 * t),
            "vertical_force_right": 0.0}


def slow_crossing(t, T):
    """s0 through the adhesion peak slowly (2e-6 per step), an 80 Hz torque ripple: the slip
    pole is born from a pair splitting on the real axis, then crosses 0 (as in
    examples/slip_ramp.py, where a lost pole once showed as one step of max_pole_real = 0)."""
    return {"s0": 0.0114 + 0.0006 * t / T, "v": V40,
            "torque_excitation": 100 * math.sin(2 * math.pi * 80 * t),
            "vertical_force_left": 1000 * math.sin(2 * math.pi * 40 * t),
            "vertical_force_right": 0.0}


def braking(t, T):
    """Braking across the adhesion peak (s0 from -0.010 to -0.013 at 40 km/h)."""
    return {"s0": -0.010 - 0.003 * t / T, "v": V40,
            "torque_excitation": 50 * math.sin(2 * math.pi * 15 * t),
            "vertical_force_left": 500 * math.sin(2 * math.pi * 31 * t), "vertical_force_right": 0.0}


def high_speed(t, T):
    """200 -> 230 km/h with s0 ramping: the gyroscopic and creep terms change most."""
    return {"s0": 0.002 + 0.002 * t / T, "v": kmh_to_ms(200) + kmh_to_ms(30) * t / T,
            "torque_excitation": 300 * math.sin(2 * math.pi * 15 * t),
            "vertical_force_left": 500 * math.sin(2 * math.pi * 31 * t), "vertical_force_right": 0.0}


def speed_ramp(t, T):
    """Nonlinear contact: v ramping at 1 m/s², an 800 N·m torque sinusoid (slip swings of about
    ±2e-3 about s0 = 0.009, where the law's curvature shows), a 2 kN vertical force."""
    return {"contact_model": "nonlinear", "s0": 0.009, "v": V40 + t,
            "torque_excitation": 800 * math.sin(2 * math.pi * 15 * t),
            "vertical_force_left": 2000 * math.sin(2 * math.pi * 60 * t),
            "vertical_force_right": 0.0}


def nonlinear_sweep(t, T):
    """Nonlinear contact with s0 swept across the adhesion peak (the linearisation's slip pole
    crosses the axis, so ``stable`` changes) and the slip growing on the falling branch."""
    return {**sweep(t, T), "contact_model": "nonlinear"}


def viscous(t, T):
    """A viscoelastic shaft (A = 0.02 held, the paper's freezing) with s0 and v changing at
    every step as in :func:`ramp`: the realisation is rebuilt at every step."""
    return {**ramp(t, T), "A": 0.02}


def viscous_nonlinear(t, T):
    """A = 0.05 held with the full adhesion law, v ramping and the torque sinusoid."""
    return {**speed_ramp(t, T), "A": 0.05}


def wet_patch(t, T):
    """A wet patch: adhesion_scale 1 → 0.4 at T/3, → 0.7 at 2T/3 (the rail drying), with s0,
    v and the excitations of :func:`ramp` changing at every step."""
    return {**ramp(t, T), "adhesion_scale": 1.0 if t < T / 3 else (0.4 if t < 2 * T / 3 else 0.7)}


def wet_nonlinear(t, T):
    """The wet patch of :func:`wet_patch` with the full adhesion law (:func:`speed_ramp`)."""
    return {**speed_ramp(t, T), "adhesion_scale": wet_patch(t, T)["adhesion_scale"]}


def run_both(path, tmp, preset, h, steps, inputs):
    first = inputs(0.0, steps * h)
    nat = FmuInstance(path, tmp, "n", **first)
    sim = spec.build_simulation({**spec.defaults(), "preset": preset, "discretisation": "exact",
                                 **first})
    first.pop("contact_model", None)
    Yn, Yp, Sn, Sp = [], [], [], []
    for i in range(steps):
        u = inputs(i * h, steps * h)
        u.pop("contact_model", None)
        for k, v in u.items():
            nat.set(k, v)
        nat.step(h)
        Yn.append(nat.get(*OUT))
        Sn.append(nat.stable())
        sim.set_inputs(**u)
        sim.step(h)
        out = sim.outputs()
        Yp.append([out[k] for k in OUT])
        Sp.append(out["stable"])
    nat.close()
    return np.array(Yn), np.array(Yp), Sn, Sp


def scales(Y):
    peaks = np.abs(Y[:, :-1]).max(axis=0)
    peaks[DISPLACEMENTS] = peaks[DISPLACEMENTS].max()
    return peaks


CASES = [(p, h, case) for p in ("full", "paper") for h in (1e-3, 1e-4) for case in ("ramp", "sweep")]
CASES += [(p, 1e-3, "slow") for p in ("full", "paper")]
CASES += [("full", 1e-3, "braking"), ("full", 1e-3, "high_speed")]
CASES += [(p, h, "nonlinear") for p in ("full", "paper") for h in (1e-3, 1e-4)]
CASES += [(p, 1e-3, "nonlinear_sweep") for p in ("full", "paper")]
CASES += [(p, h, "viscous") for p in ("full", "paper") for h in (1e-3, 1e-4)]
CASES += [(p, 1e-3, "viscous_nonlinear") for p in ("full", "paper")]
CASES += [(p, 1e-3, c) for p in ("full", "paper") for c in ("wet", "wet_nonlinear")]


@pytest.mark.parametrize("preset,h,case", CASES, ids=[f"{p}-{h:g}-{c}" for p, h, c in CASES])
def test_native_equals_exact_zero_order_hold(native_fmus, tmp_path, preset, h, case):
    steps = 300 if h == 1e-3 else 600
    Yn, Yp, Sn, Sp = run_both(native_fmus[preset], tmp_path, preset, h, steps,
                              {"ramp": ramp, "sweep": sweep, "slow": slow_crossing,
                               "braking": braking, "high_speed": high_speed,
                               "nonlinear": speed_ramp, "nonlinear_sweep": nonlinear_sweep,
                               "viscous": viscous, "viscous_nonlinear": viscous_nonlinear,
                               "wet": wet_patch, "wet_nonlinear": wet_nonlinear}[case])
    err = np.abs(Yn[:, :-1] - Yp[:, :-1]).max(axis=0) / scales(Yp)
    assert err.max() <= 1e-5, dict(zip(OUTPUTS, err))
    assert np.abs(Yn[:, -1] - Yp[:, -1]).max() <= 1e-5  # max_pole_real [1/s]
    assert Sn == Sp
    if case.startswith("wet"):  # the patch acts: the adhesion force drops to about 0.4
        k = steps // 3
        assert 0.35 < Yn[k + 1, 3] / Yn[k - 1, 3] < 0.45, (Yn[k - 1, 3], Yn[k + 1, 3])
    if case in ("sweep", "slow", "braking", "nonlinear_sweep"):  # across the boundary
        assert True in Sp and False in Sp
        assert Yp[:, -1].max() > 1.0


def test_nonlinear_contact_state_round_trip_and_outputs(native_fmus, tmp_path):
    """With the full adhesion law (paper preset: N_i = N0): a restored state repeats the run bit
    for bit, and the adhesion forces are μ(s_i, v)·N0 at the actual slips, away from the
    linearisation at this amplitude."""
    fmu = native_fmus["paper"]
    f = FmuInstance(fmu, tmp_path, s0=0.011, contact_model="nonlinear")
    g = FmuInstance(fmu, tmp_path, "lin", s0=0.011)
    for x in (f, g):
        x.set("torque_excitation", 3000.0)
        x.step(1e-3, 40)
    st = f.f.getFMUstate()
    f.step(1e-3, 30)
    names = ("wheel_twist", "slip_left", "slip_right", "adhesion_force_left",
             "adhesion_force_right")
    y1 = f.get(*names)
    f.f.setFMUstate(f.f.deSerializeFMUstate(f.f.serializeFMUstate(st)))
    f.step(1e-3, 30)
    np.testing.assert_array_equal(f.get(*names), y1)
    assert f.f.getString([f.vr["contact_model"]])[0] == b"nonlinear"
    g.step(1e-3, 30)
    lin = spec.build_simulation({**spec.defaults(), "preset": "paper"}).model
    law, N0 = lin.params.adhesion, lin.params.normal_load
    from wheelset_model.rail.adhesion import adhesion_coefficient

    mu = [float(adhesion_coefficient(s, f.get("v")[0], law)) for s in y1[1:3]]
    np.testing.assert_allclose(y1[3:], np.multiply(mu, N0), rtol=1e-12)
    assert abs(g.get("adhesion_force_left")[0] - y1[3]) > 1e-4 * abs(y1[3])
    f.f.freeFMUstate(st)
    f.close()
    g.close()


# -- the laws and kernels in C, compiled alone --------------------------------------------------

@pytest.fixture(scope="module")
def core_lib(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    tmp = tmp_path_factory.mktemp("core")
    src = export.c_source_dir()
    lib = tmp / "core.so"
    files = [str(src / f) for f in export.NUMERIC_SOURCES]
    subprocess.run([cc, *export.CFLAGS, "-shared", f"-I{src}", *files, "-fvisibility=default",
                    "-o", str(lib), "-lm"], check=True)
    return ctypes.CDLL(str(lib))


class Law(ctypes.Structure):
    _fields_ = [("a", ctypes.c_double), ("b", ctypes.c_double), ("c", ctypes.c_double),
                ("rho", ctypes.c_double)]


def test_adhesion_law_in_c_equals_python(core_lib):
    law = ADHESION_PRESETS["paper"].with_rho(0.005)
    c_law = Law(law.a, law.b * 3.6, law.c, law.rho)  # b per m/s of slip velocity (SI)
    mu, slope = ctypes.c_double(), ctypes.c_double()
    core_lib.wsn_adhesion.argtypes = [ctypes.POINTER(Law), ctypes.c_double, ctypes.c_double,
                                      ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double)]
    for v in (kmh_to_ms(1), V40, kmh_to_ms(300)):
        for s in (-0.9, -0.02, -1e-4, 0.0, 1e-6, 0.005, 0.0137, 0.2, 0.95):
            core_lib.wsn_adhesion(ctypes.byref(c_law), s, v, ctypes.byref(mu), ctypes.byref(slope))
            assert mu.value == pytest.approx(float(adhesion_coefficient(s, v, law)), rel=1e-14,
                                             abs=1e-300)
            assert slope.value == pytest.approx(float(adhesion_slope(s, v, law)), rel=1e-13,
                                                abs=1e-300)
    wet = law.scaled(0.4)  # adhesion_scale: a and c scaled, so mu and its slope are 0.4 times
    c_wet = Law(wet.a, wet.b * 3.6, wet.c, wet.rho)
    for s in (-0.02, 0.005, 0.0137, 0.2):
        core_lib.wsn_adhesion(ctypes.byref(c_wet), s, V40, ctypes.byref(mu), ctypes.byref(slope))
        assert mu.value == pytest.approx(0.4 * float(adhesion_coefficient(s, V40, law)), rel=1e-14)
        assert slope.value == pytest.approx(0.4 * float(adhesion_slope(s, V40, law)), rel=1e-13)


def _eig_c(core_lib, A):
    n = A.shape[0]
    a = np.ascontiguousarray(A, float).copy()
    wr, wi = np.zeros(n), np.zeros(n)
    p = ctypes.POINTER(ctypes.c_double)
    core_lib.wsn_eigenvalues.argtypes = [p, ctypes.c_int, p, p]
    rc = core_lib.wsn_eigenvalues(a.ctypes.data_as(p), n, wr.ctypes.data_as(p), wi.ctypes.data_as(p))
    assert rc == 0
    return wr + 1j * wi


def test_gauss_jordan_inverse_in_c_equals_lapack(core_lib):
    """The step's iteration matrix is inverted in place (wsn_invert): against numpy's inverse on
    random matrices that need row interchanges, and a singular one is reported."""
    p = ctypes.POINTER(ctypes.c_double)
    core_lib.wsn_invert.argtypes = [p, ctypes.POINTER(ctypes.c_int), ctypes.c_size_t, p]
    rng = np.random.default_rng(11)
    for n in (1, 3, 17, 34):
        A = rng.standard_normal((n, n))
        A[0, 0] = 1e-9  # the first pivot must come from another row
        a = np.asfortranarray(A).copy()
        piv, col = (ctypes.c_int * n)(), np.zeros(n)
        assert core_lib.wsn_invert(a.ctypes.data_as(p), piv, n, col.ctypes.data_as(p)) == 0
        ref = np.linalg.inv(A)
        tol = 1e-13 * np.linalg.cond(A) * np.abs(ref).max()
        np.testing.assert_allclose(a, ref, rtol=0, atol=tol)
        assert piv[0] != 0 or n == 1
    a = np.asfortranarray(np.ones((3, 3)))
    piv, col = (ctypes.c_int * 3)(), np.zeros(3)
    assert core_lib.wsn_invert(a.ctypes.data_as(p), piv, 3, col.ctypes.data_as(p)) == -1


def test_lu_solve_in_c_equals_lapack(core_lib):
    """The step's iteration matrix in LU form (wsn_lu_factor, for steps of few solves): a solve
    with its factors against numpy's on random matrices that need row interchanges, columns
    padded to whole vectors as the step keeps them (one block and two), and a singular one is
    reported."""
    p, i = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    core_lib.wsn_lu_factor.argtypes = [p, p, i, i, ctypes.c_size_t, ctypes.c_size_t, p, p]
    core_lib.wsn_lu_apply.argtypes = [p, p, ctypes.c_size_t, ctypes.c_size_t, p, p, p]
    rng = np.random.default_rng(12)
    for n in (1, 3, 5, 17, 34, 40):
        ld = -(-n // 4) * 4
        A = rng.standard_normal((n, n))
        A[0, 0] = 1e-9  # the first pivot must come from another row
        a, Li = np.zeros((ld, n), order="F"), np.zeros((ld, n), order="F")
        a[:n, :n] = A
        perm, piv = (ctypes.c_int * n)(), (ctypes.c_int * n)()
        xm, ym, t, x = (np.zeros(ld) for _ in range(4))
        assert core_lib.wsn_lu_factor(a.ctypes.data_as(p), Li.ctypes.data_as(p), perm, piv, n,
                                      ld, xm.ctypes.data_as(p), ym.ctypes.data_as(p)) == 0
        for _ in range(3):
            rhs = rng.standard_normal(n)
            b = np.ascontiguousarray(rhs[np.array(perm[:n])])
            core_lib.wsn_lu_apply(a.ctypes.data_as(p), Li.ctypes.data_as(p), n, ld,
                                  b.ctypes.data_as(p), t.ctypes.data_as(p), x.ctypes.data_as(p))
            ref = np.linalg.solve(A, rhs)
            tol = 1e-13 * np.linalg.cond(A) * np.abs(ref).max()
            np.testing.assert_allclose(x[:n], ref, rtol=0, atol=tol)
        assert piv[0] != 0 or n == 1
    a, Li = np.asfortranarray(np.ones((4, 3))), np.zeros((4, 3), order="F")
    a[3] = 0.0
    perm, piv, xm, ym = (ctypes.c_int * 3)(), (ctypes.c_int * 3)(), np.zeros(4), np.zeros(4)
    assert core_lib.wsn_lu_factor(a.ctypes.data_as(p), Li.ctypes.data_as(p), perm, piv, 3, 4,
                                  xm.ctypes.data_as(p), ym.ctypes.data_as(p)) == -1


def test_eigenvalues_in_c_equal_lapack(core_lib):
    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 30):
        A = rng.standard_normal((n, n))
        got, ref = np.sort_complex(_eig_c(core_lib, A)), np.sort_complex(np.linalg.eigvals(A))
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10 * max(1, np.abs(ref).max()))
    from wheelset_model.fmu.native import native_model

    nm = native_model(spec.build_simulation(spec.defaults()).model)
    A = nm.state_matrix(0.009, V40)
    got, ref = _eig_c(core_lib, A), np.linalg.eigvals(A)
    for lam in ref[np.abs(ref) < 3000]:  # every low pole to 1e-8 1/s
        assert np.abs(got - lam).min() < 1e-8, lam


# -- the integrator -----------------------------------------------------------------------------

def test_rational_approximation_order_and_stability():
    import math

    k = method.ORDER
    g, p = method.restricted_approximation(k)
    c = method.partial_fractions(k, g)
    z = np.array([0.3 + 0.2j, -2.0, 1j, -50 + 3j])
    R = sum(cj / (1 - g * z) ** (j + 1) for j, cj in enumerate(c))
    np.testing.assert_allclose(R, method.stability(z, k, g), rtol=1e-12)
    # order k: the series of e^z (1 - γz)^k equals P(z) through z^(k-1) by construction, its
    # z^k coefficient vanishes (γ's condition), the z^(k+1) one does not (so not order k + 1)
    q = [math.comb(k, j) * (-g) ** j for j in range(k + 1)]
    series = np.convolve([1.0 / math.factorial(j) for j in range(k + 2)], q)[:k + 2]
    np.testing.assert_allclose(series[:k], p, rtol=1e-13, atol=1e-15)
    assert abs(series[k]) < 1e-13 and abs(series[k + 1]) > 1e-6
    x = 0.1  # and the error e^x - R(x) is that term's (measured 1.22 times it: the next terms)
    assert abs(np.exp(x) - method.stability(x, k, g)) == pytest.approx(
        abs(series[k + 1]) * x ** (k + 1), rel=0.3)
    y = np.linspace(0, 1e4, 200001)
    assert np.abs(method.stability(1j * y, k, g)).max() <= 1 + 1e-12  # A-stable
    assert abs(method.stability(-1e12, k, g)) < 1e-10  # L-stable: R(z) ~ 1/z
    assert method.substeps(1e-3) == 2 and method.substeps(1e-4) == 1  # substeps of 0.5 ms


def test_the_reports_check_against_exact_zoh(native_fmus):
    """``analysis.native_check`` (the report's native-FMU section): the ramp at both steps, the
    nonlinear contact (a start-only parameter) and the viscoelastic shaft."""
    from wheelset_model.analysis import native_check as nc

    runs = [(nc.ramp_inputs, 1e-3), (nc.ramp_inputs, 1e-4), (nc.nonlinear_inputs, 1e-3),
            (nc.viscous_inputs, 1e-3)]
    for inputs, h in runs:
        r = nc.native_against_exact(native_fmus["full"], h=h, steps=150, inputs=inputs)
        assert r["output_error"] <= 1e-5 and r["pole_error"] <= 1e-5 and r["stable_identical"]
        assert r["output_error"] > 0  # a different integrator: not the same numbers by accident
