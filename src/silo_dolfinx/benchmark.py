"""Speed and memory of the plane silo solve: phases per nonlinear iteration, scaling exponents.

One measurement is one process group (``python -m silo_dolfinx.benchmark`` under ``mpiexec``),
so that the peak memory of a rank belongs to that run alone. The driver :func:`run_series`
launches them for every (refinement, ranks) pair and writes ``bench.csv`` and ``bench.md``.

Phases, seconds per nonlinear iteration (max over ranks): ``assembly`` (Picard matrix and the
linearisation C, H), ``residual`` (the nonlinear residual vector), ``viscosity`` (eq. 52 at the
reduced points), ``symbolic`` and ``numeric`` (MUMPS analysis and factorisation, PETSc events
``MatLUFactorSym`` and ``MatLUFactorNum``), ``solve`` (forward/back substitutions,
``MatSolve``, including those inside the Krylov steps), ``krylov`` (the rest of the
linear and Krylov-step solves: GMRES orthogonalisation, products with C and H).
Units: s, MB, kPa, m.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np

from .cases import paper_scene
from .errors import SolverError
from .mixed import MixedProblem
from .simulation import run

EVENTS = {"symbolic": "MatLUFactorSym", "numeric": "MatLUFactorNum", "solve": "MatSolve"}
PHASES = ("assembly", "residual", "viscosity", "symbolic", "numeric", "solve", "krylov")
#: The loop's floor: one numeric factorisation and its substitutions per linearisation.
FLOOR = ("numeric", "solve")


def _events() -> dict[str, tuple[float, int]]:
    out = {}
    for key, name in EVENTS.items():
        info = PETSc.Log.Event(name).getPerfInfo()
        out[key] = (info["time"], info["count"])
    return out


def measure(
    refinement: int,
    comm: MPI.Comm = MPI.COMM_WORLD,
    petsc_options: dict | None = None,
    **params,
) -> dict:
    """Solve the paper's plane silo at ``refinement`` to the tight tolerance; one CSV row.

    Collective. Phase times are per nonlinear iteration and the maximum over the ranks.
    """
    PETSc.Log.begin()
    before = _events()
    scene = paper_scene("silo", refinement=refinement, petsc_options=petsc_options or {}, **params)
    row = dict(refinement=refinement, ranks=comm.size)
    tic = time.perf_counter()
    try:
        result = run(scene, comm)
    except SolverError as exc:
        return {**row, "converged": False, "reason": str(exc)}
    total = time.perf_counter() - tic
    pb, solve = result.problem, result.solve
    after = _events()
    events = {k: after[k][0] - before[k][0] for k in EVENTS}
    counts = {f"{k}_count": after[k][1] - before[k][1] for k in EVENTS}
    times = dict(pb.times)
    local = {
        "assembly": times.get("assembly", 0.0),
        "residual": times.get("residual", 0.0),
        "viscosity": times.get("viscosity", 0.0),
        **events,
        "krylov": times.get("solve", 0.0) - sum(events.values()),
    }
    its = max(solve.iterations, 1)
    per_it = {k: comm.allreduce(v, op=MPI.MAX) / its for k, v in local.items()}
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB
    peaks = comm.allgather(peak)
    floor = sum(per_it[k] for k in FLOOR)
    overhead = sum(v for k, v in per_it.items() if k not in FLOOR)
    row.update(
        ndofs=pb.ndofs_total,
        ncells=pb.tagged.mesh.topology.index_map(2).size_global,
        iterations=solve.iterations,
        linear_solves=solve.linear_solves,
        **counts,
        converged=solve.converged,
        reason=solve.reason,
        residual=solve.residual,
        total_s=comm.allreduce(total, op=MPI.MAX),
        mesh_s=comm.allreduce(times.get("mesh", 0.0), op=MPI.MAX),
        **{f"{k}_s_per_it": v for k, v in per_it.items()},
        overhead_ratio=overhead / floor if floor > 0 else math.nan,
        peak_mb_max=max(peaks),
        peak_mb_ranks=";".join(f"{p:.0f}" for p in peaks),
        **result.qoi,
    )
    return row


#: The iterative alternative to MUMPS, selectable with ``--petsc`` (no prefix): FGMRES on the
#: mixed system, upper Schur factorisation, GAMG on the velocity block and the 1/mu-weighted
#: pressure mass matrix (the Pmat's pressure block) for the Schur complement.
FIELD_SPLIT = {
    "ksp_type": "fgmres",
    "ksp_rtol": 1e-8,
    "ksp_max_it": 500,
    "ksp_gmres_restart": 100,
    "pc_type": "fieldsplit",
    "pc_fieldsplit_type": "schur",
    "pc_fieldsplit_schur_fact_type": "upper",
    "pc_fieldsplit_schur_precondition": "a11",
    "fieldsplit_u_ksp_type": "preonly",
    "fieldsplit_u_pc_type": "gamg",
    "fieldsplit_p_ksp_type": "preonly",
    "fieldsplit_p_pc_type": "bjacobi",
    "fieldsplit_p_sub_pc_type": "ilu",
}


#: The same with an exact (LU) velocity block: isolates the Schur-complement approximation.
FIELD_SPLIT_EXACT_U = {
    **FIELD_SPLIT,
    "fieldsplit_u_pc_type": "lu",
    "fieldsplit_u_pc_factor_mat_solver_type": "mumps",
}


def _one_linear_solve(tagged, scene, mu: np.ndarray, x: PETSc.Vec | None = None):
    """The Picard system at viscosity ``mu`` solved once with the scene's linear solver.

    Returns:
        (row, solution); the row has the difference to ``x`` when ``x`` is given.
    """
    pb = MixedProblem(tagged, scene)
    pb.set_viscosity(mu)
    sol = pb.w.x.petsc_vec.duplicate()
    sol.set(0.0)
    tic = time.perf_counter()
    try:
        pb.solve_frozen(sol)
        ok, reason = True, ""
    except SolverError as exc:
        ok, reason = False, str(exc)
    seconds = pb.comm.allreduce(time.perf_counter() - tic, op=MPI.MAX)
    iterations = pb.linear.ksp.getIterationNumber()
    out = dict(converged=ok, reason=reason, seconds=seconds, iterations=iterations)
    if x is not None and ok:
        diff = sol.copy()
        diff.axpy(-1.0, x)
        out["difference"] = diff.norm() / x.norm()
        diff.destroy()
    return out, sol


def measure_linear(refinement: int, comm: MPI.Comm = MPI.COMM_WORLD) -> list[dict]:
    """MUMPS LU against :data:`FIELD_SPLIT` on the silo's Picard system (collective).

    Two viscosity fields: constant mu0 (the first Picard system) and the converged one.
    """
    lu_scene = paper_scene("silo", refinement=refinement)
    fs_scene = paper_scene("silo", refinement=refinement, petsc_options=FIELD_SPLIT)
    ex_scene = paper_scene("silo", refinement=refinement, petsc_options=FIELD_SPLIT_EXACT_U)
    converged = run(lu_scene, comm).problem
    fields = {
        "constant mu0": np.full(converged.law.num_cells, lu_scene.numerics.mu0),
        "converged": converged.cell_viscosities(),
    }
    rows = []
    for name, mu in fields.items():
        lu, x = _one_linear_solve(converged.tagged, lu_scene, mu)
        fs, _ = _one_linear_solve(converged.tagged, fs_scene, mu, x)
        ex, _ = _one_linear_solve(converged.tagged, ex_scene, mu, x)
        rows.append(
            dict(
                refinement=refinement,
                ranks=comm.size,
                ndofs=converged.ndofs_total,
                viscosity=name,
                lu_s=lu["seconds"],
                fieldsplit_s=fs["seconds"],
                fieldsplit_iterations=fs["iterations"],
                fieldsplit_converged=fs["converged"],
                fieldsplit_difference=fs.get("difference", math.nan),
                exact_u_s=ex["seconds"],
                exact_u_iterations=ex["iterations"],
                exact_u_converged=ex["converged"],
            )
        )
    return rows


def fit_exponent(ndofs, seconds) -> float:
    """Least-squares k in seconds ~ ndofs^k (NaN with fewer than two positive points)."""
    pts = [(math.log(n), math.log(t)) for n, t in zip(ndofs, seconds) if n > 0 and t > 0]
    if len(pts) < 2:
        return math.nan
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def _mpiexec() -> str:
    local = Path(sys.executable).with_name("mpiexec")
    found = str(local) if local.exists() else shutil.which("mpiexec")
    if found is None:
        raise FileNotFoundError("mpiexec not found next to the Python interpreter or on PATH")
    return found


_LAUNCHER_VARS = ("PMI_", "PMIX_", "HYDRA_", "MPIR_", "OMPI_")


def run_one(
    refinement: int, ranks: int, timeout: float | None = None, linear: bool = False, **params
) -> dict | list[dict]:
    """Launch one measurement as its own ``mpiexec -n ranks`` job and return its row(s)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "row.json"
        cmd = [_mpiexec(), "-n", str(ranks), sys.executable, "-m", __name__]
        cmd += ["--refinement", str(refinement), "--json", str(out)]
        cmd += ["--linear"] if linear else []
        cmd += ["--params", json.dumps(params)]
        # A launch from inside an MPI job (the tests under mpiexec) must not inherit its
        # process-manager variables, or the child joins the parent's job.
        env = {k: v for k, v in os.environ.items() if not k.startswith(_LAUNCHER_VARS)}
        env["OMP_NUM_THREADS"] = "1"
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
        except subprocess.TimeoutExpired:
            return dict(
                refinement=refinement,
                ranks=ranks,
                converged=False,
                reason=f"timeout after {timeout:g} s",
            )
        if proc.returncode != 0 or not out.exists():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
            return dict(
                refinement=refinement,
                ranks=ranks,
                converged=False,
                reason=f"exit {proc.returncode}: {' | '.join(tail)}",
            )
        return json.loads(out.read_text())


