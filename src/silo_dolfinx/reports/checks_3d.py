"""The 3D scenes against the 2D ones: the checks that 3D is right ([3d], #25 item 2).

The centric circular silo (:mod:`silo_dolfinx.meshes.circular`, a quarter in hexahedra) against
the axisymmetric scene of the same profile: different meshes of the same domain, so the two
agree to within their discretisation errors: each run carries its own error bar. A slab is the
plane silo extruded in depth between frictionless front and back walls
(:mod:`silo_dolfinx.meshes.slab`). The plane solution, constant in depth, also solves the 3D
discrete problem when the law is the same in both: the slab's qoi then equal the plane's to
the solver's tolerance. The well-posed law is not the same: its ellipticity guard takes the
worst case of its kinematics, kappa = 4 in the plane and 3 in 3D (docs/wellposedness.md), so
its slab differs by what that guard changes. Every scene runs through
:func:`~silo_dolfinx.simulation.run`. Units: m, kPa, s.
"""

from __future__ import annotations

import dataclasses
import math
import time

from mpi4py import MPI

from ..cases import case_scene
from ..companions import run_with_error_bar
from ..meshes.circular import CircularGeometry
from ..meshes.slab import SlabGeometry
from ..parallel import release_petsc, run_comms
from ..scene import Scene
from ..simulation import run
from ..tables import markdown_table

#: The qoi compared (the plane discharge is per unit depth; the slab's is divided by its depth).
QOI = ("max_wall_stress_kPa", "discharge", "axis_velocity_outlet_m_s")


def slab_scene(plane: Scene, depth: float = 0.1, n_depth: int = 1) -> Scene:
    """The slab of a plane silo scene: the same law, numerics and profile, in 3D.

    The pressure element is the plane scene's (``auto`` would be P1disc in 3D): the same
    discretisation, so that the slab can equal the plane.
    """
    fields = {f.name: getattr(plane.geometry, f.name) for f in dataclasses.fields(plane.geometry)}
    geometry = SlabGeometry(**fields, depth=depth, n_depth=n_depth)
    numerics = dataclasses.replace(plane.numerics, pressure_element=plane.pressure_element)
    return dataclasses.replace(plane, kinematics="3d", geometry=geometry, numerics=numerics)


def circular_scene(axisymmetric: Scene) -> Scene:
    """The centric circular silo of an axisymmetric hopper scene, in 3D (a quarter).

    Its pressure element is the scene's choice; ``auto`` gives P1disc in 3D (and DQ1 in the
    axisymmetric scene).
    """
    fields = {
        f.name: getattr(axisymmetric.geometry, f.name)
        for f in dataclasses.fields(axisymmetric.geometry)
    }
    return dataclasses.replace(axisymmetric, kinematics="3d", geometry=CircularGeometry(**fields))


def solve_qoi(scene: Scene, comm: MPI.Comm) -> tuple[dict, dict]:
    """Run a scene (:func:`~silo_dolfinx.simulation.run`); its qoi and solve record."""
    tic = time.perf_counter()
    result = run(scene, comm)
    info = dict(
        converged=result.solve.converged,
        steps=result.solve.iterations,
        residual=result.solve.residual,
        ndofs=result.problem.ndofs_total,
        seconds=comm.allreduce(time.perf_counter() - tic, op=MPI.MAX),
    )
    qoi, comms = result.qoi, run_comms(result)
    del result
    release_petsc(comms)  # else every run's factors stay until the report ends
    return qoi, info


def measure(refinement: int, law: str, pressure_element: str, comm: MPI.Comm) -> dict:
    """One row: the plane silo and its slab at this refinement, law and pressure element."""
    plane = case_scene("silo", refinement=refinement, law=law, pressure_element=pressure_element)
    row = dict(refinement=refinement, law=law, pressure_element=pressure_element)
    for name, scene in (("plane", plane), ("slab", slab_scene(plane))):
        qoi, info = solve_qoi(scene, comm)
        row.update({f"{name}_{k}": v for k, v in {**qoi, **info}.items()})
    for key in QOI:
        a, b = row[f"plane_{key}"], row[f"slab_{key}"]
        row[f"difference_{key}"] = (b - a) / abs(a)
    return row


