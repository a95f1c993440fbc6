"""Manufactured-solution rates and the penalty consistency / round-off study.

``mpiexec -n 2 python scripts/verification.py --out DIR [--levels 8,16,32,64]``

Writes ``verification.md`` (errors and observed rates, plane and axisymmetric, for the full
nonlinear operator; error against zeta for the penalty and the mixed form).
"""

import argparse
import sys
from pathlib import Path

from mpi4py import MPI

from silo_dolfinx.material import Newtonian
from silo_dolfinx.verification import MMS_MATERIAL, observed_rates, solve_mms


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--levels", default="8,16,32,64")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    levels = [int(v) for v in args.levels.split(",")]
    m = MMS_MATERIAL
    lines = [
        "# Code verification (manufactured solutions)",
        "",
        f"Full nonlinear operator: eq. 19 with phi = {m.phi_deg} deg, m = {m.m}, gamma = "
        f"{m.gamma}, c = {m.c} kPa, pointwise mu; Q2 velocity, reduced 2x2 volumetric rule, "
        f"DQ1 pressure at the reduced points (mixed form of the penalty method), zeta = 1e12; "
        f"{comm.size} MPI rank(s). Expected: u L2 ~ h^3, u H1 ~ h^2, p L2 ~ h^2.",
        "",
    ]
    for kin in ("plane", "axisymmetric"):
        res = [solve_mms(n, kin, comm) for n in levels]
        rates = {k: observed_rates(res, k) for k in ("u_l2", "u_h1", "p_l2")}
        lines += [
            f"## {kin}",
            "",
            "| cells per side | dofs | u L2 | rate | u H1 | rate | p L2 | rate | Newton its | s |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for i, r in enumerate(res):
            rt = {k: (f"{v[i - 1]:.2f}" if i else "-") for k, v in rates.items()}
            lines.append(
                f"| {r.n} | {r.ndofs} | {r.u_l2:.3e} | {rt['u_l2']} | {r.u_h1:.3e} | "
                f"{rt['u_h1']} | {r.p_l2:.3e} | {rt['p_l2']} | {r.newton_iterations} | "
                f"{r.seconds:.2f} |"
            )
        lines.append("")
    lines += [
        "## Penalty consistency and round-off (Newtonian, plane, 32 x 32)",
        "",
        "| zeta | penalty form: u L2 | p L2 (reduced points) | mixed form: u L2 | p L2 |",
        "| --- | --- | --- | --- | --- |",
    ]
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
        lines.append(f"| {zeta:.0e} | " + " | ".join(cells) + " |")
    if comm.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "verification.md").write_text("\n".join(lines) + "\n")
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
