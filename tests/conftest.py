"""Test fixtures: MPI-safe temporary folder and a collective teardown."""

import gc
import io
import shutil
import sys
import tempfile
import time
from pathlib import Path

from mpi4py import MPI

import pytest

import silo_dolfinx  # noqa: F401  (orders mpi4py before dolfinx)

RANK = MPI.COMM_WORLD.rank


@pytest.hookimpl(trylast=True)
def pytest_configure(config):
    # Under mpiexec only rank 0 reports; the other ranks' report is shown only if they fail.
    if RANK > 0:
        reporter = config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            config._rank_report = io.StringIO()
            reporter._tw = type(reporter._tw)(config._rank_report)


def pytest_sessionfinish(session, exitstatus):
    report = getattr(session.config, "_rank_report", None)
    if report is not None and exitstatus not in (0, 5):
        session.config._rank_failed = True


def pytest_unconfigure(config):
    if getattr(config, "_rank_failed", False):
        sys.stderr.write(f"--- pytest report of rank {RANK} ---\n{config._rank_report.getvalue()}")


def pytest_collection_modifyitems(config, items):
    # A test marked two_ranks compares a serial solve with a distributed one: on one rank it
    # would compare a run with itself, so it runs only under mpiexec (make test-mpi).
    if MPI.COMM_WORLD.size >= 2:
        return
    skip = pytest.mark.skip(reason="compares 1 rank with 2: runs under mpiexec -n 2")
    for item in items:
        if "two_ranks" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(autouse=True)
def _mpi_teardown():
    yield
    gc.collect()
    # What survives a test (compiled forms, caches) is not scanned again by the next one's
    # collect: a full collect of the grown heap took 0.1 s per test.
    gc.freeze()
    MPI.COMM_WORLD.Barrier()


@pytest.fixture
def mpi_tmp_path():
    """A temporary folder shared by all ranks (created on rank 0, removed after the test)."""
    comm = MPI.COMM_WORLD
    path = tempfile.mkdtemp(prefix="silo-test-") if comm.rank == 0 else None
    path = Path(comm.bcast(path, root=0))
    yield path
    comm.Barrier()
    if comm.rank == 0:
        shutil.rmtree(path, ignore_errors=True)


@pytest.fixture
def on_rank0():
    """Run ``fn()`` on rank 0 only and give its result to every rank.

    The other ranks wait in a non-blocking barrier with sleeps: a blocking MPI wait spins a
    core, which a job ``fn`` launches (its own ``mpiexec``) needs.
    """

    def run(fn):
        comm = MPI.COMM_WORLD
        result = fn() if comm.rank == 0 else None
        pending = comm.Ibarrier()
        while not pending.Test():
            time.sleep(0.05)
        return comm.bcast(result, root=0)

    return run
