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

import math
from dataclasses import dataclass

from mpi4py import MPI

import gmsh
import numpy as np

from ..errors import RangeError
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
    half, t, r = geometry.depth / 2, geometry.layer_thickness, geometry.refinement
    with GmshSession(comm) as active:
        if active:
            blocks, _ = profile_geometry(p)
            geo, model = gmsh.model.geo, gmsh.model
            surfaces = [(2, s) for tags in blocks.values() for s in tags]
            geo.rotate(surfaces, 0, 0, 0, 1, 0, 0, math.pi / 2)  # (x, y, 0) -> (x, 0, y)
            volumes = {"bulk": [], "wall_layer": []}
            n, heights = geometry.n_depth * r, _layers(geometry.n_depth * r, p.column_grading)
            for name, tags in blocks.items():
                for s in tags:  # the bulk depth, then the end wall's layer
                    out = geo.extrude([(2, s)], 0, half - t, 0, [1] * n, heights, recombine=True)
                    volumes[name] += [tag for dim, tag in out if dim == 3]
                    end = [(dim, tag) for dim, tag in out if dim == 2][:1]
                    out = geo.extrude(end, 0, t, 0, [p.layer_rows], recombine=True)
                    volumes["wall_layer"] += [tag for dim, tag in out if dim == 3]
            geo.synchronize()
            for name, tags in volumes.items():
                model.setPhysicalName(3, model.addPhysicalGroup(3, tags), name)
            model.mesh.generate(3)
            set_order(p.order)
        tagged = from_gmsh_model(comm, gdim=3)
    mesh = tagged.mesh
    tol = 1e-9 * max(geometry.height, geometry.depth, 1.0)
    facet_tags, facet_groups = facets_by_position(
        mesh,
        RECTANGULAR_FACETS,
        (("side", lambda m: np.abs(m[:, 1]) < tol), *upright_rules(geometry.height, tol)),
    )
    groups = {n: g for n, g in tagged.groups.items() if g[0] == mesh.topology.dim}
    return TaggedMesh(mesh, tagged.cell_tags, facet_tags, {**groups, **facet_groups})
