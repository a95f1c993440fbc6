"""Reproduction of the paper's Sec. 5 cases and Sec. 6 sweeps: runs, figures and the report.

Each run is solved three times: the paper's law (eq. 19, eq. 52 means) with the paper's protocol
(Picard, epsilon = 0.01 on the velocity change) and to convergence (pseudo-transient Newton,
true residual 1e-8), so that the report can state how far the paper's stopping point is from
the converged answer; and the default well-posed law to convergence, to state what the
regularisation changes. Every run records its share of ill-posed cells. Units: m, kPa, s.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from mpi4py import MPI

from . import figures, quantities
from .cases import paper_scene
from .errors import SolverError
from .simulation import RIGID_SHARE, run, run_row
from .standards import reference_curves

QOI = ("max_wall_stress_kPa", "max_wall_stress_height_m", "discharge", "axis_velocity_outlet_m_s")
#: The solves of every task: label -> scene overrides.
PROTOCOLS = {
    "paper": {"solver": "picard", "law": "paper"},
    "converged": {"solver": "newton", "law": "paper"},
    "wellposed": {"solver": "newton", "law": "wellposed"},
}


@dataclass(frozen=True)
class Task:
    """One run of the reproduction: a case, a parameter value, a refinement."""

    group: str
    case: str
    parameter: str = ""
    value: float = math.nan
    refinement: int = 1
    fields: bool = False

    def params(self) -> dict:
        """Scene overrides of this task."""
        p = {"refinement": self.refinement}
        if self.parameter:
            p[self.parameter] = self.value
        return p


#: Sweeps of Sec. 6: figure pair -> (case, parameter, values).
SWEEPS = {
    "fig9-10": ("silo", "gamma", (0.1, 1.0, 10.0)),
    "fig11-12": ("hopper", "gamma", (0.1, 1.0, 10.0)),
    "fig13-14": ("silo", "m", (0.5, 0.6, 0.65, 0.7, 1.3)),
    "fig15-16": ("hopper", "m", (0.65, 1.0, 1.5, 1.65, 1.7, 1.75)),
    "fig17-18": ("silo", "mu0", (25.0, 50.0, 150.0)),
    "fig19-20": ("hopper", "mu0", (50.0, 100.0, 150.0)),
    "fig21-22": ("silo", "zeta", (1e4, 1e7, 1e10)),
}
#: Iteration counts the paper reports (None: the paper reports no convergence).
PAPER_ITERATIONS = {
    ("silo", "gamma", 0.1): 21,
    ("silo", "gamma", 1.0): 27,
    ("silo", "gamma", 10.0): 35,
    ("hopper", "gamma", 0.1): 22,
    ("hopper", "gamma", 1.0): 28,
    ("hopper", "gamma", 10.0): 30,
    ("silo", "m", 0.5): 14,
    ("silo", "m", 0.6): 22,
    ("silo", "m", 0.65): 27,
    ("silo", "m", 0.7): None,
    ("silo", "m", 1.3): None,
    ("hopper", "m", 1.7): None,
    ("hopper", "m", 1.75): None,
    ("silo", "mu0", 25.0): 25,
    ("silo", "mu0", 50.0): 26,
    ("silo", "mu0", 150.0): 27,
}


def tasks(only: set[str] | None = None) -> list[Task]:
    """All runs of the reproduction (or of the groups in ``only``: cases, fig9-10, ...)."""
    out = []
    if only is None or "cases" in only:
        for case in ("silo", "hopper"):
            for ref in (1, 2, 4):
                out.append(Task("cases", case, refinement=ref, fields=ref in (1, 4)))
    for group, (case, parameter, values) in SWEEPS.items():
        if only is None or group in only:
            out += [Task(group, case, parameter, v) for v in values]
    return out


@dataclass
class Outcome:
    """What a task produced (picklable, gathered on rank 0)."""

    task: Task
    row: dict = field(default_factory=dict)
    wall: dict = field(default_factory=dict)  # protocol -> (heights, sigma_n)
    axis: dict = field(default_factory=dict)  # protocol -> (heights, -u_y)


def _solve(scene, comm):
    tic = time.perf_counter()
    try:
        r = run(scene, comm)
    except (SolverError, ValueError) as exc:
        return None, {
            "converged": False,
            "reason": f"{type(exc).__name__}: {exc}",
            "seconds": time.perf_counter() - tic,
        }
    info = run_row(r)
    info["cells_at_mu_max_percent"] = info.pop("cells_at_cap_percent")
    del info["law"], info["cell_mean"]  # fixed per protocol (PROTOCOLS)
    info["seconds"] = time.perf_counter() - tic
    return r, info


def run_task(task: Task, comm: MPI.Comm, out: Path, small: dict | None = None) -> Outcome:
    """Solve one task with both protocols; write its field pictures if asked (rank 0 of comm)."""
    extra = dict(small or {})
    o = Outcome(task)
    row = {
        "group": task.group,
        "case": task.case,
        "parameter": task.parameter,
        "value": task.value,
        "refinement": task.refinement,
        "mpi_size": comm.size,
    }
    try:
        for proto, overrides in PROTOCOLS.items():
            scene = paper_scene(task.case, **task.params(), **overrides, **extra)
            r, info = _solve(scene, comm)
            row.update({f"{proto}_{k}": v for k, v in info.items()})
            if r is None:
                continue
            row["ndofs"] = r.problem.ndofs
            o.wall[proto] = (r.wall[:, 0], r.wall[:, 2])
            o.axis[proto] = (r.axis[:, 0], -r.axis[:, 1])
            if task.fields and proto == "paper":
                _pictures(task, r, comm, out)
    except Exception:  # noqa: BLE001 - a failed run is a recorded result; the sweep goes on
        row["error"] = traceback.format_exc(limit=3)
    for k in QOI:
        a, b = row.get(f"paper_{k}"), row.get(f"converged_{k}")
        if a is not None and b is not None and b != 0:
            row[f"change_{k}_percent"] = 100.0 * (b - a) / abs(b)
        w = row.get(f"wellposed_{k}")
        if w is not None and b is not None and b != 0:
            row[f"law_shift_{k}_percent"] = 100.0 * (w - b) / abs(b)
    o.row = row
    return o


def _pictures(task: Task, r, comm, out: Path) -> None:
    polygons, mu = quantities.cell_polygons(r.problem)
    name = f"{task.case}_r{task.refinement}"
    if comm.rank == 0:
        figures.viscosity_bands(
            polygons,
            mu,
            out / f"{name}_viscosity.png",
            f"{task.case} r{task.refinement}: viscosity (paper protocol)",
        )
    if comm.size == 1:
        figures.velocity_field(
            r.problem.V,
            r.problem.u.x.array,
            out / f"{name}_velocity.png",
            f"{task.case}, refinement {task.refinement}: velocity (m/s)",
        )


# -- engineering references -----------------------------------------------------------------


def janssen_reference(case_overrides: dict | None = None):
    """EN 1991-4 Janssen curves (filling, discharge) in the bin of the default plane silo."""
    return reference_curves(paper_scene("silo", **(case_overrides or {})))


def slice_reference():
    """EN 1991-4 / Walker slice solution (discharge) along the default conical hopper wall."""
    return reference_curves(paper_scene("hopper"))


# -- figures and report ---------------------------------------------------------------------


def _label(task: Task, proto: str) -> str:
    if task.group == "cases":
        return f"refinement {task.refinement} ({proto})"
    return f"{task.parameter} = {task.value:g} ({proto})"


def _curves(outcomes: list[Outcome], kind: str) -> list:
    """Profile curves: one colour per run, solid for the paper's protocol, dashed converged."""
    curves = []
    for i, o in enumerate(outcomes):
        data = getattr(o, kind)
        for proto, ls in (("paper", "-"), ("converged", "--")):
            if proto in data:
                curves.append((_label(o.task, proto), *data[proto], dict(color=f"C{i}", ls=ls)))
    return curves


