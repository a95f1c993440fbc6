"""The 3D scenes against the 2D ones: the slab against the plane silo, the circle the hopper."""

import dataclasses

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx import error_bar
from silo_dolfinx.cases import case_scene
from silo_dolfinx.errors import RangeError
from silo_dolfinx.meshes.circular import CircularGeometry
from silo_dolfinx.meshes.slab import SlabGeometry
from silo_dolfinx.quantities import WALL
from silo_dolfinx.reports.checks_3d import QOI, circular_scene, slab_scene, solve_qoi
from silo_dolfinx.simulation import run


def test_the_slab_equals_the_plane_silo_with_the_papers_law():
    # The plane solution, constant in depth, solves the 3D discrete problem: the slab's peak
    # wall stress, discharge per unit depth and outlet axis velocity equal the plane's to the
    # solver's tolerance (measured 4e-15 relative). Caught: a 3D strain rate or invariant with
    # another factor, a 3D reduced rule that is not the 2x2 one extruded, a wall layer lost in
    # 3D, gravity along another axis, the front and back without u_y = 0 (traction-free
    # there: a different flow). P1disc: the same to 1e-14 (docs/accuracy/checks_3d.md).
    plane = case_scene("silo", law="paper")
    slab = slab_scene(plane, depth=0.1, n_depth=1)
    assert isinstance(slab.geometry, SlabGeometry) and slab.kinematics == "3d"
    expected, info2 = solve_qoi(plane, MPI.COMM_WORLD)
    got, info3 = solve_qoi(slab, MPI.COMM_WORLD)
    assert info2["converged"] and info3["converged"]
    assert info3["steps"] == info2["steps"]
    for key in QOI:
        assert got[key] == pytest.approx(expected[key], rel=1e-8), key


def test_the_centric_circular_silo_matches_the_axisymmetric_hopper():
    # The default hopper on a coarse mesh (6 bulk columns, 8 rows) and its quarter in
    # hexahedra (8 859 unknowns), both through run: peak wall stress -0.55 %, discharge
    # -0.76 %, outlet axis velocity -0.68 %, the peak at the same height (the report's r = 1
    # and 2: within 0.8 %, inside the axisymmetric error bars). Caught: the y = 0 symmetry
    # plane without u_y = 0, the wall layer lost in 3D (phi_w = 15 deg against the bulk's 25),
    # the quarter's flux not times 4, the axis velocity taken off the axis.
    axi = case_scene("hopper", n_across=6, n_hopper=8)
    expected, got = run(axi), run(circular_scene(axi))
    assert expected.solve.converged and got.solve.converged
    assert got.qoi["max_wall_stress_kPa"] == pytest.approx(
        expected.qoi["max_wall_stress_kPa"], rel=0.01
    )
    # the 3D peak's height is its largest facet's midpoint, so is the axisymmetric one compared
    # (the 2D qoi's lies between facets: 1.60 m here, the facet's 1.357, the 3D's 1.357)
    facet = expected.wall[np.argmax(expected.wall[:, WALL.sigma_n]), WALL.height]
    assert got.qoi["max_wall_stress_height_m"] == pytest.approx(facet, abs=0.1)
    assert got.qoi["discharge"] == pytest.approx(expected.qoi["discharge"], rel=0.02)
    assert got.qoi["axis_velocity_outlet_m_s"] == pytest.approx(
        expected.qoi["axis_velocity_outlet_m_s"], rel=0.02
    )
    # the wall ratios' sections are 2D: none in 3D rather than NaN resultants
    assert got.wall_ratios is None and expected.wall_ratios is not None


def test_a_geometry_of_the_other_dimension_is_refused_before_any_mesh():
    # Caught: a 3D kinematics on a plane mesh (or the reverse) reaching the mesh builder.
    with pytest.raises(RangeError, match="plane or axisymmetric for a 2D geometry"):
        dataclasses.replace(case_scene("silo"), kinematics="3d")
    with pytest.raises(RangeError, match="3d for a 3D geometry"):
        dataclasses.replace(circular_scene(case_scene("hopper")), kinematics="axisymmetric")


def test_the_circular_silos_companion_halves_the_cell_size_in_all_three_directions():
    # The error bar's companion of the circular silo halves every count: 8x fewer cells, a
    # cell-size ratio of 2 (the cube root; the square root of the 2D meshes would say 2.83 and
    # shrink the bar). Caught: a 3D run with a 2D size ratio, or without a companion.
    fine = circular_scene(case_scene("hopper", refinement=2)).geometry
    half = error_bar.companion_geometry(fine)
    assert isinstance(half, CircularGeometry) and fine.num_cells == 8 * half.num_cells
    ratio = error_bar.size_ratio(fine.num_cells, half.num_cells, error_bar.refined_dims(fine))
    assert ratio == pytest.approx(2.0, rel=1e-12)
    slab = slab_scene(case_scene("silo", refinement=2)).geometry
    assert error_bar.refined_dims(slab) == 2  # one fixed layer in depth
