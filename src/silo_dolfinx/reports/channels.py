"""Gravity-driven channel flows of the full model: Newton against Picard, both laws.

A vertical channel (width 0.5 m, heights 1 and 3 m, three meshes) of the silo material
(phi = 33 deg, gamma = 1, m = 0.65 and 1.5), plane and axisymmetric, no slip on the wall and
traction-free top and outlet, solved to a true residual of 1e-10 with each solver. Picard runs
with epsilon = 0 (it stops only when stalled or at the iteration limit). Units: m, kPa, s.
"""

from __future__ import annotations

import itertools

from mpi4py import MPI

from ..materials import GrayStiles
from ..meshes import ChannelGeometry
from ..scene import Numerics, Scene
from ..simulation import run, run_row

MESHES = ((4, 6), (8, 12), (16, 24))


def run_channels(law: str, comm: MPI.Comm = MPI.COMM_SELF) -> list[dict]:
    """One row per (kinematics, m, mesh, height, solver)."""
    rows = []
    for kind, m, (nx, ny), height in itertools.product(
        ("plane", "axisymmetric"), (0.65, 1.5), MESHES, (1.0, 3.0)
    ):
        for solver in ("newton", "picard"):
            limit = 400 if solver == "newton" else 2000
            scene = Scene(
                "channel",
                kind,
                ChannelGeometry(0.5, height, nx, ny),
                GrayStiles(33.0, m, 1.0, law=law),
                numerics=Numerics(solver=solver, epsilon=1e-300, rtol=1e-10, max_iterations=limit),
            )
            row = dict(law=law, kinematics=kind, m=m, mesh=f"{nx}x{ny}", height_m=height)
            rows.append({**row, "solver": solver, **run_row(run(scene, comm))})
    return rows


def report(rows: list[dict]) -> str:
    """Markdown: per law, how many runs each solver converged, and every Newton failure."""
    lines = ["# Channel flows: Newton against Picard", "", __doc__.split("\n\n")[1], ""]
    for law in dict.fromkeys(r["law"] for r in rows):
        mine = [r for r in rows if r["law"] == law]
        lines.append(f"## law {law}")
        lines.append("")
        for solver in ("newton", "picard"):
            runs = [r for r in mine if r["solver"] == solver]
            ok = [r for r in runs if r["converged"]]
            res = [r["residual"] for r in runs]
            its = [r["iterations"] for r in ok]
            lines.append(
                f"- {solver}: {len(ok)} of {len(runs)} converged to 1e-10"
                + (f" ({min(its)}-{max(its)} iterations)" if its else "")
                + f"; final residuals {min(res):.1e} to {max(res):.1e}"
            )
        for r in mine:
            if r["solver"] == "newton" and not r["converged"]:
                lines.append(
                    f"- newton NOT converged: {r['kinematics']}, m = {r['m']}, mesh {r['mesh']}, "
                    f"height {r['height_m']} m: {r['reason']}"
                )
        lines.append("")
    return "\n".join(lines)
