"""Flow pattern map report from a finished sweep (studies/flow_pattern.py).

``python scripts/flow_pattern.py SWEEP_DIR --out DIR [--delta 40]``: reads
``SWEEP_DIR/sweep.csv`` (from ``silo-dolfinx sweep scripts/studies/flow_pattern.toml``) and
writes ``flow_pattern.md`` and ``flow_pattern.png`` into DIR.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports.flow_pattern import plot, report
from silo_dolfinx.tables import read_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--delta", type=float, default=40.0, help="effective friction angle, deg")
    args = ap.parse_args(argv)
    rows = read_rows(args.sweep / "sweep.csv")
    args.out.mkdir(parents=True, exist_ok=True)
    plot(rows, args.delta, args.out / "flow_pattern.png")
    (args.out / "flow_pattern.md").write_text(report(rows, args.delta, "flow_pattern.png"))
    print((args.out / "flow_pattern.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
