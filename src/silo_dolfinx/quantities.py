"""Engineering quantities of a solved problem: wall normal stress, axis velocity, discharge.

All functions are collective and return the same gathered, height-sorted arrays on every rank.
Units: heights in m, stresses in kPa, velocities in m/s, discharge in m^2/s (plane, per unit
depth, full width) or m^3/s (axisymmetric).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

from mpi4py import MPI

import dolfinx.la
import dolfinx.mesh
import numpy as np
import ufl
from dolfinx import fem

from .forms import terms
from .protocols import SolvedProblem

#: Columns of the wall rows: those of :func:`wall_stress`, then the two ratios of
#: :func:`silo_dolfinx.wall_ratios.wall_ratios` (tau / sigma_n and K) that a run appends.
#: A wall facet whose outward normal has a vertical component below this is vertical (a bin).
VERTICAL = 1e-3
WALL = SimpleNamespace(
    height=0, x=1, sigma_n=2, p=3, tau=4, n_y=5, dii=6, slip=7, y=8, friction=9, K=10
)


def _gather_sorted(comm, columns: list[np.ndarray]) -> np.ndarray:
    local = np.column_stack(columns) if columns[0].size else np.empty((0, len(columns)))
    rows = np.vstack(comm.allgather(local))
    return rows[np.argsort(rows[:, 0], kind="stable")]


def wall_stress(problem: SolvedProblem) -> np.ndarray:
    """Wall normal stress sigma_n = p - n.S.n on every wall facet, compression positive.

    p (eq. 46) and S = 2 mu D(u) are the averages over the 4 reduced Gauss points of the cell
    on the wall (a wall-layer cell), the points where the penalty solution is accurate; n is the
    facet's outward normal. Pointwise values on the wall itself carry the checkerboard mode of
    div u that the reduced rule does not see, times mu. With the Coulomb wall the wall cell is
    bulk material, across which the shear varies: there p, sigma_n and tau are the means over
    the wall facet itself (:func:`facet_tractions`), the traction the weak condition sets.

    Returns:
        Array of rows (height, x, sigma_n, p, tau, n_y, D_II, slip, y) at the facet
        midpoints, sorted by height (columns :data:`WALL`): x is the distance from the axis in
        2D, and (x, y) the horizontal position in 3D (y = 0 in 2D); tau = t.S.n is the
        wall shear traction on the material along the upward wall tangent t (kPa; positive
        where the wall holds back a downward flow), n_y the vertical component of the outward
        normal (0 on a vertical wall), D_II (1/s^2) the wall cell's, averaged as S, and slip
        = t.u at the facet midpoint (m/s; 0 on a no-slip wall, < 0 sliding down).
    """
    mesh = problem.tagged.mesh
    tdim, gdim = mesh.topology.dim, mesh.geometry.dim
    facets = problem.tagged.facets("wall")
    facets = facets[facets < mesh.topology.index_map(tdim - 1).size_local]
    mesh.topology.create_connectivity(tdim - 1, tdim)
    f2c = mesh.topology.connectivity(tdim - 1, tdim)
    cells = np.array([f2c.links(f)[0] for f in facets], dtype=np.int32)
    mid, normal, tangent = facet_frames(mesh, facets, cells)

    points = terms.reduced_points(mesh.basix_cell())
    rate = fem.Expression(problem.kin.second_invariant(problem.u), points, comm=problem.comm)
    dii = rate.eval(mesh, cells).reshape(cells.size, -1).mean(axis=1) if cells.size else mid[:, 0]
    at = np.zeros((cells.size, 3))
    at[:, :gdim] = mid
    u = problem.u.eval(at, cells) if cells.size else np.zeros((0, gdim))
    slip = np.einsum("fi,fi->f", tangent, u)
    if problem.scene.wall_friction == "coulomb":
        p, sigma_n, tau = facet_tractions(problem, cells)
    else:
        p, sigma_n, tau = _cell_tractions(problem, cells, normal, tangent, points)
    return _gather_sorted(
        problem.comm,
        [mid[:, -1], mid[:, 0], sigma_n, p, tau, normal[:, -1], dii, slip, mid[:, 1] * (gdim == 3)],
    )


def _cell_tractions(problem: SolvedProblem, cells, normal, tangent, points):
    """The wall cells' p, sigma_n and tau from p and S averaged over their reduced points."""
    mesh = problem.tagged.mesh
    gdim = mesh.geometry.dim
    d = problem.kin.strain_rate(problem.u)
    stress = (
        2
        * problem.viscosity_ufl
        * ufl.as_matrix([[d[i, j] for j in range(gdim)] for i in range(gdim)])
    )
    expr = fem.Expression(stress, points, comm=problem.comm)
    s = (
        expr.eval(mesh, cells).reshape(cells.size, -1, gdim, gdim).mean(axis=1)
        if cells.size
        else np.empty((0, gdim, gdim))
    )
    p = problem.p.x.array[problem.p.function_space.dofmap.list[cells, 0]]
    sigma_n = p - np.einsum("fi,fij,fj->f", normal, s, normal)
    return p, sigma_n, np.einsum("fi,fij,fj->f", tangent, s, normal)


