"""Engineering cross-checks: EN 1991-4 (Janssen) bin pressures and the hopper slice solution.

Units: heights and lengths in m, unit weight gamma = rho g in kPa/m (kN/m^3), pressures in kPa,
angles in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .radial_field import wall_yield_angle

#: Labels of the hopper curves: a steep hopper's discharge curve (it starts at the switch
#: value) and a shallow hopper's only one; consumers look them up by these names.
HOPPER_DISCHARGE = "EN 1991-4 hopper, discharge"
SHALLOW_HOPPER = "EN 1991-4 shallow hopper, filling = discharge"


def _deg(x: float) -> float:
    return math.radians(x)


def lateral_pressure_ratio(phi: float) -> float:
    """EN 1991-4 (4.2.2): K = 1.1 (1 - sin phi), phi in degrees."""
    return 1.1 * (1.0 - math.sin(_deg(phi)))


def steep_limit(phi: float, phi_wall: float) -> float:
    """EN 1991-4 eq. (6.1): a hopper is steep if tan(beta) < (1 - K) / (2 mu_h), this bound.

    K = :func:`lateral_pressure_ratio` and mu_h = tan(phi_wall); angles in degrees. A shallow
    hopper mobilises only the wall friction mu_heff = this bound / tan(beta) (eq. 6.26), see
    :class:`HopperSlice`.
    """
    return (1.0 - lateral_pressure_ratio(phi)) / (2.0 * math.tan(_deg(phi_wall)))


def is_steep(phi: float, phi_wall: float, half_angle: float) -> bool:
    """True if a hopper of half-angle ``half_angle`` (deg) is steep (:func:`steep_limit`)."""
    return math.tan(_deg(half_angle)) < steep_limit(phi, phi_wall)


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
        return lateral_pressure_ratio(self.phi)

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
    """EN 1991-4 (Sec. 6.3) hopper pressures from the slice (Walker) solution.

    The pressure normal to the hopper wall is p_n = F p_v with the mean vertical stress (6.8)

        p_v(x) = gamma h_h / (n - 1) [x/h_h - (x/h_h)^n] + p_vft (x/h_h)^n,

    x the height above the (virtual) apex, h_h the apex-to-transition height, n from the
    vertical balance of a slice, S = 2 for a cone and 1 for a wedge (:attr:`n`). A steep hopper
    (eq. 6.1, :func:`is_steep`) has in discharge the flowing (passive) ratio, both factors from
    one Mohr circle,

        F_e = (1 + sin(phi) cos(eps)) / (1 - sin(phi) cos(2 beta + eps)),
        eps = phi_w + arcsin(sin(phi_w) / sin(phi)),

    or in the filling state the empirical F_f = 1 - b / (1 + tan(beta) / mu_heff), b = 0.2.
    A shallow hopper mobilises only mu_heff = (1 - K) / (2 tan(beta)) (6.26), which is mu_h
    at the steep bound, and F_f with it in both states (its discharge loads are its filling
    loads, Sec. 6.3.3), so n = S (1 - b) mu_heff cot(beta) (6.28). With a bin above, p_vft is
    the bin's vertical stress at the transition (bottom load magnifier C_b = 1): in a steep
    hopper's discharge p_n jumps there to F_e p_vft, the switch peak.

    Attributes:
        unit_weight: gamma = rho g, kPa/m.
        phi: effective angle of internal friction, deg; K = 1.1 (1 - sin phi).
        phi_wall: hopper wall friction angle, deg (must not exceed phi).
        half_angle: hopper half-angle beta from the vertical, deg.
        apex_height: h_h, height of the transition above the virtual apex, m.
        conical: True for a cone (S = 2), False for a plane wedge (S = 1).
        top_pressure: p_vft, mean vertical pressure at the transition, kPa.
        state: ``"discharge"`` or ``"filling"``.
    """

    unit_weight: float
    phi: float
    phi_wall: float
    half_angle: float
    apex_height: float
    conical: bool = True
    top_pressure: float = 0.0
    state: str = "discharge"

    def __post_init__(self):
        if self.state not in ("discharge", "filling"):
            raise ValueError(f"state = {self.state!r} is out of range: 'discharge' or 'filling'")
        if not 0 < self.phi_wall <= self.phi:
            raise ValueError(
                f"phi_wall = {self.phi_wall!r} is out of range: the slice solution needs "
                f"0 < phi_wall <= phi = {self.phi!r} deg"
            )

    @property
    def steep(self) -> bool:
        """EN 1991-4 eq. (6.1)."""
        return is_steep(self.phi, self.phi_wall, self.half_angle)

    @property
    def mu_eff(self) -> float:
        """Wall friction used: mu_h = tan(phi_wall) if steep, else the mobilised (6.26)."""
        if self.steep:
            return math.tan(_deg(self.phi_wall))
        return (1.0 - lateral_pressure_ratio(self.phi)) / (2.0 * math.tan(_deg(self.half_angle)))

    @property
    def F(self) -> float:
        """Ratio of normal wall pressure to mean vertical stress: F_e, or F_f (filling, shallow)."""
        phi, b = _deg(self.phi), _deg(self.half_angle)
        if self.state == "filling" or not self.steep:
            return 1.0 - 0.2 / (1.0 + math.tan(b) / self.mu_eff)
        eps = _deg(wall_yield_angle(self.phi, self.phi_wall))
        # Both factors from the same Mohr circle of the flowing (passive) state: the wall normal
        # stress p (1 + sin phi cos eps) over the mean vertical stress p (1 - sin phi cos(2 beta
        # + eps)). An earlier version had 2 sin phi in the numerator, which breaks that symmetry.
        return (1 + math.sin(phi) * math.cos(eps)) / (1 - math.sin(phi) * math.cos(2 * b + eps))

    @property
    def n(self) -> float:
        """Exponent of the slice balance, n = S [F (1 + mu_eff cot beta) - 1].

        For a cone this is EN 1991-4's S (F mu cot beta + F) - 2; with F = F_f it is
        S (1 - b) mu_eff cot beta, eq. (6.28), for a wedge too (S = 1: the area grows as x,
        not x^2, so the last term is -1 there).
        """
        s = 2.0 if self.conical else 1.0
        return s * (self.F * (1.0 + self.mu_eff / math.tan(_deg(self.half_angle))) - 1.0)

    def vertical(self, x) -> np.ndarray:
        """Mean vertical stress p_v at height x above the apex, kPa."""
        xi = np.asarray(x, dtype=float) / self.apex_height
        n = self.n
        if abs(n - 1.0) < 1e-9:  # the limit of (xi - xi^n) / (n - 1)
            with np.errstate(divide="ignore", invalid="ignore"):
                shape = np.where(xi > 0, -xi * np.log(np.where(xi > 0, xi, 1.0)), 0.0)
        else:
            shape = (xi - xi**n) / (n - 1)
        return self.unit_weight * self.apex_height * shape + self.top_pressure * xi**n

    def normal(self, x) -> np.ndarray:
        """Wall normal pressure p_n = F p_v at height x above the apex, kPa."""
        return self.F * self.vertical(x)


def _hopper_curves(scene, beta, outlet_half, height, top_pressure, conical):
    """Filling and discharge slice curves along the hopper wall: (curves, slices by state)."""
    phi = scene.bulk.friction_angle_deg
    phi_wall = scene.wall.friction_angle_deg if scene.wall is not None else phi
    below = outlet_half / math.tan(math.radians(beta))
    y = np.linspace(0.0, height, 60)
    slices = {
        state: HopperSlice(
            scene.rho_g, phi, phi_wall, beta, height + below, conical, top_pressure, state
        )
        for state in ("filling", "discharge")
    }
    if not slices["filling"].steep:
        # a shallow hopper's discharge loads are its filling loads: one curve
        h = slices["filling"]
        return [(SHALLOW_HOPPER, y, h.normal(y + below))], slices
    out = []
    for state, h in slices.items():
        # A wall as rough as the material (phi_w = phi) has no passive radial stress field:
        # no discharge curve then.
        if not (state == "discharge" and phi_wall >= phi):
            out.append((f"EN 1991-4 hopper, {state}", y, h.normal(y + below)))
    return out, slices


def _circular(scene) -> bool:
    """Whether the scene's silo is circular: axisymmetric, or the 3D circular silo."""
    from .meshes.circular import CircularGeometry

    return scene.kinematics == "axisymmetric" or isinstance(scene.geometry, CircularGeometry)


