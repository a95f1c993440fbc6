"""[walls] item 1-2: the mobilised wall friction and the lateral ratio K a run reports.

- The section mean of the vertical stress (``wall_ratios.mean_vertical_stress``) on a field
  whose mean is known: p = a + b x with no flow; the plane mean a + b R / 2, the axisymmetric
  (disc) mean a + 2 b R / 3. Catches a plane mean in an axisymmetric scene and a wrong reach.
- Janssen's slice balance with the run's own K(z) and tau/sigma_n(z) closes on its sigma_n
  (vertical equilibrium, inertia off): catches a wrong sign or scale of tau, K or sigma_v, and
  the wrong hydraulic radius (A/U: the half width, R/2 for a circle).
- The wall layer's tau/sigma_n is its law's simple-shear ratio at the wall cell's p and shear
  rate (``wall_ratios.simple_shear_friction``): catches tau or sigma_n taken from the wrong
  cell or component, and phi_w not reaching the wall layer.
"""

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx import quantities
from silo_dolfinx.cases import case_scene
from silo_dolfinx.mixed_problem import MixedProblem
from silo_dolfinx.quantities import WALL
from silo_dolfinx.reports.wall_friction import CASES, analyse
from silo_dolfinx.simulation import build_mesh, run
from silo_dolfinx.wall_ratios import mean_vertical_stress, wall_ratios


@pytest.mark.parametrize("case, factor", [("silo", 1 / 2), ("hopper", 2 / 3)])
def test_the_section_mean_of_a_linear_stress(case, factor):
    scene = case_scene(case, refinement=2)
    problem = MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene)
    problem.u.x.array[:] = 0.0  # S = 0: sigma_v = p
    problem.p.interpolate(lambda x: 1.0 + 10.0 * x[0])
    wall = quantities.wall_stress(problem)  # the heights and reaches a run samples at
    mean = mean_vertical_stress(problem, wall[:, 0], wall[:, 1])
    # DG0 p: within a cell's slope of the exact mean (measured 0.34 % and 0.14 %)
    assert mean == pytest.approx(1.0 + 10.0 * factor * wall[:, 1], rel=0.01)


@pytest.mark.parametrize("name", ["paper silo", "designer silo"])
def test_janssen_with_the_runs_own_ratios_closes_on_its_wall_pressure(name):
    case, params, _ = CASES[name]
    a = analyse(name, run(case_scene(case, refinement=1, **params), MPI.COMM_WORLD))
    b = a["rows"]
    deep = b[:, 2] > 0.3 * b[:, 2].max()  # away from the free surface, where sigma_n -> 0
    closure = a["closure"]["model K, model mu"][deep]
    assert closure == pytest.approx(b[deep, 2], rel=0.05)  # measured: 2.7 % and 3.5 %
    # the EN 1991-4 constants give another curve: the test is not blind to its coefficients
    assert not np.allclose(a["closure"]["EN K, EN mu"][deep], b[deep, 2], rtol=0.1)


def test_the_wall_layer_mobilises_its_simple_shear_ratio():
    case, params, _ = CASES["paper silo, phi_w = 20"]
    result = run(case_scene(case, refinement=1, **params), MPI.COMM_WORLD)
    a = analyse("phi_w = 20", result)
    b = a["rows"]
    upper = b[:, 0] > result.scene.geometry.junction_height + 0.4  # parallel shear
    assert b[upper, WALL.friction] == pytest.approx(a["shear"][upper], rel=0.02)
    assert np.all(
        b[upper, WALL.friction] > a["static"][upper]
    )  # the rate term adds to sin(phi_w) p^..
    assert np.allclose(
        wall_ratios(result.problem, result.wall[:, : WALL.friction]),
        result.wall[:, WALL.friction :],
        equal_nan=True,
    )
