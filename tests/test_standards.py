"""EN 1991-4 / Janssen and the hopper slice solution against hand values."""

import math

import numpy as np
import pytest

from silo_dolfinx.standards import HopperSlice, JanssenBin, steep_limit


def test_janssen_limits_and_hand_value():
    j = JanssenBin(unit_weight=15.92, phi=33.0, phi_wall=33.0, radius=0.5)
    k = 1.1 * (1 - math.sin(math.radians(33)))
    mu = math.tan(math.radians(33))
    assert j.K == pytest.approx(k, rel=1e-14)
    assert j.vertical_filling(1e6) == pytest.approx(15.92 * 0.5 / (k * mu), rel=1e-12)
    assert j.horizontal_filling(1e6) == pytest.approx(15.92 * 0.5 / mu, rel=1e-12)
    # small depth: hydrostatic-like gamma K z
    assert j.horizontal_filling(1e-6) == pytest.approx(15.92 * k * 1e-6, rel=1e-5)
    # hand value at z = z0: p_hf = gamma R / mu (1 - 1/e); phi = 33: K = 0.500897, mu = 0.649408
    z0 = 0.5 / (0.5008971 * 0.6494076)
    assert j.z0 == pytest.approx(z0, rel=1e-6)
    assert j.horizontal_filling(j.z0) == pytest.approx(
        15.92 * 0.5 / 0.6494076 * (1 - math.exp(-1)), rel=1e-6
    )
    assert j.horizontal_discharge(2.0) == pytest.approx(1.15 * j.horizontal_filling(2.0))


def test_hopper_slice_hand_values():
    h = HopperSlice(unit_weight=1.4715, phi=25.0, phi_wall=15.0, half_angle=20.0, apex_height=4.0)
    # By hand (EN 1991-4, discharge ratio F_e, cone): sin 15 deg / sin 25 deg = 0.25882 / 0.42262
    # = 0.61242, arcsin 37.765 deg, eps = 52.765 deg, cos eps = 0.60509, cos(40 + eps) =
    # cos 92.765 deg = -0.048232; F = (1 + (0.42262)(0.60509)) / (1 + 0.42262 (0.048232))
    # = 1.255724 / 1.020384 = 1.230639; n = 2 (F tan 15 / tan 20 + F) - 2
    # = 2 (1.230639 x 0.267949 / 0.363970 + 1.230639) - 2 = 2.273228.
    assert h.F == pytest.approx(1.230639, rel=2e-5)
    assert h.n == pytest.approx(2.273228, rel=2e-5)
    # zero at the apex and at a free top surface; positive inside
    assert h.vertical(0.0) == 0.0
    assert h.vertical(4.0) == pytest.approx(0.0, abs=1e-12)
    x = np.linspace(0.1, 3.9, 20)
    assert np.all(h.normal(x) > 0)
    # the closed form satisfies the slice equation dp_v/dx = n p_v / x - gamma (x measured up)
    xs, dx = 2.0, 1e-6
    dpdx = (h.vertical(xs + dx) - h.vertical(xs - dx)) / (2 * dx)
    assert dpdx == pytest.approx(h.n * h.vertical(xs) / xs - 1.4715, rel=1e-6)


@pytest.mark.parametrize("conical", [True, False])
@pytest.mark.parametrize(("beta", "state"), [(20.0, "discharge"), (20.0, "filling"), (40.0, "")])
def test_hopper_slice_carries_its_weight(conical, beta, state):
    # Whole hopper, apex to transition: weight + top load = the walls' vertical support,
    # P p_n (tan beta + mu_eff) per unit height, P the perimeter (2 pi x tan beta or 2) and
    # A the area (pi x^2 tan^2 beta or 2 x tan beta). Holds only with the exponent of the slice
    # balance: S (F mu cot beta + F) - 2 gives a wedge's walls 1.9 to 5.8 times the weight.
    # beta = 40 is shallow (K = 0.6473, mu_h = tan 15: tan 40 = 0.84 > 0.66).
    h = HopperSlice(1.5, 25.0, 15.0, beta, 4.0, conical, 3.0, state or "discharge")
    assert h.steep == (beta == 20.0)
    t = math.tan(math.radians(beta))
    x = np.geomspace(1e-9, 4.0, 400001)
    area = math.pi * (x * t) ** 2 if conical else 2 * x * t
    perimeter = 2 * math.pi * x * t if conical else 2.0
    trapezoid = getattr(np, "trapezoid", None) or np.trapz  # noqa: NPY201 (numpy 1.x)
    support = trapezoid(perimeter * h.normal(x) * (t + h.mu_eff), x)
    weight = trapezoid(1.5 * area, x) + 3.0 * area[-1]
    assert support == pytest.approx(weight, rel=1e-4)


