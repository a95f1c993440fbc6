"""The persistent linear solver of a problem: a PETSc KSP configured from options, set up once.

MUMPS LU by default. Its matrix keeps its sparsity pattern, so PETSc performs the symbolic
factorisation (MUMPS analysis) once and only a numeric factorisation per new matrix (measured by
the ``MatLUFactorSym`` / ``MatLUFactorNum`` events in ``scripts/bench.py``).

Options are given without prefix (``{"pc_type": "lu", "mat_mumps_icntl_14": 50}``). PETSc reads
some of them only when the solver is set up (the MUMPS controls, field-split sub-solvers, and
solvers nested in those, set up during the first solve), so they stay in the options database
under a prefix of this solver alone until the first solve has finished, and are removed then:
one problem's options never leak into another's.
"""

from __future__ import annotations

import itertools

from mpi4py import MPI
from petsc4py import PETSc

from .errors import SolverError

_COUNTER = itertools.count()

#: Default linear solver: MUMPS LU (overridable with PETSc options).
DEFAULT_PETSC_OPTIONS = {
    "ksp_type": "preonly",
    "pc_type": "lu",
    "pc_factor_mat_solver_type": "mumps",
}

#: The iterative alternative to MUMPS, selectable with ``--petsc`` (no prefix): FGMRES on the
#: mixed system, upper Schur factorisation, GAMG on the velocity block and the 1/mu-weighted
#: pressure mass matrix (the Pmat's pressure block) for the Schur complement.
FIELD_SPLIT = {
    "ksp_type": "fgmres",
    "ksp_rtol": 1e-8,
    "ksp_max_it": 500,
    "ksp_gmres_restart": 100,
    "pc_type": "fieldsplit",
    "pc_fieldsplit_type": "schur",
    "pc_fieldsplit_schur_fact_type": "upper",
    "pc_fieldsplit_schur_precondition": "a11",
    "fieldsplit_u_ksp_type": "preonly",
    "fieldsplit_u_pc_type": "gamg",
    "fieldsplit_p_ksp_type": "preonly",
    "fieldsplit_p_pc_type": "bjacobi",
    "fieldsplit_p_sub_pc_type": "ilu",
}


#: The same with an exact (LU) velocity block: isolates the Schur-complement approximation.
FIELD_SPLIT_EXACT_U = {
    **FIELD_SPLIT,
    "fieldsplit_u_pc_type": "lu",
    "fieldsplit_u_pc_factor_mat_solver_type": "mumps",
}


#: FGMRES on the mixed system, upper Schur factorisation, the Schur complement by the
#: diagonally scaled BFBT of PCLSC (S^-1 ~ L^-1 B D^-1 A D^-1 B^T L^-1, L = B D^-1 B^T,
#: D = diag(A); May and Moresi 2008, Rudi et al. 2017): unlike the 1/mu-weighted mass it holds
#: at the converged viscosity's contrast of 3e4 (docs/bench/krylov.md). One GAMG V-cycle (SOR
#: smoothing) on the velocity block; L by MUMPS (one V-cycle of GAMG on L does not converge).
FIELD_SPLIT_BFBT = {
    **{k: v for k, v in FIELD_SPLIT.items() if not k.startswith("fieldsplit_p_")},
    "pc_fieldsplit_schur_precondition": "self",
    "fieldsplit_u_mg_levels_pc_type": "sor",
    "fieldsplit_u_mg_levels_ksp_max_it": 3,
    "fieldsplit_p_ksp_type": "preonly",
    "fieldsplit_p_pc_type": "lsc",
    "fieldsplit_p_pc_lsc_scale_diag": True,
    "fieldsplit_p_lsc_pc_type": "lu",
    "fieldsplit_p_lsc_pc_factor_mat_solver_type": "mumps",
}


#: The 1/mu-weighted mass Schur split with the velocity block solved by an inner CG to 1e-8,
#: preconditioned by GAMG (SOR smoothing, the rigid modes per node of the velocity block):
#: near the exact block's outer count, with no factorisation of the velocity (symmetric
#: systems only: the Picard one). On the 3D circular silo at the converged viscosity 39 / 53 /
#: 82 outer iterations at 1 165 / 8 859 / 51 963 unknowns (the exact block: 35 / 51 / 65),
#: 17-33 CG iterations each, 188 s against LU's 3.4 s at 52k (docs/solver_research.md).
FIELD_SPLIT_INNER_CG = {
    **FIELD_SPLIT,
    "fieldsplit_u_ksp_type": "cg",
    "fieldsplit_u_ksp_rtol": 1e-8,
    "fieldsplit_u_ksp_max_it": 500,
    "fieldsplit_u_mg_levels_pc_type": "sor",
    "fieldsplit_u_mg_levels_ksp_max_it": 2,
}


