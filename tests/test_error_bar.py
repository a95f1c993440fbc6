"""Error bars: the companion mesh, the grid convergence index, and what a run reports."""

import json
import math

from mpi4py import MPI

import pytest

from silo_dolfinx import error_bar
from silo_dolfinx.cases import case_scene
from silo_dolfinx.cli import main as cli_main
from silo_dolfinx.companions import run_with_error_bar
from silo_dolfinx.meshes import HopperGeometry, SiloGeometry
from silo_dolfinx.reports.error_bars import record
from silo_dolfinx.tables import read_rows

#: The checks of the committed error-bar study (scripts/error_bars.py).
CHECKS = error_bar.__file__.rsplit("/src/", 1)[0] + "/docs/accuracy/error_bar_checks.csv"


def test_companion_halves_every_count():
    fine = SiloGeometry(refinement=4)
    coarse = error_bar.companion_geometry(fine)
    assert coarse.refinement == 1
    assert (coarse.n_across, coarse.n_hopper, coarse.n_bin, coarse.layer_rows) == (18, 10, 16, 2)
    # refinement 1 rounds up and keeps the wall layer
    one = error_bar.companion_geometry(HopperGeometry())
    assert (one.n_across, one.n_hopper, one.layer_rows) == (5, 7, 1)
    assert error_bar.companion_geometry("my.msh") is None


def test_grid_convergence_index_by_hand():
    # Roache's two-grid GCI: 3 |f - c| / (rho - 1) with p = 1
    assert error_bar.grid_convergence_index(10.0, 9.0, 2.0) == pytest.approx(3.0)
    assert error_bar.grid_convergence_index(1.0, 1.2, 1.5) == pytest.approx(3 * 0.2 / 0.5)
    assert error_bar.size_ratio(4 * 130, 130) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="ratio"):
        error_bar.grid_convergence_index(1.0, 2.0, 1.0)


@pytest.mark.parametrize(("r21", "r32"), [(2.0, 2.0), (2.0, 1.5), (1.3, 2.4)])
def test_three_grid_extrapolation_recovers_a_power_law(r21, r32):
    # f(h) = f* + C h^p on three meshes: Celik's order (with its correction for unequal
    # ratios) and the extrapolated value are exact; dropping the correction fails the unequal
    # cases.
    exact, c, p = 0.1, -0.03, 1.3
    h = [0.1, 0.1 * r21, 0.1 * r21 * r32]
    fine, mid, coarse = (exact + c * x**p for x in h)
    value, order = error_bar.extrapolate(fine, mid, coarse, r21, r32)
    assert order == pytest.approx(p, rel=1e-9)
    assert value == pytest.approx(exact, rel=1e-9)


def test_three_grid_refuses_what_does_not_converge_monotonically():
    with pytest.raises(ValueError, match="monotone"):
        error_bar.extrapolate(1.0, 1.1, 0.9, 2.0, 2.0)  # oscillates
    with pytest.raises(ValueError, match="monotone"):
        error_bar.extrapolate(1.0, 1.2, 1.3, 2.0, 2.0)  # differences grow
    fine = {"discharge": 1.0, "axis_velocity_outlet_m_s": 0.5, "max_wall_stress_kPa": 10.0}
    mid = {"discharge": 0.99, "axis_velocity_outlet_m_s": 0.51, "max_wall_stress_kPa": 10.1}
    coarse = {"discharge": 0.97, "axis_velocity_outlet_m_s": 0.49, "max_wall_stress_kPa": 10.3}
    errors = {"discharge": 0.03, "axis_velocity_outlet_m_s": 0.03, "max_wall_stress_kPa": 0.3}
    out = error_bar.three_grid(fine, mid, coarse, 2.0, 2.0, errors)
    assert set(out) == {"discharge"}  # the velocity oscillates; the peak is never extrapolated
    assert out["discharge"]["order"] == pytest.approx(1.0)
    assert out["discharge"]["value"] == pytest.approx(1.01)
    assert out["discharge"]["error"] == 0.03  # the run's own error bar
    # an observed order outside 0.5-4 is not trusted
    one = {"discharge": 0.1}
    steep = error_bar.three_grid(
        {"discharge": 1.0}, {"discharge": 0.999}, {"discharge": 0.9}, 2.0, 2.0, one
    )
    assert steep == {}


