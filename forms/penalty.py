"""Eq. 47: the penalty weak form of steady, slow, incompressible viscoplastic flow.

    int 2 mu D(v):D(u) dOmega + int_reduced alpha_e div v div u dOmega = int rho g . v dOmega

with mu and alpha_e = zeta mu_e element-wise constant (DG0, eqs. 52-53). The deviatoric term is
integrated with the standard 3x3 Gauss rule of the 9-node element and the volumetric term with
the reduced 2x2 rule (Sec. 4.4); without the reduction the volumetric term locks the velocity.
Units: mu, alpha in kPa s, rho g in kPa/m, velocities in m/s.
"""

from __future__ import annotations

import ufl

from .kinematics import Kinematics

#: Quadrature degree giving the standard 3x3 Gauss rule on quadrilaterals.
FULL_DEGREE = 4
#: Quadrature degree giving the reduced 2x2 Gauss rule on quadrilaterals (Sec. 4.4).
REDUCED_DEGREE = 3


def full_measure(mesh) -> ufl.Measure:
    """Cell measure with the standard 3x3 rule."""
    return ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": FULL_DEGREE})


def reduced_measure(mesh) -> ufl.Measure:
    """Cell measure with the reduced 2x2 rule of the volumetric term."""
    return ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": REDUCED_DEGREE})


def bilinear_form(kin: Kinematics, u, v, mu, alpha) -> ufl.Form:
    """Left-hand side of eq. 47 (the matrix K^s(a) + alpha K^v of eq. 50).

    Args:
        kin: kinematics of the scene.
        u: trial function (velocity, m/s).
        v: test function.
        mu: apparent viscosity, kPa s (DG0 field or constant).
        alpha: penalty parameter alpha_e = zeta mu_e, kPa s (DG0 field or constant).
    """
    mesh = ufl.domain.extract_unique_domain(u)
    w = kin.weight(mesh)
    deviatoric = 2 * mu * ufl.inner(kin.strain_rate(u), kin.strain_rate(v)) * w
    volumetric = alpha * kin.divergence(u) * kin.divergence(v) * w
    return deviatoric * full_measure(mesh) + volumetric * reduced_measure(mesh)


def linear_form(kin: Kinematics, v, body_force) -> ufl.Form:
    """Right-hand side of eq. 47: the body force b = (0, -rho g), kPa/m."""
    mesh = ufl.domain.extract_unique_domain(v)
    return ufl.inner(body_force, v) * kin.weight(mesh) * full_measure(mesh)


def penalty_pressure(kin: Kinematics, u, alpha) -> ufl.core.expr.Expr:
    """Eq. 46: p = -alpha_e div u, kPa; meaningful at the reduced points only."""
    return -alpha * kin.divergence(u)
