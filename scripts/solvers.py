"""Side-by-side solver measurements (:mod:`silo_dolfinx.reports.solvers`).

``mpiexec -n 2 python scripts/solvers.py --out DIR [--refinements 1,2,4] [--picard-max 3000]``

For the silo and the hopper at each refinement: pseudo-transient Newton to a true residual of 1e-8
and of 1e-6, and the paper's Picard iteration run on to 1e-6 (or until it stalls or reaches the
limit), timed in the same run; then the cases the paper could not converge. Writes
``solvers.csv`` and ``solvers.md``.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports.solvers import COLUMNS, report, run_solvers
from silo_dolfinx.tables import write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--refinements", default="1,2,4")
    ap.add_argument("--picard-max", type=int, default=3000)
    args = ap.parse_args(argv)
    rows = run_solvers([int(r) for r in args.refinements.split(",")], args.picard_max)
    if MPI.COMM_WORLD.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        write_rows(rows, args.out / "solvers.csv", COLUMNS)
        (args.out / "solvers.md").write_text(report(rows, MPI.COMM_WORLD.size))
        print((args.out / "solvers.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
