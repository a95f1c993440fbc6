"""Uniform against graded meshes, cell against pointwise viscosity: error against run time.

Each scene is solved with several families (mesh grading: the geometry's ``row_grading``,
``column_grading``, ``bin_grading``; viscosity: ``cell`` or ``pointwise``) at the same
refinements. References: Richardson extrapolation of the three finest levels
(:func:`silo_dolfinx.reports.rates.richardson`) of the reference family, or its finest level
where the series is not asymptotic; the uncertainty of a reference is the larger of its
distance to that finest level and its distance to the same extrapolation of the other graded
family. Units: m, kPa, s.
"""

from __future__ import annotations

import math
import time

from mpi4py import MPI

from ..cases import case_scene
from ..companions import run_with_error_bar
from ..errors import SolverError
from ..simulation import run, run_row
from ..tables import markdown_table
from .rates import difference_orders, richardson

QOI = ("max_wall_stress_kPa", "max_wall_stress_height_m", "discharge", "axis_velocity_outlet_m_s")
#: The family whose extrapolation is the reference (the most accurate measured).
REFERENCE = "graded, pointwise"
#: The family that reports the three-grid extrapolation (the run with its two companions).
THREE_GRIDS = "graded, pointwise, 3 grids"


def run_family(
    case: str,
    family: str,
    grading: dict,
    levels: list[int],
    comm=MPI.COMM_WORLD,
    three_grids: bool = False,
):
    """One row per refinement of one mesh family.

    With ``three_grids`` each level is run with its two companions
    (:func:`silo_dolfinx.companions.run_with_error_bar`), its time includes theirs, and each
    qoi is the answer the user gets: the three-grid extrapolation where there is one (its key
    listed in ``extrapolated``; the run's own value in ``<qoi>_run``), else the run's value.
    """
    rows = []
    for level in levels:
        tic = time.perf_counter()
        row = dict(case=case, family=family, refinement=level, **grading)
        try:
            scene = case_scene(case, refinement=level, **grading)
            r = run_with_error_bar(scene, comm) if three_grids else run(scene, comm)
            row.update(
                cells=r.problem.tagged.num_cells,
                seconds=comm.allreduce(time.perf_counter() - tic, op=MPI.MAX),
                **run_row(r),
            )
            if three_grids:
                ext = r.qoi_extrapolated or {}
                for k, v in ext.items():
                    row[f"{k}_run"], row[k] = row[k], v["value"]
                row["extrapolated"] = " ".join(ext)
            del r
        except SolverError as exc:
            row.update(converged=False, reason=str(exc))
        rows.append(row)
        if comm.rank == 0:
            print(
                f"grading: {case} {family} r = {level}: {row.get('seconds', 0):.1f} s", flush=True
            )
    return rows


def _extrapolate(rows: list[dict], family: str, key: str):
    """(value, finest value, how) of one family's series of ``key``."""
    series = sorted(
        (r for r in rows if r["family"] == family and r.get("converged")),
        key=lambda r: r["refinement"],
    )
    values = [r[key] for r in series]
    if not values:
        return math.nan, math.nan, "no converged level"
    try:
        ref, order = richardson(values)
    except ValueError:
        return values[-1], values[-2] if len(values) > 1 else math.nan, "finest level"
    span = f"{series[-3]['refinement']}-{series[-1]['refinement']}"
    return ref, values[-1], f"Richardson of {family}, r = {span}, order {order:.2f}"


def references(rows: list[dict], family: str = REFERENCE, other: str = "graded") -> dict:
    """Per qoi: (reference, uncertainty, how), from the rows of one scene."""
    out = {}
    for k in QOI:
        ref, finest, how = _extrapolate(rows, family, k)
        alt, _, _ = _extrapolate(rows, other, k)
        unc = max(abs(ref - finest), abs(ref - alt) if math.isfinite(alt) else 0.0)
        out[k] = (ref, unc, how)
    return out


def observed_orders(rows: list[dict], key: str) -> list[float]:
    """Orders of successive differences of ``key`` (refinement doubling)."""
    v = [r[key] for r in sorted(rows, key=lambda r: r["refinement"]) if r.get("converged")]
    return difference_orders(v)


def report(rows: list[dict], ranks: int) -> str:
    """Markdown: per scene, the references, the table of both families, the targets."""
    lines = [
        "# Uniform and graded meshes: error against run time",
        "",
        f"Each level solved to a true residual of 1e-8 with the default law on {ranks} rank(s) "
        "(`scripts/grading.py`). Graded: hopper rows refined towards the outlet and the junction "
        "(`--row-grading`); pointwise: the law at the quadrature points (`--viscosity "
        "pointwise`), else one viscosity per cell (eq. 52, geometric mean). Errors are "
        "relative to the references below, in %.",
    ]
    if any(r["family"] == THREE_GRIDS for r in rows):
        lines += [
            "",
            f"*{THREE_GRIDS}*: the graded pointwise run with its error bar (`--error-bar on`): "
            "two companion meshes (counts halved and quartered) solved first, each mesh started "
            "from the solution of the one before; its time includes them. Its discharge and "
            "outlet axis velocity are the three-grid extrapolations where the three values "
            "converge monotonically (`qoi_extrapolated`; listed per row in the CSV), its other "
            "qoi the run's. At r = 16 its three grids (4, 8, 16) are the reference's own, so it "
            "matches the reference by construction; below, they share at most two levels.",
        ]
    for case in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == case]
        refs = references(mine)
        lines += ["", f"## {case}", ""]
        lines += markdown_table(
            ["qoi", "reference", "uncertainty", "from"],
            [[k, f"{v:.6g}", f"{u:.2g}", how] for k, (v, u, how) in refs.items()],
        )
        table = []
        for r in mine:
            if not r.get("converged"):
                table.append([r["family"], r["refinement"], "-", "-", r.get("reason", "failed")])
                continue
            errs = [f"{r[k]:.5g} ({100 * (r[k] - refs[k][0]) / refs[k][0]:+.2f})" for k in QOI]
            steps = f"{r['iterations']} / {r['linear_solves']}"
            table.append(
                [r["family"], r["refinement"], r["cells"], steps, f"{r['seconds']:.1f}", *errs]
            )
        lines += [""] + markdown_table(
            ["mesh", "r", "cells", "steps / solves", "s", *(f"{k} (err %)" for k in QOI)], table
        )
        lines += ["", "Observed orders of the discharge (successive differences): "]
        for fam in dict.fromkeys(r["family"] for r in mine):
            o = observed_orders([r for r in mine if r["family"] == fam], "discharge")
            lines.append(f"- {fam}: " + ", ".join(f"{x:.2f}" for x in o))
        lines += ["", "Cheapest run within 1 % of the reference:", ""]
        for k in QOI:
            ok = [
                r
                for r in mine
                if r.get("converged") and abs(r[k] - refs[k][0]) <= 0.01 * abs(refs[k][0])
            ]
            best = min(ok, key=lambda r: r["seconds"], default=None)
            lines.append(
                f"- {k}: "
                + (
                    f"{best['family']} r = {best['refinement']}, {best['seconds']:.1f} s"
                    + (" (within 10 s)" if best["seconds"] <= 10 else " (NOT within 10 s)")
                    if best
                    else "none of these runs"
                )
            )
    return "\n".join(lines) + "\n"