def facet_tractions(problem: SolvedProblem, cells: np.ndarray):
    """Means over each cell's wall facet of p, sigma_n = p - n.S.n and tau = t.S.n, kPa.

    ``cells`` are the (local) cells of the wall facets, one facet each; t is the upward wall
    tangent. Assembled as DG0-tested facet integrals (collective).
    """
    mesh = problem.tagged.mesh
    gdim = mesh.geometry.dim
    Q = problem.mu.function_space
    psi = ufl.TestFunction(Q)
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=problem.tagged.facet_tags)
    ds = ds(problem.tagged.groups["wall"][1])
    n = ufl.FacetNormal(mesh)
    t = ufl.sign(n[0]) * ufl.as_vector([-n[1], n[0]]) if gdim == 2 else None
    d = problem.kin.strain_rate(problem.u)
    stress = (
        2
        * problem.viscosity_ufl
        * ufl.as_matrix([[d[i, j] for j in range(gdim)] for i in range(gdim)])
    )
    p = ufl.split(problem.w)[1]
    sn = ufl.dot(stress, n)
    out = []
    for integrand in (1.0, p, p - ufl.dot(n, sn), ufl.dot(t, sn)):
        f = fem.Function(Q)
        fem.assemble_vector(f.x.array, fem.form(psi * integrand * ds))
        f.x.scatter_reverse(dolfinx.la.InsertMode.add)
        f.x.scatter_forward()
        out.append(f.x.array[Q.dofmap.list[cells, 0]])
    length = np.where(out[0] > 0, out[0], 1.0)
    return tuple(v / length for v in out[1:])


