"""Eccentric discharge report from a finished sweep (scripts/studies/eccentric.toml).

``python scripts/eccentric.py SWEEP_DIR --out DIR [--heights 1,2.5,4.5,6.5]``: reads the runs
of ``silo-dolfinx sweep scripts/studies/eccentric.toml`` (or ``eccentric_box.toml``) and writes
``eccentric.md`` and its
figures into DIR.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports import eccentric


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--heights", default="1,2.5,4.5,6.5", help="m above the outlet")
    args = ap.parse_args(argv)
    heights = [float(v) for v in args.heights.split(",") if v]
    runs = eccentric.load(args.sweep)
    args.out.mkdir(parents=True, exist_ok=True)
    figures = {
        "q": "eccentric_discharge.png",
        "rings": "eccentric_rings.png",
        "map": "eccentric_map.png",
        "channels": "eccentric_channels.png",
    }
    eccentric.plot_discharge(runs, args.out / figures["q"])
    eccentric.plot_rings(runs, heights, args.out / figures["rings"])
    eccentric.plot_maps(runs, args.out / figures["map"])
    eccentric.plot_channels(runs, args.out / figures["channels"])
    text = eccentric.report(runs, heights, figures)
    (args.out / "eccentric.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
