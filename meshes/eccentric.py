"""An outlet off the silo's axis: what the circular and the rectangular 3D silo share.

The outlet's centre lies at x = e L (``eccentricity`` e, ``L`` the radius or the half-width of
the bin along x); the hopper is oblique: its section at height z is the centric one moved along
x by e L (1 - z / h), h the hopper's height, so that it meets the bin on the silo's axis. An
eccentric silo is meshed as the half y >= 0 (its plane x = 0 lies inside), a centric one as the
quarter x, y >= 0. Lengths in m.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from ..errors import RangeError


class EccentricOutlet(ABC):
    """Mixin of a 3D geometry dataclass with an ``eccentricity`` field.

    The class sets :meth:`eccentric_reach` (L, m) and :meth:`sheared_height` (h, m).
    """

    eccentricity: float

    @abstractmethod
    def eccentric_reach(self) -> float:
        """L: the radius or half-width the eccentricity is a share of, m."""

    @abstractmethod
    def sheared_height(self) -> float:
        """h: the height of the oblique hopper, m."""

    def check_eccentricity(self, limit: float, expression: str, note: str) -> None:
        """RangeError naming ``eccentricity`` unless 0 <= e < limit (``expression`` = limit)."""
        e = self.eccentricity
        if not (math.isfinite(e) and 0 <= e < limit):
            raise RangeError(
                "eccentricity", e, f"0 <= eccentricity < {expression} = {limit:.4g} ({note})"
            )

    @property
    def turns(self) -> int:
        """Quarter turns meshed: 1 (centric) or 2 (eccentric: a half, y >= 0)."""
        return 2 if self.eccentricity > 0 else 1

    @property
    def flux_factor(self) -> float:
        """The whole silo's flux over the meshed part's: 4 (a quarter) or 2 (a half)."""
        return 4.0 / self.turns

    @property
    def symmetry_axis(self) -> bool:
        """Whether the mesh has the ``axis`` plane x = 0 (the quarter only)."""
        return self.turns == 1

    def outlet_centre(self, z: np.ndarray) -> np.ndarray:
        """The section centres' x at heights ``z``: e L at the outlet, 0 in the bin, m."""
        z = np.asarray(z, dtype=float)
        return (
            self.eccentricity
            * self.eccentric_reach()
            * np.clip(1.0 - z / self.sheared_height(), 0.0, 1.0)
        )

    def wall_angle_deg(self, x, y, z) -> np.ndarray:
        """Angle of wall points from the x axis about their section's centre, degrees."""
        return np.degrees(np.arctan2(y, np.asarray(x) - self.outlet_centre(z)))
