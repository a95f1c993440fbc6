"""The error a solve raises when it cannot return a finite result."""


class SolverError(RuntimeError):
    """The nonlinear or linear solve failed (NaN/Inf, linear solver breakdown)."""
