"""An error bar on every answer: a coarser companion mesh and Roache's grid convergence index.

The companion is the same built-in geometry with every element count halved (rounded up; the
wall layer keeps at least its rows at refinement 1), so a refinement-r mesh is compared with
r / 2 when r is even. For each quantity of interest q the estimated discretisation error of
the fine answer is the two-grid grid convergence index (Roache 1994, 1998)

    GCI = F_s |q_fine - q_companion| / (rho^p - 1),

with rho the ratio of the cell sizes (sqrt of the ratio of the cell counts), the assumed order
p = 1 (the observed order of the fields, docs/wellposedness/silo/levels.md) and the safety
factor F_s = 3 that Roache recommends for two-grid estimates. Its reliability (how often it
brackets the error against a fine-mesh reference, and its effectivity) is measured by
``scripts/error_bars.py`` (docs/accuracy/error_bars.md). Units: those of each quantity.
"""

from __future__ import annotations

import dataclasses
import math

from .meshes import ChannelGeometry, HopperGeometry, SiloGeometry

#: Roache's safety factor for a two-grid estimate.
SAFETY = 3.0
#: Assumed order of convergence of the quantities of interest.
ORDER = 1.0
#: Element counts of each geometry that the companion halves.
_COUNTS = {
    SiloGeometry: ("n_across", "n_hopper", "n_bin", "layer_rows"),
    HopperGeometry: ("n_across", "n_hopper", "n_bin", "layer_rows"),
    ChannelGeometry: ("nx", "ny"),
}


#: Refinement from which ``--error-bar auto`` computes the error bar: the companion then cost
#: 22-30 % of the run (33-152 % below, where the fixed costs of a sub-second run dominate;
#: docs/accuracy/error_bars.md).
AUTO_FROM_REFINEMENT = 4
#: The values of ``--error-bar``.
MODES = ("auto", "on", "off")


def wanted(geometry, mode: str) -> bool:
    """Whether to compute the error bar: ``on``, ``off``, or ``auto`` (on from refinement 4)."""
    if mode not in MODES:
        raise ValueError(f"error_bar = {mode!r} is out of range: allowed one of {MODES}")
    if mode == "auto":
        return getattr(geometry, "refinement", 0) >= AUTO_FROM_REFINEMENT
    return mode == "on"


def why_not(mode: str) -> str:
    """Why a run in ``mode`` has no error bar (for ``summary.json`` and the console)."""
    if mode == "off":
        return "--error-bar off"
    return (
        f"--error-bar auto computes it from --refinement {AUTO_FROM_REFINEMENT} (below, the "
        "companion costs 33-152 % of a run of a few seconds); use --error-bar on"
    )


def companion_geometry(geometry):
    """The geometry with every element count halved; None for a user mesh (a path).

    Counts are first multiplied by the refinement (which the companion sets to 1), then
    halved and rounded up.
    """
    counts = _COUNTS.get(type(geometry))
    if counts is None:
        return None
    r = getattr(geometry, "refinement", 1)
    halved = {name: max(1, math.ceil(getattr(geometry, name) * r / 2)) for name in counts}
    if "refinement" in {f.name for f in dataclasses.fields(geometry)}:
        halved["refinement"] = 1
    return dataclasses.replace(geometry, **halved)


def size_ratio(fine_cells: int, coarse_cells: int) -> float:
    """Ratio of the cell sizes of two 2D meshes of the same domain: sqrt of the cell counts."""
    return math.sqrt(fine_cells / coarse_cells)


def grid_convergence_index(
    fine: float, coarse: float, ratio: float, order: float = ORDER, safety: float = SAFETY
) -> float:
    """Estimated error of ``fine``: safety |fine - coarse| / (ratio^order - 1)."""
    if not ratio > 1:
        raise ValueError(f"ratio = {ratio!r} is out of range: allowed ratio > 1")
    return safety * abs(fine - coarse) / (ratio**order - 1.0)


def estimate(qoi: dict, companion_qoi: dict, ratio: float) -> dict:
    """The estimated error of each quantity of interest (same keys and units)."""
    return {k: grid_convergence_index(v, companion_qoi[k], ratio) for k, v in qoi.items()}
