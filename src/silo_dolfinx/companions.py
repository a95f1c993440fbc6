"""A run with its error bar: coarser companion meshes solved first, then the run itself.

The companions (every element count halved, and quartered:
:func:`silo_dolfinx.error_bar.companion_geometry`) are solved coarsest first, each mesh started
from the solution of the one before (grid sequencing), and give each qoi the three-grid error
bar of :func:`silo_dolfinx.error_bar.sharpened` (the two-grid one of
:func:`silo_dolfinx.error_bar.estimate` where the quartered mesh is missing). With the
pointwise viscosity the three grids also give the extrapolated flow rates of
:func:`silo_dolfinx.error_bar.three_grid` (``qoi_extrapolated``). With the floor continuation
and with the default solver on fine meshes the companions are solved even without an error bar,
as the run's start (:func:`starts_only`). With the default solver a large quartered mesh is
itself started from coarser ones (counts /8, /16, ...:
:func:`silo_dolfinx.sequencing.starts_from_coarser`), which are starts only, not grids of the bar.
"""

from __future__ import annotations

import dataclasses
import logging
import time

from mpi4py import MPI

from . import assessment, error_bar, sequencing
from .errors import SolverError
from .scene import Scene
from .simulation import RunResult, quiet_progress, run

logger = logging.getLogger(__name__)


def run_with_error_bar(
    scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD, mode: str = "on"
) -> RunResult:
    """:func:`~silo_dolfinx.simulation.run`, plus companion meshes that give every qoi an error bar.

    ``mode`` is ``--error-bar``: ``on``, ``off``, or ``auto``
    (:func:`silo_dolfinx.error_bar.wanted`); without an error bar, ``error_bar["why"]`` says
    why. A user mesh has no companion, and a companion that does not converge gives no error
    bar: both are said in ``error_bar`` and on the console.
    """
    want = error_bar.wanted(scene.geometry, mode)
    g = scene.geometry
    half = error_bar.companion_geometry(g)
    if half is None or not (want or starts_only(scene)):
        result = run(scene, comm)
        why = "no companion mesh for a user mesh" if want else error_bar.why_not(mode, g)
        result.error_bar = {"method": "none", "why": why}
        return result
    # Coarsest first, each started from the one before; a missing one says why in ``notes``.
    chain, notes = {"half": half}, {}
    if with_quarter(scene, want):
        chain = {"quarter": error_bar.companion_geometry(half), **chain}
    else:
        notes["quarter"] = (
            f"the floor continuation solves the quartered mesh from --refinement {QUARTER_FROM}"
        )
    if "quarter" in chain and sequencing.sequenced(scene):
        chain = {**_coarser_starts(chain["quarter"]), **chain}
    tic = time.perf_counter()
    companions, start = _solve_chain(scene, comm, chain, notes)
    companion_s = time.perf_counter() - tic
    result = run(scene, comm, start)
    if want:
        _attach(result, companions, notes, companion_s)
        starts = {k: c.problem.tagged.num_cells for k, c in companions.items() if k[0] == "/"}
        if starts:  # the quartered mesh's own start: no part of the bar
            result.error_bar["started_from_cells"] = starts
    else:  # the coarse solves were the run's start only
        cells = {k: c.problem.tagged.num_cells for k, c in companions.items()}
        result.error_bar = {
            "method": "none",
            "why": error_bar.why_not(mode, scene.geometry),
            "companion_seconds": companion_s,
            "sequenced_from_cells": cells,
        }
    return result


#: Refinement from which a start-only chain includes the quartered mesh, and from which a run
#: without an error bar is started from its companions: the halved and quartered meshes of
#: refinement 1 (56 and 20 cells, plane flat silo) do not converge (measured).
QUARTER_FROM = 4
STARTS_FROM = 2


def starts_only(scene: Scene) -> bool:
    """Whether a run without an error bar still solves the companions, as its start.

    The floor continuation from scratch takes 35-131 steps at refinement 1-16 (flat silo and
    hopper, docs/bench/bench_discharge.md); started from the coarser meshes, 9-16 steps on the
    run's mesh from refinement 2, and the three solves together take 8x less time at
    refinement 16.

    With the default solver (:func:`silo_dolfinx.sequencing.sequenced`) from refinement
    :data:`~silo_dolfinx.sequencing.SEQUENCE_FROM`: the chain takes 0.63-0.66x the time of the
    run alone at refinement 8 and about half from refinement 16 on (docs/bench/bench.md); in 3D
    from :data:`~silo_dolfinx.sequencing.SEQUENCE_FROM_CELLS_3D` cells (0.72x at 139k unknowns).
    """
    if sequencing.sequenced(scene):
        return sequencing.worth_it(scene.geometry)
    return scene.numerics.continuation == "floor" and _refinement(scene) >= STARTS_FROM


def _refinement(scene: Scene) -> int:
    """The refinement of the scene's built-in geometry (0 for a user mesh)."""
    return getattr(scene.geometry, "refinement", 0)


def extrapolated(scene: Scene) -> bool:
    """Whether the run gets the three-grid extrapolated flow rates (measured to help)."""
    return scene.numerics.viscosity in error_bar.EXTRAPOLATED_WITH


