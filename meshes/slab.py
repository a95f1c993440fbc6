"""A slab: the plane silo extruded in depth between two frictionless walls (3D hexahedra).

The check of the 3D scene against the plane one ([3d], #25 item 2): with no shear on the front
and back (u_y = 0 there) the plane solution, constant in depth, solves the 3D discrete problem
too. The profile of :mod:`.profile` is turned upright (its y becomes the vertical z), extruded
along y by ``depth`` in ``n_depth`` element layers (structured hexahedra), and its boundary
faces are named by where they lie: ``side`` (y = 0 and y = depth), ``axis`` (x = 0, the
symmetry plane), ``outlet`` (z = 0), ``top`` (z = height) and ``wall`` (the rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mpi4py import MPI

import gmsh
import numpy as np

from . import checks
from .groups import (
    GmshSession,
    TaggedMesh,
    facets_by_position,
    from_gmsh_model,
    set_order,
    upright_rules,
)
from .profile import profile_geometry
from .silo import SiloGeometry

#: Facet groups of the slab, tagged in this order from 1.
SLAB_FACETS = ("side", "axis", "outlet", "top", "wall")


@dataclass(frozen=True)
class SlabGeometry(SiloGeometry):
    """The plane silo (half domain) extruded in depth; lengths in m.

    Attributes:
        depth: the slab's depth along y, m.
        n_depth: element layers across the depth (not multiplied by ``refinement``: the
            solution is constant in depth).
    """

    #: Dimension of the mesh it builds (the 2D geometries: 2).
    GDIM = 3
    #: Its discharge is per unit depth, as the plane silo's.
    DISCHARGE_UNIT = "m^2/s"

    depth: float = 0.1
    n_depth: int = 1

    def __post_init__(self):
        super().__post_init__()
        checks.positive("depth", self.depth)
        checks.count("n_depth", self.n_depth)

    @property
    def num_cells(self) -> int:
        """Number of cells the mesh will have."""
        return self.profile().num_cells * self.n_depth

    @property
    def flux_factor(self) -> float:
        """Both halves' flux per unit depth over the half slab's (m^-1): as the plane silo's."""
        return 2.0 / self.depth


def build_slab(geometry: SlabGeometry, comm: MPI.Comm) -> TaggedMesh:
    """Mesh the slab with gmsh on rank 0, distribute it and name its faces by position."""
    p = geometry.profile()
    with GmshSession(comm) as active:
        if active:
            blocks, _ = profile_geometry(p)
            geo, model = gmsh.model.geo, gmsh.model
            surfaces = [(2, s) for tags in blocks.values() for s in tags]
            geo.rotate(surfaces, 0, 0, 0, 1, 0, 0, math.pi / 2)  # (x, y, 0) -> (x, 0, y)
            volumes = {}
            for name, tags in blocks.items():
                out = geo.extrude(
                    [(2, s) for s in tags], 0, geometry.depth, 0, [geometry.n_depth], recombine=True
                )
                volumes[name] = [tag for dim, tag in out if dim == 3]
            geo.synchronize()
            for name, tags in volumes.items():
                model.setPhysicalName(3, model.addPhysicalGroup(3, tags), name)
            model.mesh.generate(3)
            set_order(p.order)
        tagged = from_gmsh_model(comm, gdim=3)
    return _name_faces(tagged, geometry)


def _name_faces(tagged: TaggedMesh, geometry: SlabGeometry) -> TaggedMesh:
    """Tag the boundary faces of the slab by position (:data:`SLAB_FACETS`)."""
    mesh = tagged.mesh
    tol = 1e-9 * max(geometry.height, geometry.depth, 1.0)
    depth, height = geometry.depth, geometry.height
    facet_tags, facet_groups = facets_by_position(
        mesh,
        SLAB_FACETS,
        (
            ("side", lambda m: (np.abs(m[:, 1]) < tol) | (np.abs(m[:, 1] - depth) < tol)),
            *upright_rules(height, tol),
        ),
    )
    groups = {n: g for n, g in tagged.groups.items() if g[0] == mesh.topology.dim}
    return TaggedMesh(mesh, tagged.cell_tags, facet_tags, {**groups, **facet_groups})
