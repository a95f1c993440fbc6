"""Bad input: a clear error naming the parameter and its range, before any mesh or solve."""

from mpi4py import MPI

import gmsh
import numpy as np
import pytest

from silo_dolfinx import cli
from silo_dolfinx.cases import case_scene
from silo_dolfinx.cli import main as cli_main
from silo_dolfinx.errors import SolverError
from silo_dolfinx.materials import Newtonian
from silo_dolfinx.meshes import ChannelGeometry, HopperGeometry, SiloGeometry, read_msh
from silo_dolfinx.penalty_problem import PenaltyProblem
from silo_dolfinx.scene import Numerics, Scene
from silo_dolfinx.simulation import build_mesh, run


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: SiloGeometry(outlet_width=1.2), "outlet_width"),
        (lambda: SiloGeometry(layer_thickness=0.2), "layer_thickness"),
        (lambda: SiloGeometry(bin_height=-1.0), "bin_height"),
        (lambda: SiloGeometry(refinement=0), "refinement"),
        (lambda: HopperGeometry(half_angle_deg=85.0), "half_angle_deg"),
        (lambda: HopperGeometry(layer_thickness=0.5), "layer_thickness"),
        (lambda: Numerics(zeta=0.0), "zeta"),
        (lambda: Numerics(epsilon=-1.0), "epsilon"),
        (lambda: Numerics(mu0=0.0), "mu0"),
        (lambda: Numerics(max_iterations=0), "max_iterations"),
        (lambda: Numerics(rtol=2.0), "rtol"),  # [robust-2]: "converged" 65x off
        (lambda: Numerics(rtol=1e-2), "rtol"),  # qoi 2.3e-3 off (scene.RTOL_MAX)
        (lambda: Numerics(epsilon=0.03), "epsilon"),  # discharge 13-14 % off
        (lambda: case_scene("silo", zeta=1e3), "zeta"),
        (lambda: case_scene("silo", zeta=1e13), "zeta"),
        (lambda: Scene("x", "plane", ChannelGeometry(), Newtonian(1.0), density=-5.0), "density"),
        (lambda: Scene("x", "spherical", ChannelGeometry(), Newtonian(1.0)), "kinematics"),
    ],
)
def test_out_of_range_names_parameter(make, name):
    with pytest.raises(ValueError, match=rf"^{name} = .*allowed"):
        make()


def test_ranges_admit_their_ends():
    Numerics(rtol=1e-3, epsilon=0.01)
    case_scene("silo", zeta=1e4)
    case_scene("silo", zeta=1e12)


def test_a_loose_atol_cannot_end_a_run_early():
    # an absolute floor of 1e5 kPa m^2 would accept the first iterate (discharge 65x off);
    # the stop is at most 1e-3 ||f||, which leaves every qoi within 1e-5 of the converged one
    loose = run(case_scene("silo", atol=1e5), MPI.COMM_WORLD)
    tight = run(case_scene("silo"), MPI.COMM_WORLD)
    assert loose.solve.converged and "atol" in loose.solve.reason
    assert 1e-8 < loose.solve.residual <= 1e-3
    for key, value in tight.qoi.items():
        assert loose.qoi[key] == pytest.approx(value, rel=1e-5), key


def test_prescribed_on_wall_rejected():
    with pytest.raises(ValueError, match="prescribed velocity on"):
        Scene("x", "plane", ChannelGeometry(), Newtonian(1.0), prescribed={"wall": np.zeros})


@pytest.mark.parametrize(
    "args, word",
    [
        (["--m", "2.5"], "m = 2.5"),
        (["--phi", "95"], "phi = 95"),
        (["--outlet-width", "1.5"], "outlet_width"),
        (["--gamma", "0"], "gamma = 0"),
        (["--rtol", "2"], "--rtol = 2.0"),
        (["--zeta=1e3"], "--zeta = 1000.0"),
        (["--zeta", "-1e7"], "--zeta = -10000000.0"),  # not "expected one argument"
        (["--mu0", "-.5"], "--mu0 = -0.5"),
    ],
)
def test_cli_bad_input_writes_nothing(mpi_tmp_path, capsys, args, word):
    out = mpi_tmp_path / "bad"
    assert cli_main(["run", "silo", "--out", str(out), *args]) == 2
    assert not out.exists()
    if MPI.COMM_WORLD.rank == 0:
        assert word in capsys.readouterr().err


