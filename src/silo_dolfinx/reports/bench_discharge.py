"""Solver cost of the discharge scenes: steps and time with and without inertia, per mesh.

[discharge] item 5: Newton with inertia to a true residual of 1e-8 on the flat-bottomed silo
and the conical hopper with the mu(I) law, refinement 1 to 16, in at most 40 steps and at most
twice the time of the same mesh without inertia. Every run is solved in this process (the
communicator of the script), its progress log silenced. Units: s.
"""

from __future__ import annotations

import time

from mpi4py import MPI

from ..cases import case_scene
from ..companions import run_with_error_bar
from ..errors import SolverError
from ..simulation import quiet_progress, run
from ..tables import markdown_table

#: The scenes: the flat silo's default (circular orifice D = 30 mm) and a 30 deg cone of the
#: same outlet under the same bin (beverloo_hopper.toml).
SCENES = {
    "flat": dict(case="flat"),
    "hopper": dict(
        case="hopper",
        law="mu-i",
        kinematics="axisymmetric",
        outlet_radius=0.015,
        bin_height=0.1,
        layer_thickness=0.002,
        half_angle_deg=30.0,
        cone_height=0.14722,
    ),
}
STEP_TARGET = 40
TIME_TARGET = 2.0


def measure(
    scene: str, refinement: int, inertia: bool, comm: MPI.Comm = MPI.COMM_WORLD, sequenced=False
) -> dict:
    """One run: converged, steps, linear solves, residual, seconds, discharge (collective).

    ``sequenced``: with its error bar, each mesh (quartered, halved, the run's) started from the
    one before; ``steps`` are then the run's own, ``seconds`` those of all three.
    """
    params = dict(SCENES[scene])
    case = params.pop("case")
    row = dict(scene=scene, refinement=refinement, inertia=inertia, sequenced=sequenced)
    tic = time.perf_counter()
    try:
        with quiet_progress():
            s = case_scene(case, refinement=refinement, inertia=inertia, **params)
            result = run_with_error_bar(s, comm, "on") if sequenced else run(s, comm)
    except SolverError as exc:
        return {**row, "converged": False, "reason": str(exc), "seconds": time.perf_counter() - tic}
    s = result.solve
    return {
        **row,
        "converged": s.converged,
        "steps": s.iterations,
        "linear_solves": s.linear_solves,
        "residual": s.residual,
        "seconds": time.perf_counter() - tic,
        "cells": result.problem.tagged.num_cells,
        "unknowns": result.problem.ndofs_total,
        "discharge": result.qoi["discharge"],
        "outlet_froude": result.inertia["outlet_froude"],
        "reason": s.reason,
    }


def report(rows: list[dict], ranks: int) -> str:
    """Markdown: per scene and mesh, with and without inertia and sequenced, against targets."""
    by = {(r["scene"], r["refinement"], r["inertia"], r.get("sequenced", False)): r for r in rows}
    head = [
        "scene",
        "r",
        "cells",
        "unknowns",
        "inertia: steps",
        "s",
        "without: steps",
        "s",
        "time ratio",
        f"<= {TIME_TARGET:g}x",
        "sequenced: steps",
        "s (all meshes)",
        "without: steps",
        "s",
        "time ratio",
        f"<= {TIME_TARGET:g}x",
        f"<= {STEP_TARGET} steps",
    ]
    body = []

    def cell(r, key, fmt="{}"):
        if r is None:
            return "-"
        text = fmt.format(r[key]) if key in r else "-"
        return text if r["converged"] else f"{text} (not converged)"

    for scene, lvl in sorted({(k[0], k[1]) for k in by}):
        on, off = by.get((scene, lvl, True, False)), by.get((scene, lvl, False, False))
        seq, seq_off = by.get((scene, lvl, True, True)), by.get((scene, lvl, False, True))
        if on is None:
            continue
        ratio = on["seconds"] / off["seconds"] if off else float("nan")
        seq_ratio = seq["seconds"] / seq_off["seconds"] if seq and seq_off else float("nan")
        steps = [r["steps"] for r in (on, seq) if r is not None and r["converged"]]
        body.append(
            [
                scene,
                lvl,
                on.get("cells", "-"),
                on.get("unknowns", "-"),
                cell(on, "steps"),
                f"{on['seconds']:.1f}",
                cell(off, "steps"),
                f"{off['seconds']:.1f}" if off else "-",
                f"{ratio:.2f}",
                "yes" if ratio <= TIME_TARGET else "**no**",
                cell(seq, "steps"),
                f"{seq['seconds']:.1f}" if seq else "-",
                cell(seq_off, "steps"),
                f"{seq_off['seconds']:.1f}" if seq_off else "-",
                f"{seq_ratio:.2f}",
                "yes" if seq_ratio <= TIME_TARGET else ("-" if seq_off is None else "**no**"),
                "yes" if steps and min(steps) <= STEP_TARGET else "**no**",
            ]
        )
    lines = [
        "# Solver cost of the discharge scenes (`scripts/bench_discharge.py`)",
        "",
        __doc__.split("\n\n")[1].replace("\n", " "),
        "",
        f"Measured on {ranks} MPI rank(s) of this 2-core machine, one run after the other. "
        "'steps': pseudo-time and exact Newton steps of every stage of the floor continuation "
        "together, cold (from mu0: `simulation.run`). 'sequenced': the run with its error bar, "
        "each of its meshes (counts quartered from refinement 4, halved, the run's) started from "
        "the one before: the steps of the run's own mesh, the seconds of all of them; what the "
        "command line does from refinement 2, with or without the error bar "
        "(`companions.starts_only`); its ratio against the same chain without inertia. "
        "'<= 40 steps': cold or sequenced. Without "
        "inertia the mu(I) outlet free-falls against the floor viscosity alone (outlet Froude "
        "numbers of 1e3 to 1e5): that run is the time reference the target names, not a flow.",
        "",
        *markdown_table(head, body),
        "",
    ]
    return "\n".join(lines)
