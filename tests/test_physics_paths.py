"""[trust] item 4: the wall friction angle and the well-posedness margin reach the solve.

Each parameter that enters a form must have a solver test that fails when it is dropped. The
mutations these catch: the bulk phi used in the wall layer (in ``cases.py`` or in the wall law
of ``cell_law.py``): the runs with phi_w = 15 and 33 deg are then the same; a ``--margin`` that
never reaches the law: the runs with 0.1 and 0.3 are then the same.
"""

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.simulation import run


def _bin_wall(result):
    """Wall rows (height, x, sigma_n, p, tau) of the bin, 0.1 m above the junction."""
    wall = result.wall
    return wall[wall[:, 0] > result.scene.geometry.junction_height + 0.1]


def test_the_wall_friction_angle_sets_the_wall_shear():
    # silo, phi = 33: the wall layer with phi_w = 15 carries less shear on the bin wall than
    # with phi_w = phi (measured: mean |tau| 2.58 against 3.75 kPa) and lets the bulk flow
    # faster (discharge 0.114 against 0.054 m^2/s)
    rough = run(case_scene("silo", phi_wall=33.0), MPI.COMM_WORLD)
    smooth = run(case_scene("silo", phi_wall=15.0), MPI.COMM_WORLD)
    assert rough.scene.wall.phi == 33.0 and smooth.scene.wall.phi == 15.0
    tau_rough = np.abs(_bin_wall(rough)[:, 4]).mean()
    tau_smooth = np.abs(_bin_wall(smooth)[:, 4]).mean()
    assert tau_smooth < 0.8 * tau_rough
    assert smooth.qoi["discharge"] > 1.5 * rough.qoi["discharge"]


def test_the_margin_of_the_well_posed_law_changes_the_run():
    # delta 0.1 (default) against 0.3: the creep branch starts at another rate, and the peak
    # wall stress moves by 1 % (measured 24.05 against 23.82 kPa)
    base = run(case_scene("silo", margin=0.1), MPI.COMM_WORLD).qoi
    wider = run(case_scene("silo", margin=0.3), MPI.COMM_WORLD).qoi
    assert wider["max_wall_stress_kPa"] == pytest.approx(base["max_wall_stress_kPa"], rel=0.05)
    assert abs(wider["max_wall_stress_kPa"] / base["max_wall_stress_kPa"] - 1) > 2e-3
    assert abs(wider["discharge"] / base["discharge"] - 1) > 2e-3
