"""Eq. 47: the penalty weak form of steady, slow, incompressible viscoplastic flow.

    int 2 mu D(v):D(u) dOmega + int_reduced alpha_e div v div u dOmega = int rho g . v dOmega

with mu and alpha_e = zeta mu_e element-wise constant (DG0, eqs. 52-53): the viscous, volumetric
and body-force terms of :mod:`.terms`. The deviatoric term is integrated with the standard 3x3
Gauss rule of the 9-node element and the volumetric term with the reduced 2x2 rule (Sec. 4.4);
without the reduction the volumetric term locks the velocity. Units: mu, alpha in kPa s,
rho g in kPa/m, velocities in m/s.
"""

from __future__ import annotations

import ufl

from . import terms
from .kinematics import Kinematics


def bilinear_form(kin: Kinematics, u, v, mu, alpha) -> ufl.Form:
    """Left-hand side of eq. 47 (the matrix K^s(a) + alpha K^v of eq. 50).

    Args:
        kin: kinematics of the scene.
        u: trial function (velocity, m/s).
        v: test function.
        mu: apparent viscosity, kPa s (DG0 field or constant).
        alpha: penalty parameter alpha_e = zeta mu_e, kPa s (DG0 field or constant).
    """
    return terms.viscous(kin, u, v, mu) + terms.volumetric(kin, u, v, alpha)


def linear_form(kin: Kinematics, v, body_force) -> ufl.Form:
    """Right-hand side of eq. 47: the body force b = (0, -rho g), kPa/m."""
    return terms.body_force(kin, v, body_force)


def penalty_pressure(kin: Kinematics, u, alpha) -> ufl.core.expr.Expr:
    """Eq. 46: p = -alpha_e div u, kPa; meaningful at the reduced points only."""
    return -alpha * kin.divergence(u)
