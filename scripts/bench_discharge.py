"""Steps and time of the discharge scenes with and without inertia (reports/bench_discharge.py).

``mpiexec -n 2 python scripts/bench_discharge.py --out DIR [--levels 1,2,4,8,16]
[--scenes flat,hopper] [--no-sequenced] [--sequenced-only] [--rows OLD.csv]``: writes
``bench_discharge.csv`` and ``bench_discharge.md``; ``--rows`` keeps the rows of an earlier run
(e.g. other levels), ``--sequenced-only`` re-measures only the sequenced runs.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports.bench_discharge import SCENES, measure, report
from silo_dolfinx.tables import read_rows, write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="1,2,4,8,16")
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--no-sequenced", action="store_true", help="leave out the sequenced runs")
    ap.add_argument("--rows", type=Path, help="a bench_discharge.csv whose rows to keep")
    ap.add_argument(
        "--sequenced-only",
        action="store_true",
        help="measure the sequenced runs only (the rows of --rows replace the others)",
    )
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    rows = read_rows(args.rows) if args.rows else []
    if args.sequenced_only:
        rows = [r for r in rows if not r.get("sequenced")]
    for scene in args.scenes.split(","):
        for r in (int(v) for v in args.levels.split(",")):
            for inertia, sequenced in ((True, False), (False, False), (True, True), (False, True)):
                if (sequenced and args.no_sequenced) or (args.sequenced_only and not sequenced):
                    continue
                rows.append(measure(scene, r, inertia, comm, sequenced))
                if comm.rank == 0:
                    print(
                        {
                            k: rows[-1].get(k)
                            for k in (
                                "scene",
                                "refinement",
                                "inertia",
                                "converged",
                                "steps",
                                "seconds",
                            )
                        },
                        flush=True,
                    )
                    args.out.mkdir(parents=True, exist_ok=True)
                    write_rows(rows, args.out / "bench_discharge.csv")
                    (args.out / "bench_discharge.md").write_text(report(rows, comm.size))
    return 0


if __name__ == "__main__":
    sys.exit(main())
