"""A parametric sweep from a study file, over the MPI ranks, resumable.

``mpiexec -n 2 python scripts/sweep.py scripts/studies/discharge_outlet.toml --out DIR
[--ranks-per-run 1]``: the same as ``silo-dolfinx sweep``. The study file format is described in
``src/silo_dolfinx/study_file.py``; the examples are in ``scripts/studies/``.
"""

import sys

from silo_dolfinx.cli import main

if __name__ == "__main__":
    sys.exit(main(["sweep", *sys.argv[1:]]))
