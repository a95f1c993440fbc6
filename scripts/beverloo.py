"""The Beverloo report from finished sweeps (reports/beverloo.py, reports/beverloo_report.py).

``python scripts/beverloo.py --out DIR STUDY_DIR...``: each STUDY_DIR is the output of
``silo-dolfinx sweep scripts/studies/NAME.toml`` for NAME in beverloo_orifice,
beverloo_gray_stiles, beverloo_fill, beverloo_fill_r8, beverloo_fill_r16, beverloo_fill_r32,
beverloo_fill_gray_stiles, beverloo_fill_bin, beverloo_hopper, beverloo_floor,
beverloo_extension and paper_inertia (named by its folder);
writes ``beverloo.md``, ``beverloo.png`` and ``beverloo_runs.csv`` (every run's row, with its
study) into DIR.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.reports.beverloo import plot
from silo_dolfinx.reports.beverloo_report import report
from silo_dolfinx.tables import read_rows, write_rows


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("studies", type=Path, nargs="+")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    studies = {p.name: read_rows(p / "sweep.csv") for p in args.studies}
    args.out.mkdir(parents=True, exist_ok=True)
    orifice = studies.get("beverloo_orifice", [])
    plot(orifice, studies.get("beverloo_gray_stiles", []), args.out / "beverloo.png")
    refinement = int(orifice[0]["refinement"]) if orifice else 0
    (args.out / "beverloo.md").write_text(report(studies, "beverloo.png", refinement))
    rows = [{"study": name, **r} for name, mine in studies.items() for r in mine]
    write_rows(rows, args.out / "beverloo_runs.csv", ["study", "run"])
    print((args.out / "beverloo.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
