"""Grid sequencing (nested iteration): the default solve started from a coarser mesh's solution.

A run's coarser companions (every element count halved, and quartered:
:mod:`silo_dolfinx.companions`) are solved first, each started from the one before, and the run
starts from the interpolated state of the last (:func:`silo_dolfinx.transfer.interpolate_state`).
For the default cell-mean Newton solver the fine mesh then takes exact Newton steps in (u, p) at
once (the pseudo-time steps are left to the coarse meshes, where they are cheap), with the line
search's step length of least residual. Measured on 2 ranks, plane silo, true residual 1e-8
(docs/bench/bench.md, grid sequencing section): the 1.06M-unknown mesh takes 11 steps instead
of 29-32 and the whole chain 0.38-0.42x the time of the single-level solve in five side-by-side
pairs (0.47x at 400k unknowns); the answers agree to the solver tolerance (discharge to 1e-12).
Of the fine mesh's 10 exact steps 5-7 are damped by a few cells beside the axis above the outlet,
where the pressure changes sign; with m = 1 the fine mesh takes 5 full steps, but a yield term
made smooth (Y ~ p^2) below 0.1 or 1 kPa does not shorten the damped phase, so its cause is not
the infinite slope of sqrt(Y) at p = 0 alone (docs/solver_research.md).
Exact Newton steps from the interpolated state itself (without the Picard solve at its
viscosity) start at a residual of 5-7 and took more steps; a pseudo-time start took 10 instead
of 7 at refinement 16; reusing the factorisation as a GMRES preconditioner for the later steps
took ~20 iterations a step, dearer than a factorisation (docs/solver_research.md).

With inertia (the default law, ``--inertia on``) the chain to r = 16 took 0.67x the time of the
single solve at gamma = 1 (11 fine steps against 24) and the chain to r = 8 0.38x at gamma = 10
(13 against 41), the discharge equal to 8 digits.

Not sequenced: the paper's law (its discrete problem has more than one solution, and the start
picks one), a Coulomb wall (its own continuation in the slip), the pointwise viscosity and the
floor continuation (they sequence on their own terms).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable

from .history import SolveResult
from .mixed_problem import MixedProblem
from .newton import solve_newton
from .newton_options import NewtonOptions
from .scene import Numerics, Scene
from .transfer import interpolate_state

#: Refinement from which a run without an error bar still solves its companions as its start:
#: at refinement 8 the chain takes 0.57-0.63x (silo: 5.3 s against 9.2 s in the bench) and 0.66x
#: (hopper) of the single solve; below, a run takes a few seconds either way (2 ranks).
SEQUENCE_FROM = 8
#: In 3D, the number of cells from which a run without an error bar starts from its companions
#: (each 8x smaller): the centric circular silo of 4608 cells (139k unknowns) took 156 s against
#: 218 s from scratch (6 steps on its mesh against 11, the companions 37 s; 2 ranks, the same
#: discharge to 8 digits); at 832 cells (refinement 1) a run takes 16 s either way.
SEQUENCE_FROM_CELLS_3D = 3000
#: Cells from which a sequenced chain's coarsest companion is itself started from a coarser
#: mesh (counts halved again; plane and axisymmetric): the silo's quartered mesh of refinement
#: 16 (2080 cells) took 3.3-3.5 s from scratch and 2.0-2.1 s with its own halved mesh first,
#: that of refinement 26 (5610 cells) 9.8-11.6 s and 6.0-7.1 s; the same discharge to 10 digits
#: (2 ranks). In 3D, SEQUENCE_FROM_CELLS_3D.
COARSER_FROM_CELLS = 2000
#: Step limit of a sequenced default solve (4-11 measured at refinement 2-26); past it the solve
#: from scratch follows.
STEPS = 30


def sequenced(scene: Scene) -> bool:
    """Whether the default (cell-mean Newton) solve of the scene starts from a coarser mesh."""
    num = scene.numerics
    return (
        num.solver == "newton"
        and num.viscosity == "cell"
        and num.continuation == "off"
        and scene.wall_friction != "coulomb"
        and scene.bulk.uniqueness is None
        and (scene.wall is None or scene.wall.uniqueness is None)
    )


def worth_it(geometry) -> bool:
    """Whether a sequenced scene's run without an error bar is started from its companions."""
    if getattr(geometry, "GDIM", 2) == 3:
        return geometry.num_cells >= SEQUENCE_FROM_CELLS_3D
    return getattr(geometry, "refinement", 0) >= SEQUENCE_FROM


def starts_from_coarser(geometry) -> bool:
    """Whether a companion of a sequenced chain is itself started from a coarser mesh."""
    if getattr(geometry, "GDIM", 2) == 3:
        return geometry.num_cells >= SEQUENCE_FROM_CELLS_3D
    return geometry.num_cells >= COARSER_FROM_CELLS


def warm_options(num: Numerics) -> NewtonOptions:
    """The Newton options of a sequenced solve: exact (u, p) steps from the first point on.

    Their line search takes the step length of least residual: on the silo chain to r = 16, 7
    steps on the fine mesh instead of 13 with the longest decreasing length.
    """
    return dataclasses.replace(num.newton, switch=sys.float_info.max, line_search="best")


def solve_from(
    problem: MixedProblem,
    start: MixedProblem,
    num: Numerics,
    options: NewtonOptions,
    scratch: Callable[[], SolveResult],
    steps: int = STEPS,
) -> SolveResult:
    """Solve ``problem`` from the interpolated state of ``start`` (collective).

    Args:
        problem: the problem to solve (its fields hold the result).
        start: a solved problem on a coarser mesh of the same domain.
        num: the scene's numerics (tolerances, step limit).
        options: the Newton options of the warm-started solve.
        scratch: the solve from scratch, run if the warm-started one does not converge.
        steps: step limit of the warm-started solve.

    Returns:
        One record: the warm-started steps, then those from scratch if it came to that.
    """
    interpolate_state(start, problem)
    first = solve_newton(problem, None, num.rtol, num.atol, min(num.max_iterations, steps), options)
    origin = f"from the interpolated solution of a coarser mesh ({start.tagged.num_cells} cells)"
    if first.converged:
        first.reason += f" ({origin})"
        return first
    problem.w.x.array[:] = 0.0
    problem.w.x.scatter_forward()
    abandoned = first.reason
    first.extend(scratch())
    first.reason += f"; the start {origin} was abandoned: {abandoned}"
    return first
