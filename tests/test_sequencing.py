"""Grid sequencing of the default solver: the same discrete solution, fewer steps, a fallback."""

import dataclasses
from types import SimpleNamespace

from mpi4py import MPI

import basix.ufl
import dolfinx
import numpy as np
import pytest

from silo_dolfinx import quantities, sequencing, wall_peak
from silo_dolfinx.cases import case_scene
from silo_dolfinx.companions import starts_only
from silo_dolfinx.continuation import solve_cell_mean
from silo_dolfinx.mixed_problem import MixedProblem
from silo_dolfinx.simulation import build_mesh
from silo_dolfinx.spaces import pressure_element, velocity_space
from silo_dolfinx.transfer import interpolate_state


def _problem(scene):
    return MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene)


def _qoi(pb):
    wall, axis = quantities.wall_stress(pb), quantities.axis_velocity(pb)
    flux = quantities.boundary_flux(pb, "outlet")
    return wall_peak.quantities_of_interest(wall, axis, flux, pb.kin.axisymmetric)


@pytest.fixture(scope="module")
def silo_chain():
    """The silo at refinement 1 solved, the scene of refinement 2, and its solve from scratch."""
    coarse_scene, scene = (case_scene("silo", refinement=r) for r in (1, 2))
    coarse = _problem(coarse_scene)
    assert solve_cell_mean(coarse, coarse_scene.numerics).converged
    scratch = _problem(scene)
    record = solve_cell_mean(scratch, scene.numerics)
    assert record.converged
    return coarse, scene, record, _qoi(scratch)


def test_sequenced_solve_reaches_the_same_solution_in_fewer_steps(silo_chain):
    # Started from the interpolated solution of refinement 1, the exact (u, p) Newton steps
    # reach the solution of the solve from scratch (16 steps) in 7 (measured, 1 and 2 ranks;
    # 8 and 12 with the pressure evaluated at the nodes). Caught: a start that is ignored (as
    # many steps), a wrong interpolation (a different or no solution).
    coarse, scene, scratch, expected = silo_chain
    fine = _problem(scene)
    record = solve_cell_mean(fine, scene.numerics, coarse)
    assert record.converged and "interpolated solution of a coarser mesh" in record.reason
    assert record.iterations <= scratch.iterations // 2  # 7 against 16 (1 and 2 ranks)
    assert all(it.method == "newton-w" for it in record.history[1:])  # exact steps at once
    got = _qoi(fine)
    for key, value in expected.items():
        assert got[key] == pytest.approx(value, rel=1e-6), key


def test_a_sequenced_start_that_fails_is_followed_by_the_solve_from_scratch(silo_chain):
    # A warm start allowed one step (its Picard solve) cannot converge: the record keeps it,
    # then the solve from scratch reaches the same solution, and the reason says the start
    # was abandoned. Caught: no fallback (not converged), a record without the warm steps.
    coarse, scene, scratch, expected = silo_chain
    fine, num = _problem(scene), scene.numerics

    def from_scratch():
        return solve_cell_mean(fine, num)

    record = sequencing.solve_from(
        fine, coarse, num, sequencing.warm_options(num), from_scratch, steps=1
    )
    assert record.converged and "was abandoned: iteration limit 1" in record.reason
    assert record.iterations == scratch.iterations + 1  # the warm start's Picard solve
    assert _qoi(fine)["discharge"] == pytest.approx(expected["discharge"], rel=1e-6)


def test_the_sequenced_line_search_takes_the_step_of_least_residual():
    # Silo r = 4 from r = 2: with the longest decreasing step length one exact step fails and a
    # pseudo-time step follows (11 steps); the length of least residual needs none (10).
    # Caught: a line_search option that does not reach the line search.
    coarse_scene, scene = (case_scene("silo", refinement=r) for r in (2, 4))
    coarse = _problem(coarse_scene)
    assert solve_cell_mean(coarse, coarse_scene.numerics).converged
    methods = {}
    for line_search in ("first", "best"):
        fine = _problem(scene)
        options = dataclasses.replace(
            sequencing.warm_options(scene.numerics), line_search=line_search
        )
        record = sequencing.solve_from(fine, coarse, scene.numerics, options, lambda: None)
        assert record.converged
        methods[line_search] = [it.method for it in record.history]
    assert methods["first"].count("newton") == 1 and len(methods["first"]) == 11
    assert "newton" not in methods["best"] and len(methods["best"]) == 10
    assert sequencing.warm_options(scene.numerics).line_search == "best"


