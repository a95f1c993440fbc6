"""Parametric gmsh geometries of half silos and hoppers, and a reader for user meshes.

Every mesh carries the named physical groups of :data:`~silo_dolfinx.meshes.groups.CELL_GROUPS`
and :data:`~silo_dolfinx.meshes.groups.FACET_GROUPS`; code looks them up by name.
"""

from .channel import ChannelGeometry, build_channel
from .flat import FlatSiloGeometry, build_flat
from .groups import CELL_GROUPS, FACET_GROUPS, TaggedMesh, from_gmsh_model, read_msh
from .hopper import HopperGeometry, build_hopper
from .silo import SiloGeometry, build_silo

__all__ = [
    "CELL_GROUPS",
    "FACET_GROUPS",
    "ChannelGeometry",
    "FlatSiloGeometry",
    "HopperGeometry",
    "SiloGeometry",
    "TaggedMesh",
    "build_channel",
    "build_flat",
    "build_hopper",
    "build_silo",
    "from_gmsh_model",
    "read_msh",
]
