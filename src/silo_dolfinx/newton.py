"""Pseudo-transient Newton on the viscosity fixed point (the default solver).

The paper's Picard iteration is the fixed-point map y -> G(y) = log M(S(exp y)) on the element
log-viscosities y (S: the (u, p) solution at frozen mu, M: eq. 52). For this nearly rigid-plastic
law its Jacobian G' has eigenvalues close to 1 (a shear layer carries a nearly rate-independent
stress, so a viscosity error there is barely corrected), hence Picard's slow convergence. This
solver applies Newton's method to R(y) = y - G(y), globalised by pseudo-transient continuation:

    (s_k I + I - G'(y_k)) dy = -R(y_k),   s_{k+1} = s_k ||R_{k+1}|| / ||R_k||  (SER),

with G' dy = -U J^{-1} V dy exact, U = diag(1/M) H, V = C diag(mu) (C = dF/dmu, H = dM/dw)
and J the Picard matrix at exp(y). A step is solved in one of two ways:

- Krylov: GMRES on the shell operator; each iteration is a back-substitution with the
  factorisation that computing S(exp y_k) already made (cheap on small meshes);
- direct: by the Woodbury identity, with a = 1 + s,
  ((a I + U J^{-1} V)^{-1} r = r / a - U (J + V U / a)^{-1} V r / a^2,
  one factorisation of J + C diag(mu / (a M)) H (the pattern of J) and no iterations: cheaper
  as soon as a step needs more back-substitutions than one factorisation costs (fine meshes,
  small shifts, where the Krylov iteration counts grow to 100).

The default switches from Krylov to direct when that happens. A step changes no
log-viscosity by more than 2 (scaled down as a whole); a step that more than doubles
||R|| is halved once (and the shift doubled), then rejected with a 4x larger shift. Close to
the solution the solver takes exact Newton steps in (u, p) instead (J + C H at mu = M(w),
quadratic). Newton in the velocity variables from far away overshoots badly, and PETSc's SNES
(newtonls, newtontr, anderson, ngmres, NPC compositions) was measured slower or failing on
refined meshes; see docs/solver_research.md.
"""

from __future__ import annotations

import logging
import math
import time

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np

from .cell_law import rigid_viscosity, uses_paper_law
from .errors import SolverError
from .history import PROGRESS_HEADER, Iteration, SolveResult
from .mixed import MixedProblem
from .problem import all_finite

logger = logging.getLogger(__name__)


class _FixedPointJacobian:
    """(1 + s) I - G'(y) at the current step: a PETSc shell matrix, or solved directly.

    ``shift`` (s), ``mu`` (exp y) and ``means`` (M) are set before each step.
    """

    def __init__(self, problem: MixedProblem):
        self.pb = problem
        self.shift = 1.0
        self.mu = self.means = None
        self._cw = problem.R.duplicate()
        self._sw = problem.R.duplicate()
        self._hq = problem.mu.x.petsc_vec.duplicate()
        self._dmu = problem.mu.x.petsc_vec.duplicate()

    def mult(self, mat, dy, out):
        """Out <- (1 + s) dy - G' dy, one back-substitution with the current factorisation."""
        pb = self.pb
        self._dmu.array[:] = self.mu * dy.array_r
        pb.C.mult(self._dmu, self._cw)
        pb.ksp.solve(self._cw, self._sw)
        pb.H.mult(self._sw, self._hq)
        out.array[:] = (1.0 + self.shift) * dy.array_r + self._hq.array_r / self.means

    def solve_direct(self, r: np.ndarray, dy: PETSc.Vec) -> None:
        """Dy <- -((1 + s) I - G')^-1 r by Woodbury, one factorisation, no iterations.

        With U = diag(1/M) H, V = C diag(mu), a = 1 + s:
        dy = -r/a + U (J + V U / a)^-1 V r / a^2.
        """
        a = 1.0 + self.shift
        self._dmu.array[:] = self.mu * r / a
        self.pb.C.mult(self._dmu, self._cw)
        self.pb.shifted_solve(self._cw, self._sw, self.mu / (self.means * a))
        self.pb.H.mult(self._sw, self._hq)
        dy.array[:] = -r / a + self._hq.array_r / (self.means * a)

    def free(self) -> None:
        """Free the work vectors (not ``destroy``: PETSc calls that on the shell context)."""
        for vec in (self._cw, self._sw, self._hq, self._dmu):
            vec.destroy()