def test_which_scenes_are_sequenced():
    # The paper's law has more than one discrete solution (the start picks one), a Coulomb
    # wall has its own continuation, the pointwise viscosity its own sequencing; a run without
    # an error bar solves its companions first from refinement 8.
    assert sequencing.sequenced(case_scene("silo"))
    assert sequencing.sequenced(case_scene("hopper"))
    assert sequencing.sequenced(case_scene("silo", inertia=True))
    for overrides in (
        {"law": "paper"},
        {"wall_friction": "coulomb"},
        {"viscosity": "pointwise"},
        {"solver": "picard"},
    ):
        assert not sequencing.sequenced(case_scene("silo", **overrides)), overrides
    fine = case_scene("silo", refinement=sequencing.SEQUENCE_FROM)
    coarse = case_scene("silo", refinement=sequencing.SEQUENCE_FROM - 1)
    assert starts_only(fine) and not starts_only(coarse)
    assert not starts_only(case_scene("silo", refinement=sequencing.SEQUENCE_FROM, law="paper"))
    # 3D: by its cells (a 3D run costs far more per cell): refinement 1 of the circular silo
    # (832 cells) runs alone, refinement 2 (6656) and the box at refinement 2 start from theirs
    assert not starts_only(case_scene("hopper", kinematics="3d"))
    assert starts_only(case_scene("hopper", kinematics="3d", refinement=2))
    assert starts_only(case_scene("silo", kinematics="3d", refinement=2))


def _square_state(n: int, pressure: str = "dq1"):
    """A stand-in for a problem: the Q2 x DQ1 (or P1disc) state on the unit square, n x n cells."""
    comm = MPI.COMM_WORLD
    mesh = dolfinx.mesh.create_unit_square(comm, n, n, dolfinx.mesh.CellType.quadrilateral)
    el_u = basix.ufl.element("Lagrange", mesh.basix_cell(), 2, shape=(2,))
    el_p = pressure_element(mesh.basix_cell(), pressure)
    W = dolfinx.fem.functionspace(mesh, basix.ufl.mixed_element([el_u, el_p]))
    return SimpleNamespace(
        tagged=SimpleNamespace(mesh=mesh),
        W=W,
        w=dolfinx.fem.Function(W),
        comm=comm,
        collapsed=lambda i: W.sub(i).collapse(),
    )


def _centres(mesh):
    """The midpoints of the cells of this rank (owned and ghost)."""
    n = mesh.topology.index_map(2)
    cells = np.arange(n.size_local + n.num_ghosts, dtype=np.int32)
    return dolfinx.mesh.compute_midpoints(mesh, 2, cells)


@pytest.mark.parametrize("pressure", ["dq1", "p1"])
def test_the_interpolated_pressure_does_not_depend_on_the_partition(pressure):
    # A coarse pressure that jumps between cells (the number of the coarse cell's column):
    # every fine cell lies in one coarse cell and must take its value. Evaluated at the fine
    # nodes, the nodes on a coarse cell's side took either neighbour's value, whichever the
    # point search found (it depends on the partition); P1disc's default nodes all lie on the
    # cell's sides. The velocity, a quadratic, is exact.
    coarse, fine = _square_state(2, pressure), _square_state(4, pressure)
    V, dofs = coarse.W.sub(1).collapse()
    p = dolfinx.fem.Function(V)
    for cell, centre in enumerate(_centres(V.mesh)):
        p.x.array[V.dofmap.cell_dofs(cell)] = np.floor(2.0 * centre[0])
    coarse.w.x.array[np.asarray(dofs).reshape(-1)] = p.x.array
    U, udofs = coarse.W.sub(0).collapse()
    u = dolfinx.fem.Function(U)
    u.interpolate(lambda x: np.vstack([x[0] ** 2 + x[1], x[0] * x[1]]))
    coarse.w.x.array[udofs] = u.x.array
    coarse.w.x.scatter_forward()
    interpolate_state(coarse, fine)
    Vf, fdofs = fine.W.sub(1).collapse()
    # the expected nodal values per fine cell: its centre's column
    centres = _centres(Vf.mesh)
    got = fine.w.x.array[np.asarray(fdofs).reshape(-1)]
    for cell, centre in enumerate(centres[: Vf.mesh.topology.index_map(2).size_local]):
        cell_dofs = Vf.dofmap.cell_dofs(cell)
        assert np.allclose(got[cell_dofs], np.floor(2.0 * centre[0]), atol=1e-12), centre
    Uf, ufdofs = fine.W.sub(0).collapse()
    exact = dolfinx.fem.Function(Uf)
    exact.interpolate(lambda x: np.vstack([x[0] ** 2 + x[1], x[0] * x[1]]))
    owned = Uf.dofmap.index_map.size_local * 2
    assert np.allclose(
        fine.w.x.array[np.asarray(ufdofs).reshape(-1)][:owned], exact.x.array[:owned], atol=1e-12
    )


