"""The law at the quadrature points instead of one viscosity per cell (no eq. 52 mean).

The residual is the mixed form of :mod:`silo_dolfinx.forms.mixed` with mu the law itself,
evaluated wherever the form is integrated (3x3 points for the deviatoric term, the reduced 2x2
points for the continuity row), one law per material group. It is solved by Newton's method
(PETSc SNES ``newtonls`` with a backtracking line search, exact Jacobian by UFL, MUMPS) started
from the converged cell-mean solution of the default solver, which is close: the pointwise
solve then needs a few Newton steps. The output fields ``mu`` hold the cell means of the law
for display; the stress uses the law at the points. Units: m, kPa, s.
"""

from __future__ import annotations

import logging
import math
import time

from petsc4py import PETSc

import dolfinx.fem.petsc
import ufl
from dolfinx import fem

from .continuation import solve_cell_mean
from .errors import SolverError
from .finite import all_finite
from .history import Iteration, SolveResult, Stop
from .mixed_problem import MixedProblem
from .scene import Numerics, stop_tolerance
from .transfer import interpolate_state

logger = logging.getLogger(__name__)


def law_at_points(problem: MixedProblem) -> ufl.core.expr.Expr:
    """The scene's law as one UFL expression in the state, per material group (kPa s).

    With a wall layer, a DG0 indicator of its cells switches between the two materials.
    """
    values = [g.mu if g.mu is not None else g.material.bounds[0] for g in problem.law.groups]
    if len(values) == 1:
        return ufl.as_ufl(values[0])
    wall = fem.Function(problem.mu.function_space, name="wall_layer")
    cells = problem.law.groups[1].cells
    wall.x.array[wall.function_space.dofmap.list[cells, 0]] = 1.0
    wall.x.scatter_forward()
    return (1 - wall) * values[0] + wall * values[1]


def solve_pointwise(
    problem: MixedProblem, numerics: Numerics, start: MixedProblem | None = None
) -> SolveResult:
    """Solve with the law at the quadrature points (collective).

    Args:
        problem: the mixed problem (its cell mean gives the starting point).
        numerics: mu0, rtol, atol, max_iterations and the Newton options of the start.
        start: a solved problem on a coarser mesh of the same domain (grid sequencing): the
            Newton solve starts from its interpolated state instead of the cell-mean solution
            (:mod:`silo_dolfinx.transfer`). If that solve does not converge, the cell-mean
            start is used after all, and the record says so.

    Returns:
        One record: the start's steps, then the pointwise Newton steps (method
        ``pointwise``); ``stop`` and ``reason`` are those of the pointwise solve.
    """
    num = numerics
    note = ""
    if start is not None:
        cells = start.tagged.num_cells
        interpolate_state(start, problem)
        record = SolveResult("newton, pointwise viscosity")
        origin = f"from the interpolated solution of a coarser mesh ({cells} cells)"
        try:
            if _pointwise_newton(problem, num, record, origin):
                return record
            note = f"; the start from a coarser mesh was abandoned: {record.reason}"
        except SolverError as exc:
            note = f"; the start from a coarser mesh was abandoned: {exc}"
        if problem.comm.rank == 0:
            logger.info("pointwise: %s, starting again from the cell-mean solution", note[2:])
    record = solve_cell_mean(problem, num)
    if record.converged:
        origin = "from the cell-mean solution"
    else:  # the pointwise problem is often the better behaved: go on from where it stopped
        origin = f"from the cell-mean state after {record.iterations} steps ({record.stop.value})"
    _pointwise_newton(problem, num, record, origin)
    record.reason += note
    return record


def _pointwise_newton(
    problem: MixedProblem, num: Numerics, record: SolveResult, origin: str
) -> bool:
    """Newton's method on the pointwise residual from the current state; True if converged.

    Appends the steps to ``record`` and finishes it. Raises SolverError on a state that is
    not finite.
    """
    comm = problem.comm
    begin = time.perf_counter()
    mu = law_at_points(problem)
    F = problem.residual_form(mu)
    f = problem.load_norm
    nonlinear = dolfinx.fem.petsc.NonlinearProblem(
        F,
        problem.w,
        bcs=problem.bcs,
        petsc_options_prefix="silo_pointwise_",
        petsc_options={
            "snes_type": "newtonls",
            "snes_linesearch_type": "bt",
            "snes_rtol": 0.0,
            "snes_atol": stop_tolerance(num.rtol, num.atol, f) * f,
            "snes_stol": 0.0,
            "snes_max_it": 50,
            "ksp_type": "preonly",
            "pc_type": "lu",
            "pc_factor_mat_solver_type": "mumps",
        },
    )
    snes = nonlinear.solver
    snes.setMonitor(_monitor(record, comm, f))
    nonlinear.solve()
    reason = snes.getConvergedReason()
    its = snes.getIterationNumber()
    residual = snes.getFunctionNorm() / f
    if not all_finite(comm, problem.w.x.array):
        raise SolverError(
            f"NaN caught: the pointwise Newton solve (PETSc SNES reason {reason}, {its} steps) "
            "left a state that is not finite"
        )
    problem.viscosity_ufl = mu
    problem.w.x.scatter_forward()
    problem.finalise_fields()
    record.linear_solves += its
    record.wall_time_s += time.perf_counter() - begin
    record.solver = "newton, pointwise viscosity"
    if reason > 0 and math.isfinite(residual):
        record.finish(
            Stop.CONVERGED,
            f"pointwise: true residual {residual:.3e} <= rtol "
            f"{num.rtol:g} after {its} Newton steps {origin}",
        )
        return True
    limit = reason == PETSc.SNES.ConvergedReason.DIVERGED_MAX_IT
    stop = Stop.ITERATION_LIMIT if limit else Stop.DIVERGED
    record.finish(
        stop,
        f"pointwise Newton stopped: PETSc SNES reason {reason} after {its} "
        f"steps at residual {residual:.3e} ({origin})",
    )
    return False


def _monitor(record: SolveResult, comm, f: float):
    """A SNES monitor appending each pointwise Newton step to ``record`` (and the log)."""
    tic = [time.perf_counter()]
    offset = record.iterations

    def monitor(_snes, its, fnorm):
        if its == 0 and offset > 0:  # the start is the last step of the record already
            return
        record.history.append(
            Iteration(
                offset + its,
                math.nan,  # change and viscosity range: not evaluated inside SNES
                fnorm / f,
                math.nan,
                math.nan,
                time.perf_counter() - tic[0],
                "pointwise" if its else "interpolated",
                math.inf,
                record.linear_solves + its,
            )
        )
        tic[0] = time.perf_counter()
        if comm.rank == 0:
            logger.info("pointwise %3d  residual %.3e", offset + its, fnorm / f)

    return monitor
