"""Code verification by manufactured solutions: the solver's own forms, law and eq. 52.

The manufactured velocity is divergence-free with a strain rate bounded away from zero (a shear
flow plus a smooth vortex), the pressure stays above the cohesion, so the law is smooth and no
guard of :class:`~silo_dolfinx.material.Regularisation` is active. The load is the weak form of
the exact stress, L(v) = int sigma_ex : D(v) w dx, so that the exact traction acts on the free
top side (which fixes the pressure level that eq. 19 depends on) and no body force has to be
differentiated by hand.

The scheme users run is solved by the solver itself:
:class:`~silo_dolfinx.mixed_problem.MixedProblem` (the residual of
:mod:`silo_dolfinx.forms.mixed`, the boundary conditions of :mod:`silo_dolfinx.boundary`, the
DG0 viscosity of eq. 52 from :class:`~silo_dolfinx.cell_law.CellLaw`) and
:func:`~silo_dolfinx.newton.solve_newton`, with the manufactured load in place of gravity.
The DG0 viscosity is an O(h) approximation of mu, so the expected orders are u L2 2, u H1 1.
The ``pointwise`` variant evaluates the law at the quadrature points instead: the solver's
``--viscosity pointwise`` option (:mod:`silo_dolfinx.pointwise`, started from the cell-mean
solution): expected u L2 3, u H1 2. The load is built from the solver's own named terms
(:mod:`silo_dolfinx.forms.terms`) evaluated at the exact solution.
Units: m, kPa, s.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from mpi4py import MPI

import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import fem, mesh

from ..boundary import velocity_bcs
from ..forms import penalty, terms
from ..forms.kinematics import Kinematics
from ..materials import GrayStiles, Newtonian, Regularisation
from ..meshes import ChannelGeometry
from ..meshes.groups import TaggedMesh
from ..mixed_problem import MixedProblem
from ..newton import solve_newton
from ..pointwise import solve_pointwise
from ..scene import Numerics, Scene

#: Material of the manufactured solutions: friction, cohesion and m != 1 all active.
MMS_MATERIAL = GrayStiles(
    phi=30.0,
    m=0.8,
    gamma=1.0,
    c=1.0,
    reg=Regularisation(dii_floor=1e-14, mu_min=1e-8, mu_max=1e8),
)
#: The viscosity of a cell: the solver's cell means (eq. 52 arithmetic, or geometric), or the
#: law at the quadrature points.
VISCOSITIES = ("arithmetic", "geometric", "pointwise")


@dataclass
class MMSResult:
    """Errors of one manufactured-solution solve.

    Attributes:
        n: cells per side.
        h: cell size, m.
        ndofs: global (u, p) degrees of freedom.
        u_l2: ||u - u_ex||_L2.
        u_h1: |u - u_ex|_H1.
        p_l2: ||p - p_ex||_L2 (penalty form: the discrete L2 norm at the reduced points).
        newton_iterations: nonlinear iterations.
        seconds: solve time, s.
    """

    n: int
    h: float
    ndofs: int
    u_l2: float
    u_h1: float
    p_l2: float
    newton_iterations: int
    seconds: float


def domain(kinematics: str) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1): the unit square, shifted to r in [0.5, 1.5] when axisymmetric."""
    return (0.5, 1.5, 0.0, 1.0) if kinematics == "axisymmetric" else (0.0, 1.0, 0.0, 1.0)


def exact(kin: Kinematics, x, amplitude: float = 0.15):
    """Exact velocity and pressure (UFL) on the domain of ``kin``."""
    if kin.axisymmetric:
        r, z = x[0], x[1]
        psi = -(r**3) / 3 + amplitude * r * ufl.sin(ufl.pi * (r - 0.5)) * ufl.sin(ufl.pi * z)
        u = ufl.as_vector([psi.dx(1) / r, -psi.dx(0) / r])  # div u = 0 in (r, z)
    else:
        psi = 0.5 * x[1] ** 2 + amplitude * ufl.sin(ufl.pi * x[0]) * ufl.sin(ufl.pi * x[1])
        u = ufl.as_vector([psi.dx(1), -psi.dx(0)])
    p = 3.0 + x[0] * x[1]
    return u, p


