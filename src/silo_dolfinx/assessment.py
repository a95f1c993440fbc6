"""What a solved run says about its own validity: well-posedness, rigidity, flow pattern.

Each function is collective and returns plain data for ``summary.json``; :func:`warn` puts the
findings that change how an answer may be read on the console (rank 0).
"""

from __future__ import annotations

import logging

from mpi4py import MPI

import numpy as np
from dolfinx import fem

from . import cell_law, error_bar, quantities
from .meshes import HopperGeometry, SiloGeometry
from .protocols import SolvedProblem
from .scene import Scene

logger = logging.getLogger(__name__)

#: Above this share of cells at the viscosity cap a run is flagged as nearly rigid.
RIGID_SHARE = 0.2
#: Outlet Froude number above which dropping the convective acceleration is not justified.
QUASI_STATIC_FROUDE = 0.1


def froude(scene: Scene, problem: SolvedProblem, qoi: dict) -> dict:
    """The outlet Froude number Fr = v^2 / (g D) and whether the slow-flow assumption holds.

    v is the outlet axis velocity, D the outlet width (plane) or diameter (axisymmetric). The
    paper drops the convective acceleration (Sec. 3); that is justified where Fr << 1, and
    :data:`QUASI_STATIC_FROUDE` is the line drawn here (collective).
    """
    size = quantities.outlet_size(problem)
    v = qoi["axis_velocity_outlet_m_s"]
    fr = v**2 / (scene.gravity * size) if size > 0 else float("nan")
    return {
        "inertia": scene.inertia,
        "outlet_froude": fr,
        "outlet_size_m": size,
        "quasi_static_violated": (not scene.inertia) and fr > QUASI_STATIC_FROUDE,
    }


def flow_pattern(scene: Scene, problem: SolvedProblem, axis: np.ndarray) -> dict | None:
    """Mass or funnel flow in the hopper of a built-in scene (collective; None for a user mesh).

    The hopper is the part below the bin-hopper junction, or without a bin the lower 90 % of
    the cone (the top 10 % is left out: the free surface). See
    :func:`silo_dolfinx.quantities.wall_speed_ratio`.
    """
    g = scene.geometry
    if isinstance(g, SiloGeometry):
        below = g.hopper_height
    elif isinstance(g, HopperGeometry):
        below = g.cone_height if g.bin_height > 0 else 0.9 * g.cone_height
    else:
        return None
    out = quantities.wall_speed_ratio(problem, axis, below, problem.law.rigid_viscosity)
    return {**out, "stagnant_fraction": quantities.STAGNANT_FRACTION}


def flow_verdict(flow: dict, companion: dict | None, ratio: float) -> dict:
    """The flow pattern with the uncertainty of its wall/axis speed ratio ([trust] item 2).

    The ratio's error bar is the two-grid estimate of its qoi (:func:`error_bar.estimate`)
    against the companion mesh (cell-size ratio ``ratio``). ``verdict`` is ``"mass flow"`` when
    the ratio minus its bar still reaches :data:`quantities.STAGNANT_FRACTION` and neither mesh
    has a rigid wall-layer cell in the hopper, ``"funnel flow"`` when the ratio plus its bar
    stays below it or both meshes have such cells, else ``"undecided"`` (the bar straddles
    the threshold, or only one mesh has rigid cells).

    Args:
        flow: the run's :func:`flow_pattern`.
        companion: the companion's :func:`flow_pattern` (None: no bar; the verdict is the
            run's own pattern).
        ratio: the cell-size ratio of the two meshes.

    Returns:
        ``flow`` with ``min_ratio_error`` and ``verdict`` added.
    """
    if companion is None:
        return {**flow, "min_ratio_error": None, "verdict": flow["pattern"]}
    bar = error_bar.estimate({"r": flow["min_ratio"]}, {"r": companion["min_ratio"]}, ratio)["r"]
    low, high = flow["min_ratio"] - bar, flow["min_ratio"] + bar
    rigid = [f["rigid_cells"] > 0 for f in (flow, companion)]
    threshold = flow["stagnant_fraction"]
    if all(rigid) or high < threshold:
        verdict = "funnel flow"
    elif low >= threshold and not any(rigid):
        verdict = "mass flow"
    else:
        verdict = "undecided"
    return {**flow, "min_ratio_error": bar, "verdict": verdict}


