"""The default solver: agreement with Picard, convergence rate, zeta independence, named stops."""

import math

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.diagnosis import diagnose
from silo_dolfinx.errors import SolverError
from silo_dolfinx.history import Stop
from silo_dolfinx.materials import Newtonian
from silo_dolfinx.meshes import ChannelGeometry
from silo_dolfinx.meshes.groups import cell_nodes
from silo_dolfinx.mixed_problem import MixedProblem
from silo_dolfinx.newton import solve_newton
from silo_dolfinx.newton_options import NewtonOptions
from silo_dolfinx.scene import Scene
from silo_dolfinx.simulation import build_mesh, run

SMALL = dict(n_across=4, n_hopper=3, n_bin=3, row_grading=1.0)


def _relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """||a - b|| / ||a|| over all ranks (owned values of the same partition)."""
    comm = MPI.COMM_WORLD
    diff = comm.allreduce(float(np.sum((a - b) ** 2)), op=MPI.SUM)
    return math.sqrt(diff / comm.allreduce(float(np.sum(a**2)), op=MPI.SUM))


def test_newton_and_picard_agree():
    picard = run(
        case_scene(
            "silo",
            solver="picard",
            epsilon=1e-300,
            rtol=1e-10,
            max_iterations=2000,
            zeta=1e4,
            **SMALL,
        ),
        MPI.COMM_WORLD,
    )
    newton = run(case_scene("silo", solver="newton", rtol=1e-10, zeta=1e4, **SMALL), MPI.COMM_WORLD)
    assert picard.solve.converged and newton.solve.converged
    assert newton.solve.linear_solves < picard.solve.linear_solves
    for key, value in picard.qoi.items():
        assert newton.qoi[key] == pytest.approx(value, rel=1e-6, abs=1e-12), key


def test_superlinear_convergence():
    result = run(case_scene("silo", rtol=1e-11, **SMALL), MPI.COMM_WORLD)
    res = [h.residual for h in result.solve.history if h.method.startswith("newton")]
    assert result.solve.converged and res[-1] <= 1e-11
    # observed order log(r_k+1) / log(r_k) of the last two steps (exact Newton at the end)
    orders = [math.log(res[i + 1]) / math.log(res[i]) for i in (-3, -2)]
    assert min(orders) >= 1.3, (res[-4:], orders)


def test_zeta_independence():
    q6 = run(case_scene("silo", zeta=1e6, **SMALL), MPI.COMM_WORLD).qoi
    q10 = run(case_scene("silo", zeta=1e10, **SMALL), MPI.COMM_WORLD).qoi
    for key, value in q6.items():
        assert q10[key] == pytest.approx(value, rel=5e-3), key


@pytest.mark.two_ranks
def test_default_silo_ranks_agree():
    serial = run(case_scene("silo"), MPI.COMM_SELF)
    distributed = run(case_scene("silo"), MPI.COMM_WORLD)
    assert serial.solve.converged and distributed.solve.converged
    assert serial.solve.residual <= 1e-8 and distributed.solve.residual <= 1e-8
    for key, value in serial.qoi.items():
        assert distributed.qoi[key] == pytest.approx(value, rel=1e-7), key


def mixed_problem(small=True, **params):
    scene = case_scene("silo", **(SMALL if small else {}), **params)
    return MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene)


def test_named_stop_iteration_limit():
    result = solve_newton(mixed_problem(), mu0=150.0, max_iterations=4)
    assert result.stop is Stop.ITERATION_LIMIT and not result.converged
    assert result.reason.startswith("iteration limit 4")
    assert "largest viscosity" in result.reason and "ill-posed" in result.reason


