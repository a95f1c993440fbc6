"""The wall layer's mobilised friction and the bin's K, explained ([walls] item 2).

``mpiexec -n 2 python scripts/wall_friction.py --out DIR [--refinement 4] [--levels 1 2 4 8]``:
writes
``wall_friction.md`` into DIR (docs/design/wall_friction.md is this report).
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports.wall_friction import report, run_cases, solver_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--refinement", type=int, default=4)
    ap.add_argument(
        "--levels",
        type=int,
        nargs="*",
        default=[1, 2, 4, 8],
        help="refinements of the solver table",
    )
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    if comm.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
    comm.Barrier()
    cases = run_cases(args.refinement, comm)
    solver = solver_rows(tuple(args.levels), comm)
    if comm.rank == 0:
        (args.out / "wall_friction.md").write_text(report(cases, args.refinement, solver))
        print((args.out / "wall_friction.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
