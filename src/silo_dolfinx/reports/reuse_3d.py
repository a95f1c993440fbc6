"""Keeping the factorisation in 3D: the circular silo solved with and without it, side by side.

[3d] (#25) item 3. In 3D a MUMPS factorisation costs tens to hundreds of back-substitutions
(docs/bench/bench_3d.md), so the exact (u, p) Newton steps are solved by GMRES on the last
factorisation (``NewtonOptions.reuse_factorisation``, :meth:`LinearSolver.solve_reusing`).
This module runs the centric circular silo (the hopper case's cone in hexahedra, counts 3 r
across and 4 r up the cone, Q2 x P1disc) as the command line solves it without an error bar,
from its companions, in three variants:

- ``new``: a new exact factorisation for every Newton step (``--newton-reuse-factorisation
  off --factorisation exact``);
- ``kept``: the factorisation kept while GMRES on it converges (``--factorisation exact``);
- ``kept_blr``: the same on MUMPS block low-rank factors (``--factorisation low-rank``, the
  3D default from 3000 cells; :data:`~silo_dolfinx.linear_solver.LOW_RANK`), an inexact
  factorisation under GMRES for every solve.

One measurement is one process group (``python -m silo_dolfinx.reports.reuse_3d`` under
``mpiexec``, launched by :func:`~silo_dolfinx.reports.bench_jobs.run_one`). Units: s, MB.
"""

from __future__ import annotations

import math
import sys
import time

from mpi4py import MPI
from petsc4py import PETSc

from ..cases import case_scene
from ..companions import run_with_error_bar
from ..errors import SolverError
from ..tables import markdown_table
from . import bench_jobs
from .bench import lu_events

#: The variants, by label: scene parameters.
VARIANTS = {
    "new": dict(newton_reuse_factorisation="off", factorisation="exact"),
    "kept": dict(newton_reuse_factorisation="on", factorisation="exact"),
    "kept_blr": dict(newton_reuse_factorisation="on", factorisation="low-rank"),
}


def measure(level: int, comm: MPI.Comm, variant: str = "kept") -> dict:
    """One sequenced run of the circular silo at count factor ``level`` (collective)."""
    PETSc.Log.begin()
    before = lu_events()
    scene = case_scene(
        "hopper", kinematics="3d", n_across=3 * level, n_hopper=4 * level, **VARIANTS[variant]
    )
    row = dict(level=level, variant=variant, ranks=comm.size)
    tic = time.perf_counter()
    try:
        result = run_with_error_bar(scene, comm, "off")
    except SolverError as exc:
        return {**row, "converged": False, "reason": str(exc)}
    total = comm.allreduce(time.perf_counter() - tic, op=MPI.MAX)
    after = lu_events()
    history = result.solve.history
    companions = (result.error_bar or {}).get("companion_seconds", 0.0)
    peak = bench_jobs.peak_mb()
    row.update(
        ndofs=result.problem.ndofs_total,
        converged=result.solve.converged,
        steps=result.solve.iterations,
        factorisations=comm.allreduce(after["numeric"][1] - before["numeric"][1], op=MPI.MAX),
        numeric_s=comm.allreduce(after["numeric"][0] - before["numeric"][0], op=MPI.MAX),
        gmres=";".join(str(it.krylov) for it in history if it.method == "newton-w"),
        total_s=total,
        companion_s=comm.allreduce(companions, op=MPI.MAX),
        peak_mb=max(comm.allgather(peak)),
        **{f"qoi_{k}": v for k, v in result.qoi.items()},
    )
    return row


#: What each variant is, for the report.
VARIANT_TEXT = {
    "new": "a new exact factorisation for every Newton step (`--newton-reuse-factorisation off "
    "--factorisation exact`)",
    "kept": "the exact factorisation kept while GMRES on it converges (`--factorisation exact`)",
    "kept_blr": "the same with MUMPS block low-rank factors (`--factorisation low-rank`, the 3D "
    "default from 3000 cells), under GMRES for every solve",
}


