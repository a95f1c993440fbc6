"""Krylov solvers for the mixed system against MUMPS LU: inf-sup constants and iterations.

``python scripts/bench_krylov.py --out DIR [--cases silo,hopper] [--levels 1,2,4,8]
[--inf-sup-levels 1,2,4] [--cube-levels 2,4,6,8] [--circular-levels 1,2,4]
[--memory-levels 2,4,6] [--timeout 1800] [--append]``

``--circular-levels``: the iteration counts on the 3D circular silo (counts 3 r across and 4 r
up the cone, Q2 x P1disc); ``--memory-levels``: the same silo's peak memory and time of one
Picard solve with each solver of ``krylov_memory.MEMORY_SOLVERS`` (one job each); ``--append``: add
the rows to DIR's CSV files instead of replacing them (e.g. ``--cases '' --inf-sup-levels ''
--cube-levels '' --circular-levels 1,2,4``).

The inf-sup constants (the cases' meshes and the 3D manufactured cube) run on 1 rank (a dense
eigenproblem), the iteration counts on 2 ranks, each (case, refinement) as its own ``mpiexec``
job. Writes ``krylov_inf_sup.csv``,
``krylov.csv``, ``krylov_memory.csv`` and ``krylov.md`` ([3d], #25, item 3).
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports import bench_jobs, krylov, krylov_memory
from silo_dolfinx.tables import read_rows, write_rows

WORKER = "silo_dolfinx.reports.krylov"


def _rows(result, **labels) -> list[dict]:
    """A job's rows, or its failure as one row with its labels."""
    return result if isinstance(result, list) else [{**labels, **result}]


def main(argv=None) -> int:
    """Entry point (serial: it launches the MPI jobs itself)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--cases", default="silo,hopper")
    ap.add_argument("--levels", default="1,2,4,8", help="refinements of the iteration counts")
    ap.add_argument("--inf-sup-levels", default="1,2,4", help="refinements of beta_h")
    ap.add_argument("--cube-levels", default="2,4,6,8", help="cells a side of the 3D cube")
    ap.add_argument("--circular-levels", default="1,2,4", help="count factors of the 3D silo")
    ap.add_argument("--memory-levels", default="2,4,6", help="count factors, memory rows")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per job")
    ap.add_argument("--append", action="store_true", help="add to DIR's CSV files")
    args = ap.parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    inf_sup, rows = [], []
    for case in cases:
        for level in (int(v) for v in args.inf_sup_levels.split(",") if v):
            got = bench_jobs.run_one(
                level, 1, args.timeout, worker=WORKER, kind="inf_sup", case=case
            )
            inf_sup += _rows(got, case=case, refinement=level)
            print(f"bench_krylov: inf-sup {case} r {level}: {inf_sup[-2:]}", flush=True)
        for level in (int(v) for v in args.levels.split(",") if v):
            got = bench_jobs.run_one(level, 2, args.timeout, worker=WORKER, case=case)
            rows += _rows(got, case=case, refinement=level)
            print(f"bench_krylov: iterations {case} r {level} done", flush=True)
    for n in (int(v) for v in args.cube_levels.split(",") if v):
        got = bench_jobs.run_one(n, 1, args.timeout, worker=WORKER, kind="inf_sup_3d")
        inf_sup += _rows(got, case="cube (3D)", refinement=n)
        print(f"bench_krylov: inf-sup cube n {n}: {inf_sup[-2:]}", flush=True)
    for level in (int(v) for v in args.circular_levels.split(",") if v):
        got = bench_jobs.run_one(level, 2, args.timeout, worker=WORKER, case=krylov.CIRCULAR)
        rows += _rows(got, case=krylov.CIRCULAR, refinement=level)
        print(f"bench_krylov: iterations {krylov.CIRCULAR} level {level} done", flush=True)
    memory = []
    for level in (int(v) for v in args.memory_levels.split(",") if v):
        for solver in krylov_memory.MEMORY_SOLVERS:
            got = bench_jobs.run_one(
                level, 2, args.timeout, worker=krylov_memory.__name__, solver=solver
            )
            memory += _rows(got, case=krylov.CIRCULAR, refinement=level, solver=solver)
            print(f"bench_krylov: memory level {level} {solver}: {memory[-1]}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    files = {"krylov_inf_sup.csv": inf_sup, "krylov.csv": rows, "krylov_memory.csv": memory}
    for name, new in files.items():
        if args.append and (args.out / name).exists():
            new[:0] = read_rows(args.out / name)
        write_rows(new, args.out / name)
    failed = [r for r in inf_sup + rows + memory if "reason" in r]
    good_is = [r for r in inf_sup if "beta" in r]
    good = [r for r in rows if "ndofs" in r]
    good_memory = [r for r in memory if "ndofs" in r]
    text = krylov.report(good_is, good) + krylov_memory.report(good_memory)
    (args.out / "krylov.md").write_text(text)
    for r in failed:
        print(f"bench_krylov: failed {r}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
