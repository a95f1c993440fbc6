"""The 3D solvers' memory per unknown and time against MUMPS ([3d], #25 item 3).

Item 3 asks for the memory per unknown of the iterative solver reported against MUMPS. On the
3D circular silo (:data:`~silo_dolfinx.reports.krylov.CIRCULAR`), the Picard system at mu0 is
solved once per (level, solver), each its own process group (``python -m
silo_dolfinx.reports.krylov_memory`` under ``mpiexec``, launched by
:func:`~silo_dolfinx.reports.bench_jobs.run_one`), so that the peak resident memory is that
solver's alone; the rows are fitted and projected to 1M unknowns. Units: MB, s.
"""

from __future__ import annotations

import math
import sys
import time

from mpi4py import MPI

from ..linear_solver import FIELD_SPLIT_INNER_CG
from ..mixed_problem import MixedProblem
from ..simulation import build_mesh
from ..tables import markdown_table
from . import bench_jobs
from .krylov import CIRCULAR, scene_at

#: The linear solvers whose memory is compared (scene overrides), by label: MUMPS LU, MUMPS
#: block low-rank factors under GMRES (the 3D default), the field split with no factorisation
#: of the velocity (:data:`~silo_dolfinx.linear_solver.FIELD_SPLIT_INNER_CG`).
MEMORY_SOLVERS = {
    "lu": dict(factorisation="exact"),
    "low_rank": dict(factorisation="low-rank"),
    "inner_cg": dict(petsc_options=FIELD_SPLIT_INNER_CG),
}


def assemble_from_zero(pb: MixedProblem) -> None:
    """The Picard system at the problem's viscosity, from a zero state: ``pb.A``, ``pb.R``."""
    zero = pb.w.x.petsc_vec.duplicate()
    zero.set(0.0)
    pb.assemble_residual(zero, pb.R)
    pb.assemble_operators()
    zero.destroy()


def solve_assembled(pb: MixedProblem) -> tuple[float, float]:
    """``pb.step`` <- A^-1 R with the problem's linear solver (minus the solution from zero).

    Returns:
        The linear system's relative residual ||A s - R|| / ||R|| (collective) and the
        solve's seconds on this rank.
    """
    tic = time.perf_counter()
    pb.linear.solve(pb.R, pb.step)
    seconds = time.perf_counter() - tic
    check = pb.R.duplicate()
    pb.A.mult(pb.step, check)
    check.axpy(-1.0, pb.R)
    residual = check.norm() / pb.R.norm()
    check.destroy()
    return residual, seconds


def measure_memory(level: int, comm: MPI.Comm, solver: str = "lu") -> dict:
    """Peak memory and time of one solve of the 3D circular silo's Picard system at mu0.

    One process group per (level, solver), so the peak is that solver's alone (collective).
    ``before_mb``: the peak after the mesh, forms and assembled matrices, summed over the
    ranks; ``peak_mb`` after the solve; ``residual`` the linear system's relative residual.
    MB; s.
    """
    scene = scene_at(CIRCULAR, level, pressure_element="p1", **MEMORY_SOLVERS[solver])
    pb = MixedProblem(build_mesh(scene, comm), scene)
    pb.set_viscosity(scene.numerics.mu0)
    assemble_from_zero(pb)  # the matrices' pages resident before the solver's are counted
    before = comm.allreduce(bench_jobs.peak_mb(), op=MPI.SUM)
    residual, local_s = solve_assembled(pb)
    seconds = comm.allreduce(local_s, op=MPI.MAX)
    return dict(
        case=CIRCULAR,
        refinement=level,
        ranks=comm.size,
        solver=solver,
        ndofs=pb.ndofs_total,
        iterations=pb.linear.ksp.getIterationNumber(),
        seconds=seconds,
        residual=residual,
        before_mb=before,
        peak_mb=comm.allreduce(bench_jobs.peak_mb(), op=MPI.SUM),
        largest_rank_mb=comm.allreduce(bench_jobs.peak_mb(), op=MPI.MAX),
    )