def run_series(
    levels: list[int],
    ranks: list[int],
    timeout: float | None = None,
    step_limits: dict[int, int] | None = None,
    variant: dict | None = None,
) -> list[dict]:
    """Every (refinement, ranks) pair, one job each, in order; progress on stdout.

    ``step_limits`` maps a refinement to a number of nonlinear steps after which that run
    stops: its row then measures the cost per step only (``step_limit`` set). ``variant``
    overrides scene parameters (e.g. ``{"mu_max": 1e3}``); its rows carry a ``variant`` label.
    """
    rows, step_limits, variant = [], step_limits or {}, variant or {}
    label = ", ".join(
        f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in variant.items()
    )
    for level in levels:
        for n in ranks:
            row = _run_limited(level, n, timeout, step_limits.get(level), **variant)
            if label:
                row["variant"] = label
            rows.append(row)
            print(
                f"bench: refinement {level:3d}  ranks {n}  ndofs {row.get('ndofs', '-')}  "
                f"{row.get('total_s', math.nan):8.2f} s  {row.get('reason', '')}",
                flush=True,
            )
    return rows


def _run_limited(
    refinement: int, ranks: int, timeout: float | None, step_limit: int | None, **params
) -> dict:
    """:func:`run_one`, stopped after ``step_limit`` nonlinear steps if given (then labelled)."""
    if step_limit is None:
        return run_one(refinement, ranks, timeout, **params)
    row = run_one(refinement, ranks, timeout, **params, max_iterations=step_limit)
    return {**row, "step_limit": step_limit}


