"""Constitutive models: the Gray-Stiles viscoplastic solid (eqs. 9, 19) and a Newtonian fluid.

Each material returns its apparent viscosity mu(D_II, p) as UFL (for the solver) and as numpy
(for tests and post-processing). Units: D_II in 1/s^2, p and c in kPa, mu in kPa s, gamma
(fluidity) in 1/(kPa s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import ufl


def _require(name: str, value: float, ok: bool, allowed: str) -> None:
    if not (ok and math.isfinite(value)):
        raise ValueError(f"{name} = {value!r} is out of range: allowed {allowed}")


@dataclass(frozen=True)
class Regularisation:
    """Guards at the singular points of eq. 19; every one is a named, documented choice.

    Attributes:
        dii_floor: lower bound on D_II, 1/s^2. Eq. 19 divides by D_II, so rigid (plug) zones
            with D_II -> 0 would give mu -> infinity; D_II is replaced by max(D_II, dii_floor).
        mu_min: lower bound on mu, kPa s. Reached where the radicand of eq. 19 is negative
            (p < c with cohesion, or p + c < 0): there the yield stress is zero and the material
            offers only this residual viscosity.
        mu_max: upper bound on mu, kPa s. Caps the viscosity of nearly rigid zones so that the
            penalty alpha_e = zeta mu_e and the matrix conditioning stay bounded.
        cap: how mu_max is applied. ``"smooth"`` (default): mu_max in series,
            mu = mu_raw mu_max / (mu_raw + mu_max), smooth in mu_raw, so that Newton's method
            sees no kink where a cell turns rigid; on refined meshes the clipped variant stalls
            (silo r = 16, hopper r = 8, docs/solvers.md). ``"hard"``: min(mu_raw, mu_max), the
            earlier default. Both tend to the rigid-plastic limit as mu_max grows; the series
            form lowers mu by mu^2 / (mu + mu_max), i.e. 9 % at mu = mu_max / 10.
    """

    dii_floor: float = 1e-12
    mu_min: float = 1e-2
    mu_max: float = 1e4
    cap: str = "smooth"

    def __post_init__(self):
        _require("dii_floor", self.dii_floor, self.dii_floor > 0, "dii_floor > 0 (1/s^2)")
        _require("mu_min", self.mu_min, self.mu_min > 0, "mu_min > 0 (kPa s)")
        _require("mu_max", self.mu_max, self.mu_max > self.mu_min, "mu_max > mu_min (kPa s)")
        if self.cap not in ("smooth", "hard"):
            raise ValueError(f"cap = {self.cap!r} is out of range: allowed 'smooth' or 'hard'")

    @property
    def rigid_viscosity(self) -> float:
        """Viscosity above which a cell counts as rigid (raw eq. 19 value >= mu_max), kPa s."""
        return 0.5 * self.mu_max if self.cap == "smooth" else 0.999 * self.mu_max

    def bound(self, mu, mu_min, mu_max, minimum, maximum):
        """Mu_max (in series or clipped), then the floor mu_min; UFL or numpy min/max."""
        mu = mu * mu_max / (mu + mu_max) if self.cap == "smooth" else minimum(mu, mu_max)
        return maximum(mu, mu_min)


@dataclass(frozen=True)
class GrayStiles:
    """Gray-Stiles yield function (eq. 9) with von Mises potential and Perzyna flow (eq. 11).

    Attributes:
        phi_deg: internal (or, for the wall layer, wall) friction angle, degrees, in (0, 90).
        m: exponent of the yield function, in (0, 2].
        gamma: fluidity, 1/(kPa s), > 0.
        c: cohesion, kPa, >= 0. With c = 0 the cohesion terms are not built (eq. 10).
        reg: guards of the singular points of eq. 19.
    """

    phi_deg: float
    m: float
    gamma: float
    c: float = 0.0
    reg: Regularisation = Regularisation()

    def __post_init__(self):
        _require("phi", self.phi_deg, 0 < self.phi_deg < 90, "0 < phi < 90 degrees")
        _require("m", self.m, 0 < self.m <= 2, "0 < m <= 2")
        _require("gamma", self.gamma, self.gamma > 0, "gamma > 0 (1/(kPa s))")
        _require("c", self.c, self.c >= 0, "c >= 0 (kPa)")

    @property
    def k2(self) -> float:
        """k^2 = sin^2(phi) of eq. 2."""
        return math.sin(math.radians(self.phi_deg)) ** 2

    def _yield_term(self, p, maximum, q=None):
        # k^2 <p + c>^m (p - c) of eq. 9; the Macaulay bracket keeps the power real for p < -c.
        q = self if q is None else q
        if self.c == 0.0:
            return q.k2 * maximum(p, 0.0) ** (q.m + 1)  # eq. 10
        return q.k2 * maximum(p + q.c, 0.0) ** q.m * (p - q.c)

    def _yield_term_ufl(self, p, q):
        # As _yield_term, with the bracket as a conditional: its derivative is then 0, not
        # 0 * inf, below p = -c (for m < 1 the power has an infinite slope at p = -c).
        if self.c == 0.0:
            return q.k2 * ufl.max_value(p, 0.0) ** (q.m + 1)  # eq. 10
        s = p + q.c
        return ufl.conditional(ufl.gt(s, 0.0), q.k2 * s**q.m * (p - q.c), 0.0)

    def constants(self, mesh) -> SimpleNamespace:
        """The parameters as dolfinx Constants on ``mesh``.

        k2, m, gamma, c, dii_floor, mu_min and mu_max as Constants, so that forms compiled once
        serve every parameter value.
        """
        from dolfinx import fem

        values = dict(
            k2=self.k2,
            m=self.m,
            gamma=self.gamma,
            c=self.c,
            dii_floor=self.reg.dii_floor,
            mu_min=self.reg.mu_min,
            mu_max=self.reg.mu_max,
        )
        return SimpleNamespace(**{k: fem.Constant(mesh, float(v)) for k, v in values.items()})

    def viscosity(self, dii, p, q=None) -> ufl.core.expr.Expr:
        """Apparent viscosity mu(D_II, p) of eq. 19 as UFL, kPa s, with the guards applied.

        Args:
            dii: D_II, 1/s^2.
            p: pressure, kPa.
            q: parameters to use instead of this material's numbers, e.g. from
                :meth:`constants`. Whether the cohesion terms exist is decided by ``self.c``.
        """
        q = (
            SimpleNamespace(**vars(self.reg), k2=self.k2, m=self.m, gamma=self.gamma, c=self.c)
            if q is None
            else q
        )
        d = ufl.max_value(dii, q.dii_floor)
        radicand = 2 / q.gamma * ufl.sqrt(d) + self._yield_term_ufl(p, q)
        # eq. 19; a negative radicand gives mu_min (as a conditional, for a finite derivative)
        mu = ufl.conditional(ufl.gt(radicand, 0.0), ufl.sqrt(radicand / (4 * d)), 0.0)
        return self.reg.bound(mu, q.mu_min, q.mu_max, ufl.min_value, ufl.max_value)

    def viscosity_numpy(self, dii, p) -> np.ndarray:
        """Eq. 19 in numpy, identical to :meth:`viscosity`."""
        r = self.reg
        d = np.maximum(np.asarray(dii, dtype=float), r.dii_floor)
        p = np.asarray(p, dtype=float)
        radicand = np.maximum(2 / self.gamma * np.sqrt(d) + self._yield_term(p, np.maximum), 0.0)
        return r.bound(np.sqrt(radicand / (4 * d)), r.mu_min, r.mu_max, np.minimum, np.maximum)

    def viscosity_from_stress(self, s_ii, p) -> np.ndarray:
        """Eq. 17: mu from the deviatoric invariant S_II (kPa^2) and p, for checks of eq. 19."""
        s_ii = np.asarray(s_ii, dtype=float)
        return np.sqrt(s_ii) / (self.gamma * (s_ii - self._yield_term(np.asarray(p), np.maximum)))


@dataclass(frozen=True)
class Newtonian:
    """Constant viscosity fluid, for verification against exact solutions.

    Attributes:
        mu: viscosity, kPa s, > 0.
    """

    mu: float

    def __post_init__(self):
        _require("mu", self.mu, self.mu > 0, "mu > 0 (kPa s)")

    def constants(self, mesh) -> None:
        """A Newtonian fluid has no nonlinear parameters."""
        return None

    def viscosity(self, dii, p, q=None) -> ufl.core.expr.Expr:
        """The constant viscosity as UFL (``q`` is ignored)."""
        return ufl.as_ufl(self.mu) + 0 * dii

    def viscosity_numpy(self, dii, p) -> np.ndarray:
        """The constant viscosity, broadcast to the shape of dii."""
        return np.full(np.shape(dii), self.mu)


Material = GrayStiles | Newtonian
