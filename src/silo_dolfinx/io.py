"""Writing a run: CSV profiles, history, summary.json, VTX fields and quick plots.

Everything goes into a hidden sibling folder first and is moved into place only when complete,
so a failed run leaves no half-written results.
"""

from __future__ import annotations

import csv
import datetime
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from mpi4py import MPI
from petsc4py import PETSc

import dolfinx
import numpy as np

from . import __version__, cell_fields, plots, quantities, show
from .outdir import MARKER, OUTPUTS, PARTIAL, check_outputs, partial_folder, replaceable
from .simulation import RunResult
from .standards import lateral_pressure_ratio, reference_curves


def summary(result: RunResult) -> dict:
    """The summary.json content of a run."""
    s, sv = result.scene, result.solve
    pb = result.problem
    return {
        "scene": s.name,
        "command": " ".join(sys.argv),
        "timestamp": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "parameters": s.parameters(),
        "versions": {
            "silo_dolfinx": __version__,
            "git_commit": _git_commit(),
            "dolfinx": dolfinx.__version__,
            "petsc": ".".join(map(str, PETSc.Sys.getVersion())),
        },
        "mpi_size": pb.comm.size,
        "ncells": pb.tagged.num_cells,
        "ndofs": pb.ndofs,
        "solver": sv.solver,
        "ndofs_total": pb.ndofs_total,
        "iterations": sv.iterations,
        "linear_solves": sv.linear_solves,
        "converged": sv.converged,
        "stop": sv.stop.value,
        "reason": sv.reason,
        "residual": sv.residual,
        "wall_time_s": result.wall_time_s,
        "solve_time_s": sv.wall_time_s,
        "phase_times_s": dict(pb.times),
        "top_inflow": result.top_flux,
        "qoi": result.qoi,
        "qoi_error": result.qoi_error,
        "qoi_extrapolated": result.qoi_extrapolated,
        "error_bar": result.error_bar,
        "discharge_unit": quantities.discharge_unit(result.scene),
        "wellposedness": result.wellposedness,
        "rigidity": result.rigidity,
        "inertia": result.inertia,
        "flow_pattern": result.flow_pattern,
        "cap_check": result.cap_check,
        "wall_ratios": result.wall_ratios,
        "outlet_corner": result.outlet_corner,
        "wall_slip_velocity_m_s": _slip_velocity(result),
        "residual_history": [h.residual for h in sv.history],
    }


def _slip_velocity(result: RunResult) -> float | None:
    """The Coulomb wall's slip regularisation the run was solved with, m/s (None: no slip)."""
    slip = getattr(result.problem, "slip_constant", None)
    return None if slip is None else float(slip.value)


