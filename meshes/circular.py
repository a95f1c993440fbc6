"""A circular silo in 3D: a cone, optionally under a cylinder, its outlet centric or eccentric.

The axisymmetric hopper's profile (:class:`~silo_dolfinx.meshes.hopper.HopperGeometry`: the
outlet, the cone, an optional bin and the wall layer of normal thickness ``layer_thickness``)
turned about the vertical z axis. With the outlet centred on the axis, a quarter turn: x >= 0
and y >= 0. With an eccentric outlet (``eccentricity`` e > 0: its centre at x = e R, R the
silo's radius), half a turn, y >= 0, and the cone is oblique: the section at height z is the
circle of the centric cone's radius centred at x = e R (1 - z / cone_height), on the axis at
the top of the cone and in the bin. Each horizontal section is an O-grid of the quarter disk
(mirrored about x = 0 for the half): a square core, two ring blocks from the core to the
layer's inner circle, and the wall layer's ring; the rows are the axisymmetric mesh's rows on
its axis (the same grading). Hexahedra with 8 nodes (planar faces: the wall is a polygon of
``2 n_core`` sides per quarter turn). Faces are named by where they lie: ``side`` (y = 0) and,
for the quarter, ``axis`` (x = 0), the symmetry planes (no normal velocity, no shear);
``outlet`` (z = 0), ``top`` and ``wall``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mpi4py import MPI

import basix.ufl
import dolfinx.mesh
import gmsh
import numpy as np

from ..errors import RangeError
from .eccentric import EccentricOutlet
from .groups import GmshSession, TaggedMesh, facets_by_position, upright_rules
from .hopper import HopperGeometry
from .profile import Profile, profile_geometry

#: Facet groups of the quarter silo, tagged in this order from 1.
CIRCULAR_FACETS = ("axis", "side", "outlet", "top", "wall")
#: Cell groups, tagged 1 and 2.
CIRCULAR_CELLS = ("bulk", "wall_layer")
#: Side of the square core in the unit quarter disk (its corner at radius 0.71).
CORE = 0.5


@dataclass(frozen=True)
class CircularGeometry(EccentricOutlet, HopperGeometry):
    """The conical hopper (and bin) in 3D, a quarter or (eccentric) a half; lengths in m.

    The ``n_across`` bulk cells across the radius split into the core's ``n_core`` =
    round(0.45 n_across) and the ring's ``n_across - n_core``.

    Attributes:
        eccentricity: the outlet centre's distance from the silo axis over the silo's radius R
            (the cone's top radius), in [0, 1 - outlet_radius / R): 0 centric (a quarter is
            meshed), else a half (y >= 0).
    """

    #: Dimension of the mesh it builds (the 2D geometries: 2).
    GDIM = 3
    #: Directions its counts refine: all three (the error bar's size ratio).
    REFINED_DIMS = 3

    eccentricity: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        if self.order != 1:
            raise RangeError("order", self.order, "1 in 3D (8-node hexahedra)")
        self.check_eccentricity(
            1.0 - self.outlet_radius / self.top_radius,
            "1 - outlet_radius / R",
            f"R = {self.top_radius:.4g} m, the silo's radius: the outlet stays inside the silo",
        )

    def eccentric_reach(self) -> float:
        """The silo's radius R (the cone's top radius), m."""
        return self.top_radius

    def sheared_height(self) -> float:
        """The cone's height, m."""
        return self.cone_height

    @property
    def num_cells(self) -> int:
        """Number of cells the mesh will have."""
        p = self.profile()
        core, ring = _split(p.n_across)
        rows = p.n_hopper + (p.n_bin if p.bin_height > 0 else 0)
        return (core * core + 2 * core * ring + 2 * core * p.layer_rows) * rows * self.turns

    @property
    def height(self) -> float:
        """Total height, m."""
        return self.cone_height + self.bin_height


def _split(n_across: int) -> tuple[int, int]:
    core = max(1, round(0.45 * n_across))
    return core, max(1, n_across - core)


def _row_heights(p: Profile) -> np.ndarray:
    """The heights of the axisymmetric mesh's rows on its axis (gmsh, this rank alone)."""
    with GmshSession(MPI.COMM_SELF):
        _, curves = profile_geometry(p)
        gmsh.model.mesh.generate(1)
        z = [gmsh.model.mesh.getNodes(1, c, includeBoundary=True)[1][1::3] for c in curves["axis"]]
    return np.unique(np.round(np.concatenate(z), 12))