#: MUMPS block low-rank factors (``--factorisation low-rank``): fronts and contribution blocks
#: compressed, dropping 1e-3, so GMRES to 1e-12 around them. On the 3D circular silo's Picard
#: system at 404k unknowns (2 ranks): 0.67x the time and 0.62x the memory of LU, 21 GMRES
#: iterations; a sequenced run 0.75x the time and 0.67x the peak memory of exact LU, both with
#: kept factorisations (docs/bench/reuse_3d.md). In 2D the fronts are too small to compress.
LOW_RANK = {
    "ksp_type": "gmres",
    "ksp_rtol": 1e-12,
    "mat_mumps_icntl_35": 2,
    "mat_mumps_cntl_7": 1e-3,
    "mat_mumps_icntl_37": 1,
}
#: Cells from which a 3D mesh is factorised block low-rank by ``--factorisation auto`` (as
#: sequencing: below it a run takes seconds, and its pseudo-time steps, GMRES in GMRES with
#: low-rank factors, cost 1.3x: 52k unknowns, docs/bench/reuse_3d.md).
LOW_RANK_FROM_CELLS_3D = 3000


def solver_options(factorisation: str, gdim: int, num_cells: int, user: dict) -> dict:
    """The linear solver's PETSc options: the user's over the factorisation's preset.

    ``factorisation`` ``auto`` is ``low-rank`` for a 3D mesh of at least
    :data:`LOW_RANK_FROM_CELLS_3D` cells unless ``user`` chooses the solver (``ksp_type`` or
    ``pc_type``), else ``exact``.
    """
    if factorisation == "auto":
        big = gdim == 3 and num_cells >= LOW_RANK_FROM_CELLS_3D
        chosen = "ksp_type" in user or "pc_type" in user
        factorisation = "low-rank" if big and not chosen else "exact"
    return {**LOW_RANK, **user} if factorisation == "low-rank" else dict(user)


#: Relative tolerance (true residual) of a GMRES solve on a kept factorisation: far below the
#: Newton solver's 1e-8, so the step is the exact one and the convergence stays quadratic.
REUSE_RTOL = 1e-10


