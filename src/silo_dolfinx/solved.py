"""What the quantities, outputs and figures need of a solved problem.

Both discrete problems (:class:`~silo_dolfinx.mixed.MixedProblem`, the default, and
:class:`~silo_dolfinx.problem.ViscoplasticProblem`, the paper's penalty form) satisfy it.
"""

from __future__ import annotations

from typing import Protocol

from mpi4py import MPI

from dolfinx import fem

from .cell_law import CellLaw
from .forms.kinematics import Kinematics
from .meshes.groups import TaggedMesh
from .scene import Scene
from .timing import PhaseTimes


class SolvedProblem(Protocol):
    """The fields and facts of a discrete problem after its solve.

    Attributes:
        scene: the scene that was solved.
        tagged: the mesh with its named groups.
        comm: its communicator.
        kin: kinematics of the scene.
        V: the Q2 velocity space.
        u: velocity, m/s (Q2).
        p: element pressure, kPa (DG0, mean at the 4 reduced points).
        mu: element viscosity, kPa s (DG0, eq. 52).
        viscosity_ufl: the viscosity in the stress, kPa s: ``mu``, or the law at the points.
        law: the materials at the reduced points (eq. 52 means, ellipticity indicator).
        times: seconds spent per phase.
    """

    scene: Scene
    tagged: TaggedMesh
    comm: MPI.Comm
    kin: Kinematics
    V: fem.FunctionSpace
    u: fem.Function
    p: fem.Function
    mu: fem.Function
    viscosity_ufl: object
    law: CellLaw
    times: PhaseTimes

    @property
    def ndofs(self) -> int:
        """Global number of velocity degrees of freedom."""
        ...

    @property
    def ndofs_total(self) -> int:
        """Global number of unknowns of the solved system."""
        ...
