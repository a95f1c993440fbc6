"""Reliability of the error bars: do the estimates bracket the error against a reference?

Each case is a built-in scene at one refinement (default mesh grading) and one viscosity
(``cell`` or ``pointwise``) solved with its two companions
(:func:`silo_dolfinx.companions.run_with_error_bar`). Three answers are checked: the run's own
value with its error bar (three grids where monotone,
:func:`silo_dolfinx.error_bar.sharpened`), the same value with the two-grid bar of earlier
versions (for comparison), and the three-grid extrapolated value with its bar where there is
one. The reference of each qoi is that of the mesh-family study
(:func:`silo_dolfinx.reports.grading.references`: Richardson extrapolation of the finest
graded, pointwise-viscosity levels, with its uncertainty). An answer brackets a qoi when
|q - q_ref| <= estimate; the effectivity is estimate / |q - q_ref|. Units: those of each qoi.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from mpi4py import MPI

from ..cases import case_scene
from ..companions import run_with_error_bar
from ..error_bar import ORDER_CAP, SAFETY, SAFETY_THREE, estimate
from ..simulation import error_bar_row, run
from ..tables import markdown_table, read_rows
from . import grading

QOI = ("max_wall_stress_kPa", "max_wall_stress_height_m", "discharge", "axis_velocity_outlet_m_s")
#: (answer, suffix of its value column, suffix of its bar column) of each checked answer.
ANSWERS = (
    ("run", "", ""),
    ("run, two-grid bar", "", "_two_grid"),
    ("extrapolated", "_extrapolated", "_extrapolated"),
)
#: The effectivity above which a bar is "much wider" than the error ([trust] item 1).
WIDE = 6.0


def references(grading_csv: Path) -> dict[str, dict]:
    """Per scene and qoi: (reference, uncertainty, how) from the mesh-family study's rows."""
    rows = read_rows(grading_csv)
    return {c: grading.references([r for r in rows if r["case"] == c]) for c in ("silo", "hopper")}


def run_cases(cases: list[tuple[str, int, str]], comm: MPI.Comm = MPI.COMM_WORLD) -> list[dict]:
    """One row per (scene, refinement, viscosity): qoi, estimates, extrapolations, cost.

    ``alone_seconds`` is the same run without an error bar (from scratch), the basis of the
    cost.
    """
    rows = []
    for case, level, viscosity in cases:
        scene = case_scene(case, refinement=level, viscosity=viscosity)
        tic = time.perf_counter()
        r = run_with_error_bar(scene, comm)
        total = comm.allreduce(time.perf_counter() - tic, op=MPI.MAX)
        bar = r.error_bar
        row = dict(
            case=case,
            refinement=level,
            viscosity=viscosity,
            converged=r.solve.converged,
            seconds=total,
            companion_seconds=comm.allreduce(bar.get("companion_seconds", 0.0), op=MPI.MAX),
            companion_cells=bar.get("companion_cells"),
            quarter_cells=bar.get("quarter_cells"),
            size_ratio=bar.get("size_ratio"),
        )
        for k in QOI:  # NaN where a run has no error bar or no extrapolation
            row[k] = r.qoi[k]
            for suffix in ("_error", "_extrapolated", "_extrapolated_error"):
                row[f"{k}{suffix}"] = math.nan
        row.update(error_bar_row(r))
        for name in ("companion", "quarter"):  # the companions' values, to study other bars
            for k in QOI:
                row[f"{k}_{name}"] = bar.get(f"{name}_qoi", {}).get(k, math.nan)
        if "companion_qoi" in bar:  # the two-grid bar of earlier versions, for comparison
            two = estimate(r.qoi, bar["companion_qoi"], bar["size_ratio"])
            row.update({f"{k}_two_grid_error": two[k] for k in QOI})
        for k in QOI:
            order = bar.get("orders", {}).get(k)
            row[f"{k}_bar_order"] = math.nan if order is None else order
        del r
        tic = time.perf_counter()
        run(scene, comm)
        row["alone_seconds"] = comm.allreduce(time.perf_counter() - tic, op=MPI.MAX)
        rows.append(row)
        if comm.rank == 0:
            print(f"error bars: {case} r = {level} {viscosity}: {total:.1f} s", flush=True)
    return rows


