"""The exact Newton step in (u, p) and its line search: the end game of the default solver.

Close to the solution :mod:`silo_dolfinx.newton` takes Newton steps on F(w; M(w)) = 0 with the
exact Jacobian dF/dw + C H (one factorisation each); the line search tries the lengths 1, 1/2,
... and costs a residual assembly per trial, no factorisation.
"""

from __future__ import annotations

import math

from petsc4py import PETSc

import numpy as np

from .finite import all_finite
from .newton_options import NewtonOptions
from .protocols import NewtonProblem


def exact_step(
    pb: NewtonProblem,
    x: PETSc.Vec,
    res: float,
    options: NewtonOptions,
    corr: PETSc.Vec,
    trial: PETSc.Vec,
) -> tuple[float, float] | None:
    """One exact Newton step from ``x`` (true residual ``res``), x updated if it is accepted.

    ``options.line_search``: ``first`` takes the longest of 1, 1/2, ... (``exact_halvings``
    halvings) that lowers the residual, ``best`` the one of least residual (a full step that
    halves it at once). ``corr`` and ``trial`` are work vectors. Returns (length, true
    residual) of the accepted step, or None if no length lowered the residual (x unchanged);
    the problem's state is x on return.
    """
    x.copy(corr)
    pb.newton_step(corr)
    corr.aypx(-1.0, x)  # corr <- x - corr = the Newton correction dx
    best_t, best_res = None, res
    for t in 0.5 ** np.arange(1 + options.exact_halvings):
        x.copy(trial)
        trial.axpy(-t, corr)
        ok = all_finite(pb.comm, trial.array_r)
        res_try = pb.true_residual(trial) if ok else math.inf
        if res_try < min((1.0 - 1e-4 * t) * res, best_res):
            best_t, best_res = float(t), res_try
            if options.line_search == "first" or (t == 1 and res_try < 0.5 * res):
                break
    if best_t is not None:
        x.axpy(-best_t, corr)
    pb.set_state(x)
    return None if best_t is None else (best_t, best_res)
