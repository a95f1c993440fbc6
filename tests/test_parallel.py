"""Independent runs over sub-communicators."""

from mpi4py import MPI

from silo_dolfinx.parallel import map_runs


def test_map_runs_order_and_split():
    def fn(task, sub):
        return (task * task, sub.size, MPI.COMM_WORLD.rank)

    out = map_runs(fn, list(range(7)))
    if MPI.COMM_WORLD.rank == 0:
        assert [o[0] for o in out] == [i * i for i in range(7)]
        assert all(o[1] == 1 for o in out)
        # round-robin: task i ran on world rank i % size
        assert [o[2] for o in out] == [i % MPI.COMM_WORLD.size for i in range(7)]
    else:
        assert out is None
