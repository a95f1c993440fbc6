"""An error bar on every answer: coarser companion meshes and the grid convergence index.

The companions are the same built-in geometry with every element count halved, and halved
again (rounded up; the wall layer keeps at least its rows at refinement 1), so a refinement-r
mesh is compared with r / 2 and r / 4 when r is divisible. For each quantity of interest q the
estimated discretisation error of the fine answer is a grid convergence index (Roache 1994,
1998; Celik et al. 2008, J. Fluids Eng. 130, 078001)

    GCI = F_s |q_fine - q_half| / (rho^p - 1),

with rho the ratio of the cell sizes (sqrt of the ratio of the cell counts). For the flow
rates (:data:`EXTRAPOLATED`), where the three values converge monotonically at an observed
order p_obs >= 0.5 (:func:`extrapolate`), the bar is Celik's F_s = 1.25 at p = min(p_obs, 1):
the cap because at these meshes the observed orders (1.5-2.5 at refinement 4) exceed the
asymptotic ones of the mesh-family study (1.1-1.2, docs/accuracy/grading.md), and the bar
shrinks with them. Elsewhere (the peak wall stress, which converges irregularly, and its
height; three values that oscillate or have no asymptotic range; no quartered mesh) it is
Roache's two-grid F_s = 3 at p = 1: with three grids for the peak too, 89 of 96 bars
bracketed their errors instead of 93. Measured by
``scripts/error_bars.py`` on 24 meshes (silo and hopper, refinement 1-8, both viscosity
options) against fine-mesh references: :data:`MEASURED` (docs/accuracy/error_bars.md).

With the pointwise viscosity the three grids also give Richardson extrapolation at the
observed order: q_ext = q_1 + (q_1 - q_2) / (rho_21^p - 1). It is given for the discharge and
the outlet axis velocity only, where the three values converge monotonically at an order
between 0.5 and 4; its error bar is the run's. The extrapolated flow rates were closer to the
reference than the run's in every pointwise case, while with the cell mean the outlet
velocity's was not, nor the peak stress's with either. Units: those of each quantity.
"""

from __future__ import annotations

import dataclasses
import math

#: Roache's safety factor for a two-grid estimate.
SAFETY = 3.0
#: Assumed order of convergence of the quantities of interest.
ORDER = 1.0
#: Celik et al.'s safety factor where three grids converge monotonically.
SAFETY_THREE = 1.25
#: The highest order a three-grid bar uses (observed orders above it shrink the bar too much:
#: 7 of 32 misses at the observed order, docs/accuracy/error_bar_research.md).
ORDER_CAP = 1.0
#: The bars' record against fine-mesh references (docs/accuracy/error_bars.md, written by
#: scripts/error_bars.py; tests/test_error_bar.py checks it against error_bar_checks.csv):
#: the share of bars that bracket the error, and the median of bar / error, for the bar of
#: :func:`sharpened` (three grids where monotone) and the two-grid bar of :func:`estimate`.
MEASURED = {
    "three_grids": {"reliability": 0.969, "median_effectivity": 2.18, "checks": 96},
    "two_grids": {"reliability": 0.969, "median_effectivity": 4.45, "checks": 96},
}
#: Observed orders outside this range are not trusted for extrapolation.
ORDER_RANGE = (0.5, 4.0)
#: The quantities that are extrapolated: the flow rates (the peak stress converges
#: irregularly, and its height, where the peak is broad, is ill-conditioned).
EXTRAPOLATED = ("discharge", "axis_velocity_outlet_m_s")
#: The viscosity options with which the three-grid extrapolation is given (measured).
EXTRAPOLATED_WITH = ("pointwise",)
#: Element counts of each geometry (by class name: this module needs no dolfinx) that the
#: companion halves.
_COUNTS = {
    "SiloGeometry": ("n_across", "n_hopper", "n_bin", "layer_rows"),
    "HopperGeometry": ("n_across", "n_hopper", "n_bin", "layer_rows"),
    "CircularGeometry": ("n_across", "n_hopper", "n_bin", "layer_rows"),
    "SlabGeometry": ("n_across", "n_hopper", "n_bin", "layer_rows"),
    "RectangularGeometry": ("n_across", "n_hopper", "n_bin", "layer_rows", "n_depth"),
    "ChannelGeometry": ("nx", "ny"),
    "FlatSiloGeometry": ("n_orifice", "n_floor", "n_height", "n_jet", "layer_rows"),
}