def test_stop_diagnosis_states_what_was_measured():
    # All of R_y in one cell of rank 0: the diagnosis names 1 cell at that cell's centre, the
    # largest viscosity given, and advises a smaller cap only when that cell is at the cap.
    comm = MPI.COMM_WORLD
    pb = mixed_problem()
    n = pb.law.num_cells
    mesh = pb.tagged.mesh
    r_y, means = np.zeros(n), np.full(n, 10.0)
    if comm.rank == 0:
        r_y[0] = 1.0
    centre = comm.bcast(mesh.geometry.x[cell_nodes(mesh)[0]].mean(axis=0), root=0)
    text = diagnose(pb, r_y, means)
    assert f"in 1 cell(s) at x {centre[0]:.3g}-{centre[0]:.3g} m" in text, text
    assert f"y {centre[1]:.3g}-{centre[1]:.3g} m" in text, text
    assert "largest viscosity 10 kPa s" in text and "0 % of ||R_y||^2 in cells at the cap" in text
    assert "--mu-max" not in text
    if comm.rank == 0:
        means[0] = 9000.0
    text = diagnose(pb, r_y, means)
    assert "largest viscosity 9e+03 kPa s" in text and "100 % of ||R_y||^2" in text, text
    assert "--mu-max" in text


def test_named_stop_stalled():
    options = NewtonOptions(stall_window=1, shift0=1e3)
    result = solve_newton(mixed_problem(), mu0=150.0, options=options)
    assert result.stop is Stop.STALLED and not result.converged
    assert result.reason.startswith("stalled at residual")


def test_named_stop_diverged():
    # no damping at all (dt = 1e12, no step cap) from the first Picard iterate, no rejection;
    # the paper's law (with the well-posed law these undamped steps converge)
    result = solve_newton(
        mixed_problem(small=False, law="paper", row_grading=1.0),
        mu0=150.0,
        options=NewtonOptions(shift0=1e-12, max_rejections=0, max_log_step=math.inf),
    )
    assert result.stop is Stop.DIVERGED and not result.converged
    assert result.reason.startswith("diverged")


def test_named_stop_nan():
    def poisoned(x):
        return np.vstack([np.zeros(x.shape[1]), np.full(x.shape[1], np.nan)])

    scene = Scene("nan", "plane", ChannelGeometry(), Newtonian(1.0), prescribed={"top": poisoned})
    problem = MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene)
    with pytest.raises(SolverError, match="NaN"):
        solve_newton(problem, mu0=1.0)


def test_direct_steps_equal_krylov_steps():
    # The Woodbury step (one factorisation, no Krylov iterations) is the same Newton step as
    # GMRES on the shell operator: both reach the same solution, the direct one with no
    # Krylov iterations at all.
    states, histories = [], []
    for step in ("krylov", "direct"):
        problem = mixed_problem()
        result = solve_newton(problem, 150.0, rtol=1e-10, options=NewtonOptions(step=step))
        assert result.converged, result.reason
        states.append(problem.w.x.petsc_vec.array_r.copy())  # owned values, same partition
        histories.append(result.history)
    assert any(h.krylov > 0 for h in histories[0])
    assert all(h.krylov == 0 for h in histories[1])
    assert any(h.method == "newton-d" for h in histories[1])
    # the same number of Newton steps: a wrong Woodbury formula would fall back to a slow,
    # Picard-like iteration
    assert len(histories[1]) <= len(histories[0]) + 2
    assert _relative_difference(states[0], states[1]) <= 1e-8


def test_halved_step_saves_the_rejection():
    # Paper's silo with the paper's law: one pseudo-time step more than doubles ||R||. Halving
    # it (one solve) instead of rejecting it (the trial plus restoring the factorisation at y,
    # two solves, and a 4x larger shift for the rest of the run) reaches the same solution in
    # fewer solves.
    runs = {}
    for backtracks in (0, 1):
        problem = mixed_problem(small=False, law="paper", row_grading=1.0)
        options = NewtonOptions(backtracks=backtracks)
        result = solve_newton(problem, mu0=150.0, rtol=1e-10, options=options)
        assert result.converged, result.reason
        runs[backtracks] = (result, problem.w.x.petsc_vec.array_r.copy())
    assert runs[1][0].linear_solves < runs[0][0].linear_solves
    assert runs[1][0].linear_solves <= 20  # the [solver] target on the paper's silo
    assert _relative_difference(runs[0][1], runs[1][1]) <= 1e-7
