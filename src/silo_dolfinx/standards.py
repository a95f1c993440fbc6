"""Engineering cross-checks: EN 1991-4 (Janssen) bin pressures and the hopper slice solution.

Units: heights and lengths in m, unit weight gamma = rho g in kPa/m (kN/m^3), pressures in kPa,
angles in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _deg(x: float) -> float:
    return math.radians(x)


@dataclass(frozen=True)
class JanssenBin:
    """EN 1991-4 (Sec. 5.2) Janssen pressures in a vertical bin.

    Attributes:
        unit_weight: gamma = rho g, kPa/m.
        phi: angle of internal friction, deg; K = 1.1 (1 - sin phi) (EN 1991-4, 4.2.2).
        phi_wall: wall friction angle, deg; mu_w = tan(phi_wall).
        radius: hydraulic radius R = A/U, m (half-width of a plane silo, D/4 of a circular one).
        discharge_factor: C_h, the EN 1991-4 discharge factor on the filling pressure (1.15).
    """

    unit_weight: float
    phi: float
    phi_wall: float
    radius: float
    discharge_factor: float = 1.15

    @property
    def K(self) -> float:
        """Lateral pressure ratio K = 1.1 (1 - sin phi)."""
        return 1.1 * (1.0 - math.sin(_deg(self.phi)))

    @property
    def mu_w(self) -> float:
        """Wall friction coefficient tan(phi_wall)."""
        return math.tan(_deg(self.phi_wall))

    @property
    def z0(self) -> float:
        """Janssen characteristic depth z0 = R / (K mu_w), m."""
        return self.radius / (self.K * self.mu_w)

    def vertical_filling(self, z) -> np.ndarray:
        """Vertical pressure p_vf(z) = gamma z0 (1 - exp(-z/z0)) at depth z below the surface."""
        z = np.asarray(z, dtype=float)
        return self.unit_weight * self.z0 * (1.0 - np.exp(-z / self.z0))

    def horizontal_filling(self, z) -> np.ndarray:
        """Horizontal (wall normal) pressure p_hf = gamma R / mu_w (1 - exp(-z/z0))."""
        return self.K * self.vertical_filling(z)

    def horizontal_discharge(self, z) -> np.ndarray:
        """Discharge horizontal pressure p_he = C_h p_hf."""
        return self.discharge_factor * self.horizontal_filling(z)


@dataclass(frozen=True)
class HopperSlice:
    """EN 1991-4 (Sec. 6.3) hopper pressures from the slice (Walker) solution, flowing state.

    The pressure normal to the hopper wall is p_n = F_e p_v with the mean vertical stress

        p_v(x) = gamma h_h / (n - 1) [x/h_h - (x/h_h)^n] + p_vft (x/h_h)^n,

    x the height above the (virtual) apex, h_h the apex-to-transition height, n = S (F_e mu_w
    cot(beta) + F_e) - 2, S = 2 for a cone and 1 for a wedge, and the discharge ratio

        F_e = (1 + sin(phi) cos(eps)) / (1 - sin(phi) cos(2 beta + eps)),
        eps = phi_w + arcsin(sin(phi_w) / sin(phi)).

    Attributes:
        unit_weight: gamma = rho g, kPa/m.
        phi: effective angle of internal friction, deg.
        phi_wall: hopper wall friction angle, deg (must not exceed phi).
        half_angle: hopper half-angle beta from the vertical, deg.
        apex_height: h_h, height of the transition above the virtual apex, m.
        conical: True for a cone (S = 2), False for a plane wedge (S = 1).
        top_pressure: p_vft, mean vertical pressure at the transition, kPa.
    """

    unit_weight: float
    phi: float
    phi_wall: float
    half_angle: float
    apex_height: float
    conical: bool = True
    top_pressure: float = 0.0

    def __post_init__(self):
        if not 0 < self.phi_wall <= self.phi:
            raise ValueError(
                f"phi_wall = {self.phi_wall!r} is out of range: the slice solution needs "
                f"0 < phi_wall <= phi = {self.phi!r} deg"
            )

    @property
    def F(self) -> float:
        """Discharge ratio F_e of normal wall pressure to mean vertical stress."""
        phi, pw, b = _deg(self.phi), _deg(self.phi_wall), _deg(self.half_angle)
        eps = pw + math.asin(min(1.0, math.sin(pw) / math.sin(phi)))
        # Both factors from the same Mohr circle of the flowing (passive) state: the wall normal
        # stress p (1 + sin phi cos eps) over the mean vertical stress p (1 - sin phi cos(2 beta
        # + eps)). An earlier version had 2 sin phi in the numerator, which breaks that symmetry.
        return (1 + math.sin(phi) * math.cos(eps)) / (1 - math.sin(phi) * math.cos(2 * b + eps))

    @property
    def n(self) -> float:
        """Exponent n = S (F mu_w cot beta + F) - 2."""
        s = 2.0 if self.conical else 1.0
        mu = math.tan(_deg(self.phi_wall))
        return s * (self.F * mu / math.tan(_deg(self.half_angle)) + self.F) - 2.0

    def vertical(self, x) -> np.ndarray:
        """Mean vertical stress p_v at height x above the apex, kPa."""
        xi = np.asarray(x, dtype=float) / self.apex_height
        n = self.n
        return (
            self.unit_weight * self.apex_height / (n - 1) * (xi - xi**n) + self.top_pressure * xi**n
        )

    def normal(self, x) -> np.ndarray:
        """Wall normal pressure p_ne = F_e p_v at height x above the apex, kPa."""
        return self.F * self.vertical(x)


def reference_curves(scene) -> tuple[list, str]:
    """EN 1991-4 wall pressure curves for a scene's wall plot: (curves, note).

    A plane silo gets the Janssen bin curves (filling and discharge) over its bin; a hopper
    without a bin the slice solution (discharge) along its wall, conical (axisymmetric) or
    wedge (plane); anything else (a user mesh, a hopper under a bin) none. Curves are (label,
    heights m, kPa).
    """
    from .meshes import HopperGeometry, SiloGeometry

    g = scene.geometry
    phi = scene.bulk.phi_deg
    phi_wall = scene.wall.phi_deg if scene.wall is not None else phi
    if isinstance(g, SiloGeometry) and scene.kinematics == "plane":
        j = JanssenBin(scene.rho_g, phi, phi_wall, g.bin_width / 2)
        y = np.linspace(g.hopper_height, g.height, 60)
        z = g.height - y
        note = (
            f"EN 1991-4 Janssen in the bin: p_h = gamma R / mu_w (1 - exp(-z/z0)), "
            f"z0 = R/(K mu_w), K = 1.1(1 - sin phi) = {j.K:.3f}, mu_w = tan phi_w = "
            f"{j.mu_w:.3f}, R = A/U = {j.radius} m, gamma = {j.unit_weight:.2f} kPa/m; discharge "
            f"C_h = 1.15. Not applicable in the hopper."
            + (
                " phi_w = phi: the wall is as rough as the material, so this is the rough-wall "
                "limit."
                if phi_wall >= phi
                else ""
            )
        )
        return [
            ("EN 1991-4 Janssen, filling", y, j.horizontal_filling(z)),
            ("EN 1991-4 Janssen, discharge (x 1.15)", y, j.horizontal_discharge(z)),
        ], note
    if isinstance(g, HopperGeometry) and g.bin_height == 0:
        beta = g.half_angle_deg
        below = g.outlet_radius / math.tan(math.radians(beta))
        conical = scene.kinematics == "axisymmetric"
        h = HopperSlice(scene.rho_g, phi, phi_wall, beta, g.cone_height + below, conical)
        y = np.linspace(0.0, g.cone_height, 60)
        note = (
            f"EN 1991-4 / Walker slice solution, flowing (discharge) state: p_n = F_e p_v, "
            f"F_e = {h.F:.3f}, n = {h.n:.2f}, beta = {beta} deg, phi = {h.phi} deg, phi_w = "
            f"{h.phi_wall} deg, gamma = {h.unit_weight:.3f} kPa/m, "
            f"{'cone' if conical else 'wedge'}, free surface at the top (p_vft = 0). Assumes "
            "mass flow and a radial stress field."
        )
        return [("EN 1991-4 slice (Walker), discharge", y, h.normal(y + below))], note
    return [], ""
