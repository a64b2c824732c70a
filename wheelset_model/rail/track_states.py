"""The track under each wheel as states: a passive realisation of its dynamic stiffness.

:func:`~wheelset_model.rail.track.track_point_stiffness` gives the exact point dynamic stiffness
K_T(λ) of the rail (Euler–Bernoulli, m', EI) on the smeared pads, sleepers and ballast.  It is
not rational in λ, so a state-space model needs a realisation.  Ours is built in two steps
(``docs/rail.md``, *Track states*):

1. **Finite elements of that same track.**  The half track x ∈ [0, L] (symmetry at the wheel,
   x = 0: no slope) carries two fields on one cubic Hermite mesh: the rail deflection y(x)
   (bending EI, mass m') and the sleeper layer z(x) (mass m_s/d, ballast k_b/d, c_b/d to the
   ground), joined by the pads (k_p/d, c_p/d).  Every layer matrix is a multiple of the
   element's consistent (Hermite) mass matrix, so the sleeper field condenses exactly to the
   foundation s(λ) of the closed form: the only approximation is the cubic rail on a finite
   length.  The mesh is graded towards the wheel (x = L·ξ^1.5) and clamped at x = L, where
   the waves have died out; both halves together double every matrix.

2. **Projection on a few vectors.**  The rail DOF under the wheel stays a physical coordinate
   (its static constraint mode); the interior is spanned by the real and imaginary parts of the
   track's responses to a unit force at the wheel at sample frequencies.  A congruence of
   symmetric positive (semi-)definite M, C, K: stable and passive by construction.

3. **A passive network fitted to the exact track** (:mod:`~wheelset_model.rail.track_fit`):
   with r coordinates, r = 2, 3, …, the projection on r − 1 response vectors is the start of a
   least-squares fit of M, C, K themselves (as products of triangular factors: symmetric
   positive semi-definite, so passive and stable, whatever the fit does) to the dynamic
   stiffness at the wheel in series with the Hertz spring, K_w(iω) = [1/k_H + 1/K_T(iω)]⁻¹,
   and the smallest r whose error is within ``tolerance`` on the band is kept: 3 coordinates
   for the default track (0.43 %) where the projection alone needs 11 (0.27 %).  Should no
   network up to :data:`MAX_NETWORK_DOF` meet it, the projection with samples chosen greedily
   where the error is largest, until the tolerance is met, is the realisation.

All units SI: masses [kg], dampers [N·s/m], springs [N/m], frequencies [Hz] where named so.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from wheelset_model.axle.track import TrackParameters
from wheelset_model.rail.track import in_series, track_point_stiffness, track_wavenumber
from wheelset_model.rail.track_fit import condensed_stiffness, fit_network
from wheelset_model.errors import WheelsetError

#: Band over which the realisation must match the exact track [Hz] (our modes: 57–400 Hz).
BAND_HZ = (1.0, 500.0)
#: Largest relative error of K_w accepted on the band [1] (half the 1 % we promise).
TOLERANCE = 5e-3
#: Frequencies of the error grid on the band (log-spaced).
GRID_POINTS = 400
#: Largest number of sample frequencies of the projection.
MAX_SAMPLES = 40
#: Longest half track modelled [m].
MAX_LENGTH = 400.0
#: Most coordinates of a fitted network (step 3) before the projection alone is taken.
MAX_NETWORK_DOF = 6
#: Start frequencies of the fits [Hz]: the projection on the responses at f, 2.3 f, 5.1 f.
NETWORK_STARTS_HZ = (12.0, 69.0, 167.0)


def _hermite(h: float):
    """Cubic Hermite bending stiffness (per unit EI) and consistent mass (per unit m') of a
    beam element of length ``h`` [m]; DOFs (y1, θ1, y2, θ2)."""
    k = np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                  [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]) / h**3
    m = np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                  [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]]) * h / 420
    return k, m


def track_mesh(track: TrackParameters, band_hz: tuple = BAND_HZ) -> tuple[float, int]:
    """Half-length L [m] and element count for :func:`track_fe_matrices` on ``band_hz`` [Hz].

    The rail's two free waves decay as e^{−(Re κ ∓ Im κ)x}; the slower one, at the band's
    worst frequency, must fall below e^{−12} on the way to the clamped end and back
    (reflection ≤ 6e-6), and the coarsest element (at x = L) stays at |κ|·h ≤ 0.8."""
    k = track_wavenumber(track, 2j * np.pi * np.geomspace(band_hz[0], band_hz[1], GRID_POINTS))
    decay = float(np.min(k.real - np.abs(k.imag)))
    length = max(10.0, 6.0 / decay) if decay > 0 else np.inf
    if not length <= MAX_LENGTH:
        raise WheelsetError([f"the track's slowest wave decays by {decay:.3g} 1/m on "
                             f"{band_hz[0]:g}-{band_hz[1]:g} Hz: it would take more than "
                             f"{MAX_LENGTH:g} m of rail to model (a track with so little pad "
                             f"damping is outside this model): {track}"], "track states")
    elements = int(np.ceil(1.5 * length * float(np.abs(k).max()) / 0.8))
    return length, max(elements, 40)


def track_fe_matrices(track: TrackParameters, length: float, elements: int):
    """Mass [kg], damping [N·s/m] and stiffness [N/m] matrices of the whole track (both halves)
    under a wheel at x = 0, by finite elements (module docstring, step 1).

    Parameters
    ----------
    track : TrackParameters
    length : float
        Half-length L [m] modelled on each side of the wheel (clamped at x = L).
    elements : int
        Rail elements on [0, L] (graded, x = L·ξ^1.5); :func:`track_mesh` chooses both.

    Returns
    -------
    M, C, K : scipy.sparse.csc_matrix, shape (n, n)
        Symmetric; DOF 0 is the rail deflection under the wheel [m].
    """
    EI, mr, d = track.rail_bending_stiffness, track.rail_mass_per_length, track.sleeper_spacing
    x = length * np.linspace(0.0, 1.0, elements + 1) ** 1.5
    kp, cp = track.pad_stiffness / d, track.pad_damping / d
    ms, kb, cb = track.sleeper_mass / d, track.ballast_stiffness / d, track.ballast_damping / d
    # per node: y, θ, z, χ (rail and sleeper-field deflections and slopes); per element the
    # 8×8 blocks [[a·hm + EI·kb, −p·hm], [−p·hm, (p + b)·hm]] in (y1 θ1 y2 θ2 | z1 χ1 z2 χ2)
    y = np.array([0, 1, 4, 5])
    loc = np.r_[y, y + 2]
    rows, cols, vals = [], [], {"M": [], "C": [], "K": []}
    for e in range(elements):
        kb_e, hm = _hermite(x[e + 1] - x[e])
        blocks = {"K": np.block([[EI * kb_e + kp * hm, -kp * hm], [-kp * hm, (kp + kb) * hm]]),
                  "C": np.block([[cp * hm, -cp * hm], [-cp * hm, (cp + cb) * hm]]),
                  "M": np.block([[mr * hm, 0 * hm], [0 * hm, ms * hm]])}
        dofs = 4 * e + loc
        rows.append(np.repeat(dofs, 8))
        cols.append(np.tile(dofs, 8))
        for key, blk in blocks.items():
            vals[key].append(blk.ravel())
    n_full = 4 * (elements + 1)
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    # symmetry at the wheel (no slopes at x = 0), clamped at x = L
    keep = np.r_[0, 2, np.arange(4, n_full - 4)]
    out = []
    for key in ("M", "C", "K"):
        X = sp.csc_matrix((np.concatenate(vals[key]), (rows, cols)), shape=(n_full, n_full))
        out.append((2.0 * X[keep][:, keep]).tocsc())
    return tuple(out)


def exact_track_stiffness(track: TrackParameters, freqs_hz) -> np.ndarray:
    """K_T(iω) of the closed form (:func:`~wheelset_model.rail.track.track_point_stiffness`)
    at ``freqs_hz`` [Hz]; [N/m]."""
    return track_point_stiffness(track, 2j * np.pi * np.atleast_1d(np.asarray(freqs_hz, float)))


def receptances(real: "TrackRealisation", track: TrackParameters, freqs_hz):
    """Receptance at the wheel 1/K_w(iω) [m/N] of the exact ``track`` and of its realisation
    ``real`` (with the same Hertz spring) at ``freqs_hz`` [Hz]: ``(exact, model)``."""
    exact = 1.0 / in_series(real.hertz_stiffness, exact_track_stiffness(track, freqs_hz))
    return exact, 1.0 / real.wheel_stiffness(freqs_hz)


@dataclass(frozen=True, eq=False)
class TrackRealisation:
    """The reduced track under one wheel: ``M q̈ + C q̇ + K q = e_0·F``, ``q[0]`` the rail
    deflection under the wheel [m], ``F`` the wheel's force on the rail [N].

    Attributes
    ----------
    M, C, K : ndarray, shape (n, n)
        Symmetric positive (semi-)definite [kg, N·s/m, N/m].
    hertz_stiffness : float
        k_H [N/m] the realisation was fitted with (in series, as the wheel sees it).
    samples_hz : tuple of float
        Sample frequencies of the projection [Hz] (of the fit's start, for a network).
    max_relative_error : float
        max |K_w,model − K_w,exact| / |K_w,exact| on the band [1].
    fitted : bool
        A fitted network (module docstring, step 3); False: the projection (step 2).
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    hertz_stiffness: float
    samples_hz: tuple
    max_relative_error: float
    fitted: bool = False

    @property
    def dof(self) -> int:
        """Coordinates of the realisation (second order)."""
        return self.M.shape[0]

    @property
    def states(self) -> int:
        """States it adds to a first-order model (displacements and velocities)."""
        return 2 * self.dof

    def track_stiffness(self, freqs_hz) -> np.ndarray:
        """K_T(iω) of the realisation at ``freqs_hz`` [Hz]; [N/m]."""
        return condensed_stiffness(self.M, self.C, self.K, freqs_hz)

    def wheel_stiffness(self, freqs_hz) -> np.ndarray:
        """K_w(iω) = [1/k_H + 1/K_T(iω)]⁻¹ of the realisation [N/m]."""
        return in_series(self.hertz_stiffness, self.track_stiffness(freqs_hz))


def _response(M, C, K, psi, f):
    """Interior part of the unit-force response at ``f`` [Hz] less its constraint-mode part
    (real and imaginary columns); sparse M, C, K."""
    e0 = np.zeros(M.shape[0], complex)
    e0[0] = 1.0
    w = 2 * np.pi * f
    x = spla.spsolve((K + 1j * w * C - w * w * M).tocsc(), e0)
    x = (x - x[0] * psi)[1:]
    return [x.real, x.imag]


def _basis(psi, vecs) -> np.ndarray:
    """Projection basis: the constraint mode ``psi`` of DOF 0, then an orthonormal basis of
    the interior vectors ``vecs``."""
    U, s, _ = np.linalg.svd(np.array(vecs).T, full_matrices=False)
    Q = U[:, s > 1e-12 * s[0]]
    T = np.zeros((psi.size, 1 + Q.shape[1]))
    T[:, 0] = psi
    T[1:, 1:] = Q
    return T


def _project(M, C, K, T):
    sym = [T.T @ (X @ T) for X in (M, C, K)]
    return tuple(0.5 * (X + X.T) for X in sym)


def _fit(track, kH, tolerance, band, length, elements):
    """Greedy sampling on one mesh; returns (realisation, converged)."""
    Mf, Cf, Kf = track_fe_matrices(track, length, elements)
    psi = np.r_[1.0, spla.spsolve(Kf[1:, 1:].tocsc(), -Kf[1:, 0].toarray().ravel())]
    grid = np.geomspace(band[0], band[1], GRID_POINTS)
    exact = in_series(kH, exact_track_stiffness(track, grid))
    samples = [band[0], band[1]]
    vecs = [v for f in samples for v in _response(Mf, Cf, Kf, psi, f)]
    while True:
        Mr, Cr, Kr = _project(Mf, Cf, Kf, _basis(psi, vecs))
        err = np.abs(in_series(kH, condensed_stiffness(Mr, Cr, Kr, grid)) - exact) / np.abs(exact)
        worst = int(np.argmax(err))
        done = err[worst] <= tolerance
        if done or len(samples) >= MAX_SAMPLES or grid[worst] in samples:
            real = TrackRealisation(Mr, Cr, Kr, float(kH), tuple(sorted(samples)),
                                    float(err.max()))
            return real, bool(done)
        samples.append(float(grid[worst]))
        vecs += _response(Mf, Cf, Kf, psi, samples[-1])


def _network(track, kH, tolerance, band, length, elements):
    """The smallest fitted network within ``tolerance`` (step 3), or None."""
    Mf, Cf, Kf = track_fe_matrices(track, length, elements)
    psi = np.r_[1.0, spla.spsolve(Kf[1:, 1:].tocsc(), -Kf[1:, 0].toarray().ravel())]
    grid = np.geomspace(band[0], band[1], GRID_POINTS)
    exact = in_series(kH, exact_track_stiffness(track, grid))
    static = float(track_point_stiffness(track, 0.0).real)
    responses = {}
    for dof in range(2, MAX_NETWORK_DOF + 1):
        for f0 in NETWORK_STARTS_HZ:
            freqs = (f0, 2.3 * f0, 5.1 * f0)[:dof // 2]
            for f in freqs:
                if f not in responses:
                    responses[f] = _response(Mf, Cf, Kf, psi, f)
            vecs = [v for f in freqs for v in responses[f]][:dof - 1]
            M, C, K, err = fit_network(_project(Mf, Cf, Kf, _basis(psi, vecs)), kH, grid,
                                       exact, static)
            if err <= tolerance:
                return TrackRealisation(M, C, K, float(kH), freqs, err, fitted=True)
    return None


@functools.lru_cache(maxsize=32)
def track_realisation(track: TrackParameters, hertz_stiffness: float,
                      tolerance: float = TOLERANCE, band_hz: tuple = BAND_HZ,
                      network: bool = True) -> TrackRealisation:
    """The reduced track under one wheel (module docstring), fitted until K_w matches the exact
    one within ``tolerance`` on ``band_hz``; cached per track.

    Parameters
    ----------
    track : TrackParameters
    hertz_stiffness : float
        Linearised Hertz contact stiffness k_H [N/m] (> 0).
    tolerance : float
        Largest relative error of K_w(iω) on the band [1].
    band_hz : (float, float)
        Frequency band [Hz].
    network : bool
        Fit a network (step 3) first; False: the projection alone (step 2).

    Raises
    ------
    WheelsetError
        When the tolerance cannot be met or the track's waves decay too slowly to model
        (:func:`track_mesh`), naming the track and the error reached.
    """
    track.check()
    if not (np.isfinite(hertz_stiffness) and hertz_stiffness > 0):
        raise WheelsetError([f"hertz_stiffness = {hertz_stiffness!r} N/m: must be > 0"],
                            "track states")
    mesh = track_mesh(track, tuple(band_hz))
    real = _network(track, hertz_stiffness, tolerance, tuple(band_hz), *mesh) if network \
        else None
    ok = real is not None
    if not ok:
        real, ok = _fit(track, hertz_stiffness, tolerance, tuple(band_hz), *mesh)
    if not ok:
        raise WheelsetError([f"the track states reach {real.max_relative_error:.2%} on "
                             f"{band_hz[0]:g}-{band_hz[1]:g} Hz with {MAX_SAMPLES} sample "
                             f"frequencies, not {tolerance:.2%}: {track}"], "track states")
    check_passive(real)
    return real


def check_passive(real: TrackRealisation, freqs_hz=None) -> float:
    """Smallest Im K_w(iω)/|K_w(iω)| on a dense grid (default 0.1–5000 Hz) [1]: the power the
    wheel puts into the track, never negative for a passive track.

    Raises
    ------
    WheelsetError
        When it is negative beyond round-off (it cannot be, for a congruence of symmetric
        positive semi-definite matrices: this guards the construction).
    """
    f = np.geomspace(0.1, 5000.0, 4000) if freqs_hz is None else np.asarray(freqs_hz, float)
    K = real.wheel_stiffness(f)
    worst = float(np.min(K.imag / np.abs(K)))
    eig_c = sla.eigvalsh(real.C)
    if worst < -1e-9 or eig_c.min() < -1e-9 * max(eig_c.max(), 1.0):
        raise WheelsetError([f"the track realisation is not passive: min Im K_w/|K_w| = "
                             f"{worst:.3g}"], "track states")
    return worst


__all__ = ["BAND_HZ", "TOLERANCE", "TrackRealisation", "check_passive",
           "exact_track_stiffness", "in_series", "receptances", "track_fe_matrices", "track_mesh",
           "track_realisation"]