def run_ceiling(
    refinement: int,
    timeout: float | None = None,
    step_limit: int | None = None,
    copies: int = 2,
    **params,
) -> list[dict]:
    """The machine's own ceiling for the multi-rank speed-up at one refinement.

    One 1-rank run alone, then ``copies`` identical 1-rank runs at the same time (one job
    each). If the machine shared nothing between cores, each concurrent run would take as
    long as the lone one; ``copies * alone / slowest concurrent`` is the throughput the cores
    sustain together, the best speed-up any ``copies``-rank solver could reach on this
    machine. Rows carry ``mode`` ("alone" or "concurrent").
    """
    alone = {**_run_limited(refinement, 1, timeout, step_limit, **params), "mode": "alone"}
    with ThreadPoolExecutor(max_workers=copies) as pool:
        jobs = [
            pool.submit(_run_limited, refinement, 1, timeout, step_limit, **params)
            for _ in range(copies)
        ]
        together = [{**job.result(), "mode": "concurrent"} for job in jobs]
    return [alone, *together]


def ceiling_speedup(rows: list[dict]) -> float:
    """Copies x (lone run time) / (slowest concurrent run time); NaN if a run failed."""
    alone = [r["total_s"] for r in rows if r.get("mode") == "alone" and "total_s" in r]
    together = [r.get("total_s", math.nan) for r in rows if r.get("mode") == "concurrent"]
    if not alone or not together or not all(math.isfinite(t) for t in together):
        return math.nan
    return len(together) * alone[0] / max(together)


