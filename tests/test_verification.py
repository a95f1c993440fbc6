"""Manufactured solutions: observed rates of the scheme users run; Richardson helper."""

import math

import pytest

from silo_dolfinx.materials import Newtonian
from silo_dolfinx.reports.rates import observed_rates, richardson
from silo_dolfinx.reports.verification import ZETA_3D, solve_mms

#: Orders on a pair of meshes: the solver's DG0 cell means (eq. 52) are an O(h) viscosity, so
#: u converges at 2 in L2 and 1 in H1; the law at the quadrature points gives Q2's 3 and 2.
#: A solver whose eq. 52 were replaced by the pointwise law fails the first two rows.
EXPECTED = {
    "arithmetic": {"u_l2": 2.0, "u_h1": 1.0, "p_l2": 1.0},
    "geometric": {"u_l2": 2.0, "u_h1": 1.0, "p_l2": 1.0},
    "pointwise": {"u_l2": 3.0, "u_h1": 2.0},
}


@pytest.mark.parametrize("viscosity", sorted(EXPECTED))
@pytest.mark.parametrize("kinematics", ["plane", "axisymmetric"])
def test_mms_rates(kinematics, viscosity):
    # one pair: at 12 and 24 cells every rate is within 0.08 of its order (measured)
    results = [solve_mms(n, kinematics, viscosity=viscosity) for n in (12, 24)]
    for key, expected in EXPECTED[viscosity].items():
        rate = observed_rates(results, key)[-1]
        assert abs(rate - expected) <= 0.2, (key, observed_rates(results, key))
    if viscosity == "pointwise":  # DQ1 pressure at the reduced points: at least second order
        assert observed_rates(results, "p_l2")[-1] >= 1.8


def test_mms_rates_in_3d():
    # [3d]: the solver's forms on hexahedra (Q2 velocity, DQ1 pressure, the volumetric term on
    # the reduced 2x2x2 rule, the 3D strain rate), the law at the points: orders 3 and 2 at
    # 3 and 6 cells a side (measured 3.07, 2.04; the cell means are still pre-asymptotic there:
    # 1.77 and 0.90 at 6 and 12, docs/accuracy/verification.md; 1.90 and 0.96 at 12 and 18,
    # measured), at ZETA_3D.
    results = [solve_mms(n, "3d", viscosity="pointwise", zeta=ZETA_3D) for n in (3, 6)]
    assert abs(observed_rates(results, "u_l2")[-1] - 3.0) <= 0.2
    assert abs(observed_rates(results, "u_h1")[-1] - 2.0) <= 0.2
    assert observed_rates(results, "p_l2")[-1] >= 1.8


@pytest.mark.parametrize("kinematics", ["plane", "axisymmetric", "3d"])
def test_mms_rates_with_the_p1disc_pressure(kinematics):
    # --pressure-element p1 (Q2 x P1disc), the law at the points: Q2's orders 3 and 2 and a
    # second-order pressure (measured plane 3.03 / 2.01 / 2.20 at 8 -> 16, axisymmetric
    # 3.01 / 2.02 / 2.30, 3D 3.07 / 2.04 / 2.53 at 3 -> 6). Caught: a P1disc pressure tested on
    # a rule that does not integrate it exactly (a pressure order below 2).
    sizes, zeta = ((3, 6), ZETA_3D) if kinematics == "3d" else ((8, 16), 1e12)
    results = [
        solve_mms(n, kinematics, viscosity="pointwise", zeta=zeta, pressure_element="p1")
        for n in sizes
    ]
    assert abs(observed_rates(results, "u_l2")[-1] - 3.0) <= 0.2
    assert abs(observed_rates(results, "u_h1")[-1] - 2.0) <= 0.2
    assert observed_rates(results, "p_l2")[-1] >= 1.8


def test_penalty_consistency_and_round_off():
    # u error falls as 1/zeta to the discretisation floor; the penalty form's pressure then
    # loses digits to round-off while the mixed form does not
    def err(zeta, form):
        return solve_mms(16, "plane", zeta=zeta, material=Newtonian(1.0), formulation=form)

    e2, e4 = err(1e2, "penalty"), err(1e4, "penalty")
    assert e2.u_l2 / e4.u_l2 == pytest.approx(100.0, rel=0.2)
    floor = err(1e8, "mixed")
    assert err(1e13, "mixed").p_l2 == pytest.approx(floor.p_l2, rel=1e-3)
    try:  # round-off: a pressure error far above the floor, or a solve that cannot converge
        assert err(1e13, "penalty").p_l2 > 10 * floor.p_l2
    except RuntimeError as exc:
        assert "did not converge" in str(exc)


def test_richardson_known_order():
    # f(h) = 2 + 3 h^2 + 0.5 h^3 on h = 1/8, 1/16, 1/32: order -> 2 and the limit near 2
    values = [2 + 3 * h**2 + 0.5 * h**3 for h in (0.125, 0.0625, 0.03125)]
    limit, order = richardson(values)
    assert order == pytest.approx(2.0, abs=0.2)
    assert limit == pytest.approx(2.0, abs=0.01 * (values[-1] - 2.0))
    exact = [1 + 0.5 ** (3 * k) for k in range(4)]  # pure order 3
    limit, order = richardson(exact)
    assert order == pytest.approx(3.0, rel=1e-12) and limit == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError, match="no asymptotic"):
        richardson([1.0, 2.0, 1.5])
    assert math.isinf(richardson([1.0, 1.5, 1.5])[1])
