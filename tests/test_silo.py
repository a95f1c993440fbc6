"""The paper's plane silo at defaults: convergence, peak location, conservation, ranks."""

import json
from pathlib import Path

from mpi4py import MPI

import pytest

from silo_dolfinx.cli import main as cli_main
from silo_dolfinx.materials import GrayStiles
from silo_dolfinx.meshes import SiloGeometry
from silo_dolfinx.scene import Numerics, Scene
from silo_dolfinx.simulation import run

GEOMETRY = SiloGeometry()


def silo_scene(zeta=1e7, max_iterations=200, geometry=GEOMETRY, solver="picard"):
    bulk = GrayStiles(phi=33.0, m=0.65, gamma=1.0)
    return Scene(
        "silo",
        "plane",
        geometry,
        bulk,
        bulk,
        1623.0,
        9.81,
        Numerics(zeta=zeta, max_iterations=max_iterations, solver=solver),
    )


@pytest.fixture(scope="module")
def default_run():
    return run(silo_scene(), MPI.COMM_WORLD)


def test_silo_converges_like_the_paper(default_run):
    s = default_run.solve
    assert s.converged
    assert 15 <= s.iterations <= 45  # the paper reports 27
    assert s.history[-1].change <= 0.01 < s.history[-2].change


def test_peak_wall_stress_at_junction(default_run):
    h_peak = default_run.qoi["max_wall_stress_height_m"]
    element = GEOMETRY.hopper_height / GEOMETRY.n_hopper
    assert abs(h_peak - GEOMETRY.junction_height) <= element
    assert default_run.qoi["max_wall_stress_kPa"] > 1.2 * default_run.wall[-1, 2]


def test_mass_conservation(default_run):
    # incompressible steady flow: what enters at the top leaves at the outlet
    q = default_run.qoi["discharge"]
    assert q > 0
    assert default_run.top_flux == pytest.approx(q, rel=1e-5)


def test_iteration_limit_is_reported():
    result = run(silo_scene(max_iterations=3), MPI.COMM_WORLD)
    assert not result.solve.converged
    assert result.solve.iterations == 3
    assert "iteration limit 3" in result.solve.reason


@pytest.mark.two_ranks
@pytest.mark.parametrize("zeta, rtol", [(1e4, 1e-8), (1e7, 1e-4)])
def test_one_rank_equals_all_ranks(zeta, rtol):
    # under mpiexec -n 2 this compares a serial solve with a distributed one
    serial = run(silo_scene(zeta), MPI.COMM_SELF)
    distributed = run(silo_scene(zeta), MPI.COMM_WORLD)
    assert serial.solve.iterations == distributed.solve.iterations
    for key, value in serial.qoi.items():
        assert distributed.qoi[key] == pytest.approx(value, rel=rtol), key


def test_second_order_geometry_gives_the_same_answer():
    # straight walls: a complete 9-node gmsh geometry maps exactly like the 4-node one
    first = run(silo_scene(1e4), MPI.COMM_WORLD)
    second = run(silo_scene(1e4, geometry=SiloGeometry(order=2)), MPI.COMM_WORLD)
    assert second.problem.tagged.mesh.geometry.cmaps[0].degree == 2
    assert first.solve.iterations == second.solve.iterations
    for key, value in first.qoi.items():
        assert second.qoi[key] == pytest.approx(value, rel=1e-8), key


def test_demo_outputs(mpi_tmp_path, capsys):
    out = mpi_tmp_path / "silo"
    assert cli_main(["run", "silo", "--out", str(out), "--solver", "picard"]) == 0
    if MPI.COMM_WORLD.rank == 0:  # the result on stdout, progress on stderr
        streams = capsys.readouterr()
        assert "silo: converged after" in streams.out and "max_wall_stress_kPa" in streams.out
        assert "max_wall_stress_kPa" not in streams.err
    for name in (
        "wall.csv",
        "axis.csv",
        "history.csv",
        "summary.json",
        "wall.png",
        "axis.png",
        "u.bp",
        "cells.bp",
    ):
        assert (out / name).exists(), name
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "scene",
        "parameters",
        "versions",
        "mpi_size",
        "ndofs",
        "iterations",
        "converged",
        "reason",
        "residual",
        "wall_time_s",
        "qoi",
        "command",
        "timestamp",
    ):
        assert key in summary, key
    assert "git_commit" in summary["versions"]
    assert summary["mpi_size"] == MPI.COMM_WORLD.size
    well = summary["wellposedness"]
    assert (well["law"], well["margin"], well["cell_mean"]) == ("wellposed", 0.1, "geometric")
    assert set(well["ill_posed_share"]) == {"bulk", "wall_layer"}
    assert summary["rigidity"]["mostly_rigid"] is False
    assert 0 < summary["rigidity"]["cells_at_cap_share"] < 0.2  # the silo's plug (3 %)
    assert summary["ndofs"] == 2 * (2 * 10 + 1) * (2 * 13 + 1)  # Q2 on 10 x 13 quads
    assert set(summary["qoi"]) == {
        "max_wall_stress_kPa",
        "max_wall_stress_height_m",
        "discharge",
        "axis_velocity_outlet_m_s",
    }
    assert summary["discharge_unit"] == "m^2/s"
    wall = (out / "wall.csv").read_text().strip().splitlines()
    assert wall[0] == "height_m,x_m,sigma_n_kPa,p_kPa,tau_kPa,slip_m_s,tau_over_sigma_n,K"
    assert set(summary["wall_ratios"]) == {"bin", "hopper"}
    for part in summary["wall_ratios"].values():  # resultant ratios of a rough wall
        assert 0.1 < part["wall_friction"] < 1 and 0.3 < part["K"] < 3
    tau = [float(line.split(",")[4]) for line in wall[1:]]
    assert sorted(tau)[len(tau) // 2] > 0  # the wall holds the downward flow back
    history = (out / "history.csv").read_text().strip().splitlines()
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    row = next(line for line in readme.splitlines() if line.startswith("| `history.csv`"))
    for column in history[0].split(","):  # the README names every column of the file
        assert f"`{column}`" in row, column
    assert len(history) == summary["iterations"] + 1


def test_figures_say_whether_the_run_converged():
    from silo_dolfinx.io import run_label

    stopped = run(silo_scene(solver="newton", max_iterations=2), MPI.COMM_WORLD)
    assert not stopped.solve.converged
    assert "NOT converged" in run_label(stopped) and "130 cells" in run_label(stopped)
