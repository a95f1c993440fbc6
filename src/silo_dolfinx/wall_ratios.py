"""The two numbers a silo designer reads off a wall: mobilised friction and lateral ratio.

EN 1991-4 computes wall loads from a Coulomb wall friction mu_w = tan(phi_w) and a lateral
pressure ratio K (Janssen). A run gives both as measured along its wall:

- the mobilised wall friction tau / sigma_n (wall shear over wall normal stress);
- the lateral pressure ratio K = sigma_n / sigma_v_mean, sigma_v_mean the mean vertical stress
  p - S_yy (compression positive) across the section at the facet's height (plane: over the
  half width; axisymmetric: weighted with r, i.e. over the disc).

Both are collective and return the same arrays on every rank. Units: m, kPa.
"""

from __future__ import annotations

from mpi4py import MPI

import dolfinx.geometry
import numpy as np
from dolfinx import fem

from .forms import terms
from .protocols import SolvedProblem
from .quantities import VERTICAL, WALL

#: Sample points across a section for its mean vertical stress (midpoint rule; the DG0 cell
#: values are piecewise constant, so the mean is exact to one cell width over this count).
SAMPLES = 128


def vertical_stress_cells(problem: SolvedProblem) -> np.ndarray:
    """Vertical stress sigma_v = p - S_yy on the owned cells, kPa, compression positive.

    p is the cell's DG0 pressure and S = 2 mu D(u) the mean over the reduced Gauss points, as in
    :func:`silo_dolfinx.quantities.wall_stress`.
    """
    mesh = problem.tagged.mesh
    tdim, gdim = mesh.topology.dim, mesh.geometry.dim
    n = mesh.topology.index_map(tdim).size_local
    d = problem.kin.strain_rate(problem.u)
    s_yy = 2 * problem.viscosity_ufl * d[gdim - 1, gdim - 1]
    expr = fem.Expression(s_yy, terms.reduced_points(mesh.basix_cell()), comm=problem.comm)
    cells = np.arange(n, dtype=np.int32)
    s = expr.eval(mesh, cells).reshape(n, -1).mean(axis=1) if n else np.empty(0)
    p = problem.p.x.array[problem.p.function_space.dofmap.list[:n, 0]]
    return p - s


def mean_vertical_stress(
    problem: SolvedProblem, heights: np.ndarray, reaches: np.ndarray, samples: int = SAMPLES
) -> np.ndarray:
    """Mean vertical stress across the section 0 <= x <= reach at each height, kPa (collective).

    Plane: the mean over x; axisymmetric: over the disc of radius ``reach`` (sample radii at
    equal-area rings). Every rank passes the same heights and reaches.
    """
    mesh = problem.tagged.mesh
    tdim, gdim = mesh.topology.dim, mesh.geometry.dim
    share = (np.arange(samples) + 0.5) / samples
    if problem.kin.axisymmetric:
        share = np.sqrt(share)  # equal areas: r_i^2 uniform in (0, R^2)
    points = np.zeros((heights.size * samples, 3))
    points[:, 0] = (reaches[:, None] * share[None, :]).ravel()
    points[:, gdim - 1] = np.repeat(heights, samples)
    sigma = vertical_stress_cells(problem)
    owned = np.arange(sigma.size, dtype=np.int32)
    tree = dolfinx.geometry.bb_tree(mesh, tdim, entities=owned)
    found = dolfinx.geometry.compute_colliding_cells(
        mesh, dolfinx.geometry.compute_collisions_points(tree, points), points
    )
    offsets = found.offsets
    hit = offsets[1:] > offsets[:-1]  # the first owned cell holding each point, if any
    total, count = np.zeros(points.shape[0]), hit.astype(float)
    total[hit] = sigma[found.array[offsets[:-1][hit]]]
    total = problem.comm.allreduce(total, op=MPI.SUM)
    count = problem.comm.allreduce(count, op=MPI.SUM)
    values = np.where(count > 0, total / np.maximum(count, 1.0), np.nan)
    return np.nanmean(values.reshape(heights.size, samples), axis=1)


def wall_ratios(problem: SolvedProblem, wall: np.ndarray) -> np.ndarray:
    """Columns (mobilised friction tau / sigma_n, K = sigma_n / sigma_v_mean) along the wall.

    Args:
        problem: the solved problem.
        wall: rows (height, x, sigma_n, p, tau, n_y, D_II, slip) of
            :func:`silo_dolfinx.quantities.wall_stress`.

    Returns:
        Array (nrows, 2); NaN where the ratio has no meaning: tau / sigma_n where sigma_n <= 0,
        K on a horizontal facet or where sigma_n or the section's mean vertical stress is not
        positive.
    """
    c = WALL
    heights, reaches, sigma_n, tau, n_y = (
        wall[:, i] for i in (c.height, c.x, c.sigma_n, c.tau, c.n_y)
    )
    mean_v = mean_vertical_stress(problem, heights, np.abs(reaches))
    with np.errstate(divide="ignore", invalid="ignore"):
        friction = np.where(sigma_n > 0, tau / sigma_n, np.nan)
        ratio = np.where(
            (np.abs(n_y) < 0.99) & (mean_v > 0) & (sigma_n > 0), sigma_n / mean_v, np.nan
        )
    return np.column_stack([friction, ratio])


