"""The collective check that a solver's numbers are finite, on every rank at once."""

from __future__ import annotations

from mpi4py import MPI

import numpy as np


def all_finite(comm: MPI.Comm, *arrays: np.ndarray) -> bool:
    """True on every rank if all local values of all arrays are finite (collective)."""
    ok = all(bool(np.isfinite(a).all()) for a in arrays)
    return bool(comm.allreduce(ok, op=MPI.LAND))
