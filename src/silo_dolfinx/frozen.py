"""The (u, p) solve at frozen viscosity, S(mu), of the mixed problem: one step or Newton steps.

Without inertia and with a no-slip wall the residual is linear in (u, p) at frozen mu, and one
step is exact. The convective term and the Coulomb wall make it nonlinear: then Newton steps at
frozen mu, whose Jacobian dF/dw holds both (UFL derivatives of the one residual).
"""

from __future__ import annotations

import math

from petsc4py import PETSc

#: Newton steps at frozen viscosity: a limit, not a stop (the outer solver's residual decides
#: convergence). The Coulomb wall gets three times as many, each kept if it lowers ||F|| at all.
FROZEN_MAX_STEPS = 12
#: Largest share of ||F|| a step may keep for the frozen solve to go on: inertia / Coulomb wall.
PROGRESS = {False: 0.5, True: 0.9}
#: Halvings of a step that raised ||F|| (Coulomb wall only).
BACKTRACKS = 5


def solve_frozen(pb, x: PETSc.Vec, rtol: float = 1e-10) -> int:
    """X <- S(mu) of a MixedProblem ``pb`` at its current mu (in place); the steps taken.

    Newton steps continue from x until ||F(x; mu)|| <= rtol ||f||, until a step keeps more than
    PROGRESS of it (no Newton convergence at this viscosity: the outer solver goes on from the
    inexact state) or the step limit; the factorisation kept is that of the last step (the
    fixed-point Jacobian of the solver uses it). With the Coulomb wall a step that raises
    ||F|| is halved first (:func:`backtrack`): the regularised slip direction turns within a
    slip speed, where a full step overshoots.
    """
    coulomb = pb.slip_constant is not None
    limit = 3 * FROZEN_MAX_STEPS if coulomb else FROZEN_MAX_STEPS
    pb.assemble_residual(x, pb.R)
    previous = math.inf
    for step in range(1, limit + 1):
        norm = pb.R.norm()
        if step > 1 and (norm <= rtol * pb.load_norm or norm > PROGRESS[coulomb] * previous):
            return step - 1
        previous = norm
        pb.assemble_operators()
        with pb.times("solve"):
            pb.linear.solve(pb.R, pb.step)
        x.axpy(-1.0, pb.step)
        pb.set_state(x)
        if not pb.state_nonlinear:
            return 1
        pb.assemble_residual(x, pb.R)
        if coulomb:
            backtrack(pb, x, norm)
    return limit


def backtrack(pb, x: PETSc.Vec, before: float) -> None:
    """Halve the last step (x = x0 - dx) while it raised ||F|| above ``before`` (BACKTRACKS)."""
    back = 0.5
    for _ in range(BACKTRACKS):
        if pb.R.norm() <= before:
            return
        x.axpy(back, pb.step)  # x0 - dx -> x0 - dx / 2 -> x0 - dx / 4 ...
        back /= 2
        pb.set_state(x)
        pb.assemble_residual(x, pb.R)
