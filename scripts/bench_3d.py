"""What MUMPS LU costs in 3D: the solver on the manufactured cube, 1 and 2 ranks.

``python scripts/bench_3d.py --out DIR [--levels 6,9,12,16,20] [--ranks 1,2] [--timeout 1800]``

Each (cells per side, ranks) pair runs as its own ``mpiexec`` job (clean peak memory per rank).
Writes ``bench_3d.csv`` and ``bench_3d.md`` ([3d], #25, item 3's starting point).
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports import bench_3d, bench_jobs
from silo_dolfinx.tables import write_rows


def main(argv=None) -> int:
    """Entry point (serial: it launches the MPI jobs itself)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="6,9,12,16,20", help="cells per side of the cube")
    ap.add_argument("--ranks", default="1,2", help="MPI ranks per measurement")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per measurement")
    args = ap.parse_args(argv)
    rows = []
    for n in (int(v) for v in args.levels.split(",")):
        for ranks in (int(v) for v in args.ranks.split(",")):
            row = bench_jobs.run_one(n, ranks, args.timeout, worker="silo_dolfinx.reports.bench_3d")
            row.setdefault("cells_per_side", n)
            rows.append(row)
            print(
                f"bench_3d: n {n:3d}  ranks {ranks}  {row.get('total_s', '-')} s  "
                f"{row.get('peak_mb', '-')} MB  {row.get('reason', '')}",
                flush=True,
            )
    args.out.mkdir(parents=True, exist_ok=True)
    write_rows(rows, args.out / "bench_3d.csv")
    (args.out / "bench_3d.md").write_text(bench_3d.report(rows))
    return 0 if all(r.get("converged") for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