def test_a_mesh_folder_is_named_as_a_folder(mpi_tmp_path, capsys):
    out = mpi_tmp_path / "m"
    assert cli_main(["run", "silo", "--out", str(out), "--mesh", str(mpi_tmp_path)]) == 2
    if MPI.COMM_WORLD.rank == 0:
        assert "is a folder, not a gmsh .msh file" in capsys.readouterr().err


def test_an_option_given_twice_with_different_values_is_refused(mpi_tmp_path, capsys):
    out = mpi_tmp_path / "twice"
    with pytest.raises(SystemExit) as stop:
        cli_main(["run", "silo", "--out", str(out), "--zeta", "1e7", "--zeta=1e8"])
    assert stop.value.code == 2 and not out.exists()
    assert "--zeta given twice with different values" in capsys.readouterr().err


def write_rectangle_msh(path, groups, x0=0.0, quads=True):
    comm = MPI.COMM_WORLD
    if comm.rank == 0:
        gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        s = gmsh.model.occ.addRectangle(x0, 0, 0, 1, 2)
        gmsh.model.occ.synchronize()
        gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, [s]), "bulk")
        curves = {"outlet": 1, "wall": 2, "top": 3, "axis": 4}
        for name in groups:
            gmsh.model.setPhysicalName(1, gmsh.model.addPhysicalGroup(1, [curves[name]]), name)
        gmsh.option.setNumber("Mesh.RecombineAll", 1 if quads else 0)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.5)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(path))
        gmsh.finalize()
    comm.Barrier()


def test_user_mesh_missing_group(mpi_tmp_path):
    path = mpi_tmp_path / "no_outlet.msh"
    write_rectangle_msh(path, ["wall", "top", "axis"])
    scene = Scene("user", "plane", path, Newtonian(1.0))
    with pytest.raises(ValueError, match="lacks the physical group.*outlet"):
        PenaltyProblem(read_msh(path, MPI.COMM_WORLD), scene)
    out = mpi_tmp_path / "res"
    assert cli_main(["run", "silo", "--out", str(out), "--mesh", str(path)]) == 2
    assert not out.exists()


def test_user_mesh_complete_runs(mpi_tmp_path):
    path = mpi_tmp_path / "ok.msh"
    write_rectangle_msh(path, ["wall", "top", "axis", "outlet"])
    scene = Scene("user", "plane", path, Newtonian(1.0), numerics=Numerics(max_iterations=3))
    result = run(scene, MPI.COMM_WORLD)
    assert result.solve.converged
    assert result.qoi["discharge"] == pytest.approx(result.top_flux, rel=1e-5)


def test_missing_mesh_file():
    with pytest.raises(FileNotFoundError, match="does-not-exist.msh"):
        Scene("user", "plane", __import__("pathlib").Path("does-not-exist.msh"), Newtonian(1.0))


