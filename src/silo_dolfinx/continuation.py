"""Continuation in the viscosity floor: the solve of a law whose flow turns inviscid at an outlet.

With the mu(I) law the viscosity mu(I) p / gdot vanishes with the pressure at a free outlet:
there the floor mu_min is the material's only viscosity, and the free-falling jet above the
orifice is a flow at a Reynolds number of order rho sqrt(g D) D / mu_min (~1e4 for glass beads
at the default floor). Newton's method from a uniform viscosity does not reach such a flow
reliably (measured: stalls in a third of the flat-silo runs at refinement 2). The continuation
solves it first with a floor START_FLOOR at which the outlet flow is viscous, then lowers the
floor by RATIO per stage to the scene's, each stage a warm-started solve of the default solver
from the state of the one before (:func:`silo_dolfinx.newton.solve_newton` with ``mu0=None``);
intermediate stages stop at STAGE_RTOL. A stage that fails is retried from the last converged
state with the square root of the ratio. The floor lives in the laws' compiled Constants, so no
form is compiled again. Units: kPa s.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from mpi4py import MPI

import numpy as np

from . import sequencing
from .boundary import START_SLIP
from .history import SolveResult
from .mixed_problem import MixedProblem
from .newton import solve_newton
from .scene import Numerics

logger = logging.getLogger(__name__)

#: Viscosity floor of the first stage, kPa s: the flat silo's outlet flow is viscous there.
START_FLOOR = 0.1
#: Ratio between the floors of two stages (two decades: 3 stages from 0.1 to 1e-5 kPa s).
RATIO = 100.0
#: Relative residual at which an intermediate stage stops.
STAGE_RTOL = 1e-4
#: Smallest ratio between two stages before the continuation gives up.
MIN_RATIO = 1.5
#: The ratio between two stages of the slip continuation (from boundary.START_SLIP, m/s).
SLIP_RATIO = math.sqrt(10.0)
#: The automatic slip velocity as a share of the flow's largest velocity component: the wall's
#: ratio is within 1 % of tan(phi_w) where it slides faster than 0.7 % of that velocity.
SLIP_SHARE = 1e-3
#: Step limit of a warm-started stage: one that has not converged by then is retried with a
#: smaller ratio (a converging stage took 3-15 steps in the flat-silo runs).
STAGE_STEPS = 25


def scene_floor(problem: MixedProblem) -> float:
    """The smallest viscosity floor mu_min of the problem's laws, kPa s (inf: no floor)."""
    floors = [g.material.guards.mu_min for g in problem.law.groups if g.constants is not None]
    return min(floors, default=math.inf)


def set_floor(problem: MixedProblem, value: float) -> None:
    """Scale the floors of the problem's laws (compiled Constants) so the smallest is value."""
    factor = value / scene_floor(problem)
    for g in problem.law.groups:
        if g.constants is not None:
            g.constants.mu_min.value = g.material.guards.mu_min * factor


def solve_cell_mean(
    problem: MixedProblem, num: Numerics, start: MixedProblem | None = None
) -> SolveResult:
    """The default (cell-mean) solve of the scene's numerics: continued in the floor or not.

    ``start``, a solved problem on a coarser mesh of the same domain, replaces the start from
    mu0 (grid sequencing, :mod:`silo_dolfinx.sequencing`) where the scene allows it: with the
    floor continuation one warm-started solve at the scene's floor replaces the continuation;
    without it, exact Newton steps from the interpolated state. A sequenced start that does not
    converge is followed by the solve from scratch, and the record says so.
    """
    if not (num.continuation == "floor" and scene_floor(problem) < START_FLOOR):
        if slip_of(problem) <= START_SLIP:  # a Coulomb wall
            return solve_continued(problem, num, SLIP)

        def scratch() -> SolveResult:
            return solve_newton(
                problem, num.mu0, num.rtol, num.atol, num.max_iterations, num.newton
            )

        if start is None or not sequencing.sequenced(problem.scene):
            return scratch()
        return sequencing.solve_from(problem, start, num, sequencing.warm_options(num), scratch)
    if start is None:
        return solve_continued(problem, num)
    steps = min(num.max_iterations, 2 * STAGE_STEPS)  # 9-31 measured from a converged start
    return sequencing.solve_from(
        problem, start, num, num.newton, lambda: solve_continued(problem, num), steps
    )


