"""Constant-viscosity limits with exact solutions: plane Poiseuille, Hagen-Poiseuille, hydrostatics.

Q2 velocities hold these solutions exactly, so what remains is the penalty's O(1/zeta) and
round-off.
"""

from mpi4py import MPI

import basix
import numpy as np
import pytest
import ufl
from dolfinx import fem

from silo_dolfinx.forms import penalty, terms
from silo_dolfinx.materials import Newtonian
from silo_dolfinx.meshes import ChannelGeometry
from silo_dolfinx.penalty_problem import PenaltyProblem
from silo_dolfinx.picard import solve_picard
from silo_dolfinx.scene import Numerics, Scene
from silo_dolfinx.simulation import build_mesh

MU, RHO, G = 10.0, 1000.0, 9.81
RHO_G = RHO * G / 1000.0
W, H = 0.5, 1.2


def solve(kinematics, prescribed, nx=3, ny=4, zeta=1e7):
    scene = Scene(
        "exact",
        kinematics,
        ChannelGeometry(W, H, nx, ny),
        Newtonian(MU),
        None,
        RHO,
        G,
        # the second solve repeats the first up to the round-off the penalty amplifies
        # (test_channel_is_exact_up_to_round_off: <= 1e-14 zeta)
        Numerics(zeta=zeta, epsilon=1e-14 * zeta, max_iterations=3),
        prescribed,
    )
    problem = PenaltyProblem(build_mesh(scene, MPI.COMM_WORLD), scene)
    result = solve_picard(problem, scene.numerics.epsilon, 3, MU)
    return problem, result


def max_rel_error(problem, exact):
    u_exact = fem.Function(problem.V)
    u_exact.interpolate(exact)
    n = problem.V.dofmap.index_map.size_local * problem.V.dofmap.index_map_bs
    err = np.max(np.abs(problem.u.x.array[:n] - u_exact.x.array[:n]), initial=0.0)
    scale = np.max(np.abs(u_exact.x.array[:n]), initial=0.0)
    comm = problem.comm
    return comm.allreduce(err, op=MPI.MAX) / comm.allreduce(scale, op=MPI.MAX)


def plane_poiseuille(x):
    # mu u'' = rho g with u(W) = 0, u'(0) = 0: downward parabola
    return np.vstack([np.zeros(x.shape[1]), RHO_G / (2 * MU) * (x[0] ** 2 - W**2)])


def hagen_poiseuille(x):
    # (1/r)(r mu u')' = rho g with u(R) = 0
    return np.vstack([np.zeros(x.shape[1]), RHO_G / (4 * MU) * (x[0] ** 2 - W**2)])


@pytest.mark.parametrize(
    "kinematics, exact", [("plane", plane_poiseuille), ("axisymmetric", hagen_poiseuille)]
)
def test_gravity_driven_channel_is_exact(kinematics, exact):
    problem, result = solve(kinematics, {"top": exact, "outlet": exact})
    assert result.converged and result.iterations == 2  # constant mu: second solve repeats
    assert max_rel_error(problem, exact) <= 1e-6
    # the volume integral of the interior field (not the prescribed outlet data): every cross
    # section carries the exact flux, plane int_0^W u dx = -rho g W^3 / (3 mu), pipe
    # int_0^W u r dr = -rho g W^4 / (16 mu); over the height H
    x = ufl.SpatialCoordinate(problem.tagged.mesh)
    weight = 1 if kinematics == "plane" else x[0]
    local = fem.assemble_scalar(fem.form(problem.u[1] * weight * ufl.dx))
    volume = problem.comm.allreduce(local, op=MPI.SUM)
    per_section = RHO_G * W**3 / (3 * MU) if kinematics == "plane" else RHO_G * W**4 / (16 * MU)
    assert volume == pytest.approx(-H * per_section, rel=1e-6)


def test_channel_is_exact_up_to_round_off():
    # Poiseuille flow is divergence-free, so the penalty adds no consistency error: what is
    # left is round-off, which the penalty's conditioning (alpha_e / mu = zeta) amplifies. A
    # wrong load, viscosity or penalty scaling shows as an error far above these bounds.
    errors = {
        z: max_rel_error(
            *solve("plane", {"top": plane_poiseuille, "outlet": plane_poiseuille}, zeta=z)[:1],
            plane_poiseuille,
        )
        for z in (1e3, 1e5, 1e7)
    }
    for z, err in errors.items():
        assert err <= 1e-14 * z, (z, err)


def zero(x):
    return np.zeros((2, x.shape[1]))


def hydrostatic_errors(kinematics, zeta):
    # open container: no slip on wall and bottom, free top: u = 0, p = rho g (H - y)
    problem, result = solve(kinematics, {"outlet": zero}, nx=3, ny=5, zeta=zeta)
    n = problem.V.dofmap.index_map.size_local * problem.V.dofmap.index_map_bs
    umax = problem.comm.allreduce(np.max(np.abs(problem.u.x.array[:n])), op=MPI.MAX)
    # pressure (eq. 46) at the reduced Gauss points against the hydrostatic pressure
    mesh = problem.tagged.mesh
    X = terms.reduced_points(basix.CellType.quadrilateral)
    x = ufl.SpatialCoordinate(mesh)
    p_expr = penalty.penalty_pressure(problem.kin, problem.u, problem.alpha)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    values = fem.Expression(ufl.as_vector([p_expr, RHO_G * (H - x[1])]), X).eval(mesh, cells)
    err = np.max(np.abs(values[..., 0] - values[..., 1]) / values[..., 1], initial=0.0)
    return umax / (RHO_G * H**2 / MU), problem.comm.allreduce(err, op=MPI.MAX)


@pytest.mark.parametrize("kinematics", ["plane", "axisymmetric"])
def test_hydrostatics(kinematics):
    u7, p7 = hydrostatic_errors(kinematics, 1e7)
    u9, p9 = hydrostatic_errors(kinematics, 1e9)
    assert u7 <= 1e-6
    assert p9 <= 1e-6  # relative, at every reduced point (p > 0 there)
    assert p7 / p9 == pytest.approx(100.0, rel=0.01)  # the error is the penalty's O(1/zeta)
