"""The mu(I) rheology of dense granular flow (Jop, Forterre & Pouliquen 2006), regularised.

The stress of an incompressible dense granular flow is S = 2 eta D with the apparent viscosity
(Jop's convention, gdot = sqrt(2 D:D) = 2 sqrt(D_II))

    eta = mu(I) p / gdot,   I = gdot d / sqrt(p / rho_s),
    mu(I) = mu_s + (mu_2 - mu_s) / (1 + I_0 / I)                                     (JFP)

with the grain diameter d and the grain density rho_s. In the steady equations this law is
ill-posed (Barker, Schaeffer, Bohorquez & Gray 2015) where I is small and where it is large:
with nu = I mu'(I) / mu its tangent-to-secant ratio is r = nu and its pressure sensitivity
beta' = mu (1 - nu / 2), so the criterion of :mod:`silo_dolfinx.ellipticity` reads
kappa nu (1 - nu) > mu^2 (1 - nu / 2)^2 for well-posedness (plane, kappa = 4: Barker et al.'s
4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2 < 0; axisymmetric, over all hoop shares, kappa = 3; 3D,
over all strain directions, kappa = 3 too: the worst direction's middle principal share lies in
the axisymmetric range, :mod:`silo_dolfinx.ellipticity`). For glass beads that is I in
(0.0194, 0.852) in a plane scene and (0.0292, 0.567) in an axisymmetric or 3D one.

Partial regularisation (Barker & Gray 2017, J. Fluid Mech. 828): at low I, mu = sqrt(alpha /
ln(A / I)). They join it to the JFP law at its lower neutral point I_1^N with the value only;
here it joins at the point I_s just above it where the JFP's nu equals the branch's
mu^2 / (2 alpha), with A = I_s exp(alpha / mu(I_s)^2): value and slope then both match (C^1,
I_s = 0.0207 against I_1^N = 0.0194 for glass beads in the plane), so that Newton's method sees
no kink in the law (a kink at I_1^N stalled the solver near convergence). That branch has
nu = mu^2 / (2 alpha), so it is well-posed iff 2 alpha (1 - nu/2)^2 < kappa (1 - nu): alpha <
kappa / 2, i.e. Barker & Gray's alpha < 2 in the plane but alpha < 3/2 in an axisymmetric or 3D
scene (derived here; the option ``alpha_share`` is alpha / (kappa / 2)). No mu(I) cures the high-I
range (their abstract); here the viscosity floor mu_min does: where mu(I) p / gdot falls below
it the material is Newtonian, which removes the high-I band wherever
mu_min > mu d sqrt(p rho_s) / I_2^N (docs/discharge.md measures the choice).
Units: p in kPa (I uses p in Pa), d in m, rho_s in kg/m^3, eta in kPa s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from types import SimpleNamespace
from typing import ClassVar

import numpy as np
import ufl

from ..ellipticity import kappa
from ..errors import RangeError
from ..forms.kinematics import KINDS
from .base import INERTIAL_GUARD_RANGES, NUMPY_OPS, UFL_OPS, Material, Regularisation, require

#: Glass beads (Jop, Forterre & Pouliquen 2006): mu_s = tan 20.9 deg, mu_2 = tan 32.76 deg,
#: I_0 = 0.279, d = 0.53 mm; rho_s 2450 kg/m^3, solid fraction 0.6 (dense flowing beads).
GLASS_BEADS = dict(
    mu_s=math.tan(math.radians(20.9)),
    mu_2=math.tan(math.radians(32.76)),
    i0=0.279,
    d=0.53e-3,
    rho_s=2450.0,
    solid_fraction=0.6,
)
#: How the low-I range is treated: Barker & Gray's partial regularisation, or not at all.
LOW_I = ("barker-gray", "none")
#: Smallest pressure used in I and eta, kPa (guards p -> 0; below it the floor mu_min acts).
_P_EPS = 1e-9


def jfp(i, mu_s: float, mu_2: float, i0: float):
    """mu(I) of Jop, Forterre & Pouliquen (numpy or UFL)."""
    return mu_s + (mu_2 - mu_s) * i / (i0 + i)


def wellposedness_margin(i, mu_s: float, mu_2: float, i0: float, kp: float) -> np.ndarray:
    """Kappa nu (1 - nu) - mu^2 (1 - nu/2)^2 of the JFP law: > 0 well-posed (numpy)."""
    i = np.asarray(i, dtype=float)
    mu = jfp(i, mu_s, mu_2, i0)
    nu = i * (mu_2 - mu_s) * i0 / (i0 + i) ** 2 / mu
    return kp * nu * (1 - nu) - mu**2 * (1 - nu / 2) ** 2


@lru_cache(maxsize=64)
def neutral_points(mu_s: float, mu_2: float, i0: float, kp: float) -> tuple[float, float] | None:
    """(I_1^N, I_2^N): the range of I where the JFP law is well-posed; None if it is nowhere.

    Found on a logarithmic grid and refined by bisection to 1e-12 relative.
    """
    grid = np.logspace(-8, 4, 4801)
    good = wellposedness_margin(grid, mu_s, mu_2, i0, kp) > 0
    if not good.any():
        return None
    first, last = np.argmax(good), len(good) - 1 - np.argmax(good[::-1])

    def bisect(lo, hi):  # margin(lo) and margin(hi) of opposite signs
        f_lo = wellposedness_margin(lo, mu_s, mu_2, i0, kp) > 0
        for _ in range(200):
            mid = math.sqrt(lo * hi)
            if (wellposedness_margin(mid, mu_s, mu_2, i0, kp) > 0) == f_lo:
                lo = mid
            else:
                hi = mid
            if hi / lo - 1 < 1e-12:
                break
        return math.sqrt(lo * hi)

    low = bisect(grid[first - 1], grid[first]) if first > 0 else grid[0]
    high = bisect(grid[last], grid[last + 1]) if last < len(grid) - 1 else grid[-1]
    return float(low), float(high)


@lru_cache(maxsize=64)
def switch_point(mu_s: float, mu_2: float, i0: float, alpha: float) -> float:
    """The smallest I where the JFP law's nu reaches mu^2 / (2 alpha) (bisection to 1e-12)."""

    def gap(i):  # mu^2 - 2 alpha nu: > 0 below the switch
        mu = jfp(i, mu_s, mu_2, i0)
        return mu**2 - 2 * alpha * i * (mu_2 - mu_s) * i0 / (i0 + i) ** 2 / mu

    grid = np.logspace(-8, 2, 2001)
    below = gap(grid) > 0
    first = int(np.argmin(below))
    if below.all() or first == 0:
        raise ValueError(f"no switch point for alpha = {alpha:g}: nu never reaches mu^2/(2 alpha)")
    lo, hi = grid[first - 1], grid[first]
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if gap(mid) > 0 else (lo, mid)
        if hi / lo - 1 < 1e-12:
            break
    return float(math.sqrt(lo * hi))


