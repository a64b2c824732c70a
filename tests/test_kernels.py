"""The compiled kernels of the time stepping (``wheelset_model.stepping.kernels``): each against
an independent numpy formulation, and the compiled code against its own source run interpreted."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wheelset_model import assemble
from wheelset_model.axle.modelfile import default_model
from wheelset_model.rail.terms import rail_preset
from wheelset_model.rail.adhesion import adhesion_slope
from wheelset_model.rail.linear_model import LinearWheelsetModel
from wheelset_model.rail.nonlinear import MAX_CONTACT_RATE_STEP, NonlinearWheelsetModel
from wheelset_model.stepping import etd_kernels, kernels
from wheelset_model.stepping.nonlinear_integrator import NonlinearIntegrator, phi_functions

ROOT = Path(__file__).resolve().parents[1]
V40 = 40.0 / 3.6

#: a short nonlinear run of the model pickled in argv[1] (full preset, 8 modes): torque pulses,
#: 1 ms steps (10 substeps)
RUN = """
import json, pickle, sys
import numpy as np
from wheelset_model.rail.nonlinear import NonlinearWheelsetModel
from wheelset_model.stepping.jit import COMPILED
from wheelset_model.stepping.nonlinear_integrator import NonlinearIntegrator
with open(sys.argv[1], "rb") as f:
    lin = pickle.load(f)
ig = NonlinearIntegrator(NonlinearWheelsetModel(lin), discretisation="exact")
x, u = np.zeros(2 * lin.m), np.zeros(3)
xs = []
for k in range(12):
    u[0] = 2000.0 if k < 3 else 0.0
    x = ig.advance(x, u, 0.012, 40.0 / 3.6, 0.0, 1e-3, 1e-3 * k)
    xs.append(x.tolist())
