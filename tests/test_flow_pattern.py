"""Flow pattern: the classification of a run and the conical mass-flow limit."""

import math

from mpi4py import MPI

import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.reports.flow_pattern import arnold_mclean, boundaries
from silo_dolfinx.simulation import run


def test_arnold_mclean_by_hand():
    # delta = 40: (1 - sin 40) / (2 sin 40) = 0.2779, arccos = 73.86 deg; phi_w = 15:
    # sin 15 / sin 40 = 0.40265, arcsin = 23.744 deg, eps / 2 = 19.372 -> 33.694
    assert float(arnold_mclean(40.0, 15.0)) == pytest.approx(90 - 0.5 * 73.863 - 19.372, abs=0.01)
    assert float(arnold_mclean(30.0, 0.0)) == pytest.approx(
        90 - 0.5 * math.degrees(math.acos(0.5)), abs=1e-9
    )


@pytest.mark.parametrize("kinematics", ["axisymmetric", "plane"])
def test_steep_smooth_hopper_is_mass_flow_shallow_rough_is_funnel(kinematics):
    def pattern(angle, phi_wall):
        scene = case_scene(
            "hopper", kinematics=kinematics, phi=40.0, phi_wall=phi_wall, half_angle_deg=angle
        )
        return run(scene, MPI.COMM_WORLD).flow_pattern

    steep, shallow = pattern(10.0, 15.0), pattern(40.0, 35.0)
    assert steep["pattern"] == "mass flow" and steep["min_ratio"] > 0.15
    assert shallow["pattern"] == "funnel flow" and shallow["min_ratio"] < 0.05


def test_boundary_between_last_mass_and_first_funnel():
    rows = [
        dict(
            kinematics="plane",
            phi_wall=20.0,
            half_angle_deg=a,
            converged=True,
            flow_pattern="mass flow" if a < 25 else "funnel flow",
        )
        for a in (5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
    ]
    (b,) = boundaries(rows)
    assert (b["last_mass"], b["first_funnel"], b["boundary"]) == (20.0, 25.0, 22.5)
    assert b["consistent"]
