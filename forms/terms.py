"""The named terms of the momentum and continuity balances, and the quadrature they use.

Each function returns one UFL form for a scene's kinematics (plane or axisymmetric: the volume
weight r and the hoop strain only when axisymmetric, :mod:`.kinematics`). The penalty form of
eq. 47 (:mod:`.penalty`) and the mixed residual (:mod:`.mixed`) are sums of these terms, and the
verification and patch studies call them rather than writing their own. The deviatoric and load
terms use the full 3x3 Gauss rule of the 9-node element, the volumetric and pressure terms the
reduced 2x2 rule (Sec. 4.4). Units: m, kPa, s (viscosity kPa s, body force kPa/m).
"""

from __future__ import annotations

import basix
import numpy as np
import ufl

from .kinematics import Kinematics

#: Quadrature degree giving the standard 3x3 Gauss rule on quadrilaterals.
FULL_DEGREE = 4
#: Quadrature degree giving the reduced 2x2 Gauss rule on quadrilaterals (Sec. 4.4).
REDUCED_DEGREE = 3


def full_measure(mesh, **kwargs) -> ufl.Measure:
    """Cell measure with the standard 3x3 rule (``kwargs``: e.g. ``subdomain_data``)."""
    return ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": FULL_DEGREE}, **kwargs)


def reduced_measure(mesh, **kwargs) -> ufl.Measure:
    """Cell measure with the reduced 2x2 rule of the volumetric term."""
    return ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": REDUCED_DEGREE}, **kwargs)


def reduced_points(cell_type: basix.CellType) -> np.ndarray:
    """The reference points of the reduced rule on a basix cell type (2x2 on a quadrilateral)."""
    return basix.make_quadrature(cell_type, REDUCED_DEGREE)[0]


def cell_centre(cell_type: basix.CellType) -> np.ndarray:
    """The centre of the reference cell, as one evaluation point (shape (1, tdim))."""
    return basix.geometry(cell_type).mean(axis=0, keepdims=True)


def viscous(kin: Kinematics, u, v, mu, dx: ufl.Measure | None = None) -> ufl.Form:
    """Int 2 mu D(u):D(v) w dx: the deviatoric stress tested with D(v) (eqs. 47, 50), kPa m^2.

    ``dx`` defaults to the full rule; the studies pass a richer rule for exact data.
    """
    mesh = ufl.domain.extract_unique_domain(v)
    dx = dx or full_measure(mesh)
    return 2 * mu * ufl.inner(kin.strain_rate(u), kin.strain_rate(v)) * kin.weight(mesh) * dx


def pressure(kin: Kinematics, p, v, dx: ufl.Measure | None = None) -> ufl.Form:
    """-int p div v w dx_red: the pressure tested with the volumetric strain rate of v."""
    mesh = ufl.domain.extract_unique_domain(v)
    dx = dx or reduced_measure(mesh)
    return -p * kin.divergence(v) * kin.weight(mesh) * dx


def volumetric(kin: Kinematics, u, v, alpha) -> ufl.Form:
    """Int_red alpha div u div v w dx: the penalty term of eq. 47 (alpha_e = zeta mu_e)."""
    mesh = ufl.domain.extract_unique_domain(v)
    return alpha * kin.divergence(u) * kin.divergence(v) * kin.weight(mesh) * reduced_measure(mesh)


def continuity(kin: Kinematics, u, p, q, mu, zeta, mu_s) -> ufl.Form:
    """-mu_s int_red q (div u + p / (zeta mu)) w dx: eq. 46 as the mixed form's second row.

    ``zeta = math.inf`` leaves out the penalty part (the incompressible limit); mu_s (kPa s)
    gives the row the units of the momentum row.
    """
    mesh = ufl.domain.extract_unique_domain(q)
    rate = kin.divergence(u)
    if not _infinite(zeta):
        rate = rate + p / (zeta * mu)  # eq. 46 with alpha_e = zeta mu_e
    return -mu_s * q * rate * kin.weight(mesh) * reduced_measure(mesh)


