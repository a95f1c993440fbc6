"""The exact solutions of the code verification: a manufactured flow and two Navier-Stokes flows.

Used by :mod:`silo_dolfinx.reports.verification`, which solves them through the solver's own
forms. Units: m, kPa, s.
"""

from __future__ import annotations

import math

import numpy as np
import ufl

from ..forms.kinematics import Kinematics


def domain(kinematics: str) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1): the unit square or cube, r in [0.5, 1.5] when axisymmetric."""
    return (0.5, 1.5, 0.0, 1.0) if kinematics == "axisymmetric" else (0.0, 1.0, 0.0, 1.0)


#: The exact solutions: the manufactured one (a body force makes it exact) and two flows of a
#: Newtonian fluid with inertia that solve the Navier-Stokes equations without body force.
SOLUTIONS = ("manufactured", "kovasznay", "stagnation")
#: Reynolds number rho U L / mu of the Kovasznay flow (U = 1 m/s, L = 1 m).
KOVASZNAY_RE = 20.0


def _rotation(a: float, b: float, c: float) -> np.ndarray:
    """The rotation R_z(c) R_y(b) R_x(a) (angles in radians)."""
    ca, sa, cb, sb, cc, sc = (f(t) for t in (a, b, c) for f in (math.cos, math.sin))
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rz @ ry @ rx


#: The frame of the 3D Kovasznay flow: its columns are the plane flow's axes in the cube, none
#: along a coordinate direction (every entry 0.2 or more in magnitude).
ROTATION = _rotation(0.5, 0.4, 0.7)


def exact(kin: Kinematics, x, amplitude: float = 0.15, solution: str = "manufactured", rho=1.0):
    """Exact velocity (m/s) and pressure (kPa) as UFL on the domain of ``kin``.

    ``manufactured``: a shear flow plus a vortex, divergence-free, with p = 3 + x y (any
    material; the load carries the body force that makes it exact). ``kovasznay`` (plane,
    Kovasznay 1948): u = 1 - e^(lx) cos 2 pi y, v = l / (2 pi) e^(lx) sin 2 pi y,
    p = rho (1 - e^(2 l x)) / 2 with l = Re/2 - sqrt(Re^2/4 + 4 pi^2): a Navier-Stokes flow at
    Re = rho / mu; in 3D the same flow in the rotated frame :data:`ROTATION` (x = R xi).
    ``stagnation``: the potential flow u = grad phi, phi = a (x^2 - y^2) / 2 (plane) or
    a (z^2 - r^2 / 2) (axisymmetric), whose viscous force vanishes, with the
    Bernoulli pressure p = 3 - rho |u|^2 / 2. ``rho`` is in kPa s^2/m^2.
    """
    if solution == "kovasznay":
        lam = KOVASZNAY_RE / 2 - math.sqrt(KOVASZNAY_RE**2 / 4 + 4 * math.pi**2)
        # 3D: the plane flow in the frame of ROTATION (x = R xi): every velocity component
        # and every direction of the convective term carries it
        xi = (
            [sum(ROTATION[i, k] * x[i] for i in range(3)) for k in range(2)]
            if kin.kind == "3d"
            else x
        )
        e = ufl.exp(lam * xi[0])
        uk = [
            1 - e * ufl.cos(2 * ufl.pi * xi[1]),
            lam / (2 * math.pi) * e * ufl.sin(2 * ufl.pi * xi[1]),
        ]
        if kin.kind == "3d":
            u = ufl.as_vector([ROTATION[i, 0] * uk[0] + ROTATION[i, 1] * uk[1] for i in range(3)])
        else:
            u = ufl.as_vector(uk)
        return u, rho * (1 - ufl.exp(2 * lam * xi[0])) / 2
    if solution == "stagnation":
        a = 0.5
        u = ufl.as_vector([-a * x[0], 2 * a * x[1]] if kin.axisymmetric else [a * x[0], -a * x[1]])
        return u, 3.0 - rho * ufl.inner(u, u) / 2
    if kin.kind == "3d":  # the shear flow u_x = z plus the curl of a vortex potential
        phi = ufl.sin(ufl.pi * x[0]) * ufl.sin(ufl.pi * x[1]) * ufl.sin(ufl.pi * x[2])
        u = ufl.as_vector([x[2], 0.0, 0.0]) + amplitude * ufl.curl(ufl.as_vector([phi] * 3))
        return u, 3.0 + x[0] * x[1] * x[2]
    if kin.axisymmetric:
        r, z = x[0], x[1]
        psi = -(r**3) / 3 + amplitude * r * ufl.sin(ufl.pi * (r - 0.5)) * ufl.sin(ufl.pi * z)
        u = ufl.as_vector([psi.dx(1) / r, -psi.dx(0) / r])  # div u = 0 in (r, z)
    else:
        psi = 0.5 * x[1] ** 2 + amplitude * ufl.sin(ufl.pi * x[0]) * ufl.sin(ufl.pi * x[1])
        u = ufl.as_vector([psi.dx(1), -psi.dx(0)])
    p = 3.0 + x[0] * x[1]
    return u, p
