"""Whole-model modal analysis against closed-form solutions, and mesh convergence."""

import numpy as np
import pytest

from wheelset_model import Bearing, Disc, Material, assemble, solve_modes
from wheelset_model.axle.elements import hollow_section

MAT = Material()


def freqs(model, kind=None, plane=None, count=None):
    res = solve_modes(assemble(model), count=count)
    return np.array([m.frequency_hz for m in res.modes
                     if (kind is None or m.kind == kind) and (plane is None or m.plane == plane)])


def test_free_free_beam(beam):
    Lb, D = 10.0, 0.05
    sec = hollow_section(D, 0.0)
    model = beam(Lb, D, n=40)
    f = freqs(model, "bending", "vertical", count=40)[:3]
    bl = np.array([4.730040745, 7.853204624, 10.995607838])
    exact = bl**2 / (2 * np.pi * Lb**2) * np.sqrt(MAT.E * sec.inertia / (MAT.density * sec.area))
    np.testing.assert_allclose(f, exact, rtol=1e-3)
    # free-free: 6 rigid-body modes (u, 2 x 2 bending, phi)
    assert sum(m.kind == "rigid" for m in solve_modes(assemble(model), count=10).modes) == 6


@pytest.mark.parametrize("D,d", [(0.05, 0.0), (0.3, 0.1)])  # slender and stubby
def test_pinned_pinned_rayleigh_beam(beam, D, d):
    Lb = 2.0
    sec = hollow_section(D, d)
    model = beam(Lb, D, d, n=40, bearings=[Bearing(0.0, 1e16, 1e16), Bearing(Lb, 1e16, 0.0)])
    f = freqs(model, "bending", "vertical", count=30)[:4]
    k = np.arange(1, 5) * np.pi / Lb
    # Rayleigh beam (rotary inertia, no shear): w² = EI k⁴ / (ρA + ρI k²)
    w2 = MAT.E * sec.inertia * k**4 / (MAT.density * sec.area + MAT.density * sec.inertia * k**2)
    np.testing.assert_allclose(f, np.sqrt(w2) / (2 * np.pi), rtol=1e-3)


def test_axial_bar_free_free(beam):
    Lb = 3.0
    f = freqs(beam(Lb, 0.1, n=120), "axial", count=60)[:3]
    exact = np.arange(1, 4) / (2 * Lb) * np.sqrt(MAT.E / MAT.density)
    np.testing.assert_allclose(f, exact, rtol=1e-3)


def test_torsional_two_disc_oscillator(beam):
    Lb, D, I1, I2 = 1.5, 0.19, 54.69, 30.0
    light = Material(density=1e-3)  # practically massless shaft
    discs = [Disc(0.0, 1.0, 1.0, I1), Disc(Lb, 1.0, 1.0, I2)]
    f = freqs(beam(Lb, D, 0.026, n=10, discs=discs, material=light), "torsion", count=30)
    kt = light.G * hollow_section(D, 0.026).polar / Lb
    exact = np.sqrt(kt * (1 / I1 + 1 / I2)) / (2 * np.pi)
    assert f[0] == pytest.approx(exact, rel=1e-3)


def _pp_error(beam, n):
    Lb, D = 2.0, 0.1
    sec = hollow_section(D, 0.0)
    # pinned ends as penalty springs: 1e14 N/m makes the support error (~k_beam/k ~ 1e-7) and
    # the round-off it brings into the eigenvalues (~eps·k/λ ~ 1e-7) both far below the
    # discretisation error at n = 16 (1.5e-5); with 1e16 the round-off (8e-6 at n = 8, measured)
    # split the degenerate bending pair, which then was no longer recognised as one
    model = beam(Lb, D, n=n, bearings=[Bearing(0.0, 1e14, 1e14), Bearing(Lb, 1e14, 0.0)])
    f = freqs(model, "bending", "vertical", count=12)[1]  # second mode, visible error
    k = 2 * np.pi / Lb
    w2 = MAT.E * sec.inertia * k**4 / (MAT.density * sec.area + MAT.density * sec.inertia * k**2)
    return abs(f / (np.sqrt(w2) / (2 * np.pi)) - 1)


def test_mesh_convergence_order_bending_is_four(beam):
    e = np.array([_pp_error(beam, n) for n in (4, 8, 16)])
    order = np.log2(e[:-1] / e[1:])
    assert np.all(order > 3.6) and np.all(order < 4.4), order


def test_mesh_convergence_order_axial_is_two(beam):
    Lb = 3.0
    exact = 1 / (2 * Lb) * np.sqrt(MAT.E / MAT.density)
    e = np.array([abs(freqs(beam(Lb, 0.1, n=n), "axial", count=6 * n)[0] / exact - 1)
                  for n in (4, 8, 16)])
    order = np.log2(e[:-1] / e[1:])
    assert np.all(order > 1.8) and np.all(order < 2.2), order
