"""The 3D slab (the plane silo extruded between frictionless walls) equals the plane silo."""

from mpi4py import MPI

import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.meshes.slab import SlabGeometry
from silo_dolfinx.reports.slab import QOI, slab_scene, solve_qoi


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