def projection(rows: list[dict], variant: str, unknowns: float = 1e6) -> str | None:
    """Time and memory of ``variant`` at ``unknowns``, from its two largest levels.

    The time is that of a Newton step on the run's mesh (the step counts differ between
    levels), projected with its measured exponent and multiplied by the two levels' steps;
    the peak memory with its own exponent, twice the largest rank.
    """
    ok = sorted(
        (
            r
            for r in rows
            if r.get("variant") == variant and r.get("converged") and r.get("ranks", 2) == 2
        ),
        key=lambda r: r["ndofs"],
    )
    if len(ok) < 2 or ok[-1]["ndofs"] <= ok[-2]["ndofs"]:
        return None
    a, b = ok[-2], ok[-1]

    def per_step(r):
        return (r["total_s"] - r["companion_s"]) / r["steps"]

    span = math.log(b["ndofs"] / a["ndofs"])
    k_step = math.log(per_step(b) / per_step(a)) / span
    k_mem = math.log(b["peak_mb"] / a["peak_mb"]) / span
    grow = unknowns / b["ndofs"]
    step = per_step(b) * grow**k_step
    fewest, most = sorted((a["steps"], b["steps"]))
    minutes = f"{fewest * step / 60:.0f}" + (f"-{most * step / 60:.0f}" if most > fewest else "")
    steps = f"{fewest}" + (f"-{most}" if most > fewest else "")
    return (
        f"`{variant}` from {a['ndofs']} and {b['ndofs']} unknowns: a Newton step on the run's "
        f"mesh ~ N^{k_step:.2f}, peak memory ~ N^{k_mem:.2f}; at {unknowns:.3g} unknowns "
        f"{step:.0f} s a step, {minutes} min at the {steps} steps of those levels (companions "
        "aside), and "
        f"{2 * b['peak_mb'] * grow**k_mem / 1e3:.0f} GB over the 2 ranks (twice the largest "
        "rank; the exponents measured between two levels, assumed beyond them)."
    )


def report(rows: list[dict]) -> str:
    """The markdown report of the rows of every level and variant."""
    lines = [
        "# Keeping the factorisation in 3D (`scripts/bench_reuse_3d.py`)",
        "",
        "[3d] (#25) item 3. In 3D a MUMPS factorisation costs tens to hundreds of "
        "back-substitutions ([bench_3d.md](bench_3d.md)), so the exact (u, p) Newton steps are "
        "solved by GMRES on the last factorisation (`--newton-reuse-factorisation`, default "
        "auto: on in 3D; a new factorisation once GMRES needs more than 40 iterations, or "
        "after a step that took more than 20). The centric circular silo (the hopper case's "
        "cone in hexahedra, counts 3 r across and 4 r up the cone, Q2 x P1disc, "
        "`silo_dolfinx.reports.reuse_3d`) as the command line solves it without an error bar "
        "(from 3000 cells started from its solved companions), in three variants:",
        "",
        *[f"- `{name}`: {text};" for name, text in VARIANT_TEXT.items()],
        "",
        "Each row is its own `mpiexec -n 2` job on this 2-core machine, the variants of a level "
        "one after the other, so that their ratios do not carry the machine's drift. *Fine s*: "
        "the run's mesh (the total less its companions); *factorisations*: numeric LU "
        "factorisations of the whole run, companions included; *GMRES*: iterations of each "
        "exact Newton step on kept factors (0: factorised); *peak MB*: the largest rank's "
        "resident maximum; *discharge difference*: relative, against `new`.",
        "",
    ]
    table, by_level = [], {}
    for row in rows:
        key = (row["level"], row.get("ranks", 2))
        by_level.setdefault(key, {})[row["variant"]] = row
    for (lvl, ranks), runs in sorted(by_level.items()):
        level = lvl if ranks == 2 else f"{lvl} ({ranks} rank{'s' if ranks > 1 else ''})"
        ref = runs.get("new")
        for name in VARIANTS:
            row = runs.get(name)
            if row is None:
                continue
            if not row.get("converged"):
                table.append([level, name, "-", "-", "-", "-", "-", "-", "-", "-", row["reason"]])
                continue
            fine = row["total_s"] - row["companion_s"]
            ratio = diff = "-"
            if ref and ref.get("converged"):
                ratio = f"{row['total_s'] / ref['total_s']:.2f}"
                q, q0 = row["qoi_discharge"], ref["qoi_discharge"]
                diff = f"{abs(q - q0) / abs(q0):.1e}"
            table.append(
                [
                    level,
                    name,
                    row["ndofs"],
                    row["steps"],
                    row["factorisations"],
                    str(row["gmres"]).replace(";", ", "),
                    f"{fine:.1f}",
                    f"{row['total_s']:.1f}",
                    ratio,
                    f"{row['peak_mb']:.0f}",
                    diff,
                ]
            )
    lines += markdown_table(
        [
            "level",
            "variant",
            "unknowns",
            "steps",
            "factorisations",
            "GMRES",
            "fine s",
            "total s",
            "ratio to new",
            "peak MB",
            "discharge difference",
        ],
        table,
    )
    found = [p for p in (projection(rows, v) for v in VARIANTS) if p]
    if found:
        lines += ["", "## Projected to 1M unknowns", "", *[f"- {p}" for p in found]]
        lines += [
            "- [3d] item 3 asks for 1M unknowns in < 15 min on 2 ranks with a peak below 12 GB:"
            " the projected time is to be read against the first, the memory against the second."
        ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """Worker: one measurement, its row written as JSON by rank 0."""
    return bench_jobs.worker_main(measure, "one reuse measurement (run under mpiexec)", argv)


if __name__ == "__main__":
    sys.exit(main())