def memory_fits(rows: list[dict]) -> dict[str, dict]:
    """Per solver, time ~ N^k_t and peak memory ~ base + N^k_m between its two largest rows.

    ``base`` is the fixed memory (interpreter, libraries, compiled forms): the smallest row's
    peak before its solve, the same for every solver. Returns per solver label ``k_time``,
    ``k_memory``, the largest row's ``ndofs`` and the values at 1e6 unknowns (``seconds_1m``,
    ``peak_gb_1m``, all ranks), and ``base_mb``; solvers with fewer than two rows are left out.
    """
    fits = {}
    base = min(rows, key=lambda r: r["ndofs"])["before_mb"] if rows else 0.0
    for solver in MEMORY_SOLVERS:
        mine = sorted((r for r in rows if r["solver"] == solver), key=lambda r: r["ndofs"])
        if len(mine) < 2 or mine[-2]["peak_mb"] <= base:
            continue
        a, b = mine[-2], mine[-1]
        ratio = math.log(b["ndofs"] / a["ndofs"])
        k_t = math.log(b["seconds"] / a["seconds"]) / ratio
        k_m = math.log((b["peak_mb"] - base) / (a["peak_mb"] - base)) / ratio
        scale = 1e6 / b["ndofs"]
        fits[solver] = dict(
            k_time=k_t,
            k_memory=k_m,
            ndofs=b["ndofs"],
            base_mb=base,
            seconds_1m=b["seconds"] * scale**k_t,
            peak_gb_1m=(base + (b["peak_mb"] - base) * scale**k_m) / 1024.0,
        )
    return fits


def report(rows: list[dict]) -> str:
    """The memory section of docs/bench/krylov.md (it follows :func:`krylov.report`'s text)."""
    if not rows:
        return ""
    lines = [
        "",
        "## Memory per unknown: the field split against MUMPS (3D)",
        "",
        f"`{CIRCULAR}`, the Picard system at mu0 solved once, one `mpiexec` job (2 ranks) per row:"
        " `lu` MUMPS LU, `low_rank` MUMPS block low-rank factors under GMRES (the 3D scenes'"
        " default), `inner_cg` the 1/mu-mass Schur split whose velocity block is solved by CG"
        " with GAMG to 1e-8 (no factorisation of the velocity). Peak: the resident maximum"
        " summed over the ranks; the solve's share is the peak above the one before it (mesh,"
        " forms, matrices).",
        "",
    ]
    table = []
    for r in sorted(rows, key=lambda r: (r["ndofs"], list(MEMORY_SOLVERS).index(r["solver"]))):
        kb = 1024.0 / r["ndofs"]
        table.append(
            [
                r["ndofs"],
                f"`{r['solver']}`",
                r["iterations"],
                f"{r['seconds']:.1f}",
                f"{r['peak_mb']:.0f}",
                f"{r['peak_mb'] * kb:.1f}",
                f"{(r['peak_mb'] - r['before_mb']) * kb:.1f}",
            ]
        )
    head = ["unknowns", "solver", "iterations", "s", "peak MB", "kB per unknown", "of it the solve"]
    lines += markdown_table(head, table)
    fits = memory_fits(rows)
    if fits:
        base = next(iter(fits.values()))["base_mb"]
        lines += [
            "",
            f"Between each solver's two largest rows, assumed beyond them (peak above the fixed"
            f" {base:.0f} MB of the smallest run before its solve: interpreter, libraries,"
            " forms):",
            "",
        ]
        for solver, f in fits.items():
            lines.append(
                f"- `{solver}`: one solve ~ N^{f['k_time']:.2f}, peak ~ base +"
                f" N^{f['k_memory']:.2f}; at 1e6 unknowns {f['seconds_1m']:.0f} s a solve and"
                f" {f['peak_gb_1m']:.1f} GB"
                f" (from {f['ndofs']} unknowns)."
            )
        lines += [
            "",
            "[3d] item 3 asks for 1M unknowns converged in < 15 min on 2 ranks with a peak below"
            " 12 GB; a run needs one such solve per Newton step (5-8 in 3D, docs/bench/"
            "reuse_3d.md), each on the Newton matrix, which is not symmetric (so GMRES, not CG,"
            " on its velocity block).",
        ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """Worker: one memory measurement, its row written as JSON by rank 0."""
    return bench_jobs.worker_main(measure_memory, "one memory measurement (under mpiexec)", argv)


if __name__ == "__main__":
    sys.exit(main())
