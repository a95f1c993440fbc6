"""The 3D scenes against the 2D ones: the circular silo and the slab ([3d], #25 item 2).

``mpiexec -n 2 python scripts/checks_3d.py --out DIR [--circular-levels 1,2] [--bin-heights 0,1]
[--levels 1,2] [--laws paper,wellposed] [--pressure-elements dq1,p1]``

The centric circular silo (a quarter in hexahedra) against the axisymmetric hopper with its
error bar; the plane silo extruded between frictionless walls (the slab) against the plane
silo. Writes ``checks_3d_circular.csv``, ``checks_3d_slab.csv`` and ``checks_3d.md``.
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.reports import checks_3d
from silo_dolfinx.tables import write_rows


def main(argv=None) -> int:
    """Entry point (under mpiexec)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--circular-levels", default="1,2")
    ap.add_argument("--bin-heights", default="0,1", help="m; 0: the cone alone")
    ap.add_argument("--levels", default="1,2", help="refinements of the slab")
    ap.add_argument("--laws", default="paper,wellposed", help="--law values of the slab")
    ap.add_argument("--pressure-elements", default="dq1,p1")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    circular = []
    for height in (float(v) for v in args.bin_heights.split(",") if v):
        for level in (int(v) for v in args.circular_levels.split(",") if v):
            circular.append(checks_3d.measure_circular(level, comm, height))
            if comm.rank == 0:
                c = circular[-1]
                print(
                    f"checks_3d: circular bin {height:g} m r {level}: "
                    f"{c['circular_seconds']:.1f} s, discharge "
                    f"{100 * c['difference_discharge']:+.2f} %",
                    flush=True,
                )
    rows = []
    for law in args.laws.split(","):
        for element in args.pressure_elements.split(","):
            for level in (int(v) for v in args.levels.split(",") if v):
                rows.append(checks_3d.measure(level, law, element, comm))
                if comm.rank == 0:
                    r = rows[-1]
                    print(
                        f"checks_3d: slab {law} {element} r {level}: {r['slab_seconds']:.1f} s, "
                        f"peak {100 * r['difference_max_wall_stress_kPa']:+.2e} %",
                        flush=True,
                    )
    if comm.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        write_rows(circular, args.out / "checks_3d_circular.csv")
        write_rows(rows, args.out / "checks_3d_slab.csv")
        (args.out / "checks_3d.md").write_text(checks_3d.report(rows, circular))
    ok = all(r["plane_converged"] and r["slab_converged"] for r in rows)
    return 0 if ok and all(c["converged"] for c in circular) else 1


if __name__ == "__main__":
    sys.exit(main())