#: Refinement from which ``--error-bar auto`` computes the error bar: with the cell mean the
#: companion then costs 15-40 % of the run (38-132 % below, where the fixed costs of a
#: sub-second run dominate); with the pointwise viscosity the sequenced companions make the
#: whole cheaper than the run alone (docs/accuracy/error_bars.md).
AUTO_FROM_REFINEMENT = 4
#: The values of ``--error-bar``.
MODES = ("auto", "on", "off")


#: In 3D from refinement 2: the companions have 1/8 and 1/64 of the cells, and r = 2 is about
#: the largest 3D run this machine's memory holds (the --allow-large estimate refuses r = 3).
AUTO_FROM_REFINEMENT_3D = 2


def auto_from(geometry) -> int:
    """The refinement from which ``auto`` computes the error bar of a geometry."""
    three = getattr(type(geometry), "GDIM", 2) == 3
    return AUTO_FROM_REFINEMENT_3D if three else AUTO_FROM_REFINEMENT


def wanted(geometry, mode: str) -> bool:
    """Whether to compute the error bar: ``on``, ``off``, or ``auto`` (:func:`auto_from`)."""
    if mode not in MODES:
        raise ValueError(f"error_bar = {mode!r} is out of range: allowed one of {MODES}")
    if mode == "auto":
        return getattr(geometry, "refinement", 0) >= auto_from(geometry)
    return mode == "on"


def why_not(mode: str, geometry=None) -> str:
    """Why a run in ``mode`` has no error bar (for ``summary.json`` and the console)."""
    if mode == "off":
        return "--error-bar off"
    return (
        f"--error-bar auto computes it from --refinement {auto_from(geometry)} (below, the "
        "companion costs 38-132 % of a run of a few seconds); use --error-bar on"
    )


def companion_geometry(geometry):
    """The geometry with every element count halved; None for a user mesh (a path).

    Counts are first multiplied by the refinement (which the companion sets to 1), then
    halved and rounded up.
    """
    counts = _COUNTS.get(type(geometry).__name__)
    if counts is None:
        return None
    r = getattr(geometry, "refinement", 1)
    halved = {name: max(1, math.ceil(getattr(geometry, name) * r / 2)) for name in counts}
    if "refinement" in {f.name for f in dataclasses.fields(geometry)}:
        halved["refinement"] = 1
    return dataclasses.replace(geometry, **halved)


def size_ratio(fine_cells: int, coarse_cells: int, dims: int = 2) -> float:
    """Ratio of the cell sizes of two meshes of the same domain refined in ``dims`` directions.

    The cell counts' ratio to the power 1/dims: 2 for the plane and axisymmetric meshes and the
    slab (one fixed layer in depth), 3 for the circular silo (:attr:`REFINED_DIMS`).
    """
    return (fine_cells / coarse_cells) ** (1.0 / dims)


def refined_dims(geometry) -> int:
    """The number of directions in which the geometry's counts refine the mesh (2 unless set)."""
    return getattr(type(geometry), "REFINED_DIMS", 2)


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


