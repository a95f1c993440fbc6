"""Rectangle [0, width] x [0, height]: a plane channel half or a pipe, for exact solutions.

Groups: cells ``bulk``; facets ``axis`` (x = 0), ``wall`` (x = width), ``top`` (y = height) and
``outlet`` (y = 0). No wall layer.
"""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI

import gmsh

from . import checks
from .groups import GmshSession, TaggedMesh, from_gmsh_model, set_order


@dataclass(frozen=True)
class ChannelGeometry:
    """Rectangle geometry; lengths in m.

    Attributes:
        width: half width (plane) or radius (axisymmetric).
        height: height.
        nx: element columns.
        ny: element rows.
        order: geometric order of the gmsh cells, 1 or 2.
    """

    #: The exact-solution studies also stand it for the unit cube they build in 3D.
    GDIM = None

    width: float = 0.5
    height: float = 1.0
    nx: int = 4
    ny: int = 6
    order: int = 1

    def __post_init__(self):
        checks.positive("width", self.width)
        checks.positive("height", self.height)
        checks.count("nx", self.nx)
        checks.count("ny", self.ny)
        checks.order(self.order)


def build_channel(geometry: ChannelGeometry, comm: MPI.Comm) -> TaggedMesh:
    """Mesh the rectangle with structured quadrilaterals on rank 0 and distribute it."""
    with GmshSession(comm) as active:
        if active:
            g = geometry
            geo = gmsh.model.geo
            p = [
                geo.addPoint(x, y, 0)
                for x, y in ((0, 0), (g.width, 0), (g.width, g.height), (0, g.height))
            ]
            lines = [geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
            for tag, n in zip(lines, (g.nx, g.ny, g.nx, g.ny), strict=True):
                geo.mesh.setTransfiniteCurve(tag, n + 1)
            s = geo.addPlaneSurface([geo.addCurveLoop(lines)])
            geo.mesh.setTransfiniteSurface(s)
            geo.mesh.setRecombine(2, s)
            geo.synchronize()
            model = gmsh.model
            model.setPhysicalName(2, model.addPhysicalGroup(2, [s]), "bulk")
            for name, tag in zip(("outlet", "wall", "top", "axis"), lines, strict=True):
                model.setPhysicalName(1, model.addPhysicalGroup(1, [tag]), name)
            model.mesh.generate(2)
            set_order(g.order)
        return from_gmsh_model(comm)
