"""Test fixtures: MPI-safe temporary folder and a collective teardown."""

import gc
import shutil
import tempfile
from pathlib import Path

from mpi4py import MPI

import pytest

import silo_dolfinx  # noqa: F401  (orders mpi4py before dolfinx)


@pytest.fixture(autouse=True)
def _mpi_teardown():
    yield
    gc.collect()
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