@pytest.mark.parametrize("gdim", [2, 3])
def test_the_velocity_space_holds_the_mixed_velocity_as_the_collapse_does(gdim):
    # velocity_space reads W.sub(0)'s dofs off the cell dofmaps instead of collapsing it (3.2 s
    # at 1.06M unknowns): a field put into W's velocity must come out whole in V, each
    # component in its place, owned dofs owned in W. Caught: components taken block-major
    # (u_x of one node read as u_y of another), a node order not the element's.
    comm = MPI.COMM_WORLD
    if gdim == 2:
        mesh = dolfinx.mesh.create_unit_square(comm, 5, 3, dolfinx.mesh.CellType.quadrilateral)
    else:
        mesh = dolfinx.mesh.create_unit_cube(comm, 2, 2, 3, dolfinx.mesh.CellType.hexahedron)
    el_u = basix.ufl.element("Lagrange", mesh.basix_cell(), 2, shape=(gdim,))
    W = dolfinx.fem.functionspace(
        mesh, basix.ufl.mixed_element([el_u, pressure_element(mesh.basix_cell())])
    )
    V, v_to_w = velocity_space(W, el_u)
    assert V.dofmap.bs == gdim and v_to_w.size == V.dofmap.index_map.size_local * gdim + (
        V.dofmap.index_map.num_ghosts * gdim
    )

    def field(x):
        return np.vstack([(k + 1) * x[0] ** 2 + x[1] - k * x[gdim - 1] for k in range(gdim)])

    w = dolfinx.fem.Function(W)
    w.sub(0).interpolate(field)
    w.x.scatter_forward()
    u = dolfinx.fem.Function(V)
    u.interpolate(field)
    assert np.allclose(w.x.array[v_to_w], u.x.array, atol=1e-13)
    owned = V.dofmap.index_map.size_local * gdim
    assert np.all(v_to_w[:owned] < W.dofmap.index_map.size_local)
    assert np.all(v_to_w[owned:] >= W.dofmap.index_map.size_local)


def test_a_large_quartered_mesh_starts_from_coarser_ones(monkeypatch):
    # With the bar lowered to 40 cells, the silo at refinement 2 (quartered: 42 cells) gets one
    # more level (/8: 16 cells, below the bar, so no more). The quartered mesh then starts from
    # it, and the run, its error bar and the quartered mesh's answers are those of the chain
    # without it (to the solver tolerance). Caught: the extra level not added, not the
    # quartered mesh's start, or taken into the bar.
    from silo_dolfinx import companions, error_bar

    scene = case_scene("silo", refinement=2)
    quarter = error_bar.companion_geometry(error_bar.companion_geometry(scene.geometry))
    plain = companions.run_with_error_bar(scene, MPI.COMM_WORLD, "on")
    assert "started_from_cells" not in plain.error_bar
    monkeypatch.setattr(sequencing, "COARSER_FROM_CELLS", 40)
    assert list(companions._coarser_starts(quarter)) == ["/8"]
    chain = {**companions._coarser_starts(quarter), "quarter": quarter}
    solved, _ = companions._solve_chain(scene, MPI.COMM_WORLD, chain, {})
    assert "coarser mesh (16 cells)" in solved["quarter"].solve.reason
    deeper = companions.run_with_error_bar(scene, MPI.COMM_WORLD, "on")
    assert deeper.error_bar["started_from_cells"] == {"/8": 16}
    for key, value in plain.qoi.items():
        assert deeper.qoi[key] == pytest.approx(value, rel=1e-7), key
        assert deeper.qoi_error[key] == pytest.approx(plain.qoi_error[key], rel=1e-5), key
        assert deeper.error_bar["quarter_qoi"][key] == pytest.approx(
            plain.error_bar["quarter_qoi"][key], rel=1e-7
        ), key
