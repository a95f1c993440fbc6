"""A slab: the plane silo extruded in depth between two frictionless walls (3D hexahedra).

The check of the 3D scene against the plane one ([3d], #25 item 2): with no shear on the front
and back (u_y = 0 there) the plane solution, constant in depth, solves the 3D discrete problem
too. The profile of :mod:`.profile` is turned upright (its y becomes the vertical z), extruded
along y by ``depth`` in ``n_depth`` element layers (structured hexahedra), and its boundary
faces are named by where they lie: ``side`` (y = 0 and y = depth), ``axis`` (x = 0, the
symmetry plane), ``outlet`` (z = 0), ``top`` (z = height) and ``wall`` (the rest).
"""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI

import numpy as np

from . import checks
from .extrude import extrude_profile, name_faces
from .groups import TaggedMesh, upright_rules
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
    tagged = extrude_profile(
        geometry.profile(), comm, [(geometry.depth, geometry.n_depth, None, None)]
    )
    tol = 1e-9 * max(geometry.height, geometry.depth, 1.0)
    depth = geometry.depth
    return name_faces(
        tagged,
        SLAB_FACETS,
        (
            ("side", lambda m: (np.abs(m[:, 1]) < tol) | (np.abs(m[:, 1] - depth) < tol)),
            *upright_rules(geometry.height, tol),
        ),
    )