def _unit_section(n_core: int, n_ring: int, n_layer: int, turns: int = 1):
    """Nodes (unit positions) and quadrilaterals of the quarter-disk O-grid section.

    Bulk nodes lie in the unit disk; a layer node at depth m / n_layer into the layer has the
    unit position (1 + m / n_layer) times its direction. ``turns`` 2: the half disk y >= 0, the
    quarter and its mirror image about x = 0. Returns (nodes (n, 2), quads (q, 4) in dolfinx's
    tensor-product order, layer flag per quad).
    """
    index: dict[tuple[float, float], int] = {}
    nodes: list[tuple[float, float]] = []

    def node(x: float, y: float) -> int:
        key = (round(x, 12), round(y, 12))
        if key not in index:
            index[key] = len(nodes)
            nodes.append((x, y))
        return index[key]

    quads, layer = [], []

    def block(points, layer_flag: bool) -> None:  # points[i][j]: a structured block
        for i in range(len(points) - 1):
            for j in range(len(points[0]) - 1):
                quads.append(
                    [points[i][j], points[i + 1][j], points[i][j + 1], points[i + 1][j + 1]]
                )
                layer.append(layer_flag)

    a, nc = CORE, n_core
    block([[node(a * i / nc, a * j / nc) for j in range(nc + 1)] for i in range(nc + 1)], False)
    for flip in (False, True):  # the ring blocks below and above the diagonal
        pts = []
        for k in range(nc + 1):
            inner = np.array([a, a * k / nc])
            theta = math.pi / 4 * k / nc
            outer = np.array([math.cos(theta), math.sin(theta)])
            row = []
            for m in range(n_ring + 1):
                x, y = inner + (outer - inner) * m / n_ring
                row.append(node(y, x) if flip else node(x, y))
            pts.append(row)
        block(pts, False)
    angles = np.linspace(0.0, math.pi / 2, 2 * nc + 1)
    ring = [
        [
            node((1 + m / n_layer) * math.cos(t), (1 + m / n_layer) * math.sin(t))
            for m in range(n_layer + 1)
        ]
        for t in angles
    ]
    block(ring, True)
    if turns == 2:  # the mirror image; swapping along the first axis keeps the orientation
        mirrored = [
            [node(-nodes[i][0], nodes[i][1]) for i in (q[1], q[0], q[3], q[2])] for q in quads
        ]
        quads, layer = quads + mirrored, layer + layer
    return np.array(nodes), np.array(quads, dtype=np.int64), np.array(layer)


def build_circular(geometry: CircularGeometry, comm: MPI.Comm) -> TaggedMesh:
    """Build the quarter silo on rank 0, distribute it and name its faces and cells."""
    p = geometry.profile()
    cells = np.empty((0, 8), dtype=np.int64)
    x = np.empty((0, 3))
    marker = np.empty(0, dtype=np.int32)
    if comm.rank == 0:
        heights = _row_heights(p)
        unit, quads, layer = _unit_section(*_split(p.n_across), p.layer_rows, geometry.turns)
        radius = np.linalg.norm(unit, axis=1)
        direction = unit / np.maximum(radius, 1e-300)[:, None]
        wall, inner = p.wall_reach(heights)
        sections = []
        centre = geometry.outlet_centre(heights)
        for z, r_wall, r_in, c in zip(heights, wall, inner, centre, strict=True):
            depth = np.clip(radius - 1.0, 0.0, None)  # into the layer, 0 in the bulk
            xy = np.where(
                (radius <= 1.0 + 1e-12)[:, None],
                r_in * unit,
                (r_in + depth * (r_wall - r_in))[:, None] * direction,
            )
            sections.append(np.column_stack([xy[:, 0] + c, xy[:, 1], np.full(len(unit), z)]))
        x = np.concatenate(sections)
        n = len(unit)
        cells = np.concatenate(
            [np.hstack([quads + j * n, quads + (j + 1) * n]) for j in range(len(heights) - 1)]
        )
        marker = np.tile(np.where(layer, 2, 1), len(heights) - 1).astype(np.int32)
    element = basix.ufl.element("Lagrange", "hexahedron", 1, shape=(3,))
    mesh = dolfinx.mesh.create_mesh(comm, cells, element, x)
    return _name(mesh, comm.bcast(marker, root=0), geometry)


def _name(mesh, marker: np.ndarray, geometry: CircularGeometry) -> TaggedMesh:
    """Cell tags from the markers (by original index), facet tags by position."""
    tdim = mesh.topology.dim
    n = mesh.topology.index_map(tdim).size_local
    original = np.asarray(mesh.topology.original_cell_index)[:n]
    cells = np.arange(n, dtype=np.int32)
    cell_tags = dolfinx.mesh.meshtags(mesh, tdim, cells, marker[original])
    tol, height = 1e-9 * max(geometry.height, 1.0), geometry.height
    rules = (("side", lambda m: np.abs(m[:, 1]) < tol), *upright_rules(height, tol))
    if not geometry.symmetry_axis:  # the half silo: x = 0 is inside
        rules = tuple(r for r in rules if r[0] != "axis")
    names = tuple(n for n in CIRCULAR_FACETS if n != "axis" or geometry.symmetry_axis)
    facet_tags, facet_groups = facets_by_position(mesh, names, rules)
    groups = {name: (tdim, i + 1) for i, name in enumerate(CIRCULAR_CELLS)}
    return TaggedMesh(mesh, cell_tags, facet_tags, {**groups, **facet_groups})
