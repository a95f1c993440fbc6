"""Speed and scale of the plane silo: phases per iteration, memory, exponents, 1 vs 2 ranks.

``python scripts/bench.py --out DIR [--levels 1,3,8,16,25] [--ranks 1,2] [--timeout 900]``

Each (refinement, ranks) pair runs as its own ``mpiexec`` job (clean peak memory per rank);
``--linear-levels`` adds the iterative field-split option against MUMPS on the Picard system at
the converged viscosity; ``--ceiling-level`` measures what the machine allows a 2-rank run to
gain (two 1-rank runs at once against one alone); ``--sequencing-levels`` compares the
single-level run with the grid-sequenced one side by side. Writes ``bench.csv``, ``linear.csv``,
``ceiling.csv``, ``sequencing.csv`` and ``bench.md``.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports import bench_jobs, bench_report
from silo_dolfinx.tables import parse_params, read_rows, write_rows


def main(argv=None) -> int:
    """Entry point (serial: it launches the MPI jobs itself)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="1,3,8,16,25", help="refinement factors")
    ap.add_argument("--ranks", default="1,2", help="MPI ranks per measurement")
    ap.add_argument("--linear-levels", default="1,2,4", help="'' to skip the linear study")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per measurement")
    ap.add_argument(
        "--step-limits",
        default="",
        help="LEVEL=N,...: stop those levels after N nonlinear steps (per-step costs only)",
    )
    ap.add_argument(
        "--variant",
        action="append",
        default=[],
        help="KEY=VALUE scene override for this series (e.g. mu_max=1000); rows are labelled",
    )
    ap.add_argument(
        "--ceiling-level",
        type=int,
        default=None,
        help="refinement at which to measure the machine's speed-up ceiling (2 concurrent "
        "1-rank runs against one alone; ceiling.csv)",
    )
    ap.add_argument(
        "--sequencing-levels",
        default="",
        help="refinements at which to compare the single-level run with the sequenced one "
        "(2 ranks, side by side; sequencing.csv); '' to skip",
    )
    ap.add_argument("--append", action="store_true", help="add the rows to the existing CSVs")
    ap.add_argument("--report-only", action="store_true", help="re-render bench.md from CSVs")
    args = ap.parse_args(argv)
    ceiling_csv = args.out / "ceiling.csv"
    sequencing_csv = args.out / "sequencing.csv"
    sequencing = []
    if args.report_only:
        rows = read_rows(args.out / "bench.csv")
        linear = read_rows(args.out / "linear.csv")
        ceiling = read_rows(ceiling_csv) if ceiling_csv.exists() else []
        sequencing = read_rows(sequencing_csv) if sequencing_csv.exists() else []
    else:
        levels = [int(v) for v in args.levels.split(",") if v]
        ranks = [int(v) for v in args.ranks.split(",") if v]
        limits = dict(item.split("=") for item in args.step_limits.split(",") if item)
        limits = {int(k): int(v) for k, v in limits.items()}
        variant = parse_params(args.variant)
        rows = bench_jobs.run_series(levels, ranks, args.timeout, limits, variant)
        linear = [
            row
            for level in (int(v) for v in args.linear_levels.split(",") if v)
            for row in bench_jobs.run_linear(level, args.timeout)
        ]
        ceiling = []
        if args.ceiling_level is not None:
            level = args.ceiling_level
            ceiling = bench_jobs.run_ceiling(level, args.timeout, limits.get(level), **variant)
        seq_levels = [int(v) for v in args.sequencing_levels.split(",") if v]
        if seq_levels:
            sequencing = bench_jobs.run_sequencing(seq_levels, args.timeout)
        args.out.mkdir(parents=True, exist_ok=True)
        if args.append and sequencing_csv.exists():
            sequencing = read_rows(sequencing_csv) + sequencing
        if sequencing:
            write_rows(sequencing, sequencing_csv)
        if ceiling:
            write_rows(ceiling, ceiling_csv)
        elif args.append and ceiling_csv.exists():
            ceiling = read_rows(ceiling_csv)
        if args.append:
            rows = read_rows(args.out / "bench.csv") + rows
            if (args.out / "linear.csv").exists():
                linear = read_rows(args.out / "linear.csv") + linear
        write_rows(rows, args.out / "bench.csv")
        write_rows(linear, args.out / "linear.csv")
    text = bench_report.report(rows, linear, ceiling, sequencing)
    (args.out / "bench.md").write_text(text)
    print(text)
    failed = [
        r for r in rows + ceiling + sequencing if not (r.get("converged") or r.get("step_limit"))
    ]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
