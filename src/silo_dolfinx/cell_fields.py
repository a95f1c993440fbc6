"""The cells of a solved problem for pictures and VTK files: corners and per-cell fields.

Collective; the corners in VTK's order (quadrilaterals in 2D, right-handed hexahedra in 3D).
Units: m, m/s, kPa, kPa s.
"""

from __future__ import annotations

import numpy as np
from dolfinx import fem

from .forms import terms
from .meshes.groups import cell_nodes
from .protocols import SolvedProblem


def _owned_quadrilaterals(mesh) -> np.ndarray:
    """Corner coordinates (n_owned, 4, 2) of the owned cells, counter-clockwise, m (2D)."""
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    nodes = cell_nodes(mesh)[:n, :4][:, [0, 1, 3, 2]]  # tensor-product -> cyclic order
    return mesh.geometry.x[nodes][..., :2]


#: dolfinx's tensor-product hexahedron -> VTK's (each face's corners in cyclic order).
HEX_TO_VTK = [0, 1, 3, 2, 4, 5, 7, 6]


def _owned_corners(mesh) -> np.ndarray:
    """Corners of the owned cells in VTK order, m: (n, 4, 2) quadrilaterals, (n, 8, 3) hexes."""
    if mesh.geometry.dim == 2:
        return _owned_quadrilaterals(mesh)
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    x = mesh.geometry.x[cell_nodes(mesh)[:n, :8][:, HEX_TO_VTK]]
    # VTK wants the bottom face counter-clockwise seen from the top; dolfinx takes either
    # orientation (the circular silo's O-grid blocks have both): flip the left-handed cells
    edges = x[:, [1, 3, 4]] - x[:, [0]]
    left = np.einsum("ci,ci->c", np.cross(edges[:, 0], edges[:, 1]), edges[:, 2]) < 0
    x[left] = x[left][:, [4, 5, 6, 7, 0, 1, 2, 3]]
    return x


def cell_polygons(problem: SolvedProblem) -> tuple[np.ndarray, np.ndarray]:
    """Quadrilateral outlines and element viscosity of all cells, gathered on every rank.

    Returns:
        (polygons of shape (ncells, 4, 2) in counter-clockwise order, mu in kPa s).
    """
    mesh = problem.tagged.mesh
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    local = _owned_quadrilaterals(mesh)
    mu = problem.mu.x.array[problem.mu.function_space.dofmap.list[:n, 0]]
    comm = problem.comm
    return np.concatenate(comm.allgather(local)), np.concatenate(comm.allgather(mu))


def cell_fields(problem: SolvedProblem, ellipticity) -> dict[str, np.ndarray] | None:
    """Per-cell fields gathered on rank 0 (None on the other ranks), for a VTU file.

    Returns:
        ``polygons`` the cell corners in VTK order in m, (ncells, 4, 2) quadrilaterals or
        (ncells, 8, 3) hexahedra, ``u`` (ncells, gdim) the velocity at the cell centre in m/s,
        ``p`` kPa, ``mu`` kPa s and ``ellipticity`` (the cell indicator, < 0 elliptic).
    """
    mesh = problem.tagged.mesh
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    cells = np.arange(n, dtype=np.int32)
    centre = fem.Expression(problem.u, terms.cell_centre(mesh.basix_cell()), comm=problem.comm)
    dof = problem.mu.function_space.dofmap.list[:n, 0]
    local = {
        "polygons": _owned_corners(mesh),
        "u": centre.eval(mesh, cells).reshape(n, mesh.geometry.dim),
        "p": problem.p.x.array[dof],
        "mu": problem.mu.x.array[dof],
        "ellipticity": ellipticity.x.array[dof],
    }
    gathered = {k: problem.comm.gather(v, root=0) for k, v in local.items()}
    if problem.comm.rank != 0:
        return None
    return {k: np.concatenate(v) for k, v in gathered.items()}