def pressure_mass(kin: Kinematics, p, q, mu, zeta, mu_s) -> ufl.Form:
    """-mu_s int_red q p (1/mu + 1/(zeta mu)) w dx: the 1/mu-weighted pressure mass matrix."""
    mesh = ufl.domain.extract_unique_domain(q)
    fluidity = 1 / mu if _infinite(zeta) else 1 / mu + 1 / (zeta * mu)
    return -mu_s * q * p * fluidity * kin.weight(mesh) * reduced_measure(mesh)


def body_force(kin: Kinematics, v, b) -> ufl.Form:
    """Int b . v w dx: the load of eq. 47, b = rho g (0, -1) in kPa/m."""
    mesh = ufl.domain.extract_unique_domain(v)
    return ufl.inner(b, v) * kin.weight(mesh) * full_measure(mesh)


def surcharge(kin: Kinematics, v, q, ds: ufl.Measure) -> ufl.Form:
    """-int q n . v w ds: a uniform pressure q (kPa) on a free surface, as a load (kPa m^2)."""
    mesh = ufl.domain.extract_unique_domain(v)
    return -q * ufl.inner(ufl.FacetNormal(mesh), v) * kin.weight(mesh) * ds


def coulomb_slip(kin: Kinematics, u, p, v, mu, mu_w, slip, beta, ds: ufl.Measure) -> ufl.Form:
    """Coulomb friction on a wall, imposed weakly (Nitsche): the boundary terms of the residual.

    The wall is impermeable (u . n = 0, Nitsche's consistency term and a penalty beta mu / h)
    and the material slides along it against the traction t = -mu_w <sigma_n> s, with sigma_n
    = p - n . S . n the wall normal stress (compression positive) and s = u_t / sqrt(|u_t|^2 +
    slip^2) the regularised slip direction: the Coulomb law wherever |u_t| >> slip (m/s).
    From -int (sigma n) . v ds with sigma n = -sigma_n n + t:

        int [sigma_n (v . n) + beta mu / h (u . n)(v . n) + mu_w <sigma_n> s . v_t] w ds.

    Units: kPa m^2 (a residual), like the other terms.
    """
    mesh = ufl.domain.extract_unique_domain(v)
    gdim = mesh.geometric_dimension
    n, h = ufl.FacetNormal(mesh), ufl.CellDiameter(mesh)
    d = kin.strain_rate(u)
    stress = 2 * mu * ufl.as_matrix([[d[i, j] for j in range(gdim)] for i in range(gdim)])
    sigma_n = p - ufl.dot(n, ufl.dot(stress, n))
    u_n, v_n = ufl.dot(u, n), ufl.dot(v, n)
    u_t, v_t = u - u_n * n, v - v_n * n
    direction = u_t / ufl.sqrt(ufl.dot(u_t, u_t) + slip**2)
    friction = mu_w * ufl.max_value(sigma_n, 0.0) * ufl.dot(direction, v_t)
    return (sigma_n * v_n + beta * mu / h * u_n * v_n + friction) * kin.weight(mesh) * ds


def inertia(kin: Kinematics, rho, u, v, dx: ufl.Measure | None = None) -> ufl.Form:
    """Int rho ((u . grad) u) . v w dx: the convective acceleration, kPa m^2 (rho in kPa s^2/m^2).

    In an axisymmetric scene without swirl the components of (u . grad) u in (r, z) are those
    of the plane formula, (u_r d/dr + u_z d/dz) u: there is no hoop term, only the r weight.
    """
    mesh = ufl.domain.extract_unique_domain(v)
    dx = dx or full_measure(mesh)
    return rho * ufl.inner(ufl.dot(ufl.grad(u), u), v) * kin.weight(mesh) * dx


def _infinite(zeta) -> bool:
    return isinstance(zeta, float | int) and np.isinf(zeta)
