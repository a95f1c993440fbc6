"""The paper reproduction on tiny meshes over the MPI ranks: CSV rows, figures and report."""

import csv
import runpy
from pathlib import Path

from mpi4py import MPI

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "paper.py"


def test_mini_sweep(mpi_tmp_path):
    main = runpy.run_path(str(SCRIPT))["main"]
    out = mpi_tmp_path / "sweep"
    assert main(["--out", str(out), "--only", "fig21-22", "--small"]) == 0
    MPI.COMM_WORLD.Barrier()
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert [float(r["value"]) for r in rows] == [1e4, 1e7, 1e10]
    assert all(r["converged_converged"] == "True" for r in rows)
    # the runs were dealt over the ranks, one rank each
    assert {r["mpi_size"] for r in rows} == {"1"}
    for name in ("fig21.png", "fig22.png", "report.md"):
        assert (out / name).stat().st_size > 0, name
    report = (out / "report.md").read_text()
    assert "| silo | zeta | 1e+07 |" in report
    assert "solution plateau for zeta" in report
    # every run records its ill-posed share; the well-posed law leaves no cell ill-posed
    assert all(float(r["wellposed_ill_posed_bulk_percent"]) == 0.0 for r in rows)
    assert all(float(r["wellposed_ill_posed_wall_layer_percent"]) == 0.0 for r in rows)
    assert all(float(r["paper_ill_posed_bulk_percent"]) >= 0.0 for r in rows)
    assert "## Ellipticity and the well-posed law" in report


@pytest.mark.parametrize(
    ("case", "params"),
    [("silo", {}), ("hopper", {}), ("hopper", {"bin_height": 0.5, "refinement": 2})],
)
def test_cell_estimate_is_the_mesh(case, params):
    # The time-left weights and the memory check count cells before meshing; the count must be
    # the mesh's (a bin forgotten, or the refinement applied twice, would miss it).
    from silo_dolfinx.cases import case_scene
    from silo_dolfinx.simulation import build_mesh
    from silo_dolfinx.sweep import run_cost

    scene = case_scene(case, **params)
    tagged = build_mesh(scene, MPI.COMM_WORLD)
    assert scene.geometry.profile().num_cells == tagged.num_cells
    run = type("R", (), {"scene": scene})()
    assert run_cost(run) == pytest.approx(tagged.num_cells**1.2)
