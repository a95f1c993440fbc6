"""A Newtonian fluid: constant viscosity, for verification against exact solutions."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import ufl

from .base import Material, require


@dataclass(frozen=True)
class Newtonian(Material):
    """Constant viscosity fluid, for verification against exact solutions.

    Attributes:
        mu: viscosity, kPa s, > 0.
    """

    LAWS: ClassVar[tuple[str, ...]] = ("newtonian",)

    mu: float

    def __post_init__(self):
        require("mu", self.mu, self.mu > 0, "mu > 0 (kPa s)")

    @property
    def nonlinear(self) -> bool:
        """A constant viscosity does not depend on the flow."""
        return False

    @property
    def bounds(self) -> tuple[float, float]:
        """The viscosity itself, twice."""
        return self.mu, self.mu

    def constants(self, mesh) -> None:
        """A Newtonian fluid has no nonlinear parameters."""
        return None

    def viscosity(self, dii, p, q=None, kinematics: str = "plane") -> ufl.core.expr.Expr:
        """The constant viscosity as UFL (``q`` and ``kinematics`` are ignored)."""
        return ufl.as_ufl(self.mu) + 0 * dii

    def viscosity_numpy(self, dii, p, kinematics: str = "plane") -> np.ndarray:
        """The constant viscosity, broadcast to the shape of dii."""
        return np.full(np.shape(dii), self.mu)
