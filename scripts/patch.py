"""The discrete ellipticity check: smallest singular values of the linearised operator on a patch.

``python scripts/patch.py --out DIR [--sizes 4,8,12,16]`` (one rank; dense linear algebra)

For a Newtonian fluid and for states of the silo material on each side of the ellipticity
boundary, with the paper's law and the well-posed law, plane and axisymmetric. Writes
``patch.csv`` and ``patch.md``.
"""

import argparse
import sys
from pathlib import Path

from silo_dolfinx.materials import GrayStiles, Newtonian, Regularisation
from silo_dolfinx.reports.patch import PatchState, report, series
from silo_dolfinx.tables import write_rows


def cases() -> dict:
    """Label -> (material, state, kinematics): the silo's bulk material at one rate sensitivity.

    All states of eq. 19 have J = 1/9 (rate term / yield term), i.e. r = 0.05: at p = 0.05 kPa
    the pressure sensitivity makes the state ill-posed, at p = 3 kPa it is elliptic; the
    well-posed law at the first state, and a Newtonian fluid as the pair's reference.
    """

    def silo(law):
        return GrayStiles(33.0, 0.65, 1.0, law=law, reg=Regularisation(mu_max=1e12, cap="hard"))

    paper = silo("paper")
    low, high = (PatchState.at_rate_ratio(paper, p, 1.0 / 9.0) for p in (0.05, 3.0))
    out = {}
    for kind in ("plane", "axisymmetric"):
        out[f"Newtonian ({kind})"] = (Newtonian(1.0), high, kind)
        out[f"paper law, p = 0.05 kPa ({kind})"] = (paper, low, kind)
        out[f"paper law, p = 3 kPa ({kind})"] = (paper, high, kind)
        out[f"well-posed law, p = 0.05 kPa ({kind})"] = (silo("wellposed"), low, kind)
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
