"""Reliability of the error bar: does the estimate bracket the error against a reference?

Each case is a built-in scene at one refinement (default mesh grading) solved with its companion
(:func:`silo_dolfinx.simulation.run_with_error_bar`). The reference of each qoi is that of the
mesh-family study (:func:`silo_dolfinx.studies.grading.references`: Richardson extrapolation of
the finest graded, pointwise-viscosity levels, with its uncertainty). A case brackets a qoi
when |q - q_ref| <= estimate; the effectivity is estimate / |q - q_ref|. Units: those of each
qoi.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from mpi4py import MPI

from ..cases import paper_scene
from ..error_bar import SAFETY
from ..simulation import run_with_error_bar
from ..tables import markdown_table, read_rows
from . import grading

QOI = ("max_wall_stress_kPa", "max_wall_stress_height_m", "discharge", "axis_velocity_outlet_m_s")


def references(grading_csv: Path) -> dict[str, dict]:
    """Per scene and qoi: (reference, uncertainty, how) from the mesh-family study's rows."""
    rows = read_rows(grading_csv)
    return {c: grading.references([r for r in rows if r["case"] == c]) for c in ("silo", "hopper")}


def run_cases(cases: list[tuple[str, int]], comm: MPI.Comm = MPI.COMM_WORLD) -> list[dict]:
    """One row per (scene, refinement): qoi, estimates, companion cost."""
    rows = []
    for case, level in cases:
        tic = time.perf_counter()
        r = run_with_error_bar(paper_scene(case, refinement=level), comm)
        total = comm.allreduce(time.perf_counter() - tic, op=MPI.MAX)
        bar = r.error_bar
        row = dict(
            case=case,
            refinement=level,
            converged=r.solve.converged,
            seconds=total,
            companion_seconds=comm.allreduce(bar.get("companion_seconds", 0.0), op=MPI.MAX),
            companion_cells=bar.get("companion_cells"),
            size_ratio=bar.get("size_ratio"),
        )
        for k in QOI:
            row[k] = r.qoi[k]
            row[f"{k}_error"] = (r.qoi_error or {}).get(k, math.nan)
        rows.append(row)
        if comm.rank == 0:
            print(f"error bars: {case} r = {level}: {total:.1f} s", flush=True)
        del r
    return rows


def assess(rows: list[dict], refs: dict[str, dict]) -> list[dict]:
    """Per row and qoi: true error against the reference, estimate, bracketed, effectivity."""
    out = []
    for r in rows:
        ref = refs[r["case"]]
        for k in QOI:
            value = ref[k][0]
            true = abs(r[k] - value)
            est = r[f"{k}_error"]
            out.append(
                dict(
                    case=r["case"],
                    refinement=r["refinement"],
                    qoi=k,
                    value=r[k],
                    estimate=est,
                    error=true,
                    bracketed=bool(est >= true),
                    effectivity=est / true if true > 0 else math.inf,
                )
            )
    return out


def report(rows: list[dict], checks: list[dict], refs: dict[str, dict], ranks: int) -> str:
    """Markdown: the cost of the companion, each estimate against its true error, the count."""
    lines = [
        "# Error bars: reliability of the companion-mesh estimate",
        "",
        f"Each case is solved with its companion mesh (every element count halved) on {ranks} "
        f"rank(s); the estimate is the two-grid grid convergence index with safety factor "
        f"{SAFETY:g} and assumed order 1 (`silo_dolfinx.error_bar`). References: the "
        "extrapolations of the mesh-family study ([grading.md](grading.md)), with their own "
        "uncertainty.",
        "",
        "## References",
        "",
    ]
    table = []
    for case, ref in refs.items():
        for k, (value, unc, how) in ref.items():
            table.append([case, k, f"{value:.5g}", f"{unc:.2g}", how])
    lines += markdown_table(["scene", "qoi", "reference", "its uncertainty", "from"], table)
    lines += ["", "## Cost of the companion", ""]
    table = [
        [
            r["case"],
            r["refinement"],
            r["companion_cells"],
            f"{r['seconds']:.1f}",
            f"{100 * r['companion_seconds'] / (r['seconds'] - r['companion_seconds']):.0f}",
        ]
        for r in rows
    ]
    lines += markdown_table(
        ["scene", "r", "companion cells", "total s", "companion cost, % of the run"], table
    )
    lines += ["", "## Estimate against the error", ""]
    table = [
        [
            c["case"],
            c["refinement"],
            c["qoi"],
            f"{c['value']:.5g}",
            f"{c['estimate']:.2g}",
            f"{c['error']:.2g}",
            "yes" if c["bracketed"] else "**no**",
            f"{c['effectivity']:.2f}",
        ]
        for c in checks
    ]
    lines += markdown_table(
        ["scene", "r", "qoi", "value", "estimate", "error", "bracketed", "effectivity"], table
    )
    n = len(checks)
    hit = sum(c["bracketed"] for c in checks)
    eff = sorted(c["effectivity"] for c in checks if math.isfinite(c["effectivity"]))
    median = eff[len(eff) // 2] if eff else math.nan
    lines += [
        "",
        f"Bracketed: {hit} of {n} ({100 * hit / n:.0f} %). Effectivity (estimate / error): "
        f"median {median:.2f}, range {eff[0]:.2f} to {eff[-1]:.2f}."
        if n
        else "No case below the reference level.",
    ]
    lines += [
        "",
        "A miss is more likely at an odd refinement, where the companion's counts are rounded "
        "up and its cells are not nested in the run's; and the references carry the "
        "uncertainty stated above, so an effectivity near 1 is within the reference's own "
        "error. Per qoi:",
        "",
    ]
    for key in QOI:
        sub = [c for c in checks if c["qoi"] == key]
        if sub:
            lines.append(
                f"- {key}: {sum(c['bracketed'] for c in sub)} of {len(sub)} bracketed, "
                "effectivity "
                + ", ".join(f"{c['effectivity']:.2f} (r {c['refinement']})" for c in sub)
            )
    return "\n".join(lines) + "\n"
