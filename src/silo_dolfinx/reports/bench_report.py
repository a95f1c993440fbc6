"""``bench.md``: the per-phase table, cost exponents, targets and the linear-solver study."""

from __future__ import annotations

import math

from .. import sequencing
from ..tables import markdown_table
from .bench import PHASES
from .bench_jobs import ceiling_speedup
from .rates import fit_exponent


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
    """The speed and scale targets evaluated on one group of rows (default or one variant)."""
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


#: [3d] item 3: the sequenced 1.06M-unknown plane silo in at most this share of the single-level
#: run's time, measured side by side.
SEQUENCED_SHARE = 0.4


def sequencing_section(rows: list[dict]) -> list[str]:
    """Grid sequencing against the single-level run (rows of :func:`run_sequencing`)."""
    out = ["", "## Grid sequencing (nested iteration) against the single-level run", ""]
    out += [
        "The same scene solved twice, back to back on 2 ranks: from scratch (as in the rows "
        "above), and as `silo-dolfinx run` solves it without an error bar, its companion "
        "meshes (every element count quartered, then halved; a quartered mesh of "
        f"{sequencing.COARSER_FROM_CELLS} cells or more after coarser ones of its own, counts "
        "/8, ...) solved first, each "
        "started from the one before, and the run started from the interpolated state of the "
        "halved one (`silo_dolfinx.sequencing`). *Total s* includes the companions and the "
        "interpolation; the discharge difference is relative.",
        "",
    ]
    pairs = {}
    for r in rows:
        pairs.setdefault(r["refinement"], {})[bool(r.get("sequenced"))] = r
    head = ["r", "dofs", "single steps", "single s", "companion cells", "companions s"]
    head += ["steps", "total s", "ratio", "discharge difference", "peak MB single / sequenced"]
    table, lines = [], []
    for level, pair in sorted(pairs.items()):
        one, seq = pair.get(False, {}), pair.get(True, {})
        ok = one.get("converged") and seq.get("converged")
        ratio = seq["total_s"] / one["total_s"] if ok else math.nan
        diff = abs(seq["discharge"] / one["discharge"] - 1.0) if ok else math.nan
        table.append(
            [
                level,
                one.get("ndofs", "-"),
                one.get("iterations", "-"),
                _fmt(one.get("total_s", math.nan), ".1f"),
                str(seq.get("companion_cells", "-")).replace(";", ", "),
                _fmt(seq.get("companion_s", math.nan), ".1f"),
                seq.get("iterations", "-"),
                _fmt(seq.get("total_s", math.nan), ".1f"),
                _fmt(ratio, ".2f"),
                _fmt(diff, ".1e"),
                f"{_fmt(one.get('peak_mb_max', math.nan), '.0f')} / "
                f"{_fmt(seq.get('peak_mb_max', math.nan), '.0f')}",
            ]
        )
        if one.get("ndofs", 0) >= 9e5:
            met = ok and ratio <= SEQUENCED_SHARE
            lines.append(
                f"- Sequenced {one['ndofs']}-unknown plane silo: {_fmt(ratio, '.2f')}x the "
                f"single-level time ({_fmt(seq.get('total_s', math.nan), '.0f')} s against "
                f"{_fmt(one.get('total_s', math.nan), '.0f')} s): "
                + ("met" if met else "NOT met")
                + f" (target <= {SEQUENCED_SHARE}x)."
            )
    return out + markdown_table(head, table) + [""] + lines


def report(
    rows: list[dict],
    linear: list[dict],
    ceiling: list[dict] | None = None,
    sequencing: list[dict] | None = None,
) -> str:
    """Bench.md: per-phase table, fitted exponents, speed and scale targets, the linear study.

    ``ceiling``: rows of :func:`run_ceiling`, reported as the machine's limit on the speed-up;
    ``sequencing``: rows of :func:`run_sequencing`.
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
    table = []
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
        table.append(cells)
    out += markdown_table(head, table)
    default = [r for r in timed if "variant" not in r]
    out += ["", "## Cost exponents (time per iteration ~ dofs^k, least squares fit)", ""]
    exponents = []
    for n in sorted({r["ranks"] for r in default}):
        sub = [r for r in default if r["ranks"] == n]
        dofs = [r["ndofs"] for r in sub]
        ks = [fit_exponent(dofs, [r[f"{p}_s_per_it"] for r in sub]) for p in PHASES]
        ks.append(fit_exponent(dofs, [r["total_s"] for r in sub]))
        exponents.append([n, *(_fmt(k, ".2f") for k in ks)])
    out += markdown_table(["ranks", *PHASES, "total"], exponents)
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
    if sequencing:
        out += sequencing_section(sequencing)
    if linear:
        out += ["", "## Iterative alternative: field split against MUMPS (1 rank)", ""]
        out += [
            "One Picard system (the matrix of a linear solve of the nonlinear loop) at a constant "
            "viscosity and at the converged one, solved by MUMPS LU and by the field split "
            "(`silo_dolfinx.linear_solver.FIELD_SPLIT`, pass it with `--petsc KEY=VALUE`): FGMRES, "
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
