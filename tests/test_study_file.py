"""Study files and the resumable sweep: grids, early errors, resume, one CSV."""

import json

from mpi4py import MPI

import pytest

from silo_dolfinx.cli import main as cli_main
from silo_dolfinx.study_file import StudyFileError, read_study
from silo_dolfinx.tables import read_rows

SMALL = """
[study]
case = "silo"
outputs = "summary"
error_bar = "off"

[fixed]
n_across = 3
n_hopper = 2
n_bin = 3

[grid]
m = [0.6, 0.65]
gamma = {start = 1.0, stop = 2.0, num = 2}
"""


def _write(tmp, name, text):
    path = tmp / name
    if MPI.COMM_WORLD.rank == 0:
        path.write_text(text)
    MPI.COMM_WORLD.Barrier()
    return path


def test_grid_is_the_product_and_ranges_expand(mpi_tmp_path):
    study = read_study(_write(mpi_tmp_path, "s.toml", SMALL))
    assert [(r.grid["m"], r.grid["gamma"]) for r in study.runs] == [
        (0.6, 1.0),
        (0.6, 2.0),
        (0.65, 1.0),
        (0.65, 2.0),
    ]
    assert study.runs[3].scene.bulk.m == 0.65 and study.runs[3].scene.bulk.gamma == 2.0
    step = read_study(
        _write(
            mpi_tmp_path,
            "t.toml",
            SMALL.replace(
                "{start = 1.0, stop = 2.0, num = 2}", "{start = 0.5, stop = 1.0, step = 0.25}"
            ),
        )
    )
    assert sorted({r.grid["gamma"] for r in step.runs}) == [0.5, 0.75, 1.0]


@pytest.mark.parametrize(
    "change, words",
    [
        (("m = [0.6, 0.65]", "m = [0.6, 2.5]"), ["run 2", "m = 2.5", "--m = 2.5", "m <= 2"]),
        (("[fixed]", "[fixd]"), ["unknown table"]),
        (("n_bin = 3", "n_bins = 3"), ["unknown parameter", "n_bins"]),
        (("num = 2", "num = 0"), ["num = 0"]),
        (('case = "silo"', 'case = "bunker"'), ["case = 'bunker'"]),
        (('error_bar = "off"', 'error_bar = "sometimes"'), ["error_bar"]),
        (("m = [0.6, 0.65]", "m = [0.6, 0.65"), ["not a valid TOML"]),
    ],
)
def test_bad_study_files_are_early_errors(mpi_tmp_path, capsys, change, words):
    path = _write(mpi_tmp_path, "bad.toml", SMALL.replace(*change))
    with pytest.raises(StudyFileError) as info:
        read_study(path)
    for w in words:
        assert w in str(info.value), str(info.value)
    out = mpi_tmp_path / "never"
    assert cli_main(["sweep", str(path), "--out", str(out)]) == 2
    assert not out.exists()


