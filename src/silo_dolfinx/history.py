"""Convergence records shared by the nonlinear solvers."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: The header line of the progress log: what each field of a progress line is.
PROGRESS_HEADER = (
    "progress: method (picard; newton = pseudo-time step; newton-w = exact (u, p) Newton step), "
    "iteration, true relative residual, relative velocity change, pseudo-time step dt, Krylov "
    "iterations, viscosity range [min, max] kPa s, seconds of the step"
)


@dataclass
class Iteration:
    """One nonlinear iteration.

    Attributes:
        iteration: 1-based iteration number.
        change: relative change of the velocity vector.
        residual: true relative nonlinear residual ||K(mu(a)) a - f|| / ||f||.
        mu_min: smallest element viscosity, kPa s.
        mu_max: largest element viscosity, kPa s.
        seconds: wall time of the iteration, s.
        method: ``picard`` or ``newton`` (the kind of step taken).
        step: pseudo-time step of a Newton step (inf: a full Newton step), 1 for Picard.
        linear_solves: factorised linear solves so far.
        krylov: Krylov iterations of the step (back-substitutions with the factorisation).
    """

    iteration: int
    change: float
    residual: float
    mu_min: float
    mu_max: float
    seconds: float
    method: str = "picard"
    step: float = 1.0
    linear_solves: int = 0
    krylov: int = 0


@dataclass
class SolveResult:
    """Outcome of a nonlinear solve.

    Attributes:
        solver: name of the method.
        converged: True if the stopping criterion was met.
        reason: why the iteration stopped, in words.
        history: one :class:`Iteration` per iteration.
        wall_time_s: wall time of the solve, s.
        linear_solves: number of factorised linear solves.
    """

    solver: str
    converged: bool
    reason: str
    history: list[Iteration] = field(default_factory=list)
    wall_time_s: float = 0.0
    linear_solves: int = 0

    @property
    def iterations(self) -> int:
        """Number of iterations."""
        return len(self.history)

    @property
    def residual(self) -> float:
        """True relative residual at the last iteration."""
        return self.history[-1].residual if self.history else math.nan
