"""A run never deletes or overwrites what it did not create, and bad output paths end all ranks.

Each case is refused (exit 2) before any mesh is built, with the flag named, and leaves the
user's files as they were. Under ``mpiexec -n 2`` a hang here would hang the suite.
"""

from pathlib import Path

from mpi4py import MPI

import pytest

from silo_dolfinx.cli import main as cli_main
from silo_dolfinx.outdir import MARKER

COMM = MPI.COMM_WORLD
ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--n-across", "3", "--n-hopper", "2", "--n-bin", "3", "--outputs", "csv,summary"]


def _on_rank0(action):
    if COMM.rank == 0:
        action()
    COMM.Barrier()


def test_a_folder_with_user_files_is_refused(mpi_tmp_path, capsys):
    # "--out ." in a working directory: the user's files must survive
    user = mpi_tmp_path / "notes.txt"
    _on_rank0(lambda: user.write_text("mine"))
    assert cli_main(["run", "silo", "--out", str(mpi_tmp_path), *SMALL]) == 2
    assert user.read_text() == "mine"
    if COMM.rank == 0:
        assert "--out" in capsys.readouterr().err


def test_the_input_mesh_folder_is_refused(mpi_tmp_path):
    mesh = mpi_tmp_path / "custom.msh"
    _on_rank0(lambda: mesh.write_text("$MeshFormat\n"))
    assert cli_main(["run", "silo", "--mesh", str(mesh), "--out", str(mpi_tmp_path)]) == 2
    assert mesh.read_text() == "$MeshFormat\n"


def test_an_existing_file_is_refused(mpi_tmp_path):
    target = mpi_tmp_path / "results"
    _on_rank0(lambda: target.write_text("a file"))
    assert cli_main(["run", "silo", "--out", str(target), *SMALL]) == 2
    assert target.read_text() == "a file"
    assert sorted(p.name for p in mpi_tmp_path.iterdir()) == ["results"]  # no orphan folder


def test_an_unwritable_place_is_refused(mpi_tmp_path):
    blocker = mpi_tmp_path / "plain-file"
    _on_rank0(lambda: blocker.write_text("x"))
    assert cli_main(["run", "silo", "--out", str(blocker / "sub"), *SMALL]) == 2


@pytest.mark.parametrize("kind", ["proc", "long-name", "symlink-loop"])
@pytest.mark.parametrize("command", ["run", "sweep"])
def test_an_odd_path_ends_every_rank_with_one_line(mpi_tmp_path, capsys, kind, command):
    # [robust-2] items 3-4: each was a hang under -n 2 (an OSError on rank 0) or a message
    # naming an internal .partial folder after the solve; now exit 2 on every rank, the user's
    # path named, nothing left behind (the probe folder of outdir.probe_writable is removed)
    loop = mpi_tmp_path / "loop-a"
    if kind == "symlink-loop":
        _on_rank0(
            lambda: (
                loop.symlink_to(mpi_tmp_path / "loop-b"),
                (mpi_tmp_path / "loop-b").symlink_to(loop),
            )
        )
    out = {
        "proc": "/proc/silo-dolfinx-test",
        "long-name": str(mpi_tmp_path / ("x" * 300)),
        "symlink-loop": str(loop / "r"),
    }[kind]
    args = (
        ["sweep", "scripts/studies/beverloo_fill_r8.toml"]
        if command == "sweep"
        else ["run", "silo", *SMALL]
    )
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(ROOT)
        assert cli_main([*args, "--out", out]) == 2
    before = {"loop-a", "loop-b"} if kind == "symlink-loop" else set()
    assert {p.name for p in mpi_tmp_path.iterdir()} == before
    if COMM.rank == 0:
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("silo-dolfinx: error: --out"), err
        assert "partial" not in err[0]


def test_unknown_outputs_are_refused_before_the_solve(mpi_tmp_path, capsys):
    out = mpi_tmp_path / "r"
    assert cli_main(["run", "silo", "--out", str(out), *SMALL[:-2], "--outputs", "csv,x"]) == 2
    assert not out.exists()
    if COMM.rank == 0:
        assert "--outputs" in capsys.readouterr().err


def test_a_previous_results_folder_is_replaced(mpi_tmp_path):
    out = mpi_tmp_path / "r"
    assert cli_main(["run", "silo", "--out", str(out), *SMALL]) == 0
    assert (out / MARKER).is_file() and (out / "summary.json").is_file()
    _on_rank0(lambda: (out / "wall.csv").write_text("stale"))
    assert cli_main(["run", "silo", "--out", str(out), *SMALL]) == 0
    assert (out / "wall.csv").read_text().startswith("height_m")


@pytest.mark.parametrize("content", ["not a mesh at all\n", ""])
def test_a_corrupt_mesh_ends_every_rank(mpi_tmp_path, content, capsys):
    mesh = mpi_tmp_path / "broken.msh"
    _on_rank0(lambda: mesh.write_text(content))
    assert cli_main(["run", "silo", "--mesh", str(mesh), "--out", str(mpi_tmp_path / "r")]) == 2
    if COMM.rank == 0:
        assert "--mesh" in capsys.readouterr().err
