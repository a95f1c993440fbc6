"""Run a study file: its runs over MPI sub-communicators, resumable, into one CSV and run folders.

The output folder holds ``study.toml`` (a copy of the study), one folder per run under
``runs/`` (the outputs of :func:`silo_dolfinx.io.write_results` plus ``run.json``, the run's
row) and ``sweep.csv`` (all rows). A run whose ``run.json`` exists is finished and is not
redone (unless it ended in an unexpected error, not the solver's or the input's): after an
interruption the same command goes on where it stopped. A folder holding
something else, or another study, is refused before any mesh is built. Units: m, kPa, s.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from pathlib import Path

from mpi4py import MPI

from .companions import run_with_error_bar
from .errors import SolverError
from .io import write_results
from .parallel import check_ranks_per_run, map_runs, release_petsc, run_comms
from .simulation import error_bar_row, quiet_progress, run_row
from .study_file import Run, Study, StudyFileError
from .tables import write_rows

#: The file that marks a folder as the output of a study (it holds the study's text).
MARKER = ".silo-dolfinx-sweep"
ROW = "run.json"


def check_sweep_out(out: Path, study: Study) -> None:
    """Refuse an output folder that is not new, empty, or this study's own (rank 0).

    Raises:
        StudyFileError: naming --out and what is in the way.
    """
    if not out.exists():
        return
    if not out.is_dir():
        raise StudyFileError(f"--out {str(out)!r} is an existing file, not a folder")
    if not any(out.iterdir()):
        return
    marker = out / MARKER
    if not marker.is_file():
        raise StudyFileError(
            f"--out {str(out)!r} is not empty and not the output of a study: give a new folder"
        )
    if marker.read_text() != study.text:
        raise StudyFileError(
            f"--out {str(out)!r} holds the results of a different study: give a new folder "
            "(or the study file that made it, to resume)"
        )


def remove_stale_partials(runs: Path) -> None:
    """Remove the hidden partial folders an interrupted sweep left in its own runs/ folder.

    ``runs`` is inside a sweep folder of this program (checked: :func:`check_sweep_out`), and
    only names this program gives a run's unfinished results are removed.
    """
    for stale in runs.glob(".*.partial-*"):
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)


#: The stop of a row that is not a result: an error outside the solver and the input, e.g. a
#: collective broken when Ctrl-C ends the other ranks; such a run is run again on resume.
UNEXPECTED = "unexpected error"


def _finished(out: Path, study: Study) -> set[int]:
    rows = {r.index: out / "runs" / r.name / ROW for r in study.runs}
    return {i for i, row in rows.items() if row.is_file() and _is_result(row)}


def _is_result(row: Path) -> bool:
    try:
        return json.loads(row.read_text()).get("stop") != UNEXPECTED
    except (OSError, ValueError):
        return False


def _identity(r: Run) -> dict:
    """The columns that name a run: index, folder name and parameters."""
    return {"index": r.index, "run": r.name, **r.params}


def _row(result, r: Run, seconds: float) -> dict:
    """The run's parameters, its :func:`~silo_dolfinx.simulation.run_row` and error bars."""
    return {
        **_identity(r),
        "seconds": seconds,
        "ncells": result.problem.tagged.num_cells,
        **run_row(result),
        **error_bar_row(result),
    }


def run_one(r: Run, comm: MPI.Comm, out: Path, study: Study) -> dict:
    """Solve one run on ``comm``, write its folder, return its row (collective on ``comm``)."""
    folder = out / "runs" / r.name
    if comm.rank == 0:  # the row of an unexpected error before (ours): this run replaces it
        (folder / ROW).unlink(missing_ok=True)
    tic = time.perf_counter()
    try:
        result = run_with_error_bar(r.scene, comm, study.error_bar)
        row = _row(result, r, time.perf_counter() - tic)
        write_results(result, folder, study.outputs)
        comms = run_comms(result)
        del result
        release_petsc(comms)  # else each run's factors stay until the sweep ends
    except Exception as exc:  # noqa: BLE001 - a failed run is a row; the other groups go on
        kind = "error" if isinstance(exc, SolverError | ValueError) else UNEXPECTED
        row = {
            **_identity(r),
            "converged": False,
            "stop": kind,
            "reason": f"{type(exc).__name__}: {exc}",
            "seconds": time.perf_counter() - tic,
        }
    if comm.rank == 0:  # the row last, whole or not at all: it marks the run as finished
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{ROW}.partial"
        tmp.write_text(json.dumps(row, indent=1))
        os.replace(tmp, folder / ROW)
    return row


