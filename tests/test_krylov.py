"""The pressure element option and the iterative solvers' measured basis ([3d], #25 item 3)."""

from mpi4py import MPI

import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.errors import RangeError
from silo_dolfinx.linear_solver import FIELD_SPLIT_INNER_CG
from silo_dolfinx.mixed_problem import MixedProblem
from silo_dolfinx.reports.bench import one_linear_solve
from silo_dolfinx.reports.krylov import SOLVERS, inf_sup, scene_at, zero_velocity
from silo_dolfinx.reports.krylov_memory import (
    assemble_from_zero,
    memory_fits,
    report,
    solve_assembled,
)
from silo_dolfinx.reports.verification import mms_mesh, mms_scene
from silo_dolfinx.scene import Numerics
from silo_dolfinx.simulation import build_mesh, run


@pytest.fixture(scope="module")
def betas():
    """beta_h of both pairs on the silo meshes of refinement 1 and 2.

    Each is a dense eigenproblem on one rank: under mpiexec the ranks share the four (the
    distributed assembly and gather of inf_sup is the hexahedral test's).
    """
    comm = MPI.COMM_WORLD
    jobs = [("dq1", 2), ("p1", 2), ("p1", 1), ("dq1", 1)]  # the largest first, one a rank
    mine = {}
    for element, level in jobs[comm.rank :: comm.size]:
        scene = case_scene("silo", refinement=level, pressure_element=element)
        mine[element, level] = inf_sup(build_mesh(scene, MPI.COMM_SELF), scene)["beta"]
    return {k: v for part in comm.allgather(mine) for k, v in part.items()}


def test_the_paper_pair_loses_inf_sup_stability_and_p1disc_keeps_it(betas):
    # Measured: DQ1 0.113 -> 0.064 (and 0.036 at r = 4), P1disc 0.210 -> 0.211 (0.202). Caught:
    # an option that does not reach the element (the same beta for both), an eigenproblem on
    # the wrong blocks (beta of the pressure mass alone is 1 on every mesh).
    assert betas["dq1", 2] < 0.7 * betas["dq1", 1]
    assert betas["p1", 2] > 0.9 * betas["p1", 1]
    assert 0.0 < betas["dq1", 1] < betas["p1", 1] < 1.0


def test_on_hexahedra_the_paper_pair_has_spurious_pressure_modes():
    # The cube of 2^3 hexahedra, velocity given on all faces but the top: Q2 x DQ1 has 4
    # pressures no velocity sees (6 at n = 3, 8 at n = 4: 2n), P1disc none (beta 0.264, and
    # 0.265 at n = 4 and 6); the default pressure in 3D is P1disc. Caught: a 3D default that
    # is DQ1, an option that does not reach the hexahedral element.
    got = {}
    for element in ("auto", "dq1"):
        scene = mms_scene("3d", Numerics(pressure_element=element), zero_velocity)
        got[element] = inf_sup(mms_mesh(2, "3d", MPI.COMM_WORLD), scene)
    assert got["dq1"]["zero_modes"] == 4 and got["dq1"]["beta"] == 0.0
    assert got["auto"]["zero_modes"] == 0 and got["auto"]["beta"] > 0.2


def test_both_pairs_converge_to_the_same_discharge():
    # The same equations, two discretisations: their discharges differ by +2.2 % at r = 1 and
    # +1.3 % at r = 2 (halving with h, as the discharge's own error does). Caught: a P1disc
    # pressure tested on the wrong rule or with the wrong weight (a difference that stays).
    diffs = []
    for level in (1, 2):
        q = {}
        for element in ("dq1", "p1"):
            result = run(case_scene("silo", refinement=level, pressure_element=element))
            assert result.solve.converged
            q[element] = result.qoi["discharge"]
        diffs.append(abs(q["p1"] - q["dq1"]) / q["dq1"])
    assert 1e-4 < diffs[1] < 0.75 * diffs[0]


@pytest.fixture(scope="module")
def converged_silo():
    scene = case_scene("silo", refinement=1, pressure_element="p1")
    result = run(scene)
    lu, x = one_linear_solve(result.problem.tagged, scene, result.problem.cell_viscosities())
    return result.problem, x


