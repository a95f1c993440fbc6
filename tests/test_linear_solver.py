"""The persistent linear solver: options read by the first solve, then gone from the database."""

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.errors import SolverError
from silo_dolfinx.linear_solver import FIELD_SPLIT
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
