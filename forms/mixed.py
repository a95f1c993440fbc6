"""Mixed velocity-pressure form of the penalty method: eq. 47 with eq. 46 as its second row.

The reduced-integration penalty of eq. 47 is algebraically a mixed method whose pressure is a
discontinuous bilinear field (DQ1) tested at the 4 reduced Gauss points (Malkus and Hughes 1978):

    int 2 mu D(u):D(v) - int_red p div v = L(v)
    -mu_s int_red q (div u + p / (zeta mu)) = 0

Eliminating p point by point gives back p = -zeta mu div u (eq. 46) and eq. 47 exactly, so both
forms have the same discrete solution; here zeta enters only through 1/zeta, so zeta = 1e10
costs no accuracy. mu_s (kPa s) gives the continuity row the units of the momentum row.
The residual is the sum of the named terms of :mod:`.terms`; the solver
(:class:`silo_dolfinx.mixed_problem.MixedProblem`) and the manufactured-solution study both
build it here. Units: m, kPa, s.
"""

from __future__ import annotations

import ufl

from . import terms
from .kinematics import Kinematics


def residual(kin: Kinematics, u, p, v, q, mu, zeta, mu_s, load: ufl.Form, rho=None) -> ufl.Form:
    """The mixed residual F((u, p); (v, q)) at viscosity ``mu``.

    Without inertia it is linear in (u, p) at frozen mu (the paper's slow-flow assumption,
    Sec. 3); with ``rho`` it holds the convective acceleration rho (u . grad) u as well.

    Args:
        kin: kinematics of the scene.
        u: velocity, m/s (e.g. the first part of ``ufl.split`` of the state).
        p: pressure, kPa.
        v: velocity test function.
        q: pressure test function.
        mu: viscosity, kPa s: the DG0 field of eq. 52, or the law itself at the points.
        zeta: penalty factor of eq. 53 (``math.inf``: the incompressible limit), float or
            Constant.
        mu_s: scale of the continuity row, kPa s (a Constant).
        load: the load form L(v), kPa m^2 (e.g. :func:`.terms.body_force`).
        rho: density of the convective term, kPa s^2/m^2 (None: no inertia).
    """
    form = (
        terms.viscous(kin, u, v, mu)
        + terms.pressure(kin, p, v)
        + terms.continuity(kin, u, p, q, mu, zeta, mu_s)
        - load
    )
    return form if rho is None else form + terms.inertia(kin, rho, u, v)


def schur_preconditioner(kin: Kinematics, du, dp, v, q, mu, zeta, mu_s) -> ufl.Form:
    """The viscous block and the 1/mu-weighted pressure mass matrix (field-split Pmat).

    The standard spectral match of the Schur complement for a variable viscosity.
    """
    return terms.viscous(kin, du, v, mu) + terms.pressure_mass(kin, dp, q, mu, zeta, mu_s)


def cell_mean(psi, integrand, measure: ufl.Measure) -> ufl.Form:
    """Eq. 52 as a DG0-tested form: per cell, the plain mean of ``integrand`` at its points.

    ``measure`` is the reduced 2x2 rule (possibly restricted to a cell group). Dividing by
    |det J| turns dx into the reference weights, which sum to 1 on the unit square (or cube).
    """
    mesh = ufl.domain.extract_unique_domain(psi)
    return psi * integrand / abs(ufl.JacobianDeterminant(mesh)) * measure
