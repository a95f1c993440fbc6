"""Why the iterative linear solver does not scale yet: inf-sup constants and Krylov iterations.

[3d] (#25) item 3 asks for a Krylov solver chosen by measurement. This module measures, on the
solver's own mixed problem (:class:`~silo_dolfinx.mixed_problem.MixedProblem`, imported):

- the discrete inf-sup constant beta_h of the velocity-pressure pair, the square root of the
  least eigenvalue of S x = lambda M x, S = B^T A^-1 B (A the viscous block at unit viscosity
  with the scene's velocity conditions, B the pressure-divergence block, M the pressure mass):
  the paper's Q2 x DQ1 (eq. 47's 2x2 reduced integration) against Q2 x P1disc;
- the outer iterations of FGMRES on the Picard system, at mu0 and at the converged viscosity,
  with each Schur-complement approximation, exact (LU) and multigrid blocks;
- and, in :mod:`~silo_dolfinx.reports.krylov_memory`, the 3D solvers' memory per unknown.

One measurement is one process group (``python -m silo_dolfinx.reports.krylov`` under
``mpiexec``, launched by :func:`~silo_dolfinx.reports.bench_jobs.run_one`). Units: s.
"""

from __future__ import annotations

import math
import sys

from mpi4py import MPI

import dolfinx.fem.petsc
import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
import ufl
from dolfinx import fem

from ..boundary import velocity_bcs
from ..cases import case_scene
from ..forms import terms
from ..forms.kinematics import Kinematics
from ..linear_solver import FIELD_SPLIT_BFBT, FIELD_SPLIT_EXACT_U
from ..scene import Numerics
from ..simulation import build_mesh, run
from ..spaces import pressure_element
from ..tables import markdown_table
from . import bench_jobs
from .bench import one_linear_solve
from .verification import mms_mesh, mms_scene

