"""--cap-check: the error the viscosity cap puts into the qoi, which no error bar shows.

Measured (docs/guards.md): the default hopper's peak wall stress falls by 6.6 % and its
discharge by 1.7 % when mu_max goes from 1e4 to 1e5 kPa s. The mutation this catches: a check
that re-solves without the larger cap (a change of 0), or applies it to one law only.
"""

from mpi4py import MPI

import pytest

from silo_dolfinx.cap_check import FACTOR, capped_scene, check_cap
from silo_dolfinx.cases import case_scene
from silo_dolfinx.io import cap_line
from silo_dolfinx.materials import Newtonian
from silo_dolfinx.meshes import ChannelGeometry
from silo_dolfinx.scene import Scene
from silo_dolfinx.simulation import run


def test_the_capped_scene_raises_every_laws_cap_and_nothing_else():
    scene = case_scene("hopper")
    bigger = capped_scene(scene)
    for old, new in ((scene.bulk, bigger.bulk), (scene.wall, bigger.wall)):
        assert new.guards.mu_max == FACTOR * old.guards.mu_max
        assert new.with_guards(mu_max=old.guards.mu_max) == old  # nothing else changed
    assert capped_scene(Scene("x", "plane", ChannelGeometry(), Newtonian(1.0))) is None


def test_the_hopper_s_wall_stress_depends_on_the_cap():
    result = run(case_scene("hopper"), MPI.COMM_WORLD)
    record = check_cap(result, MPI.COMM_WORLD)
    assert record["converged"] and result.cap_check is record
    change = record["change"]
    for key, value in result.qoi.items():
        assert change[key] == pytest.approx(abs(record["qoi"][key] - value), rel=1e-12)
    assert change["max_wall_stress_kPa"] > 0.03 * result.qoi["max_wall_stress_kPa"]
    assert record["qoi"]["max_wall_stress_kPa"] < result.qoi["max_wall_stress_kPa"]
    assert "max_wall_stress_kPa" in cap_line(record, result.qoi)


def test_a_cap_at_the_top_of_its_range_is_not_checked_and_says_why():
    # mu_max x 10 beyond the range of --mu-max (1e12 kPa s): no re-solve, the reason recorded
    result = run(case_scene("hopper", mu_max=5e11), MPI.COMM_WORLD)
    record = check_cap(result, MPI.COMM_WORLD)
    assert record["change"] is None and record["converged"] is None
    assert "out of range" in record["why"] and "mu_max" in record["why"]
    assert "no change measured" in cap_line(record, result.qoi)
