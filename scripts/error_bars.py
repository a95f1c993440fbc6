"""Reliability of the error bars (:mod:`silo_dolfinx.reports.error_bars`).

``mpiexec -n 2 python scripts/error_bars.py --out DIR [--silo 1,2,3,4,6,8] [--hopper 1,2,3,4,6,8]
[--viscosity cell,pointwise]``

Writes ``error_bars.csv`` (one row per case), ``error_bar_checks.csv`` (one row per case and
qoi) and ``error_bars.md``.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports.error_bars import assess, references, report, run_cases
from silo_dolfinx.tables import write_rows

#: The mesh-family study whose extrapolations are the references.
GRADING = Path(__file__).resolve().parents[1] / "docs" / "accuracy" / "grading.csv"


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--silo", default="1,2,3,4,6,8")
    ap.add_argument("--hopper", default="1,2,3,4,6,8")
    ap.add_argument("--viscosity", default="cell,pointwise")
    args = ap.parse_args(argv)
    cases = [
        (c, int(r), v)
        for v in args.viscosity.split(",")
        for c in ("silo", "hopper")
        for r in getattr(args, c).split(",")
        if r
    ]
    refs = references(GRADING)
    rows = run_cases(cases)
    checks = assess(rows, refs)
    if MPI.COMM_WORLD.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        write_rows(rows, args.out / "error_bars.csv")
        write_rows(checks, args.out / "error_bar_checks.csv")
        (args.out / "error_bars.md").write_text(report(rows, checks, refs, MPI.COMM_WORLD.size))
        print((args.out / "error_bars.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