def extrapolate(
    fine: float, mid: float, coarse: float, ratio_fine: float, ratio_coarse: float
) -> tuple[float, float]:
    """Richardson extrapolation of three grids at the observed order (Celik et al. 2008).

    Args:
        fine: the quantity on the finest mesh.
        mid: the quantity on the middle mesh.
        coarse: the quantity on the coarsest mesh.
        ratio_fine: cell-size ratio mid / fine (> 1).
        ratio_coarse: cell-size ratio coarse / mid (> 1).

    Returns:
        (extrapolated value, observed order). A zero fine difference gives (fine, inf).

    Raises:
        ValueError: the differences change sign (oscillatory convergence) or do not decrease
            (no asymptotic range), so no order can be observed.
    """
    e21, e32 = mid - fine, coarse - mid
    if e21 == 0.0:
        return fine, math.inf
    if e32 == 0.0 or e21 * e32 < 0 or abs(e21) >= abs(e32):
        raise ValueError(
            f"no monotone convergence (no asymptotic range) in {coarse:.6g}, {mid:.6g}, "
            f"{fine:.6g}: differences {e32:.3g}, {e21:.3g}"
        )
    target = math.log(abs(e32 / e21))

    def excess(order: float) -> float:  # log(e32 / e21) of a pure power law, minus the measured
        growth = (ratio_coarse**order - 1.0) / (ratio_fine**order - 1.0)
        return order * math.log(ratio_fine) + math.log(growth) - target

    lo, hi = 1e-6, 50.0  # excess increases with the order: bisection (Celik's equations)
    if excess(lo) >= 0 or excess(hi) <= 0:
        raise ValueError(f"no order in ({lo:g}, {hi:g}] fits {coarse:.6g}, {mid:.6g}, {fine:.6g}")
    for _ in range(200):
        order = 0.5 * (lo + hi)
        lo, hi = (order, hi) if excess(order) < 0 else (lo, order)
        if hi - lo < 1e-13:
            break
    order = 0.5 * (lo + hi)
    return fine + (fine - mid) / (ratio_fine**order - 1.0), order


def three_grid(
    qoi: dict, mid: dict, coarse: dict, ratio_fine: float, ratio_coarse: float, errors: dict
) -> dict:
    """Extrapolated value, observed order and error bar of the flow rates (Celik et al.).

    Args:
        qoi: the run's quantities.
        mid: those of its halved companion.
        coarse: those of its quartered companion.
        ratio_fine: cell-size ratio of the halved companion to the run.
        ratio_coarse: cell-size ratio of the quartered companion to the halved one.
        errors: the run's error bars (:func:`sharpened`), also those of the extrapolated
            values.

    Returns:
        {key: {"value", "order", "error"}} for the keys of :data:`EXTRAPOLATED` that converge
        monotonically at an order in :data:`ORDER_RANGE`; the others are left out.
    """
    out = {}
    for k in EXTRAPOLATED:
        if k not in qoi:
            continue
        try:
            value, order = extrapolate(qoi[k], mid[k], coarse[k], ratio_fine, ratio_coarse)
        except ValueError:
            continue
        if math.isinf(order) or ORDER_RANGE[0] <= order <= ORDER_RANGE[1]:
            out[k] = {"value": value, "order": order, "error": errors[k]}
    return out


def sharpened(
    qoi: dict, mid: dict, coarse: dict, ratio_fine: float, ratio_coarse: float
) -> tuple[dict, dict]:
    """The error bar of each qoi, from three grids for the flow rates (module docstring).

    Args:
        qoi: the run's quantities.
        mid: those of its halved companion.
        coarse: those of its quartered companion.
        ratio_fine: cell-size ratio of the halved companion to the run (> 1).
        ratio_coarse: cell-size ratio of the quartered companion to the halved one (> 1).

    Returns:
        ({key: error bar}, {key: order of the three-grid bar, or None where the two-grid bar
        at SAFETY and ORDER was used}), same keys and units as ``qoi``.
    """
    errors, orders = {}, {}
    for k, v in qoi.items():
        try:
            _, observed = extrapolate(v, mid[k], coarse[k], ratio_fine, ratio_coarse)
        except ValueError:  # oscillating, or no asymptotic range: the two-grid bar
            observed = None
        if k in EXTRAPOLATED and observed is not None and observed >= ORDER_RANGE[0]:
            orders[k] = min(observed, ORDER_CAP)
            errors[k] = grid_convergence_index(v, mid[k], ratio_fine, orders[k], SAFETY_THREE)
        else:
            orders[k] = None
            errors[k] = grid_convergence_index(v, mid[k], ratio_fine)
    return errors, orders
