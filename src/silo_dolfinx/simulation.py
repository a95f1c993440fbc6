"""One run of a scene: mesh -> problem -> nonlinear solve -> quantities of interest."""

from __future__ import annotations

import contextlib
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from mpi4py import MPI

import dolfinx.mesh
import numpy as np
from dolfinx import fem

from . import assessment, quantities, wall_peak, wall_ratios
from .continuation import solve_cell_mean
from .errors import SolverError
from .history import SolveResult
from .meshes import (
    ChannelGeometry,
    FlatSiloGeometry,
    HopperGeometry,
    SiloGeometry,
    TaggedMesh,
    build_channel,
    build_flat,
    build_hopper,
    build_silo,
    read_msh,
)
from .meshes.circular import CircularGeometry, build_circular
from .meshes.rectangular import RectangularGeometry, build_rectangular
from .meshes.slab import SlabGeometry, build_slab
from .mixed_problem import MixedProblem
from .penalty_problem import PenaltyProblem
from .picard import solve_picard
from .pointwise import solve_pointwise
from .protocols import SolvedProblem
from .scene import Scene

logger = logging.getLogger(__name__)


@dataclass
class RunResult:
    """A solved scene with its profiles and quantities of interest.

    Attributes:
        scene: the scene that was run.
        problem: the discrete problem holding the fields u, p, mu.
        solve: convergence record of the nonlinear solve.
        wall: rows (height m, x m, sigma_n kPa, p kPa, tau kPa, n_y, D_II 1/s^2, slip m/s,
            tau / sigma_n, K) along the wall, sorted by height (columns
            :data:`quantities.WALL` (:func:`quantities.wall_stress`,
            :func:`wall_ratios.wall_ratios`; NaN where a ratio has no meaning).
        axis: rows (height m, u_y m/s) on the symmetry axis, sorted by height.
        qoi: quantities of interest (see :func:`wall_peak.quantities_of_interest`).
        top_flux: inflow through the top (positive in), same units as the discharge.
        wall_time_s: total wall time of the run (mesh, set-up, solve, post-processing), s.
        ellipticity: the per-cell ellipticity indicator (DG0; < 0 elliptic, >= 0 ill-posed).
        wellposedness: the law, its margin, the share of ill-posed cells per cell group and the
            largest indicator (see :func:`wellposedness`).
        rigidity: the share of cells at the viscosity cap and whether it exceeds
            :data:`~silo_dolfinx.assessment.RIGID_SHARE` (:mod:`silo_dolfinx.assessment`).
        inertia: whether the convective term was kept, the outlet Froude number and whether
            the slow-flow assumption is violated (:func:`silo_dolfinx.assessment.froude`).
        qoi_error: estimated discretisation error of each qoi (same keys and units), or None
            when no error bar was computed (:func:`silo_dolfinx.companions.run_with_error_bar`).
        error_bar: how the error bar was obtained (method, companion mesh, ratio, cost), or
            why there is none.
        flow_pattern: mass or funnel flow from the wall-layer speed in the hopper (see
            :func:`flow_pattern`); None for a user mesh.
        qoi_extrapolated: per smooth qoi, its three-grid extrapolated value, observed order
            and error bar (:func:`silo_dolfinx.error_bar.three_grid`), or None without an
            error bar.
        wall_ratios: the bin's and the hopper's mobilised wall friction and lateral pressure
            ratio K as resultant ratios (:func:`wall_ratios.section_averages`).
        cap_check: the change of each qoi when mu_max is 10 times larger
            (:func:`silo_dolfinx.cap_check.check_cap`, ``--cap-check on``), or None.
        outlet_corner: the largest wall stress when it is the corner spike at the outlet edge
            (left out of the qoi's peak, which is the peak beyond it:
            :func:`wall_peak.outlet_corner`), or None.
    """

    scene: Scene
    problem: SolvedProblem
    solve: SolveResult
    wall: np.ndarray
    axis: np.ndarray
    qoi: dict
    top_flux: float
    wall_time_s: float
    ellipticity: fem.Function
    wellposedness: dict
    rigidity: dict
    inertia: dict
    qoi_error: dict | None = None
    error_bar: dict = field(default_factory=lambda: {"method": "none"})
    flow_pattern: dict | None = None
    qoi_extrapolated: dict | None = None
    cap_check: dict | None = None
    wall_ratios: dict | None = None
    outlet_corner: dict | None = None


