"""The persistent linear solver: options read by the first solve, then gone from the database."""

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.errors import SolverError
from silo_dolfinx.linear_solver import (
    FIELD_SPLIT,
    LOW_RANK,
    LOW_RANK_FROM_CELLS_3D,
    axpy_structure,
    solver_options,
)
from silo_dolfinx.mixed_problem import MixedProblem
from silo_dolfinx.simulation import build_mesh


def _left(prefix: str) -> list[str]:
    return [key for key in PETSc.Options().getAll() if key.startswith(prefix)]


def _problem(options: dict):
    """The paper's silo with these linear-solver options, at mu0, and a zero start."""
    scene = case_scene("silo", petsc_options=options)
    pb = MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene)
    pb.set_viscosity(scene.numerics.mu0)
    x = pb.w.x.petsc_vec.duplicate()
    x.set(0.0)
    return pb, x


def test_field_split_reads_its_options_and_leaves_none():
    pb, x = _problem(FIELD_SPLIT)
    prefix = pb.linear.prefix
    assert _left(prefix)  # waiting for the first solve
    pb.solve_frozen(x)
    assert _left(prefix) == []
    # the options took effect: FGMRES with the Schur split converged on this system
    ksp = pb.linear.ksp
    assert ksp.getType() == "fgmres" and ksp.getPC().getType() == "fieldsplit"
    assert 0 < ksp.getIterationNumber() < 500
    lu, y = _problem({})
    lu.solve_frozen(y)
    assert np.isclose(x.norm(), y.norm(), rtol=1e-6)


def test_a_failed_first_solve_leaves_no_options():
    pb, x = _problem({**FIELD_SPLIT, "ksp_max_it": 2})
    with pytest.raises(SolverError, match="converged reason"):
        pb.solve_frozen(x)
    assert _left(pb.linear.prefix) == []


def _changed(pb, scale: float) -> None:
    """A <- the Picard matrix at mu0 (1 + scale x / 0.5 m): a viscosity that varies in x."""
    mu0 = pb.scene.numerics.mu0
    pb.mu.interpolate(lambda x: mu0 * (1.0 + scale * x[0] / 0.5))
    pb.assemble_operators()


def _relative_residual(A, x, b) -> float:
    r = b.duplicate()
    A.mult(x, r)
    r.axpy(-1.0, b)
    return r.norm() / b.norm()


def test_a_kept_factorisation_solves_a_changed_matrix_and_is_replaced_when_it_drifts():
    # catches: the reuse flag left set (the plain solve after it uses the stale factors),
    # GMRES not run on the kept factors (0 iterations), the fallback not refactorising, and
    # the drift rule (after a solve taking more than half the limit the next one factorises)
    pb, x = _problem({})
    pb.solve_frozen(x)  # factorises A(mu0)
    linear, A = pb.linear, pb.A
    b = x.duplicate()
    _changed(pb, 0.5)
    A.mult(x, b)
    y = x.duplicate()
    its = linear.solve_reusing(b, y, 40)
    assert 0 < its <= 40
    assert _relative_residual(A, y, b) < 1e-9
    # a plain solve of a changed matrix after the reused one factorises it: exact
    _changed(pb, 1.0)
    linear.solve(b, y)
    assert _relative_residual(A, y, b) < 1e-10
    # one iteration is not enough for a matrix this far from the factors: a new factorisation
    _changed(pb, 3.0)
    assert linear.solve_reusing(b, y, 1) == 0
    assert _relative_residual(A, y, b) < 1e-10
    # from those factors a small change: GMRES; then, at a limit below twice its count, the
    # next solve factorises at once
    _changed(pb, 3.1)
    its = linear.solve_reusing(b, y, 40)
    assert its > 0 and _relative_residual(A, y, b) < 1e-9
    _changed(pb, 3.2)
    assert linear.solve_reusing(b, y, 2 * its - 1) == 0
    assert _relative_residual(A, y, b) < 1e-10
    # the solver is a direct one again: preonly, one application
    assert linear.ksp.getType() == "preonly"


def test_the_factorisation_is_low_rank_by_default_for_large_3d_meshes_only():
    big = LOW_RANK_FROM_CELLS_3D
    assert solver_options("auto", 3, big, {}) == LOW_RANK
    assert solver_options("auto", 3, big - 1, {}) == {}
    assert solver_options("auto", 2, 100 * big, {}) == {}
    # a user who chooses the solver keeps it; other options go over the preset
    assert solver_options("auto", 3, big, {"pc_type": "fieldsplit"}) == {"pc_type": "fieldsplit"}
    assert solver_options("auto", 3, big, {"ksp_rtol": 1e-9}) == {**LOW_RANK, "ksp_rtol": 1e-9}
    assert solver_options("low-rank", 2, 10, {}) == LOW_RANK
    assert solver_options("exact", 3, 100 * big, {}) == {}


def test_the_newton_matrix_adds_c_h_as_the_same_pattern_only_if_it_is():
    # A <- A + C H adds arrays when C H has A's pattern (one entry per pair of dofs of a cell,
    # as A), and goes by rows when it does not (PETSc's axpy with the same pattern would add
    # misplaced entries). Caught: the same pattern claimed for a strict subset, or never found.
    pb, x = _problem({})
    pb.solve_frozen(x)
    pb.linearise()
    pb.shifted_solve(pb.R, x)  # A + C H, its pattern decided
    same, subset = (
        PETSc.Mat.Structure.SAME_NONZERO_PATTERN,
        PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN,
    )
    assert pb._same == same and axpy_structure(pb.A, pb._CH) == same
    diagonal = PETSc.Mat().createAIJ(pb.A.getSizes(), nnz=1, comm=pb.comm)
    start, end = diagonal.getOwnershipRange()
    for i in range(start, end):
        diagonal.setValue(i, i, 1.0)
    diagonal.assemble()
    assert axpy_structure(pb.A, diagonal) == subset
    diagonal.destroy()
