"""Error against run time: the figure and the report of a refinement series."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .accuracy import PHASES, QOI  # noqa: E402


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