def test_sharpened_bar_caps_the_order_and_falls_back_to_two_grids():
    # f(h) = f* + C h^p on meshes h, 2h, 4h: at p = 2 the flow rate's bar is Celik's
    # 1.25 |f1 - f2| at the order capped at 1 (at p = 2 it would be 3x narrower); at p = 0.7
    # the observed order is used; an oscillating triple, and the peak wall stress whatever its
    # convergence, get the two-grid 3 |f1 - f2| / (rho - 1).
    def triple(p, c=0.01):
        return [1.0 + c * h**p for h in (1.0, 2.0, 4.0)]

    steep, slow = triple(2.0), triple(0.7)
    q, v, peak = "discharge", "axis_velocity_outlet_m_s", "max_wall_stress_kPa"
    qoi = {q: steep[0], v: slow[0], peak: steep[0]}
    mid = {q: steep[1], v: slow[1], peak: steep[1]}
    coarse = {q: steep[2], v: slow[2], peak: steep[2]}
    errors, orders = error_bar.sharpened(qoi, mid, coarse, 2.0, 2.0)
    assert orders[q] == 1.0 and orders[v] == pytest.approx(0.7, rel=1e-9)
    assert orders[peak] is None
    assert errors[q] == pytest.approx(1.25 * abs(steep[0] - steep[1]) / (2.0 - 1.0))
    assert errors[v] == pytest.approx(1.25 * abs(slow[0] - slow[1]) / (2.0**0.7 - 1.0))
    assert errors[peak] == pytest.approx(3 * abs(steep[0] - steep[1]))
    # the capped bar is still above the true error of the steep triple (exact 1.0)
    assert errors[q] > abs(steep[0] - 1.0) and errors[v] > abs(slow[0] - 1.0)
    oscillating, _ = error_bar.sharpened({q: 1.0}, {q: 1.1}, {q: 0.9}, 2.0, 2.0)
    assert oscillating[q] == pytest.approx(3 * 0.1)


def test_measured_record_is_that_of_the_committed_study():
    # The figures a run prints (error_bar.MEASURED) are those of error_bar_checks.csv.
    checks = read_rows(CHECKS)
    for key, answer in (("three_grids", "run"), ("two_grids", "run, two-grid bar")):
        measured, got = error_bar.MEASURED[key], record(checks, answer)
        assert measured["checks"] == got["checks"] > 0
        assert measured["reliability"] == pytest.approx(got["reliability"], abs=0.005)
        assert measured["median_effectivity"] == pytest.approx(got["median_effectivity"], abs=0.05)


def test_auto_mode_from_refinement_4():
    assert not error_bar.wanted(SiloGeometry(refinement=3), "auto")
    assert error_bar.wanted(SiloGeometry(refinement=4), "auto")
    assert error_bar.wanted(SiloGeometry(), "on") and not error_bar.wanted(SiloGeometry(), "off")
    assert not error_bar.wanted("my.msh", "auto")