@dataclass(frozen=True)
class Parameter:
    """A parameter a continuation lowers stage by stage to the scene's value.

    Attributes:
        name: its name in the record (``floor``, ``slip``).
        unit: its unit.
        start: the value of the first stage (if the scene's is below it).
        ratio: the ratio between two stages.
        value: the scene's value of a problem.
        set: sets the value in the problem's compiled Constants.
    """

    name: str
    unit: str
    start: float
    ratio: float
    value: Callable[[MixedProblem], float]
    set: Callable[[MixedProblem, float], None]
    adaptive: bool = False


def slip_of(problem: MixedProblem) -> float:
    """The slip velocity the Coulomb wall is solved with, m/s (inf: no Coulomb wall).

    The scene's ``slip_velocity``, or (None, auto) SLIP_SHARE of the largest velocity component
    of the current state: known once the first stage of the continuation is solved (collective).
    """
    if problem.slip_constant is None:
        return math.inf
    if problem.scene.slip_velocity is not None:
        return problem.scene.slip_velocity
    speed = problem.comm.allreduce(
        float(np.abs(problem.w.x.array[problem.velocity_dofs]).max(initial=0.0)), op=MPI.MAX
    )
    return SLIP_SHARE * speed if speed > 0 else START_SLIP


def set_slip(problem: MixedProblem, value: float) -> None:
    """Set the Coulomb wall's slip velocity (a compiled Constant), m/s."""
    problem.slip_constant.value = value


#: The viscosity floor (the mu(I) law's outlet flow).
FLOOR = Parameter("floor", "kPa s", START_FLOOR, RATIO, scene_floor, set_floor)
#: The Coulomb wall's slip velocity: a wall where the material nearly sticks (phi_w close to
#: phi) is reached from a smoother slip law (measured: silo r = 8, phi_w = 33 deg, 1e-3 m/s
#: direct diverges; 0.01 -> 0.003 -> 0.001 m/s converges in 30 + 9 + 8 steps).
SLIP = Parameter("slip", "m/s", START_SLIP, SLIP_RATIO, slip_of, set_slip, adaptive=True)


def solve_continued(
    problem: MixedProblem, num: Numerics, parameter: Parameter = FLOOR
) -> SolveResult:
    """The default solver, continued in a parameter from its start to the scene's (collective).

    Returns one record of all stages; its stop and reason are those of the last stage, with
    the values the continuation went through (and where it stopped, if it did).
    """
    par = parameter
    target = par.value(problem)
    value = max(par.start, target)
    par.set(problem, value)
    record = _stage(problem, num, num.mu0, value, 0.0 if par.adaptive else target)
    if par.adaptive and record.converged:  # the target from the first stage's flow
        target = min(value, par.value(problem))
        if target >= value:  # the first stage was the target: finish it to the tolerance
            record.extend(_stage(problem, num, None, value, target))
    stages, ratio, done = [value], par.ratio, value <= target
    failed = not record.converged
    saved = problem.w.x.array.copy()
    jump = par.adaptive  # straight to 10 x the target, then by the ratio
    while not (done or failed):
        nxt = max(target, min(value / ratio, 10 * target) if jump else value / ratio)
        jump = False
        par.set(problem, nxt)
        stage = _stage(problem, num, None, nxt, target)
        record.extend(stage)
        if stage.converged:
            value, saved, done = nxt, problem.w.x.array.copy(), nxt <= target
            stages.append(value)
            followed = par.value(problem) if done and par.adaptive else target
            if followed < target / 2:
                target, done = followed, False  # the flow sped up: follow it
            continue
        ratio = math.sqrt(ratio)
        problem.w.x.array[:] = saved
        problem.w.x.scatter_forward()
        failed = ratio < MIN_RATIO
        if problem.comm.rank == 0 and not failed:
            logger.info(
                "continuation: %s %.3g %s failed, ratio now %.3g", par.name, nxt, par.unit, ratio
            )
    done = done and record.converged
    par.set(problem, target)
    path = " -> ".join(f"{f:.3g}" for f in stages)
    if not done:
        record.reason += f"; the {par.name} continuation stopped at {value:.3g} {par.unit} ({path})"
        problem.finalise_fields()
    else:
        record.reason += f" ({par.name} continuation {path} {par.unit})"
    return record


def _stage(problem, num: Numerics, mu0, value: float, target: float) -> SolveResult:
    """One stage: the default solver at a value (from mu0, or warm from the state: None)."""
    rtol = num.rtol if value <= target else max(STAGE_RTOL, num.rtol)
    steps = num.max_iterations if mu0 is not None else min(num.max_iterations, STAGE_STEPS)
    return solve_newton(problem, mu0, rtol, num.atol, steps, num.newton)