def test_sweep_runs_resumes_and_refuses_foreign_folders(mpi_tmp_path, capsys):
    comm = MPI.COMM_WORLD
    path = _write(mpi_tmp_path, "s.toml", SMALL)
    out = mpi_tmp_path / "out"
    assert cli_main(["sweep", str(path), "--out", str(out)]) == 0
    if comm.rank == 0:
        rows = read_rows(out / "sweep.csv")
        assert len(rows) == 4 and all(r["converged"] for r in rows)
        assert [r["m"] for r in rows] == [0.6, 0.6, 0.65, 0.65]
        for r in rows:
            summary = json.loads((out / "runs" / r["run"] / "summary.json").read_text())
            assert summary["qoi"]["discharge"] == pytest.approx(r["discharge"], rel=1e-12)
            assert summary["parameters"]["bulk"]["m"] == r["m"]
    comm.Barrier()
    # resume: a removed run is redone, the others are not touched
    stamps = gone = None
    if comm.rank == 0:
        gone = read_rows(out / "sweep.csv")[1]["run"]
        for child in (out / "runs" / gone).iterdir():
            child.unlink()
        (out / "runs" / gone).rmdir()
        stamps = {p.parent.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*/run.json")}
    stamps, gone = comm.bcast((stamps, gone), root=0)
    capsys.readouterr()
    assert cli_main(["sweep", str(path), "--out", str(out)]) == 0
    if comm.rank == 0:
        again = {p.parent.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*/run.json")}
        assert len(again) == 4
        assert len(stamps) == 3 and gone not in stamps
        assert all(again[n] == stamps[n] for n in stamps), "finished runs were redone"
        assert "(3 finished before)" in capsys.readouterr().err
        # a row of an unexpected error (a collective broken by Ctrl-C elsewhere) is no result
        row = out / "runs" / gone / "run.json"
        row.write_text(json.dumps({**json.loads(row.read_text()), "stop": "unexpected error"}))
    comm.Barrier()
    capsys.readouterr()
    assert cli_main(["sweep", str(path), "--out", str(out)]) == 0
    if comm.rank == 0:
        assert "(3 finished before)" in capsys.readouterr().err
        assert all(r["converged"] for r in read_rows(out / "sweep.csv"))
    comm.Barrier()
    # another study into the same folder, or a folder of someone else's files: refused
    other = _write(mpi_tmp_path, "o.toml", SMALL.replace("m = [0.6, 0.65]", "m = [0.7]"))
    assert cli_main(["sweep", str(other), "--out", str(out)]) == 2
    foreign = mpi_tmp_path / "mine"
    if comm.rank == 0:
        foreign.mkdir()
        (foreign / "notes.txt").write_text("keep me")
    comm.Barrier()
    assert cli_main(["sweep", str(path), "--out", str(foreign)]) == 2
    if comm.rank == 0:
        assert (foreign / "notes.txt").read_text() == "keep me"
        assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]


def test_paper_study_files_are_the_paper_sweeps(mpi_tmp_path, capsys):
    # The repository's study files hold the same sweeps as the reproduction; one of them run
    # through the sweep gives the paper protocol's iteration counts (26/30/33 for gamma).
    from pathlib import Path

    from silo_dolfinx.reports.paper import SWEEPS

    folder = Path(__file__).resolve().parents[1] / "scripts" / "studies"
    for fig, (case, parameter, values) in SWEEPS.items():
        study = read_study(folder / f"paper_{fig}.toml")
        assert {r.case for r in study.runs} == {case}
        assert [r.grid[parameter] for r in study.runs] == list(values)
        assert all(
            r.params["law"] == "paper" and r.params["solver"] == "picard" for r in study.runs
        )
    out = mpi_tmp_path / "fig9"
    assert cli_main(["sweep", str(folder / "paper_fig9-10.toml"), "--out", str(out)]) == 0
    if MPI.COMM_WORLD.rank == 0:
        assert [r["iterations"] for r in read_rows(out / "sweep.csv")] == [26, 30, 33]


def test_every_repository_study_file_is_valid():
    # Each study file in scripts/studies/ validates (every run, before any mesh); the flow map
    # has its three meshes.
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "scripts" / "studies"
    studies = {p.stem: read_study(p) for p in sorted(folder.glob("*.toml"))}
    assert len(studies) >= 9 and all(s.runs for s in studies.values())
    fp = studies["flow_pattern"]
    assert len(fp.runs) == 3 * 2 * 6 * 9
    assert sorted({r.grid["refinement"] for r in fp.runs}) == [2, 4, 8]


def test_zip_varies_parameters_together(mpi_tmp_path):
    text = SMALL + "\n[zip]\nbin_height = [1.0, 2.0]\nn_bin = [3, 6]\n"
    text = text.replace("n_bin = 3\n", "")
    study = read_study(_write(mpi_tmp_path, "z.toml", text))
    got = [(r.grid["m"], r.grid["bin_height"], r.scene.geometry.n_bin) for r in study.runs]
    assert len(got) == 8 and (0.6, 2.0, 6) in got and (0.6, 2.0, 3) not in got
    bad = SMALL + "\n[zip]\nbin_height = [1.0, 2.0]\nn_bin = [3]\n"
    with pytest.raises(StudyFileError, match="one length"):
        read_study(_write(mpi_tmp_path, "bad.toml", bad.replace("n_bin = 3\n", "")))
