"""Graded meshes and the pointwise viscosity option."""

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.errors import RangeError
from silo_dolfinx.meshes import SiloGeometry, build_silo
from silo_dolfinx.scene import Numerics
from silo_dolfinx.simulation import run


def _row_heights(geometry):
    """Sorted distinct node heights on the axis (x = 0) of the silo mesh, gathered."""
    tagged = build_silo(geometry, MPI.COMM_WORLD)
    x = tagged.mesh.geometry.x
    on_axis = x[np.abs(x[:, 0]) < 1e-12, 1]
    heights = np.concatenate(MPI.COMM_WORLD.allgather(on_axis))
    return np.unique(np.round(heights, 12))


def test_row_grading_refines_outlet_and_junction_keeps_counts():
    uniform = _row_heights(SiloGeometry(refinement=2, row_grading=1.0))
    graded = _row_heights(SiloGeometry(refinement=2, row_grading=0.2, bin_grading=0.5))
    assert uniform.size == graded.size  # the same rows, moved
    n = 2 * SiloGeometry().n_hopper  # the first rows on the axis are the hopper's
    rows, bins = np.diff(graded)[:n], np.diff(graded)[n:]
    assert rows[0] < 0.5 * rows[n // 2] and rows[-1] < 0.5 * rows[n // 2]
    assert bins[0] == pytest.approx(0.5 * bins[-1], rel=1e-6)  # junction row / top row
    assert np.allclose(np.diff(uniform)[:n], np.diff(uniform)[0])


@pytest.mark.parametrize("name", ["row_grading", "column_grading", "bin_grading"])
@pytest.mark.parametrize("value", [0.0, 1.5])
def test_grading_out_of_range(name, value):
    with pytest.raises(RangeError, match=rf"^{name} = .*0 < {name} <= 1") as info:
        SiloGeometry(**{name: value})
    assert info.value.flag == "--" + name.replace("_", "-")


def test_pointwise_needs_the_newton_solver():
    with pytest.raises(RangeError, match="viscosity"):
        Numerics(viscosity="pointwise", solver="picard")


def test_pointwise_run_is_converged_and_differs_from_the_cell_mean():
    # The law at the quadrature points is a different discretisation: on the coarse silo its
    # discharge is far closer to the fine-mesh value (0.098 m^2/s) than the cell mean's 0.049.
    cell = run(case_scene("silo"), MPI.COMM_WORLD)
    point = run(case_scene("silo", viscosity="pointwise"), MPI.COMM_WORLD)
    assert point.solve.converged and point.solve.residual <= 1e-8
    assert any(h.method == "pointwise" for h in point.solve.history)
    assert cell.qoi["discharge"] < 0.06 < point.qoi["discharge"] < 0.1


def test_pointwise_from_a_coarser_mesh_is_the_same_solution_in_fewer_steps():
    # Grid sequencing: the r = 2 solve started from the interpolated r = 1 solution converges
    # to the solution of the start from scratch (to the solver tolerance) in fewer steps. A
    # broken interpolation (swapped or shifted fields) would not converge from there, and the
    # record would say the start was abandoned.
    comm = MPI.COMM_WORLD
    coarse = run(case_scene("silo", viscosity="pointwise"), comm)
    scene = case_scene("silo", refinement=2, viscosity="pointwise")
    alone = run(scene, comm)
    started = run(scene, comm, coarse.problem)
    assert started.solve.converged and started.solve.history[0].method == "interpolated"
    assert "coarser mesh (130 cells)" in started.solve.reason
    assert "abandoned" not in started.solve.reason
    assert started.solve.iterations < 0.75 * alone.solve.iterations
    for key, value in alone.qoi.items():
        assert started.qoi[key] == pytest.approx(value, rel=1e-6)


def test_a_failed_coarse_start_falls_back_to_the_cell_mean_start():
    comm = MPI.COMM_WORLD
    coarse = run(case_scene("silo", viscosity="pointwise"), comm)
    coarse.problem.w.x.array[:] = np.nan  # a start that cannot converge
    started = run(case_scene("silo", viscosity="pointwise"), comm, coarse.problem)
    assert started.solve.converged and "from the cell-mean solution" in started.solve.reason
    assert "the start from a coarser mesh was abandoned" in started.solve.reason
    assert np.isfinite(started.problem.w.x.array).all()
