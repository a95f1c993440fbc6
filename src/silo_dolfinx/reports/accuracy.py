"""Error against run time for a scene: mesh series, Richardson references, and the report.

Units: m, kPa, s. Errors are relative to a reference from Richardson extrapolation of the three
finest levels (tightly converged), or to the finest level where the series shows no asymptotic
behaviour (said so in the report).
"""

from __future__ import annotations

import math

from mpi4py import MPI

from ..cases import case_scene
from ..errors import SolverError
from ..simulation import run, run_row
from .rates import richardson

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
    scene = case_scene(case, refinement=refinement, solver=solver, **params)
    row = dict(case=case, refinement=refinement, solver=solver, mpi_size=comm.size, **params)
    try:
        r = run(scene, comm)
    except (SolverError, ValueError) as exc:
        return {**row, "converged": False, "reason": str(exc)}
    row.update(
        ncells=r.problem.tagged.num_cells,
        ndofs=r.problem.ndofs,
        ndofs_total=r.problem.ndofs_total,
        wall_time_s=r.wall_time_s,
        **{f"time_{p}_s": r.problem.times.get(p, 0.0) for p in PHASES},
        **run_row(r),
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