def _hydraulic_radius(scene, half: float) -> float:
    """The bin's hydraulic radius A/U, m.

    The half-width of a plane bin, R/2 of a circular one, ab / (2 (a + b)) of a rectangular
    one (width a, depth b).
    """
    from .meshes.rectangular import RectangularGeometry

    g = scene.geometry
    if isinstance(g, RectangularGeometry):
        return g.bin_width * g.depth / (2 * (g.bin_width + g.depth))
    return half / 2 if _circular(scene) else half


def _bin_curves(scene, half: float, bottom: float, height: float) -> tuple[list, float, str]:
    """Janssen's filling and discharge curves over a bin: (curves, p_v at its bottom, note)."""
    phi = scene.bulk.friction_angle_deg
    phi_wall = scene.wall.friction_angle_deg if scene.wall is not None else phi
    j = JanssenBin(scene.rho_g, phi, phi_wall, _hydraulic_radius(scene, half))
    y = np.linspace(bottom, bottom + height, 60)
    z = bottom + height - y
    curves = [
        ("EN 1991-4 Janssen, filling", y, j.horizontal_filling(z)),
        ("EN 1991-4 Janssen, discharge (x 1.15)", y, j.horizontal_discharge(z)),
    ]
    note = (
        f"Bin: Janssen p_h = gamma R / mu_w (1 - exp(-z/z0)), K = 1.1(1 - sin phi) = "
        f"{j.K:.3f}, R = A/U = {j.radius:.3g} m, discharge C_h = 1.15. "
    )
    return curves, float(j.vertical_filling(height)), note


