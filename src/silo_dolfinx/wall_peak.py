"""The peak wall stress of a run's wall profile, and the qoi block of summary.json.

Pure numpy on the gathered rows of :func:`silo_dolfinx.quantities.wall_stress` (columns
:data:`~silo_dolfinx.quantities.WALL`, sorted by height): the same on every rank. Units: heights
in m, stresses in kPa, velocities in m/s.
"""

from __future__ import annotations

import numpy as np

from .quantities import VERTICAL, WALL


def quantities_of_interest(
    wall: np.ndarray,
    axis: np.ndarray,
    discharge: float,
    axisymmetric: bool,
    corners: bool = True,
    outlet_spike: dict | None = None,
    profile: bool = True,
) -> dict:
    """The qoi block of summary.json from the wall and axis profiles and the discharge.

    ``outlet_spike`` (:func:`outlet_corner`) replaces the peak by the peak beyond the outlet
    edge's corner spike, whose value has no mesh limit.

    ``profile`` (a 2D scene: the wall rows are a line, bottom to top) places the peak's height
    between the facet midpoints (:func:`peak_height`); in 3D it is the largest facet's.

    ``corners=False`` leaves the wall's corner facets out of the peak (its two ends and both
    sides of a bend, :func:`corner_facets`): with the Coulomb wall they hold the corner
    singularities of the slip condition (smooth silo at r = 4 / 8 / 16: 17.2 / 22.3 / 28.0 kPa
    at the outlet, 17.9 / 20.7 / 26.3 kPa below the junction, against 22.8 / 22.0 / 21.5 kPa for
    the peak of the other facets).

    Returns:
        ``max_wall_stress_kPa``, ``max_wall_stress_height_m``, ``discharge`` (outlet volume
        flux, unit :func:`discharge_unit`), ``axis_velocity_outlet_m_s`` (downward speed on
        the axis at the outlet, positive for outflow).
    """
    sigma_n = wall[:, WALL.sigma_n].copy()
    if not corners and wall.shape[0] > 4:
        sigma_n[corner_facets(wall)] = -np.inf
    i = int(np.argmax(sigma_n))
    peak, height = float(wall[i, WALL.sigma_n]), float(wall[i, WALL.height])
    if profile:  # a masked (corner) facet beside i leaves the facet's midpoint
        height = peak_height(wall, i)
    if outlet_spike is not None:
        peak, height = outlet_spike["beyond_kPa"], outlet_spike["beyond_height_m"]
    return {
        "max_wall_stress_kPa": peak,
        "max_wall_stress_height_m": height,
        "discharge": float(discharge),
        "axis_velocity_outlet_m_s": float(-axis[0, 1]),
    }


#: A largest wall stress at the wall's lower end more than this many times the next facet's is
#: the corner spike where the wall meets the outlet: the stress there is singular (default silo,
#: cell viscosity: 22.78 kPa at r = 16 and 27.11 kPa at r = 26 on the facet at the outlet edge,
#: 13.4 and 16.6 kPa one facet up, while the junction's peak converges: 22.77 and 22.74 kPa).
CORNER_SPIKE = 1.2


def peak_height(wall: np.ndarray, i: int) -> float:
    """Height of a 2D wall profile's peak between the facet midpoints, m.

    The vertex of the parabola, in the arc length along the wall, through the largest facet
    ``i`` and its two neighbours, its height interpolated there. The facet's midpoint jumps by
    up to half a facet between meshes (the hopper's peak height at r = 1-16: 1.75, 1.62, 1.56,
    1.59, 1.57 m), which no difference-based error bar can follow; the vertex moves with the
    solution. The peak's value stays the facet's own, a traction the solution carries: the
    parabola's maximum overshoots on coarse meshes (the default hopper on 6 x 8 cells: 2.094 kPa
    against the facet's 2.034 and the converged 1.937). Where one of the three is a corner facet
    (:func:`corner_facets`: an end of the wall, or beside a bend, across which sigma_n jumps
    with the normal), or they are not concave (a plateau), the facet's own midpoint: near the
    silo's junction on coarse meshes the stress rises to the bend and falls on its last facet,
    a kink the parabola does not follow.
    """
    s, h = wall[:, WALL.sigma_n], wall[:, WALL.height]
    if not set(range(i - 1, i + 2)).isdisjoint(corner_facets(wall).tolist()):
        return float(h[i])
    rows = wall[i - 1 : i + 2]
    steps = np.hypot(np.diff(rows[:, WALL.x]), np.diff(rows[:, WALL.height]))
    t = np.array([-steps[0], 0.0, steps[1]])
    # Newton's divided differences: s = s_i + b t + a t^2 through the three points
    left, right = (s[i] - s[i - 1]) / steps[0], (s[i + 1] - s[i]) / steps[1]
    a = (right - left) / (t[2] - t[0])
    if not a < 0:
        return float(h[i])
    vertex = float(np.clip(-(left - a * t[0]) / (2 * a), t[0], t[2]))
    return float(np.interp(vertex, t, rows[:, WALL.height]))


def outlet_corner(wall: np.ndarray) -> dict | None:
    """The peak wall stress where it is a corner spike at the wall's lower end (2D profile).

    The spike has no mesh limit, so the peak of the qoi is the largest stress beyond the
    corner's decay (the rows from the lower end over which sigma_n falls), which converges.

    Returns:
        None without a spike; else ``height_m`` and ``kPa`` of the spike, ``next_kPa`` one facet
        up, and ``beyond_kPa`` and ``beyond_height_m``: the peak past the decay (kPa, and m by
        :func:`peak_height`).
    """
    s = wall[:, WALL.sigma_n]
    if len(s) < 3 or int(np.argmax(s)) != 0 or not s[0] > CORNER_SPIKE * s[1] > 0:
        return None
    k = 1
    while k < len(s) - 1 and s[k + 1] <= s[k]:  # the corner's decay up the wall
        k += 1
    if k == len(s) - 1:  # a wall that falls all the way up (Janssen's): no peak beyond
        return None
    j = k + int(np.argmax(s[k:]))
    return {
        "height_m": float(wall[0, WALL.height]),
        "kPa": float(s[0]),
        "next_kPa": float(s[1]),
        "beyond_kPa": float(s[j]),
        "beyond_height_m": peak_height(wall, j),
    }


def corner_facets(wall: np.ndarray) -> np.ndarray:
    """Indices of the wall rows at its corners: the two ends and both sides of each bend."""
    bend = np.flatnonzero(np.diff(np.abs(wall[:, WALL.n_y]) < VERTICAL))
    return np.unique(np.concatenate([[0, wall.shape[0] - 1], bend, bend + 1]))
