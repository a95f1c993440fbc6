"""Wall pressures against EN 1991-4 (studies/hopper_pressures.py).

``mpiexec -n 2 python scripts/hopper_pressures.py --out DIR [--refinement 4]``: writes
``hopper_pressures.md`` and one figure per case into DIR.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports.hopper_pressures import report, run_cases


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--refinement", type=int, default=4)
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    if comm.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
    comm.Barrier()
    rows = run_cases(args.out, args.refinement, comm)
    if comm.rank == 0:
        (args.out / "hopper_pressures.md").write_text(report(rows, args.refinement))
        print((args.out / "hopper_pressures.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
