"""Command line: ``silo-dolfinx run silo|hopper --out DIR [options]``.

Every physical and numerical parameter is an option; defaults are the paper's Sec. 5 values.
Units: m, kPa, s, degrees; density in kg/m^3.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import re
import sys
from pathlib import Path

from mpi4py import MPI

from .cases import (
    CASE_DEFAULTS,
    GEOMETRY,
    MATERIAL_KEYS,
    NUMERICS_KEYS,
    REGULARISATION_KEYS,
    paper_scene,
)
from .material import LAWS, Regularisation
from .outdir import check_out
from .scene import CELL_MEANS, Numerics, Scene

logger = logging.getLogger(__name__)


def _petsc_option(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"--petsc expects KEY=VALUE, got {text!r}")
    return key.lstrip("-"), value


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """--help with every default shown, except where there is none (None, or a flag)."""

    def _get_help_string(self, action):
        if action.default is None or isinstance(action.default, bool):
            return action.help
        return super()._get_help_string(action)


def _attribute_help(cls) -> dict[str, str]:
    """The ``Attributes:`` descriptions of a dataclass's Google docstring, by name."""
    text = (cls.__doc__ or "").split("Attributes:", 1)[-1]
    found = re.findall(r"^\s{8}(\w+): (.+?)(?=^\s{8}\w+: |\Z)", text, re.M | re.S)
    return {name: " ".join(desc.split()) for name, desc in found}


def _add_geometry_options(parser: argparse.ArgumentParser, cls) -> None:
    group = parser.add_argument_group(f"geometry ({cls.__name__}, lengths in m)")
    described = _attribute_help(cls)
    for name, fld in cls.__dataclass_fields__.items():
        group.add_argument(
            f"--{name.replace('_', '-')}",
            dest=f"geo_{name}",
            metavar=name.upper(),
            type=type(fld.default),
            default=fld.default,
            help=described.get(name, "m" if isinstance(fld.default, float) else "integer"),
        )


