"""A rectangular silo in 3D: a box over a wedge hopper, a quarter in hexahedra.

The plane silo's profile (:class:`~silo_dolfinx.meshes.silo.SiloGeometry`: the bin, the
wedge hopper sloping in x, the outlet slot and the wall layer) turned upright (its y becomes
the vertical z) and extruded along y over half the box's ``depth``: the hopper is a wedge whose
end walls at y = +-depth / 2 are vertical, the outlet a slot of the full depth. The end wall is
lined with the wall layer too (the same thickness and rows), so every wall carries the wall
friction. Faces are named by where they lie: ``axis`` (x = 0) and ``side`` (y = 0), the two
symmetry planes (no normal velocity, no shear), ``outlet`` (z = 0), ``top`` and ``wall`` (the
sloping and vertical walls and the end wall).
"""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI

import numpy as np

from ..errors import RangeError
from . import checks
from .extrude import extrude_profile, name_faces
from .groups import TaggedMesh, upright_rules
from .silo import SiloGeometry

#: Facet groups of the quarter box, tagged in this order from 1.
RECTANGULAR_FACETS = ("axis", "side", "outlet", "top", "wall")


@dataclass(frozen=True)
class RectangularGeometry(SiloGeometry):
    """The plane silo's profile as a rectangular silo, a quarter of it; lengths in m.

    Attributes:
        depth: full depth of the box along y (its width along x is bin_width), m, more than
            twice layer_thickness.
        n_depth: bulk element layers across the half depth (times refinement).
    """

    #: Dimension of the mesh it builds (the 2D geometries: 2).
    GDIM = 3
    #: Directions its counts refine: all three (the error bar's size ratio).
    REFINED_DIMS = 3

    depth: float = 1.0
    n_depth: int = 9

    def __post_init__(self):
        super().__post_init__()
        if self.order != 1:
            raise RangeError("order", self.order, "1 in 3D (8-node hexahedra)")
        checks.positive("depth", self.depth)
        checks.below("layer_thickness", 2 * self.layer_thickness, self.depth, "half the depth")
        checks.count("n_depth", self.n_depth)

    @property
    def num_cells(self) -> int:
        """Number of cells the mesh will have."""
        r = self.refinement
        return self.profile().num_cells * (self.n_depth + self.layer_rows) * r

    @property
    def flux_factor(self) -> float:
        """The whole silo's flux over the quarter's (the two symmetry planes)."""
        return 4.0


def _layers(n: int, grading: float) -> list[float]:
    """Cumulative heights (0, 1] of ``n`` layers whose last / first size is ``grading``."""
    ratio = grading ** (1.0 / (n - 1)) if n > 1 else 1.0
    sizes = ratio ** np.arange(n)
    return list(np.cumsum(sizes) / sizes.sum())


def build_rectangular(geometry: RectangularGeometry, comm: MPI.Comm) -> TaggedMesh:
    """Mesh the quarter box with gmsh on rank 0, distribute it and name its faces."""
    p = geometry.profile()
    half, t, n = (
        geometry.depth / 2,
        geometry.layer_thickness,
        geometry.n_depth * geometry.refinement,
    )
    stages = [  # the bulk depth, then the end wall's layer
        (half - t, n, _layers(n, p.column_grading), None),
        (t, p.layer_rows, None, "wall_layer"),
    ]
    tagged = extrude_profile(p, comm, stages)
    tol = 1e-9 * max(geometry.height, geometry.depth, 1.0)
    return name_faces(
        tagged,
        RECTANGULAR_FACETS,
        (("side", lambda m: np.abs(m[:, 1]) < tol), *upright_rules(geometry.height, tol)),
    )
