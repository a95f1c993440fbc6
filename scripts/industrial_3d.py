"""An industrial 3D silo on paper: unknowns, time and ranks with MUMPS ([3d] item 4).

``python scripts/industrial_3d.py --out DIR [--diameter 10] [--height 30] [--gb-per-rank 4]``

No run: reads docs/bench/bench_3d.csv, docs/bench/reuse_3d.csv, docs/bench/reuse_3d_ranks.csv
and docs/accuracy/grading.csv, writes ``industrial_3d.md``
(:mod:`silo_dolfinx.reports.industrial_3d`).
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports.industrial_3d import GB_PER_RANK, projection
from silo_dolfinx.tables import read_rows

DOCS = Path(__file__).resolve().parents[1] / "docs"


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--diameter", type=float, default=10.0, help="m")
    ap.add_argument("--height", type=float, default=30.0, help="m")
    ap.add_argument("--gb-per-rank", type=float, default=GB_PER_RANK)
    ap.add_argument("--bench", type=Path, default=DOCS / "bench" / "bench_3d.csv")
    ap.add_argument("--grading", type=Path, default=DOCS / "accuracy" / "grading.csv")
    ap.add_argument("--reuse", type=Path, default=DOCS / "bench" / "reuse_3d.csv")
    ap.add_argument(
        "--reuse-ranks",
        type=Path,
        default=DOCS / "bench" / "reuse_3d_ranks.csv",
        help="low-rank runs on 1 and 2 ranks back to back (scripts/bench_reuse_3d.py --ranks 1,2)",
    )
    args = ap.parse_args(argv)
    for flag, value in (("--diameter", args.diameter), ("--height", args.height)):
        if not value > 0:
            ap.error(f"{flag} = {value} is out of range: allowed > 0 m")
    if not args.gb_per_rank > 0:
        ap.error(f"--gb-per-rank = {args.gb_per_rank} is out of range: allowed > 0")
    paths = (
        ("--bench", args.bench),
        ("--grading", args.grading),
        ("--reuse", args.reuse),
        ("--reuse-ranks", args.reuse_ranks),
    )
    for flag, path in paths:
        if not path.is_file():
            ap.error(f"{flag}: no such file '{path}'")
    text = projection(
        read_rows(args.bench),
        read_rows(args.grading),
        read_rows(args.reuse),
        read_rows(args.reuse_ranks),
        diameter=args.diameter,
        height=args.height,
        gb_per_rank=args.gb_per_rank,
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "industrial_3d.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