def measure_circular(refinement: int, comm: MPI.Comm, bin_height: float = 0.0) -> dict:
    """One row: the axisymmetric hopper (with a bin) with its error bar and its circular silo."""
    axi = case_scene("hopper", refinement=refinement, bin_height=bin_height)
    row = dict(refinement=refinement, bin_height=bin_height)
    tic = time.perf_counter()
    ref = run_with_error_bar(axi, comm, mode="on")
    row["axi_seconds"] = comm.allreduce(time.perf_counter() - tic, op=MPI.MAX)
    row["axi_ndofs"] = ref.problem.ndofs_total
    tic = time.perf_counter()
    got = run_with_error_bar(circular_scene(axi), comm, mode="on")
    row["circular_seconds"] = comm.allreduce(time.perf_counter() - tic, op=MPI.MAX)
    row["circular_ndofs"] = got.problem.ndofs_total
    row["circular_cells"] = got.problem.tagged.num_cells
    row["converged"] = ref.solve.converged and got.solve.converged
    row["axi_steps"], row["circular_steps"] = ref.solve.iterations, got.solve.iterations
    for key in QOI:
        a, b = ref.qoi[key], got.qoi[key]
        err = (ref.qoi_error or {}).get(key, math.nan)
        err3 = (got.qoi_error or {}).get(key, math.nan)
        row.update({f"axi_{key}": a, f"axi_{key}_error": err, f"circular_{key}": b})
        row[f"circular_{key}_error"] = err3
        row[f"difference_{key}"] = (b - a) / abs(a)
        row[f"within_{key}"] = bool(abs(b - a) <= min(err, err3))
    comms = run_comms(ref) + run_comms(got)
    del ref, got
    release_petsc(comms)
    return row


def report(rows: list[dict], circular: list[dict] | None = None) -> str:
    """docs/accuracy/checks_3d.md from the measured rows (slab, then circular)."""
    lines = [
        "# The 3D scenes against the 2D ones ([3d], #25 item 2)",
        "",
        "Generated by `mpiexec -n 2 python scripts/checks_3d.py --out docs/accuracy`",
        "(`silo_dolfinx.reports.checks_3d`), the solver's own problem and Newton solve.",
        "",
    ]
    if circular:
        lines += [
            "## The centric circular silo against the axisymmetric scene",
            "",
            "The default hopper (cone of 20°, outlet radius 0.15 m, 3.5 m high, wall layer of",
            "0.02 m with φ_w = 15°, the well-posed law: κ = 3 in both kinematics), alone and under",
            "a cylindrical bin (a circular silo), and a quarter",
            "of it in hexahedra (O-grid sections on the axisymmetric mesh's rows, symmetry planes",
            "x = 0 and y = 0, the wall a polygon of 2·n_core sides), both run by `run`; the",
            "two runs each with its error bar (`--error-bar on`; the 3D companions halve every",
            "count, a cell-size ratio of the cube root of the cell counts), each with its default",
            "pressure (DQ1 axisymmetric, P1disc in 3D). Different meshes and elements of one",
            "domain: they must agree within the discretisation error.",
            "",
        ]
        head = [
            "bin height (m)",
            "r",
            "cells (3D)",
            "unknowns axi / 3D",
            "steps axi / 3D",
            "s axi / 3D (each with its bar)",
        ]
        head += [f"{k}: axi ± bar, 3D ± bar, difference" for k in QOI]
        table = []
        for r in circular:
            cells = [
                f"{r['bin_height']:g}",
                r["refinement"],
                r["circular_cells"],
                f"{r['axi_ndofs']} / {r['circular_ndofs']}",
                f"{r['axi_steps']} / {r['circular_steps']}",
                f"{r['axi_seconds']:.1f} / {r['circular_seconds']:.1f}",
            ]
            for key in QOI:
                inside = "inside both bars" if r[f"within_{key}"] else "OUTSIDE a bar"
                cells.append(
                    f"{r[f'axi_{key}']:.5g} ± {r[f'axi_{key}_error']:.2g}, "
                    f"{r[f'circular_{key}']:.5g} ± {r[f'circular_{key}_error']:.2g}, "
                    f"{100 * r[f'difference_{key}']:+.2f} % ({inside})"
                )
            table.append(cells)
        lines += markdown_table(head, table) + [""]
    lines += [
        "## The slab against the plane silo",
        "",
        "The default plane silo and the same profile extruded",
        "0.1 m in depth (one layer of hexahedra, Q2 velocity, the volumetric term on the",
        "reduced 2×2×2 rule, the wall layer in 3D) between frictionless front and back walls",
        "(u_y = 0, no shear), each solved by the solver's own Newton solve to 1e-8; the slab's",
        "discharge is per unit depth. With the paper's law (eq. 19, the same in the plane and in",
        "3D) the slab must equal the plane to the solver's tolerance; the well-posed law's",
        "guard is kappa = 4 in the plane and 3 in 3D, so its slab differs by that guard's effect.",
        "",
    ]
    head = ["law", "pressure", "r", "unknowns plane / slab", "steps plane / slab", "slab s"]
    head += [f"{k}: plane, slab, difference" for k in QOI]
    table = []
    for r in rows:
        cells = [
            r["law"],
            r["pressure_element"],
            r["refinement"],
            f"{r['plane_ndofs']} / {r['slab_ndofs']}",
            f"{r['plane_steps']} / {r['slab_steps']}",
            f"{r['slab_seconds']:.1f}",
        ]
        for key in QOI:
            cells.append(
                f"{r[f'plane_{key}']:.6g}, {r[f'slab_{key}']:.6g}, "
                f"{100 * r[f'difference_{key}']:+.1e} %"
            )
        table.append(cells)
    return "\n".join(lines + markdown_table(head, table)) + "\n"
