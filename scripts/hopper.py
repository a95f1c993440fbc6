"""Axisymmetric hopper of the paper (Sec. 5.2).

Run as ``mpiexec -n 2 python scripts/hopper.py --out DIR``.

All options: ``python scripts/hopper.py --help``.
"""

import sys

from silo_dolfinx.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "hopper", *sys.argv[1:]]))