def test_run_reports_the_estimate_of_its_companions():
    # The estimate is the GCI of this run against the companions' own qoi (recorded): the
    # mesh with half the element counts (a quarter of the cells at r = 2) and the quartered
    # one, three grids for the flow rates where they converge monotonically.
    result = run_with_error_bar(case_scene("hopper", refinement=2), MPI.COMM_WORLD)
    bar = result.error_bar
    cells = result.problem.tagged.mesh.topology.index_map(2).size_global
    assert bar["companion_cells"] * 4 == cells and 3 * bar["quarter_cells"] < bar["companion_cells"]
    assert bar["size_ratio"] == pytest.approx(2.0)
    ratio_coarse = error_bar.size_ratio(bar["companion_cells"], bar["quarter_cells"])
    three = 0
    for key, value in result.qoi.items():
        mid, coarse = bar["companion_qoi"][key], bar["quarter_qoi"][key]
        try:
            order = min(error_bar.extrapolate(value, mid, coarse, 2.0, ratio_coarse)[1], 1.0)
        except ValueError:
            order = None
        if order is not None and order < 0.5 or key not in error_bar.EXTRAPOLATED:
            order = None
        assert bar["orders"][key] == pytest.approx(order)
        safety, p = (3.0, 1.0) if order is None else (1.25, order)
        expected = safety * abs(value - mid) / (2.0**p - 1.0)
        assert result.qoi_error[key] == pytest.approx(expected, rel=1e-12)
        three += order is not None
    assert three == 2  # the flow rates converge monotonically at r = 1/2, 1, 2 (measured)
    # the discharge 1.366e-4 m^3/s is 1.2e-5 below the reference 1.482e-4 (docs/accuracy):
    # its bar brackets that and is less than 3x wider
    assert 1.2e-5 < result.qoi_error["discharge"] < 3.6e-5
    # with the cell mean there is no extrapolation
    assert result.qoi_extrapolated is None and "pointwise" in bar["why_not_extrapolated"]


def test_pointwise_run_extrapolates_its_flow_rates_from_three_grids():
    # The quartered mesh (counts halved again, rounded up: 42 cells) is solved first and each
    # mesh starts from the one before; the extrapolated discharge and outlet velocity are those
    # of the three recorded qoi, with the run's error bar, and closer to the fine-mesh
    # references (0.0982 m^2/s, 0.594 m/s, docs/accuracy/grading.md) than the run's values.
    scene = case_scene("silo", refinement=2, viscosity="pointwise")
    result = run_with_error_bar(scene, MPI.COMM_WORLD)
    bar, ext = result.error_bar, result.qoi_extrapolated
    assert 3 * bar["quarter_cells"] < bar["companion_cells"]
    assert "coarser mesh (130 cells)" in result.solve.reason  # started from the companion
    assert set(ext) == {"discharge", "axis_velocity_outlet_m_s"}
    ratio_coarse = error_bar.size_ratio(bar["companion_cells"], bar["quarter_cells"])
    reference = {"discharge": 0.0982, "axis_velocity_outlet_m_s": 0.594}
    for key, e in ext.items():
        value, order = error_bar.extrapolate(
            result.qoi[key],
            bar["companion_qoi"][key],
            bar["quarter_qoi"][key],
            2.0,
            ratio_coarse,
        )
        assert (e["value"], e["order"]) == pytest.approx((value, order), rel=1e-12)
        assert e["error"] == result.qoi_error[key]
        assert abs(e["value"] - reference[key]) < 0.25 * abs(result.qoi[key] - reference[key])


def test_cli_prints_and_records_error_bars(mpi_tmp_path, capsys):
    out = mpi_tmp_path / "eb"
    assert cli_main(["run", "silo", "--out", str(out), "--error-bar", "on"]) == 0
    comm = MPI.COMM_WORLD
    if comm.rank == 0:
        summary = json.loads((out / "summary.json").read_text())
        assert set(summary["qoi_error"]) == set(summary["qoi"])
        assert all(math.isfinite(v) and v > 0 for v in summary["qoi_error"].values())
        printed = capsys.readouterr().out
        assert "discharge" in printed and "+-" in printed
    comm.Barrier()
    off = mpi_tmp_path / "off"
    assert cli_main(["run", "silo", "--out", str(off), "--outputs", "summary"]) == 0
    if comm.rank == 0:
        summary = json.loads((off / "summary.json").read_text())
        assert summary["qoi_error"] is None and "--error-bar on" in summary["error_bar"]["why"]
