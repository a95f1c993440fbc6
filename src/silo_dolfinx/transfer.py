"""Start a solve from the solution of a coarser mesh of the same domain (grid sequencing).

The state (u, p) of a solved :class:`~silo_dolfinx.mixed_problem.MixedProblem` is interpolated onto
another mesh of the same domain that need not be nested in it (graded meshes of different
counts are not): dolfinx's non-matching interpolation evaluates the coarse Q2 velocity and the
discontinuous pressure (DQ1 or P1disc) at the interpolation points of the fine spaces. The
pointwise-viscosity Newton solve started there took 12-23 steps on the silo and 4-5 on the
hopper at refinements 2-16, against 30-35 and 15-17 for the cell-mean start plus the pointwise
steps after it (docs/accuracy/grading.md). Units: m, kPa, s.
"""

from __future__ import annotations

from mpi4py import MPI

import basix
import basix.ufl
import dolfinx.geometry
import numpy as np
from dolfinx import fem

from .mixed_problem import MixedProblem

#: Bounding-box padding of the point search, relative to the extent of the domain: points on
#: the boundary of the fine mesh lie on that of the coarse one up to round-off.
PADDING = 1e-8


def interpolate_state(source: MixedProblem, target: MixedProblem) -> None:
    """Set ``target.w`` to the interpolation of ``source.w`` (collective; same domain).

    The continuous velocity is evaluated at the fine space's owned nodes, each once
    (:func:`_at_owned_nodes`), and sent to their ghosts. The discontinuous pressure
    is not: a fine node on a coarse cell's side would take the value of whichever neighbour
    the point search finds first, which depends on the partition (measured: a different start
    on 1 and 2 ranks, 8 and 12 steps). It is evaluated at interior (Gauss) points instead, the
    nodes of the same polynomial space in its Legendre variant (a cell-wise L2 projection),
    then converted to the nodal basis on the fine mesh.
    """
    mesh = target.tagged.mesh
    cells = np.arange(mesh.topology.index_map(mesh.topology.dim).size_local, dtype=np.int32)
    x = source.tagged.mesh.geometry.x
    gdim = source.tagged.mesh.geometry.dim
    extent = source.comm.allreduce(float(np.abs(x[:, :gdim]).max(initial=0.0)), op=MPI.MAX)
    padding = PADDING * max(extent, 1.0)
    for i in range(2):  # velocity, pressure
        V_to, to_w = target.collapsed(i)
        V_from, from_w = source.collapsed(i)
        coarse = fem.Function(V_from)
        coarse.x.array[:] = source.w.x.array[from_w]
        fine = fem.Function(V_to)
        if i == 0:
            _at_owned_nodes(coarse, fine, padding)
        else:
            evaluated = fem.Function(_interior_points_space(V_to))
            data = fem.create_interpolation_data(evaluated.function_space, V_from, cells, padding)
            evaluated.interpolate_nonmatching(coarse, cells, data)
            fine.interpolate(evaluated)  # the same polynomials on the same mesh: exact
        fine.x.scatter_forward()
        target.w.x.array[np.asarray(to_w).reshape(-1)] = fine.x.array
    target.w.x.scatter_forward()


def _at_owned_nodes(coarse: fem.Function, fine: fem.Function, padding: float) -> None:
    """Fine's owned nodal values (a Lagrange space) <- coarse evaluated there (collective).

    Each node once, where the cell-wise interpolation evaluates it in every cell around it:
    the Q2 velocity's 9 points per cell are 4.5x its nodes (silo r = 26: the point search took
    3.1 s and the evaluation 1.1 s that way). The points go to the rank whose coarse cell holds
    them (:func:`dolfinx.geometry.determine_point_ownership`) and their values come back.
    """
    V = fine.function_space
    comm, bs = V.mesh.comm, V.dofmap.index_map_bs
    points = V.tabulate_dof_coordinates()[: V.dofmap.index_map.size_local]
    own = dolfinx.geometry.determine_point_ownership(coarse.function_space.mesh, points, padding)
    asked = own.dest_points.reshape(-1, 3)
    values = coarse.eval(asked, own.dest_cells) if asked.size else np.zeros((0, bs))
    senders = own.dest_owner  # sorted: the points of each rank in the order it sent them
    back = np.bincount(senders, minlength=comm.size).astype(np.int64) * bs
    owners = own.src_owner
    missing = comm.allreduce(int(np.count_nonzero(owners < 0)), op=MPI.SUM)
    if missing:  # on every rank, before the exchange
        raise RuntimeError(f"{missing} nodes of the fine mesh lie in no cell of the coarse one")
    order = np.argsort(owners, kind="stable")  # our points grouped by the rank evaluating them
    here = np.bincount(owners, minlength=comm.size).astype(np.int64) * bs
    received = np.empty(points.shape[0] * bs)
    comm.Alltoallv(
        [np.ascontiguousarray(values, dtype=np.float64).reshape(-1), (back, None)],
        [received, (here, None)],
    )
    result = np.empty((points.shape[0], bs))
    result[order] = received.reshape(-1, bs)
    fine.x.array[: points.shape[0] * bs] = result.reshape(-1)


def _interior_points_space(V: fem.FunctionSpace) -> fem.FunctionSpace:
    """V's discontinuous space in its Legendre variant, whose points are interior (Gauss).

    DQ1 (``"DG"``) or P1disc (``"DPC"``, whose default nodes lie on the cell's sides).
    """
    element = V.ufl_element()
    cell, degree = V.mesh.basix_cell(), element.degree
    if element.basix_element.family == basix.ElementFamily.DPC:
        legendre = basix.ufl.element(
            "DPC", cell, degree, dpc_variant=basix.DPCVariant.legendre, discontinuous=True
        )
    else:
        legendre = basix.ufl.element(
            "DG", cell, degree, lagrange_variant=basix.LagrangeVariant.legendre
        )
    return fem.functionspace(V.mesh, legendre)
