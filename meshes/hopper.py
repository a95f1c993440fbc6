"""Axisymmetric conical hopper, optionally topped by a cylindrical bin.

Default dimensions reconstruct Walker and Blanchard's hopper of the paper (Fig. 4 is not
available): cone half-angle 20 deg, outlet radius 0.15 m, cone height 3.5 m, no bin. The default
resolution gives the paper's 130 elements: (9 bulk + 1 layer) columns x 13 rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mpi4py import MPI

from ..errors import RangeError
from . import checks
from .groups import TaggedMesh
from .profile import Grading, Profile, mesh_profile


@dataclass(frozen=True)
class HopperGeometry(Grading):
    """Conical hopper (half meridian section) geometry and resolution; lengths in m.

    Grading fields: :class:`~silo_dolfinx.meshes.profile.Grading`.

    Attributes:
        half_angle_deg: cone half-angle from the vertical, degrees, in (0, 80).
        outlet_radius: radius of the outlet.
        cone_height: height of the cone.
        bin_height: height of a cylindrical bin on top (0: none).
        layer_thickness: normal thickness of the wall-element layer.
        layer_rows: element rows across the wall layer.
        n_across: bulk element columns across the radius.
        n_hopper: element rows in the cone.
        n_bin: element rows in the bin (used only if bin_height > 0).
        refinement: integer factor multiplying every element count.
        order: geometric order of the gmsh cells, 1 (4-node) or 2 (complete 9-node).
    """

    half_angle_deg: float = 20.0
    outlet_radius: float = 0.15
    cone_height: float = 3.5
    bin_height: float = 0.0
    layer_thickness: float = 0.02
    layer_rows: int = 1
    n_across: int = 9
    n_hopper: int = 13
    n_bin: int = 4
    refinement: int = 1
    order: int = 1

    def __post_init__(self):
        a = self.half_angle_deg
        if not (math.isfinite(a) and 0 < a < 80):
            raise RangeError("half_angle_deg", a, "0 < half_angle_deg < 80 (deg)")
        checks.positive("outlet_radius", self.outlet_radius)
        checks.positive("cone_height", self.cone_height)
        if not (math.isfinite(self.bin_height) and self.bin_height >= 0):
            raise RangeError("bin_height", self.bin_height, "bin_height >= 0 (m)")
        for name in ("layer_rows", "n_across", "n_hopper", "n_bin", "refinement"):
            checks.count(name, getattr(self, name))
        checks.order(self.order)
        self.check_grading()
        checks.below(
            "layer_thickness",
            self.layer_thickness,
            self.profile().max_layer_thickness,
            "the outlet radius normal to the cone wall",
        )

    @property
    def top_radius(self) -> float:
        """Radius of the cone at its top, m."""
        return self.outlet_radius + self.cone_height * math.tan(math.radians(self.half_angle_deg))

    def profile(self) -> Profile:
        """The meridian-section profile of this hopper."""
        return Profile.of(self, self.outlet_radius, self.cone_height, self.top_radius)

    @property
    def num_cells(self) -> int:
        """Number of cells the mesh will have."""
        return self.profile().num_cells

    @property
    def height(self) -> float:
        """Total height, m."""
        return self.cone_height + self.bin_height

    @property
    def junction_height(self) -> float | None:
        """Height of the cone-bin junction above the outlet, m (None without a bin)."""
        return self.cone_height if self.bin_height > 0 else None


def build_hopper(geometry: HopperGeometry, comm: MPI.Comm) -> TaggedMesh:
    """Mesh the hopper with gmsh on rank 0 and distribute it over ``comm``."""
    return mesh_profile(geometry.profile(), comm)
