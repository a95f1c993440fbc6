"""Named physical groups, and the gmsh -> dolfinx hand-over that checks them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mpi4py import MPI

import dolfinx
import gmsh
import numpy as np
from dolfinx.io import gmsh as gmshio

#: Cell groups: the granular bulk and the thin layer of wall elements (wall friction angle).
CELL_GROUPS = ("bulk", "wall_layer")
#: Facet groups: symmetry axis, no-slip wall, free top surface and outlet.
FACET_GROUPS = ("axis", "wall", "top", "outlet")
#: Optional facet groups: a no-slip floor (flat-bottomed silos), apart from the wall so that the
#: wall pressures are those of the side wall; frictionless planes normal to y in 3D (the front
#: and back of a slab: u_y = 0, no shear).
OPTIONAL_FACET_GROUPS = ("floor", "side")


def cell_nodes(mesh: dolfinx.mesh.Mesh) -> np.ndarray:
    """Geometry node indices of each cell (dolfinx 0.11 ``dofmaps[0]``; 0.10 ``dofmap``)."""
    g = mesh.geometry
    return g.dofmaps[0] if hasattr(g, "dofmaps") else g.dofmap


@dataclass
class TaggedMesh:
    """A dolfinx mesh with its cell and facet tags, looked up by group name.

    Attributes:
        mesh: the dolfinx mesh (coordinates in m; x or r horizontal, y or z vertical).
        cell_tags: cell tags of the groups in ``groups``.
        facet_tags: facet tags of the groups in ``groups``.
        groups: physical group name -> (dimension, tag).
    """

    mesh: dolfinx.mesh.Mesh
    cell_tags: dolfinx.mesh.MeshTags | None
    facet_tags: dolfinx.mesh.MeshTags | None
    groups: dict[str, tuple[int, int]]

    @property
    def num_cells(self) -> int:
        """Number of cells of the whole mesh, over all ranks."""
        return self.mesh.topology.index_map(self.mesh.topology.dim).size_global

    def has(self, name: str) -> bool:
        """True if the physical group ``name`` exists on this mesh."""
        return name in self.groups

    def cells(self, name: str) -> np.ndarray:
        """Local cell indices of the cell group ``name`` (empty if the group is absent)."""
        return self._entities(name, self.mesh.topology.dim, self.cell_tags)

    def facets(self, name: str) -> np.ndarray:
        """Local facet indices of the facet group ``name`` (empty if the group is absent)."""
        return self._entities(name, self.mesh.topology.dim - 1, self.facet_tags)

    def _entities(self, name, dim, tags) -> np.ndarray:
        if name not in self.groups or tags is None:
            return np.empty(0, dtype=np.int32)
        gdim, tag = self.groups[name]
        if gdim != dim:
            raise ValueError(f"physical group {name!r} has dimension {gdim}, expected {dim}")
        return tags.find(tag)

    def require(self, cells: tuple[str, ...] = (), facets: tuple[str, ...] = ()) -> None:
        """Raise ValueError naming every required group that is missing (same on all ranks)."""
        missing = [g for g in (*cells, *facets) if g not in self.groups]
        if missing:
            have = ", ".join(sorted(self.groups)) or "none"
            raise ValueError(
                f"mesh lacks the physical group(s) {', '.join(missing)} (it has: {have}); "
                f"required cell groups {list(cells)} and facet groups {list(facets)}"
            )


def facets_by_position(mesh, names: tuple[str, ...], rules) -> tuple:
    """Facet tags of the boundary named by where each face lies (3D meshes built here).

    Args:
        mesh: the mesh.
        names: the facet group names, tagged 1, 2, ... in this order; the last one takes every
            boundary facet that no rule claims.
        rules: (name, midpoints -> bool array) pairs; at a shared edge the first listed wins.

    Returns:
        (facet meshtags, {name: (tdim - 1, tag)}).
    """
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    facets = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    mid = dolfinx.mesh.compute_midpoints(mesh, tdim - 1, facets)
    tags = np.full(facets.size, len(names), dtype=np.int32)
    for name, on in reversed(rules):
        tags[on(mid)] = names.index(name) + 1
    groups = {name: (tdim - 1, i + 1) for i, name in enumerate(names)}
    return dolfinx.mesh.meshtags(mesh, tdim - 1, facets, tags), groups


def upright_rules(height: float, tol: float) -> tuple:
    """The :func:`facets_by_position` rules shared by the upright 3D silos.

    ``axis`` (the symmetry plane x = 0), ``outlet`` (z = 0) and ``top`` (z = height).
    """
    return (
        ("axis", lambda m: np.abs(m[:, 0]) < tol),
        ("outlet", lambda m: np.abs(m[:, 2]) < tol),
        ("top", lambda m: np.abs(m[:, 2] - height) < tol),
    )


def from_gmsh_model(comm: MPI.Comm, rank: int = 0, gdim: int = 2) -> TaggedMesh:
    """Hand the current gmsh model (built on ``rank``) to dolfinx as a ``gdim``-D mesh."""
    data = gmshio.model_to_mesh(gmsh.model, comm, rank, gdim=gdim)
    groups = {name: (int(g.dim), int(g.tag)) for name, g in data.physical_groups.items()}
    return TaggedMesh(data.mesh, data.cell_tags, data.facet_tags, groups)


#: gmsh element types of the supported cells: 4-node and 9-node quadrilaterals.
QUADRILATERALS = (3, 10)
#: ... and in 3D 8-node and 27-node hexahedra.
HEXAHEDRA = (5, 12)


def read_msh(path: str | Path, comm: MPI.Comm, gdim: int = 2) -> TaggedMesh:
    """Read a user's gmsh ``.msh`` file: quadrilaterals (``gdim`` 2) or hexahedra (3).

    Raises:
        FileNotFoundError: if ``path`` does not exist (raised on every rank).
        ValueError: if gmsh cannot read it, or it holds no cells of the supported kind of
            that dimension (raised on every rank).
    """
    kinds = QUADRILATERALS if gdim == 2 else HEXAHEDRA
    wanted = "4- and 9-node quadrilaterals" if gdim == 2 else "8- and 27-node hexahedra"
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"mesh file {str(path)!r} (--mesh) does not exist")
    # gmsh reads the file on rank 0 only: check there that it can, and tell every rank, so that
    # a corrupt file is an error on all ranks instead of a hang of the others.
    problem = None
    with GmshSession(comm) as active:
        if active:
            try:
                gmsh.open(str(path))
                types = [int(t) for t in gmsh.model.mesh.getElements(gdim)[0]]
                names = [gmsh.model.mesh.getElementProperties(t)[0] for t in types]
                if gdim == 2 and len(gmsh.model.mesh.getElements(3)[0]):
                    problem = "it holds 3D cells (a 3D mesh needs --kinematics 3d)"
                elif not types:
                    other = "a 3D mesh needs --kinematics 3d" if gdim == 2 else "3D needs hexahedra"
                    problem = f"it holds no {gdim}D cells ({other})"
                elif any(t not in kinds for t in types):
                    problem = (
                        f"it holds {', '.join(names)} cells; supported: {wanted} only "
                        "(recombine the mesh, e.g. Mesh.RecombineAll = 1, transfinite in 3D)"
                    )
            except Exception as exc:  # noqa: BLE001 - reported on every rank below
                problem = f"gmsh cannot read it ({exc})"
    problem = comm.bcast(problem, root=0)
    if problem is not None:
        raise ValueError(f"mesh file {str(path)!r} (--mesh): {problem}")
    data = gmshio.read_from_msh(str(path), comm, 0, gdim=gdim)
    groups = {name: (int(g.dim), int(g.tag)) for name, g in data.physical_groups.items()}
    return TaggedMesh(data.mesh, data.cell_tags, data.facet_tags, groups)


class GmshSession:
    """Context manager running gmsh on one rank only, quietly, and always finalising it."""

    def __init__(self, comm: MPI.Comm, rank: int = 0):
        self.active = comm.rank == rank

    def __enter__(self) -> bool:
        if self.active:
            gmsh.initialize(interruptible=False)
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add("silo_dolfinx")
        return self.active

    def __exit__(self, *exc):
        if self.active:
            gmsh.finalize()
        return False


def set_order(order: int) -> None:
    """Make the current gmsh mesh of geometric order 1 (4-node) or 2 (complete 9-node) quads."""
    if order == 2:
        gmsh.option.setNumber("Mesh.SecondOrderIncomplete", 0)
        gmsh.model.mesh.setOrder(2)