def test_nan_is_caught_on_every_rank():
    def poisoned(x):
        return np.vstack([np.zeros(x.shape[1]), np.full(x.shape[1], np.nan)])

    scene = Scene("nan", "plane", ChannelGeometry(), Newtonian(1.0), prescribed={"top": poisoned})
    problem = PenaltyProblem(build_mesh(scene, MPI.COMM_WORLD), scene)
    from silo_dolfinx.picard import solve_picard

    with pytest.raises(SolverError, match="NaN"):
        solve_picard(problem, 0.01, 5, 1.0)


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--phi-wall", "95"], "--phi-wall"),
        (["--phi", "0"], "--phi"),
        (["--c-wall", "-1"], "--c-wall"),
        (["--rho", "-3"], "--rho"),
        (["--margin", "1.2"], "--margin"),
        (["--solver", "picard", "--epsilon", "1.5"], "--epsilon"),
        (["--epsilon", "0.1"], "--epsilon"),  # the newton solver has no epsilon
        (["--newton-shift0", "0"], "--newton-shift0"),
        (["--newton-krylov-rtol-min", "0.5"], "--newton-krylov-rtol-min"),
        (["--newton-krylov-max", "0"], "--newton-krylov-max"),
    ],
)
def test_cli_errors_name_the_flag(mpi_tmp_path, capsys, args, flag):
    out = mpi_tmp_path / "r"
    assert cli_main(["run", "silo", "--out", str(out), *args]) == 2
    assert not out.exists()
    if MPI.COMM_WORLD.rank == 0:
        err = capsys.readouterr().err
        assert f"error: {flag} " in err, err


def test_every_numerics_field_is_a_flag():
    # Each field of Numerics, Regularisation and NewtonOptions is reachable from the command
    # line and lands in the scene (a field without a flag, or a flag lost on the way, fails).
    import dataclasses

    from silo_dolfinx.cli import parser, scene_from_args
    from silo_dolfinx.materials import Regularisation
    from silo_dolfinx.newton_options import NewtonOptions

    args = parser().parse_args(
        ["run", "silo", "--out", "x", "--newton-step", "direct", "--newton-exact-halvings", "5"]
        + ["--mu-max", "20000", "--cell-mean", "arithmetic", "--newton-shift0", "0.5"]
    )
    scene = scene_from_args(args)
    assert scene.numerics.newton == NewtonOptions(step="direct", exact_halvings=5, shift0=0.5)
    assert scene.bulk.reg.mu_max == 20000 and scene.numerics.cell_mean == "arithmetic"
    run = next(a for a in parser()._actions if a.dest == "command").choices["run"]
    silo = next(a for a in run._actions if a.dest == "case").choices["silo"]
    dests = {a.dest for a in silo._actions}
    for prefix, cls, skip in (
        ("num_", Numerics, {"petsc_options", "newton"}),
        ("newton_", NewtonOptions, set()),
        ("reg_", Regularisation, set()),
    ):
        missing = (
            {f.name for f in dataclasses.fields(cls)}
            - skip
            - {d[len(prefix) :] for d in dests if d.startswith(prefix)}
        )
        assert not missing, (cls.__name__, missing)


def test_interrupt_exits_130(monkeypatch, mpi_tmp_path):
    import silo_dolfinx.companions as companions

    def interrupted(scene, comm):
        raise KeyboardInterrupt

    aborted = []
    monkeypatch.setattr(companions, "run", interrupted)
    monkeypatch.setattr(cli, "end_all_ranks", lambda code: aborted.append(code) or code)
    assert cli_main(["run", "silo", "--out", str(mpi_tmp_path / "r")]) == 130
    assert aborted == [130]  # under MPI it aborts every rank (tests/test_interrupt.py)


def test_mesh_file_geometry_is_recorded_as_a_path(mpi_tmp_path):
    path = mpi_tmp_path / "m.msh"
    if MPI.COMM_WORLD.rank == 0:
        path.write_text("$MeshFormat\n")
    MPI.COMM_WORLD.Barrier()
    scene = Scene("x", "plane", path, Newtonian(1.0))
    assert scene.parameters()["geometry"] == {"type": "mesh file", "file": str(path.resolve())}


ALL_GROUPS = ["wall", "top", "axis", "outlet"]


def test_user_mesh_of_triangles_is_refused(mpi_tmp_path, capsys):
    path = mpi_tmp_path / "tri.msh"
    write_rectangle_msh(path, ALL_GROUPS, quads=False)
    assert cli_main(["run", "silo", "--out", str(mpi_tmp_path / "r"), "--mesh", str(path)]) == 2
    if MPI.COMM_WORLD.rank == 0:
        assert "quadrilaterals only" in capsys.readouterr().err


