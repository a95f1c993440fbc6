"""Flow pattern: the classification of a run and the conical mass-flow limit."""

import json
import math

from mpi4py import MPI

import pytest

from silo_dolfinx.assessment import flow_verdict
from silo_dolfinx.cases import case_scene
from silo_dolfinx.cli import main as cli_main
from silo_dolfinx.reports.flow_pattern import arnold_mclean, boundaries
from silo_dolfinx.simulation import run


def test_arnold_mclean_by_hand():
    # delta = 40: (1 - sin 40) / (2 sin 40) = 0.2779, arccos = 73.86 deg; phi_w = 15:
    # sin 15 / sin 40 = 0.40265, arcsin = 23.744 deg, eps / 2 = 19.372 -> 33.694
    assert float(arnold_mclean(40.0, 15.0)) == pytest.approx(90 - 0.5 * 73.863 - 19.372, abs=0.01)
    assert float(arnold_mclean(30.0, 0.0)) == pytest.approx(
        90 - 0.5 * math.degrees(math.acos(0.5)), abs=1e-9
    )


@pytest.mark.parametrize("kinematics", ["axisymmetric", "plane"])
def test_steep_smooth_hopper_is_mass_flow_shallow_rough_is_funnel(kinematics):
    def pattern(angle, phi_wall):
        scene = case_scene(
            "hopper", kinematics=kinematics, phi=40.0, phi_wall=phi_wall, half_angle_deg=angle
        )
        return run(scene, MPI.COMM_WORLD).flow_pattern

    steep, shallow = pattern(10.0, 15.0), pattern(40.0, 35.0)
    assert steep["pattern"] == "mass flow" and steep["min_ratio"] > 0.15
    assert shallow["pattern"] == "funnel flow" and shallow["min_ratio"] < 0.05


def test_boundary_between_last_mass_and_first_funnel():
    rows = [
        dict(
            kinematics="plane",
            phi_wall=20.0,
            half_angle_deg=a,
            converged=True,
            flow_pattern="mass flow" if a < 25 else "funnel flow",
        )
        for a in (5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
    ]
    (b,) = boundaries(rows)
    assert (b["last_mass"], b["first_funnel"], b["boundary"]) == (20.0, 25.0, 22.5)
    assert b["consistent"]


def _flow(ratio, rigid=0):
    return {"min_ratio": ratio, "rigid_cells": rigid, "stagnant_fraction": 0.1, "pattern": "x"}


@pytest.mark.parametrize(
    "run_ratio, companion_ratio, rigid, verdict",
    [
        (0.368, 0.295, (0, 0), "mass flow"),  # 0.368 - 3 x 0.073 = 0.149 >= 0.1
        (0.0618, 0.139, (0, 0), "undecided"),  # the bar 0.23 straddles 0.1
        (0.0406, 0.0536, (0, 0), "funnel flow"),  # 0.0406 + 0.039 < 0.1
        (0.5, 0.5, (3, 0), "undecided"),  # only one mesh has rigid wall-layer cells
        (0.5, 0.5, (3, 2), "funnel flow"),  # both do: a stagnant zone at the wall
    ],
)
def test_the_verdict_carries_the_ratios_error_bar(run_ratio, companion_ratio, rigid, verdict):
    # [trust] item 2: the ratio's bar is the two-grid estimate of its own qoi (safety 3,
    # order 1, size ratio 2: 3 |r - r_half|), and the verdict is undecided where it straddles
    out = flow_verdict(_flow(run_ratio, rigid[0]), _flow(companion_ratio, rigid[1]), 2.0)
    assert out["min_ratio_error"] == pytest.approx(3 * abs(run_ratio - companion_ratio))
    assert out["verdict"] == verdict
    alone = flow_verdict(_flow(run_ratio), None, 1.0)
    assert alone["verdict"] == "x" and alone["min_ratio_error"] is None


def test_a_run_with_its_error_bar_prints_its_verdict(mpi_tmp_path, capsys):
    out = mpi_tmp_path / "fp"
    assert cli_main(["run", "silo", "--out", str(out), "--error-bar", "on"]) == 0
    if MPI.COMM_WORLD.rank == 0:
        line = next(x for x in capsys.readouterr().out.splitlines() if "flow_pattern" in x)
        assert "mass flow" in line and "+-" in line  # measured: 0.368 +- 0.22 against 0.1
        summary = json.loads((out / "summary.json").read_text())
        flow = summary["flow_pattern"]
        assert flow["verdict"] == "mass flow" and flow["min_ratio"] - flow["min_ratio_error"] > 0.1
