"""Stiff and extreme cases: which regime breaks which solver, and how each run ends.

One parameter at a time is moved away from the paper's plane silo (and two hopper cells), and
each cell is solved with the default pseudo-transient Newton solver (true residual 1e-8) and
with the paper's Picard iteration (epsilon = 0.01). Every run ends converged or with a named stop
(iteration limit, stalled, diverged, NaN caught, rejected input); none returns NaN fields.
"""

from __future__ import annotations

import time

from mpi4py import MPI

from ..cases import case_scene
from ..errors import SolverError
from ..history import Stop
from ..simulation import run, run_row

MATRIX = [
    ("zeta", [1e4, 1e7, 1e10, 1e12]),
    ("gamma", [1e-3, 1e-1, 1.0, 10.0, 1e3]),
    ("m", [0.3, 0.5, 1.0, 1.5, 1.95]),
    ("c", [0.0, 5.0, 20.0]),
    ("mu0", [1.0, 150.0, 1e5]),
    ("layer_thickness", [0.02, 0.005, 0.001]),
]
MESHES = {
    "very coarse (3+1 x 2+3)": dict(n_across=3, n_hopper=2, n_bin=3),
    "aspect ratio ~60 (36+1 x 1+2)": dict(n_across=36, n_hopper=1, n_bin=2),
    "fine (refinement 4)": dict(refinement=4),
}
COLUMNS = [
    "case",
    "parameter",
    "value",
    "solver",
    "outcome",
    "iterations",
    "linear_solves",
    "residual",
    "seconds",
    "max_wall_stress_kPa",
    "axis_velocity_outlet_m_s",
    "ill_posed_percent",
    "reason",
]


def outcome_of(stop: Stop) -> str:
    """Short name of how a run ended (a linear problem's exact solve counts as converged)."""
    return "converged" if stop is Stop.LINEAR else stop.value


def cell(case, parameter, value, solver, **params):
    """Solve one cell; every ending is a row, never an exception."""
    row = dict(case=case, parameter=parameter, value=value, solver=solver)
    tic = time.perf_counter()
    try:
        scene = case_scene(case, solver=solver, **params)
        r = run(scene, MPI.COMM_WORLD)
        row.update(
            **run_row(r),
            outcome=outcome_of(r.solve.stop),
            ill_posed_percent=100.0 * max(r.wellposedness["ill_posed_share"].values()),
        )
    except SolverError as exc:
        row.update(outcome="NaN caught", reason=str(exc))
    except ValueError as exc:
        row.update(outcome="rejected input", reason=str(exc))
    row["seconds"] = time.perf_counter() - tic
    return row


def _fmt(row) -> str:
    if row["outcome"] in ("converged", "round-off floor"):
        return (
            f"{row['outcome']}: {row['linear_solves']} solves, residual "
            f"{row['residual']:.1e}, {row['seconds']:.1f} s, ill-posed "
            f"{row['ill_posed_percent']:.1f} %"
        )
    extra = f", residual {row['residual']:.1e}" if "residual" in row else ""
    return f"**{row['outcome']}** ({row.get('iterations', 0)} its{extra}, {row['seconds']:.1f} s)"


def report(rows, solvers) -> str:
    """Markdown table: one line per cell, one column per solver."""
    cells = {}
    for r in rows:
        cells.setdefault((r["case"], r["parameter"], str(r["value"])), {})[r["solver"]] = r
    head = " | ".join(solvers)
    lines = [
        "# Stability matrix (measured)",
        "",
        "Newton: pseudo-transient Newton on the log viscosities (Krylov or direct Woodbury "
        "steps, exact (u, p) Newton at the end) to a true residual of 1e-8. Picard: the "
        "paper's protocol (epsilon = 0.01 on the velocity change; its final true residual "
        "is shown). Base scene: the default plane silo (graded mesh), default (well-posed) law "
        "unless "
        "`--param law=paper`. 'ill-posed': the larger of the bulk's and the wall layer's share "
        "of cells where the steady equations are not elliptic at the solution.",
        "",
        f"| case | parameter | value | {head} |",
        "| --- | --- | --- |" + " --- |" * len(solvers),
    ]
    for (case, parameter, value), by_solver in cells.items():
        lines.append(
            f"| {case} | {parameter} | {value} | "
            + " | ".join(_fmt(by_solver[s]) for s in solvers if s in by_solver)
            + " |"
        )
    counts = {
        s: sum(
            1 for r in rows if r["solver"] == s and r["outcome"] in ("converged", "round-off floor")
        )
        for s in solvers
    }
    total = {s: sum(1 for r in rows if r["solver"] == s) for s in solvers}
    lines += [
        "",
        "Converged cells: " + ", ".join(f"{s} {counts[s]}/{total[s]}" for s in solvers),
        "",
        "Stops that are not convergence:",
        "",
    ]
    for r in rows:
        if r["outcome"] not in ("converged", "round-off floor"):
            lines.append(
                f"- {r['solver']}, {r['case']} {r['parameter']} = {r['value']}: "
                f"{r['outcome']} — {r['reason']}"
            )
    lines += ["", "## Which regime breaks which method", ""]
    for s in solvers:
        done = [
            r for r in rows if r["solver"] == s and r["outcome"] in ("converged", "round-off floor")
        ]
        hardest = sorted(done, key=lambda r: -r["linear_solves"])[:3]
        names = ", ".join(
            f"{r['case']} {r['parameter']} = {r['value']} ({r['linear_solves']} solves)"
            for r in hardest
        )
        worst = max((r["residual"] for r in done), default=float("nan"))
        lines.append(
            f"- {s}: hardest converged cells {names}; largest final true residual of a "
            f"converged cell {worst:.1e}."
        )
    lines += [
        "",
        "The paper's Picard stops on the velocity change, so its 'converged' cells end at a "
        "true residual of order 1 (the iterate is still far from the discrete solution); with"
        " the paper's law it fails where the fixed-point map is not contractive (m = 1, high "
        "cohesion, refined hoppers; docs/solver_research.md). The default solver's defences, "
        "each for a regime of this matrix: the mixed form (zeta enters as 1/zeta: no round-"
        "off at zeta = 1e12); the series viscosity cap (no kink where cells turn rigid: stiff"
        " gamma, thin layers, refined meshes); a step changes no log-viscosity by more than 2"
        " and a step that doubles the residual is halved once, then rejected with a 4x larger"
        " pseudo-time shift (mu0 far from the solution, c = 20 kPa); direct Woodbury steps "
        "once GMRES needs more back-substitutions than a factorisation costs (fine meshes); "
        "exact Newton in (u, p) below a residual of 1e-2 (quadratic end). Its solve count "
        "grows with gamma: the rate term 2 sqrt(D_II) / gamma of eq. 19 shrinks, and where it"
        " is small against the yield term the fixed-point map is nearly neutral "
        "(docs/solver_research.md), so the pseudo-time transient is long.",
    ]
    return "\n".join(lines) + "\n"


def run_matrix(solvers: list[str], base: dict) -> list[dict]:
    """Every cell of the matrix with each solver (collective on COMM_WORLD)."""
    rows = []
    for solver in solvers:
        for parameter, values in MATRIX:
            for value in values:
                rows.append(cell("silo", parameter, value, solver, **{**base, parameter: value}))
        for name, params in MESHES.items():
            rows.append(cell("silo", "mesh", name, solver, **base, **params))
        for name, params in {"defaults": {}, "refinement 4": dict(refinement=4)}.items():
            rows.append(cell("hopper", "mesh", name, solver, **base, **params))
    return rows
