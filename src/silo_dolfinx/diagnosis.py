"""What was measured where a nonlinear solve stopped: the text appended to its stop reason."""

from __future__ import annotations

from mpi4py import MPI

import numpy as np

from .meshes.groups import cell_nodes
from .protocols import NewtonProblem


def diagnose(pb: NewtonProblem, r_y: np.ndarray, means: np.ndarray) -> str:
    """What was measured where a solve stopped: the text appended to its stop reason.

    Where the cell residual R_y concentrates (the fewest cells holding half of ||R_y||^2 and
    their bounding box), the largest viscosity against the cap and the share of that residual
    in cells at the cap, and the share of ill-posed cells (collective). The --mu-max advice is
    given only if cells at the cap hold most of the residual, the --law advice only if cells are
    ill-posed under a law that has a remedy (the paper's: --law wellposed).
    """
    comm = pb.comm
    w = np.asarray(r_y) ** 2
    total = comm.allreduce(float(w.sum()), op=MPI.SUM)
    if not total > 0:
        return ""
    top = np.sort(np.concatenate(comm.allgather(np.sort(w)[::-1][:2000])))[::-1]
    count = int(np.searchsorted(np.cumsum(top), 0.5 * total)) + 1
    mask = w >= top[min(count, top.size) - 1]
    mesh = pb.tagged.mesh
    gdim = mesh.geometry.dim
    centres = mesh.geometry.x[cell_nodes(mesh)[: w.size]].mean(axis=1)[mask, :gdim]
    lo, hi = np.empty(gdim), np.empty(gdim)
    comm.Allreduce(centres.min(axis=0, initial=np.inf), lo, op=MPI.MIN)
    comm.Allreduce(centres.max(axis=0, initial=-np.inf), hi, op=MPI.MAX)
    rigid = pb.law.rigid_viscosity
    capped = comm.allreduce(float(w[means >= rigid].sum()) if rigid else 0.0, op=MPI.SUM) / total
    mu_max = comm.allreduce(float(np.max(means, initial=0.0)), op=MPI.MAX)
    values = pb.law.indicator()
    ncells = comm.allreduce(int(values.size), op=MPI.SUM)
    ill = comm.allreduce(int(np.count_nonzero(values >= 0)), op=MPI.SUM) / ncells
    box = ", ".join(f"{a} {lo[i]:.3g}-{hi[i]:.3g} m" for i, a in enumerate("xyz"[:gdim]))
    text = (
        f"; half of ||R_y||^2 in {count} cell(s) at {box}; largest viscosity {mu_max:.3g} "
        f"kPa s (cap {pb.mu_bounds[1]:g}), {100 * capped:.0f} % of ||R_y||^2 in cells at the cap; "
        f"{100 * ill:.1f} % of the cells ill-posed"
    )
    if capped >= 0.5:
        text += ": the rigid zones dominate, a smaller --mu-max (e.g. 1000) is easier"
    remedy = pb.law.bulk.ellipticity_remedy
    if ill > 0 and remedy:
        text += f": {remedy}"
    return text