def diagnose(pb: MixedProblem, r_y: np.ndarray, means: np.ndarray) -> str:
    """What was measured where a solve stopped: the text appended to its stop reason.

    Where the cell residual R_y concentrates (the fewest cells holding half of ||R_y||^2 and
    their bounding box), the largest viscosity against the cap and the share of that residual
    in cells at the cap, and the share of ill-posed cells (collective). The --mu-max advice is
    given only if cells at the cap hold most of the residual, the --law advice only if cells are
    ill-posed under the paper's law.
    """
    comm = pb.comm
    w = np.asarray(r_y) ** 2
    total = comm.allreduce(float(w.sum()), op=MPI.SUM)
    if not total > 0:
        return ""
    top = np.sort(np.concatenate(comm.allgather(np.sort(w)[::-1][:2000])))[::-1]
    count = int(np.searchsorted(np.cumsum(top), 0.5 * total)) + 1
    mask = w >= top[min(count, top.size) - 1]
    mesh = pb.tagged.mesh
    centres = mesh.geometry.x[mesh.geometry.dofmap[: w.size]].mean(axis=1)[mask, :2]
    lo, hi = np.empty(2), np.empty(2)
    comm.Allreduce(centres.min(axis=0, initial=np.inf), lo, op=MPI.MIN)
    comm.Allreduce(centres.max(axis=0, initial=-np.inf), hi, op=MPI.MAX)
    rigid = rigid_viscosity(pb.scene)
    capped = comm.allreduce(float(w[means >= rigid].sum()), op=MPI.SUM) / total
    mu_max = comm.allreduce(float(np.max(means, initial=0.0)), op=MPI.MAX)
    values = pb.law.indicator()
    ncells = comm.allreduce(int(values.size), op=MPI.SUM)
    ill = comm.allreduce(int(np.count_nonzero(values >= 0)), op=MPI.SUM) / ncells
    text = (
        f"; half of ||R_y||^2 in {count} cell(s) at x {lo[0]:.3g}-{hi[0]:.3g} m, "
        f"y {lo[1]:.3g}-{hi[1]:.3g} m; largest viscosity {mu_max:.3g} kPa s (cap "
        f"{pb.mu_bounds[1]:g}), {100 * capped:.0f} % of ||R_y||^2 in cells at the cap; "
        f"{100 * ill:.1f} % of the cells ill-posed"
    )
    if capped >= 0.5:
        text += ": the rigid zones dominate, a smaller --mu-max (e.g. 1000) is easier"
    if ill > 0 and uses_paper_law(pb.scene):
        text += ": --law wellposed keeps them elliptic"
    return text


def solve_newton(
    problem: MixedProblem,
    mu0: float,
    rtol: float = 1e-8,
    atol: float = 0.0,
    max_iterations: int = 100,
    shift0: float = 0.7,
    krylov_rtol: float = 1e-2,
    krylov_rtol_min: float = 1e-4,
    krylov_max: int = 100,
    stall_window: int = 100,
    switch: float = 1e-2,
    max_rejections: int = 6,
    max_log_step: float = 2.0,
    step: str = "auto",
    direct_above: int = 25,
    backtracks: int = 1,
    newton_halvings: int = 2,
) -> SolveResult:
    """Solve to a true relative residual ``rtol`` (or absolute ``atol``, kPa m^2).

    Args:
        problem: the mixed problem; its fields hold the result on return.
        mu0: initial viscosity, kPa s (the first solve is the paper's first Picard step).
        rtol: tolerance on ||F(w; M(w))|| / ||f||.
        atol: absolute floor on ||F(w; M(w))||.
        max_iterations: limit on the pseudo-time steps.
        shift0: initial pseudo-time shift s_0 = 1 / dt_0. Of 0.5, 0.6, 0.7, 0.8, 1 and 2, 0.7
            gave the fewest solves over the silo and hopper at r = 1, 2, 4, 8 (0.5 and 0.6
            win on some and lose up to 50 % on others).
        krylov_rtol: largest relative tolerance of the GMRES solve of a step (Eisenstat-Walker
            forcing terms below it).
        krylov_rtol_min: smallest forcing term: tighter Krylov solves cost back-substitutions
            (the dominant cost on large meshes) and gain nothing at rtol >= 1e-10.
        krylov_max: GMRES iteration limit per step.
        switch: below this true residual, take exact Newton steps in (u, p) instead (one
            factorisation each, no Krylov iterations); a step that does not lower the residual
            returns to the pseudo-time steps.
        stall_window: stop as stalled when the best residual has not halved in this many steps.
        max_rejections: stop as diverged after this many rejected steps in a row.
        max_log_step: largest change of a log-viscosity in one step (2: a factor e^2 = 7.4);
            a longer step is scaled down as a whole. Without it, refined silos (r = 16) send
            the outlet-corner viscosities to mu_min and the residual up 20x within 4 steps.
        step: how a pseudo-time step is solved. ``"krylov"``: GMRES on the shell operator,
            one back-substitution of J per iteration; ``"direct"``: exactly, through the
            Woodbury identity, with one factorisation of J + C diag(mu / (M (1 + s))) H (see
            the module docstring); ``"auto"`` (default): Krylov until a step needs more than
            ``direct_above`` iterations, then direct.
        direct_above: Krylov iterations per step above which the direct steps take over. A
            MUMPS factorisation costs 14-16 back-substitutions from 17k to 100k velocity dofs,
            but a direct step also needs its own factorisation; of 15, 25 and 40, 25 gave
            the fewest solves on the silo and hopper at r = 1-4. A count, not a timing, so
            that the run does not depend on the machine (the same steps on 1 and 2 ranks).
        backtracks: halvings of a step that more than doubles ||R|| before it is rejected.
            A halved step costs one solve; a rejection costs two (the trial and restoring
            the factorisation at y). One halving: silo r = 1 needs 17 solves instead of 25.
        newton_halvings: halvings of the exact (u, p) Newton step in its line search. A
            step accepted only at 1/16 or less says the quadratic basin is not reached; with
            6 halvings the silo at r = 13 crept through 17 such steps (1-3 % progress each)
            before returning to pseudo-time steps. With 2 (t >= 1/4) a mu_max continuation at
            r = 13 converges at 5000 (it stalled before), and nothing else measured changes.

    Returns:
        The convergence record. Named stops (converged = False): ``iteration limit``,
        ``stalled at residual X``, ``diverged``.

    Raises:
        SolverError: NaN or Inf in the velocity, pressure or viscosity (on every rank).
    """
    comm, pb = problem.comm, problem
    start = time.perf_counter()
    if comm.rank == 0:
        logger.info(PROGRESS_HEADER)
    result = SolveResult(solver="newton", converged=False, reason="")
    x = pb.w.x.petsc_vec.duplicate()
    x.set(0.0)
    x_old = x.duplicate()
    lo, hi = (math.log(b) for b in pb.mu_bounds)
    solves = 0

    def evaluate(y_local: np.ndarray):
        """Mu = exp(y); x <- S(mu); returns (log M(x), true residual, M(x))."""
        nonlocal solves
        pb.set_viscosity(np.exp(y_local))
        pb.solve_frozen(x)
        solves += 1
        means = pb.viscosity_means()
        if not all_finite(comm, x.array_r, means):
            raise SolverError(f"NaN caught: velocity or viscosity not finite after solve {solves}")
        res = pb.true_residual(x)
        return np.log(means), res, means

    def norm(a: np.ndarray) -> float:
        return math.sqrt(comm.allreduce(float(a @ a), op=MPI.SUM))

    def record(k, change, res, method, step, krylov, tic, note=""):
        mu = pb.mu.x.array
        it = Iteration(
            k,
            change,
            res,
            comm.allreduce(float(np.min(mu, initial=np.inf)), op=MPI.MIN),
            comm.allreduce(float(np.max(mu, initial=-np.inf)), op=MPI.MAX),
            time.perf_counter() - tic,
            method,
            step,
            solves,
            krylov,
        )
        result.history.append(it)
        if comm.rank == 0:
            logger.info(
                "%-6s %3d  residual %.3e  change %.3e  dt %.3g  krylov %3d  mu [%.3g, %.3g]  "
                "%.3f s%s",
                method,
                k,
                res,
                change,
                step,
                krylov,
                it.mu_min,
                it.mu_max,
                it.seconds,
                note,
            )

    def rel_change() -> float:
        x_old.axpy(-1.0, x)
        unorm = x.norm()
        change = x_old.norm() / unorm if unorm > 0 else 0.0
        x.copy(x_old)
        return change

    # The paper's first iteration: one solve at mu0, then y = log M(w).
    tic = time.perf_counter()
    pb.set_viscosity(mu0)
    pb.solve_frozen(x)
    solves += 1
    y = np.clip(np.log(pb.viscosity_means()), lo, hi)
    record(1, rel_change(), pb.true_residual(x), "picard", 1.0, 0, tic)

    tic = time.perf_counter()
    g, res, means = evaluate(y)
    r = y - g
    rnorm = norm(r)
    record(2, rel_change(), res, "picard", 1.0, 0, tic)
    floor_f = atol / pb.load_norm

    op = _FixedPointJacobian(pb)
    n = y.size
    jac = PETSc.Mat().createPython(((n, None), (n, None)), op, comm=comm)
    jac.setUp()
    gmres = PETSc.KSP().create(comm)
    gmres.setType("gmres")
    gmres.getPC().setType("none")
    gmres.setOperators(jac)
    gmres.setTolerances(rtol=krylov_rtol, max_it=krylov_max)
    gmres.setGMRESRestart(krylov_max)
    rhs, dy = jac.createVecRight(), jac.createVecRight()

    if step not in ("auto", "krylov", "direct"):
        raise ValueError(f"step = {step!r} is out of range: allowed 'auto', 'krylov', 'direct'")
    mode = "direct" if step == "direct" else "krylov"
    shift, rejections, best = shift0, 0, [res]
    stale = False
    x_try, x_step = x.duplicate(), x.duplicate()
    eta = krylov_rtol
    while True:
        k = result.iterations + 1
        if not pb.nonlinear:  # constant viscosity: the second solve was already exact
            result.converged = True
            result.reason = f"linear problem (constant viscosity): true residual {res:.3e}"
            break
        if res <= rtol or res <= floor_f:
            result.converged = True
            result.reason = f"true residual {res:.3e} <= rtol {rtol:g}"
            break
        if k > max_iterations:
            result.reason = (
                f"iteration limit {max_iterations} reached at residual {res:.3e}"
                f"{diagnose(pb, r, means)}"
            )
            break
        if len(best) > stall_window and best[-1] > 0.5 * best[-1 - stall_window]:
            floor = res <= 1e-6
            result.converged = floor
            result.reason = (
                f"converged to the round-off floor: residual {res:.3e} stopped decreasing"
                if floor
                else f"stalled at residual {res:.3e}{diagnose(pb, r, means)}"
            )
            break
        tic = time.perf_counter()
        if res <= switch:
            # Close to the solution: exact Newton in (u, p), quadratic, no Krylov iterations,
            # with a backtracking line search on the true residual (trials cost a residual
            # assembly each, no factorisation).
            x.copy(x_try)
            pb.newton_step(x_try)
            solves += 1
            x_try.aypx(-1.0, x)  # x_try <- x - x_try = the Newton correction dx
            accepted = False
            for t in 0.5 ** np.arange(1 + newton_halvings):
                x.copy(x_step)
                x_step.axpy(-t, x_try)
                ok = all_finite(comm, x_step.array_r)
                res_try = pb.true_residual(x_step) if ok else math.inf
                if res_try < (1.0 - 1e-4 * t) * res:
                    accepted = True
                    break
            if accepted:
                x_step.copy(x)
                means, res = pb.viscosity_means(), res_try
                y = np.clip(np.log(means), lo, hi)
                stale = True  # the factorisation is no longer the Picard one at exp(y)
                best.append(min(best[-1], res))
                record(k, rel_change(), res, "newton-w", math.inf, 0, tic, f"  step {float(t):g}")
                continue
            if comm.rank == 0:
                logger.info("newton-w %3d  no decrease down to step %g: pseudo-time steps", k, t)
            switch = 0.5 * res  # retry once pseudo-time steps have halved the residual
            pb.set_state(x)
            stale = True
        if stale:
            g, res, means = evaluate(y)
            r = y - g
            rnorm = norm(r)
            stale = False
        # Newton step at (y, w = S(exp y)); J(exp y) is assembled (and factorised).
        pb.linearise(means)  # M(w) at w = S(exp y), from evaluate
        op.shift, op.mu, op.means = shift, np.exp(y), means
        used = mode
        if mode == "direct":
            op.solve_direct(r, dy)
            solves += 1
            krylov_its = 0
        else:
            rhs.array[:] = -r
            dy.set(0.0)
            gmres.setTolerances(rtol=eta)
            with pb.times("solve"):
                gmres.solve(rhs, dy)
            if gmres.getConvergedReason() == PETSc.KSP.ConvergedReason.DIVERGED_NANORINF:
                raise SolverError(f"NaN caught in the linearisation at step {k} (GMRES)")
            krylov_its = gmres.getIterationNumber()
            if step == "auto" and krylov_its > direct_above:
                mode = "direct"  # from now on a factorisation is cheaper than the iterations
        if not all_finite(comm, dy.array_r):
            raise SolverError(f"NaN caught in the linearisation at step {k}")
        step_y = dy.array_r
        big = comm.allreduce(float(np.max(np.abs(step_y), initial=0.0)), op=MPI.MAX)
        if big > max_log_step:
            step_y = step_y * (max_log_step / big)
        for t in 0.5 ** np.arange(1 + backtracks):
            y_new = np.clip(y + t * step_y, lo, hi)
            g_new, res_new, means_new = evaluate(y_new)
            r_new = y_new - g_new
            rnorm_new = norm(r_new)
            if rnorm_new <= 2.0 * rnorm:
                shift /= t
                break
        if not rnorm_new <= 2.0 * rnorm:
            # Reject: more damping, and restore the state and factorisation at y.
            rejections += 1
            shift *= 4.0
            if rejections > max_rejections:
                result.reason = (
                    f"diverged: {rejections} rejected pseudo-time steps in a row "
                    f"(shift {shift:.3g}) at residual {res:.3e}{diagnose(pb, r, means)}"
                )
                break
            g, res, means = evaluate(y)
            continue
        rejections = 0
        # Eisenstat-Walker (choice 2) forcing term: tighter Krylov solves as Newton converges.
        eta_ew = 0.9 * (rnorm_new / rnorm) ** 2
        if 0.9 * eta**2 > 0.1:
            eta_ew = max(eta_ew, 0.9 * eta**2)
        eta = min(krylov_rtol, max(eta_ew, krylov_rtol_min))
        # Switched evolution relaxation; an accepted step that raised ||R|| keeps the step size.
        shift *= min(rnorm_new / rnorm, 1.0)
        y, g, r, rnorm, res, means = y_new, g_new, r_new, rnorm_new, res_new, means_new
        best.append(min(best[-1], res))
        record(
            k,
            rel_change(),
            res,
            "newton-d" if used == "direct" else "newton",
            1.0 / shift if shift > 0 else math.inf,
            krylov_its,
            tic,
            f"  |R_y| {rnorm:.3g}  max|dy| {big:.3g}{' (capped)' if big > max_log_step else ''}"
            f"{f'  step {float(t):g}' if t < 1 else ''}",
        )

    pb.set_state(x)
    pb.finalise_fields()
    result.wall_time_s = time.perf_counter() - start
    result.linear_solves = solves
    op.free()
    for obj in (x, x_old, x_try, x_step, rhs, dy, jac, gmres):
        obj.destroy()
    return result
