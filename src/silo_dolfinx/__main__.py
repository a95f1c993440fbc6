"""``python -m silo_dolfinx``: the command line of :mod:`silo_dolfinx.cli`."""

import sys

from .cli import main

sys.exit(main())