def make_figures(outcomes: list[Outcome], out: Path) -> list[str]:
    """All overlay PNGs; returns their file names."""
    written = []
    junction = paper_scene("silo").geometry.hopper_height
    for case in ("silo", "hopper"):
        group = [o for o in outcomes if o.task.group == "cases" and o.task.case == case]
        if not group:
            continue
        refs, note = janssen_reference() if case == "silo" else slice_reference()
        curves = _curves(group, "wall")
        name = f"{case}_wall.png"
        figures.profile_overlay(
            curves,
            out / name,
            "wall normal stress (kPa)",
            f"{case}: wall normal stress (fig. {'5' if case == 'silo' else '7'})",
            refs,
            note,
            junction if case == "silo" else None,
        )
        written.append(name)
        curves = _curves(group, "axis")
        name = f"{case}_axis.png"
        figures.profile_overlay(
            curves,
            out / name,
            "downward velocity on the axis (m/s)",
            f"{case}: velocity on the axis",
        )
        written.append(name)
    for group, (case, parameter, _values) in SWEEPS.items():
        rows = [o for o in outcomes if o.task.group == group]
        if not rows:
            continue
        first, second = group[3:].split("-")
        if parameter == "zeta":
            zs = [o.task.value for o in rows]
            for key, fig, ylabel in (
                ("max_wall_stress_kPa", first, "max wall stress (kPa)"),
                ("axis_velocity_outlet_m_s", second, "outlet axis velocity (m/s)"),
            ):
                series = [
                    (proto, [o.row.get(f"{proto}_{key}", math.nan) for o in rows])
                    for proto in ("paper", "converged")
                ]
                name = f"fig{fig}.png"
                figures.value_against(
                    zs,
                    series,
                    out / name,
                    "penalty factor zeta",
                    ylabel,
                    f"fig. {fig}: {ylabel} against zeta ({case})",
                )
                written.append(name)
            continue
        for kind, fig, xlabel in (
            ("wall", first, "wall normal stress (kPa)"),
            ("axis", second, "downward velocity on the axis (m/s)"),
        ):
            curves = _curves(rows, kind)
            name = f"fig{fig}.png"
            figures.profile_overlay(
                curves, out / name, xlabel, f"fig. {fig}: {case}, {parameter} sweep"
            )
            written.append(name)
    return written


