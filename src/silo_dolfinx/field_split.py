"""What an iterative field-split solver needs of the mixed space: index sets and rigid modes.

PCFieldSplit gets the owned velocity and pressure dofs of W as index sets, and GAMG on the
velocity block its near-nullspace: the rigid-body modes composed on the velocity set.
"""

from __future__ import annotations

from petsc4py import PETSc

import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import fem

from .forms import mixed


def index_set(W: fem.FunctionSpace, sub) -> PETSc.IS:
    """Global indices of the owned dofs of a subspace (or of a collapse map) in W."""
    local = np.asarray(sub if isinstance(sub, list | np.ndarray) else sub.collapse()[1])
    imap = W.dofmap.index_map
    owned = local[local < imap.size_local] + imap.local_range[0]
    return PETSc.IS().createGeneral(owned.astype(PETSc.IntType), comm=W.mesh.comm)


def velocity_pressure_sets(W: fem.FunctionSpace, v_to_w, bs: int = 1) -> dict[str, PETSc.IS]:
    """The ``u`` and ``p`` splits of a mixed (velocity, pressure) space.

    ``bs``: the velocity's components per node; ``v_to_w`` in the velocity space's (blocked)
    order puts them side by side, so the velocity block inherits that block size, which GAMG
    aggregates by (a node's components together, the rigid modes per aggregate).
    """
    velocity = index_set(W, v_to_w)
    velocity.setBlockSize(bs)
    return {"u": velocity, "p": index_set(W, W.sub(1))}


def rigid_body_modes(W, V, v_to_w, velocity: PETSc.IS, axisymmetric: bool = False):
    """Zero-energy velocity modes of the viscous block, in the ordering of the u split.

    The translations along each axis and, except in an axisymmetric scene, the rotations
    (one in the plane, three in space). Axisymmetric: the radial translation is not
    zero-energy there (it strains the hoop), but it is the smooth mode an aggregation
    coarse space must still contain.
    """
    gdim = V.mesh.geometry.dim

    def translation(i):
        return lambda x: np.vstack([np.full_like(x[0], float(k == i)) for k in range(gdim)])

    def rotation(i, j):  # the rotation in the (x_i, x_j) plane: u_i = -x_j, u_j = x_i
        return lambda x: np.vstack(
            [-x[j] if k == i else x[i] if k == j else 0 * x[0] for k in range(gdim)]
        )

    modes = [translation(i) for i in range(gdim)]
    if not axisymmetric:
        modes += [rotation(i, j) for i in range(gdim) for j in range(i + 1, gdim)]
    imap = V.dofmap.index_map
    owned = imap.size_local * V.dofmap.index_map_bs
    to_w = np.asarray(v_to_w).reshape(-1)[:owned]  # owned velocity dofs: owned in W
    g, vectors = fem.Function(V), []
    full = dolfinx.fem.petsc.create_vector(W)
    for mode in modes:
        g.interpolate(mode)
        full.set(0.0)
        full.array[to_w] = g.x.array[:owned]
        sub = full.getSubVector(velocity)
        vectors.append(sub.copy())
        full.restoreSubVector(velocity, sub)
    for i, vec in enumerate(vectors):  # orthonormal, as PETSc requires
        for prev in vectors[:i]:
            vec.axpy(-vec.dot(prev), prev)
        vec.normalize()
    full.destroy()
    return PETSc.NullSpace().create(vectors=vectors, comm=W.mesh.comm)


def split_fields(W, V, v_to_w, axisymmetric: bool) -> dict[str, PETSc.IS]:
    """The ``u`` and ``p`` splits, the velocity's with its rigid-body modes composed on it.

    GAMG on the velocity block needs the modes: PCFieldSplit passes a "nearnullspace"
    composed on the split's index set to the sub-matrix.
    """
    fields = velocity_pressure_sets(W, v_to_w, V.dofmap.index_map_bs)
    modes = rigid_body_modes(W, V, v_to_w, fields["u"], axisymmetric)
    fields["u"].compose("nearnullspace", modes)
    return fields


def needs_schur_pmat(options: dict) -> bool:
    """Whether a field split's Schur preconditioner needs a separate Pmat (``a11`` only).

    LSC (BFBT) and selfp build theirs from the system's own off-diagonal blocks.
    """
    return options.get("pc_fieldsplit_schur_precondition", "a11") == "a11"


def schur_pmat_form(W, kin, mu, zeta, mu_s, options: dict) -> fem.Form | None:
    """The Pmat of an ``a11`` Schur preconditioner (None for the others, :func:`needs_schur_pmat`).

    Its pressure block is the 1/mu-weighted pressure mass, the spectral match of the Schur
    complement; ``kin``, ``mu``, ``zeta`` and ``mu_s`` are those of the problem's residual.
    """
    if not needs_schur_pmat(options):
        return None
    du, dp = ufl.TrialFunctions(W)
    v, q = ufl.TestFunctions(W)
    return fem.form(mixed.schur_preconditioner(kin, du, dp, v, q, mu, zeta, mu_s))
