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

from .. import cell_fields, figures
from ..cases import case_scene
from ..errors import SolverError
from ..simulation import run, run_row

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
        """Scene overrides of this task: the paper's uniform layout, times the refinement."""
        p = {"refinement": self.refinement, "row_grading": 1.0}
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
            scene = case_scene(task.case, **task.params(), **overrides, **extra)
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
    polygons, mu = cell_fields.cell_polygons(r.problem)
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
