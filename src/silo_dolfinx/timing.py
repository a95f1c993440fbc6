"""Wall time per phase (assembly, solve, viscosity update), accumulated over a solve."""

from __future__ import annotations

import time
from contextlib import contextmanager


class PhaseTimes(dict):
    """Seconds per phase name; ``with times("assembly"): ...`` adds to one phase."""

    @contextmanager
    def __call__(self, phase: str):
        """Time the block and add it to ``phase``."""
        tic = time.perf_counter()
        try:
            yield
        finally:
            self[phase] = self.get(phase, 0.0) + time.perf_counter() - tic