class LinearSolver:
    """A KSP with operators ``A`` (and preconditioning matrix ``P``), options from a dict.

    Args:
        comm: the communicator.
        A: the system matrix (its values may change between solves, not its pattern).
        options: PETSc options without prefix, overriding :data:`DEFAULT_PETSC_OPTIONS`.
        P: the matrix to build the preconditioner from (default ``A``).
        fields: named index sets for ``pc_type fieldsplit`` (e.g. velocity and pressure).
    """

    def __init__(
        self,
        comm,
        A: PETSc.Mat,
        options: dict,
        P: PETSc.Mat | None = None,
        fields: dict[str, PETSc.IS] | None = None,
    ):
        self.prefix = f"silo{next(_COUNTER)}_"
        self.options = {**DEFAULT_PETSC_OPTIONS, **options}
        db = PETSc.Options()
        for key, value in self.options.items():
            db[self.prefix + key] = value
        self.ksp = PETSc.KSP().create(comm)
        self.ksp.setOptionsPrefix(self.prefix)
        self.ksp.setOperators(A, P if P is not None else A)
        self.user_options = dict(options)
        try:
            self.ksp.setFromOptions()
        except PETSc.Error as exc:  # e.g. ksp_type=nonexistent (same on every rank)
            self._drop_options()
            given = " ".join(f"--petsc {k}={v}" for k, v in options.items())
            raise ValueError(f"PETSc rejected the linear solver options ({given}): {exc}") from None
        pc = self.ksp.getPC()
        if pc.getType() == PETSc.PC.Type.FIELDSPLIT:
            if not fields:
                raise ValueError("petsc_options: pc_type fieldsplit needs the problem's fields")
            pc.setFieldSplitIS(*fields.items())
        self._pending = True
        self._reused = 0  # GMRES iterations of the last solve on kept factors

    def solve(self, b: PETSc.Vec, x: PETSc.Vec) -> None:
        """X <- A^-1 b; raises SolverError when PETSc reports a breakdown or no convergence."""
        self._reused = 0  # A is factorised anew if it changed
        unused = []
        try:
            self.ksp.solve(b, x)
        finally:
            if self._pending:
                # The first solve has read every set-up-time option, including those of
                # solvers PETSc creates inside it (a Schur split's inner KSPs): any option of
                # the user's PETSc has not used by now is a typo or does not apply. Drop them.
                db = PETSc.Options()
                unused = [k for k in self.user_options if not db.used(self.prefix + k)]
                self._drop_options()
                self._pending = False
        if unused:
            raise ValueError(
                "PETSc did not use the option(s) "
                + ", ".join(f"--petsc {k}={self.user_options[k]}" for k in unused)
                + " (misspelt, or not for this solver)"
            )
        reason = self.ksp.getConvergedReason()
        if reason < 0:
            raise SolverError(f"linear solver failed: KSP converged reason {reason}")

    @property
    def factorising(self) -> bool:
        """Whether the preconditioner is an LU factorisation (exact, or MUMPS block low-rank)."""
        return self.options["pc_type"] == "lu"

    def solve_reusing(self, b: PETSc.Vec, x: PETSc.Vec, max_it: int) -> int:
        """X <- A^-1 b by GMRES preconditioned with the factorisation of an earlier matrix.

        For a factorising solver (:attr:`factorising`) whose matrix changed since its last
        factorisation: GMRES (right-preconditioned, true residual to :data:`REUSE_RTOL`) with
        the kept factors; if it needs more than ``max_it`` iterations, a new factorisation and
        the solver's own solve; after a solve that took more than half of ``max_it`` the next
        one factorises at once. In 3D a factorisation costs tens to hundreds of
        back-substitutions (docs/bench/bench_3d.md), so a few dozen iterations are cheaper.

        Returns:
            The GMRES iterations on the kept factors, 0 if A was factorised instead.
        """
        if self._pending or not self.factorising or 2 * self._reused > max_it:
            # the last solve on these factors took more than half the limit: the matrix has
            # drifted from them, and the next would likely exceed it (a wasted attempt)
            self.solve(b, x)
            return 0
        ksp, pc = self.ksp, self.ksp.getPC()
        kind, side, norm = ksp.getType(), ksp.getPCSide(), ksp.getNormType()
        tolerances = ksp.getTolerances()
        # petsc4py cannot read the restart back: the solver's own is that of its options
        restart = int(self.options.get("ksp_gmres_restart", 30))
        ksp.setType(PETSc.KSP.Type.GMRES)
        ksp.setGMRESRestart(max_it)
        ksp.setPCSide(PETSc.PC.Side.RIGHT)
        ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
        ksp.setTolerances(rtol=REUSE_RTOL, atol=0.0, max_it=max_it)
        pc.setReusePreconditioner(True)
        try:
            ksp.solve(b, x)
            its, ok = ksp.getIterationNumber(), ksp.getConvergedReason() > 0
        finally:
            # PCSetUp left its matrix state at the last factorisation: the next solve
            # refactorises A (and this one's fallback does), since A changed after it.
            pc.setReusePreconditioner(False)
            ksp.setType(kind)
            ksp.setPCSide(side)
            ksp.setNormType(norm)
            ksp.setTolerances(*tolerances)
            if kind == PETSc.KSP.Type.GMRES:
                ksp.setGMRESRestart(restart)
        self._reused = its if ok else 0
        if ok:
            return its
        self.solve(b, x)
        return 0

    def _drop_options(self) -> None:
        db = PETSc.Options()
        for key in self.options:
            db.delValue(self.prefix + key)

    def destroy(self) -> None:
        """Free the KSP (and the factorisation)."""
        self.ksp.destroy()


def axpy_structure(Y: PETSc.Mat, X: PETSc.Mat) -> PETSc.Mat.Structure:
    """SAME if X holds as many entries as Y on every rank, else SUBSET (collective).

    For X whose pattern is a subset of Y's (C H in the Newton matrix: it couples the dofs of a
    cell, as the Jacobian does), as many entries is the same pattern. PETSc's axpy with a
    subset goes row by row (0.3 s at 1.06M unknowns, 2 ranks, per exact Newton step); with the
    same pattern it adds arrays, but on several ranks without marking Y changed: increase Y's
    state after it, or a factorisation of the old Y is reused.
    """
    local = PETSc.Mat.InfoType.LOCAL
    same = Y.getInfo(local)["nz_used"] == X.getInfo(local)["nz_used"]
    if Y.getComm().tompi4py().allreduce(same, op=MPI.LAND):
        return PETSc.Mat.Structure.SAME_NONZERO_PATTERN
    return PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN
