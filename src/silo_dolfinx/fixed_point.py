"""The Jacobian (1 + s) I - G'(y) of the pseudo-transient Newton solver, as an operator.

G(y) = log M(S(exp y)) is the viscosity fixed-point map (:mod:`silo_dolfinx.newton`). Its
derivative is G' dy = -U J^{-1} V dy with U = diag(1/M) H, V = C diag(mu) (C = dF/dmu,
H = dM/dw, J = dF/dw at S(exp y)). A step solves ((1 + s) I - G') dy = -R either by GMRES on
this operator as a PETSc shell matrix (one back-substitution per iteration) or directly by the
Woodbury identity (one factorisation of J + C diag(mu / (a M)) H, a = 1 + s).
"""

from __future__ import annotations

from petsc4py import PETSc

import numpy as np

from .protocols import NewtonProblem


class FixedPointJacobian:
    """(1 + s) I - G'(y) at the current step: a PETSc shell matrix, or solved directly.

    ``shift`` (s), ``mu`` (exp y) and ``means`` (M) are set before each step.
    """

    def __init__(self, problem: NewtonProblem):
        self.pb = problem
        self.shift = 1.0
        self.mu = self.means = None
        self._cw, self._sw = problem.state_vector(), problem.state_vector()
        self._hq, self._dmu = problem.cell_vector(), problem.cell_vector()

    def mult(self, mat, dy, out):
        """Out <- (1 + s) dy - G' dy, one back-substitution with the current factorisation."""
        pb = self.pb
        self._dmu.array[:] = self.mu * dy.array_r
        pb.apply_dF_dmu(self._dmu, self._cw)
        pb.back_solve(self._cw, self._sw)
        pb.apply_dM_dw(self._sw, self._hq)
        out.array[:] = (1.0 + self.shift) * dy.array_r + self._hq.array_r / self.means

    def solve_direct(self, r: np.ndarray, dy: PETSc.Vec) -> None:
        """Dy <- -((1 + s) I - G')^-1 r by Woodbury, one factorisation, no iterations.

        With U = diag(1/M) H, V = C diag(mu), a = 1 + s:
        dy = -r/a + U (J + V U / a)^-1 V r / a^2.
        """
        a = 1.0 + self.shift
        self._dmu.array[:] = self.mu * r / a
        self.pb.apply_dF_dmu(self._dmu, self._cw)
        self.pb.shifted_solve(self._cw, self._sw, self.mu / (self.means * a))
        self.pb.apply_dM_dw(self._sw, self._hq)
        dy.array[:] = -r / a + self._hq.array_r / (self.means * a)

    def free(self) -> None:
        """Free the work vectors (not ``destroy``: PETSc calls that on the shell context)."""
        for vec in (self._cw, self._sw, self._hq, self._dmu):
            vec.destroy()
