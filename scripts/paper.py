"""Reproduce the paper's cases (Sec. 5) and sweeps (Sec. 6, figs. 9-22) with one command.

``mpiexec -n 2 python scripts/paper.py --out DIR [--only cases,fig9-10,...]``

The runs are independent and spread over the MPI ranks (one sub-communicator per run). Writes
``sweep.csv`` (one row per run), one PNG per paper figure and ``report.md``.
"""

import argparse
import sys
import time
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.parallel import map_runs
from silo_dolfinx.reports import paper, paper_report
from silo_dolfinx.tables import write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument(
        "--only", default=None, help="comma-separated groups: cases," + ",".join(paper.SWEEPS)
    )
    ap.add_argument("--small", action="store_true", help="tiny meshes (for tests)")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    only = set(args.only.split(",")) if args.only else None
    unknown = (only or set()) - {"cases", *paper.SWEEPS}
    if unknown:
        if comm.rank == 0:
            print(f"sweep: error: unknown groups {sorted(unknown)}", file=sys.stderr)
        return 2
    out = args.out.resolve()
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.Barrier()
    small = dict(n_across=3, n_hopper=2, n_bin=3) if args.small else None
    tic = time.perf_counter()
    outcomes = map_runs(lambda t, sub: paper.run_task(t, sub, out, small), paper.tasks(only), comm)
    if comm.rank == 0:
        rows = [o.row for o in outcomes]
        keys = sorted(
            {k for r in rows for k in r}, key=lambda k: (k not in paper.Task.__annotations__, k)
        )
        write_rows(rows, out / "sweep.csv", keys)
        pngs = paper_report.make_figures(outcomes, out)
        (out / "report.md").write_text(
            paper_report.report(outcomes, pngs, time.perf_counter() - tic, comm.size)
        )
        print(f"sweep: {len(rows)} runs in {time.perf_counter() - tic:.0f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
