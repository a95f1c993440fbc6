"""Range checks shared by the geometry dataclasses: each error names the parameter and range."""

from __future__ import annotations

import math

from ..errors import RangeError


def positive(name: str, value: float, unit: str = "m") -> None:
    """Require a finite value > 0."""
    if not (math.isfinite(value) and value > 0):
        raise RangeError(name, value, f"{name} > 0 ({unit})")


def non_negative(name: str, value: float, unit: str = "m") -> None:
    """Require a finite value >= 0."""
    if not (math.isfinite(value) and value >= 0):
        raise RangeError(name, value, f"{name} >= 0 ({unit})")


def count(name: str, value: int, low: int = 1) -> None:
    """Require an integer >= low."""
    if not (isinstance(value, int) and value >= low):
        raise RangeError(name, value, f"an integer >= {low}")


def order(value: int) -> None:
    """Require geometric order 1 or 2."""
    if value not in (1, 2):
        raise RangeError("order", value, "1 (4-node) or 2 (9-node)")


def below(name: str, value: float, limit: float, what: str) -> None:
    """Require 0 < value < limit."""
    if not (math.isfinite(value) and 0 < value < limit):
        raise RangeError(name, value, f"0 < {name} < {limit:.6g} m ({what})")


def grading(name: str, value: float) -> None:
    """Require a size ratio 0 < value <= 1 (1: uniform)."""
    if not (math.isfinite(value) and 0 < value <= 1):
        raise RangeError(name, value, f"0 < {name} <= 1 (a size ratio; 1 = uniform)")