def facet_frames(mesh, facets: np.ndarray, cells: np.ndarray):
    """Midpoint, outward unit normal and upward unit tangent of straight boundary facets.

    ``cells`` holds the cell of each facet (for the outward direction). The tangent is the
    vertical (last axis) projected onto the facet; on a horizontal facet, the first axis
    (away from the symmetry axis) projected instead. Works for edges (2D) and faces (3D).

    Returns:
        (mid, normal, tangent), each of shape (len(facets), gdim), m and unit vectors.
    """
    tdim, gdim = mesh.topology.dim, mesh.geometry.dim
    if not facets.size:
        return (np.empty((0, gdim)),) * 3
    x = mesh.geometry.x[dolfinx.mesh.entities_to_geometry(mesh, tdim - 1, facets)][..., :gdim]
    mid = dolfinx.mesh.compute_midpoints(mesh, tdim - 1, facets)[:, :gdim]
    edge = x[:, 1] - x[:, 0]
    if gdim == 2:
        normal = np.column_stack([edge[:, 1], -edge[:, 0]])
    else:  # the first node's two edges of a (tensor-product ordered) face
        normal = np.cross(edge, x[:, 2] - x[:, 0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    inward = dolfinx.mesh.compute_midpoints(mesh, tdim, cells)[:, :gdim] - mid
    normal *= np.where(np.sum(normal * inward, axis=1) > 0, -1.0, 1.0)[:, None]
    up, out = np.eye(gdim)[-1], np.eye(gdim)[0]
    tangent = up - (normal @ up)[:, None] * normal
    flat = np.linalg.norm(tangent, axis=1) < 1e-9
    tangent[flat] = out - (normal[flat] @ out)[:, None] * normal[flat]
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    return mid, normal, tangent


def axis_velocity(problem: SolvedProblem) -> np.ndarray:
    """Vertical velocity at the velocity nodes on the symmetry axis.

    In 3D the ``axis`` group is the symmetry plane x = 0: its nodes on the line x = y = 0
    (the axis of the circular silo; the slab's front edge of that plane).

    Returns:
        Array of rows (height y, u_y), sorted by height; u_y < 0 is downward flow.
    """
    V = problem.V
    tdim, gdim = V.mesh.topology.dim, V.mesh.geometry.dim
    vertical = V.sub(gdim - 1)
    plane = "axis" if problem.tagged.has("axis") else "side"  # the eccentric half: y = 0
    dofs = fem.locate_dofs_topological(vertical, tdim - 1, problem.tagged.facets(plane))
    bs = V.dofmap.index_map_bs
    dofs = dofs[dofs // bs < V.dofmap.index_map.size_local]
    x = V.tabulate_dof_coordinates()[dofs // bs]
    if gdim == 3:  # the line through the section centres (x = y = 0 when centric)
        centre = getattr(problem.scene.geometry, "outlet_centre", None)
        offset = centre(x[:, 2]) if centre is not None else 0.0
        tol = 1e-9 * max(np.abs(x).max(initial=0.0), 1.0)
        on_line = (np.abs(x[:, 0] - offset) < tol) & (np.abs(x[:, 1]) < tol)
        dofs, x = dofs[on_line], x[on_line]
    return _gather_sorted(problem.comm, [x[:, gdim - 1], problem.u.x.array[dofs]])


#: A wall-layer cell slower than this fraction of the axis speed at its height is stagnant.
STAGNANT_FRACTION = 0.1


def wall_speed_ratio(
    problem: SolvedProblem, axis: np.ndarray, below: float, rigid: float | None
) -> dict:
    """Speed next to the wall against the axis speed at the same height (collective).

    The cells next to the wall are the bulk cells that share a facet with the wall layer: the
    wall layer itself carries the shear against the no-slip wall, so its own centre speed is
    about half of the sliding speed even in mass flow.

    Args:
        problem: the solved problem.
        axis: rows (height, u_y) of :func:`axis_velocity`.
        below: only cells whose centre lies below this height (m) count: the hopper.
        rigid: viscosity from which a cell is rigid (at the cap), kPa s; None: no cap.

    Returns:
        ``min_ratio`` (smallest |u| / |u_y,axis| over the counted cells), ``at_height_m``
        (where), ``rigid_cells`` (counted cells at the cap) and ``pattern``: ``"mass flow"`` if
        every counted cell moves at least :data:`STAGNANT_FRACTION` of the axis speed and no
        wall-layer cell below ``below`` is rigid, else ``"funnel flow"`` (a stagnant zone at
        the wall).
    """
    mesh, comm = problem.tagged.mesh, problem.comm
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim, tdim - 1)
    c2f = mesh.topology.connectivity(tdim, tdim - 1)
    facets_of = c2f.array.reshape(-1, len(c2f.links(0)))  # one cell type: fixed facet count
    layer = problem.tagged.cells("wall_layer")  # owned and ghost: a neighbour may be a ghost
    bulk = problem.tagged.cells("bulk")
    bulk = bulk[bulk < n]
    cells = bulk[np.isin(facets_of[bulk], facets_of[layer]).any(axis=1)].astype(np.int32)
    centre = terms.cell_centre(mesh.basix_cell())
    speed = fem.Expression(ufl.sqrt(ufl.inner(problem.u, problem.u)), centre, comm=comm)
    up = mesh.geometry.dim - 1  # the vertical axis
    height = dolfinx.mesh.compute_midpoints(mesh, tdim, cells)[:, up] if cells.size else np.empty(0)
    keep = height < below
    cells, height = cells[keep], height[keep]
    wall = speed.eval(mesh, cells).reshape(-1) if cells.size else np.empty(0)
    along = np.abs(np.interp(height, axis[:, 0], axis[:, 1]))
    ratio = np.where(along > 0, wall / np.maximum(along, 1e-300), np.inf)
    wall_cells = layer[layer < n]
    if wall_cells.size:
        low_enough = dolfinx.mesh.compute_midpoints(mesh, tdim, wall_cells)[:, up] < below
        wall_cells = wall_cells[low_enough]
    mu = problem.mu.x.array[problem.mu.function_space.dofmap.list[wall_cells, 0]]
    rigid_local = int(np.count_nonzero(mu >= rigid)) if rigid is not None else 0
    i = int(np.argmin(ratio)) if ratio.size else -1
    best = (float(ratio[i]), float(height[i])) if i >= 0 else (math.inf, math.nan)
    low, at = min(comm.allgather(best))
    rigid_cells = comm.allreduce(rigid_local)
    mass = low >= STAGNANT_FRACTION and rigid_cells == 0
    return {
        "min_ratio": low,
        "at_height_m": at,
        "rigid_cells": rigid_cells,
        "pattern": "mass flow" if mass else "funnel flow",
    }


def boundary_flux(problem: SolvedProblem, group: str) -> float:
    """Outward volume flux through a facet group of the full body.

    Plane: 2 * int u.n ds (both halves, per unit depth), m^2/s. Axisymmetric: 2 pi int u.n r ds,
    m^3/s. 3D: the geometry's ``flux_factor`` times int u.n ds (the circular silo's quarter
    times 4, m^3/s; the slab's half times 2 per unit depth, m^2/s, as the plane silo); a
    user's mesh: 2 per symmetry plane it has (``axis`` x = 0, ``side`` y = 0), m^3/s.
    """
    mesh = problem.tagged.mesh
    if group not in problem.tagged.groups:  # a flux through nothing is not 0
        raise ValueError(f"the mesh has no facet group {group!r}")
    # The group's facets under id 1 of their own tags: the outlet's and the top's flux are then
    # one compiled form (the form's signature holds the id, not the facets)
    facets = np.sort(problem.tagged.facets(group)).astype(np.int32)
    only = dolfinx.mesh.meshtags(
        mesh, mesh.topology.dim - 1, facets, np.ones(len(facets), dtype=np.int32)
    )
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=only)(1)
    n = ufl.FacetNormal(mesh)
    w = problem.kin.weight(mesh)
    if mesh.geometry.dim == 3:  # a user's mesh: each symmetry plane halves the body
        planes = problem.tagged.has("axis") + problem.tagged.has("side")
        factor = getattr(problem.scene.geometry, "flux_factor", 2.0**planes)
    else:
        factor = 2 * math.pi if problem.kin.axisymmetric else 2.0
    local = fem.assemble_scalar(fem.form(ufl.inner(problem.u, n) * w * ds))
    return factor * problem.comm.allreduce(local)


def outlet_size(problem: SolvedProblem) -> float:
    """Full outlet width (plane) or diameter (axisymmetric), m: twice its reach from the axis."""
    mesh = problem.tagged.mesh
    facets = problem.tagged.facets("outlet")
    nodes = dolfinx.mesh.entities_to_geometry(mesh, mesh.topology.dim - 1, facets).reshape(-1)
    x = mesh.geometry.x[nodes, 0]
    if not problem.tagged.has("axis"):  # the whole outlet's width in x (the eccentric half)
        high = problem.comm.allreduce(float(x.max(initial=-np.inf)), op=MPI.MAX)
        low = problem.comm.allreduce(float(x.min(initial=np.inf)), op=MPI.MIN)
        return high - low
    reach = np.abs(x).max(initial=0.0)
    return 2.0 * problem.comm.allreduce(float(reach), op=MPI.MAX)


def discharge_unit(scene) -> str:
    """Unit of a scene's discharge: m^3/s (axisymmetric, 3D silos) or m^2/s per unit depth.

    The plane discharge is that of the full width per unit depth, as is the slab's.
    """
    if scene.kinematics == "3d":
        return getattr(scene.geometry, "DISCHARGE_UNIT", "m^3/s")
    return "m^3/s" if scene.kinematics == "axisymmetric" else "m^2/s"
