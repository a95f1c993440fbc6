"""The guards of the laws (--mu-max, --mu-min, --dii-floor) have measured ranges ([robust-2]).

Outside its range a guard, not the law, sets the answer (docs/guards.md): each range is checked
before any mesh is built, names the flag, and scales with the fluidity for eq. 19. The defaults
follow the fluidity so that a gamma sweep stays inside the ranges and eq. 19's exact scaling
u(gamma) = gamma u(1) holds with them (a fixed cap of 1e4 kPa s put the hopper's discharge at
gamma = 0.1 23 % off that line).
"""

from mpi4py import MPI

import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.cli import main as cli_main
from silo_dolfinx.errors import RangeError
from silo_dolfinx.simulation import quiet_progress, run


@pytest.mark.parametrize(
    ("case", "given", "flag"),
    [
        ("silo", ["--mu-max", "9999"], "--mu-max"),  # gamma mu_max >= 1e4
        ("silo", ["--gamma", "0.1", "--mu-max", "9e4"], "--mu-max"),  # scales with 1/gamma
        ("silo", ["--mu-max", "2e12"], "--mu-max"),
        ("silo", ["--mu-min", "0.11"], "--mu-min"),  # gamma mu_min <= 0.1
        ("silo", ["--gamma", "10", "--mu-min", "0.011"], "--mu-min"),
        ("silo", ["--dii-floor", "2e-9"], "--dii-floor"),  # dii_floor <= 1e-9 gamma^2
        ("flat", ["--mu-min", "2e-4"], "--mu-min"),  # mu(I): the inertial flat silo's ranges
        ("flat", ["--mu-max", "99"], "--mu-max"),
        ("flat", ["--dii-floor", "0.02"], "--dii-floor"),
    ],
)
def test_a_guard_out_of_its_range_is_refused_before_the_mesh(
    mpi_tmp_path, capsys, case, given, flag
):
    out = mpi_tmp_path / "guard"
    assert cli_main(["run", case, "--out", str(out), *given]) == 2
    assert not out.exists()
    if MPI.COMM_WORLD.rank == 0:
        err = capsys.readouterr().err
        assert f"{flag} = " in err and "is out of range" in err and "docs/guards.md" in err


def test_the_ranges_admit_their_ends_and_follow_the_fluidity():
    # eq. 19 without inertia: the ends of the ranges in units of 1/gamma
    for gamma in (0.1, 1.0, 10.0):
        scene = case_scene(
            "silo", gamma=gamma, mu_max=1e4 / gamma, mu_min=0.1 / gamma, dii_floor=1e-9 * gamma**2
        )
        assert scene.bulk.reg.mu_max == pytest.approx(1e4 / gamma)
    # the defaults move inside the ranges: the cap 1e4 / gamma below gamma = 1, the floor
    # 0.1 / gamma above gamma = 10
    assert case_scene("hopper", gamma=0.1).bulk.reg.mu_max == pytest.approx(1e5)
    assert case_scene("hopper", gamma=10.0).bulk.reg.mu_max == 1e4
    assert case_scene("silo", gamma=100.0).bulk.reg.mu_min == pytest.approx(1e-3)
    # with inertia the looser of the viscous range and the inertial flat silo's (at gamma = 1e4
    # there gamma mu_min = 1 changed nothing, docs/guards.md)
    fast = dict(law="wellposed", gamma=1e5, mu_min=1e-5, continuation="floor")
    assert case_scene("flat", **fast).bulk.reg.mu_min == 1e-5
    with pytest.raises(RangeError, match="mu_min"):
        case_scene("flat", **{**fast, "inertia": False})
    # mu(I): the ends of its measured ranges
    case_scene("flat", mu_max=1e2, mu_min=1e-4, dii_floor=1e-2)
    # the wall layer's copy of the guards is checked too (the same law)
    assert case_scene("silo", mu_max=2e4).wall.reg.mu_max == 2e4


def test_the_default_guards_keep_the_fluidity_scaling_exact():
    # eq. 19: u(gamma) = gamma u(1) when the guards scale with it. With the defaults (cap
    # 1e4 / gamma below gamma = 1) the hopper at gamma = 0.1 is the gamma = 1 hopper with every
    # velocity divided by 10 and the same wall stress; with the former fixed cap 1e4 kPa s its
    # peak wall stress was 32 % above (2.563 against 1.942 kPa at refinement 2).
    comm = MPI.COMM_WORLD
    with quiet_progress():
        one = run(case_scene("hopper", gamma=1.0), comm)
        slow = run(case_scene("hopper", gamma=0.1), comm)
    assert one.solve.converged and slow.solve.converged
    q1, q01 = one.qoi, slow.qoi
    assert q01["discharge"] == pytest.approx(0.1 * q1["discharge"], rel=1e-5)
    assert q01["axis_velocity_outlet_m_s"] == pytest.approx(
        0.1 * q1["axis_velocity_outlet_m_s"], rel=1e-5
    )
    assert q01["max_wall_stress_kPa"] == pytest.approx(q1["max_wall_stress_kPa"], rel=1e-5)