def build_mesh(scene: Scene, comm: MPI.Comm) -> TaggedMesh:
    """Mesh of the scene's geometry, or the user's ``.msh`` file."""
    g = scene.geometry
    if isinstance(g, SlabGeometry):  # before its base, SiloGeometry
        return build_slab(g, comm)
    if isinstance(g, RectangularGeometry):  # before its base, SiloGeometry
        return build_rectangular(g, comm)
    if isinstance(g, CircularGeometry):  # before its base, HopperGeometry
        return build_circular(g, comm)
    if isinstance(g, SiloGeometry):
        return build_silo(g, comm)
    if isinstance(g, HopperGeometry):
        return build_hopper(g, comm)
    if isinstance(g, ChannelGeometry):
        return build_channel(g, comm)
    if isinstance(g, FlatSiloGeometry):
        return build_flat(g, comm)
    return read_msh(Path(g), comm, 3 if scene.kinematics == "3d" else 2)


def check_axis(tagged: TaggedMesh, scene: Scene) -> None:
    """Axisymmetric scenes: the ``axis`` group must lie on r = 0 and the mesh in r >= 0.

    Raises ValueError on every rank (collective) otherwise.
    """
    if scene.kinematics == "3d":  # a user's mesh: its planes (ours are named by position)
        if isinstance(scene.geometry, str | Path):
            _check_planes(tagged)
        return
    if scene.kinematics != "axisymmetric" or "axis" not in tagged.groups:
        return
    mesh, comm = tagged.mesh, tagged.mesh.comm
    x = mesh.geometry.x[:, 0]
    facets = tagged.facet_tags.find(tagged.groups["axis"][1])
    nodes = dolfinx.mesh.entities_to_geometry(mesh, mesh.topology.dim - 1, facets).reshape(-1)
    on_axis = np.abs(x[nodes]).max(initial=0.0)
    on_axis = comm.allreduce(float(on_axis), op=MPI.MAX)
    lowest = comm.allreduce(float(x.min(initial=np.inf)), op=MPI.MIN)
    extent = comm.allreduce(float(np.abs(x).max(initial=0.0)), op=MPI.MAX)
    tol = 1e-9 * max(extent, 1.0)
    if on_axis > tol or lowest < -tol:
        raise ValueError(
            f"--mesh: in an axisymmetric scene the 'axis' group must lie on x = 0 (r = 0) and the "
            f"mesh in x >= 0; its axis reaches |x| = {on_axis:.4g} m and the mesh x = "
            f"{lowest:.4g} m"
        )


def _check_planes(tagged: TaggedMesh) -> None:
    """3D: the symmetry planes ``axis`` and ``side`` must lie on x = 0 and y = 0 (collective)."""
    mesh, comm = tagged.mesh, tagged.mesh.comm
    extent = comm.allreduce(float(np.abs(mesh.geometry.x).max(initial=0.0)), op=MPI.MAX)
    for name, axis in (("axis", 0), ("side", 1)):
        if name not in tagged.groups:
            continue
        facets = tagged.facets(name)
        nodes = dolfinx.mesh.entities_to_geometry(mesh, mesh.topology.dim - 1, facets).reshape(-1)
        off = comm.allreduce(float(np.abs(mesh.geometry.x[nodes, axis]).max(initial=0.0)), MPI.MAX)
        if off > 1e-9 * max(extent, 1.0):
            raise ValueError(
                f"--mesh: in a 3D scene the '{name}' group is a symmetry plane and must lie on "
                f"{'xy'[axis]} = 0; it reaches |{'xy'[axis]}| = {off:.4g} m"
            )