@pytest.mark.parametrize("label", ["bfbt_exact", "bfbt_gamg"])
def test_bfbt_solves_the_picard_system_at_the_converged_viscosity(converged_silo, label):
    # A viscosity contrast of 2e4: the scaled BFBT takes 32 outer iterations with exact blocks
    # and 70 / 85 (1 / 2 ranks) with one GAMG V-cycle on the velocity, to the LU solution.
    # Caught: LSC without its diagonal scaling (133 with exact blocks at r = 2).
    problem, x = converged_silo
    scene = case_scene("silo", refinement=1, pressure_element="p1", petsc_options=SOLVERS[label])
    out, _ = one_linear_solve(problem.tagged, scene, problem.cell_viscosities(), x)
    assert out["converged"] and out["difference"] < 1e-6
    assert out["iterations"] <= (45 if label == "bfbt_exact" else 100)


def test_the_pressure_element_is_checked_by_flag():
    with pytest.raises(RangeError, match="pressure.element"):
        case_scene("silo", pressure_element="p2")
    with pytest.raises(RangeError, match="pressure.element.*picard"):
        case_scene("silo", pressure_element="p1", solver="picard")


@pytest.mark.parametrize("case", ["silo", "circular (3D)"])
def test_the_inner_cg_split_solves_with_the_node_block_size(case):
    # The velocity block inherits the velocity's components per node (GAMG aggregates a node's
    # components together) and its CG to 1e-8 makes the outer count nearly the exact block's:
    # at mu0 41 outer iterations on the 3D silo's 1 165 unknowns (one GAMG V-cycle instead of
    # the inner CG: 50 / 52 on 1 / 2 ranks), 54 on the plane silo at r = 1 (V-cycle: 83 / 97),
    # on 1 and 2 ranks. Caught (both checked): the index set without its block size (bs 1),
    # the inner KSP left preonly (by the count as well as the type).

    def scene_of(**options):
        if case == "silo":
            return case_scene("silo", refinement=1, pressure_element="p1", **options)
        return scene_at(case, 1, pressure_element="p1", **options)

    lu_scene = scene_of()
    tagged = build_mesh(lu_scene, MPI.COMM_WORLD)
    mu0 = lu_scene.numerics.mu0
    _, x = one_linear_solve(tagged, lu_scene, mu0)
    split = scene_of(petsc_options=FIELD_SPLIT_INNER_CG)
    pb = MixedProblem(tagged, split)
    pb.set_viscosity(mu0)
    assemble_from_zero(pb)
    residual, _ = solve_assembled(pb)  # pb.step: minus the solution
    velocity = pb.linear.ksp.getPC().getFieldSplitSubKSP()[0]
    assert velocity.getOperators()[0].getBlockSize() == tagged.mesh.geometry.dim
    assert velocity.getType() == "cg"
    assert residual <= 1.5e-8  # the linear system, to the outer rtol
    pb.step.axpy(1.0, x)
    assert pb.step.norm() < 1e-4 * x.norm()  # LU's solution (the penalty's conditioning: 1e-6)
    assert pb.linear.ksp.getIterationNumber() <= (60 if case == "silo" else 45)


def test_the_memory_fits_follow_the_largest_rows_above_the_fixed_memory():
    # Synthetic rows: peak = 300 MB + 0.02 N^1.2 MB, time 1e-5 N^1.5 s, and a smaller row off
    # both laws that the fit must not use. Caught: the fixed memory not subtracted (a smaller
    # exponent), the two smallest rows fitted, the 1e6 projection from the wrong row.
    def row(n, solver, off=1.0):
        return dict(
            solver=solver,
            ndofs=n,
            seconds=1e-5 * n**1.5 * off,
            peak_mb=(300.0 + 0.02 * n**1.2) * off,
            before_mb=300.0,
            iterations=1,
        )

    rows = [row(1e3, "lu", 3.0), row(1e4, "lu"), row(1e5, "lu"), row(1e4, "inner_cg")]
    fits = memory_fits(rows)
    assert set(fits) == {"lu"}  # inner_cg has one row
    f = fits["lu"]
    assert f["k_time"] == pytest.approx(1.5) and f["k_memory"] == pytest.approx(1.2)
    assert f["seconds_1m"] == pytest.approx(1e-5 * 1e9)
    assert f["peak_gb_1m"] == pytest.approx((300.0 + 0.02 * 1e6**1.2) / 1024.0)
    text = report(rows)
    assert "N^1.20" in text and f"{(300 + 0.02 * 1e5**1.2) * 1024 / 1e5:.1f}" in text
