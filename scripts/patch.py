"""The discrete ellipticity check: smallest singular values of the linearised operator on a patch.

``python scripts/patch.py --out DIR [--sizes 4,8,12,16]`` (one rank; dense linear algebra)

For a Newtonian fluid and for states of the silo material on each side of the ellipticity
boundary, with the paper's law and the well-posed law, plane and axisymmetric. Writes
``patch.csv`` and ``patch.md``.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.material import GrayStiles, Newtonian, Regularisation
from silo_dolfinx.studies.patch import PatchState, report, series
from silo_dolfinx.tables import write_rows


def cases() -> dict:
    """Label -> (material, state, kinematics): the silo's bulk material at p = 15 kPa."""

    def silo(law):
        return GrayStiles(33.0, 0.65, 1.0, reg=Regularisation(law=law))

    slow, fast = PatchState(15.0, 0.1), PatchState(15.0, 10.0)
    out = {}
    for kind in ("plane", "axisymmetric"):
        out[f"Newtonian ({kind})"] = (Newtonian(1.0), slow, kind)
        out[f"paper law, gdot = 0.1 1/s ({kind})"] = (silo("paper"), slow, kind)
        out[f"paper law, gdot = 10 1/s ({kind})"] = (silo("paper"), fast, kind)
        out[f"well-posed law, gdot = 0.1 1/s ({kind})"] = (silo("wellposed"), slow, kind)
    return out


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--sizes", default="4,8,12,16")
    args = ap.parse_args(argv)
    rows = series(cases(), tuple(int(v) for v in args.sizes.split(",")))
    args.out.mkdir(parents=True, exist_ok=True)
    write_rows(rows, args.out / "patch.csv")
    (args.out / "patch.md").write_text(report(rows))
    print(report(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
