"""The per-cell fields are readable without ADIOS2 (cells.vtu) and render to PNG."""

import json

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx.cli import main as cli_main

COMM = MPI.COMM_WORLD


def test_cells_vtu_holds_the_mesh_and_renders(mpi_tmp_path, capfd):
    pv = pytest.importorskip("pyvista")
    out = mpi_tmp_path / "r"
    args = ["run", "silo", "--out", str(out), "--outputs", "fields,summary"]
    assert cli_main(args) == 0
    if COMM.rank == 0:
        grid = pv.read(str(out / "cells.vtu"))
        summary = json.loads((out / "summary.json").read_text())
        assert grid.n_cells == summary["ncells"]
        # the cells tile the half silo: bin 0.5 x 1.75 m over a hopper 0.5 -> 0.1 m, 0.8 m high
        area = grid.compute_cell_sizes(length=False, volume=False).cell_data["Area"].sum()
        assert area == pytest.approx(0.5 * 1.75 + 0.5 * (0.5 + 0.1) * 0.8, rel=1e-12)
        assert np.all(grid.cell_data["mu"] > 0) and grid.cell_data["speed"].max() > 0.1
    COMM.Barrier()
    capfd.readouterr()
    assert cli_main(["show", str(out)]) == 0
    err = capfd.readouterr().err  # VTK logs on the C-level stderr: capfd, not capsys
    assert "WARN|" not in err and "ERR|" not in err, err  # [robust-2]: the X-server warning
    if COMM.rank == 0:
        for name in ("speed", "p", "log10_mu", "ellipticity"):
            assert (out / f"show_{name}.png").stat().st_size > 10_000, name
    assert cli_main(["show", str(mpi_tmp_path)]) == 2  # not a results folder