@dataclass(frozen=True)
class MuI(Material):
    """The mu(I) rheology (Jop, Forterre & Pouliquen 2006), partially regularised at low I.

    Defaults: glass beads (:data:`GLASS_BEADS`).

    Attributes:
        mu_s: static friction coefficient mu_s (tan of the static friction angle), > 0.
        mu_2: limiting friction coefficient at large I, > mu_s.
        i0: inertial number I_0 at which mu is halfway from mu_s to mu_2, > 0.
        d: grain diameter, m, > 0.
        rho_s: grain (solid) density, kg/m^3, > 0.
        solid_fraction: solid volume fraction phi, in (0, 1): the bulk density is phi rho_s.
        low_i: barker-gray (default): mu = sqrt(alpha / ln(A / I)) below a point just above
            the lower neutral point of the scene's ellipticity criterion, joined with value and
            slope (after Barker & Gray 2017), well-posed;
            none: the JFP law at every I (ill-posed at low I: for comparison only).
        alpha_share: alpha of the low-I branch as a share of its well-posedness bound
            kappa / 2 (2 in a plane scene, 3/2 axisymmetric and 3D), in (0, 1); 0.95 gives
            Barker and Gray's alpha = 1.9 in the plane.
        reg: guards; mu_min is the viscosity floor that removes the high-I ill-posed band.
    """

    LAWS: ClassVar[tuple[str, ...]] = ("mu-i",)
    #: The kinematics its low-I regularisation is derived for: all (3D: kappa = 3, as
    #: axisymmetric; :mod:`silo_dolfinx.ellipticity`).
    SCENE_KINEMATICS: ClassVar[tuple[str, ...]] = KINDS
    WALL_FIELDS: ClassVar[tuple[str, ...]] = ("mu_s", "mu_2")
    #: A smooth viscosity floor of 1e-5 kPa s reached by continuation (the discharge is then
    #: within 0.3 % of its limit for a vanishing floor: docs/design/beverloo.md), a rate floor
    #: that keeps the dead zones' creep determinate, and a per-cell step limit (cells falling to
    #: the floor near the outlet would stall a step scaled as a whole); the first solve at
    #: 10 kPa s (fewer steps than at the paper's 150 on the flat silo). Inertia on: without it
    #: nothing but the floor holds the free outlet's flow (the paper's hopper with mu(I):
    #: 6600 m/s at the outlet, docs/discharge_model.md); --inertia off stays for comparisons.
    OPTION_DEFAULTS: ClassVar[dict] = {
        "inertia": True,
        "mu_min": 1e-5,
        "floor": "smooth",
        "dii_floor": 1e-8,
        "newton_step_limit": "clip",
        "continuation": "floor",
        "mu0": 10.0,
    }

    mu_s: float = GLASS_BEADS["mu_s"]
    mu_2: float = GLASS_BEADS["mu_2"]
    i0: float = GLASS_BEADS["i0"]
    d: float = GLASS_BEADS["d"]
    rho_s: float = GLASS_BEADS["rho_s"]
    solid_fraction: float = GLASS_BEADS["solid_fraction"]
    low_i: str = field(default="barker-gray", metadata={"choices": LOW_I})
    alpha_share: float = 0.95
    reg: Regularisation = field(
        default_factory=lambda: Regularisation(dii_floor=1e-8, mu_min=1e-5, floor="smooth")
    )

    def guard_ranges(self, inertia: bool) -> dict[str, tuple[float, float]]:
        """Those measured on the inertial flat silo (``INERTIAL_GUARD_RANGES``, docs/guards.md)."""
        return dict(INERTIAL_GUARD_RANGES)

    def __post_init__(self):
        require("mu_s", self.mu_s, self.mu_s > 0, "mu_s > 0")
        require("mu_2", self.mu_2, self.mu_2 > self.mu_s, f"mu_2 > mu_s = {self.mu_s:.4g}")
        require("i0", self.i0, self.i0 > 0, "i0 > 0")
        require("d", self.d, self.d > 0, "d > 0 (m)")
        require("rho_s", self.rho_s, self.rho_s > 0, "rho_s > 0 (kg/m^3)")
        frac = self.solid_fraction
        require("solid_fraction", frac, 0 < frac < 1, "0 < solid_fraction < 1")
        if self.low_i not in LOW_I:
            raise RangeError("low_i", self.low_i, " or ".join(LOW_I))
        share = self.alpha_share
        require("alpha_share", share, 0 < share < 1, "0 < alpha_share < 1")
        if self.low_i == "barker-gray":
            for kind in KINDS:
                if self.neutral(kind) is None:
                    raise RangeError(
                        "mu_s",
                        self.mu_s,
                        f"a law with a well-posed range of I in a {kind} scene: with mu_s = "
                        f"{self.mu_s:.4g}, mu_2 = {self.mu_2:.4g} there is none (Barker et al. "
                        "2015); lower mu_s or mu_2",
                    )

    # -- what the solver and the reports read ---------------------------------------------------

    @property
    def density(self) -> float:
        """The bulk density phi rho_s, kg/m^3."""
        return self.solid_fraction * self.rho_s

    @property
    def friction_angle_deg(self) -> float:
        """The static friction angle atan(mu_s), degrees."""
        return math.degrees(math.atan(self.mu_s))

    @property
    def ellipticity_remedy(self) -> str | None:
        """The partial regularisation for the plain law; a higher floor for the high-I band."""
        if self.low_i == "none":
            return "--low-i barker-gray regularises the low-I range"
        return None

    @property
    def ill_posed_advice(self) -> str:
        """Where the regularised law can still be ill-posed: the high-I band above the floor."""
        return self.ellipticity_remedy or (
            "with mu(I) these are high-I states (I above the upper neutral point) whose "
            "viscosity is above the floor --mu-min; a larger --mu-min removes them"
        )

    def wellposedness_record(self) -> dict:
        """The law, its low-I treatment and the neutral points of both scene kinds."""
        return {
            "law": self.law,
            "margin": None,
            "low_i": self.low_i,
            "neutral_points": {kind: self.neutral(kind) for kind in KINDS},
        }

    def neutral(self, kinematics: str) -> tuple[float, float] | None:
        """(I_1^N, I_2^N) of the JFP law in a scene kind (None: nowhere well-posed)."""
        return neutral_points(self.mu_s, self.mu_2, self.i0, kappa(kinematics))

    def branch(self, kinematics: str) -> tuple[float, float, float]:
        """(I_s, alpha, A) of the low-I branch in a scene kind: C^1 at the switch I_s."""
        alpha = self.alpha_share * kappa(kinematics) / 2
        i_s = switch_point(self.mu_s, self.mu_2, self.i0, alpha)
        mu = float(jfp(i_s, self.mu_s, self.mu_2, self.i0))
        return i_s, alpha, i_s * math.exp(alpha / mu**2)

    def numbers(self) -> dict[str, float]:
        """The law's parameters, the guards and the low-I branch of both scene kinds."""
        out = dict(
            mu_s=self.mu_s,
            mu_2=self.mu_2,
            i0=self.i0,
            d=self.d,
            rho_s=self.rho_s,
            **self.reg.numbers(),
        )
        if self.low_i == "barker-gray":
            for kind in KINDS:
                out.update(zip((f"i1_{kind}", f"alpha_{kind}", f"a_{kind}"), self.branch(kind)))
        return out

    # -- the law ----------------------------------------------------------------------------------

    def _law(self, d, p, q, kinematics: str, ops):
        """Eta before its bounds, kPa s: mu(I) p / gdot; 0 where p <= 0 (the floor acts)."""
        gdot = 2 * ops.sqrt(d)
        ps = ops.maximum(p, _P_EPS)
        inertial = gdot * q.d * ops.sqrt(q.rho_s / (1000.0 * ps))  # I, with p in Pa
        mu = jfp(inertial, q.mu_s, q.mu_2, q.i0)
        if self.low_i == "barker-gray":
            i1 = getattr(q, f"i1_{kinematics}")
            alpha, a = getattr(q, f"alpha_{kinematics}"), getattr(q, f"a_{kinematics}")
            low = ops.sqrt(alpha / ops.ln(a / ops.minimum(inertial, i1)))
            mu = ops.where(ops.lt(inertial, i1), low, mu)
        return ops.where(ops.gt(p, 0.0), mu * ps / gdot, 0.0)

    def viscosity(self, dii, p, q=None, kinematics: str = "plane") -> ufl.core.expr.Expr:
        """eta(D_II, p) as UFL, kPa s (the low-I branch of the scene kind's criterion)."""
        q = SimpleNamespace(**self.numbers()) if q is None else q
        d = ufl.max_value(dii, q.dii_floor)
        return self.reg.bound(self._law(d, p, q, kinematics, UFL_OPS), q.mu_min, q.mu_max, UFL_OPS)

    def viscosity_numpy(self, dii, p, kinematics: str = "plane") -> np.ndarray:
        """The same law in numpy, identical to :meth:`viscosity`."""
        r = self.reg
        d = np.maximum(np.asarray(dii, dtype=float), r.dii_floor)
        p = np.asarray(p, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            eta = self._law(d, p, SimpleNamespace(**self.numbers()), kinematics, NUMPY_OPS)
        return r.bound(eta, r.mu_min, r.mu_max, NUMPY_OPS)

    def friction(self, inertial, kinematics: str = "plane") -> np.ndarray:
        """mu(I) as the law uses it (with the low-I branch), numpy."""
        i = np.asarray(inertial, dtype=float)
        mu = jfp(i, self.mu_s, self.mu_2, self.i0)
        if self.low_i == "barker-gray":
            i1, alpha, a = self.branch(kinematics)
            with np.errstate(divide="ignore", invalid="ignore"):
                low = np.sqrt(alpha / np.log(a / np.minimum(i, i1)))
            mu = np.where(i < i1, low, mu)
        return mu
