"""Observed orders, Richardson extrapolation and cost exponents: plain numbers, no dolfinx."""

from __future__ import annotations

import math

import numpy as np

from ..error_bar import extrapolate


def observed_rates(results: list, key: str) -> list[float]:
    """Orders between successive levels: log(e_i / e_i+1) / log(h_i / h_i+1).

    ``results`` have the attribute ``h`` (cell size) and the error attribute ``key``.
    """
    e = [getattr(r, key) for r in results]
    h = [r.h for r in results]
    return [math.log(e[i] / e[i + 1]) / math.log(h[i] / h[i + 1]) for i in range(len(e) - 1)]


def richardson(values, ratio: float = 2.0) -> tuple[float, float]:
    """Richardson extrapolation from the three finest of a sequence refined by ``ratio``.

    Args:
        values: a quantity on successively refined meshes (at least three).
        ratio: refinement ratio between levels.

    Returns:
        (extrapolated value, observed order), by
        :func:`silo_dolfinx.error_bar.extrapolate` (the order is
        log(|f1 - f2| / |f2 - f3|) / log(ratio) with f3 the finest).

    Raises:
        ValueError: if fewer than three values, or the differences do not decrease
            monotonically (no asymptotic range: no order can be observed).
    """
    if len(values) < 3:
        raise ValueError(f"richardson needs >= 3 levels, got {len(values)}")
    coarse, mid, fine = (float(v) for v in values[-3:])
    return extrapolate(fine, mid, coarse, ratio, ratio)


def fit_exponent(ndofs, seconds) -> float:
    """Least-squares k in seconds ~ ndofs^k (NaN with fewer than two positive points)."""
    pts = [(math.log(n), math.log(t)) for n, t in zip(ndofs, seconds) if n > 0 and t > 0]
    if len(pts) < 2:
        return math.nan
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def difference_orders(values, ratio: float = 2.0) -> list[float]:
    """Orders of the successive differences of a series refined by ``ratio`` per level.

    log(|f_i+1 - f_i| / |f_i+2 - f_i+1|) / log(ratio); NaN where a difference is zero.
    """
    d = [abs(b - a) for a, b in zip(values, values[1:], strict=False)]
    return [
        math.log(a / b) / math.log(ratio) if a > 0 and b > 0 else math.nan
        for a, b in zip(d, d[1:], strict=False)
    ]
