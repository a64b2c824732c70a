"""Wheel–rail adhesion law μ(s, v) of eqs 20–21 and its slope dμ/ds.

The law has the form of Polach's adhesion model (O. Polach, *Creep forces in
simulations of traction vehicles running on adhesion limit*, Wear 258 (2005)
992–1000): a coefficient of friction that falls exponentially with the slip
velocity, ``f = a·exp(−B·w) + c`` with ``w = |s|·v``, shaped by
``(2/π)[atan(x) + x/(1 + x²)]``, ``x = s/ρ_ad``.

The paper writes eq 21 with v in km/h: ``f = a·exp(−b·v·s) + c``, b = 0.2083
(per km/h of slip velocity).  We keep the paper's constant and convert the speed
with :func:`wheelset_model.units.ms_to_kmh` (so ``B = 3.6·b`` s/m); the tests
check both forms agree.  We use ``|s|`` in eq 21 so that μ is odd in s (braking is
the mirror of traction, as in Polach); for s ≥ 0 this is the paper's formula.

All speeds in m/s, slips dimensionless.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from wheelset_model.errors import Checked, WheelsetError
from wheelset_model.units import KMH_PER_MS


@dataclass(frozen=True)
class AdhesionLaw(Checked):
    """Parameters of eqs 20–21.

    Attributes
    ----------
    a, c : float
        Friction coefficients of eq 21 [1]; ``a + c`` is the friction at zero slip
        velocity, ``c`` the limit at high slip velocity.
    b : float
        Decay of friction with slip velocity, per km/h as in the paper [h/km].
    rho : float
        Adhesion parameter ρ_ad of eq 20 [1]; the paper recommends 5e-3 … 15e-3.
    name : str
        Label of the parameter set.
    """

    _check_context = "adhesion law"

    a: float = 0.395
    b: float = 0.2083
    c: float = 0.125
    rho: float = 0.01
    name: str = "paper"

    def validate(self) -> list[str]:
        p = []
        for k in ("a", "b", "c", "rho"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and np.isfinite(v)):
                p.append(f"adhesion.{k} = {v!r}: must be a finite number")
        if not p:
            if self.rho <= 0:
                p.append(f"adhesion.rho = {self.rho!r}: must be > 0 (paper: 0.005 … 0.015)")
            if self.a < 0 or self.c < 0 or self.b < 0:
                p.append(f"adhesion a, b, c = {self.a}, {self.b}, {self.c}: must be >= 0")
        return p


    def with_rho(self, rho: float) -> "AdhesionLaw":
        from dataclasses import replace

        return replace(self, rho=rho)

    def scaled(self, scale: float) -> "AdhesionLaw":
        """The law with μ(s, v) times ``scale`` [1] (a rail condition: 0.4 for a wet or leafy
        patch): ``a`` and ``c`` of eq 21 times ``scale``, so μ and every term made from it
        (dμ/ds, the adhesion damping b11 of eq 28, μ0 of the normal-load terms) scale alike;
        ``scale = 1`` returns this law.

        Raises
        ------
        WheelsetError
            For a scale outside (0, :data:`MAX_ADHESION_SCALE`].
        """
        check_adhesion_scale(scale)
        if scale == 1.0:
            return self
        from dataclasses import replace

        return replace(self, a=self.a * scale, c=self.c * scale,
                       name=f"{self.name} x {scale:g}")


#: Largest ``adhesion_scale`` [1]: 1.5 times the law covers sanded or very dry rail; above it
#: the law's friction (0.52 × 1.5 = 0.78 at zero slip velocity for the paper's constants)
#: leaves the range where eqs 20–21 were fitted.
MAX_ADHESION_SCALE = 1.5


def check_adhesion_scale(scale) -> float:
    """``scale`` when it is a finite number in (0, :data:`MAX_ADHESION_SCALE`] [1].

    Raises
    ------
    WheelsetError
        Naming the value and the allowed range.
    """
    ok = (isinstance(scale, (int, float)) and not isinstance(scale, bool)
          and 0.0 < scale <= MAX_ADHESION_SCALE)
    if not ok:
        raise WheelsetError([f"adhesion_scale = {scale!r}: must be a number in (0, "
                             f"{MAX_ADHESION_SCALE:g}] (1: the law as given; mu(s, v) times "
                             "this factor)"], "adhesion scale")
    return float(scale)


#: Named parameter sets.  ``paper``: the eq 21 constants (ref. [23] of the paper,
#: "normal conditions" for a traction vehicle).  ``dry`` and ``wet``: the
#: friction parameters usually quoted from Polach (2005) for dry and wet rail,
#: ``μ0 = 0.55, A = 0.40, B = 0.60 s/m`` and ``μ0 = 0.30, A = 0.40, B = 0.20 s/m``,
#: mapped to eq 21 as ``a = (1 − A)μ0``, ``c = A·μ0``, ``b = B/3.6`` (per km/h).
#: Polach's reduction factors kA, kS are lumped into ρ_ad here.
ADHESION_PRESETS = {
    "paper": AdhesionLaw(),
    "dry": AdhesionLaw(a=0.33, b=0.60 / KMH_PER_MS, c=0.22, name="dry"),
    "wet": AdhesionLaw(a=0.18, b=0.20 / KMH_PER_MS, c=0.12, name="wet"),
}


def adhesion_law(name: str = "paper", rho: float | None = None) -> AdhesionLaw:
    """A named :data:`ADHESION_PRESETS` entry, optionally with another ρ_ad."""
    try:
        law = ADHESION_PRESETS[name]
    except KeyError:
        raise WheelsetError([f"adhesion = {name!r}: must be one of {sorted(ADHESION_PRESETS)}"],
                            "adhesion law") from None
    return law if rho is None else law.with_rho(rho).check()


def friction_coefficient(slip, speed, law: AdhesionLaw = ADHESION_PRESETS["paper"]):
    """Eq 21: ``f = a·exp(−b·v_kmh·|s|) + c`` [1].

    Parameters
    ----------
    slip : float or array
        Longitudinal relative slip s [1].
    speed : float or array
        Vehicle speed v [m/s].
    """
    s, v = np.asarray(slip, float), np.asarray(speed, float)
    return law.a * np.exp(-law.b * (v * KMH_PER_MS) * np.abs(s)) + law.c


def adhesion_coefficient(slip, speed, law: AdhesionLaw = ADHESION_PRESETS["paper"]):
    """Eq 20: adhesion coefficient μ(s, v) = T/N [1].

    Parameters
    ----------
    slip : float or array
        Longitudinal relative slip s = (rω − v)/v [1].
    speed : float or array
        Vehicle speed v [m/s].
    law : AdhesionLaw
        Parameters (default: the paper's, ρ_ad = 0.01).
    """
    x = np.asarray(slip, float) / law.rho
    shape = np.arctan(x) + x / (1.0 + x * x)
    return 2.0 / np.pi * friction_coefficient(slip, speed, law) * shape


def adhesion_slope(slip, speed, law: AdhesionLaw = ADHESION_PRESETS["paper"]):
    """Analytic slope dμ/ds of eq 20 [1], the quantity of eq 27 and Fig. 4.

    ``d/dx [atan x + x/(1+x²)] = 2/(1+x²)²`` and ``df/ds = −a·b·v_kmh·sign(s)·exp(−b v_kmh |s|)``.
    """
    s = np.asarray(slip, float)
    v_kmh = np.asarray(speed, float) * KMH_PER_MS
    x = s / law.rho
    shape = np.arctan(x) + x / (1.0 + x * x)
    dshape = 2.0 / (1.0 + x * x) ** 2 / law.rho
    e = np.exp(-law.b * v_kmh * np.abs(s))
    df = -law.a * law.b * v_kmh * np.sign(s) * e
    return 2.0 / np.pi * (df * shape + (law.a * e + law.c) * dshape)


def peak_slip(speed: float, law: AdhesionLaw = ADHESION_PRESETS["paper"]) -> float:
    """Slip s > 0 of the first maximum of adhesion at ``speed`` [m/s] [1]: the first sign
    change of dμ/ds on a logarithmic grid, refined with Brent's method.

    Raises
    ------
    WheelsetError
        When μ has no maximum below s = 1 (very poor adhesion, see the paper).
    """
    grid = np.geomspace(1e-6, 1.0, 2001)
    d = adhesion_slope(grid, speed, law)
    neg = np.nonzero(d <= 0)[0]
    if len(neg) == 0:
        raise WheelsetError([f"speed = {speed!r} m/s: adhesion has no maximum for 0 < s < 1"],
                            "adhesion law")
    k = int(neg[0])
    if k == 0:
        return float(grid[0])
    return float(brentq(lambda s: adhesion_slope(s, speed, law), grid[k - 1], grid[k],
                        xtol=1e-15, rtol=1e-13))
