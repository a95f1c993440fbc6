"""Flat-bottomed silo: a vertical bin with the orifice in its floor (where Beverloo was measured).

Half domain in x >= 0 (x is r in an axisymmetric scene: a cylinder with a circular orifice;
in a plane scene a slot in the floor of a plane bin), the floor at y = 0 with the orifice
0 <= x < D/2, the side wall at x = W/2, the free top at y = H. One layer of wall elements lines
the floor beyond the orifice and the side wall (``wall_layer``: the corner block is in it).
Optionally the domain continues below the orifice for a length L (a free-falling jet, traction
free on its side and bottom): every free boundary below the floor is ``outlet``. Structured
quadrilaterals in six (or seven) transfinite blocks, refined towards the orifice edge and the
floor:

    J----K------------L--M   y = H (top)
    |bulk| bulk       |  |
    F----G------------H--I   y = t (layer thickness)
    |bulk| floor layer|cn|
    A----B------------C--E   y = 0 (orifice A-B, floor B-E)
    (jet below A-B)

Groups: cells ``bulk``, ``wall_layer``; facets ``axis`` (x = 0), ``wall`` (side wall),
``floor`` (no slip, beyond the orifice), ``top``, ``outlet`` (the orifice, or the jet's free
boundaries). Lengths in m.
"""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI

import gmsh

from . import checks
from .groups import GmshSession, TaggedMesh, from_gmsh_model, set_order


@dataclass(frozen=True)
class FlatSiloGeometry:
    """Flat-bottomed silo (half domain) geometry and resolution; lengths in m.

    Attributes:
        width: full width (plane) or diameter (axisymmetric) of the bin, > orifice_width.
        fill_height: height H of the granular fill above the floor.
        orifice_width: full width (slot) or diameter (circular orifice) D of the orifice.
        layer_thickness: normal thickness of the wall-element layer on floor and side wall.
        outlet_extension: length L of a free jet below the orifice (0: the orifice is the
            outlet), m, >= 0.
        layer_rows: element rows across the wall layer.
        n_orifice: element columns across the orifice half-width.
        n_floor: element columns across the floor, from the orifice edge to the wall layer.
        n_height: element rows over the fill height above the layer.
        n_jet: element rows over the jet (if outlet_extension > 0).
        orifice_grading: size of the columns at the orifice edge over that at the axis and at
            the wall, and of the rows at the floor over that at the top, in (0, 1].
        refinement: integer factor multiplying every element count.
        order: geometric order of the gmsh cells, 1 (4-node) or 2 (complete 9-node).
    """

    width: float = 0.2
    fill_height: float = 0.15
    orifice_width: float = 0.03
    layer_thickness: float = 0.002
    outlet_extension: float = 0.0
    layer_rows: int = 1
    n_orifice: int = 6
    n_floor: int = 8
    n_height: int = 12
    n_jet: int = 4
    orifice_grading: float = 0.25
    refinement: int = 1
    order: int = 1

    def __post_init__(self):
        for name in ("width", "fill_height", "orifice_width"):
            checks.positive(name, getattr(self, name))
        checks.below("orifice_width", self.orifice_width, self.width, "the bin width")
        checks.below(
            "layer_thickness",
            self.layer_thickness,
            min(self.fill_height, (self.width - self.orifice_width) / 2),
            "the fill height and the floor beyond the orifice",
        )
        checks.non_negative("outlet_extension", self.outlet_extension)
        for name in ("layer_rows", "n_orifice", "n_floor", "n_height", "n_jet", "refinement"):
            checks.count(name, getattr(self, name))
        checks.grading("orifice_grading", self.orifice_grading)
        checks.order(self.order)

    @property
    def height(self) -> float:
        """Total height of the fill, m."""
        return self.fill_height

    @property
    def junction_height(self) -> None:
        """A flat-bottomed silo has no hopper."""
        return None

    @property
    def num_cells(self) -> int:
        """Number of cells the mesh will have."""
        r = self.refinement
        cols = (self.n_orifice + self.n_floor + self.layer_rows) * r
        jet = self.n_orifice * self.n_jet * r * r if self.outlet_extension > 0 else 0
        return cols * (self.layer_rows + self.n_height) * r + jet