def section_averages(wall: np.ndarray, axisymmetric: bool) -> dict:
    """Resultant ratios of the bin (vertical wall) and the hopper (inclined wall), if present.

    The bin's mobilised friction is the ratio of the resultants, int tau / int sigma_n over the
    bin wall's height, and its K the ratio int sigma_n / int sigma_v_mean: the constants a
    Janssen calculation would need to give the same wall forces (``wall``: the rows of a run,
    with the ratio columns of :func:`wall_ratios`). The hopper's are weighted with
    r in an axisymmetric scene (the ring's circumference). Keys ``bin`` and ``hopper``, each
    with ``wall_friction`` and ``K`` (None when the scene has no such wall).
    """
    c = WALL
    heights, x, sigma_n, tau, n_y, k = (
        wall[:, i] for i in (c.height, c.x, c.sigma_n, c.tau, c.n_y, c.K)
    )
    mean_v = sigma_n / k
    out = {}
    for name, part in (
        ("bin", np.abs(n_y) < VERTICAL),
        ("hopper", (np.abs(n_y) >= VERTICAL) & (np.abs(n_y) < 0.99)),
    ):
        part &= np.isfinite(k)
        if np.count_nonzero(part) < 2:
            out[name] = None
            continue
        w = np.abs(x[part]) if axisymmetric else np.ones(np.count_nonzero(part))
        y = heights[part]
        normal = np.trapezoid(w * sigma_n[part], y)
        out[name] = {
            "wall_friction": float(np.trapezoid(w * tau[part], y) / normal),
            "K": float(normal / np.trapezoid(w * mean_v[part], y)),
            "from_height_m": float(y.min()),
            "to_height_m": float(y.max()),
        }
    return out


def simple_shear_friction(material, p, shear_rate, kinematics: str = "plane") -> np.ndarray:
    """The ratio tau / sigma_n a law gives in simple shear along a wall, at p (kPa), rate (1/s).

    In simple shear u = (gdot n, 0) the only strain rate is D_tn = gdot / 2, so D_II = gdot^2 / 4,
    the deviatoric normal stresses vanish (sigma_n = p) and tau = S_tn = sqrt(S_II) = 2 mu
    sqrt(D_II). For eq. 19 (c = 0, above the well-posed law's pivot) this is

        tau / sigma_n = sqrt(sin^2(phi) p^(m - 1) + gdot / (gamma p^2)),

    the static part sin(phi) p^((m - 1) / 2), not tan(phi), and a rate part that grows without
    bound as p -> 0 (docs/design/wall_friction.md).
    """
    p = np.asarray(p, dtype=float)
    dii = np.asarray(shear_rate, dtype=float) ** 2 / 4
    mu = material.viscosity_numpy(dii, p, kinematics)
    return 2 * mu * np.sqrt(dii) / p


def janssen_closure(
    heights: np.ndarray,
    top: float,
    friction: np.ndarray,
    ratio: np.ndarray,
    hydraulic_radius: float,
    unit_weight: float,
    top_pressure: float = 0.0,
) -> np.ndarray:
    """Janssen's slice balance integrated down from the surface with given K(z) and mu(z).

    d sigma_v / dz = gamma - mu(z) K(z) sigma_v / R (z depth below the surface at height
    ``top``, R = A/U), trapezoidal and implicit in sigma_v, from sigma_v = ``top_pressure``
    with the coefficient of the first row above it. Returns the wall normal pressure
    K(z) sigma_v(z) at ``heights`` (descending order not needed), kPa.
    """
    order = np.argsort(-heights)
    z = top - heights[order]
    a = friction[order] * ratio[order] / hydraulic_radius
    sigma = np.empty_like(z)
    prev_z, prev_s, prev_a = 0.0, top_pressure, a[0]
    for i in range(z.size):
        h = z[i] - prev_z
        sigma[i] = (prev_s * (1 - h * prev_a / 2) + h * unit_weight) / (1 + h * a[i] / 2)
        prev_z, prev_s, prev_a = z[i], sigma[i], a[i]
    out = np.empty_like(sigma)
    out[order] = ratio[order] * sigma
    return out
