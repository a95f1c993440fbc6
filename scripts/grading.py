"""Uniform against graded meshes, cell against pointwise viscosity (studies/grading.py).

``mpiexec -n 2 python scripts/grading.py --out DIR [--levels 1,2,4,8,16] [--row-grading 0.1]``

Writes ``grading.csv`` and ``grading.md``.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.studies.grading import report, run_family
from silo_dolfinx.tables import write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="1,2,4,8,16")
    ap.add_argument("--row-grading", type=float, default=0.1)
    ap.add_argument("--column-grading", type=float, default=1.0)
    ap.add_argument("--bin-grading", type=float, default=1.0)
    args = ap.parse_args(argv)
    levels = [int(v) for v in args.levels.split(",")]
    graded = dict(
        row_grading=args.row_grading,
        column_grading=args.column_grading,
        bin_grading=args.bin_grading,
    )
    uniform = dict(row_grading=1.0, column_grading=1.0, bin_grading=1.0)
    families = {
        "uniform": uniform,
        "graded": graded,
        "uniform, pointwise": {**uniform, "viscosity": "pointwise"},
        "graded, pointwise": {**graded, "viscosity": "pointwise"},
    }
    rows = []
    for case in ("silo", "hopper"):
        for name, params in families.items():
            rows += run_family(case, name, params, levels)
    if MPI.COMM_WORLD.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        write_rows(rows, args.out / "grading.csv")
        (args.out / "grading.md").write_text(report(rows, MPI.COMM_WORLD.size))
        print((args.out / "grading.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
