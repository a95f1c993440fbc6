"""[robust-2] item 1: Ctrl-C on a sweep under ``mpiexec -n 2`` ends every rank, then resumes.

A sweep of small silo runs is started as its own ``mpiexec -n 2`` job and sent SIGINT (as a
terminal's Ctrl-C reaches mpiexec) at two moments: during the start (imports, form
compilation) and amid the runs. Each time every rank must end within seconds with exit 130,
leave no hidden partial folder, and the same command must then finish the study. The mutation
this catches: without the abort in ``cli.main`` one rank waits in the progress barrier of
``parallel.map_runs`` forever (measured: 2 of 4 tries hung for 10 minutes), and without the
registry of ``outdir.PARTIAL`` a ``.NNNN_*.partial-*`` folder stays behind.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from silo_dolfinx.sweep import ROW
from silo_dolfinx.tables import read_rows

STUDY = """
[study]
case = "silo"
outputs = "summary,csv"
error_bar = "off"

[fixed]
refinement = 2

[grid]
gamma = [0.5, 0.7, 1.0, 1.4, 2.0, 2.8]
"""
#: When SIGINT is sent: once the sweep has started (its folder is made, the first runs begin),
#: and once the first run has finished (its row is written: the groups are in their runs or in
#: the progress barrier); the most an interrupted job may then take.
MOMENTS = ("start", "amid the runs")
ENDS_WITHIN = 15.0


def _sweep_command(study: Path, out: Path) -> list[str]:
    mpiexec = Path(sys.executable).with_name("mpiexec")
    cli = ["-m", "silo_dolfinx", "sweep", str(study), "--out", str(out)]
    return [str(mpiexec), "-n", "2", sys.executable, *cli]


def _clean_env() -> dict:
    """This process's environment without the MPI launcher's variables (a nested job)."""
    return {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("PMI_", "HYDRA_", "MPIR_", "MPI_LOCAL"))
    }


def _partials(out: Path) -> list[Path]:
    return [p for p in out.rglob("*") if ".partial" in p.name] if out.exists() else []


def _wait_for(moment: str, out: Path, job: subprocess.Popen) -> None:
    """Until the sweep has started (its folder holds the study: the ranks are past their
    imports, in the first runs) or, amid the runs, until the first run's row is written."""
    marker = "study.toml" if moment == "start" else f"runs/*/{ROW}"
    before = len(list(out.glob(marker)))  # rows of an earlier attempt do not count
    end = time.perf_counter() + 120
    while len(list(out.glob(marker))) <= before and job.poll() is None:
        if time.perf_counter() > end:
            return
        time.sleep(0.02)


def _interrupt_then_resume(tmp: Path) -> list[str]:
    """Return what failed (empty: everything held)."""
    study = tmp / "ctrl_c.toml"
    study.write_text(STUDY)
    out, failures = tmp / "swept", []
    for moment in MOMENTS:
        job = subprocess.Popen(
            _sweep_command(study, out),
            env=_clean_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,  # its launcher signals its own process group, not ours
        )
        _wait_for(moment, out, job)
        job.send_signal(signal.SIGINT)
        sent = time.perf_counter()
        try:
            _, err = job.communicate(timeout=ENDS_WITHIN)
        except subprocess.TimeoutExpired:
            job.kill()
            job.communicate()
            failures.append(f"SIGINT ({moment}): still running after {ENDS_WITHIN} s")
            continue
        took = time.perf_counter() - sent
        if job.returncode not in (130, 0):  # 0: the study had finished before the signal
            failures.append(f"SIGINT ({moment}): exit {job.returncode} ({took:.1f} s): {err}")
        if _partials(out):
            failures.append(f"SIGINT ({moment}): left {_partials(out)}")
    done = subprocess.run(
        _sweep_command(study, out),
        env=_clean_env(),
        capture_output=True,
        text=True,
        timeout=300,
        start_new_session=True,
    )
    if done.returncode != 0:
        failures.append(f"resume: exit {done.returncode}: {done.stderr[-500:]}")
    else:
        rows = read_rows(out / "sweep.csv")
        if len(rows) != 6 or not all(r["converged"] for r in rows):
            failures.append(f"resume: {len(rows)} rows, converged {[r['converged'] for r in rows]}")
    return failures


@pytest.mark.skipif(
    not Path(sys.executable).with_name("mpiexec").exists(), reason="no mpiexec beside python"
)
def test_ctrl_c_on_a_sweep_ends_every_rank_and_the_sweep_resumes(mpi_tmp_path, on_rank0):
    assert on_rank0(lambda: _interrupt_then_resume(mpi_tmp_path)) == []
