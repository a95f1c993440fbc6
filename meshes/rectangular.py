"""A rectangular silo in 3D: a box over a wedge or pyramid hopper, its outlet centric or eccentric.

The plane silo's profile (:class:`~silo_dolfinx.meshes.silo.SiloGeometry`: the bin, the
wedge hopper sloping in x, the outlet slot and the wall layer) turned upright (its y becomes
the vertical z) and extruded along y over half the box's ``depth``: the hopper is a wedge whose
end walls at y = +-depth / 2 are vertical, the outlet a slot of the full depth. The end wall is
lined with the wall layer too (the same thickness and rows), so every wall carries the wall
friction. Faces are named by where they lie: ``axis`` (x = 0) and ``side`` (y = 0), the two
symmetry planes (no normal velocity, no shear), ``outlet`` (z = 0), ``top`` and ``wall`` (the
sloping and vertical walls and the end wall).

With an eccentric outlet (``eccentricity`` e > 0: the slot's centre at x = e a / 2, a the bin
width) the profile and its mirror image about x = 0 are extruded (the half y >= 0, no ``axis``
plane), and the wedge is oblique: each horizontal section of the hopper is the centric one
moved along x by e a / 2 (1 - z / hopper_height) (:mod:`.eccentric`). The wall layer keeps its
horizontal thickness there, so on the sloping walls its normal thickness differs slightly from
``layer_thickness`` (by the cosine of the wall's change of slope).

With a pyramid hopper (``hopper_shape = "pyramid"``) the end walls slope too, at the side
walls' inclination: each hopper section's half-depth is shrunk from depth / 2 at the junction
to depth / 2 - (bin_width - outlet_width) / 2 at the outlet (a square outlet under a square
box), the end wall's layer keeping its normal thickness (the y coordinate of the extruded box
mapped section by section, as the circular silo's radii: :meth:`.Profile.wall_reach`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from mpi4py import MPI

import numpy as np

from ..errors import RangeError
from . import checks
from .eccentric import EccentricOutlet
from .extrude import extrude_profile, name_faces
from .groups import TaggedMesh, upright_rules
from .profile import Profile
from .silo import SiloGeometry

#: Facet groups of the quarter box, tagged in this order from 1.
RECTANGULAR_FACETS = ("axis", "side", "outlet", "top", "wall")
#: The hopper under the box: its end walls vertical (wedge) or sloping as its side walls.
HOPPER_SHAPES = ("wedge", "pyramid")


@dataclass(frozen=True)
class RectangularGeometry(EccentricOutlet, SiloGeometry):
    """The plane silo's profile as a rectangular silo, a quarter or (eccentric) a half; in m.

    Attributes:
        depth: full depth of the box along y (its width along x is bin_width), m, more than
            twice layer_thickness.
        n_depth: bulk element layers across the half depth (times refinement).
        hopper_shape: wedge (end walls vertical, the outlet a slot of the full depth) or
            pyramid (every wall at the side walls' inclination: the outlet is
            bin_width - outlet_width narrower than the box in both directions).
        eccentricity: the outlet's centre's distance from the silo axis (along x, across
            the width) over the bin's half-width, in [0, 1 - outlet_width / bin_width): 0
            centric (a quarter is meshed), else a half (y >= 0).
    """

    #: Dimension of the mesh it builds (the 2D geometries: 2).
    GDIM = 3
    #: Directions its counts refine: all three (the error bar's size ratio).
    REFINED_DIMS = 3

    depth: float = 1.0
    n_depth: int = 9
    hopper_shape: str = field(default="wedge", metadata={"choices": HOPPER_SHAPES})
    eccentricity: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        if self.order != 1:
            raise RangeError("order", self.order, "1 in 3D (8-node hexahedra)")
        checks.positive("depth", self.depth)
        checks.below("layer_thickness", 2 * self.layer_thickness, self.depth, "half the depth")
        checks.count("n_depth", self.n_depth)
        if self.hopper_shape not in HOPPER_SHAPES:
            raise RangeError("hopper_shape", self.hopper_shape, " or ".join(HOPPER_SHAPES))
        if self.hopper_shape == "pyramid":
            least = self.bin_width - self.outlet_width
            if not self.depth > least:
                raise RangeError(
                    "depth",
                    self.depth,
                    f"depth > bin_width - outlet_width = {least:.6g} m with a pyramid hopper "
                    "(its walls at the side walls' inclination leave the outlet a depth)",
                )
            end = self.end_profile()
            checks.below(
                "layer_thickness",
                self.layer_thickness,
                end.max_layer_thickness,
                "the outlet's half-depth normal to the pyramid's end wall",
            )
        self.check_eccentricity(
            1.0 - self.outlet_width / self.bin_width,
            "1 - outlet_width / bin_width",
            "the outlet slot stays inside the bin",
        )

    def end_profile(self) -> Profile:
        """The pyramid's profile across the depth: its end wall, half-depth and layer."""
        p = self.profile()
        inset = p.bin_half - p.outlet_half
        return dataclasses.replace(p, outlet_half=self.depth / 2 - inset, bin_half=self.depth / 2)

    def eccentric_reach(self) -> float:
        """The bin's half-width, m."""
        return self.bin_width / 2

    def sheared_height(self) -> float:
        """The hopper's height, m."""
        return self.hopper_height

    @property
    def num_cells(self) -> int:
        """Number of cells the mesh will have."""
        r = self.refinement
        return self.profile().num_cells * (self.n_depth + self.layer_rows) * r * self.turns


def _layers(n: int, grading: float) -> list[float]:
    """Cumulative heights (0, 1] of ``n`` layers whose last / first size is ``grading``."""
    ratio = grading ** (1.0 / (n - 1)) if n > 1 else 1.0
    sizes = ratio ** np.arange(n)
    return list(np.cumsum(sizes) / sizes.sum())


def _pyramid_depth(geometry: RectangularGeometry, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The box's y mapped into the pyramid: bulk onto [0, inner(z)], layer onto [inner, wall]."""
    half, t = geometry.depth / 2, geometry.layer_thickness
    wall, inner = geometry.end_profile().wall_reach(z)
    in_bulk = y <= half - t + 1e-12 * half
    return np.where(in_bulk, y * inner / (half - t), inner + (y - (half - t)) * (wall - inner) / t)


def build_rectangular(geometry: RectangularGeometry, comm: MPI.Comm) -> TaggedMesh:
    """Mesh the quarter (or half) box with gmsh on rank 0, distribute it and name its faces."""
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
    half_box = geometry.turns == 2
    tagged = extrude_profile(p, comm, stages, mirrored=half_box)
    x = tagged.mesh.geometry.x
    if geometry.hopper_shape == "pyramid":
        x[:, 1] = _pyramid_depth(geometry, x[:, 1], x[:, 2])
    x[:, 0] += geometry.outlet_centre(x[:, 2])  # the oblique hopper (0 when centric)
    tol = 1e-9 * max(geometry.height, geometry.depth, 1.0)
    rules = (("side", lambda m: np.abs(m[:, 1]) < tol), *upright_rules(geometry.height, tol))
    names = RECTANGULAR_FACETS
    if half_box:  # its plane x = 0 lies inside
        rules = tuple(r for r in rules if r[0] != "axis")
        names = tuple(n for n in names if n != "axis")
    return name_faces(tagged, names, rules)
