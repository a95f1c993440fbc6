"""Error against run time for a scene: mesh series, Richardson references, and the report.

Units: m, kPa, s. Errors are relative to a reference from Richardson extrapolation of the three
finest levels (tightly converged), or to the finest level where the series shows no asymptotic
behaviour (said so in the report).
"""

from __future__ import annotations

import math
from pathlib import Path

from mpi4py import MPI

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .cases import paper_scene  # noqa: E402
from .errors import SolverError  # noqa: E402
from .simulation import run  # noqa: E402
from .verification import richardson  # noqa: E402

QOI = {
    "max_wall_stress_kPa": "peak wall normal stress",
    "discharge": "outlet discharge",
    "axis_velocity_outlet_m_s": "outlet axis velocity",
}
PHASES = ("mesh", "assembly", "residual", "solve", "viscosity")
#: Outside these observed orders a Richardson extrapolation is not trusted (Q2: at most ~4).
MIN_ORDER, MAX_ORDER = 0.3, 4.5


def measure(
    case: str, refinement: int, solver: str, comm: MPI.Comm = MPI.COMM_WORLD, **params
) -> dict:
    """One run as a CSV row: ndofs, cells, iterations, times per phase and the qoi."""
    scene = paper_scene(case, refinement=refinement, solver=solver, **params)
    row = dict(case=case, refinement=refinement, solver=solver, mpi_size=comm.size, **params)
    try:
        r = run(scene, comm)
    except (SolverError, ValueError) as exc:
        return {**row, "converged": False, "reason": str(exc)}
    q = r.qoi
    row.update(
        ncells=r.problem.tagged.mesh.topology.index_map(2).size_global,
        ndofs=r.problem.ndofs,
        ndofs_total=r.problem.ndofs_total,
        iterations=r.solve.iterations,
        linear_solves=r.solve.linear_solves,
        converged=r.solve.converged,
        reason=r.solve.reason,
        residual=r.solve.residual,
        wall_time_s=r.wall_time_s,
        **{f"time_{p}_s": r.problem.times.get(p, 0.0) for p in PHASES},
        **q,
    )
    return row


def references(tight: list[dict]) -> dict:
    """Per qoi: (reference value, observed order or None, how it was obtained)."""
    out = {}
    for key in QOI:
        values = [r[key] for r in tight if r.get("converged")]
        try:
            ref, order = richardson(values)
        except ValueError as exc:
            out[key] = (
                values[-1] if values else math.nan,
                None,
                f"finest converged level; no Richardson extrapolation: {exc}",
            )
            continue
        if not MIN_ORDER <= order <= MAX_ORDER:
            out[key] = (
                values[-1],
                None,
                f"finest converged level; the observed order "
                f"{order:.2f} is outside [{MIN_ORDER}, {MAX_ORDER}], so the levels are "
                f"not in the asymptotic range and no extrapolation is trusted",
            )
            continue
        caveat = "" if order >= 1 else "; order below 1: singular behaviour, reference uncertain"
        out[key] = (
            ref,
            order,
            f"Richardson extrapolation of the 3 finest converged levels, "
            f"observed order {order:.2f}{caveat}",
        )
    return out


def add_errors(rows: list[dict], refs: dict) -> None:
    """Relative error of every qoi against its reference, in %, added to the rows."""
    for r in rows:
        for key, (ref, _order, _how) in refs.items():
            if key in r and ref:
                r[f"error_{key}_percent"] = 100.0 * abs(r[key] - ref) / abs(ref)


