"""The 3D slab (the plane silo extruded between frictionless walls) against the plane silo.

``mpiexec -n 2 python scripts/slab.py --out DIR [--levels 1,2,4] [--laws paper,wellposed]``

Writes ``slab.csv`` and ``slab.md`` ([3d], #25 item 2: the check that 3D is right).
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports import slab
from silo_dolfinx.tables import write_rows


def main(argv=None) -> int:
    """Entry point (under mpiexec)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="1,2,4")
    ap.add_argument("--laws", default="paper,wellposed", help="--law values")
    ap.add_argument("--pressure-elements", default="dq1,p1")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    rows = []
    for law in args.laws.split(","):
        for element in args.pressure_elements.split(","):
            for level in (int(v) for v in args.levels.split(",")):
                rows.append(slab.measure(level, law, element, comm))
                if comm.rank == 0:
                    r = rows[-1]
                    print(
                        f"slab: {law} {element} r {level}: slab {r['slab_seconds']:.1f} s, "
                        f"peak {100 * r['difference_max_wall_stress_kPa']:+.2e} %",
                        flush=True,
                    )
    if comm.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        write_rows(rows, args.out / "slab.csv")
        (args.out / "slab.md").write_text(slab.report(rows))
    return 0 if all(r["plane_converged"] and r["slab_converged"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
