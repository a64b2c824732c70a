"""Time stepping of :class:`~wheelset_model.rail.nonlinear.NonlinearWheelsetModel`: ETD2RK
(Cox & Matthews 2002) with substeps, the integrator described in :mod:`wheelset_model.rail.nonlinear`
and ``docs/nonlinear.md``.  Its substep maps come from
:class:`~wheelset_model.stepping.discretisation.MatrixFamily` (exact, or interpolated over operating
points with ``discretisation = "fast"``).
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from wheelset_model._threads import one_blas_thread
from wheelset_model.stepping import etd_kernels as kernels
from wheelset_model.stepping.discretisation import check_discretisation, column_weights, energy_weights
from wheelset_model.stepping.etd_maps import law_vector, phi_functions, stacked_maps
from wheelset_model.stepping.matrix_family import MatrixFamily
from wheelset_model.stepping.step_maps import BoxStep
from wheelset_model.errors import WheelsetError
from wheelset_model.rail.nonlinear import (MAX_CONTACT_RATE_STEP, MAX_SUBSTEP, NonlinearOperatingModel,
                        NonlinearWheelsetModel, _mu)
from wheelset_model.rail.terms import MIN_SPEED, OperatingPoint
from wheelset_model.units import KMH_PER_MS


__all__ = ["NonlinearIntegrator", "law_vector", "phi_functions", "stacked_maps"]

#: no output map (:meth:`NonlinearIntegrator.advance`)
_NO_OUTPUT = (np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0)), np.zeros(0, np.int64),
              np.zeros(6), 0, 0, 0, np.zeros(0), np.zeros((0, 0)))


def _box_arguments(box, scratch, Gt, O) -> tuple:
    """The leading arguments of :func:`~wheelset_model.stepping.etd_kernels.
    advance_interpolated` for a substep-map box (its buffers ``Gt``, ``scratch`` and the
    observation rows ``O``)."""
    return (box.support_coef, box.support, box.support_lengths, box.kept_flat, box.geometry,
            *box.degree, scratch, Gt, O)


def _runaway(sl: float, sr: float, t: float):
    what = ("a wheel turns backwards (s <= -1)" if min(sl, sr) <= -1.0 else
            "the wheel spins up (s >= 1)" if max(sl, sr) >= 1.0 else
            "the state is no longer finite")
    raise WheelsetError([f"slip run-away at t = {t:.6g} s: slip_left = {sl:.6g}, "
                         f"slip_right = {sr:.6g}; {what}: the adhesion model is valid only for "
                         "|s| < 1 (the state is left at the start of the step)"],
                        "nonlinear contact")


class NonlinearIntegrator:
    """ETD2RK stepping of :class:`NonlinearWheelsetModel` (see module docstring).

    Parameters
    ----------
    model : NonlinearWheelsetModel
    max_substep : float
        Largest substep [s].
    speed_hold : float or None
        Time constant of the idealised mean-speed hold [s] (:meth:`NonlinearWheelsetModel.at`).
    discretisation : str
        ``fast`` (default): the substep maps are interpolated over boxes of operating points
        once (s0, v) moves; ``exact``: recomputed at every new point
        (:mod:`wheelset_model.stepping.discretisation`).
    """

    def __init__(self, model: NonlinearWheelsetModel, max_substep: float = MAX_SUBSTEP,
                 speed_hold: float | None = None, cache_size: int = 8,
                 discretisation: str = "fast"):
        self.model, self.max_substep, self.speed_hold = model, float(max_substep), speed_hold
        self.discretisation = check_discretisation(discretisation)
        self._ops: OrderedDict = OrderedDict()
        self._light_scale = None  # the adhesion_scale of the private model (_move_light)
        self._families: dict = {}
        self._light = self._light_law = self._reference = self._norm = self._forces = None
        self._obs = None
        self._law_last = self.last_output = self._family_last = None
        self._counts: dict = {}  # step -> substeps of the last step of that size
        self._hot = None  # the kernel's arguments of the last step (_advance_hot)
        self.cache_size = cache_size

    @staticmethod
    def _cached(cache, key, make, size):
        hit = cache.get(key)
        if hit is None:
            hit = cache[key] = make()
            if len(cache) > size:
                cache.popitem(last=False)
        else:
            cache.move_to_end(key)
        return hit

    def operating(self, s0, v, A=0.0, c=1.0) -> NonlinearOperatingModel:
        """The split model at (s0 [1], v [m/s], A [1]) on the rail condition adhesion_scale
        ``c`` [1], cached."""
        def make():
            model = self.model.with_adhesion_scale(c)  # a light copy (about 20 µs)
            with one_blas_thread():  # set-up in a host's process: small matrices
                return model.at(s0, v, A, self.speed_hold)

        return self._cached(self._ops, (s0, v, A, c), make, self.cache_size)

    def _step_model(self, s0, v, A, c=1.0):
        """The operating model a step needs.  ``fast``, elastic shaft, once a first point
        is known: that point's model with s0, v, the law (adhesion_scale c) and μ0 replaced
        (the step's matrices come from the interpolated maps; B, B_c, C_c do not depend on
        the operating point, which is checked once against the exact model, else the
        integrator stays exact; nor, with the elastic shaft, on the rail condition: the split
        holds no term of μ)."""
        ref = self._reference
        if self.discretisation == "exact" or A != 0.0 or ref is None:
            nom = self.operating(s0, v, A, c)
            if ref is None and A == 0.0:
                self._reference = nom
            return nom
        light = self._light
        if light is None or light.slip != s0 or light.speed != v or self._light_scale != c:
            if light is None and not self._constant_parts(ref, self.operating(s0, v, 0.0, c)):
                self.discretisation = "exact"
                return self.operating(s0, v, A, c)
            if not (abs(s0) < 1.0 and MIN_SPEED <= v < math.inf):  # NaN too
                OperatingPoint(s0, v).check()  # raises, naming the field and the range
            if light is None:  # a shallow copy of the reference, moved to (s0, v, c) below
                light = object.__new__(NonlinearOperatingModel)
                light.__dict__.update(ref.__dict__, b11=math.nan)
                self._light, self._light_law = light, law_vector(light)
            self._move_light(s0, v, c)  # this runs at every step while v moves
        return light

    def _move_light(self, s0, v, c) -> float:
        """Put the private copy of the reference model and its law vector at (s0, v) on the
        rail condition c (in place: this runs at every step while v moves); returns μ0."""
        law = self._light_law
        d = self._light.__dict__
        if c != self._light_scale:  # the law's a and c times adhesion_scale
            d["law"] = self.model.linear.params.adhesion.scaled(c)
            law[5], law[6] = d["law"].a, d["law"].c
            self._light_scale = c
        ref = d["law"]
        mu0 = _mu(s0, v, ref)
        d["slip"], d["speed"], d["mu0"] = float(s0), float(v), mu0
        law[0], law[1], law[3] = s0, v, mu0
        law[7] = ref.b * (v * KMH_PER_MS)
        return mu0

    def _row_weights(self, Gt):
        """Energy weights of the state rows of a stacked map ``G`` (given transposed); the
        two creep rows weighted by 1/‖C_c W⁻¹‖ (the creeps of a state of unit energy)."""
        ref = self._reference
        w = energy_weights(ref.A0)
        wo = [1.0 / max(np.linalg.norm(row / w), 1e-300) for row in ref.observations]
        return np.r_[w, wo]

    @staticmethod
    def _constant_parts(a: NonlinearOperatingModel, b: NonlinearOperatingModel) -> bool:
        return all(np.allclose(getattr(a, k), getattr(b, k), rtol=1e-12, atol=0)
                   for k in ("B", "Bc", "Cc")) and a.normal_load == b.normal_load and (
            (a.Cn is None and b.Cn is None) or (a.Cn is not None and b.Cn is not None
                                                and np.allclose(a.Cn, b.Cn, rtol=1e-12, atol=0)))

    def _family(self, A, hs, q: int, c: float = 1.0) -> MatrixFamily:
        """The :class:`MatrixFamily` of :func:`stacked_maps` for substep ``hs`` [s] with ``q``
        observation rows, exact or interpolated (``discretisation``).  The elastic shaft's
        maps are those of every rail condition (the split holds no term of μ); a
        viscoelastic shaft's realisation moves its poles with b11, so its maps hold μ: one
        family per adhesion_scale ``c`` [1] then."""
        rail = 1.0 if A == 0.0 else c
        key = (A, hs, rail)
        last = self._family_last
        if last is not None and last[0] == key:  # the family of the last step
            return last[1]
        fam = self._families.get(key)
        if fam is None:
            method = self.discretisation if A == 0.0 else "exact"
            fam = self._families[key] = MatrixFamily(
                lambda s, vv: stacked_maps(self.operating(s, vv, A, rail), hs), method,
                lambda Gt: column_weights(Gt.T, self._row_weights(Gt), Gt.shape[1] - q),
                self._row_weights)
            if len(self._families) > self.cache_size:
                self._families.pop(next(iter(self._families)))
        self._family_last = (key, fam)
        return fam

    def _coupling(self, nom) -> float:
        """‖C_c B_c‖₂ (computed once per distinct pair of matrices)."""
        key = (id(nom.Cc), id(nom.Bc))
        if self._norm is None or self._norm[0] != key:
            self._norm = (key, float(np.linalg.norm(nom.Cc @ nom.Bc, 2)), nom)
        return self._norm[1]

    def _law(self, nom) -> np.ndarray:
        """:func:`law_vector` of ``nom``, kept for the last model (and for the private copy
        updated in place while v moves)."""
        if nom is self._light:
            return self._light_law
        last = self._law_last
        if last is None or last[0] is not nom:
            last = self._law_last = (nom, law_vector(nom))
        return last[1]

    def _min_substeps(self, h: float) -> int:
        """Substeps a step h [s] needs for the accuracy bound h/n ≤ max_substep."""
        return max(1, math.ceil(h / self.max_substep - 1e-9))

    def _rate(self, nom, h: float) -> float:
        """h·N0·‖C_c B_c‖/(v·0.1) [1]: the substep rule's factor on max|dμ/ds|."""
        if not nom.active:
            return 0.0
        return h * nom.normal_load * self._coupling(nom) / (nom.speed * MAX_CONTACT_RATE_STEP)

    def substeps(self, nom: NonlinearOperatingModel, x: np.ndarray, h: float) -> int:
        """Substeps for a step h [s] from state x: h/n ≤ max_substep and h·κ/n ≤ 0.1 with
        κ = N0·max|dμ/ds|/v·‖C_c B_c‖ at the slips of x and at s0; the stiffness factor is
        rounded up to a power of two (few cached maps)."""
        return int(kernels.substep_count(self._observations(nom), np.ascontiguousarray(x, float),
                                         self._law(nom), self._min_substeps(h),
                                         self._rate(nom, h)))

    def advance(self, x: np.ndarray, u: np.ndarray, s0, v, A, h: float,
                t: float = 0.0, record=None, outputs=None, c: float = 1.0) -> np.ndarray:
        """State after a step h [s] with the inputs u held, on the rail condition
        adhesion_scale ``c`` [1]; ``record(t, x)`` is called after every substep when
        given.  ``outputs``: a discretised linear model
        (:class:`~wheelset_model.stepping.discretisation.ExactStep` or ``BoxStep``) whose
        output map y = C x + D u + y0 is applied to the new state (then in
        :attr:`last_output`).

        Raises
        ------
        WheelsetError
            Slip run-away (|s_i| ≥ 1; s ≤ −1 means the wheel turns backwards) or a state that
            is no longer finite; nothing is returned then (the caller keeps its state).
        """
        if record is None and self._hot is not None:  # the per-step path of a moving point
            done = self._advance_hot(x, u, s0, v, A, h, t, outputs, c)
            if done is not None:
                return done
        nom = self._step_model(s0, v, A, c)
        O, law = self._observations(nom), self._law(nom)
        m, loads = x.shape[0], O.shape[0] > 2
        x, u = np.ascontiguousarray(x, float), np.ascontiguousarray(u, float)
        nmin, rate = self._min_substeps(h), self._rate(nom, h)
        C0, U, V, index, geo, ns, nv, nc, basis, pcoef = (_NO_OUTPUT if outputs is None
                                                          else outputs.output_parts())
        out, yout = np.empty(m + 3), np.empty(C0.shape[0])
        out[m + 2] = math.nan
        if record is None:  # one call; the substep count of the last step is tried first
            n = self._counts.get(h, nmin)
            for _ in range(2):
                fam = self._family(A, h / n, O.shape[0], c)
                hit = fam.box_at(s0, v)
                if hit is not None:  # map formed and output basis computed by the kernel
                    box, Gt, scratch = hit
                    status, sl, sr, tf = kernels.advance_interpolated(
                        *_box_arguments(box, scratch, Gt, O), x, u, n, h / n, t, law, loads,
                        out, nmin, rate, C0, U, V, index, geo, ns, nv, nc, basis, yout, s0, v,
                        c, pcoef)
                else:
                    if ns:
                        kernels.box_basis(geo, ns, nv, nc, s0, v, c, basis)
                    status, sl, sr, tf = kernels.advance_step(
                        fam(s0, v), O, x, u, n, h / n, t, law, loads, out, nmin, rate, C0, U,
                        V, index, basis, yout)
                if status != 3:
                    break
                n = int(sl)
            self._counts[h] = n
            self._check(status, sl, sr, tf, t + h)
            if hit is not None and ns and nom is self._light:
                self._keep_hot(outputs.lb, h, fam, box, Gt, scratch, n, O, law, loads, m,
                               nmin, nom)
        else:  # substep by substep (the same arithmetic), the state recorded after each
            if ns:
                kernels.box_basis(geo, ns, nv, nc, s0, v, c, basis)
            n = int(kernels.substep_count(O, x, law, nmin, rate))
            Gt, no = self._family(A, h / n, O.shape[0], c)(s0, v), np.empty(0)
            for k in range(n):
                status, sl, sr, tf = kernels.advance_step(
                    Gt, O, x, u, 1, h / n, t + k * h / n, law, loads, out, 1, 0.0, C0, U, V,
                    index, basis, yout if k == n - 1 else no)
                self._check(status, sl, sr, tf, t + h)
                x = out[:m].copy()
                record(t + (k + 1) * h / n, x)
        if ns:
            outputs.set_basis(basis, float(out[m + 2]))
        return self._finish(out, m, yout, (s0, v, A, c), nom.normal_load * nom.mu0)

    def _finish(self, out, m, yout, point, base) -> np.ndarray:
        """The new state from the kernel's ``out``; outputs and the wheel forces at the new
        state (computed by the kernel from the state itself; ``base`` = N0·μ0) kept."""
        x = out[:m].copy()
        self.last_output = yout
        self._forces = (x, point, base, float(out[m]), float(out[m + 1]))
        return x

    def _advance_hot(self, x, u, s0, v, A, h, t, outputs, c):
        """:meth:`advance` (no recording) with the arguments of the kernel kept from the last
        step when this one uses the same output box, substep map box, step and substep count
        (the case of every step while the operating point moves inside the boxes): the same
        kernel on the same arguments, so the same bits, without looking them up again.
        None when the step does not qualify (or the substep count changes): then the caller
        takes the general path, which keeps the arguments for the next step."""
        lb, hh, fam, box, n, hs, law, loads, m, nmin, rate_h, out, nbasis, ny, before, after = (
            self._hot)
        # the conditions under which the general path would make these same arguments:
        # it would try this substep count first and find this family (not dropped from the
        # cache meanwhile), BoxStep.output_parts (basis not known yet), the range check of
        # _step_model and MatrixFamily.box_at (the box in use contains the point, not an
        # exact point)
        if not (h == hh and A == 0.0 and self._counts.get(h) == n
                and self._families.get((A, hs, 1.0)) is fam and type(outputs) is BoxStep
                and outputs.lb is lb and outputs._basis is None and abs(s0) < 1.0
                and MIN_SPEED <= v < math.inf and box.contains(s0, v)
                and fam._boxes[0][0] is box and (s0, v) not in fam._points):
            return None
        mu0 = self._move_light(s0, v, c)
        rate = rate_h / (v * MAX_CONTACT_RATE_STEP) if rate_h else 0.0
        fam._last = (s0, v)
        basis, yout = np.empty(nbasis), np.empty(ny)
        out[m + 2] = math.nan
        status, sl, sr, tf = kernels.advance_interpolated(
            *before, x, u, n, hs, t, law, loads, out, nmin, rate, *after, basis, yout, s0, v,
            c, lb.pole_coef)
        if status == 3:  # another substep count: the general path finds its map
            return None
        self._check(status, sl, sr, tf, t + h)
        outputs.set_basis(basis, float(out[m + 2]))
        return self._finish(out, m, yout, (s0, v, A, c), self._light.normal_load * mu0)

    def _keep_hot(self, lb, h, fam, box, Gt, scratch, n, O, law, loads, m, nmin, nom):
        """Keep the kernel's arguments of this step for :meth:`_advance_hot`."""
        before = _box_arguments(box, scratch, Gt, O)
        after = (lb._O0, lb._OU, lb._OV, lb._O_index, lb.box.geometry, *lb.box.degree)
        rate_h = h * nom.normal_load * self._coupling(nom) if nom.active else 0.0
        self._hot = (lb, h, fam, box, n, h / n, law, loads, m, nmin, rate_h, np.empty(m + 3),
                     lb.box.size, lb._O0.shape[0], before, after)

    @staticmethod
    def _check(status, sl, sr, tf, t_end):
        if status == 1:
            _runaway(sl, sr, tf)
        if status == 2:
            raise WheelsetError([f"the state is no longer finite at t = {t_end:.6g} s "
                                 "(the state is left at the start of the step)"],
                                "nonlinear contact")

    def _observations(self, nom) -> np.ndarray:
        """:attr:`NonlinearOperatingModel.observations`, stacked once per pair of rows."""
        key = (id(nom.Cc), id(nom.Cn))
        if self._obs is None or self._obs[0] != key:
            self._obs = (key, np.ascontiguousarray(nom.observations, float), nom)
        return self._obs[1]

    def adhesion_forces(self, x, s0, v, A=0.0, c=1.0) -> np.ndarray:
        """Wheel forces μ(s_i, v)·N_i [N] (the nonlinear eq 23; N_i the actual normal load
        in ``full``, N0 in ``paper``; μ times the adhesion_scale ``c`` [1])."""
        return np.array(self.wheel_forces(x, s0, v, A, c))

    def wheel_forces(self, x, s0, v, A=0.0, c=1.0) -> tuple:
        """:meth:`adhesion_forces` as two floats (left, right) [N]."""
        last = self._forces
        if last is not None and last[0] is x and last[1] == (s0, v, A, c):  # made by advance
            return last[2] + last[3], last[2] + last[4]
        nom = self._step_model(s0, v, A, c)
        O, f = self._observations(nom), np.empty(4)
        if not kernels.state_forces(O, np.ascontiguousarray(x, float), self._law(nom),
                                    O.shape[0] > 2, f):
            _runaway(f[2], f[3], math.nan)
        base = nom.normal_load * nom.mu0
        return base + float(f[0]), base + float(f[1])