def parser() -> argparse.ArgumentParser:
    """The argument parser of ``silo-dolfinx``."""
    top = argparse.ArgumentParser(prog="silo-dolfinx", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True)
    show = sub.add_parser("show", help="render a results folder's fields to PNG (off-screen)")
    show.add_argument("results", type=Path, help="a results folder written by 'run'")
    run = sub.add_parser("run", help="solve a silo or hopper scene and write its results")
    cases = run.add_subparsers(dest="case", required=True)
    reg = Regularisation()
    num = Numerics()
    for case, d in CASE_DEFAULTS.items():
        p = cases.add_parser(
            case,
            help=f"the paper's {case} case",
            formatter_class=_DefaultsFormatter,
        )
        p.add_argument(
            "--out",
            type=Path,
            required=True,
            help="output folder: new, empty, or a previous results folder (replaced)",
        )
        p.add_argument(
            "--mesh",
            type=Path,
            default=None,
            help="gmsh .msh file with the named groups, instead of the built-in geometry",
        )
        p.add_argument(
            "--kinematics",
            choices=("plane", "axisymmetric"),
            default=d["kinematics"],
            help="plane (per unit depth) or axisymmetric (about x = 0)",
        )
        m = p.add_argument_group("material")
        m.add_argument("--phi", type=float, default=d["phi"], help="friction angle, deg")
        m.add_argument(
            "--phi-wall",
            type=float,
            default=d["phi_wall"],
            help="wall friction angle of the wall layer, deg",
        )
        m.add_argument("--c", type=float, default=0.0, help="cohesion, kPa")
        m.add_argument(
            "--c-wall",
            type=float,
            default=None,
            help="wall cohesion, kPa (if not given: the bulk's)",
        )
        m.add_argument("--m", type=float, default=d["m"], help="yield exponent, 0 < m <= 2")
        m.add_argument("--gamma", type=float, default=d["gamma"], help="fluidity, 1/(kPa s)")
        m.add_argument("--rho", type=float, default=d["rho"], help="density, kg/m^3")
        m.add_argument("--g", type=float, default=9.81, help="gravity, m/s^2")
        m.add_argument(
            "--dii-floor", type=float, default=reg.dii_floor, help="floor on D_II, 1/s^2"
        )
        m.add_argument("--mu-min", type=float, default=reg.mu_min, help="lower bound on mu, kPa s")
        m.add_argument(
            "--mu-max", type=float, default=reg.mu_max, help="viscosity cap of rigid zones, kPa s"
        )
        m.add_argument(
            "--cap",
            choices=("smooth", "hard"),
            default=reg.cap,
            help="mu_max in series (smooth) or clipped (hard)",
        )
        m.add_argument(
            "--law",
            choices=LAWS,
            default=reg.law,
            help="wellposed: eq. 19 where it is elliptic with the margin, a creep law "
            "continuing it where not (docs/wellposedness.md); paper: eq. 19 as printed",
        )
        m.add_argument(
            "--margin",
            type=float,
            default=reg.margin,
            help="ellipticity margin of the wellposed law, 0 <= margin < 1",
        )
        n = p.add_argument_group("numerics")
        n.add_argument(
            "--solver",
            choices=("newton", "picard"),
            default=num.solver,
            help="newton: pseudo-transient Newton to the true residual rtol; "
            "picard: the paper's direct iteration to the velocity change epsilon",
        )
        n.add_argument(
            "--rtol",
            type=float,
            default=num.rtol,
            help="tolerance on the true relative residual (picard: extra stop)",
        )
        n.add_argument(
            "--atol",
            type=float,
            default=num.atol,
            help="absolute floor on the true residual, kPa m^2",
        )
        n.add_argument("--zeta", type=float, default=num.zeta, help="alpha_e = zeta mu_e (eq. 53)")
        n.add_argument(
            "--epsilon",
            type=float,
            default=None,
            help=f"--solver picard only: tolerance on the relative velocity change, "
            f"0 < epsilon < 1 (default {num.epsilon})",
        )
        n.add_argument("--mu0", type=float, default=num.mu0, help="initial viscosity, kPa s")
        n.add_argument(
            "--cell-mean",
            choices=CELL_MEANS,
            default=num.cell_mean,
            help="mean of mu over a cell's 4 reduced points: arithmetic (eq. 52), geometric, "
            "or auto (arithmetic with --law paper, geometric otherwise)",
        )
        n.add_argument(
            "--max-iterations",
            type=int,
            default=num.max_iterations,
            help="iteration limit (reaching it: not converged, exit 1)",
        )
        n.add_argument(
            "--petsc",
            type=_petsc_option,
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="PETSc option of the linear solver (repeatable)",
        )
        n.add_argument(
            "--allow-large",
            action="store_true",
            help="run even if the estimated memory exceeds 80 %% of this machine's",
        )
        n.add_argument(
            "--outputs",
            default="csv,summary,fields,plots",
            help="comma-separated subset of csv,summary,fields,plots",
        )
        _add_geometry_options(p, GEOMETRY[case])
    return top


def scene_from_args(args: argparse.Namespace) -> Scene:
    """Build and validate the scene of parsed options (raises ValueError on bad input)."""
    geo = {k[4:]: v for k, v in vars(args).items() if k.startswith("geo_")}
    keys = (
        MATERIAL_KEYS
        + REGULARISATION_KEYS
        + tuple(k for k in NUMERICS_KEYS if k != "petsc_options")
    )
    if args.epsilon is not None and args.solver != "picard":
        raise ValueError(
            "--epsilon applies to --solver picard only (the newton solver stops on --rtol)"
        )
    params = {k: getattr(args, k) for k in keys if getattr(args, k) is not None}
    params["petsc_options"] = dict(args.petsc)
    if args.mesh is not None:
        defaults = {f.name: f.default for f in dataclasses.fields(GEOMETRY[args.case])}
        given = sorted(k for k, v in geo.items() if v != defaults[k])
        if given:
            flags = ", ".join("--" + k.replace("_", "-") for k in given)
            raise ValueError(f"{flags} cannot be combined with --mesh (the mesh is the geometry)")
        return paper_scene(args.case, geometry=args.mesh, **params)
    return paper_scene(args.case, **params, **geo)


#: Measured on the plane silo at 1.06M unknowns, 2 ranks: 2.3 GB peak per rank, 162 s.
BYTES_PER_UNKNOWN = 4.5e3
UNKNOWNS_PER_CELL = 12.0


