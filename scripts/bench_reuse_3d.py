"""Keeping the factorisation in 3D: the circular silo with and without it, side by side.

``python scripts/bench_reuse_3d.py --out DIR [--levels 4,6,8] [--variants new,kept,kept_blr]
[--ranks 2] [--timeout 3600] [--append]``

Each (level, ranks, variant) runs as its own ``mpiexec -n RANKS`` job (clean peak memory), the
rank counts and variants of a level back to back (``--ranks 1,2``: the speed-up pairs of
docs/bench/reuse_3d_ranks.csv). Writes ``reuse_3d.csv`` and ``reuse_3d.md`` ([3d], #25, item 3);
``--append`` adds the rows to DIR's CSV instead of replacing it.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports import bench_jobs, reuse_3d
from silo_dolfinx.tables import read_rows, write_rows


def main(argv=None) -> int:
    """Entry point (serial: it launches the MPI jobs itself)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="4,6,8", help="count factors of the circular silo")
    ap.add_argument("--variants", default=",".join(reuse_3d.VARIANTS))
    ap.add_argument("--ranks", default="2", help="MPI ranks per run, a list (each >= 1)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per run")
    ap.add_argument("--append", action="store_true", help="add to DIR's reuse_3d.csv")
    args = ap.parse_args(argv)
    variants = args.variants.split(",")
    unknown = [v for v in variants if v not in reuse_3d.VARIANTS]
    if unknown:
        ap.error(f"--variants: {unknown} not among {list(reuse_3d.VARIANTS)}")
    try:
        ranks = [int(v) for v in args.ranks.split(",")]
        valid = min(ranks) >= 1
    except ValueError:
        valid = False
    if not valid:
        ap.error(f"--ranks = {args.ranks} is out of range: allowed integers >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    csv_path = args.out / "reuse_3d.csv"
    rows = read_rows(csv_path) if args.append and csv_path.exists() else []
    for level in (int(v) for v in args.levels.split(",")):
        for n in ranks:
            for variant in variants:
                row = bench_jobs.run_one(
                    level, n, args.timeout, worker="silo_dolfinx.reports.reuse_3d", variant=variant
                )
                row.setdefault("level", level)
                row.setdefault("ranks", n)
                row.setdefault("variant", variant)
                rows.append(row)
                print(
                    f"bench_reuse_3d: level {level}  ranks {n}  {variant:8s}  "
                    f"{row.get('total_s', '-')} s  {row.get('factorisations', '-')} LU  "
                    f"{row.get('peak_mb', '-')} MB  {row.get('reason', '')}",
                    flush=True,
                )
                write_rows(rows, csv_path)
                (args.out / "reuse_3d.md").write_text(reuse_3d.report(rows))
    return 0 if all(r.get("converged") for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
