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
from .exact_solutions import SOLUTIONS, domain, exact

#: Material of the manufactured solutions: friction, cohesion and m != 1 all active.
MMS_MATERIAL = GrayStiles(
    phi=30.0,
    m=0.8,
    gamma=1.0,
    c=1.0,
    reg=Regularisation(dii_floor=1e-14, mu_min=1e-8, mu_max=1e8),
)
#: Penalty of the 3D cube: at 1e12 the 3D system's conditioning leaves a residual noise of 1e-7
#: that stalls Newton (docs/solver_research.md); the penalty error is ~1/zeta.
ZETA_3D = 1e8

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


def mms_mesh(n: int, kinematics: str, comm: MPI.Comm) -> TaggedMesh:
    """The unit square of n x n cells (3D: n^3 hexahedra), exact data on bottom and sides.

    The groups are the solver's: ``outlet`` = bottom and sides.

    ``top`` is free (the exact traction is in the load); ``axis`` and ``wall`` are empty.
    """
    x0, x1, y0, y1 = domain(kinematics)
    if kinematics == "3d":
        box = [[x0, y0, y0], [x1, y1, y1]]
        msh = mesh.create_box(comm, box, [n, n, n], mesh.CellType.hexahedron)
    else:
        box = [[x0, y0], [x1, y1]]
        msh = mesh.create_rectangle(comm, box, [n, n], mesh.CellType.quadrilateral)
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    cells = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
    facets = mesh.exterior_facet_indices(msh.topology)
    mid = mesh.compute_midpoints(msh, tdim - 1, facets)
    tags = np.where(mid[:, tdim - 1] > y1 - 1e-12, 2, 1).astype(np.int32)
    cell_tags = mesh.meshtags(msh, tdim, cells, np.ones_like(cells))
    facet_tags = mesh.meshtags(msh, tdim - 1, facets, tags)
    f = tdim - 1
    groups = {"bulk": (tdim, 1), "outlet": (f, 1), "top": (f, 2), "axis": (f, 3), "wall": (f, 4)}
    return TaggedMesh(msh, cell_tags, facet_tags, groups)