def run_cost(run: Run) -> float:
    """Relative cost of a run, for the time left: cells^1.2, or 1 on a user mesh.

    The exponent is measured on the flow-map study (0.38, 2.0 and 10.1 s a run at 520, 2080
    and 8320 cells), so that a sweep over refinements does not promise the fine runs at the
    coarse runs' pace.
    """
    g = run.scene.geometry
    return float(g.num_cells) ** 1.2 if hasattr(g, "num_cells") else 1.0


def _progress(done: int, total: int, skipped: int, start: float, spent: float, to_do: float):
    """One progress line; ``spent``, ``to_do``: the cost of the runs done now and still to do."""
    elapsed = time.perf_counter() - start
    left = f"about {elapsed / spent * to_do:.0f} s left" if spent > 0 else "time left: -"
    bar = "#" * int(30 * done / total) if total else ""
    print(
        f"\rsweep [{bar:<30}] {done}/{total} runs ({skipped} finished before), "
        f"{elapsed:.0f} s, {left}",
        end="" if done < total else "\n",
        file=sys.stderr,
        flush=True,
    )


def run_study(study: Study, out: Path, comm: MPI.Comm = MPI.COMM_WORLD, ranks_per_run: int = 1):
    """Run every unfinished run of ``study`` into ``out``; write sweep.csv (collective).

    Returns:
        On rank 0 the rows of all runs (finished before or now), in run order; None elsewhere.
    """
    try:  # bad input before anything is written; the same view of the path on every rank
        out = Path(out).resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop: RuntimeError before Python 3.13
        raise StudyFileError(f"--out {str(out)!r} cannot be resolved: {exc}") from None
    try:
        check_ranks_per_run(comm, ranks_per_run)
    except ValueError as exc:
        raise StudyFileError(str(exc)) from None
    problem = None
    if comm.rank == 0:
        try:
            check_sweep_out(out, study)
            (out / "runs").mkdir(parents=True, exist_ok=True)
            remove_stale_partials(out / "runs")
            (out / MARKER).write_text(study.text)
            shutil.copyfile(study.path, out / "study.toml")
        except StudyFileError as exc:
            problem = str(exc)
        except OSError as exc:
            problem = f"--out {str(out)!r} cannot be written: {exc.strerror or exc}"
        except Exception as exc:  # noqa: BLE001 - any error here must end every rank
            problem = f"--out {str(out)!r}: {type(exc).__name__}: {exc}"
    problem = comm.bcast(problem, root=0)
    if problem is not None:
        raise StudyFileError(problem)
    done = comm.bcast(_finished(out, study) if comm.rank == 0 else None, root=0)
    pending = [r for r in study.runs if r.index not in done]
    start, total = time.perf_counter(), len(study.runs)
    cost = [run_cost(r) for r in pending]

    def progress(now: int) -> None:
        _progress(len(done) + now, total, len(done), start, sum(cost[:now]), sum(cost[now:]))

    if comm.rank == 0:
        progress(0)
    try:
        with quiet_progress():
            map_runs(
                lambda r, sub: run_one(r, sub, out, study), pending, comm, ranks_per_run, progress
            )
    except ValueError as exc:  # ranks_per_run does not divide the ranks
        raise StudyFileError(str(exc)) from None
    rows = None
    if comm.rank == 0:
        rows = [json.loads((out / "runs" / r.name / ROW).read_text()) for r in study.runs]
        write_rows(rows, out / "sweep.csv", ["index", "run", *study.runs[0].params])
    return rows
