"""Jenike's radial stress field: the conical mass-flow limit against the Arnold-McLean fit."""

import math

import numpy as np
import pytest

from silo_dolfinx.radial_field import radial_field_limit, wall_yield_angle
from silo_dolfinx.reports.flow_pattern import arnold_mclean


@pytest.mark.parametrize("delta", [40.0, 50.0, 60.0])
def test_conical_limit_matches_arnold_mclean_fit(delta):
    # The fit (Arnold and McLean 1976) is to Jenike's charts, computed from this same field;
    # it follows the computed limit to 0.22 deg here. A lost hoop-stress or cot(theta) term,
    # or a sign slip in gravity, moves the limit by degrees.
    pws = [10.0, 20.0, 30.0]
    limit = radial_field_limit(delta, pws)
    assert limit == pytest.approx(arnold_mclean(delta, pws), abs=0.3)


def test_limit_falls_with_wall_friction_and_vanishes_at_delta():
    limit = radial_field_limit(40.0, [5.0, 15.0, 25.0, 35.0, 40.0, 45.0])
    assert np.all(np.diff(limit[:4]) < -5.0)
    assert limit[4] == 0.0 and limit[5] == 0.0
    assert float(radial_field_limit(40.0, 20.0)) == pytest.approx(limit[1:3].mean(), abs=1.0)


def test_wedge_field_reaches_far_past_the_cone():
    # Without the hoop stress the field exists well past any practical wedge: no limit there.
    cone, wedge = radial_field_limit(40.0, 20.0), radial_field_limit(40.0, 20.0, conical=False)
    assert cone < 30.0 and wedge > 60.0


@pytest.mark.parametrize(("delta", "phi_w"), [(40.0, 0.0), (40.0, 15.0), (30.0, 29.0)])
def test_wall_yield_angle_puts_the_wall_at_its_friction(delta, phi_w):
    # stress ratio on the wall plane of the flowing Mohr circle with psi = 90 deg + eps / 2
    sd, psi = math.sin(math.radians(delta)), math.radians(90 + wall_yield_angle(delta, phi_w) / 2)
    ratio = -sd * math.sin(2 * psi) / (1 - sd * math.cos(2 * psi))
    assert ratio == pytest.approx(math.tan(math.radians(phi_w)), abs=1e-12)


def test_delta_out_of_range():
    with pytest.raises(ValueError, match="delta = 95"):
        radial_field_limit(95.0, 20.0)
