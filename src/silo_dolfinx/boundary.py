"""Velocity boundary conditions of a scene, for the penalty and the mixed problem alike.

Zero normal velocity on the axis, the scene's prescribed data on their facet groups, and no
slip on the floor (if the mesh has one) and on the wall last, so that they win at shared
corners; the Coulomb wall (``--wall-friction coulomb``) is imposed weakly instead (its terms
here, its form in :mod:`silo_dolfinx.forms.terms`). Velocities in m/s.
"""

from __future__ import annotations

from petsc4py import PETSc

import dolfinx.fem.petsc
import ufl
from dolfinx import fem

from .meshes.groups import TaggedMesh
from .scene import Scene


def velocity_bcs(tagged: TaggedMesh, scene: Scene, space: fem.FunctionSpace) -> list:
    """Dirichlet conditions on the velocity.

    Args:
        tagged: the mesh with its facet groups.
        scene: the scene (its ``prescribed`` data: callables or Expressions).
        space: the velocity space, or the velocity subspace ``W.sub(0)`` of a mixed space.
    """
    fdim = tagged.mesh.topology.dim - 1

    def condition(sub: fem.FunctionSpace, name: str, data=None) -> list:
        """Values on the facets ``name`` of a subspace (or of the whole velocity space)."""
        whole = not sub.component()  # the whole velocity space of the penalty problem
        facets = tagged.facets(name)
        if data is None and not whole:
            # Zero on a subspace: a constant per scalar component, no collapsed space (a
            # collapse of the mixed velocity took 0.66 s at 1.06M unknowns, each time)
            scalars = [sub.sub(k) for k in range(sub.num_sub_spaces)] or [sub]
            return [
                fem.dirichletbc(0.0, fem.locate_dofs_topological(s, fdim, facets), s)
                for s in scalars
            ]
        collapsed = sub if whole else sub.collapse()[0]
        values = fem.Function(collapsed)
        if data is not None:
            values.interpolate(data)
        if whole:
            return [fem.dirichletbc(values, fem.locate_dofs_topological(sub, fdim, facets))]
        dofs = fem.locate_dofs_topological((sub, collapsed), fdim, facets)
        return [fem.dirichletbc(values, dofs, sub)]

    bcs = condition(space.sub(0), "axis") if tagged.has("axis") else []
    for name, data in scene.prescribed.items():
        bcs += condition(space, name, data)
    bcs += condition(space, "floor") if tagged.has("floor") else []
    if tagged.has("side"):  # frictionless planes normal to y (3D): u_y = 0
        bcs += condition(space.sub(1), "side")
    if scene.wall_friction != "coulomb":  # the Coulomb wall is a weak condition (forms)
        bcs += condition(space, "wall")
    return bcs


def apply_lifting(b: PETSc.Vec, a, bcs: list, scratch: PETSc.Vec, x0=None, alpha=1.0) -> bool:
    """The lifting b <- b - alpha A (g - x0) of dolfinx, skipped where it would add zeros.

    The lifting evaluates the bilinear kernel on every cell with a constrained dof: on a coarse
    or a 3D mesh nearly all of them (the slab of 130 hexahedra: 42 % of its solve, measured).
    With homogeneous data (walls at rest, symmetry planes) and a state that meets them, g - x0
    vanishes on every constrained dof, and the lifting adds zeros: the check (``scratch`` set to
    g - x0 on the constrained dofs, its largest entry over all ranks) is collective, so every
    rank takes the same branch. Returns whether the lifting ran.
    """
    with scratch.localForm() as loc:
        loc.set(0.0)
    dolfinx.fem.petsc.set_bc(scratch, bcs, x0)
    if scratch.norm(PETSc.NormType.NORM_INFINITY) == 0.0:
        return False
    x0s = None if x0 is None else [x0]
    dolfinx.fem.petsc.apply_lifting(b, [a], bcs=[bcs], x0=x0s, alpha=alpha)
    return True


#: The slip velocity a Coulomb wall starts from, m/s (the continuation lowers it): the rough
#: silo (phi_w = phi) at r = 16 diverged from 0.01 m/s and converged from 0.1 (49 steps).
START_SLIP = 0.1
#: Nitsche penalty of the Coulomb wall's u . n = 0, times mu / h (dimensionless).
NITSCHE_PENALTY = 100.0


def coulomb_wall(tagged: TaggedMesh, scene: Scene) -> tuple | None:
    """(mu_w, slip velocity, Nitsche penalty, wall measure) of the Coulomb wall; None: no slip.

    The arguments of :func:`silo_dolfinx.forms.terms.coulomb_slip` after (kin, u, p, v, mu),
    as Constants so that the forms are compiled once.
    """
    if scene.wall_friction != "coulomb":
        return None
    mesh = tagged.mesh
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=tagged.facet_tags)
    return (
        fem.Constant(mesh, scene.wall_friction_coefficient),
        fem.Constant(mesh, float(scene.slip_velocity or START_SLIP)),
        fem.Constant(mesh, NITSCHE_PENALTY),
        ds(tagged.groups["wall"][1]),
    )
