"""The Gray-Stiles viscoplastic solid (eqs. 9, 19): the paper's law and its well-posed version.

Gray-Stiles yield function (eq. 9) with a von Mises potential and Perzyna flow (eq. 11), giving
the apparent viscosity of eq. 19. Units: D_II in 1/s^2, p and c in kPa, mu in kPa s, gamma
(fluidity) in 1/(kPa s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import ClassVar

import numpy as np
import ufl

from ..ellipticity import kappa
from ..errors import RangeError
from .base import INERTIAL_GUARD_RANGES, NUMPY_OPS, UFL_OPS, Material, Regularisation, require

#: Largest measured rise of beta'^2 / beta_crit^2 below the pivot over its value at the pivot
#: (1.75 with cohesion near p = c, 1.19 at m = 0.2; docs/wellposedness.md).
PIVOT_AMPLIFICATION = 1.8
#: The guards' ranges in the law's own scales, exact without inertia: eq. 19 gives
#: u(gamma; mu_max, mu_min, dii_floor) = gamma u(1; gamma mu_max, gamma mu_min, dii_floor /
#: gamma^2). Measured at gamma = 1, refinement 2 (docs/guards.md): gamma mu_max = 1e3 puts the
#: hopper's peak wall stress 42 % and its discharge 26 % above the rigid-plastic limit (1e4:
#: 8 % and 1.9 %); gamma mu_min = 1 cuts the silo's discharge by 42 % (0.1: 0.0 %); dii_floor =
#: 1e-8 gamma^2 raises the hopper's peak by 11 % (1e-9: 0.3 %).
VISCOUS_CAP, VISCOUS_FLOOR, VISCOUS_DII = 1e4, 0.1, 1e-9
#: Smallest yield term used in the well-posed branch's divisions, kPa^2 (guards p -> 0).
_Y_EPS = 1e-30


@dataclass(frozen=True)
class GrayStiles(Material):
    """Gray-Stiles yield function (eq. 9) with von Mises potential and Perzyna flow (eq. 11).

    Attributes:
        phi: internal (or, for the wall layer, wall) friction angle, degrees, in (0, 90).
        m: exponent of the yield function, in (0, 2].
        gamma: fluidity, 1/(kPa s), > 0.
        c: cohesion, kPa, >= 0. With c = 0 the cohesion terms are not built (eq. 10).
        law: wellposed (default) or paper. The paper's eq. 19 is not elliptic at slow shear,
            where its stress is nearly rate-independent but pressure-dependent
            (beta'^2 >= kappa r (1 - r), :mod:`silo_dolfinx.ellipticity`); on fine meshes the steady
            problem then has no well-behaved solution. wellposed keeps eq. 19 wherever it is
            elliptic with the margin below, and replaces it where it is not by a creep law
            tau ~ gdot^rho_1 that continues it with value and slope (C^1) from the rate where
            it loses the margin, and takes Y = 0 below p = c with cohesion
            (docs/wellposedness.md, eqs. W0-W5).
        margin: delta in [0, 1): the well-posed law keeps beta'^2 <= (1 - delta) kappa r (1 - r),
            i.e. its pressure sensitivity could grow by 1/sqrt(1 - delta) before the steady
            equations lost ellipticity. Kept on grids of (p, D_II) for 0.02 <= m <= 2 and
            c = 0 to 20 kPa (tests; docs/wellposedness.md), with the pivot margin where the
            creep branch needs more.
        reg: guards of the singular points of eq. 19.
    """

    LAWS: ClassVar[tuple[str, ...]] = ("wellposed", "paper")
    WALL_FIELDS: ClassVar[tuple[str, ...]] = ("phi", "c")

    phi: float
    m: float
    gamma: float
    c: float = 0.0
    law: str = "wellposed"
    margin: float = 0.1
    reg: Regularisation = field(default_factory=Regularisation)

    def __post_init__(self):
        require("phi", self.phi, 0 < self.phi < 90, "0 < phi < 90 degrees")
        require("m", self.m, 0 < self.m <= 2, "0 < m <= 2")
        require("gamma", self.gamma, self.gamma > 0, "gamma > 0 (1/(kPa s))")
        require("c", self.c, self.c >= 0, "c >= 0 (kPa)")
        if self.law not in self.LAWS:
            raise RangeError("law", self.law, " or ".join(self.LAWS))
        require("margin", self.margin, 0 <= self.margin < 1, "0 <= margin < 1")

    def guard_ranges(self, inertia: bool) -> dict[str, tuple[float, float]]:
        """The guards' ranges in units of 1/gamma (VISCOUS_*); with inertia, or those measured.

        With inertia the flow's viscosity no longer scales as 1/gamma (at gamma = 1e4 on the
        inertial flat silo gamma mu_min = 1 changed nothing), so the looser of the two ranges.
        """
        g = self.gamma
        viscous = {
            "mu_max": (VISCOUS_CAP / g, INERTIAL_GUARD_RANGES["mu_max"][1]),
            "mu_min": (0.0, VISCOUS_FLOOR / g),
            "dii_floor": (0.0, VISCOUS_DII * g**2),
        }
        if not inertia:
            return viscous
        fast = INERTIAL_GUARD_RANGES
        return {k: (min(lo, fast[k][0]), max(hi, fast[k][1])) for k, (lo, hi) in viscous.items()}

    def guard_note(self, inertia: bool) -> str:
        """The fluidity the ranges scale with."""
        with_inertia = ", or the inertial flat silo's range" if inertia else ""
        return (
            f" at gamma = {self.gamma:g} 1/(kPa s) (gamma mu_max >= {VISCOUS_CAP:g}, gamma mu_min"
            f" <= {VISCOUS_FLOOR:g}, dii_floor <= {VISCOUS_DII:g} gamma^2{with_inertia})"
        )

    # -- what the solver and the reports read ---------------------------------------------------

    @property
    def default_cell_mean(self) -> str:
        """Arithmetic (the paper's eq. 52) with the paper's law, geometric with the well-posed."""
        return "arithmetic" if self.law == "paper" else "geometric"

    @property
    def friction_angle_deg(self) -> float:
        """The friction angle phi, degrees."""
        return self.phi

    @property
    def ellipticity_remedy(self) -> str | None:
        """The well-posed law, for the paper's."""
        return "--law wellposed keeps them elliptic" if self.law == "paper" else None

    @property
    def ill_posed_advice(self) -> str:
        """The well-posed law for the paper's; else the limits of the checked grids."""
        return self.ellipticity_remedy or (
            "such states lie outside the grids on which the well-posed law was checked"
        )

    def wellposedness_record(self) -> dict:
        """The law and, for the well-posed law, its margin."""
        return {"law": self.law, "margin": self.margin if self.law == "wellposed" else None}

    @property
    def uniqueness(self) -> str | None:
        """The paper's law: the start picks one of several discrete solutions (measured).

        Silo r = 4, eq. 19 as printed: gamma = 1 / mu_max 1e3 from mu0 = 150, and gamma = 0.1
        / mu_max 1e4 (the same problem: u(gamma, mu_max) = gamma u(1, gamma mu_max)) from
        mu0 = 1500, agree to 10 digits; from the unscaled mu0 = 150 Newton converges (residual
        1e-11) to another state, discharge 0.11 % and outlet velocity 0.46 % apart. The
        well-posed law gives one answer from all three starts (docs/wellposedness.md).
        """
        if self.law != "paper":
            return None
        return (
            "with --law paper the discrete problem can have more than one solution, and the "
            "start (--mu0) picks one: measured on the silo at r = 4, 0.11 % apart in the "
            "discharge and 0.46 % in the outlet velocity, both converged to 1e-11 "
            "(docs/wellposedness.md); the default law gives one answer from every start"
        )

    @property
    def k2(self) -> float:
        """k^2 = sin^2(phi) of eq. 2."""
        return math.sin(math.radians(self.phi)) ** 2

    @property
    def pivot_margin(self) -> float:
        """The margin delta' the well-posed law's pivot J_1 is built with (W2).

        Below the pivot, the creep branch depends on p also through J_1(p), which raises
        beta'^2 / beta_crit^2 above its pivot value by up to PIVOT_AMPLIFICATION where J_1
        varies fast with p: with cohesion near p = c, and for m < 0.4. There the pivot is built
        with 1 - delta' = (1 - delta) / PIVOT_AMPLIFICATION, so that the margin delta is kept;
        for c = 0 and m >= 0.4 (amplification <= 1.0 measured) delta' = delta.
        """
        if self.c == 0.0 and self.m >= 0.4:
            return self.margin
        return 1.0 - (1.0 - self.margin) / PIVOT_AMPLIFICATION

    def numbers(self) -> dict[str, float]:
        """k2, m, gamma, c, the pivot margin and the guards."""
        return dict(
            k2=self.k2,
            m=self.m,
            gamma=self.gamma,
            c=self.c,
            **self.reg.numbers(),
            pivot_margin=self.pivot_margin,
        )

    # -- the law ----------------------------------------------------------------------------------

    def _yield(self, p, q, ops):
        """Y(p) = k^2 <p + c>^m (p - c) of eq. 9 and its slope Y'(p), kPa^2 and kPa.

        The Macaulay bracket is a conditional in UFL, so that its derivative is 0, not 0 * inf,
        below p = -c (for m < 1 the power has an infinite slope there). The slope is evaluated
        at p >= _Y_EPS-sized guards: it only enters the well-posed branch, where Y > 0.
        """
        if self.c == 0.0:  # eq. 10: no cohesion terms
            y = q.k2 * ops.maximum(p, 0.0) ** (q.m + 1)
            return y, q.k2 * (q.m + 1) * ops.maximum(p, _Y_EPS) ** q.m
        s = p + q.c
        y = ops.where(ops.gt(s, 0.0), q.k2 * ops.maximum(s, 0.0) ** q.m * (p - q.c), 0.0)
        sg = ops.maximum(s, _Y_EPS)
        slope = ops.where(ops.gt(s, 0.0), q.k2 * sg ** (q.m - 1) * (q.m * (p - q.c) + sg), 0.0)
        if self.law == "paper":
            return y, slope
        # W0: below p = c eq. 9 gives Y < 0, a yield term that lowers the stress and whose
        # pressure sensitivity is unbounded where the radicand of eq. 19 vanishes; the
        # well-posed law takes Y = 0 there (purely rate-dependent, elliptic).
        above = ops.gt(p, q.c)
        return ops.where(above, y, 0.0), ops.where(above, slope, 0.0)

    def _law(self, d, p, q, kp0: float, ops):
        """Mu before its bounds: eq. 19, or the well-posed law (eqs. W0-W5), kPa s.

        ``d`` is the floored D_II (1/s^2), ``kp0`` the ellipticity constant KAPPA of the scene
        kind. With the rate term R = 2 sqrt(D_II) / gamma and J = R / Y, eq. 19 reads
        tau = sqrt(Y (1 + J)) (tau = mu gdot = sqrt(S_II)); it keeps the margin iff J >= J_1(p)
        (W2), and below J_1 the well-posed law continues it as the creep law
        tau = sqrt(Y (1 + J_1)) (J / J_1)^rho_1 (W4), which has the same value and slope at J_1
        and the rate sensitivity rho_1 = J_1 / (2 (1 + J_1)) (W3) below.
        """
        rate = 2 / q.gamma * ops.sqrt(d)
        y, slope = self._yield(p, q, ops)
        radicand = rate + y
        # eq. 19; a negative radicand gives mu_min (as a conditional, for a finite derivative)
        mu = ops.where(ops.gt(radicand, 0.0), ops.sqrt(ops.maximum(radicand, 0.0) / (4 * d)), 0.0)
        if self.law == "paper":
            return mu
        kp = kp0 * (1 - q.pivot_margin)  # W2 with the pivot's margin (see pivot_margin)
        ys = ops.maximum(y, _Y_EPS)
        four_b2 = slope**2 / ys  # W1: 4 b^2, b = d sqrt(Y) / dp
        j1 = (four_b2 - 2 * kp + ops.sqrt(four_b2**2 + 4 * kp**2)) / (2 * kp)  # W2
        j1 = ops.maximum(j1, 1e-12)  # J_1 = 0 only where Y' = 0 (p <= -c): eq. 19 is kept
        rho = j1 / (2 * (1 + j1))  # W3: the rate sensitivity of eq. 19 at the pivot
        xi = ops.maximum(rate / (ys * j1), 1e-300)  # J / J_1 < 1 in the creep branch
        creep = ops.sqrt(ys * (1 + j1) / (4 * d)) * ops.exp(rho * ops.ln(xi))  # W4
        return ops.where(ops.lt(rate, j1 * y), creep, mu)

    def viscosity(self, dii, p, q=None, kinematics: str = "plane") -> ufl.core.expr.Expr:
        """Apparent viscosity mu(D_II, p) (eq. 19 or the well-posed law) as UFL, kPa s.

        Args:
            dii: D_II, 1/s^2.
            p: pressure, kPa.
            q: parameters to use instead of this material's numbers, e.g. from
                :meth:`constants`. Whether the cohesion terms exist is decided by ``self.c``.
            kinematics: ``"plane"``, ``"axisymmetric"`` or ``"3d"``: the well-posed law keeps the
                margin over the strain directions of that kind (hoop or 3D strain included).
        """
        q = SimpleNamespace(**self.numbers()) if q is None else q
        d = ufl.max_value(dii, q.dii_floor)
        mu = self._law(d, p, q, kappa(kinematics), UFL_OPS)
        return self.reg.bound(mu, q.mu_min, q.mu_max, UFL_OPS)

    def viscosity_numpy(self, dii, p, kinematics: str = "plane") -> np.ndarray:
        """The same law in numpy, identical to :meth:`viscosity`."""
        r = self.reg
        d = np.maximum(np.asarray(dii, dtype=float), r.dii_floor)
        p = np.asarray(p, dtype=float)
        q = SimpleNamespace(**self.numbers())
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            mu = self._law(d, p, q, kappa(kinematics), NUMPY_OPS)
        return r.bound(mu, r.mu_min, r.mu_max, NUMPY_OPS)

    def yield_term(self, p) -> np.ndarray:
        """Y(p) of eq. 9 as this law uses it (W0 below p = c for the well-posed law), kPa^2."""
        q = SimpleNamespace(**self.numbers())
        return self._yield(np.asarray(p, dtype=float), q, NUMPY_OPS)[0]

    def viscosity_from_stress(self, s_ii, p) -> np.ndarray:
        """Eq. 17: mu from the deviatoric invariant S_II (kPa^2) and p, for checks of eq. 19."""
        s_ii = np.asarray(s_ii, dtype=float)
        y = self.yield_term(p)
        return np.sqrt(s_ii) / (self.gamma * (s_ii - y))
