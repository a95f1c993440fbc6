"""Channel flows of the full model: does Newton converge wherever Picard does? Both laws.

``python scripts/channels.py --out DIR`` (one rank). Writes ``channels.csv`` and ``channels.md``.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports.channels import report, run_channels
from silo_dolfinx.tables import write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--laws", default="wellposed,paper")
    args = ap.parse_args(argv)
    rows = [row for law in args.laws.split(",") for row in run_channels(law)]
    args.out.mkdir(parents=True, exist_ok=True)
    write_rows(rows, args.out / "channels.csv")
    (args.out / "channels.md").write_text(report(rows))
    print(report(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
