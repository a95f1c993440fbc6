"""[walls] item 3: the Coulomb wall (``--wall-friction coulomb``, Nitsche) against closed forms.

- A Newtonian column sliding down a vertical plane channel under a uniform pressure p0: u_y =
  -U - rho g (b^2 - x^2) / (2 mu), p = p0. The wall (x = b) carries the weight rho g b of the
  half-width b: mu_w p0 U / sqrt(U^2 + slip^2) = rho g b, so it slides at U = slip r /
  sqrt(1 - r^2), r = rho g b / (mu_w p0). The outlet holds the exact velocity, the top the
  exact traction (shear rho g x, normal -p0) as a load, through the solver's own forms.
  Q2 x DQ1 holds this solution exactly: the solve must give it to the solver's tolerance.
  Catches a wrong sign or size of the friction (the sign checked by mutation), the slip
  regularisation changed, the wall left no-slip, and a leaking wall (u . n != 0).
- The default silo with a smooth wall (phi_w = 20 deg) mobilises tan(phi_w) within 5 % wherever
  the wall slides faster than 10 slip speeds (all but the facets at its corners), and converges.
"""

import math

from mpi4py import MPI

import numpy as np
import pytest
import ufl
from dolfinx import fem

from silo_dolfinx import io, quantities, wall_peak
from silo_dolfinx.cases import case_scene
from silo_dolfinx.forms import terms
from silo_dolfinx.forms.kinematics import Kinematics
from silo_dolfinx.materials import Newtonian
from silo_dolfinx.meshes import ChannelGeometry
from silo_dolfinx.mixed_problem import MixedProblem
from silo_dolfinx.newton import solve_newton
from silo_dolfinx.quantities import WALL
from silo_dolfinx.scene import Scene
from silo_dolfinx.simulation import build_mesh, run

B, RHO, MU, PHI_W, P0, SLIP = 0.5, 1000.0, 1.0, 20.0, 14.0, 0.01
RHO_G = RHO * 9.81e-3  # kPa/m
RATIO = RHO_G * B / (math.tan(math.radians(PHI_W)) * P0)
U = SLIP * RATIO / math.sqrt(1 - RATIO**2)  # 0.0355 m/s under a 1.23 m/s Poiseuille profile


def exact(x):
    """The sliding Poiseuille column, m/s."""
    return np.vstack([0 * x[0], -U - RHO_G / (2 * MU) * (B**2 - x[0] ** 2)])


def test_a_column_sliding_down_a_coulomb_wall_is_exact():
    scene = Scene(
        "coulomb column",
        "plane",
        ChannelGeometry(width=B, height=1.0, nx=3, ny=4),
        Newtonian(MU),
        density=RHO,
        prescribed={"outlet": exact},
        wall_friction="coulomb",
        slip_velocity=SLIP,
        wall_friction_angle=PHI_W,
    )
    tagged = build_mesh(scene, MPI.COMM_WORLD)
    mesh = tagged.mesh
    x = ufl.SpatialCoordinate(mesh)
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=tagged.facet_tags)
    top = ds(tagged.groups["top"][1])
    gravity = fem.Constant(mesh, scene.body_force(2))
    kin = Kinematics("plane")

    def load(v):  # the body force and the exact traction (rho g x, -p0) on the top
        return terms.body_force(kin, v, gravity) + (RHO_G * x[0] * v[0] - P0 * v[1]) * top

    problem = MixedProblem(tagged, scene, load=load)
    assert solve_newton(problem, 1.0, rtol=1e-11).converged
    problem.finalise_fields()
    wall = quantities.wall_stress(problem)
    assert wall[:, WALL.slip] == pytest.approx(-U, rel=1e-4)  # 1/zeta: 2e-5
    assert wall[:, WALL.sigma_n] == pytest.approx(P0, rel=1e-6)
    assert wall[:, WALL.tau] / wall[:, WALL.sigma_n] == pytest.approx(RHO_G * B / P0, rel=1e-5)
    assert abs(quantities.boundary_flux(problem, "wall")) < 1e-9


def test_a_smooth_silo_wall_mobilises_tan_phi_w_where_it_slides():
    scene = case_scene("silo", refinement=2, phi_wall=20.0, wall_friction="coulomb")
    result = run(scene, MPI.COMM_WORLD)
    assert result.solve.converged
    assert io.summary(result)["wall_slip_velocity_m_s"] == result.problem.slip_constant.value
    wall = result.wall
    sliding = np.abs(wall[:, WALL.slip]) > 10 * result.problem.slip_constant.value
    sliding &= wall[:, WALL.sigma_n] >= 0.05 * wall[:, WALL.sigma_n].max()  # loaded
    # not the facets at the corners of the wall (the outlet, the junction, the free surface):
    # there sigma_n or the wall direction changes along the facet (facet means 1.11, 0.95 and
    # 0.91 at r = 2)
    sliding[wall_peak.corner_facets(wall)] = False
    assert np.count_nonzero(sliding) > 0.6 * wall.shape[0]
    mobilised = wall[sliding, WALL.friction] / math.tan(math.radians(20.0))
    assert mobilised == pytest.approx(1.0, abs=0.05)


def test_the_peak_of_a_coulomb_wall_leaves_out_its_corner_facets():
    # rows (height, x, sigma_n, p, tau, n_y, ...): an inclined hopper wall below a vertical bin
    # wall, spikes at the outlet facet and on both sides of the bend, the true peak between
    rows = np.zeros((10, WALL.K + 1))
    rows[:, 0] = np.arange(10.0)
    rows[:5, WALL.n_y] = -0.45
    rows[:, WALL.sigma_n] = [30, 10, 12, 14, 40, 35, 9, 8, 7, 1]
    axis = np.array([[0.0, -1.0]])
    assert wall_peak.corner_facets(rows).tolist() == [0, 4, 5, 9]
    with_corners = wall_peak.quantities_of_interest(rows, axis, 1.0, False)
    without = wall_peak.quantities_of_interest(rows, axis, 1.0, False, corners=False)
    assert with_corners["max_wall_stress_kPa"] == 40 and without["max_wall_stress_kPa"] == 14
    assert without["max_wall_stress_height_m"] == 3.0
