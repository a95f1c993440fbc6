"""Error against run time for the silo or the hopper.

``mpiexec -n 2 python scripts/convergence.py --scene silo --out DIR [--levels 1,2,4,8]``

A mesh series solved to convergence and with the paper's protocol, Richardson references from
the three finest levels, and a sensitivity to the wall-layer thickness and the viscosity guards.
Writes ``convergence.csv``, ``convergence.png`` and ``convergence.md``.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports import accuracy, accuracy_report
from silo_dolfinx.tables import parse_params, read_rows, write_rows

SENSITIVITY = {
    "layer_thickness": (0.01, 0.02, 0.04),
    "mu_max": (1e4, 1e5, 1e6),
    "dii_floor": (1e-14, 1e-12, 1e-10),
}


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", choices=("silo", "hopper"), required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="1,2,4,8")
    ap.add_argument("--sensitivity-levels", default="1,2,4", help="'' to skip")
    ap.add_argument(
        "--param",
        action="append",
        default=[],
        help="KEY=VALUE: a parameter changed from the paper's defaults for the whole series",
    )
    ap.add_argument(
        "--report-only",
        action="store_true",
        help="re-render convergence.md and .png from DIR/convergence.csv",
    )
    ap.add_argument(
        "--ranks",
        type=int,
        default=None,
        help="with --report-only: MPI ranks of the measurement, if the CSV lacks it",
    )
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    if args.report_only:
        if comm.rank == 0:
            every = read_rows(args.out / "convergence.csv")
            rows = [r for r in every if "parameter" not in r]
            sens = [r for r in every if "parameter" in r]
            size = args.ranks or rows[0].get("mpi_size")
            if size is None:
                print(
                    "convergence: error: --report-only needs --ranks (the CSV does not say)",
                    file=sys.stderr,
                )
                return 2
            write(args, rows, sens, size)
        return 0
    levels = [int(v) for v in args.levels.split(",")]
    params = _params(args)
    rows = [
        accuracy.measure(args.scene, r, s, **params) for r in levels for s in ("newton", "picard")
    ]
    sens = []
    for level in (int(v) for v in args.sensitivity_levels.split(",") if v):
        for parameter, values in SENSITIVITY.items():
            for v in values:
                row = accuracy.measure(args.scene, level, "newton", **{**params, parameter: v})
                sens.append({**row, "parameter": parameter, "value": v})
    if comm.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        write_rows(rows + sens, args.out / "convergence.csv")
        write(args, rows, sens, comm.size)
    return 0


def _params(args) -> dict:
    return parse_params(args.param)


def write(args, rows, sens, size) -> None:
    """References, errors, plot and report from the measured rows (rank 0)."""
    refs = accuracy.references([r for r in rows if r["solver"] == "newton"])
    accuracy.add_errors(rows, refs)
    accuracy_report.plot(rows, args.out / "convergence.png", args.scene)
    changed = ", ".join(f"{k} = {v}" for k, v in _params(args).items())
    note = f"Changed from the paper's defaults for the whole series: {changed}." if changed else ""
    text = accuracy_report.report(args.scene, rows, refs, sens, size, note)
    (args.out / "convergence.md").write_text(text)
    print(text)


if __name__ == "__main__":
    sys.exit(main())
