"""The contracts between the discrete problems and the code that uses them.

- :class:`SolvedProblem`: what the quantities, outputs and figures need of a solved problem.
  Both discrete problems (:class:`~silo_dolfinx.mixed_problem.MixedProblem`, the default, and
  :class:`~silo_dolfinx.penalty_problem.PenaltyProblem`, the paper's penalty form) satisfy it.
- :class:`NewtonProblem`: what the pseudo-transient Newton solver (:mod:`silo_dolfinx.newton`)
  needs of a problem: the viscosity fixed point mu = M(S(mu)) and its exact linearisation,
  applied as operators (no raw matrices).
"""

from __future__ import annotations

from typing import Protocol

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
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
        p: element pressure, kPa (DG0, mean at the reduced points).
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


class NewtonProblem(Protocol):
    """A problem F(w; mu) = 0 with a cell viscosity mu = M(w), as the Newton solver drives it.

    S(mu) is the state that solves F(.; mu) = 0 at frozen mu; J = dF/dw there, C = dF/dmu and
    H = dM/dw. The solver keeps its own state vector x and log-viscosities.

    Attributes:
        comm: the communicator.
        tagged: the mesh (for the stop diagnosis).
        law: the materials at the reduced points (bounds, cap, indicator).
        times: seconds spent per phase.
        mu_bounds: smallest and largest viscosity, kPa s.
        nonlinear: False for a constant viscosity (one solve is exact).
        load_norm: ||f||, the scale of the relative residual, kPa m^2.
    """

    comm: MPI.Comm
    tagged: TaggedMesh
    law: CellLaw
    times: PhaseTimes
    mu_bounds: tuple[float, float]
    nonlinear: bool
    load_norm: float

    def state_vector(self) -> PETSc.Vec:
        """A new vector of the state's layout."""
        ...

    def cell_vector(self) -> PETSc.Vec:
        """A new vector of the cell viscosities' layout."""
        ...

    def state_copy(self, x: PETSc.Vec) -> None:
        """X <- the problem's current state."""
        ...

    def set_state(self, x: PETSc.Vec) -> None:
        """Make x the problem's state."""
        ...

    def set_viscosity(self, values) -> None:
        """Set the cell viscosities, kPa s (a number or owned cell values)."""
        ...

    def cell_viscosities(self) -> np.ndarray:
        """The current cell viscosities of the owned cells, kPa s."""
        ...

    def viscosity_means(self) -> np.ndarray:
        """M(w) of the current state, kPa s."""
        ...

    def solve_frozen(self, x: PETSc.Vec, rtol: float) -> int:
        """X <- S(mu) at the current viscosity from x (to ``rtol`` if nonlinear); factorisations."""
        ...

    def true_residual(self, x: PETSc.Vec) -> float:
        """||F(x; M(x))|| / ||f||."""
        ...

    def linearise(self, means: np.ndarray | None = None) -> None:
        """Assemble C and H at the current state and viscosity."""
        ...

    def apply_dF_dmu(self, dmu: PETSc.Vec, out: PETSc.Vec) -> None:
        """Out <- C dmu."""
        ...

    def apply_dM_dw(self, dw: PETSc.Vec, out: PETSc.Vec) -> None:
        """Out <- H dw."""
        ...

    def back_solve(self, rhs: PETSc.Vec, out: PETSc.Vec) -> None:
        """Out <- J^-1 rhs with the current factorisation."""
        ...

    def shifted_solve(self, rhs: PETSc.Vec, out: PETSc.Vec, d: np.ndarray | None = None) -> None:
        """Out <- (J + C diag(d) H)^-1 rhs (one factorisation)."""
        ...

    def newton_step(self, x: PETSc.Vec) -> None:
        """One exact Newton step on F(w; M(w)) = 0 (in place)."""
        ...

    def finalise_fields(self) -> None:
        """Fill the output fields from the state."""
        ...