def test_shallow_hopper_hand_values():
    # The paper's silo hopper: wedge, phi = phi_w = 33, tan beta = 0.5 (shallow, 0.5 > 0.384).
    # K = 1.1 (1 - sin 33) = 0.500897; mu_heff = (1 - K) / (2 x 0.5) = 0.499103 (6.26);
    # F_f = 1 - 0.2 / (1 + 0.5 / 0.499103) = 1 - 0.2 / 2.001797 = 0.900090;
    # n = S (1 - b) mu_heff cot beta = 1 x 0.8 x 0.499103 x 2 = 0.798565 (6.28).
    beta = math.degrees(math.atan(0.5))
    kw = dict(unit_weight=15.92, phi=33.0, phi_wall=33.0, half_angle=beta, apex_height=1.0)
    f = HopperSlice(conical=False, state="filling", **kw)
    e = HopperSlice(conical=False, state="discharge", **kw)
    assert not f.steep
    assert f.mu_eff == pytest.approx(0.499103, rel=2e-6)
    assert f.F == pytest.approx(0.900090, rel=2e-6) and e.F == f.F  # discharge = filling
    assert f.n == pytest.approx(0.798565, rel=2e-6) and e.n == f.n
    # a cone: twice the exponent (S = 2)
    assert HopperSlice(conical=True, **kw).n == pytest.approx(2 * 0.798565, rel=2e-6)


def test_steep_and_shallow_filling_meet_at_the_bound():
    # At tan beta = (1 - K) / (2 mu_h) the mobilised friction is mu_h: filling F and n agree
    # on both sides of the bound (cone and wedge).
    phi, pw = 30.0, 20.0
    beta = math.degrees(math.atan(steep_limit(phi, pw)))
    for conical in (True, False):
        lo, hi = (
            HopperSlice(1.0, phi, pw, beta + d, 2.0, conical, state="filling")
            for d in (-1e-7, 1e-7)
        )
        assert lo.steep and not hi.steep
        assert (hi.F, hi.n) == pytest.approx((lo.F, lo.n), rel=1e-6)


def test_hopper_slice_rejects_rough_wall():
    with pytest.raises(ValueError, match="phi_wall"):
        HopperSlice(1.0, phi=25.0, phi_wall=30.0, half_angle=20.0, apex_height=1.0)


def test_reference_curves_cone_wedge_and_switch():
    # A hopper gets the slice curves (filling, discharge) of its own shape: S = 2 (cone) or 1
    # (wedge), so the wedge exponent is n = F tan(phi_w) / tan(beta) + F - 2. Under a bin the
    # hopper starts from the bin's Janssen vertical stress: the discharge curve jumps there to
    # F_e p_vf (the switch peak), the filling curve to F_f p_vf.
    import math

    from silo_dolfinx.cases import case_scene
    from silo_dolfinx.standards import JanssenBin, reference_curves

    cone, _ = reference_curves(case_scene("hopper"))
    wedge, note = reference_curves(case_scene("hopper", kinematics="plane"))
    assert [c[0] for c in cone] == ["EN 1991-4 hopper, filling", "EN 1991-4 hopper, discharge"]
    assert len(wedge) == 2 and "wedge" in note
    # filling by hand: F_f = 1 - 0.2 / (1 + tan 20 / tan 15) = 1 - 0.2 / 2.35838 = 0.915196
    filling = HopperSlice(1.4715, 25.0, 15.0, 20.0, 4.0, state="filling")
    assert filling.F == pytest.approx(0.915196, rel=1e-5)
    scene = case_scene("hopper", bin_height=1.0)
    curves, note = reference_curves(scene)
    labels = [c[0] for c in curves]
    assert labels[:2] == ["EN 1991-4 Janssen, filling", "EN 1991-4 Janssen, discharge (x 1.15)"]
    g = scene.geometry
    j = JanssenBin(scene.rho_g, 25.0, 15.0, g.top_radius / 2)
    p_vf = float(j.vertical_filling(1.0))
    top = {label: kpa[-1] for label, y, kpa in curves[2:]}
    below = g.outlet_radius / math.tan(math.radians(g.half_angle_deg))
    e = HopperSlice(scene.rho_g, 25.0, 15.0, g.half_angle_deg, g.cone_height + below, True, p_vf)
    assert top["EN 1991-4 hopper, discharge"] == pytest.approx(e.F * p_vf, rel=1e-9)
    assert top["EN 1991-4 hopper, discharge"] > curves[1][2][0]  # the switch exceeds the bin
    with pytest.raises(ValueError, match="state"):
        HopperSlice(1.0, 25.0, 15.0, 20.0, 1.0, state="emptying")


def test_steep_or_shallow_by_en_1991_4_eq_6_1():
    # tan(beta) < (1 - K) / (2 mu_h), K = 1.1 (1 - sin phi). Dlubal's worked example (cement,
    # K = 0.450, mu_h = 0.458): beta = 39.8 deg is shallow (0.83 > 0.60). The paper's hopper
    # (phi 25, phi_w 15, beta 20: 0.364 < 0.681) is steep; the paper's silo hopper (wedge,
    # phi = phi_w = 33, tan beta = 0.5 > 0.384) is shallow: one curve, filling = discharge.
    from silo_dolfinx.cases import case_scene
    from silo_dolfinx.standards import is_steep, reference_curves

    phi_k = math.degrees(math.asin(1 - 0.450 / 1.1))  # the phi that gives K = 0.450
    assert not is_steep(phi_k, math.degrees(math.atan(0.458)), 39.8)
    assert is_steep(phi_k, math.degrees(math.atan(0.458)), 30.0)  # tan 30 = 0.577 < 0.60
    assert is_steep(25.0, 15.0, 20.0)
    curves, note = reference_curves(case_scene("silo"))
    assert [c[0] for c in curves] == [
        "EN 1991-4 Janssen, filling",
        "EN 1991-4 Janssen, discharge (x 1.15)",
        "EN 1991-4 shallow hopper, filling = discharge",
    ]
    assert "shallow by EN 1991-4 eq. (6.1)" in note and "0.384" in note