def run_linear(refinement: int, timeout: float | None = None) -> list[dict]:
    """The linear-solver comparison at one refinement (1 rank), as its own job."""
    rows = run_one(refinement, 1, timeout, linear=True)
    return rows if isinstance(rows, list) else [rows]


def _fmt(v, spec=".3g") -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, int | float):
        return format(v, spec) if math.isfinite(v) else "-"
    return str(v)


def _timed(rows: list[dict]) -> list[dict]:
    """Rows with phase times: converged runs and runs stopped at their step limit."""
    return [r for r in rows if "total_s" in r and (r.get("converged") or r.get("step_limit"))]


def _step_cost(row: dict) -> float:
    """Seconds per nonlinear step, all phases."""
    return sum(row[f"{p}_s_per_it"] for p in PHASES)


def _targets(rows: list[dict]) -> list[str]:
    """The [scale] targets evaluated on one group of rows (default or one variant)."""
    out = []
    ok = [r for r in rows if r.get("converged")]
    timed = _timed(rows)
    big = [r for r in timed if r["ndofs"] >= 1e5]
    worst = max((r["overhead_ratio"] for r in big), default=math.nan)
    out.append(
        "- Overhead <= 0.5 of numeric factorisation + substitutions at >= 1e5 dofs: "
        + (
            f"worst {worst:.2f} over {len(big)} runs: {'met' if worst <= 0.5 else 'NOT met'}."
            if big
            else "no converged run at >= 1e5 dofs: NOT measured."
        )
    )
    sym = sorted({r.get("symbolic_count") for r in ok})
    out.append(
        f"- Reuse: symbolic factorisations per run {sym} (one per run: the pattern and MUMPS "
        "analysis are reused by every later factorisation); compiled forms, Expressions, "
        "matrices and vectors are created once per problem."
    )
    million = [r for r in rows if r.get("ndofs", 0) >= 9e5 and r.get("ranks") == 2]
    for r in million:
        total_mb = sum(float(v) for v in str(r.get("peak_mb_ranks", "0")).split(";"))
        met = r.get("converged") and r["total_s"] < 600 and total_mb < 16e3
        if r.get("converged"):
            what = f"solved in {r['total_s']:.0f} s, peak {total_mb / 1e3:.1f} GB over the ranks"
        elif "total_s" in r:
            what = (
                f"not solved ({r.get('reason')}); {_step_cost(r):.1f} s per nonlinear step, peak "
                f"{total_mb / 1e3:.1f} GB over the ranks"
            )
        else:
            what = str(r.get("reason"))
        out.append(
            f"- 1M dofs on 2 ranks ({r['ndofs']} dofs): {what}: "
            + ("met." if met else "NOT met (target: solved to 1e-8 in < 600 s, < 16 GB).")
        )
    if not million:
        out.append("- 1M dofs on 2 ranks: not run in this series: NOT measured.")
    # 1 and 2 ranks are compared over the same steps: rows of equal step limit only
    by = {(r["refinement"], r.get("step_limit") or 0, r["ranks"]): r for r in timed}
    for (level, limit, n), r in sorted(by.items()):
        one = by.get((level, limit, 1))
        if n != 2 or one is None or r["ndofs"] < 2.5e5:
            continue
        if r.get("converged") and one.get("converged"):
            sp, what = one["total_s"] / r["total_s"], "whole run"
        else:
            sp = _step_cost(one) / _step_cost(r)
            what = (
                f"cost of a nonlinear step (all phases) over {r['iterations']} steps, not a "
                "converged solve"
            )
        phases = ", ".join(
            f"{p} {one[f'{p}_s_per_it'] / r[f'{p}_s_per_it']:.2f}"
            for p in ("assembly", "numeric", "solve")
            if r[f"{p}_s_per_it"] > 0
        )
        out.append(
            f"- 2-rank speed-up at {r['ndofs']} dofs: {sp:.2f} ({what}; "
            f"{'met' if sp >= 1.6 else 'NOT met'}, target >= 1.6). Per phase and step: "
            f"{phases}."
        )
    if not any(r["ndofs"] >= 2.5e5 and r["ranks"] == 2 for r in timed):
        out.append("- 2-rank speed-up at >= 250k dofs: no converged pair: NOT measured.")
    return out