def assess(rows: list[dict], refs: dict[str, dict]) -> list[dict]:
    """Per row and qoi: true error against the reference, estimate, bracketed, effectivity."""
    out = []
    for r in rows:
        ref = refs[r["case"]]
        for k in QOI:
            for answer, suffix, bar in ANSWERS:
                value, est = r[f"{k}{suffix}"], r.get(f"{k}{bar}_error", math.nan)
                if not (math.isfinite(value) and math.isfinite(est)):
                    continue
                true = abs(value - ref[k][0])
                out.append(
                    dict(
                        case=r["case"],
                        refinement=r["refinement"],
                        viscosity=r.get("viscosity", "cell"),
                        answer=answer,
                        qoi=k,
                        value=value,
                        estimate=est,
                        error=true,
                        bracketed=bool(est >= true),
                        effectivity=est / true if true > 0 else math.inf,
                        order=_order(r, k, answer),
                    )
                )
    return out


def _order(row: dict, key: str, answer: str) -> str:
    """The order of a bar: 'p = x (3 grids)' or '1 (2 grids)'."""
    order = row.get(f"{key}_bar_order", math.nan)
    if answer == "run" and math.isfinite(order):
        return f"{order:.2f} (3 grids)"
    return "1 (2 grids)"


def record(checks: list[dict], answer: str | None = "run") -> dict:
    """Bracketed share, median, smallest and largest effectivity, count above WIDE.

    Over the checks of one ``answer`` (None: all given); the effectivities of an error of
    exactly zero (infinite) count as wide but not in the median and range.
    """
    sub = [c for c in checks if answer in (None, c["answer"])]
    eff = sorted(c["effectivity"] for c in sub if math.isfinite(c["effectivity"]))
    n, hit = len(sub), sum(c["bracketed"] for c in sub)
    return {
        "bracketed": hit,
        "reliability": hit / n if n else math.nan,
        "median_effectivity": eff[len(eff) // 2] if eff else math.nan,
        "smallest_effectivity": eff[0] if eff else math.nan,
        "largest_effectivity": eff[-1] if eff else math.nan,
        "wide": sum(c["effectivity"] > WIDE for c in sub),
        "checks": n,
    }


def _tally(checks: list[dict]) -> str:
    """'h of n (x %) bracketed, median effectivity m (range a to b)'."""
    m = record(checks, None)
    if not m["checks"] or math.isnan(m["median_effectivity"]):
        return "no case"
    return (
        f"{m['bracketed']} of {m['checks']} bracketed ({100 * m['reliability']:.0f} %), "
        f"effectivity (estimate / error) median {m['median_effectivity']:.2f}, range "
        f"{m['smallest_effectivity']:.2f} to {m['largest_effectivity']:.2f}"
    )


def report(rows: list[dict], checks: list[dict], refs: dict[str, dict], ranks: int) -> str:
    """Markdown: the cost of the companions, each estimate against its true error, the counts."""
    lines = [
        "# Error bars: reliability of the companion-mesh estimates",
        "",
        f"Each case is solved on {ranks} rank(s) with its companion mesh (every element count "
        "halved) and a second one (counts quartered), coarsest "
        "first, each started from the solution of the one before. Two answers are checked "
        "(`silo_dolfinx.error_bar`):",
        "",
        "- **run**: the run's own value, with its error bar: the grid convergence index of the "
        f"run and its halved companion with safety factor {SAFETY_THREE:g} at the observed "
        f"order capped at {ORDER_CAP:g} where the three grids converge monotonically at an "
        f"order >= 0.5, else safety factor {SAFETY:g} at order 1;",
        "- **run, two-grid bar**: the same value with the bar of earlier versions (safety "
        f"factor {SAFETY:g}, order 1 everywhere), for comparison;",
        "- **extrapolated** (pointwise viscosity; discharge and outlet axis velocity): "
        "Richardson extrapolation of the three grids at their observed order (Celik et al. "
        "2008), where the three values converge monotonically at an order in 0.5-4, with the "
        "run's error bar.",
        "",
        "References: the extrapolations of the mesh-family study ([grading.md](grading.md)), "
        "with their own uncertainty.",
        "",
        "## References",
        "",
    ]
    table = []
    for case, ref in refs.items():
        for k, (value, unc, how) in ref.items():
            table.append([case, k, f"{value:.5g}", f"{unc:.2g}", how])
    lines += markdown_table(["scene", "qoi", "reference", "its uncertainty", "from"], table)
    lines += ["", "## Summary", ""]
    table = []
    for answer in ("run", "run, two-grid bar"):
        for viscosity in (None, "cell", "pointwise"):
            sub = [c for c in checks if viscosity in (None, c["viscosity"])]
            m = record(sub, answer)
            if m["checks"]:
                table.append(
                    [
                        answer,
                        viscosity or "both",
                        m["checks"],
                        f"{100 * m['reliability']:.0f} %",
                        f"{m['median_effectivity']:.2f}",
                        f"{m['largest_effectivity']:.3g}",
                        m["wide"],
                    ]
                )
    lines += markdown_table(
        [
            "answer",
            "viscosity",
            "checks",
            "bracketed",
            "median effectivity",
            "largest",
            f"above {WIDE:g}",
        ],
        table,
    )
    lines += [
        "",
        "## Cost of the companions",
        "",
        "Against the same run without an error bar, from scratch.",
        "",
    ]
    table = [
        [
            r["case"],
            r["refinement"],
            r["viscosity"],
            f"{r['companion_cells']}"
            + (f" + {r['quarter_cells']}" if r.get("quarter_cells") else ""),
            f"{r['alone_seconds']:.1f}",
            f"{r['seconds']:.1f}",
            f"{100 * (r['seconds'] / r['alone_seconds'] - 1):+.0f}",
        ]
        for r in rows
    ]
    lines += markdown_table(
        ["scene", "r", "viscosity", "companion cells", "alone s", "with bars s", "extra, %"],
        table,
    )
    lines += ["", "## Estimate against the error", ""]
    table = [
        [
            c["case"],
            c["refinement"],
            c["viscosity"],
            c["answer"],
            c["qoi"],
            f"{c['value']:.5g}",
            f"{c['estimate']:.2g}",
            c["order"],
            f"{c['error']:.2g}",
            "yes" if c["bracketed"] else "**no**",
            f"{c['effectivity']:.2f}",
        ]
        for c in checks
    ]
    lines += markdown_table(
        [
            "scene",
            "r",
            "viscosity",
            "answer",
            "qoi",
            "value",
            "estimate",
            "order",
            "error",
            "bracketed",
            "effectivity",
        ],
        table,
    )
    lines += ["", "## Counts", ""]
    for answer, _, _ in ANSWERS:
        for viscosity in dict.fromkeys(c["viscosity"] for c in checks):
            sub = [c for c in checks if c["answer"] == answer and c["viscosity"] == viscosity]
            lines.append(f"- {answer}, {viscosity}: {_tally(sub)}")
            for key in QOI:
                per = [c for c in sub if c["qoi"] == key]
                if per:
                    lines.append(f"  - {key}: {_tally(per)}")
    lines += [
        "",
        "A miss is more likely at an odd refinement, where the companions' counts are rounded "
        "up and their cells are not nested in the run's; and the references carry the "
        "uncertainty stated above, so an effectivity near 1 is within the reference's own "
        "error.",
    ]
    return "\n".join(lines) + "\n"
