"""The mixed space's parts: the pressure element, and the velocity as a space of its own.

Q2 velocity with the DQ1 pressure of eq. 47's reduced integration, or the stable P1disc; the
velocity subspace of W as a plain space, with the indices of its dofs in W (what
``W.sub(0).collapse()`` gives, without its cost).
"""

from __future__ import annotations

from mpi4py import MPI

import basix.ufl
import numpy as np
from dolfinx import fem


def pressure_element(cell, name: str = "dq1"):
    """The pressure element: DQ1 (eq. 47's reduced integration) or P1disc (Q2-P1disc)."""
    return basix.ufl.element("DG" if name == "dq1" else "DPC", cell, 1)


def velocity_space(W: fem.FunctionSpace, element) -> tuple[fem.FunctionSpace, np.ndarray]:
    """W.sub(0) as a space of its own, and the local indices of its dofs in W (collective).

    What ``W.sub(0).collapse()`` gives, read off the two cell dofmaps (the same element, so
    the same cell-local order, components interleaved): 0.01 s against the collapse's 3.2 s
    at 1.06M unknowns (2 ranks). Owned dofs must map to owned ones (the field split's sets
    and rigid modes take them so); if a partition ever breaks that, the collapse is used.
    """
    V = fem.functionspace(W.mesh, element)
    bs, nodes = V.dofmap.bs, V.dofmap.list
    imap = V.dofmap.index_map
    in_w = W.sub(0).dofmap.list  # per cell: node 0's components, node 1's, ...
    v_to_w = np.full((imap.size_local + imap.num_ghosts) * bs, -1, dtype=np.int32)
    v_to_w[(bs * nodes[:, :, None] + np.arange(bs)).reshape(nodes.shape[0], -1)] = in_w
    owned, w_owned = imap.size_local * bs, W.dofmap.index_map.size_local
    mapped = v_to_w.min(initial=0) >= 0
    ok = bool(mapped and np.all((v_to_w < w_owned) == (np.arange(v_to_w.size) < owned)))
    if W.mesh.comm.allreduce(ok, op=MPI.LAND):
        return V, v_to_w
    return W.sub(0).collapse()
