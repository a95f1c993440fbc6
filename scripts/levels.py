"""Refinement series of the silo or hopper: steps, cost, ellipticity and field convergence.

``mpiexec -n 2 python scripts/levels.py --scene silo --out DIR [--levels 1,2,4,8,13,16,26]
[--param law=paper]``

Writes (or, with ``--append``, adds to) ``levels.csv`` and renders ``levels.md``.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports import levels
from silo_dolfinx.tables import parse_params, read_rows, write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", choices=("silo", "hopper"), required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="1,2,4,8,13,16,26", help="refinement factors, ascending")
    ap.add_argument("--param", action="append", default=[], help="KEY=VALUE scene override")
    ap.add_argument("--append", action="store_true", help="add the rows to DIR/levels.csv")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    params = parse_params(args.param)
    rows = levels.run_levels(args.scene, [int(v) for v in args.levels.split(",")], comm, **params)
    if comm.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        csv = args.out / "levels.csv"
        if args.append and csv.exists():
            rows = read_rows(csv) + rows
        write_rows(rows, csv)
        (args.out / "levels.md").write_text(levels.report(rows, comm.size))
    return 0 if all(r.get("converged") for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
