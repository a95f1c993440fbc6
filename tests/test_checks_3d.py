"""The 3D scenes against the 2D ones: the slab against the plane silo, the circle the hopper."""

import dataclasses

from mpi4py import MPI

import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.errors import RangeError
from silo_dolfinx.meshes.slab import SlabGeometry
from silo_dolfinx.reports.checks_3d import QOI, circular_scene, slab_scene, solve_qoi
from silo_dolfinx.simulation import run


@pytest.mark.parametrize("pressure_element", ["dq1", "p1"])
def test_the_slab_equals_the_plane_silo_with_the_papers_law(pressure_element):
    # The plane solution, constant in depth, solves the 3D discrete problem: the slab's peak
    # wall stress, discharge per unit depth and outlet axis velocity equal the plane's to the
    # solver's tolerance (measured 4e-15 relative). Caught: a 3D strain rate or invariant with
    # another factor, a 3D reduced rule that is not the 2x2 one extruded, a wall layer lost in
    # 3D, gravity along another axis, the front and back without u_y = 0 (traction-free
    # there: a different flow).
    plane = case_scene("silo", law="paper", pressure_element=pressure_element)
    slab = slab_scene(plane, depth=0.1, n_depth=1)
    assert isinstance(slab.geometry, SlabGeometry) and slab.kinematics == "3d"
    expected, info2 = solve_qoi(plane, MPI.COMM_WORLD)
    got, info3 = solve_qoi(slab, MPI.COMM_WORLD)
    assert info2["converged"] and info3["converged"]
    assert info3["steps"] == info2["steps"]
    for key in QOI:
        assert got[key] == pytest.approx(expected[key], rel=1e-8), key


def test_the_centric_circular_silo_matches_the_axisymmetric_hopper():
    # The default hopper at refinement 1 and its quarter in hexahedra (832 cells, 26 413
    # unknowns), both through run: peak wall stress -0.33 %, discharge +0.58 %, the peak at the
    # same height (1.75 m), 11 steps each; the axisymmetric run's own errors at this mesh are
    # +0.8 % and -22 % (README). Caught: the y = 0 symmetry plane without u_y = 0, the wall
    # layer lost in 3D (phi_w = 15 deg against the bulk's 25), the quarter's flux not times 4,
    # the axis velocity taken off the axis.
    axi = case_scene("hopper", refinement=1)
    expected, got = run(axi), run(circular_scene(axi))
    assert expected.solve.converged and got.solve.converged
    assert got.qoi["max_wall_stress_kPa"] == pytest.approx(
        expected.qoi["max_wall_stress_kPa"], rel=0.01
    )
    assert got.qoi["max_wall_stress_height_m"] == pytest.approx(
        expected.qoi["max_wall_stress_height_m"], abs=0.1
    )
    assert got.qoi["discharge"] == pytest.approx(expected.qoi["discharge"], rel=0.02)
    assert got.qoi["axis_velocity_outlet_m_s"] == pytest.approx(
        expected.qoi["axis_velocity_outlet_m_s"], rel=0.05
    )


def test_a_geometry_of_the_other_dimension_is_refused_before_any_mesh():
    # Caught: a 3D kinematics on a plane mesh (or the reverse) reaching the mesh builder.
    with pytest.raises(RangeError, match="plane or axisymmetric for a 2D geometry"):
        dataclasses.replace(case_scene("silo"), kinematics="3d")
    with pytest.raises(RangeError, match="3d for a 3D geometry"):
        dataclasses.replace(circular_scene(case_scene("hopper")), kinematics="axisymmetric")
