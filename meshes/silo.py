"""Plane silo: a vertical bin over a plane (wedge) hopper, outlet at the bottom.

Default dimensions reconstruct Kmita's silo of the paper (Fig. 3 is not available): 2.55 m high
in all, bin 1.0 m wide and 1.75 m high, hopper 0.80 m high down to a 0.20 m wide outlet. The
default resolution gives the paper's 130 elements: (9 bulk + 1 layer) columns x (5 hopper + 8 bin)
rows, each count multiplied by ``refinement``.
"""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI

from . import checks
from .groups import TaggedMesh
from .profile import Grading, Profile, mesh_profile


@dataclass(frozen=True)
class SiloGeometry(Grading):
    """Plane silo (half domain) geometry and resolution; lengths in m.

    Grading fields: :class:`~silo_dolfinx.meshes.profile.Grading`.

    Attributes:
        bin_width: full width of the vertical bin.
        bin_height: height of the vertical bin.
        hopper_height: height of the hopper below it.
        outlet_width: full width of the outlet, less than bin_width.
        layer_thickness: normal thickness of the wall-element layer.
        layer_rows: element rows across the wall layer.
        n_across: bulk element columns across the half width.
        n_hopper: element rows in the hopper.
        n_bin: element rows in the bin.
        refinement: integer factor multiplying every element count.
        order: geometric order of the gmsh cells, 1 (4-node) or 2 (complete 9-node).
    """

    bin_width: float = 1.0
    bin_height: float = 1.75
    hopper_height: float = 0.80
    outlet_width: float = 0.20
    layer_thickness: float = 0.02
    layer_rows: int = 1
    n_across: int = 9
    n_hopper: int = 5
    n_bin: int = 8
    refinement: int = 1
    order: int = 1

    def __post_init__(self):
        for name in ("bin_width", "bin_height", "hopper_height", "outlet_width"):
            checks.positive(name, getattr(self, name))
        checks.below("outlet_width", self.outlet_width, self.bin_width, "the bin width")
        for name in ("layer_rows", "n_across", "n_hopper", "n_bin", "refinement"):
            checks.count(name, getattr(self, name))
        checks.order(self.order)
        self.check_grading()
        checks.below(
            "layer_thickness",
            self.layer_thickness,
            self.profile().max_layer_thickness,
            "the outlet half-width normal to the hopper wall",
        )

    def profile(self) -> Profile:
        """The half-domain profile of this silo."""
        return Profile.of(self, self.outlet_width / 2, self.hopper_height, self.bin_width / 2)

    @property
    def num_cells(self) -> int:
        """Number of cells the mesh will have."""
        return self.profile().num_cells

    @property
    def height(self) -> float:
        """Total height, m."""
        return self.bin_height + self.hopper_height

    @property
    def junction_height(self) -> float:
        """Height of the bin-hopper junction above the outlet, m."""
        return self.hopper_height


def build_silo(geometry: SiloGeometry, comm: MPI.Comm) -> TaggedMesh:
    """Mesh the plane silo with gmsh on rank 0 and distribute it over ``comm``."""
    return mesh_profile(geometry.profile(), comm)