def with_quarter(scene: Scene, want: bool = True) -> bool:
    """Whether the chain includes the quartered mesh: for the error bar, or as a start.

    With the floor continuation it is solved from refinement QUARTER_FROM only (below it does
    not converge, and the two-grid bar is used), except for the pointwise extrapolation.
    """
    floor_ok = scene.numerics.continuation != "floor" or _refinement(scene) >= QUARTER_FROM
    return floor_ok or (want and extrapolated(scene))


def _coarser_starts(coarsest) -> dict:
    """Coarser meshes the coarsest companion starts from, coarsest first (none below the bar).

    Named by the division of the counts (``/8``, ``/16``, ...): only starts, never part of an
    error bar (:func:`silo_dolfinx.sequencing.starts_from_coarser`).
    """
    levels, g, division = {}, coarsest, 4
    while sequencing.starts_from_coarser(g):
        g, division = error_bar.companion_geometry(g), 2 * division
        levels = {f"/{division}": g, **levels}
    return levels


def _solve_chain(scene: Scene, comm, chain: dict, notes: dict) -> tuple[dict, object]:
    """Solve the companion geometries in order, each from the one before (progress silenced).

    Returns the converged companions by name and the last solved problem (the run's start);
    a failed companion's reason goes into ``notes``.
    """
    companions, start = {}, None
    for name, geometry in chain.items():
        try:
            with quiet_progress():
                coarse = run(dataclasses.replace(scene, geometry=geometry), comm, start)
        except SolverError as exc:
            notes[name] = str(exc)
            continue
        if comm.rank == 0:  # the run's own progress follows; say what the wait was
            logger.info(
                "companion mesh (counts %s): %d cells, %s in %d steps, %.1f s",
                {"half": "halved", "quarter": "quartered"}.get(name, name),
                coarse.problem.tagged.num_cells,
                "converged" if coarse.solve.converged else "NOT converged",
                coarse.solve.iterations,
                coarse.wall_time_s,
            )
        if coarse.solve.converged:
            companions[name], start = coarse, coarse.problem
        else:
            notes[name] = coarse.solve.reason
    return companions, start


def _attach(result: RunResult, companions: dict, notes: dict, companion_s: float) -> None:
    """The error bar (and the extrapolated qoi, with a quarter companion) of the run."""
    cells = {k: c.problem.tagged.num_cells for k, c in companions.items()}
    info = {"companion_seconds": companion_s}
    for name, prefix in (("half", "companion"), ("quarter", "quarter")):
        if name in companions:
            info[f"{prefix}_cells"] = cells[name]
            info[f"{prefix}_qoi"] = dict(companions[name].qoi)
    fine = result.problem.tagged.num_cells
    if cells.get("half", fine) >= fine:
        why = notes.get("half", "the companion mesh is not coarser")
        result.error_bar = {"method": "none", "why": f"companion not usable: {why}", **info}
        if result.problem.comm.rank == 0:
            logger.warning("warning: no error bar: %s", result.error_bar["why"])
        return
    dims = error_bar.refined_dims(result.scene.geometry)
    ratio = error_bar.size_ratio(fine, cells["half"], dims)
    if result.flow_pattern and companions["half"].flow_pattern:
        result.flow_pattern = assessment.flow_verdict(
            result.flow_pattern, companions["half"].flow_pattern, ratio
        )
    result.error_bar = {
        "method": "grid convergence index, two grids",
        "safety_factor": error_bar.SAFETY,
        "assumed_order": error_bar.ORDER,
        "size_ratio": ratio,
        "measured": error_bar.MEASURED["two_grids"],
        **info,
    }
    if cells.get("quarter", cells["half"]) >= cells["half"]:
        why = notes.get("quarter", "the quartered mesh is not coarser")
        result.qoi_error = error_bar.estimate(result.qoi, companions["half"].qoi, ratio)
        result.error_bar["why_two_grids"] = why
        if extrapolated(result.scene):
            result.error_bar["why_not_extrapolated"] = why
        return
    ratio_coarse = error_bar.size_ratio(cells["half"], cells["quarter"], dims)
    mid, coarse = companions["half"].qoi, companions["quarter"].qoi
    result.qoi_error, orders = error_bar.sharpened(result.qoi, mid, coarse, ratio, ratio_coarse)
    result.error_bar.update(
        method="grid convergence index, three grids where monotone (Celik 2008), else two",
        safety_factor_three_grids=error_bar.SAFETY_THREE,
        order_cap=error_bar.ORDER_CAP,
        orders=orders,
        measured=error_bar.MEASURED["three_grids"],
    )
    if not extrapolated(result.scene):
        result.error_bar["why_not_extrapolated"] = (
            f"given with --viscosity {' or '.join(error_bar.EXTRAPOLATED_WITH)} only"
        )
        return
    result.qoi_extrapolated = error_bar.three_grid(
        result.qoi, mid, coarse, ratio, ratio_coarse, result.qoi_error
    )
    result.error_bar["extrapolation"] = "Richardson, three grids, observed order (Celik 2008)"