def _git_commit() -> str | None:
    """The commit of the source tree this package runs from, if it is a git checkout."""
    try:
        out = subprocess.run(
            ["git", "-C", str(Path(__file__).resolve().parent), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


#: The wall.csv columns and the rows of :attr:`RunResult.wall` they hold (not the normal).
WALL_COLUMNS = [
    "height_m",
    "x_m",
    "sigma_n_kPa",
    "p_kPa",
    "tau_kPa",
    "slip_m_s",
    "tau_over_sigma_n",
    "K",
]
_W = quantities.WALL
WALL_KEPT = [_W.height, _W.x, _W.sigma_n, _W.p, _W.tau, _W.slip, _W.friction, _W.K]
#: In 3D also the wall facet's y and its angle from the x axis (the side of an eccentric
#: outlet) about the centre of its horizontal section (the silo axis in a bin, the centre of
#: the oblique cone's section in its hopper), degrees.
WALL_COLUMNS_3D = [*WALL_COLUMNS, "y_m", "angle_deg"]


def wall_rows(result: RunResult) -> tuple[list[str], np.ndarray]:
    """The wall.csv header and rows of a run (in 3D with y and the angle about the section)."""
    rows = result.wall[:, WALL_KEPT]
    if result.problem.tagged.mesh.geometry.dim == 2:
        return WALL_COLUMNS, rows
    x, y, z = (result.wall[:, k] for k in (_W.x, _W.y, _W.height))
    angle = getattr(result.scene.geometry, "wall_angle_deg", None)
    degrees = angle(x, y, z) if angle is not None else np.degrees(np.arctan2(y, x))
    return WALL_COLUMNS_3D, np.column_stack([rows, y, degrees])


def _blank_nan(rows: np.ndarray) -> list[list]:
    """Rows for a CSV file with an empty cell where a value has no meaning (NaN)."""
    return [["" if np.isnan(v) else float(v) for v in row] for row in rows]


def _write_csv(path: Path, header: list[str], rows) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def write_results(result: RunResult, out: str | Path, outputs: tuple[str, ...] = OUTPUTS) -> Path:
    """Write the chosen outputs of a run into folder ``out`` (collective).

    Args:
        result: the run.
        out: output folder; replaced as a whole if it is empty or a previous results folder
            (:mod:`silo_dolfinx.outdir`), else refused.
        outputs: any of ``csv`` (wall.csv, axis.csv, history.csv), ``summary`` (summary.json),
            ``fields`` (u.bp with the Q2 velocity, cells.bp with DG0 p, mu and the ellipticity
            indicator, for ParaView with ADIOS2; cells.vtu with the same per cell, the velocity
            at the cell centres, for any VTK reader and ``silo-dolfinx show``) and
            ``plots`` (wall.png, axis.png).

    Returns:
        The output folder.
    """
    check_outputs(outputs)
    comm = result.problem.comm
    out = Path(out).resolve()
    tmp = problem = None
    if comm.rank == 0:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = partial_folder(out)
            os.chmod(tmp, 0o755)
        except OSError as exc:
            problem = f"--out {str(out)!r} cannot be written: {exc}"
    tmp, problem = comm.bcast((tmp, problem), root=0)
    if problem is not None:
        raise ValueError(problem)
    tmp = Path(tmp)
    error = None
    try:
        if "fields" in outputs:
            _write_fields(result, tmp)
        if comm.rank == 0:
            _write_rank0(result, tmp, outputs)
    except Exception as exc:  # noqa: BLE001 - re-raised below on every rank
        error = exc
    failed = comm.allreduce(error is not None, op=MPI.LOR)
    refused = None
    if comm.rank == 0:
        if failed:
            shutil.rmtree(tmp, ignore_errors=True)
        elif not replaceable(out):  # checked before the run too; never delete what we did not make
            shutil.rmtree(tmp, ignore_errors=True)
            refused = f"--out {str(out)!r} is not a results folder of silo-dolfinx: not replaced"
        else:
            (tmp / MARKER).write_text("results of silo-dolfinx; a run may replace this folder\n")
            if out.exists():
                shutil.rmtree(out)
            os.replace(tmp, out)
        PARTIAL.discard(Path(tmp))
    refused = comm.bcast(refused, root=0)
    if failed:
        raise error if error is not None else RuntimeError("writing results failed on another rank")
    if refused:
        raise ValueError(refused)
    return out


def _write_fields(result: RunResult, folder: Path) -> None:
    pb = result.problem
    fields = cell_fields.cell_fields(pb, result.ellipticity)  # collective
    if pb.comm.rank == 0:
        show.write_vtu(fields, folder / show.VTU)
    with dolfinx.io.VTXWriter(pb.comm, folder / "u.bp", [pb.u], engine="BP4") as vtx:
        vtx.write(0.0)
    with dolfinx.io.VTXWriter(
        pb.comm, folder / "cells.bp", [pb.p, pb.mu, result.ellipticity], engine="BP4"
    ) as vtx:
        vtx.write(0.0)


def _write_rank0(result: RunResult, folder: Path, outputs: tuple[str, ...]) -> None:
    if "csv" in outputs:
        header, rows = wall_rows(result)
        _write_csv(folder / "wall.csv", header, _blank_nan(rows))
        _write_csv(folder / "axis.csv", ["height_m", "u_y_m_s"], result.axis)
        _write_csv(
            folder / "history.csv",
            [
                "iteration",
                "relative_change",
                "residual",
                "viscosity_low_kPa_s",
                "viscosity_high_kPa_s",
                "seconds",
            ],
            [
                [h.iteration, h.change, h.residual, h.viscosity_low, h.viscosity_high, h.seconds]
                for h in result.solve.history
            ],
        )
    if "summary" in outputs:
        with open(folder / "summary.json", "w") as f:
            json.dump(summary(result), f, indent=2, default=_json_default)
    if "plots" in outputs:
        wall_figure(result, folder / "wall.png")
        plots.axis_plot(
            result.axis, folder / "axis.png", run_label(result) + _error_caption(result)
        )


def wall_figure(result: RunResult, path: Path, prefix: str = "") -> None:
    """The run's wall plot: EN 1991-4 curves, the junction, the peak with its error bar."""
    junction = getattr(result.scene.geometry, "junction_height", None)
    refs, _ = reference_curves(result.scene)
    err, q = result.qoi_error, result.qoi
    keys = ("max_wall_stress_kPa", "max_wall_stress_height_m")
    peak = (*(q[k] for k in keys), *(err[k] for k in keys)) if err else None
    title = prefix + run_label(result) + _error_caption(result)
    plots.wall_plot(result.wall, path, title, junction, refs, peak, given_ratios(result.scene))


def given_ratios(scene) -> tuple[float | None, float | None]:
    """The wall friction tan(phi_w) the user gave and EN 1991-4's K of the bulk (None: no angle)."""
    try:
        return scene.wall_friction_coefficient, lateral_pressure_ratio(
            scene.bulk.friction_angle_deg
        )
    except ValueError:  # a law without a friction angle
        return None, None


def run_label(result: RunResult) -> str:
    """Scene, mesh, solver, law and converged / not: the caption of every figure of a run."""
    s = result.solve
    ncells = result.problem.tagged.num_cells
    state = "converged" if s.converged else "NOT converged"
    return (
        f"{result.scene.name}, {ncells} cells, {s.solver}, law "
        f"{result.wellposedness['law']}: {state} (residual {s.residual:.1e})"
    )


def qoi_lines(result: RunResult) -> list[str]:
    """The qoi as text lines, each with its error bar and extrapolated value when there are."""
    unit = {"discharge": " " + quantities.discharge_unit(result.scene)}
    err, ext = result.qoi_error or {}, result.qoi_extrapolated or {}
    lines = []
    for k, v in result.qoi.items():
        line = f"  {k:<28s} {v:.6g}" + (f" +- {err[k]:.2g}" if k in err else "")
        if k in ext:
            e = ext[k]
            line += f"   extrapolated {e['value']:.6g} +- {e['error']:.2g} (order {e['order']:.2f})"
        lines.append(line + unit.get(k, ""))
    flow = result.inertia
    lines.append(
        f"  {'outlet_froude':<28s} {flow['outlet_froude']:.3g}"
        f"   (v^2/(g D), inertia {'on' if flow['inertia'] else 'off'})"
    )
    if result.flow_pattern:
        lines.append(flow_pattern_line(result.flow_pattern))
    if result.cap_check is not None:
        lines.append(cap_line(result.cap_check, result.qoi))
    lines += wall_ratio_lines(result)
    if err:
        lines.append(error_bar_line(result.error_bar))
    return lines


def error_bar_line(bar: dict) -> str:
    """How the error bars were made and how they measured against fine-mesh references."""
    grids = "three grids where monotone" if "orders" in bar else "two grids"
    m = bar["measured"]
    return (
        f"  (+- estimated error: grid convergence index, {grids}; against fine-mesh references "
        f"such bars bracketed the error in {100 * m['reliability']:.0f} % of {m['checks']} "
        f"checks, median {m['median_effectivity']:.1f} x the error: docs/accuracy/error_bars.md)"
    )


def wall_ratio_lines(result: RunResult) -> list[str]:
    """The bin's and the hopper's mobilised wall friction and K against the law's tan(phi_w)."""
    mu_w, _ = given_ratios(result.scene)
    given = f", given tan(phi_w) = {mu_w:.3g}" if mu_w is not None else ""
    lines = []
    for name, part in (result.wall_ratios or {}).items():
        if part is not None:
            lines.append(
                f"  {name + '_wall_friction':<28s} {part['wall_friction']:.3g}   (tau/sigma_n "
                f"resultants{given}); K {part['K']:.3g}"
            )
    return lines


def cap_line(check: dict, qoi: dict) -> str:
    """The qoi's changes with mu_max x FACTOR, as % of each qoi (``--cap-check on``)."""
    head = f"  {'cap_check':<28s} "
    if check["change"] is None:
        return head + f"no change measured: {check['why']}"
    changes = ", ".join(
        f"{k} {100 * v / abs(qoi[k]):.2g} %" for k, v in check["change"].items() if qoi[k]
    )
    return head + f"with mu_max x {check['factor']:g}: {changes}"


def flow_pattern_line(flow: dict) -> str:
    """The verdict with the wall/axis speed ratio, its bar and the threshold ([trust] item 2)."""
    bar = flow.get("min_ratio_error")
    ratio = f"{flow['min_ratio']:.3g}" + (f" +- {bar:.2g}" if bar is not None else " (no bar)")
    rigid = f", {flow['rigid_cells']} rigid wall-layer cells" if flow["rigid_cells"] else ""
    return (
        f"  {'flow_pattern':<28s} {flow['verdict']}   (wall/axis speed ratio {ratio} in the "
        f"hopper against {flow['stagnant_fraction']:g}{rigid})"
    )


def _error_caption(result: RunResult) -> str:
    """Second caption line: the peak wall stress and the discharge with their error bars."""
    err = result.qoi_error
    if not err:
        return "\nno error bar (summary.json: error_bar)" + _warning_caption(result)
    q = result.qoi
    unit = quantities.discharge_unit(result.scene)
    ext = (result.qoi_extrapolated or {}).get("discharge")
    extrapolated = f", extrapolated {ext['value']:.3g} ± {ext['error']:.2g}" if ext else ""
    return (
        f"\npeak {q['max_wall_stress_kPa']:.4g} ± {err['max_wall_stress_kPa']:.2g} kPa, "
        f"discharge {q['discharge']:.3g} ± {err['discharge']:.2g} {unit}{extrapolated} "
        "(± est. error)"
    ) + _warning_caption(result)


def _warning_caption(result: RunResult) -> str:
    """The console's warnings in a word each: rigid, ill-posed, quasi-static violated, funnel."""
    words = []
    if result.rigidity.get("mostly_rigid"):
        words.append(f"{100 * result.rigidity['cells_at_cap_share']:.0f} % of cells rigid")
    if result.wellposedness.get("ill_posed_cells"):
        words.append(f"{result.wellposedness['ill_posed_cells']} ill-posed cells")
    if result.inertia.get("quasi_static_violated"):
        words.append(f"outlet Froude {result.inertia['outlet_froude']:.2g} with inertia off")
    if result.flow_pattern and result.flow_pattern["verdict"] != "mass flow":
        words.append(f"flow pattern: {result.flow_pattern['verdict']}")
    return "\nwarning: " + "; ".join(words) if words else ""


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {obj!r}")