def _progression(n: int, ratio: float) -> float:
    """Per-element growth factor whose last / first size is ``ratio``."""
    return ratio ** (1.0 / (n - 1)) if n > 1 else 1.0


def build_flat(geometry: FlatSiloGeometry, comm: MPI.Comm) -> TaggedMesh:
    """Mesh the flat-bottomed silo with gmsh on rank 0 and distribute it over ``comm``."""
    with GmshSession(comm) as active:
        if active:
            _build(geometry)
        return from_gmsh_model(comm)


def _build(g: FlatSiloGeometry) -> None:
    """The gmsh model of the flat-bottomed silo (one rank)."""
    geo, r = gmsh.model.geo, g.refinement
    a, c, e = g.orifice_width / 2, g.width / 2 - g.layer_thickness, g.width / 2
    t, h = g.layer_thickness, g.fill_height
    xs, ys = (0.0, a, c, e), (0.0, t, h)
    pts = [[geo.addPoint(x, y, 0) for x in xs] for y in ys]
    no, nf, nl, nh = g.n_orifice * r, g.n_floor * r, g.layer_rows * r, g.n_height * r
    q = g.orifice_grading
    # columns: orifice half finer towards its edge, floor finer towards the orifice edge
    col = [(no, _progression(no, q)), (nf, _progression(nf, 1 / q)), (nl, 1.0)]
    row = [(nl, 1.0), (nh, _progression(nh, 1 / q))]
    horiz = [[_line(geo, pts[j][i], pts[j][i + 1], *col[i]) for i in range(3)] for j in range(3)]
    vert = [[_line(geo, pts[j][i], pts[j + 1][i], *row[j]) for i in range(4)] for j in range(2)]
    blocks = [
        [
            _block(geo, [horiz[j][i], vert[j][i + 1], -horiz[j + 1][i], -vert[j][i]])
            for i in range(3)
        ]
        for j in range(2)
    ]
    bulk = [blocks[0][0], blocks[1][0], blocks[1][1]]
    layer = [blocks[0][1], blocks[0][2], blocks[1][2]]
    outlet = [horiz[0][0]]
    if g.outlet_extension > 0:
        nj = g.n_jet * r
        low = [geo.addPoint(x, -g.outlet_extension, 0) for x in (0.0, a)]
        bottom = _line(geo, low[0], low[1], no, _progression(no, q))
        sides = [_line(geo, low[k], pts[0][k], nj, _progression(nj, q)) for k in (0, 1)]
        bulk.append(_block(geo, [bottom, sides[1], -horiz[0][0], -sides[0]]))
        outlet, axis_jet = [bottom, sides[1]], [sides[0]]
    else:
        axis_jet = []
    geo.synchronize()
    model = gmsh.model
    for name, tags in (("bulk", bulk), ("wall_layer", layer)):
        model.setPhysicalName(2, model.addPhysicalGroup(2, tags), name)
    facets = {
        "axis": axis_jet + [vert[0][0], vert[1][0]],
        "wall": [vert[0][3], vert[1][3]],
        "floor": [horiz[0][1], horiz[0][2]],
        "top": horiz[2],
        "outlet": outlet,
    }
    for name, tags in facets.items():
        model.setPhysicalName(1, model.addPhysicalGroup(1, tags), name)
    model.mesh.generate(2)
    set_order(g.order)


def _line(geo, p0: int, p1: int, n: int, coef: float) -> int:
    tag = geo.addLine(p0, p1)
    geo.mesh.setTransfiniteCurve(tag, n + 1, "Progression", coef)
    return tag


def _block(geo, loop: list[int]) -> int:
    s = geo.addPlaneSurface([geo.addCurveLoop(loop)])
    geo.mesh.setTransfiniteSurface(s)
    geo.mesh.setRecombine(2, s)
    return s