def test_axisymmetric_mesh_off_the_axis_is_refused(mpi_tmp_path, capsys):
    # a mesh shifted to x = 1 ... 2 once ran and returned a discharge 1e4 too large
    path = mpi_tmp_path / "shifted.msh"
    write_rectangle_msh(path, ALL_GROUPS, x0=1.0)
    out = str(mpi_tmp_path / "r")
    assert cli_main(["run", "hopper", "--out", out, "--mesh", str(path)]) == 2
    if MPI.COMM_WORLD.rank == 0:
        assert "x = 0" in capsys.readouterr().err


def test_geometry_flags_with_a_mesh_are_refused(mpi_tmp_path, capsys):
    path = mpi_tmp_path / "ok.msh"
    write_rectangle_msh(path, ALL_GROUPS)
    out = str(mpi_tmp_path / "r")
    assert cli_main(["run", "silo", "--out", out, "--mesh", str(path), "--refinement", "2"]) == 2
    if MPI.COMM_WORLD.rank == 0:
        assert "--refinement cannot be combined with --mesh" in capsys.readouterr().err


def test_a_mesh_too_large_for_the_machine_is_refused(mpi_tmp_path, capsys):
    out = mpi_tmp_path / "r"
    assert cli_main(["run", "silo", "--out", str(out), "--refinement", "1000"]) == 2
    assert not out.exists()
    if MPI.COMM_WORLD.rank == 0:
        err = capsys.readouterr().err
        assert "--refinement 1000" in err and "GB" in err and "--allow-large" in err


@pytest.mark.parametrize(
    "option, text", [("garbage=1", "--petsc garbage=1"), ("ksp_type=nonexistent", "rejected")]
)
def test_bad_petsc_options_are_errors(mpi_tmp_path, capsys, option, text):
    out = mpi_tmp_path / "r"
    args = ["run", "silo", "--out", str(out), "--petsc", option, "--n-across", "3"]
    assert cli_main(args) == 2
    assert not out.exists()
    if MPI.COMM_WORLD.rank == 0:
        assert text in capsys.readouterr().err


def test_help_shows_each_case_defaults(capsys):
    # the material defaults differ by case: --help says which
    for case, m in (("silo", "0.65"), ("hopper", "1.5")):
        with pytest.raises(SystemExit):
            cli_main(["run", case, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert f"exponent of the yield function, in (0, 2]. (default: {m})" in text
        assert "(default: 150.0)" in text and "(default: None)" not in text


def _numeric_flags(case: str) -> list[str]:
    """Every flag of ``run CASE`` that takes a number."""
    import argparse

    from silo_dolfinx.cli import parser

    def sub(p):
        return next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))

    case_parser = sub(sub(parser()).choices["run"]).choices[case]

    def numeric(a):
        if not a.option_strings or a.type is None or a.choices:
            return False
        try:
            value = a.type("2")
        except (TypeError, ValueError, argparse.ArgumentTypeError):
            return False
        return isinstance(value, int | float) and not isinstance(value, bool)

    return [a.option_strings[-1] for a in case_parser._actions if numeric(a)]


@pytest.mark.parametrize("case", ["silo", "flat"])
def test_every_numeric_flag_refuses_nan_and_negative_values(mpi_tmp_path, capsys, case):
    # [robust-2] item 2: no numeric option takes a value that makes the answer meaningless;
    # NaN and -1 are refused by every one (exit 2, before any mesh, nothing written).
    flags = _numeric_flags(case)
    assert {"--mu-max", "--rtol", "--newton-krylov-rtol", "--refinement"} <= set(flags)
    out = mpi_tmp_path / "bad"
    for flag in flags:
        for value in ("nan", "-1"):
            try:  # argparse refuses a non-integer by SystemExit(2), the range checks by return
                code = cli_main(["run", case, "--out", str(out), f"{flag}={value}"])
            except SystemExit as stop:
                code = stop.code
            assert code == 2 and not out.exists(), (flag, value)
    capsys.readouterr()
