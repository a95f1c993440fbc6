"""Kinematics of a plane, axisymmetric or 3D scene: D(u), div u, D_II and the volume weight.

Coordinates are (x, y) in a plane scene, (r, z) in an axisymmetric one, z vertical and the
symmetry axis at r = 0, and (x, y, z) in 3D. Lengths in m, velocities in m/s, rates in 1/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

#: The kinds of the built-in scenes (the ``--kinematics`` choices).
KINEMATICS = ("plane", "axisymmetric")
#: Every kind the forms support: 3D so far only for the manufactured solution ([3d], #25).
KINDS = (*KINEMATICS, "3d")


@dataclass(frozen=True)
class Kinematics:
    """Strain-rate operators of one scene kind.

    A plane scene builds the 2x2 rate of deformation and unit volume weight; only an axisymmetric
    scene adds the hoop strain rate u_r / r (eqs. 39-40) and the r weight of the measure.

    Args:
        kind: one of :data:`KINDS`.
    """

    kind: str

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kinematics must be one of {KINDS}, got {self.kind!r}")

    @property
    def axisymmetric(self) -> bool:
        """True for an axisymmetric scene."""
        return self.kind == "axisymmetric"

    def check_mesh(self, mesh) -> None:
        """Raise ValueError unless the mesh has this kind's dimension (3 in 3D, else 2)."""
        want = 3 if self.kind == "3d" else 2
        if mesh.geometry.dim != want:
            raise ValueError(
                f"kinematics {self.kind!r} needs a {want}D mesh, got a {mesh.geometry.dim}D one"
            )

    def weight(self, mesh) -> ufl.core.expr.Expr | float:
        """Volume weight of the measure: r in an axisymmetric scene, 1 in a plane or 3D one.

        The factor 2*pi of the axisymmetric volume is left out of the weak form (it divides out)
        and put back only where a physical total is reported (discharge).
        """
        if self.axisymmetric:
            return ufl.SpatialCoordinate(mesh)[0]
        return 1.0

    def strain_rate(self, u) -> ufl.core.expr.Expr:
        """Symmetric rate of deformation D(u) (eqs. 36-40): 2x2 plane, 3x3 axisymmetric or 3D."""
        d = ufl.sym(ufl.grad(u))
        if not self.axisymmetric:
            return d
        r = ufl.SpatialCoordinate(ufl.domain.extract_unique_domain(u))[0]
        return ufl.as_tensor(
            [[d[0, 0], d[0, 1], 0], [d[1, 0], d[1, 1], 0], [0, 0, u[0] / r]]
        )  # eq. 40: D_33 = u_r / r

    def divergence(self, u) -> ufl.core.expr.Expr:
        """Volumetric strain rate D_ii = m^T D (eq. 35), including u_r / r when axisymmetric."""
        return ufl.tr(self.strain_rate(u))

    def second_invariant(self, u) -> ufl.core.expr.Expr:
        """D_II = 1/2 D_ij D_ij (eq. 18)."""
        d = self.strain_rate(u)
        return 0.5 * ufl.inner(d, d)