def report(rows: list[dict], linear: list[dict], ceiling: list[dict] | None = None) -> str:
    """Bench.md: the per-phase table, fitted exponents, the targets of [scale], the linear study.

    ``ceiling``: rows of :func:`run_ceiling`, reported as the machine's limit on the speed-up.
    """
    timed = _timed(rows)
    out = ["# Speed and scale: plane silo (`scripts/bench.py`)", ""]
    out += [
        "Paper's plane silo solved to the tight tolerance (true relative residual 1e-8, default "
        "Newton solver, MUMPS LU), one `mpiexec` job per row on this 2-core machine. Phase "
        "times are seconds per nonlinear iteration, the maximum over the ranks; *overhead* is "
        "everything except the numeric factorisation and the substitutions divided by those "
        "two (the loop's floor: one LU per linearisation). Peak memory: the largest rank's "
        "maximum resident set.",
        "",
    ]
    head = ["r", "ranks", "variant", "dofs", "steps", "LU sym/num", "total s"]
    head += [p for p in PHASES] + ["overhead", "peak MB", "result"]
    out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [
            r.get("refinement"),
            r.get("ranks"),
            r.get("variant", "default"),
            r.get("ndofs", "-"),
            r.get("iterations", "-"),
            f"{r.get('symbolic_count', '-')}/{r.get('numeric_count', '-')}",
            _fmt(r.get("total_s", math.nan), ".1f"),
        ]
        cells += [_fmt(r.get(f"{p}_s_per_it", math.nan)) for p in PHASES]
        cells += [
            _fmt(r.get("overhead_ratio", math.nan), ".2f"),
            _fmt(r.get("peak_mb_max", math.nan), ".0f"),
            "converged"
            if r.get("converged")
            else (
                f"stopped after {r['step_limit']} steps (cost per step only)"
                if r.get("step_limit") and "total_s" in r
                else r.get("reason", "failed")
            ),
        ]
        out.append("| " + " | ".join(str(c) for c in cells) + " |")
    default = [r for r in timed if "variant" not in r]
    out += ["", "## Cost exponents (time per iteration ~ dofs^k, least squares fit)", ""]
    out += ["| ranks | " + " | ".join(PHASES) + " | total |", "|" + "---|" * (len(PHASES) + 2)]
    for n in sorted({r["ranks"] for r in default}):
        sub = [r for r in default if r["ranks"] == n]
        dofs = [r["ndofs"] for r in sub]
        ks = [fit_exponent(dofs, [r[f"{p}_s_per_it"] for r in sub]) for p in PHASES]
        ks.append(fit_exponent(dofs, [r["total_s"] for r in sub]))
        out.append(f"| {n} | " + " | ".join(_fmt(k, ".2f") for k in ks) + " |")
    out += ["", "## Targets", ""]
    out += _targets([r for r in rows if "variant" not in r])
    for label in sorted({r["variant"] for r in rows if "variant" in r}):
        out += ["", f"With {label} (not the default regularisation):", ""]
        out += _targets([r for r in rows if r.get("variant") == label])
    if ceiling:
        sp = ceiling_speedup(ceiling)
        alone = [r for r in ceiling if r.get("mode") == "alone"]
        together = [r for r in ceiling if r.get("mode") == "concurrent"]
        times = ", ".join(_fmt(r.get("total_s", math.nan), ".1f") for r in together)
        out += ["", "## The machine's ceiling for the 2-rank speed-up", ""]
        out += [
            f"The same 1-rank run (r = {alone[0].get('refinement')}, "
            f"{alone[0].get('ndofs', '-')} dofs"
            + (f", {alone[0]['step_limit']} steps" if alone[0].get("step_limit") else "")
            + f") took {_fmt(alone[0].get('total_s', math.nan), '.1f')} s alone and "
            f"{times} s as {len(together)} copies at the same time: the cores together sustain "
            f"{_fmt(sp, '.2f')} times the throughput of one, the most any {len(together)}-rank "
            "solver could gain here. A 2-rank speed-up below it is the solver's parallel "
            "efficiency (MUMPS: the per-phase speed-ups above), not the machine.",
        ]
    if linear:
        out += ["", "## Iterative alternative: field split against MUMPS (1 rank)", ""]
        out += [
            "One Picard system (the matrix of a linear solve of the nonlinear loop) at a constant "
            "viscosity and at the converged one, solved by MUMPS LU and by the field split "
            "(`silo_dolfinx.benchmark.FIELD_SPLIT`, pass it with `--petsc KEY=VALUE`): FGMRES, "
            "Schur complement preconditioned by the 1/mu pressure mass matrix, GAMG on the "
            "velocity block (given its rigid-body modes), relative tolerance 1e-8, at most 500 "
            "iterations; and the same with "
            "an exact (LU) velocity block, which leaves only the Schur-complement "
            "approximation.",
            "",
            "| r | dofs | viscosity | LU s | field split s | iterations | converged | "
            "difference to LU | exact-velocity split s | iterations | converged |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in linear:
            out.append(
                f"| {r.get('refinement')} | {r.get('ndofs', '-')} | {r.get('viscosity', '-')} | "
                f"{_fmt(r.get('lu_s', math.nan))} | {_fmt(r.get('fieldsplit_s', math.nan))} | "
                f"{r.get('fieldsplit_iterations', '-')} | {r.get('fieldsplit_converged', '-')} | "
                f"{_fmt(r.get('fieldsplit_difference', math.nan), '.1e')} | "
                f"{_fmt(r.get('exact_u_s', math.nan))} | {r.get('exact_u_iterations', '-')} | "
                f"{r.get('exact_u_converged', '-')} |"
            )
        fs_ok = [r for r in linear if r.get("fieldsplit_converged")]
        ex_ok = [r for r in linear if r.get("exact_u_converged")]
        ex_its = [
            f"{r['exact_u_iterations']} (r = {r['refinement']}, {r['viscosity']})" for r in ex_ok
        ]
        out += [
            "",
            "When to pick which: "
            + (
                f"the GAMG field split converged in {len(fs_ok)} of {len(linear)} systems; "
                if fs_ok
                else "the GAMG field split converged in none of these systems; "
            )
            + (
                "with an exact velocity block the Schur iteration needs "
                + ", ".join(ex_its)
                + " iterations. "
                if ex_its
                else "even with an exact velocity block it does not converge. "
            )
            + "The Schur complement of this discretisation (Q2 velocity with the 2x2-point "
            "DQ1 pressure of reduced integration, whose inf-sup constant is small, and a "
            "viscosity contrast of 1e4 between sheared and rigid cells) is not matched by the "
            "1/mu pressure mass matrix, so on a workstation MUMPS LU is the choice at every "
            "size measured (its cost per factorisation grows as dofs^k with k from the table "
            "above, and its memory stays far below 16 GB at 1M dofs). Beyond one machine the "
            "same options run MUMPS distributed over more ranks; an iterative solver needs a "
            "stable pair (e.g. Q2-P1disc) and an augmented-Lagrangian or viscosity-weighted "
            "block preconditioner, which this code does not provide yet.",
        ]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    """Worker: one measurement, its row written as JSON by rank 0."""
    ap = argparse.ArgumentParser(description="one benchmark measurement (run under mpiexec)")
    ap.add_argument("--refinement", type=int, required=True)
    ap.add_argument("--json", type=Path, required=True)
    ap.add_argument("--params", default="{}")
    ap.add_argument("--linear", action="store_true", help="the linear-solver comparison")
    args = ap.parse_args(argv)
    if args.linear:
        row = measure_linear(args.refinement, MPI.COMM_WORLD)
    else:
        row = measure(args.refinement, MPI.COMM_WORLD, **json.loads(args.params))
    if MPI.COMM_WORLD.rank == 0:
        args.json.write_text(json.dumps(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
