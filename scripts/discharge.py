"""Discharge-against-outlet-size report from a finished sweep (studies/discharge.py).

``python scripts/discharge.py SWEEP_DIR --out DIR``: reads ``SWEEP_DIR/sweep.csv`` (from
``silo-dolfinx sweep scripts/studies/discharge_outlet.toml``) and writes ``discharge.md`` and
``discharge.png`` into DIR.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports.discharge import plot, report
from silo_dolfinx.tables import read_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    rows = read_rows(args.sweep / "sweep.csv")
    args.out.mkdir(parents=True, exist_ok=True)
    plot(rows, args.out / "discharge.png")
    (args.out / "discharge.md").write_text(report(rows, "discharge.png"))
    print((args.out / "discharge.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