def reference_curves(scene) -> tuple[list, str]:
    """EN 1991-4 wall pressure curves for a scene's wall plot: (curves, note).

    Built-in scenes get the Janssen bin curves (filling and discharge) over a bin (the whole
    fill of a flat-bottomed silo, which gets nothing more), and the
    slice solution along the hopper wall, conical (axisymmetric) or wedge (plane), starting
    from the bin's vertical stress at the transition or from a free surface: filling and
    discharge (with the switch peak) in a steep hopper, one curve in a shallow one (its
    discharge loads are its filling loads). A user mesh gets none. Curves are (label,
    heights m, kPa).
    """
    from .meshes import FlatSiloGeometry, HopperGeometry, SiloGeometry

    g = scene.geometry
    if isinstance(g, FlatSiloGeometry):  # a bin over its whole height, a flat floor
        curves, _, note = _bin_curves(scene, g.width / 2, 0.0, g.fill_height)
        return curves, note + "Flat bottom: no hopper curves."
    phi = scene.bulk.friction_angle_deg
    phi_wall = scene.wall.friction_angle_deg if scene.wall is not None else phi
    # EN 1991-4 gives conical and square pyramidal hoppers the same form (the box's pyramid
    # is square when its depth is its width), wedges the plane one
    conical = _circular(scene) or getattr(g, "hopper_shape", "wedge") == "pyramid"
    if isinstance(g, SiloGeometry):
        half, outlet_half, hopper_h, bin_h = (
            g.bin_width / 2,
            g.outlet_width / 2,
            g.hopper_height,
            g.bin_height,
        )
    elif isinstance(g, HopperGeometry):
        half, outlet_half, hopper_h, bin_h = (
            g.top_radius,
            g.outlet_radius,
            g.cone_height,
            g.bin_height,
        )
    else:
        return [], ""
    beta = math.degrees(math.atan((half - outlet_half) / hopper_h))
    curves, p_vft, note = _bin_curves(scene, half, hopper_h, bin_h) if bin_h > 0 else ([], 0.0, "")
    hopper, slices = _hopper_curves(scene, beta, outlet_half, hopper_h, p_vft, conical)
    curves += hopper
    f, e = slices["filling"], slices["discharge"]
    shape = f"Hopper ({'cone' if conical else 'wedge'}, beta = {beta:.1f} deg)"
    tan_b = math.tan(math.radians(beta))
    if not f.steep:
        note += (
            f"{shape}: shallow by EN 1991-4 eq. (6.1), tan beta = {tan_b:.3f} >= (1 - K) / "
            f"(2 mu_h) = {steep_limit(phi, phi_wall):.3f}; slice solution p_n = F p_v with the "
            f"mobilised wall friction mu_heff = (1 - K) / (2 tan beta) = {f.mu_eff:.3f} (6.26), "
            f"F_f = {f.F:.3f}, n = S (1 - b) mu_heff cot beta = {f.n:.2f} (6.28), the discharge "
            f"loads equal to the filling ones (Sec. 6.3.3), p_vft = {p_vft:.3g} kPa at the "
            f"transition (C_b = 1); phi = {phi} deg, phi_w = {phi_wall} deg, gamma = "
            f"{scene.rho_g:.3f} kPa/m."
        )
        return curves, note
    note += (
        f"{shape}: steep by EN 1991-4 eq. (6.1), tan beta = {tan_b:.3f} < "
        f"{steep_limit(phi, phi_wall):.3f}; slice solution p_n = F p_v, filling F_f = "
        f"{f.F:.3f}, discharge F_e = {e.F:.3f} (n = {e.n:.2f}), p_vft = {p_vft:.3g} kPa at the "
        f"transition (C_b = 1); phi = {phi} deg, phi_w = {phi_wall} deg, gamma = "
        f"{scene.rho_g:.3f} kPa/m. Assumes mass flow."
        + (
            " phi_w = phi: the rough-wall limit; the slice solution has no discharge curve."
            if phi_wall >= phi
            else ""
        )
    )
    return curves, note