print(json.dumps({"compiled": COMPILED, "x": xs}))
"""


def _run(no_jit: bool, model_file) -> dict:
    # one model for both processes, built here: the reduced coordinates come from eigenvectors
    # whose signs and round-off change with the BLAS thread count (1 against 2 threads: states
    # of opposite sign) and, at about 1 run in 15, between processes on the same count
    # (1.9e-7 of the peak), so two processes building their own would compare two models
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1",
           "OMP_NUM_THREADS": "1"}
    env.pop("WHEELSET_NO_JIT", None)
    if no_jit:
        env["WHEELSET_NO_JIT"] = "1"
    out = subprocess.run([sys.executable, "-c", RUN, str(model_file)], env=env,
                         capture_output=True, text=True, timeout=600, check=True).stdout
    return json.loads(out.splitlines()[-1])


def test_compiled_kernels_equal_their_interpreted_source(tmp_path):
    """The same source, compiled (Numba) and interpreted, on the same model: the same states
    to round-off (the compiled substep product may fuse multiply-adds, nothing else of
    fast-math; 12 steps of 10 substeps)."""
    import pickle

    model_file = tmp_path / "model.pickle"
    with open(model_file, "wb") as f:
        pickle.dump(LinearWheelsetModel(assemble(default_model()), rail_preset("full"),
                                        modes=8), f)
    compiled, interpreted = _run(False, model_file), _run(True, model_file)
    assert compiled["compiled"] and not interpreted["compiled"]
    a, b = np.array(compiled["x"]), np.array(interpreted["x"])
    assert np.abs(a).max() > 0
    assert np.abs(a - b).max() <= 1e-14 * np.abs(b).max()  # observed 8.6e-16


@pytest.fixture(scope="module")
def nonlinear():
    lin = LinearWheelsetModel(assemble(default_model()), rail_preset("full"), modes=8)
    return NonlinearWheelsetModel(lin)


def _etd2rk_reference(nom, x, u, h, n):
    """ETD2RK (Cox & Matthews) written out with numpy and the model's own force
    (``NonlinearOperatingModel.force_deviation``): the formulas of ``docs/nonlinear.md``."""
    hs = h / n
    p = nom.B.shape[1]
    E, P1, P2 = phi_functions(nom.A0, np.hstack([nom.B, nom.Bc]), hs)
    for _ in range(n):
        f = nom.force_deviation(x)
        a = E @ x + P1[:, :p] @ u + P1[:, p:] @ f
        x = a + P2[:, p:] @ (nom.force_deviation(a) - f)
    return x


def test_step_equals_numpy_etd2rk(nonlinear):
    """A step of the integrator (exact maps) against ETD2RK written with numpy: torque pulse,
    then free motion with the full law at the actual slips and normal loads."""
    ig = NonlinearIntegrator(nonlinear, discretisation="exact")
    s0, m = 0.012, nonlinear.linear.m
    nom = nonlinear.at(s0, V40)
    x = ref = np.zeros(2 * m)
    u = np.zeros(3)
    for k in range(10):
        u[0] = 3000.0 if k < 2 else 0.0
        n = ig.substeps(nom, x, 1e-3)
        x = ig.advance(x, u, s0, V40, 0.0, 1e-3, 1e-3 * k)
        ref = _etd2rk_reference(nom, ref, u, 1e-3, n)
    assert np.abs(ref).max() > 0
    assert np.abs(x - ref).max() <= 1e-11 * np.abs(ref).max()


def test_wheel_forces_and_substep_rule_against_the_law(nonlinear):
    """The kernel's wheel forces equal the model's (eq 20 with the actual normal loads); the
    substep count is the smallest power-of-two multiple meeting h·κ/n ≤ 0.1 with κ from
    ``rail.adhesion.adhesion_slope``."""
    ig = NonlinearIntegrator(nonlinear, discretisation="exact")
    rng = np.random.default_rng(3)
    for s0, v in ((0.005, V40), (0.012, V40), (0.02, 50.0)):
        nom = nonlinear.at(s0, v)
        O, law = nom.observations, ig._law(nom)
        for _ in range(5):
            x = rng.standard_normal(O.shape[1]) * 1e-4
            f = np.empty(4)
            assert etd_kernels.wheel_forces(O @ x, law, True, f)
            assert np.allclose(f[:2], nom.force_deviation(x), rtol=1e-13, atol=1e-9)
            slips = np.r_[nom.slips(x), s0]
            kappa = nom.contact_rate(slips)
            n = ig.substeps(nom, x, 1e-3)
            assert n >= 10 and n % 10 == 0 and (n // 10) & (n // 10 - 1) == 0
            assert 1e-3 * kappa / n <= MAX_CONTACT_RATE_STEP * (1 + 1e-12)
            assert n == 10 or 1e-3 * kappa / (n // 2) > MAX_CONTACT_RATE_STEP
    d = np.abs(adhesion_slope(np.array([0.003, 0.02]), V40, nonlinear.linear.params.adhesion))
    got = [etd_kernels.adhesion_slope(s, *ig._law(nonlinear.at(0.01, V40))[4:8]) for s in (0.003, 0.02)]
    assert np.allclose(np.abs(got), d, rtol=1e-13)


def test_chebyshev_basis_and_interpolant():
    """T_i(x)·T_j(y)·T_k(z) by the recurrence against cos(k·arccos x), and with one node in
    the third direction bit for bit the two-coordinate product; the formed interpolant and
    the low-rank product against numpy."""
    rng = np.random.default_rng(5)
    geo = np.array([0.01, 11.0, 0.8, 2.0 / 0.002, 2.0 / 0.1, 2.0 / 0.04])  # centres, 2/widths
    for s, v, c in ((0.0095, 10.96, 0.79), (0.011, 11.05, 0.82), (0.01, 11.0, 0.8),
                    (0.02, 12.0, 0.5)):
        out = np.empty(5 * 9 * 4)
        kernels.box_basis(geo, 5, 9, 4, s, v, c, out)
        x = [np.clip((p - geo[d]) * geo[3 + d], -1, 1) for d, p in enumerate((s, v, c))]
        ref = np.einsum("i,j,k->ijk", *(np.cos(np.arange(n) * np.arccos(xd))
                                        for n, xd in zip((5, 9, 4), x)))
        assert np.abs(out - ref.ravel()).max() <= 1e-14
        flat = np.empty(5 * 9)  # the third coordinate held: T_0 = 1 alone
        kernels.box_basis(geo, 5, 9, 1, s, v, c, flat)
        np.testing.assert_array_equal(flat, out.reshape(5, 9, 4)[:, :, 0].ravel())
    out = out[:45]
    coef = rng.standard_normal((4, 6 * 7))
    kept = np.array([0, 3, 10, 20], np.int64)
    G = np.empty((6, 7))  # every entry varies: the whole matrix
    kernels.form_on_support(coef, np.arange(42, dtype=np.int64), np.full(4, 42, np.int64),
                            kept, out, G)
    assert np.allclose(G, (out[kept] @ coef).reshape(6, 7), rtol=0, atol=1e-14)
    support = np.array([5, 1, 30, 6, 41], np.int64)  # the others: the mean coefficient alone
    lengths = np.array([5, 5, 5, 2], np.int64)  # the last three need no 4th coefficient
    zeroed = coef.copy()
    zeroed[1:, np.setdiff1d(np.arange(42), support)] = 0.0
    zeroed[3, [30, 6, 41]] = 0.0
    Gs = zeroed[0].reshape(6, 7).copy()
    kernels.form_on_support(np.ascontiguousarray(zeroed[:, support]), support, lengths, kept,
                            out, Gs)
    dense = out[kept[0]] * zeroed[0]  # the dense sum, term by term in the order of k
    for k in range(1, 4):
        dense = dense + out[kept[k]] * zeroed[k]
    np.testing.assert_array_equal(Gs, dense.reshape(6, 7))  # the same sum in the same order
    C0, U, V = rng.standard_normal((3, 8)), rng.standard_normal((3, 5)), rng.standard_normal((5, 8))
    index, z, y = np.array([1, 1, 4, 7, 9], np.int64), rng.standard_normal(8), np.empty(3)
    kernels.low_rank_apply(C0, U, V, index, out, z, y)
    assert np.allclose(y, C0 @ z + U @ (out[index] * (V @ z)), rtol=0, atol=1e-13)


def test_dropping_small_entries_keeps_the_bound():
    """``ChebyshevBox.drop_entries``: the interpolant moves by at most the budget (weighted
    norm) anywhere in the box, the estimate grows by what was dropped, and entries that are
    constant over the box leave the support."""
    from wheelset_model.stepping.chebyshev import Group, build_box

    # entries of very different size, as in a map: 12 that do not depend on v, 24 whose
    # variation is far below the tolerance, 24 that matter
    scale = np.r_[np.zeros(12), np.full(24, 1e-13), np.ones(24)]

    def f(s, v, c):
        return 3.0 + scale * np.sin(2.0 * v + np.arange(60))

    group = Group("g", slice(0, 60), np.ones(60), 1e-8)
    box = build_box(f, [0.01, 10.0, 1.0], [0.01, 12.0, 1.0], [group])
    before, est = box.coef.copy(), box.estimate["g"]
    budget = 0.25 * group.tol
    box.drop_entries(group, budget)
    np.testing.assert_array_equal(np.sort(box.support), np.arange(36, 60))
    k = np.arange(box.coef.shape[0])[:, None]
    assert not np.any(box.support_coef[(k >= 1) & (np.arange(24) >= box.support_lengths[:, None])])
    assert box.estimate["g"] - est <= budget
    for v in np.linspace(10.0, 12.0, 41):
        w = box.weights(0.01, v)
        assert np.linalg.norm(w @ box.coef - w @ before) <= budget
        assert np.linalg.norm(w @ box.coef - f(0.01, v, 1.0)) <= box.estimate["g"] * 1.01


def test_linear_step_kernels_against_numpy():
    """Zero-order-hold step and outputs, dense and low-rank, against the numpy expressions."""
    rng = np.random.default_rng(7)
    n, p, q = 6, 3, 4
    Phi, Gam = rng.standard_normal((n, n)), rng.standard_normal((n, p))
    C, D, y0 = rng.standard_normal((q, n)), rng.standard_normal((q, p)), rng.standard_normal(q)
    x, u, xn, y = rng.standard_normal(n), rng.standard_normal(p), np.empty(n), np.empty(q)
    kernels.dense_step(Phi, Gam, x, u, xn)
    kernels.dense_output(C, D, y0, x, u, y)
    assert np.allclose(xn, Phi @ x + Gam @ u, rtol=0, atol=1e-13)
    assert np.allclose(y, C @ x + D @ u + y0, rtol=0, atol=1e-13)
    SU, SV = rng.standard_normal((n, 5)), rng.standard_normal((5, n + p))
    OU, OV = rng.standard_normal((q, 3)), rng.standard_normal((3, n + p + 1))
    gather, basis = np.array([0, 2, 2, 5, 1, 0, 3, 4], np.int64), rng.standard_normal(6)
    kernels.low_rank_step(SU, SV, OU, OV, gather, 5, basis, x, u, xn, y)
    b = basis[gather]
    ref_x = SU @ (b[:5] * (SV @ np.r_[x, u]))
    assert np.allclose(xn, ref_x, rtol=0, atol=1e-12)
    assert np.allclose(y, OU @ (b[5:] * (OV @ np.r_[ref_x, u, 1.0])), rtol=0, atol=1e-12)


def test_fmu_ships_the_compiled_kernels(wheelset_fmu, tmp_path):
    """The FMU carries Numba's cache of the kernels: a fresh process importing the FMU's own
    copy of the package loads every kernel from it and compiles none (a compile would cost
    about 10 s at the FMU's first step)."""
    import zipfile

    with zipfile.ZipFile(wheelset_fmu) as z:
        names = [n for n in z.namelist() if "stepping/__pycache__/" in n]
        assert any(n.endswith(".nbi") for n in names) and any(n.endswith(".nbc") for n in names)
        z.extractall(tmp_path)
    code = ("import sys; sys.path.insert(0, sys.argv[1]); "
            "from wheelset_model.stepping import etd_kernels, kernel_cache, kernels; "
            "kernel_cache.warm_up(); "
            "d = [o for m in (kernels, etd_kernels) for o in vars(m).values() if hasattr(o, 'stats')]; "
            "print(sum(len(o.stats.cache_misses) for o in d), sum(len(o.stats.cache_hits) for o in d))")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "WHEELSET_NO_JIT",
                                                           "PYTHONPATH")}
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "resources")], env=env,
                         capture_output=True, text=True, timeout=600, check=True).stdout.split()
    misses, hits = int(out[-2]), int(out[-1])
    assert misses == 0 and hits >= 6