def mms_mesh(n: int, kinematics: str, comm: MPI.Comm) -> TaggedMesh:
    """The n x n square with the solver's groups: ``outlet`` = bottom and sides (exact data).

    ``top`` is free (the exact traction is in the load); ``axis`` and ``wall`` are empty.
    """
    x0, x1, y0, y1 = domain(kinematics)
    msh = mesh.create_rectangle(comm, [[x0, y0], [x1, y1]], [n, n], mesh.CellType.quadrilateral)
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    cells = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
    facets = mesh.exterior_facet_indices(msh.topology)
    mid = mesh.compute_midpoints(msh, tdim - 1, facets)
    tags = np.where(mid[:, 1] > y1 - 1e-12, 2, 1).astype(np.int32)
    cell_tags = mesh.meshtags(msh, tdim, cells, np.ones_like(cells))
    facet_tags = mesh.meshtags(msh, tdim - 1, facets, tags)
    groups = {"bulk": (2, 1), "outlet": (1, 1), "top": (1, 2), "axis": (1, 3), "wall": (1, 4)}
    return TaggedMesh(msh, cell_tags, facet_tags, groups)


def solve_mms(
    n: int,
    kinematics: str,
    comm: MPI.Comm = MPI.COMM_WORLD,
    zeta: float = 1e12,
    material=MMS_MATERIAL,
    formulation: str = "mixed",
    viscosity: str = "arithmetic",
) -> MMSResult:
    """Solve the manufactured problem on an n x n quadrilateral mesh and measure the errors.

    Args:
        n: cells per side.
        kinematics: ``"plane"`` or ``"axisymmetric"``.
        comm: communicator.
        zeta: penalty factor (alpha = zeta mu).
        material: :class:`GrayStiles` or :class:`Newtonian`.
        formulation: ``"mixed"`` (u, p) or ``"penalty"`` (u only, eq. 47; Newtonian only,
            since the law with p = -zeta mu div u would be implicit in mu).
        viscosity: one of :data:`VISCOSITIES` (mixed form): ``arithmetic`` and ``geometric``
            run the solver itself with that cell mean; ``pointwise`` the law at the points.
    """
    if viscosity not in VISCOSITIES:
        raise ValueError(f"viscosity = {viscosity!r} is out of range: allowed {VISCOSITIES}")
    if formulation not in ("mixed", "penalty") or (
        formulation == "penalty" and not isinstance(material, Newtonian)
    ):
        raise ValueError(
            f"formulation = {formulation!r} is out of range: allowed 'mixed', or "
            f"'penalty' with a Newtonian material"
        )
    tagged = mms_mesh(n, kinematics, comm)
    msh = tagged.mesh
    kin = Kinematics(kinematics)
    x = ufl.SpatialCoordinate(msh)
    u_ex, p_ex = exact(kin, x)
    dx_hi = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 10})

    def law(u, p):
        return material.viscosity(kin.second_invariant(u), p, kinematics=kinematics)

    def load(v):  # the exact stress tested with v: the solver's own terms, exact data
        return terms.viscous(kin, u_ex, v, law(u_ex, p_ex), dx_hi) + terms.pressure(
            kin, p_ex, v, dx_hi
        )

    V = fem.functionspace(msh, ("Lagrange", 2, (2,)))
    exact_u = fem.Expression(u_ex, V.element.interpolation_points)
    if formulation == "mixed":
        pointwise = viscosity == "pointwise"
        numerics = Numerics(
            zeta=zeta,
            mu0=1.0,
            cell_mean="geometric" if pointwise else viscosity,
            viscosity="pointwise" if pointwise else "cell",
            rtol=1e-11,
        )
        scene = Scene(
            "mms",
            kinematics,
            ChannelGeometry(width=1.0, height=1.0),
            material,
            numerics=numerics,
            prescribed={"outlet": exact_u},
        )
        pb = MixedProblem(tagged, scene, load=load)
        tic = time.perf_counter()
        if pointwise:
            record = solve_pointwise(pb, numerics)
        else:
            record = solve_newton(pb, 1.0, rtol=1e-11)
        seconds = time.perf_counter() - tic
        if not record.converged:
            raise RuntimeError(f"manufactured solution n = {n}: {record.reason}")
        uh, ph = ufl.split(pb.w)
        return _errors(
            n, tagged, kin, uh, ph, u_ex, p_ex, pb.ndofs_total, record.iterations, seconds, dx_hi
        )
    return _solve_with_snes(n, tagged, kin, V, exact_u, u_ex, p_ex, zeta, material, load, dx_hi)


