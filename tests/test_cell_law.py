"""The cell mean of the viscosity (eq. 52 or geometric) and the exact Jacobian that uses it."""

import math

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.cell_law import resolve_cell_mean
from silo_dolfinx.mixed_problem import MixedProblem
from silo_dolfinx.simulation import build_mesh

SMALL = dict(n_across=4, n_hopper=3, n_bin=3)


def _consistent_residual(pb: MixedProblem, x):
    """F(x; M(x)) as a new vector."""
    pb.set_state(x)
    pb.set_viscosity(pb.viscosity_means())
    out = pb.R.duplicate()
    pb.assemble_residual(x, out)
    return out


@pytest.mark.parametrize("mean", ["arithmetic", "geometric"])
def test_jacobian_matches_finite_differences(mean):
    # A wrong dM/dw for the chosen mean (e.g. the geometric mean's factor M left out of
    # H = M d(mean log mu)/dw) changes J v by the coupling term C H v, far above 1e-5.
    scene = case_scene("silo", cell_mean=mean, **SMALL)
    pb = MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene)
    assert pb.law.cell_mean == mean
    x = pb.w.x.petsc_vec.copy()
    pb.set_viscosity(150.0)
    for _ in range(3):  # a flowing, yielded state: three Picard steps from mu = 150 kPa s
        pb.solve_frozen(x)
        pb.set_viscosity(pb.viscosity_means())
    rng = np.random.default_rng(1 + MPI.COMM_WORLD.rank)
    v = x.duplicate()
    scale = np.abs(x.array) + 1e-3 * np.abs(x.array).max()
    v.array[:] = rng.standard_normal(v.array.size) * scale
    for bc in pb.bcs:  # a direction that keeps the boundary data (Dirichlet columns are zero)
        dofs, owned = bc.dof_indices()
        v.array[dofs[:owned]] = 0.0
    v.ghostUpdate()
    jv = x.duplicate()
    pb.assemble_jacobian(x).mult(v, jv)
    eps = 1e-6
    xp, xm = x.copy(), x.copy()
    xp.axpy(eps, v)
    xm.axpy(-eps, v)
    fd = _consistent_residual(pb, xp)
    fd.axpy(-1.0, _consistent_residual(pb, xm))
    fd.scale(1.0 / (2 * eps))
    coupling = fd.copy()  # what the viscosity's dependence contributes
    pb.set_state(x)
    pb.set_viscosity(pb.viscosity_means())
    pb.assemble_operators()
    frozen = x.duplicate()
    pb.A.mult(v, frozen)
    coupling.axpy(-1.0, frozen)
    jv.axpy(-1.0, fd)
    assert coupling.norm() > 1e-2 * fd.norm()  # the coupling matters at this state
    assert jv.norm() <= 1e-5 * fd.norm(), (jv.norm(), fd.norm())


def test_geometric_mean_is_below_the_arithmetic_one():
    # AM-GM per cell, equal only where the 4 points agree; the silo has both kinds of cells.
    means = {}
    for mean in ("arithmetic", "geometric"):
        scene = case_scene("silo", cell_mean=mean, **SMALL)
        pb = MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene)
        x = pb.w.x.petsc_vec.copy()
        pb.set_viscosity(150.0)
        pb.solve_frozen(x)
        means[mean] = pb.viscosity_means()
    a, g = means["arithmetic"], means["geometric"]
    assert np.all(g <= a * (1 + 1e-12))
    spread = MPI.COMM_WORLD.allreduce(float(np.max(a / g)), op=MPI.MAX)
    assert spread > 1.2  # some cell's points differ a lot: the two means are not the same
    assert math.isfinite(spread)


def test_auto_mean_follows_the_law():
    assert resolve_cell_mean(case_scene("silo", law="paper")) == "arithmetic"
    assert resolve_cell_mean(case_scene("silo")) == "geometric"
    assert resolve_cell_mean(case_scene("silo", law="paper", cell_mean="geometric")) == (
        "geometric"
    )
    with pytest.raises(ValueError, match="cell_mean"):
        case_scene("silo", cell_mean="harmonic")


@pytest.mark.parametrize("mean", ["arithmetic", "geometric"])
def test_cell_viscosity_is_the_mean_over_the_reduced_points(mean):
    # Eq. 52 recomputed from outside the cell law: D_II and p at the 4 reduced Gauss points
    # (basix's 2x2 rule) from the solved state, the law in numpy, then the mean per cell.
    # A point value (one Gauss point, or the cell centre) instead of the mean fails this.
    import basix
    import ufl
    from dolfinx import fem

    scene = case_scene("silo", cell_mean=mean, **SMALL)
    pb = MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene)
    x = pb.w.x.petsc_vec.copy()
    pb.set_viscosity(150.0)
    pb.solve_frozen(x)
    means = pb.viscosity_means()
    points, _ = basix.make_quadrature(basix.CellType.quadrilateral, 3)  # the 2x2 Gauss rule
    assert points.shape == (4, 2)
    u, p = ufl.split(pb.w)
    grad = ufl.grad(u)
    d = ufl.sym(grad)
    dii = 0.5 * ufl.inner(d, d)  # plane: the in-plane strain rate is all of D
    mesh = pb.tagged.mesh
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    values = fem.Expression(ufl.as_vector([dii, p]), points).eval(mesh, cells).reshape(-1, 4, 2)
    expected = np.empty(cells.size)
    for name, material in (("bulk", scene.bulk), ("wall_layer", scene.wall)):
        mine = pb.tagged.cells(name)
        mine = mine[mine < cells.size]
        mu = material.viscosity_numpy(values[mine, :, 0], values[mine, :, 1])
        expected[mine] = mu.mean(axis=1) if mean == "arithmetic" else np.exp(np.log(mu).mean(1))
    np.testing.assert_allclose(means, expected, rtol=1e-10)
    spread = MPI.COMM_WORLD.allreduce(float(np.max(np.abs(np.log(mu[:, 0] / mu[:, 3])))), MPI.MAX)
    assert spread > 0.1  # the 4 points differ: a single point value could not pass


def test_the_tangent_kernel_is_compiled_once_for_every_parameter_value():
    # The ellipticity kernel of a law is the same code whatever its parameters and mesh (they
    # are Constants and data): without stripping UFL's variable labels, which carry a global
    # counter, every run compiled its two kernels anew (0.2 s each, 569 compiles in a cold test
    # suite).
    def kernels(**kw):
        scene = case_scene("silo", **kw)
        law = MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene).law
        return [g.tangent_kernel.code for g in law.groups]

    first = kernels()
    assert len(first) == 2 and kernels(gamma=2.0, phi=30.0, refinement=2) == first
