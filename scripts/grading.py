"""Uniform against graded meshes, cell against pointwise viscosity (studies/grading.py).

``mpiexec -n 2 python scripts/grading.py --out DIR [--levels 1,2,4,8,16] [--row-grading 0.1]
[--families "NAME;..."] [--keep OLD.csv]``

Writes ``grading.csv`` and ``grading.md``. ``--families`` runs some of the families only;
``--keep`` adds the rows of the other families from an earlier ``grading.csv``.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports.grading import THREE_GRIDS, report, run_family
from silo_dolfinx.tables import read_rows, write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="1,2,4,8,16")
    ap.add_argument("--row-grading", type=float, default=0.1)
    ap.add_argument("--column-grading", type=float, default=1.0)
    ap.add_argument("--bin-grading", type=float, default=1.0)
    ap.add_argument("--families", default=None, help="separated by semicolons; default: all")
    ap.add_argument("--keep", type=Path, default=None)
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
        THREE_GRIDS: {**graded, "viscosity": "pointwise"},
    }
    chosen = args.families.split(";") if args.families else list(families)
    unknown = set(chosen) - set(families)
    if unknown:
        ap.error(f"--families: unknown {sorted(unknown)}; allowed: {list(families)}")
    rows = [r for r in read_rows(args.keep) if r["family"] not in chosen] if args.keep else []
    for case in ("silo", "hopper"):
        for name in chosen:
            rows += run_family(case, name, families[name], levels, three_grids=name == THREE_GRIDS)
    if MPI.COMM_WORLD.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        write_rows(rows, args.out / "grading.csv")
        (args.out / "grading.md").write_text(report(rows, MPI.COMM_WORLD.size))
        print((args.out / "grading.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