def check_size(geometry, allow_large: bool = False) -> None:
    """Refuse a built-in geometry whose estimated memory exceeds 80 % of this machine's.

    The estimate: about 12 unknowns per cell and 4.5 kB per unknown over all ranks (measured).
    A user mesh (a path) is not estimated.
    """
    if not hasattr(geometry, "n_across"):
        return
    rows = geometry.n_hopper + (geometry.n_bin if getattr(geometry, "bin_height", 1.0) > 0 else 0)
    cells = (geometry.n_across + geometry.layer_rows) * rows * geometry.refinement**2
    unknowns = UNKNOWNS_PER_CELL * cells
    need = BYTES_PER_UNKNOWN * unknowns
    have = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    if need > 0.8 * have and not allow_large:
        raise ValueError(
            f"--refinement {geometry.refinement} gives about {cells:.3g} cells and "
            f"{unknowns:.3g} unknowns, an estimated {need / 1e9:.3g} GB of memory; this machine "
            f"has {have / 1e9:.3g} GB. Use a smaller --refinement, or --allow-large to try anyway"
        )


#: Parameters whose command-line flag is not their name with dashes.
_FLAGS = {"density": "--rho", "gravity": "--g", "phi_deg": "--phi"}


def _with_flag(message: str) -> str:
    """A range error 'name = value is out of range: ...' with the flag the user typed."""
    match = re.match(r"^(\w+) = ", message)
    if not match:
        return message
    name = match.group(1)
    flag = _FLAGS.get(name, "--" + name.replace("_", "-"))
    return flag + message[len(name) :]


def _show(results: Path, comm) -> int:
    """Render RESULTS/cells.vtu to PNG on rank 0; 2 if it is not a results folder."""
    from .show import render

    def draw():
        for png in render(results):
            print(png)

    problem = _on_rank0(comm, draw)
    return _error(comm, problem) if problem is not None else 0


def _error(comm, message: str) -> int:
    """Print the error on rank 0; the bad-input exit code."""
    if comm.rank == 0:
        print(f"silo-dolfinx: error: {message}", file=sys.stderr)
    return 2


def _on_rank0(comm, check) -> str | None:
    """Run ``check`` on rank 0 (one view of the file system); its error message on every rank."""
    problem = None
    if comm.rank == 0:
        try:
            check()
        except (ValueError, FileNotFoundError) as exc:
            problem = str(exc)
    return comm.bcast(problem, root=0)


def main(argv: list[str] | None = None) -> int:
    """Entry point; 0 converged, 1 not converged, 2 bad input, 130 interrupted (Ctrl-C)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        return 130


def _main(argv: list[str] | None = None) -> int:
    comm = MPI.COMM_WORLD
    logging.basicConfig(
        level=logging.INFO if comm.rank == 0 else logging.WARNING, format="%(message)s"
    )
    args = parser().parse_args(argv)
    if args.command == "show":
        return _show(args.results, comm)
    outputs = tuple(s for s in args.outputs.split(",") if s)
    try:
        scene = scene_from_args(args)
    except (ValueError, FileNotFoundError) as exc:
        return _error(comm, _with_flag(str(exc)))
    try:
        check_size(scene.geometry, args.allow_large)
    except ValueError as exc:
        return _error(comm, str(exc))
    # The output folder, on rank 0, before any mesh is built.
    problem = _on_rank0(comm, lambda: check_out(args.out, outputs, args.mesh))
    if problem is not None:
        return _error(comm, problem)
    from .io import write_results  # dolfinx is imported only once the input is valid
    from .simulation import run

    try:
        result = run(scene, comm)
    except ValueError as exc:  # e.g. a mesh without the needed groups
        return _error(comm, str(exc))
    try:
        out = write_results(result, args.out, outputs)
    except ValueError as exc:  # the folder changed during the run, or cannot be written
        return _error(comm, str(exc))
    if comm.rank == 0:  # the result on stdout, progress and warnings on stderr
        s = result.solve
        print(
            f"{scene.name}: {'converged' if s.converged else 'NOT converged'} after "
            f"{s.iterations} iterations ({s.reason}), residual {s.residual:.3e}, "
            f"{result.wall_time_s:.2f} s -> {out}"
        )
        for key, value in result.qoi.items():
            print(f"  {key:<28s} {value:.6g}")
        sys.stdout.flush()
    return 0 if result.solve.converged else 1
