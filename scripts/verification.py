"""Manufactured-solution rates of the scheme users run, and the penalty round-off study.

``mpiexec -n 2 python scripts/verification.py --out DIR [--levels 8,16,32,64] [--levels-3d 3,6,12]``

Writes ``verification.md``: errors and observed rates, plane and axisymmetric, for the solver
itself (its mixed residual, boundary conditions, eq. 52 cell means and Newton solver) with the
arithmetic (eq. 52) and geometric cell means, and for the law at the quadrature points as a
separate row; the same with inertia, and two exact Navier-Stokes flows; then the error against
zeta for the penalty and the mixed form; and the same manufactured solution in 3D on hexahedra
([3d], the forms on the cube; the 3D scenes: scripts/checks_3d.py).
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.materials import Newtonian
from silo_dolfinx.reports.rates import observed_rates
from silo_dolfinx.reports.verification import MMS_MATERIAL, VISCOSITIES, ZETA_3D, solve_mms
from silo_dolfinx.tables import markdown_table

LABELS = {
    "arithmetic": "solver, eq. 52 arithmetic cell mean (`--cell-mean arithmetic`)",
    "geometric": "solver, geometric cell mean (the default with the well-posed law)",
    "pointwise": "law at the quadrature points (no cell mean; not the solver's scheme)",
}


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="8,16,32,64")
    ap.add_argument("--levels-3d", default="3,6,12", help="cells per side of the 3D cubes")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    levels = [int(v) for v in args.levels.split(",")]
    m = MMS_MATERIAL
    lines = [
        "# Code verification (manufactured solutions)",
        "",
        f"Law of the default material model with phi = {m.phi} deg, m = {m.m}, gamma = "
        f"{m.gamma}, c = {m.c} kPa, on a smooth state (shear flow plus vortex, p from 3 to 4 "
        f"kPa); Q2 velocity, reduced 2x2 volumetric rule, DQ1 pressure at the reduced points, "
        f"zeta = 1e12; {comm.size} MPI rank(s). The solver rows run `MixedProblem` and the "
        "Newton solver themselves, with the manufactured load in place of gravity. A DG0 "
        "viscosity is an O(h) approximation of mu, so the solver's scheme is expected at u L2 "
        "~ h^2, u H1 ~ h, p L2 ~ h; with the law at the quadrature points Q2 gives h^3, h^2, "
        "h^2.",
        "",
        "| kinematics | viscosity | u L2 order | u H1 order | p L2 order |",
        "| --- | --- | --- | --- | --- |",
    ]
    body = []
    for kin in ("plane", "axisymmetric"):
        for visc in VISCOSITIES:
            res = [solve_mms(n, kin, comm, viscosity=visc) for n in levels]
            rates = {k: observed_rates(res, k) for k in ("u_l2", "u_h1", "p_l2")}
            lines.append(
                f"| {kin} | {visc} | "
                + " | ".join(f"{rates[k][-1]:.2f}" for k in ("u_l2", "u_h1", "p_l2"))
                + " |"
            )
            rows = level_rows(res, rates)
            body += [f"## {kin}: {LABELS[visc]}", "", *markdown_table(LEVEL_HEAD, rows), ""]
    lines += ["", "Orders are those of the finest pair.", "", *body]
    lines += inertia_section(levels, comm)
    lines += three_d_section([int(v) for v in args.levels_3d.split(",")], comm)
    lines += ["## Penalty consistency and round-off (Newtonian, plane, 32 x 32)", ""]
    rows = []
    for zeta in (1e0, 1e2, 1e4, 1e6, 1e8, 1e10, 1e12, 1e13, 1e14, 1e16):
        cells = []
        for form in ("penalty", "mixed"):
            try:
                r = solve_mms(
                    32, "plane", comm, zeta=zeta, material=Newtonian(1.0), formulation=form
                )
                cells += [f"{r.u_l2:.3e}", f"{r.p_l2:.3e}"]
            except RuntimeError:
                cells += ["solve failed (round-off)", "-"]
        rows.append([f"{zeta:.0e}", *cells])
    head = ["zeta", "penalty form: u L2", "p L2 (reduced points)", "mixed form: u L2", "p L2"]
    lines += markdown_table(head, rows)
    if comm.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "verification.md").write_text("\n".join(lines) + "\n")
        print("\n".join(lines))
    return 0


#: Columns of a refinement table (:func:`level_rows`).
LEVEL_HEAD = ["cells per side", "dofs", "u L2", "order", "u H1", "order", "p L2", "order"]
LEVEL_HEAD += ["nonlinear its", "s"]


def level_rows(res: list, rates: dict, seconds: str = ".2f") -> list[list]:
    """One table row per mesh: its errors, the orders from the mesh before it, its cost."""
    rows = []
    for i, r in enumerate(res):
        rt = {k: (f"{v[i - 1]:.2f}" if i else "-") for k, v in rates.items()}
        rows.append(
            [r.n, r.ndofs, f"{r.u_l2:.3e}", rt["u_l2"], f"{r.u_h1:.3e}", rt["u_h1"]]
            + [f"{r.p_l2:.3e}", rt["p_l2"], r.newton_iterations, f"{r.seconds:{seconds}}"]
        )
    return rows


def three_d_section(levels: list[int], comm) -> list[str]:
    """The manufactured solution in 3D: u = (z, 0, 0) + 0.15 curl(phi, phi, phi), p = 3 + xyz."""
    rows = []
    for visc in VISCOSITIES:
        res = [solve_mms(n, "3d", comm, zeta=ZETA_3D, viscosity=visc) for n in levels]
        rates = {k: observed_rates(res, k) for k in ("u_l2", "u_h1", "p_l2")}
        rows += [[visc, *row] for row in level_rows(res, rates, seconds=".1f")]
    head = ["viscosity", *LEVEL_HEAD]
    return [
        "## In 3D (hexahedra; [3d])",
        "",
        "The unit cube of n^3 hexahedra, exact velocity on the bottom and the sides, the exact "
        "traction on the top; u = (z, 0, 0) + 0.15 curl(phi, phi, phi) with phi = sin(pi x) "
        "sin(pi y) sin(pi z), p = 3 + x y z. Q2 velocity, DQ1 pressure, the volumetric term on "
        f"the reduced 2x2x2 rule, the solver's MixedProblem and Newton solver; zeta = "
        f"{ZETA_3D:.0e} (at 1e12 the 3D system's conditioning leaves a residual noise of 1e-7 "
        "and the cell-mean Newton stalls there: measured at n = 3; the penalty error is "
        "~1/zeta). With the law at the points the orders are Q2's 3 and 2 from the coarsest "
        "pair; the cell means approach 2 and 1 more slowly than in 2D (a cell here is as "
        "coarse as 1/12 of the cube).",
        "",
        *markdown_table(head, rows),
        "",
    ]


def inertia_section(levels: list[int], comm) -> list[str]:
    """Orders with the convective term: the manufactured solution, and two exact flows."""
    cases = [
        (f"manufactured, {kin}, {visc}", kin, dict(viscosity=visc, density=1000.0))
        for kin in ("plane", "axisymmetric")
        for visc in ("geometric", "pointwise")
    ]
    newtonian = dict(material=Newtonian(1.0))
    cases += [("Kovasznay, Re = 20", "plane", dict(density=2e4, solution="kovasznay", **newtonian))]
    cases += [
        (
            f"stagnation (potential) flow, {kin}",
            kin,
            dict(density=1e3, solution="stagnation", **newtonian),
        )
        for kin in ("plane", "axisymmetric")
    ]
    rows = []
    for label, kin, kw in cases:
        res = [solve_mms(n, kin, comm, **kw) for n in levels]
        rates = {k: observed_rates(res, k)[-1] for k in ("u_l2", "u_h1", "p_l2")}
        rows.append([label, f"{res[-1].u_l2:.3e}", *(f"{rates[k]:.2f}" for k in rates)])
    head = ["solution (with inertia)", f"u L2 at n = {levels[-1]}", "u L2 order", "u H1 order"]
    head += ["p L2 order"]
    return [
        "## With inertia",
        "",
        "The convective term rho (u . grad) u in the solver's residual. The manufactured solution "
        "(rho = 1000 kg/m^3, the convective term as large as the viscous one) carries that term "
        "in its load: its orders check the discretisation. The Kovasznay flow (Newtonian, Re = "
        "20) and the potential stagnation flow u = grad phi with the Bernoulli pressure (plane "
        "and axisymmetric) solve the Navier-Stokes equations without body force and are loaded "
        "only by their exact traction on the free top: a wrong convective term fails them.",
        "",
        *markdown_table(head, rows),
        "",
    ]


if __name__ == "__main__":
    sys.exit(main())
