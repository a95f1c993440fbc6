"""Structured half-domain of a bin over a converging hopper, with a thin wall layer.

The domain lies in x >= 0 (x is r in an axisymmetric scene) with the symmetry axis at x = 0 and
the outlet at y = 0. The wall runs from the outlet edge (x_o, 0) straight to the junction
(x_b, h_h) and, if there is a bin, vertically up to (x_b, h_h + h_b). A layer of ``layer_rows``
element rows and normal thickness ``layer_thickness`` lines the wall; its inner edge is the wall
offset by that thickness. Four (or, without a bin, two) transfinite blocks give a structured mesh
of quadrilaterals:

    bin bulk     | bin layer
    -------------P---------- J (junction)
    hopper bulk  / hopper layer
    ----------- B ---- outlet edge
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gmsh
import numpy as np

from . import checks
from .groups import GmshSession, TaggedMesh, from_gmsh_model, set_order


@dataclass(frozen=True, kw_only=True)
class Grading:
    """Mesh grading of a bin-over-hopper geometry: size ratios, 1 for a uniform layout.

    Attributes:
        column_grading: size of the bulk column at the wall over that at the axis, in (0, 1]
            (1: uniform; smaller: finer towards the wall and the wall-outlet corner).
        row_grading: size of the hopper rows at the outlet and at the top over that in the
            middle (gmsh Bump), in (0, 1] (smaller: finer towards the outlet and the junction;
            default 0.1, chosen by measurement: docs/accuracy/grading.md; 1: the paper's
            uniform layout).
        bin_grading: size of the bin row at the junction over that at the top, in (0, 1].
    """

    column_grading: float = 1.0
    row_grading: float = 0.1
    bin_grading: float = 1.0

    def check_grading(self) -> None:
        """Raise RangeError unless every grading is in (0, 1]."""
        for name in ("column_grading", "row_grading", "bin_grading"):
            checks.grading(name, getattr(self, name))


@dataclass(frozen=True)
class Profile:
    """Wall profile and resolution of a bin-over-hopper half domain (lengths in m)."""

    outlet_half: float
    hopper_height: float
    bin_half: float
    bin_height: float
    layer_thickness: float
    layer_rows: int
    n_across: int
    n_hopper: int
    n_bin: int
    order: int = 1
    column_grading: float = 1.0
    row_grading: float = 1.0
    bin_grading: float = 1.0

    @classmethod
    def of(cls, geometry, outlet_half: float, hopper_height: float, bin_half: float) -> Profile:
        """The profile of a geometry dataclass with the common resolution fields, refined."""
        g, r = geometry, geometry.refinement
        return cls(
            outlet_half,
            hopper_height,
            bin_half,
            g.bin_height,
            g.layer_thickness,
            g.layer_rows * r,
            g.n_across * r,
            g.n_hopper * r,
            g.n_bin * r,
            g.order,
            g.column_grading,
            g.row_grading,
            g.bin_grading,
        )

    @property
    def num_cells(self) -> int:
        """Number of cells the mesh will have (bulk and wall layer, hopper and bin)."""
        rows = self.n_hopper + (self.n_bin if self.bin_height > 0 else 0)
        return (self.n_across + self.layer_rows) * rows

    @property
    def wall_direction(self) -> tuple[float, float]:
        """Unit vector along the hopper wall, upwards."""
        dx, dy = self.bin_half - self.outlet_half, self.hopper_height
        norm = math.hypot(dx, dy)
        return dx / norm, dy / norm

    def wall_reach(self, z):
        """The wall's distance from the axis at heights ``z`` and the layer's inner edge's.

        The inner edge is the wall offset inwards by the layer's normal thickness (numpy).
        """
        along, up = self.wall_direction  # the hopper wall's unit vector: its slope is along / up
        slope = self.outlet_half + along / up * np.asarray(z, dtype=float)
        wall = np.minimum(slope, self.bin_half)
        inner = np.minimum(slope - self.layer_thickness / up, self.bin_half - self.layer_thickness)
        return wall, inner

    @property
    def max_layer_thickness(self) -> float:
        """Largest layer thickness that leaves a bulk column at the outlet, m."""
        return self.outlet_half * self.wall_direction[1]


def _offset_point(p: Profile, y: float | None = None, x: float | None = None):
    # Point on the wall line shifted inwards by the layer thickness, cut at a given y or x.
    dx, dy = p.wall_direction
    nx, ny = -dy, dx  # inward normal
    ox, oy = p.outlet_half + p.layer_thickness * nx, p.layer_thickness * ny
    s = (y - oy) / dy if y is not None else (x - ox) / dx
    return ox + s * dx, oy + s * dy


def _ratio(total: float, n: int) -> float:
    """Per-element growth factor of a progression whose last / first size is ``total``."""
    return total ** (1.0 / (n - 1)) if n > 1 else 1.0


def mesh_profile(p: Profile, comm) -> TaggedMesh:
    """Mesh a profile with gmsh on rank 0 of ``comm`` and distribute it."""
    with GmshSession(comm) as active:
        if active:
            build_profile(p)
        return from_gmsh_model(comm)


def build_profile(p: Profile) -> None:
    """Build the gmsh model of ``p`` in the current gmsh session (call on one rank only)."""
    blocks, curves = profile_geometry(p)
    model = gmsh.model
    for name, tags in blocks.items():
        model.setPhysicalName(2, model.addPhysicalGroup(2, tags), name)
    for name, tags in curves.items():
        model.setPhysicalName(1, model.addPhysicalGroup(1, tags), name)
    model.mesh.generate(2)
    set_order(p.order)


def profile_geometry(
    p: Profile, mirror: bool = False
) -> tuple[dict[str, list[int]], dict[str, list[int]]]:
    """The transfinite blocks of ``p`` in the current gmsh session, synchronised, not meshed.

    ``mirror``: the profile's mirror image about x = 0 (x <= 0), the same blocks and grading.

    Returns:
        ({"bulk": surfaces, "wall_layer": surfaces}, {"axis" | "wall" | "top" | "outlet":
        curves}).
    """
    geo = gmsh.model.geo
    hh, hb, t = p.hopper_height, p.bin_height, p.layer_thickness
    has_bin = hb > 0
    if has_bin:
        px, py = _offset_point(p, x=p.bin_half - t)
    else:
        px, py = _offset_point(p, y=hh)
    bx, _ = _offset_point(p, y=0.0)
    sign = -1.0 if mirror else 1.0

    def point(x: float, y: float) -> int:
        return geo.addPoint(sign * x, y, 0)

    pt = {
        "A": point(0, 0),
        "B": point(bx, 0),
        "W0": point(p.outlet_half, 0),
        "J": point(p.bin_half, hh),
        "P": point(px, py),
        "D": point(0, py),
    }
    if has_bin:
        top = hh + hb
        pt["T"] = point(p.bin_half, top)
        pt["Tl"] = point(p.bin_half - t, top)
        pt["Ta"] = point(0, top)

    lines: dict[tuple[str, str], int] = {}

    def line(a: str, b: str, n: int, grading: tuple[str, float] | None = None) -> int:
        tag = geo.addLine(pt[a], pt[b])
        lines[(a, b)] = tag
        kind, coef = grading if grading else ("Progression", 1.0)
        geo.mesh.setTransfiniteCurve(tag, n + 1, kind, coef)
        return tag

    nh, na, nl, nb = p.n_hopper, p.n_across, p.layer_rows, p.n_bin
    # Grading: columns shrink from the axis to the wall (last / first size = column_grading);
    # hopper rows are refined towards the outlet and the junction (gmsh "Bump": end / middle
    # size ~ row_grading); bin rows grow from the junction up (first / last = bin_grading).
    cols = ("Progression", _ratio(p.column_grading, na))
    rows = ("Bump", p.row_grading) if p.row_grading < 1 else None
    bins = ("Progression", _ratio(1 / p.bin_grading, nb))
    ab, bw, wj = line("A", "B", na, cols), line("B", "W0", nl), line("W0", "J", nh, rows)
    bp, ad = line("B", "P", nh, rows), line("A", "D", nh, rows)
    dp, pj = line("D", "P", na, cols), line("P", "J", nl)

    def block(loop: list[int]) -> int:
        s = geo.addPlaneSurface([geo.addCurveLoop(loop)])
        geo.mesh.setTransfiniteSurface(s)
        geo.mesh.setRecombine(2, s)
        return s

    hopper_bulk = block([ab, bp, -dp, -ad])
    hopper_layer = block([bw, wj, -pj, -bp])
    bulk, layer = [hopper_bulk], [hopper_layer]
    axis, wall, outlet = [ad], [wj], [ab, bw]
    if has_bin:
        dta, ptl, jt = (
            line("D", "Ta", nb, bins),
            line("P", "Tl", nb, bins),
            line("J", "T", nb, bins),
        )
        tatl, tlt = line("Ta", "Tl", na, cols), line("Tl", "T", nl)
        bulk.append(block([dp, ptl, -tatl, -dta]))
        layer.append(block([pj, jt, -tlt, -ptl]))
        axis.append(dta)
        wall.append(jt)
        top = [tatl, tlt]
    else:
        top = [dp, pj]
    geo.synchronize()
    blocks = {"bulk": bulk, "wall_layer": layer}
    return blocks, {"axis": axis, "wall": wall, "top": top, "outlet": outlet}
