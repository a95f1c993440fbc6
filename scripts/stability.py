"""Stiff and extreme cases: which regime breaks which solver, and how each run ends.

``mpiexec -n 2 python scripts/stability.py --out DIR [--param law=paper]``

One parameter at a time is moved away from the paper's plane silo (and two hopper cells), and
each cell is solved with the default pseudo-transient Newton solver (true residual 1e-8) and
with the paper's Picard iteration (epsilon = 0.01). Every run ends converged or with a named stop
(iteration limit, stalled, diverged, NaN caught, rejected input); none returns NaN fields.
Writes ``stability.csv`` and ``stability.md`` (:mod:`silo_dolfinx.reports.stability`).
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports.stability import COLUMNS, report, run_matrix
from silo_dolfinx.tables import parse_params, write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--solvers", default="newton,picard")
    ap.add_argument("--param", action="append", default=[], help="KEY=VALUE for every cell")
    args = ap.parse_args(argv)
    solvers = args.solvers.split(",")
    rows = run_matrix(solvers, parse_params(args.param))
    if MPI.COMM_WORLD.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        write_rows(rows, args.out / "stability.csv", COLUMNS)
        (args.out / "stability.md").write_text(report(rows, solvers))
        print((args.out / "stability.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