def report(outcomes: list[Outcome], pngs: list[str], wall_time: float, size: int) -> str:
    """report.md: iteration table next to the paper's, trends, and the cost of stopping early."""
    rows = [o.row for o in outcomes]
    lines = [
        "# Reproduction of Elaskar et al. (2000), Secs. 5-6",
        "",
        f"Regenerated by `scripts/sweep.py` on {size} MPI rank(s) in {wall_time:.0f} s. "
        "Both 'paper' and 'converged' use the paper's law (eq. 19 with the eq. 52 cell mean, "
        "`--law paper`): 'paper' = the paper's protocol (Picard, epsilon = 0.01 on the "
        "relative velocity change); 'converged' = the default Newton solver to a true "
        "residual of 1e-8 on the same mesh. 'well-posed law' = the default law, converged "
        "(last table).",
        "",
        "## Iterations: ours against the paper's",
        "",
        "| case | parameter | value | paper reports | ours (paper protocol) | true residual "
        "at stop | converged solve: linear solves |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        if r["group"] == "cases":
            continue
        key = (r["case"], r["parameter"], r["value"])
        paper = PAPER_ITERATIONS.get(key, "not reported")
        paper = "no convergence" if paper is None else paper
        ours = (
            f"{r.get('paper_iterations')}"
            if r.get("paper_converged")
            else f"no convergence ({r.get('paper_reason', r.get('error', ''))})"
        )
        lines.append(
            f"| {r['case']} | {r['parameter']} | {r['value']:g} | {paper} | {ours} | "
            f"{r.get('paper_residual', math.nan):.2g} | "
            f"{r.get('converged_linear_solves', '-')} "
            f"({'converged' if r.get('converged_converged') else 'NOT converged'}"
            f"{_rigid(r)}) |"
        )
    lines += [
        "",
        "## Trends stated in the paper",
        "",
        "| trend | ours (paper protocol) | ours (converged) | verdict |",
        "| --- | --- | --- | --- |",
    ]
    lines += trends(rows)
    lines += [
        "",
        "## How far the paper's stopping point is from the converged answer",
        "",
        "Change of each quantity from the paper's protocol to the converged solution, in % "
        "of the converged value (Picard itself cannot get there: it stalls near a true "
        "residual of 1e-4 at zeta = 1e7, or cycles; the converged value comes from the "
        "default Newton solver on the same discretisation).",
        "",
        "| run | max wall stress | its height | discharge | outlet axis velocity |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        name = _name(r)
        cells = [
            f"{r[f'change_{k}_percent']:+.1f} %" if f"change_{k}_percent" in r else "-" for k in QOI
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Share of cells at the viscosity cap mu_max (converged solution)",
        "",
        "A cell counts as at the cap when its eq. 19 viscosity reaches mu_max (with the "
        "default series cap: mu >= mu_max / 2). Where most cells sit at the cap the material "
        "is below yield almost everywhere and the computed (creeping) velocity is set by the "
        "cap, not by the model: such velocities are not physical results.",
        "",
        "| run | cells at mu_max, paper protocol | cells at mu_max, converged |",
        "| --- | --- | --- |",
    ]
    for r in rows:
        name = _name(r)
        a = r.get("paper_cells_at_mu_max_percent", math.nan)
        b = r.get("converged_cells_at_mu_max_percent", math.nan)
        lines.append(f"| {name} | {a:.0f} % | {b:.0f} % |")
    lines += [
        "",
        "## Ellipticity and the well-posed law",
        "",
        "Share of the cells where the steady equations are not elliptic at the solution "
        "(indicator >= 0, docs/wellposedness.md), bulk / wall layer, for the paper's law with "
        "both protocols and for the default well-posed law (converged); and the change of each "
        "quantity from the paper's law to the well-posed law, both converged, in % of the "
        "paper-law value.",
        "",
        "| run | ill-posed, paper protocol | ill-posed, converged | ill-posed, well-posed law "
        "| max wall stress | its height | discharge | outlet axis velocity |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        shares = [
            " / ".join(
                f"{r[key]:.0f} %"
                for key in (
                    f"{proto}_ill_posed_bulk_percent",
                    f"{proto}_ill_posed_wall_layer_percent",
                )
                if key in r
            )
            or "-"
            for proto in PROTOCOLS
        ]
        shift = [
            f"{r[f'law_shift_{k}_percent']:+.1f} %" if f"law_shift_{k}_percent" in r else "-"
            for k in QOI
        ]
        lines.append(f"| {_name(r)} | " + " | ".join(shares + shift) + " |")
    lines += ["", "## Figures", ""] + [f"![{p}]({p})" for p in pngs]
    return "\n".join(lines) + "\n"


def _name(row) -> str:
    if row["group"] == "cases":
        return f"{row['case']} refinement {row['refinement']}"
    return f"{row['case']} {row['parameter']} = {row['value']:g}"


def _rigid(row) -> str:
    share = row.get("converged_cells_at_mu_max_percent", 0.0)
    flagged = share > 100 * RIGID_SHARE
    return f"; nearly rigid: {share:.0f} % of the cells at mu_max" if flagged else ""


def _get(rows, case, parameter, value, key):
    for r in rows:
        if (r["case"], r["parameter"], r["value"]) == (case, parameter, value):
            return r.get(key, math.nan)
    return math.nan


def trends(rows) -> list[str]:
    """The paper's qualitative statements, each checked on our numbers."""
    out = []

    def line(text, values_p, values_c, ok_p, ok_c):
        if ok_c is None:  # a statement about the paper's protocol only
            out.append(
                f"| {text} | {values_p} | {values_c} | "
                f"{'reproduced' if ok_p else 'not reproduced'} |"
            )
            return
        verdict = {
            (True, True): "reproduced",
            (True, False): "reproduced by the paper's protocol only",
            (False, True): "holds only when converged",
            (False, False): "not reproduced",
        }[(bool(ok_p), bool(ok_c))]
        out.append(f"| {text} | {values_p} | {values_c} | {verdict} |")

    def series(case, parameter, values, key, proto):
        return [_get(rows, case, parameter, v, f"{proto}_{key}") for v in values]

    def fmt(vals):
        return ", ".join(f"{v:.3g}" for v in vals)

    def increasing(vals):
        return all(b > a for a, b in zip(vals, vals[1:], strict=False)) and all(
            math.isfinite(v) for v in vals
        )

    for case, fig in (("silo", "10"), ("hopper", "12")):
        p, c = (
            series(case, "gamma", (0.1, 1.0, 10.0), "axis_velocity_outlet_m_s", k)
            for k in ("paper", "converged")
        )
        line(
            f"{case}: axis velocity grows with gamma (fig. {fig}); gamma 0.1, 1, 10, m/s",
            fmt(p),
            fmt(c),
            increasing(p),
            increasing(c),
        )
    for case in ("silo", "hopper"):
        p, c = (
            series(case, "gamma", (1.0, 10.0), "max_wall_stress_kPa", k)
            for k in ("paper", "converged")
        )

        def close(v):
            return abs(v[1] - v[0]) <= 0.15 * abs(v[0])

        line(
            f"{case}: wall pressures insensitive to gamma >= 1 (max wall stress at gamma 1, 10 "
            "within 15 %), kPa",
            fmt(p),
            fmt(c),
            close(p),
            close(c),
        )
    p, c = (
        series("silo", "gamma", (0.1, 1.0, 10.0), "iterations", k) for k in ("paper", "converged")
    )
    line("silo: iterations grow with gamma (21, 27, 35)", fmt(p), "-", increasing(p), None)
    p, c = (
        series("hopper", "m", (0.65, 1.0, 1.5, 1.65), "max_wall_stress_kPa", k)
        for k in ("paper", "converged")
    )
    line(
        "hopper: wall pressure grows with m (0.65, 1, 1.5, 1.65), kPa",
        fmt(p),
        fmt(c),
        increasing(p),
        increasing(c),
    )
    p, c = (
        series("hopper", "m", (0.65, 1.0, 1.5, 1.65), "axis_velocity_outlet_m_s", k)
        for k in ("paper", "converged")
    )
    line("hopper: axis velocity grows with m, m/s", fmt(p), fmt(c), increasing(p), increasing(c))
    for case, values in (("silo", (25.0, 50.0, 150.0)), ("hopper", (50.0, 100.0, 150.0))):
        p, c = (
            series(case, "mu0", values, "max_wall_stress_kPa", k) for k in ("paper", "converged")
        )

        def flat(v):
            v = [x for x in v if math.isfinite(x)]
            return bool(v) and (max(v) - min(v)) <= 0.05 * max(v)

        line(
            f"{case}: mu0 has a negligible influence (max wall stress within 5 %), kPa",
            fmt(p),
            fmt(c),
            flat(p),
            flat(c),
        )
    p, c = (
        series("silo", "zeta", (1e4, 1e7, 1e10), "max_wall_stress_kPa", k)
        for k in ("paper", "converged")
    )

    def plateau(v):
        return math.isfinite(v[1]) and math.isfinite(v[2]) and abs(v[2] - v[1]) <= 0.01 * abs(v[1])

    line(
        "silo: solution plateau for zeta >= 1e7 (max wall stress at 1e7, 1e10 within 1 %), "
        "zeta 1e4, 1e7, 1e10, kPa",
        fmt(p),
        fmt(c),
        plateau(p),
        plateau(c),
    )
    return out