def solve_mms(
    n: int,
    kinematics: str,
    comm: MPI.Comm = MPI.COMM_WORLD,
    zeta: float = 1e12,
    material=MMS_MATERIAL,
    formulation: str = "mixed",
    viscosity: str = "arithmetic",
    density: float | None = None,
    solution: str = "manufactured",
    pressure_element: str = "dq1",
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
        density: with inertia (the solver's convective term, mixed form), the density in
            kg/m^3; None: without.
        solution: one of :data:`SOLUTIONS`.
        pressure_element: the mixed form's pressure, ``"dq1"`` or ``"p1"`` (P1disc).
    """
    _check_choices(solution, viscosity, formulation, material)
    if kinematics == "3d" and (solution == "stagnation" or formulation != "mixed"):
        raise ValueError("in 3D the manufactured and Kovasznay solutions in the mixed form only")
    tagged = mms_mesh(n, kinematics, comm)
    msh = tagged.mesh
    kin = Kinematics(kinematics)
    x = ufl.SpatialCoordinate(msh)
    rho = None if density is None else density / 1000.0  # kPa s^2 / m^2
    u_ex, p_ex = exact(kin, x, solution=solution, rho=rho or 0.0)
    dx_hi = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 10})

    def law(u, p):
        return material.viscosity(kin.second_invariant(u), p, kinematics=kinematics)

    def load(v):  # the exact stress (and inertia) tested with v: the solver's own terms
        if solution != "manufactured":  # no body force: only the traction on the free top
            return _top_traction(tagged, kin, u_ex, p_ex, law(u_ex, p_ex), v)
        form = terms.viscous(kin, u_ex, v, law(u_ex, p_ex), dx_hi)
        form += terms.pressure(kin, p_ex, v, dx_hi)
        return form if rho is None else form + terms.inertia(kin, rho, u_ex, v, dx_hi)

    V = fem.functionspace(msh, ("Lagrange", 2, (msh.geometry.dim,)))
    exact_u = fem.Expression(u_ex, V.element.interpolation_points)
    if formulation == "mixed":
        scene = mms_scene(
            kinematics,
            _numerics(zeta, viscosity, pressure_element),
            exact_u,
            material,
            density,
        )
        pb = MixedProblem(tagged, scene, load=load)
        tic = time.perf_counter()
        if viscosity == "pointwise":
            record = solve_pointwise(pb, scene.numerics)
        else:
            record = solve_newton(pb, 1.0, rtol=1e-10 if kinematics == "3d" else 1e-11)
        seconds = time.perf_counter() - tic
        if not record.converged:
            raise RuntimeError(f"manufactured solution n = {n}: {record.reason}")
        uh, ph = ufl.split(pb.w)
        return _errors(
            n, tagged, kin, uh, ph, u_ex, p_ex, pb.ndofs_total, record.iterations, seconds, dx_hi
        )
    return _solve_with_snes(n, tagged, kin, V, exact_u, u_ex, p_ex, zeta, material, load, dx_hi)


def mms_scene(kinematics: str, numerics: Numerics, outlet, material=MMS_MATERIAL, density=None):
    """The scene of the manufactured problem: the velocity ``outlet`` on all but the top.

    Args:
        kinematics: ``"plane"``, ``"axisymmetric"`` or ``"3d"``.
        numerics: the solver's numerics.
        outlet: the prescribed velocity (an Expression or a callable of x), m/s.
        material: the law.
        density: kg/m^3 with inertia; None: without.
    """
    return Scene(
        "mms",
        kinematics,
        ChannelGeometry(width=1.0, height=1.0),
        material,
        numerics=numerics,
        prescribed={"outlet": outlet},
        density=density or 1.0,
        inertia=density is not None,
    )


def _check_choices(solution: str, viscosity: str, formulation: str, material) -> None:
    """Raise ValueError for a solution, viscosity or formulation out of range."""
    if solution not in SOLUTIONS:
        raise ValueError(f"solution = {solution!r} is out of range: allowed {SOLUTIONS}")
    if viscosity not in VISCOSITIES:
        raise ValueError(f"viscosity = {viscosity!r} is out of range: allowed {VISCOSITIES}")
    if formulation not in ("mixed", "penalty") or (
        formulation == "penalty" and not isinstance(material, Newtonian)
    ):
        raise ValueError(
            f"formulation = {formulation!r} is out of range: allowed 'mixed', or "
            f"'penalty' with a Newtonian material"
        )


def _numerics(zeta: float, viscosity: str, pressure_element: str = "dq1") -> Numerics:
    """The solver's numerics for a viscosity of :data:`VISCOSITIES`."""
    pointwise = viscosity == "pointwise"
    return Numerics(
        pressure_element=pressure_element,
        zeta=zeta,
        mu0=1.0,
        cell_mean="geometric" if pointwise else viscosity,
        viscosity="pointwise" if pointwise else "cell",
        rtol=1e-11,
    )


def _top_traction(tagged: TaggedMesh, kin: Kinematics, u, p, mu, v) -> ufl.Form:
    """Int_top (sigma n) . v w ds with the exact in-plane stress sigma = -p I + 2 mu D(u).

    For an exact solution of the balance without body force this is the whole load: it does not
    use the solver's terms, so a wrong term (viscous, pressure or inertia) fails the test.
    """
    msh = tagged.mesh
    d, dim = kin.strain_rate(u), msh.geometry.dim
    plane = ufl.as_matrix([[d[i, j] for j in range(dim)] for i in range(dim)])
    sigma = -p * ufl.Identity(dim) + 2 * mu * plane
    top = tagged.groups["top"][1]
    ds = ufl.Measure(
        "ds", domain=msh, subdomain_data=tagged.facet_tags, metadata={"quadrature_degree": 10}
    )
    n = ufl.FacetNormal(msh)
    return ufl.inner(sigma * n, v) * kin.weight(msh) * ds(top)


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


__all__ = ["MMSResult", "MMS_MATERIAL", "SOLUTIONS", "VISCOSITIES", "ZETA_3D", "solve_mms"]
