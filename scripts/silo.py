"""Plane silo case of the paper (Sec. 5.1): ``mpiexec -n 2 python scripts/silo.py --out DIR``.

All options: ``python scripts/silo.py --help``.
"""

import sys

from silo_dolfinx.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "silo", *sys.argv[1:]]))