_LU = {"pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}

#: The linear solvers compared with MUMPS LU, by label (PETSc options without prefix).
SOLVERS = {
    "a11_exact": FIELD_SPLIT_EXACT_U,
    "bfbt_exact": {
        **{k: v for k, v in FIELD_SPLIT_BFBT.items() if not k.startswith("fieldsplit_u_mg")},
        **{"fieldsplit_u_" + k: v for k, v in _LU.items()},
        **{"fieldsplit_p_lsc_" + k: v for k, v in _LU.items()},
    },
    "bfbt_gamg": FIELD_SPLIT_BFBT,
}

#: What each label means, for the report.
SOLVER_TEXT = {
    "a11_exact": "1/mu-weighted pressure mass, exact (LU) velocity block",
    "bfbt_exact": "scaled BFBT (PCLSC), exact (LU) velocity block and L",
    "bfbt_gamg": "scaled BFBT, one GAMG V-cycle (SOR) on the velocity block, LU on L",
}


def _gather_csr(A, comm: MPI.Comm):
    """The whole of a distributed PETSc matrix as a scipy CSR matrix on rank 0 (None elsewhere)."""
    indptr, cols, vals = A.getValuesCSR()
    parts = comm.gather((A.getOwnershipRange()[0], indptr, cols, vals), root=0)
    if comm.rank != 0:
        return None
    rows, cs, vs = [], [], []
    for first, ip, c, v in parts:
        rows.append(first + np.repeat(np.arange(len(ip) - 1), np.diff(ip)))
        cs.append(c)
        vs.append(v)
    shape = A.getSize()
    return scipy.sparse.csr_matrix(
        (np.concatenate(vs), (np.concatenate(rows), np.concatenate(cs))), shape=shape
    )


def inf_sup(tagged, scene) -> dict:
    """The discrete inf-sup constant of the scene's pair on this mesh (collective).

    Dense on rank 0 (pressure dofs up to ~1e4). The Dirichlet rows of A are identity rows and
    those of B zero, so S sees only the free velocity dofs. The axisymmetric scene's r-weight is
    in every block, as in the solver.

    Returns:
        ``beta`` (beta_h, 0 with spurious pressure modes), ``zero_modes`` (eigenvalues below
        1e-10 of the largest: pressures that no velocity sees) and ``beta_nonzero`` (beta_h on
        the rest).
    """
    mesh, comm = tagged.mesh, tagged.mesh.comm
    kin = Kinematics(scene.kinematics)
    V = fem.functionspace(mesh, ("Lagrange", 2, (mesh.geometry.dim,)))
    Q = fem.functionspace(mesh, pressure_element(mesh.basix_cell(), scene.pressure_element))
    bcs = velocity_bcs(tagged, scene, V)
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    p, q = ufl.TrialFunction(Q), ufl.TestFunction(Q)
    one = fem.Constant(mesh, 1.0)
    mats = []
    for form, form_bcs in (
        (terms.viscous(kin, u, v, one), bcs),
        (terms.pressure(kin, p, v), bcs),
        (-terms.pressure_mass(kin, p, q, one, math.inf, one), []),
    ):
        mat = dolfinx.fem.petsc.assemble_matrix(fem.form(form), bcs=form_bcs)
        mat.assemble()
        mats.append(_gather_csr(mat, comm))
        mat.destroy()
    out = None
    if comm.rank == 0:
        A, B, M = mats
        # A is symmetric: a symmetric fill ordering halves the factors (silo r = 2: 0.39M
        # entries against COLAMD's 0.71M), and the bisection driver takes half of gvd's time
        X = scipy.sparse.linalg.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A").solve(B.toarray())
        S = B.T @ X
        lam = scipy.linalg.eigh(0.5 * (S + S.T), M.toarray(), eigvals_only=True, driver="gvx")
        zero = int(np.sum(lam < 1e-10 * lam[-1]))
        out = dict(
            beta=math.sqrt(max(float(lam[0]), 0.0)) if zero == 0 else 0.0,
            zero_modes=zero,
            beta_nonzero=math.sqrt(float(lam[zero])) if zero < len(lam) else math.nan,
        )
    return comm.bcast(out, root=0)


def _inf_sup_rows(case: str, level: int, tagged, scene_of) -> list[dict]:
    """beta_h of both pressure elements on one mesh; ``scene_of(element)`` gives the scene."""
    return [
        dict(case=case, refinement=level, pressure_element=e, **inf_sup(tagged, scene_of(e)))
        for e in ("dq1", "p1")
    ]


def measure_inf_sup(refinement: int, comm: MPI.Comm, case: str = "silo") -> list[dict]:
    """beta_h of both pressure elements on the case's mesh at this refinement (collective)."""

    def scene_of(element):
        return case_scene(case, refinement=refinement, pressure_element=element)

    return _inf_sup_rows(case, refinement, build_mesh(scene_of("dq1"), comm), scene_of)


def measure_inf_sup_3d(n: int, comm: MPI.Comm) -> list[dict]:
    """beta_h of both pressure elements on the unit cube of n^3 hexahedra (collective).

    The manufactured problem's cube and conditions (velocity given on all but the top).
    """

    def scene_of(element):
        return mms_scene("3d", Numerics(pressure_element=element), zero_velocity)

    return _inf_sup_rows("cube (3D)", n, mms_mesh(n, "3d", comm), scene_of)


def zero_velocity(x):
    """No velocity (the given velocity of a stability study), m/s."""
    return np.zeros((3, x.shape[1]))


#: The 3D case of the iteration counts: the centric circular silo (the hopper case's cone in
#: hexahedra, a quarter), ``n_across`` 3 r and ``n_hopper`` 4 r at level r, Q2 x P1disc only
#: (the 3D default: Q2 x DQ1 has spurious pressure modes in 3D).
CIRCULAR = "circular (3D)"


def scene_at(case: str, level: int, **options):
    """The scene of a case at a level: its refinement, or the 3D circular silo's counts."""
    if case == CIRCULAR:
        return case_scene(
            "hopper", kinematics="3d", n_across=3 * level, n_hopper=4 * level, **options
        )
    return case_scene(case, refinement=level, **options)


def measure_iterations(refinement: int, comm: MPI.Comm, case: str = "silo") -> list[dict]:
    """Outer iterations and times of each solver of :data:`SOLVERS` against LU (collective).

    Per pressure element: the converged run (LU, its qoi recorded), then the Picard system at
    mu0 and at the converged viscosity, each solved by LU and by every solver of SOLVERS.
    ``case`` :data:`CIRCULAR`: the 3D circular silo, ``refinement`` its count factor.
    """
    rows = []
    for element in ("p1",) if case == CIRCULAR else ("dq1", "p1"):
        scene = scene_at(case, refinement, pressure_element=element)
        result = run(scene, comm)
        converged = result.problem
        mu = converged.cell_viscosities()
        for name, field in (("mu0", np.full_like(mu, scene.numerics.mu0)), ("converged", mu)):
            lu, x = one_linear_solve(converged.tagged, scene, field)
            row = dict(
                case=case,
                refinement=refinement,
                ranks=comm.size,
                pressure_element=element,
                ndofs=converged.ndofs_total,
                viscosity=name,
                contrast=float(comm.allreduce(field.max(initial=0.0), op=MPI.MAX))
                / float(comm.allreduce(field.min(initial=math.inf), op=MPI.MIN)),
                lu_s=lu["seconds"],
                **{f"run_{k}": v for k, v in result.qoi.items()},
                run_steps=result.solve.iterations,
            )
            for label, options in SOLVERS.items():
                other = scene_at(case, refinement, pressure_element=element, petsc_options=options)
                out, _ = one_linear_solve(converged.tagged, other, field, x)
                row[f"{label}_iterations"] = out["iterations"]
                row[f"{label}_converged"] = out["converged"]
                row[f"{label}_s"] = out["seconds"]
                row[f"{label}_difference"] = out.get("difference", math.nan)
            rows.append(row)
    return rows


def _beta(row: dict) -> str:
    if row["zero_modes"]:
        return f"0 ({row['zero_modes']} spurious modes; {row['beta_nonzero']:.4f} on the rest)"
    return f"{row['beta']:.4f}"


def _cell(row: dict, label: str) -> str:
    its = row.get(f"{label}_iterations")
    if its is None:
        return "-"
    mark = "" if row.get(f"{label}_converged") else " (not converged)"
    return f"{its}{mark}, {row[f'{label}_s']:.2f} s"


def _growth(rows: list[dict], label: str) -> list[tuple[int, int, float]]:
    """(coarse r, fine r, iteration ratio) per successive pair of converged rows."""
    ok = sorted(
        (r["refinement"], r[f"{label}_iterations"]) for r in rows if r.get(f"{label}_converged")
    )
    return [(a, b, nb / na) for (a, na), (b, nb) in zip(ok, ok[1:], strict=False)]


def report(inf_sup_rows: list[dict], rows: list[dict]) -> str:
    """docs/bench/krylov.md from the measured rows."""
    lines = [
        "# Krylov solvers for the mixed system: what holds and what does not ([3d], #25 item 3)",
        "",
        "Generated by `scripts/bench_krylov.py` (`silo_dolfinx.reports.krylov`): the solver's own",
        "mixed problem, imported. MUMPS LU remains the default linear solver; the measurements",
        "below are why.",
        "",
        "## The inf-sup constant of the element pair",
        "",
        "beta_h = sqrt(least eigenvalue of B^T A^-1 B x = lambda M x) at unit viscosity, with the",
        "scene's velocity conditions (1 rank, dense); the cube is the manufactured problem's"
        " (velocity given on all faces but the top). A stable pair keeps it bounded under",
        "refinement; a Schur-complement preconditioner built on the pressure mass then needs a",
        "bounded number of iterations.",
        "",
    ]
    table = []
    for case in sorted({r["case"] for r in inf_sup_rows}):
        mine = [r for r in inf_sup_rows if r["case"] == case]
        for level in sorted({r["refinement"] for r in mine}):
            cells = [case, level]
            for element in ("dq1", "p1"):
                got = [
                    r for r in mine if r["refinement"] == level and r["pressure_element"] == element
                ]
                cells += [_beta(got[0]) if got else "-"]
            table.append(cells)
    lines += markdown_table(
        ["case", "refinement (cube: cells a side)", "Q2 x DQ1 (paper)", "Q2 x P1disc"], table
    )
    lines += [
        "",
        "## Outer FGMRES iterations on the Picard system (rtol 1e-8, restart 100, at most 500)",
        "",
        *[f"- `{k}`: {v}" for k, v in SOLVER_TEXT.items()],
        "",
        f"`{CIRCULAR}`: the centric circular silo in hexahedra (the hopper case's cone, a"
        " quarter), 3 r bulk cells across the radius and 4 r up the cone, Q2 x P1disc (the 3D"
        " default).",
        "",
    ]
    head = ["case", "r", "pressure", "unknowns", "viscosity (max/min)", "LU"]
    table = [
        [
            r["case"],
            r["refinement"],
            r["pressure_element"],
            r["ndofs"],
            f"{r['viscosity']} ({r['contrast']:.0e})",
            f"{r['lu_s']:.2f} s",
            *[_cell(r, label) for label in SOLVERS],
        ]
        for r in sorted(rows, key=lambda r: (r["case"], r["pressure_element"], r["refinement"]))
    ]
    lines += markdown_table(head + list(SOLVERS), table)
    lines += ["", "Growth of the iterations per refinement, at the converged viscosity:", ""]
    for case in sorted({r["case"] for r in rows}):
        for element in ("dq1", "p1"):
            mine = [
                r
                for r in rows
                if r["case"] == case
                and r["pressure_element"] == element
                and r["viscosity"] == "converged"
            ]
            for label in SOLVERS:
                steps = _growth(mine, label)
                if steps:
                    text = ", ".join(f"r {a} -> {b}: x{g:.2f}" for a, b, g in steps)
                    lines.append(f"- {case}, {element}, `{label}`: {text}")
    lines += ["", "## The two pairs' answers (the converged runs, LU)", ""]
    table = []
    for case in sorted({r["case"] for r in rows}):
        for level in sorted({r["refinement"] for r in rows if r["case"] == case}):
            pair = {
                r["pressure_element"]: r
                for r in rows
                if r["case"] == case and r["refinement"] == level and r["viscosity"] == "mu0"
            }
            if set(pair) != {"dq1", "p1"}:
                continue
            cells = [case, level]
            for key in ("discharge", "max_wall_stress_kPa"):
                a, b = pair["dq1"][f"run_{key}"], pair["p1"][f"run_{key}"]
                cells += [f"{a:.6g}", f"{b:.6g}", f"{100 * (b - a) / a:+.2f} %"]
            cells += [pair["dq1"]["run_steps"], pair["p1"]["run_steps"]]
            table.append(cells)
    lines += markdown_table(
        [
            "case",
            "r",
            "discharge DQ1",
            "discharge P1disc",
            "difference",
            "peak stress DQ1",
            "peak stress P1disc",
            "difference",
            "steps DQ1",
            "steps P1disc",
        ],
        table,
    )
    return "\n".join(lines) + "\n"


def _measure(refinement: int, comm: MPI.Comm, kind: str = "iterations", **params):
    """One measurement of a kind: inf_sup, inf_sup_3d or iterations."""
    measure = {
        "inf_sup": measure_inf_sup,
        "inf_sup_3d": measure_inf_sup_3d,
        "iterations": measure_iterations,
    }[kind]
    return measure(refinement, comm, **params)


def main(argv=None) -> int:
    """Worker: one measurement, its rows written as JSON by rank 0."""
    return bench_jobs.worker_main(_measure, "one Krylov measurement (run under mpiexec)", argv)


if __name__ == "__main__":
    sys.exit(main())