def _solve_with_snes(
    n, tagged, kin, V, exact_u, u_ex, p_ex, zeta, material, load, dx_hi
) -> MMSResult:
    """The Newtonian penalty form (eq. 47, u only) by PETSc SNES, from the exact solution."""
    msh = tagged.mesh
    scene = Scene("mms", kin.kind, ChannelGeometry(), material, prescribed={"outlet": exact_u})
    w = fem.Function(V)
    v = ufl.TestFunction(V)
    mu = material.mu
    F = penalty.bilinear_form(kin, w, v, mu, zeta * mu) - load(v)
    w.interpolate(exact_u)
    problem = dolfinx.fem.petsc.NonlinearProblem(
        F,
        w,
        bcs=velocity_bcs(tagged, scene, V),
        petsc_options_prefix=f"mms_{kin.kind}_penalty_",
        petsc_options={
            "snes_type": "newtonls",
            "snes_linesearch_type": "bt",
            "snes_rtol": 1e-12,
            "snes_atol": 1e-13,
            "snes_max_it": 30,
            "ksp_type": "preonly",
            "pc_type": "lu",
            "pc_factor_mat_solver_type": "mumps",
        },
    )
    tic = time.perf_counter()
    problem.solve()
    seconds = time.perf_counter() - tic
    snes = problem.solver
    if snes.getConvergedReason() <= 0:
        raise RuntimeError(
            f"manufactured solution n = {n}: SNES did not converge "
            f"(reason {snes.getConvergedReason()})"
        )
    ph = -zeta * mu * kin.divergence(w)  # eq. 46: meaningful at the reduced points only
    ndofs = V.dofmap.index_map.size_global * V.dofmap.index_map_bs
    return _errors(
        n,
        tagged,
        kin,
        w,
        ph,
        u_ex,
        p_ex,
        ndofs,
        snes.getIterationNumber(),
        seconds,
        dx_hi,
        terms.reduced_measure(msh),
    )


def _errors(
    n, tagged, kin, uh, ph, u_ex, p_ex, ndofs, iterations, seconds, dx_hi, p_measure=None
) -> MMSResult:
    msh = tagged.mesh
    wt = kin.weight(msh)

    def norm(expr, measure=dx_hi):
        local = fem.assemble_scalar(fem.form(expr * wt * measure))
        return math.sqrt(msh.comm.allreduce(local, op=MPI.SUM))

    x0, x1, _, _ = domain(kin.kind)
    e = uh - u_ex
    return MMSResult(
        n=n,
        h=(x1 - x0) / n,
        ndofs=ndofs,
        u_l2=norm(ufl.inner(e, e)),
        u_h1=norm(ufl.inner(ufl.grad(e), ufl.grad(e))),
        p_l2=norm((ph - p_ex) ** 2, p_measure or dx_hi),
        newton_iterations=iterations,
        seconds=seconds,
    )


__all__ = ["MMSResult", "MMS_MATERIAL", "VISCOSITIES", "solve_mms"]