def rigidity(problem: SolvedProblem) -> dict:
    """Share of the cells whose viscosity is at the cap (collective).

    A cell counts as at the cap when mu >= the rigid viscosity of its law (mu_max / 2 with the
    series cap). Above :data:`RIGID_SHARE` the run is flagged ``mostly_rigid``.
    """
    law = problem.law
    n = law.num_cells
    share = law.rigid_share(problem.mu.x.array[:n], problem.tagged.num_cells)
    if share is None:
        return {"cells_at_cap_share": 0.0, "mostly_rigid": False, "rigid_viscosity_kPa_s": None}
    return {
        "cells_at_cap_share": share,
        "mostly_rigid": share > RIGID_SHARE,
        "rigid_viscosity_kPa_s": law.rigid_viscosity,
    }


def wellposedness(problem: SolvedProblem) -> tuple[fem.Function, dict]:
    """The per-cell ellipticity indicator of a solved problem and its summary (collective).

    Returns:
        (DG0 field ``ellipticity``, dict with ``law``, ``margin``, ``cell_mean``,
        ``ill_posed_share`` per cell group, ``ill_posed_cells`` and ``max_indicator``).
    """
    law = problem.law
    values = law.indicator()
    indicator = fem.Function(problem.mu.function_space, name="ellipticity")
    dofs = indicator.function_space.dofmap.list[: values.size, 0]
    indicator.x.array[dofs] = cell_law.finite(values)
    indicator.x.scatter_forward()
    comm = problem.comm
    report = {
        **law.bulk.wellposedness_record(),
        "more_than_one_solution": law.bulk.uniqueness,
        "cell_mean": law.cell_mean,
        "ill_posed_share": law.ill_posed_shares(values),
        "ill_posed_cells": comm.allreduce(int(np.count_nonzero(values >= 0)), op=MPI.SUM),
        "max_indicator": float(
            cell_law.finite(comm.allreduce(float(np.max(values, initial=-1.0)), op=MPI.MAX))
        ),
    }
    return indicator, report


def warn(
    problem: SolvedProblem, rigid: dict, report: dict, flow: dict, corner: dict | None = None
) -> None:
    """Console warnings (rank 0): nearly rigid, ill-posed cells, slow flow, an outlet spike.

    ``corner``: the peak wall stress's spike at the outlet edge (wall_peak.outlet_corner).
    """
    if problem.comm.rank != 0:
        return
    if corner:
        logger.warning(
            "warning: the largest wall stress, %.4g kPa at %.3g m, is the corner spike at the "
            "outlet edge (%.2gx the next facet's): singular there, it grows with refinement, so "
            "max_wall_stress_kPa is the peak beyond the corner, %.4g kPa at %.3g m",
            corner["kPa"],
            corner["height_m"],
            corner["kPa"] / corner["next_kPa"],
            corner["beyond_kPa"],
            corner["beyond_height_m"],
        )
    if flow["quasi_static_violated"]:
        logger.warning(
            "warning: the outlet Froude number v^2/(g D) is %.3g > %g with --inertia off: the "
            "paper's quasi-static (slow flow) assumption does not hold here, and the discharge "
            "is set by the fluidity, not by the flow; --inertia on keeps the convective term",
            flow["outlet_froude"],
            QUASI_STATIC_FROUDE,
        )
    if rigid["mostly_rigid"]:
        logger.warning(
            "warning: %.0f %% of the cells are at the viscosity cap (mu >= %g kPa s): the "
            "material is nearly rigid there and the computed velocities are a creep set by "
            "mu_max, not a flow of the model (refine the mesh, or check the parameters)",
            100 * rigid["cells_at_cap_share"],
            rigid["rigid_viscosity_kPa_s"],
        )
    if report.get("more_than_one_solution"):
        logger.warning("warning: %s", report["more_than_one_solution"])
    if report["ill_posed_cells"]:
        shares = ", ".join(f"{k} {100 * v:.1f} %" for k, v in report["ill_posed_share"].items())
        logger.warning(
            "warning: the steady equations are not elliptic in %d cells (%s) with law %r: there "
            "the discrete solution depends on the mesh; %s (docs/wellposedness.md)",
            report["ill_posed_cells"],
            shares,
            report["law"],
            problem.law.bulk.ill_posed_advice,
        )