def plot(rows: list[dict], path: Path, case: str) -> None:
    """Log-log relative error of each qoi against the wall time of the run."""
    fig, ax = plt.subplots(figsize=(7.5, 5.0), layout="constrained")
    for i, (key, name) in enumerate(QOI.items()):
        for solver, ls, tag in (
            ("newton", "-", "converged"),
            ("picard", "--", "paper protocol eps = 0.01"),
        ):
            pts = [
                (r["wall_time_s"], r[f"error_{key}_percent"], r["refinement"])
                for r in rows
                if r["solver"] == solver
                and r.get("converged")
                and f"error_{key}_percent" in r
                and r[f"error_{key}_percent"] > 0
            ]
            if not pts:
                continue
            t, e, ref = zip(*pts, strict=True)
            ax.plot(t, e, ls, color=f"C{i}", marker="o", label=f"{name} ({tag})")
            for x, y, k in pts:
                ax.annotate(
                    f"r{k}", (x, y), fontsize="x-small", xytext=(3, 3), textcoords="offset points"
                )
    ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time of the run (s)")
    ax.set_ylabel("relative error against the reference (%)")
    ax.set_title(f"{case}: error against run time (markers: refinement factor)", fontsize="medium")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="x-small")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def report(
    case: str, rows: list[dict], refs: dict, sensitivity: list[dict], size: int, note: str = ""
) -> str:
    """convergence.md: the table, the references and the plain-language answer."""
    tight = [r for r in rows if r["solver"] == "newton" and r.get("converged")]
    paper = [r for r in rows if r["solver"] == "picard"]
    failed = [r for r in rows if r["solver"] == "newton" and not r.get("converged")]
    lines = [
        f"# Error against run time: {case}",
        "",
        f"Measured on {size} MPI rank(s). 'converged' runs use the default Newton solver to a "
        "true residual of 1e-8; 'paper' runs the paper's Picard protocol (epsilon = 0.01).",
        *(["", note] if note else []),
        "",
        "References:",
        "",
    ]
    lines += [f"- {QOI[k]}: {v[0]:.6g} ({v[2]})" for k, v in refs.items()]
    lines += [
        "",
        "| refinement | cells | velocity dofs | solver | iterations | linear solves | "
        f"wall time s | {' / '.join(PHASES)} s | peak wall stress kPa (err %) "
        "| discharge (err %) | outlet axis velocity m/s (err %) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        if "ndofs" not in r:
            lines.append(f"| {r['refinement']} | - | - | {r['solver']} | failed: {r['reason']} |")
            continue
        ph = " / ".join(f"{r[f'time_{p}_s']:.2f}" for p in PHASES)
        q = " | ".join(f"{r[k]:.5g} ({r.get(f'error_{k}_percent', math.nan):.2f})" for k in QOI)
        solver = "converged" if r["solver"] == "newton" else "paper"
        conv = "" if r["converged"] else " (not converged)"
        if r["solver"] == "newton" and not r["converged"]:
            solver, conv = "tight solve", ": not converged"
        lines.append(
            f"| {r['refinement']} | {r['ncells']} | {r['ndofs']} | {solver}{conv} | "
            f"{r['iterations']} | {r['linear_solves']} | {r['wall_time_s']:.2f} | {ph} | "
            f"{q} |"
        )
    lines += ["", "## In plain words", ""]
    for r in failed:
        lines.append(
            f"- Refinement {r['refinement']} did not converge ({r.get('reason')}); it is "
            f"left out of the references, the plot and the answers below."
        )
    for key, name in QOI.items():
        # the coarsest level from which on every finer level stays within 1 % (a lucky
        # coarse level of a non-monotone series does not count)
        within = [r.get(f"error_{key}_percent", math.inf) <= 1.0 for r in tight]
        ok = [r for i, r in enumerate(tight) if all(within[i:])]
        if ok and refs[key][1] is not None:
            r = ok[0]
            lines.append(
                f"- To get the {name} within 1 % you need {r['ncells']} elements "
                f"(refinement {r['refinement']}) and {r['wall_time_s']:.1f} s on this "
                f"machine."
            )
        elif refs[key][1] is None:
            lines.append(
                f"- No converged level of this series gets the {name} within 1 % of "
                f"its reference, and that reference is only the {refs[key][2]}."
            )
        else:
            finest, order = tight[-1], refs[key][1]
            err = finest[f"error_{key}_percent"]
            factor = finest["refinement"] * err ** (1.0 / order)
            cells = 130 * factor**2
            cost = ""
            if len(tight) >= 2:  # time ~ cells^k from the two finest converged levels
                a, b = tight[-2], tight[-1]
                k = math.log(b["wall_time_s"] / a["wall_time_s"]) / math.log(
                    b["ncells"] / a["ncells"]
                )
                seconds = b["wall_time_s"] * (cells / b["ncells"]) ** k
                cost = (
                    f", about {seconds:.2g} s on this machine if the solve converged there "
                    f"(run time ~ elements^{k:.2f} between the two finest levels)"
                )
            lines.append(
                f"- No converged level gets the {name} within 1 %: the finest "
                f"({finest['ncells']} elements, {finest['wall_time_s']:.1f} s) is "
                f"{err:.1f} % off; at the observed order {order:.2f} about "
                f"{cells:.2g} elements (refinement {factor:.0f}) would be needed{cost}."
            )
        p1 = next((r for r in paper if r["refinement"] == 1 and f"error_{key}_percent" in r), None)
        if p1 is not None:
            lines.append(
                f"  The paper's 130-element, epsilon = 0.01 setting is "
                f"{p1[f'error_{key}_percent']:.1f} % off."
            )
    if sensitivity:
        lines += [
            "",
            "## Sensitivity to modelling choices (converged, the coarse end of the series)",
            "",
            "The wall-layer thickness is a modelling choice and the viscosity guards "
            "are regularisation parameters; both change the answer:",
            "",
            "| parameter | value | refinement | peak wall stress kPa | discharge | "
            "outlet axis velocity m/s |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for r in sorted(sensitivity, key=lambda r: (r["parameter"], r["value"], r["refinement"])):
            if "ndofs" not in r:
                lines.append(
                    f"| {r['parameter']} | {r['value']:g} | {r['refinement']} | "
                    f"failed: {r['reason']} | | |"
                )
                continue
            conv = "" if r["converged"] else " (not converged)"
            lines.append(
                f"| {r['parameter']} | {r['value']:g} | {r['refinement']}{conv} | "
                + " | ".join(f"{r[k]:.5g}" for k in QOI)
                + " |"
            )
    return "\n".join(lines) + "\n"