def run(
    scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD, start: SolvedProblem | None = None
) -> RunResult:
    """Solve a scene with the solver of its numerics and evaluate its quantities.

    Args:
        scene: the validated scene.
        comm: the communicator of the run.
        start: a solved problem on a coarser mesh of the same domain; the solve starts from
            its interpolated state (:mod:`silo_dolfinx.transfer`) with ``--viscosity
            pointwise``, ``--continuation floor`` and the default solver where
            :func:`silo_dolfinx.sequencing.sequenced` allows it; the others start from mu0.

    Raises:
        ValueError: the mesh lacks a required physical group (before any solve).
        SolverError: NaN/Inf or a linear solver breakdown during the solve.
    """
    begin = time.perf_counter()
    tagged = build_mesh(scene, comm)
    check_axis(tagged, scene)
    mesh_time = time.perf_counter() - begin
    if comm.rank == 0:
        logger.info("building the forms (compiled on the first run only, then cached: ~6 s)")
    problem, solve = _solve(tagged, scene, start)
    wall = quantities.wall_stress(problem)
    planar = tagged.mesh.geometry.dim == 2  # the wall ratios' sections are 2D (none in 3D yet)
    ratios = wall_ratios.wall_ratios(problem, wall) if planar else np.full((len(wall), 2), np.nan)
    wall = np.column_stack([wall, ratios])
    axis = quantities.axis_velocity(problem)
    discharge = quantities.boundary_flux(problem, "outlet")
    top_flux = -quantities.boundary_flux(problem, "top")
    corners = scene.wall_friction != "coulomb"  # the Coulomb wall's peak leaves them out
    corner = wall_peak.outlet_corner(wall) if planar and corners else None
    qoi = wall_peak.quantities_of_interest(
        wall,
        axis,
        discharge,
        problem.kin.axisymmetric,
        corners=corners,
        outlet_spike=corner,
        profile=planar,
    )
    problem.times["mesh"] = mesh_time
    if not all(math.isfinite(v) for v in qoi.values()):
        raise SolverError(f"quantities of interest are not finite: {qoi}")
    indicator, report = assessment.wellposedness(problem)
    rigid = assessment.rigidity(problem)
    flow = assessment.flow_pattern(scene, problem, axis)
    flow = assessment.flow_verdict(flow, None, 1.0) if flow else None  # a bar: companions
    inertia = assessment.froude(scene, problem, qoi)
    assessment.warn(problem, rigid, report, inertia, corner)
    return RunResult(
        scene,
        problem,
        solve,
        wall,
        axis,
        qoi,
        top_flux,
        time.perf_counter() - begin,
        indicator,
        report,
        rigid,
        inertia,
        flow_pattern=flow,
        wall_ratios=wall_ratios.section_averages(wall, problem.kin.axisymmetric)
        if planar
        else None,
        outlet_corner=corner,
    )


def _solve(tagged: TaggedMesh, scene: Scene, start) -> tuple[SolvedProblem, SolveResult]:
    """The problem of the scene's solver, solved: (problem, record)."""
    num = scene.numerics
    if num.solver == "picard":
        problem = PenaltyProblem(tagged, scene)
        return problem, solve_picard(problem, num.epsilon, num.max_iterations, num.mu0, num.rtol)
    problem = MixedProblem(tagged, scene)
    if num.viscosity == "pointwise":
        coarse = start if isinstance(start, MixedProblem) else None
        return problem, solve_pointwise(problem, num, coarse)
    coarse = start if isinstance(start, MixedProblem) else None
    return problem, solve_cell_mean(problem, num, coarse)


@contextlib.contextmanager
def quiet_progress():
    """Silence the progress log of the solvers and of :func:`run` (warnings too) for a block."""
    names = ("newton", "picard", "pointwise", "simulation", "assessment")
    loggers = [logging.getLogger(f"silo_dolfinx.{m}") for m in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def run_row(result: RunResult) -> dict:
    """The solve record, cap and ill-posed shares (%) and qoi of a run, as one table row."""
    s = result.solve
    return {
        "converged": s.converged,
        "stop": s.stop.value,
        "reason": s.reason,
        "iterations": s.iterations,
        "linear_solves": s.linear_solves,
        "residual": s.residual,
        "cells_at_cap_percent": 100.0 * result.rigidity["cells_at_cap_share"],
        "outlet_froude": result.inertia["outlet_froude"],
        "law": result.wellposedness["law"],
        "cell_mean": result.wellposedness["cell_mean"],
        **{
            f"ill_posed_{k}_percent": 100.0 * v
            for k, v in result.wellposedness["ill_posed_share"].items()
        },
        **result.qoi,
        **(
            {
                "flow_pattern": result.flow_pattern["pattern"],
                "flow_verdict": result.flow_pattern["verdict"],
                "wall_speed_ratio": result.flow_pattern["min_ratio"],
                "wall_speed_ratio_error": result.flow_pattern["min_ratio_error"],
            }
            if result.flow_pattern
            else {}
        ),
    }


def error_bar_row(result: RunResult) -> dict:
    """A run's error bars and extrapolated values as table columns (absent where none).

    Columns ``<qoi>_error``, ``<qoi>_extrapolated`` and ``<qoi>_extrapolated_error``.
    """
    row = {f"{k}_error": v for k, v in (result.qoi_error or {}).items()}
    for k, v in (result.qoi_extrapolated or {}).items():
        row[f"{k}_extrapolated"], row[f"{k}_extrapolated_error"] = v["value"], v["error"]
    return row
