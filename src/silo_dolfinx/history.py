"""Convergence records shared by the nonlinear solvers."""

from __future__ import annotations

import enum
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
        viscosity_low: smallest element viscosity of the iterate, kPa s (observed; the bound
            is the regularisation's mu_min).
        viscosity_high: largest element viscosity of the iterate, kPa s (observed; the cap is
            mu_max).
        seconds: wall time of the iteration, s.
        method: ``picard`` or ``newton`` (the kind of step taken).
        step: pseudo-time step of a Newton step (inf: a full Newton step), 1 for Picard.
        linear_solves: factorised linear solves so far.
        krylov: Krylov iterations of the step (back-substitutions with the factorisation).
    """

    iteration: int
    change: float
    residual: float
    viscosity_low: float
    viscosity_high: float
    seconds: float
    method: str = "picard"
    step: float = 1.0
    linear_solves: int = 0
    krylov: int = 0


class Stop(enum.Enum):
    """Why a nonlinear solve stopped."""

    #: The tolerance was met (residual, or Picard's velocity change).
    CONVERGED = "converged"
    #: Constant viscosity: one linear solve is exact.
    LINEAR = "linear"
    #: The residual stopped decreasing below 1e-6: the round-off floor (counts as converged).
    ROUND_OFF = "round-off floor"
    ITERATION_LIMIT = "iteration limit"
    STALLED = "stalled"
    DIVERGED = "diverged"

    @property
    def converged(self) -> bool:
        """True for the stops that deliver a converged solution."""
        return self in (Stop.CONVERGED, Stop.LINEAR, Stop.ROUND_OFF)


@dataclass
class SolveResult:
    """Outcome of a nonlinear solve.

    Attributes:
        solver: name of the method.
        stop: why the iteration stopped (None while it runs).
        reason: the same in words, with the measured values.
        history: one :class:`Iteration` per iteration.
        wall_time_s: wall time of the solve, s.
        linear_solves: number of factorised linear solves.
    """

    solver: str
    stop: Stop | None = None
    reason: str = ""
    history: list[Iteration] = field(default_factory=list)
    wall_time_s: float = 0.0
    linear_solves: int = 0

    @property
    def converged(self) -> bool:
        """True if the solve delivered a converged solution."""
        return self.stop is not None and self.stop.converged

    def finish(self, stop: Stop, reason: str) -> None:
        """Record the stop and its reason."""
        self.stop, self.reason = stop, reason

    def extend(self, stage: SolveResult) -> None:
        """Add a later solve's steps (a continuation stage, a restart); its stop becomes ours."""
        offset = self.iterations
        for it in stage.history:
            it.iteration += offset
            self.history.append(it)
        self.linear_solves += stage.linear_solves
        self.wall_time_s += stage.wall_time_s
        self.finish(stage.stop, stage.reason)

    @property
    def iterations(self) -> int:
        """Number of iterations."""
        return len(self.history)

    @property
    def residual(self) -> float:
        """True relative residual at the last iteration."""
        return self.history[-1].residual if self.history else math.nan
