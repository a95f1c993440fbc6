"""Flat-bottomed silo with the orifice in its floor (glass beads, mu(I), inertia).

Run as ``mpiexec -n 2 python scripts/flat.py --out DIR [--kinematics plane --orifice-width 0.02]``.
All options: ``python scripts/flat.py --help``.
"""

import sys

from silo_dolfinx.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "flat", *sys.argv[1:]]))
