"""The discharge exponent fit of the outlet-size study (plain numbers)."""

import math

import numpy as np
import pytest

from silo_dolfinx.reports.discharge import exponents, fit


def test_fit_recovers_a_power_law():
    d = np.array([0.1, 0.15, 0.2, 0.3, 0.4])
    assert fit(d, 3.0 * d**2.5) == pytest.approx(2.5, abs=1e-12)
    assert math.isnan(fit([0.1], [1.0]))


def test_exponents_group_and_bracket_with_error_bars():
    rows = [
        dict(
            kinematics="plane",
            law="wellposed",
            gamma=1.0,
            outlet_radius=r,
            converged=True,
            discharge=2.0 * (2 * r) ** 1.5,
            discharge_error=0.1 * 2.0 * (2 * r) ** 1.5,
        )
        for r in (0.05, 0.1, 0.2)
    ]
    rows.append(dict(rows[0], converged=False, discharge=99.0))  # not converged: left out
    (t,) = exponents(rows)
    assert t["n"] == pytest.approx(1.5, abs=1e-12) and t["runs"] == 3
    assert min(t["n_low"], t["n_high"]) < 1.5 < max(t["n_low"], t["n_high"])
    assert t["local"] == pytest.approx([1.5, 1.5])
