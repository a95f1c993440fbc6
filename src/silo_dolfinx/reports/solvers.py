"""Side-by-side solver measurements: Newton to 1e-8 and 1e-6 against the paper's Picard.

For the silo and the hopper at each refinement: pseudo-transient Newton to a true residual of 1e-8
and of 1e-6, and the paper's Picard iteration run on to 1e-6 (or until it stalls or reaches the
limit), timed in the same run; then the cases the paper could not converge.
"""

from __future__ import annotations

from mpi4py import MPI

from ..cases import case_scene
from ..simulation import run, run_row

COLUMNS = [
    "case",
    "refinement",
    "m",
    "solver",
    "rtol",
    "ndofs",
    "iterations",
    "linear_solves",
    "converged",
    "reason",
    "residual",
    "solve_time_s",
    "max_wall_stress_kPa",
    "discharge",
    "axis_velocity_outlet_m_s",
]


def measure(case, refinement, solver, rtol, max_iterations, **params):
    """Run one scene and return its CSV row."""
    scene = case_scene(
        case,
        refinement=refinement,
        solver=solver,
        rtol=rtol,
        epsilon=1e-300 if solver == "picard" else 0.01,
        max_iterations=max_iterations,
        **params,
    )
    r = run(scene, MPI.COMM_WORLD)
    return dict(
        case=case,
        refinement=refinement,
        m=scene.bulk.m,
        solver=solver,
        rtol=rtol,
        ndofs=r.problem.ndofs,
        solve_time_s=r.solve.wall_time_s,
        **run_row(r),
    )


def report(rows, size) -> str:
    """Markdown table of the measured targets."""
    lines = [
        f"# Solver targets (measured, {size} MPI rank(s))",
        "",
        "| case | ref | ndofs | Newton to 1e-8: solves / s / residual | Newton to 1e-6: "
        "solves / s | Picard to 1e-6: iterations / s / outcome | speed-up at 1e-6 |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    key = {(r["case"], r["refinement"], r["m"], r["solver"], r["rtol"]): r for r in rows}
    for (case, ref, m, solver, rtol), r in key.items():
        if solver != "newton" or rtol != 1e-8 or m not in (0.65, 1.5):
            continue
        n6, p6 = key[(case, ref, m, "newton", 1e-6)], key.get((case, ref, m, "picard", 1e-6))
        if p6 is None:
            continue
        outcome = "converged" if p6["converged"] else p6["reason"]
        speed = f"{p6['solve_time_s'] / n6['solve_time_s']:.1f}x" + (
            "" if p6["converged"] else " (Picard did not get there)"
        )
        lines.append(
            f"| {case} | {ref} | {r['ndofs']} | {r['linear_solves']} / {r['solve_time_s']:.2f} / "
            f"{r['residual']:.1e} | {n6['linear_solves']} / {n6['solve_time_s']:.2f} | "
            f"{p6['iterations']} / {p6['solve_time_s']:.2f} / {outcome} "
            f"(residual {p6['residual']:.1e}) | {speed} |"
        )
    lines += [
        "",
        "Cases the paper could not converge (Newton to 1e-8, refinement 1):",
        "",
        "| case | m | converged | solves | residual | reason |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        if r["m"] not in (0.65, 1.5) and r["solver"] == "newton":
            lines.append(
                f"| {r['case']} | {r['m']} | {r['converged']} | {r['linear_solves']} | "
                f"{r['residual']:.1e} | {r['reason']} |"
            )
    return "\n".join(lines) + "\n"


def run_solvers(refinements: list[int], picard_max: int) -> list[dict]:
    """All rows of the comparison (collective on COMM_WORLD)."""
    rows = []
    for case in ("silo", "hopper"):
        for ref in refinements:
            rows.append(measure(case, ref, "newton", 1e-8, 200))
            rows.append(measure(case, ref, "newton", 1e-6, 200))
            rows.append(measure(case, ref, "picard", 1e-6, picard_max))
    for case, m in (("silo", 0.7), ("silo", 1.3), ("hopper", 1.7), ("hopper", 1.75)):
        rows.append(measure(case, 1, "newton", 1e-8, 200, m=m))
    return rows
