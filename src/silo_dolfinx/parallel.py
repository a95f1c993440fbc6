"""Independent runs spread over MPI ranks: one sub-communicator per run, results on rank 0."""

from __future__ import annotations

import gc
from collections.abc import Callable, Sequence
from typing import Any

from mpi4py import MPI
from petsc4py import PETSc


def run_comms(result) -> list[MPI.Comm]:
    """The communicators of a run's PETSc objects: the run's and its mesh's own duplicate."""
    comms = (result.problem.comm, result.problem.tagged.mesh.comm)
    return list({id(c): c for c in comms}.values())


def release_petsc(comms: Sequence[MPI.Comm]) -> None:
    """Destroy the PETSc objects that dropped runs left on ``comms`` (collective on each).

    petsc4py defers the destruction of a parallel object to ``PETSc.garbage_cleanup`` on its
    communicator, and dolfinx gives every mesh its own duplicate: without this a sweep keeps
    its earlier runs' matrices and factors (measured on 2 ranks: a 3D sweep of 272k-unknown
    runs, 5.2 GB per rank in a fresh process, reached 12.3 GB at its fourth run and ran out of
    memory; four 3D runs of 13k unknowns with their error bars peak at 1.28 GB per rank
    without, 0.60 GB with). Call it after the last reference to the runs is gone.
    """
    gc.collect()
    for comm in comms:
        PETSc.garbage_cleanup(comm)


def check_ranks_per_run(comm: MPI.Comm, ranks_per_run: int) -> None:
    """Raise ValueError (naming --ranks-per-run) unless it divides the ranks of ``comm``."""
    if ranks_per_run < 1 or comm.size % ranks_per_run:
        raise ValueError(f"--ranks-per-run {ranks_per_run} must divide the {comm.size} ranks")


def map_runs(
    fn: Callable[[Any, MPI.Comm], Any],
    tasks: Sequence,
    comm: MPI.Comm = MPI.COMM_WORLD,
    ranks_per_run: int = 1,
    progress: Callable[[int], None] | None = None,
) -> list | None:
    """Apply ``fn(task, subcomm)`` to every task, the tasks dealt round-robin to groups of ranks.

    The communicator is split into groups of ``ranks_per_run`` ranks; group g runs tasks g,
    g + G, g + 2G, ... on its own sub-communicator. ``fn`` must return a picklable value (the
    same on every rank of its group; rank 0 of the group's value is kept) and should catch its
    own failures, so that a failed run is a result and the other runs go on. With
    ``progress``, the groups wait for each other after every round of G tasks and rank 0 calls
    ``progress(tasks done)``.

    Returns:
        On rank 0 of ``comm``, the results in task order; None on the other ranks.
    """
    check_ranks_per_run(comm, ranks_per_run)
    groups = comm.size // ranks_per_run
    color = comm.rank // ranks_per_run
    sub = comm.Split(color, comm.rank)
    mine = {}
    try:
        for first in range(0, len(tasks), groups):
            i = first + color
            if i < len(tasks):
                mine[i] = fn(tasks[i], sub)
            if progress is not None:
                comm.Barrier()
                if comm.rank == 0:
                    progress(min(first + groups, len(tasks)))
    finally:
        sub.Free()
    gathered = comm.gather(mine if comm.rank % ranks_per_run == 0 else {}, root=0)
    if comm.rank != 0:
        return None
    merged = {}
    for part in gathered:
        merged.update(part)
    return [merged[i] for i in range(len(tasks))]
