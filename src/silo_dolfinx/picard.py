"""Direct (Picard) iteration of the paper (Sec. 4.5): solve with frozen mu, update mu, repeat.

Stops on the paper's criterion ||a_k - a_{k-1}|| / ||a_k|| <= epsilon, and logs each iteration's
true nonlinear residual ||K(mu(a_k)) a_k - f|| / ||f|| beside it.
"""

from __future__ import annotations

import logging
import math
import time

from mpi4py import MPI

import numpy as np

from .errors import SolverError
from .finite import all_finite
from .history import PROGRESS_HEADER, Iteration, SolveResult, Stop
from .penalty_problem import PenaltyProblem

logger = logging.getLogger(__name__)

#: Picard stops as stalled when the best true residual has not halved in this many iterations.
STALL_WINDOW = 300


def solve_picard(
    problem: PenaltyProblem,
    epsilon: float,
    max_iterations: int,
    mu0: float,
    rtol: float = 0.0,
) -> SolveResult:
    """Picard iteration from a uniform viscosity mu0 (kPa s).

    Args:
        problem: the discrete problem; its fields hold the result on return.
        epsilon: tolerance on the relative change of the velocity vector.
        max_iterations: iteration limit; reaching it returns converged = False with the reason.
        mu0: initial viscosity, kPa s.
        rtol: also stop when the true relative residual is <= rtol (0: the paper's criterion
            alone).

    Raises:
        SolverError: if the velocity or the viscosity becomes NaN or Inf (on every rank).
    """
    comm = problem.comm
    start = time.perf_counter()
    if comm.rank == 0:
        logger.info(PROGRESS_HEADER)
    u = problem.u.x.petsc_vec
    previous = u.duplicate()
    previous.set(0.0)
    problem.set_viscosity(mu0)
    problem.assemble()
    result = SolveResult(solver="picard")
    best = [math.inf]
    for k in range(1, max_iterations + 1):
        tic = time.perf_counter()
        problem.solve()
        unorm = u.norm()
        if not math.isfinite(unorm):
            raise SolverError(f"velocity is NaN/Inf after linear solve {k} (Picard)")
        previous.axpy(-1.0, u)  # previous <- previous - u
        change = previous.norm() / unorm if unorm > 0 else 0.0
        u.copy(previous)
        problem.update_pressure()  # eq. 46 with the alpha_e of this solve
        problem.update_viscosity()
        mu = problem.mu.x.array
        if not all_finite(problem.comm, mu):
            raise SolverError(f"viscosity is NaN/Inf after iteration {k} (Picard)")
        problem.assemble()
        residual = problem.relative_residual()
        _record(result, comm, k, change, residual, mu, tic)
        if change <= epsilon:
            result.finish(
                Stop.CONVERGED, f"relative velocity change {change:.3e} <= epsilon {epsilon:g}"
            )
            break
        if residual <= rtol:
            result.finish(Stop.CONVERGED, f"true residual {residual:.3e} <= rtol {rtol:g}")
            break
        best.append(min(best[-1], residual))
        if len(best) > STALL_WINDOW and best[-1] > 0.5 * best[-1 - STALL_WINDOW]:
            result.finish(
                Stop.STALLED,
                f"stalled at residual {best[-1]:.3e}: no halving in the last "
                f"{STALL_WINDOW} iterations",
            )
            break
    if result.stop is None:
        result.finish(
            Stop.ITERATION_LIMIT,
            f"iteration limit {max_iterations} reached with relative velocity change "
            f"{result.history[-1].change:.3e} > epsilon {epsilon:g}",
        )
    result.wall_time_s = time.perf_counter() - start
    result.linear_solves = result.iterations
    previous.destroy()
    return result


def _record(result: SolveResult, comm, k: int, change: float, residual: float, mu, tic) -> None:
    """Append iteration k to the history and log it (rank 0); the viscosity range is global."""
    mu_lo = comm.allreduce(float(np.min(mu, initial=np.inf)), op=MPI.MIN)
    mu_hi = comm.allreduce(float(np.max(mu, initial=-np.inf)), op=MPI.MAX)
    it = Iteration(k, change, residual, mu_lo, mu_hi, time.perf_counter() - tic, linear_solves=k)
    result.history.append(it)
    if comm.rank == 0:
        logger.info(
            "picard %3d  change %.3e  residual %.3e  mu [%.3g, %.3g] kPa s  %.3f s",
            k,
            change,
            residual,
            mu_lo,
            mu_hi,
            it.seconds,
        )
