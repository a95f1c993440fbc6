"""Code verification by manufactured solutions: the full nonlinear operator of eqs. 19 and 47.

The manufactured velocity is divergence-free with a strain rate bounded away from zero (a shear
flow plus a smooth vortex), the pressure stays above the cohesion, so eq. 19 is smooth and no
guard of :class:`~silo_dolfinx.material.Regularisation` is active. The load is the weak form of
the exact stress, L(v) = int sigma_ex : D(v) w dx, so that the exact traction acts on the free
top side (which fixes the pressure level that eq. 19 depends on) and no body force has to be
differentiated by hand. The discretisation is the solver's (Q2 velocity, reduced 2x2 volumetric
rule, DQ1 pressure tested at the reduced points: the mixed form of the penalty method), with mu
evaluated pointwise (the documented variant: the element-mean mu of eq. 52 is
a further approximation of the viscosity whose effect on the rates is not measured here).
Units: m, kPa, s.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from mpi4py import MPI

import basix.ufl
import dolfinx.fem.petsc
import ufl
from dolfinx import fem, mesh

from .forms import penalty
from .forms.kinematics import Kinematics
from .material import GrayStiles, Newtonian, Regularisation

#: Material of the manufactured solutions: friction, cohesion and m != 1 all active.
MMS_MATERIAL = GrayStiles(
    phi_deg=30.0,
    m=0.8,
    gamma=1.0,
    c=1.0,
    reg=Regularisation(dii_floor=1e-14, mu_min=1e-8, mu_max=1e8),
)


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
        newton_iterations: SNES iterations.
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


def solve_mms(
    n: int,
    kinematics: str,
    comm: MPI.Comm = MPI.COMM_WORLD,
    zeta: float = 1e12,
    material=MMS_MATERIAL,
    formulation: str = "mixed",
) -> MMSResult:
    """Solve the manufactured problem on an n x n quadrilateral mesh and measure the errors.

    Args:
        n: cells per side.
        kinematics: ``"plane"`` or ``"axisymmetric"``.
        comm: communicator.
        zeta: penalty factor (alpha = zeta mu).
        material: :class:`GrayStiles` (pointwise eq. 19) or :class:`Newtonian`.
        formulation: ``"mixed"`` (u, p) or ``"penalty"`` (u only, eq. 47; Newtonian only,
            since pointwise eq. 19 with p = -zeta mu div u would be implicit in mu).
    """
    x0, x1, y0, y1 = domain(kinematics)
    msh = mesh.create_rectangle(comm, [[x0, y0], [x1, y1]], [n, n], mesh.CellType.quadrilateral)
    kin = Kinematics(kinematics)
    x = ufl.SpatialCoordinate(msh)
    u_ex, p_ex = exact(kin, x)
    wt = kin.weight(msh)
    dxf, dxr = penalty.full_measure(msh), penalty.reduced_measure(msh)
    dx_hi = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 10})

    def strain(u):
        return kin.strain_rate(u)

    def viscosity(u, p):
        return material.viscosity(0.5 * ufl.inner(strain(u), strain(u)), p)

    def sigma_ex(v):  # the exact stress tested with v: the load of the weak form
        return 2 * viscosity(u_ex, p_ex) * ufl.inner(
            strain(u_ex), strain(v)
        ) - p_ex * kin.divergence(v)

    cell = msh.basix_cell()
    el_u = basix.ufl.element("Lagrange", cell, 2, shape=(2,))
    if formulation == "mixed":
        W = fem.functionspace(
            msh, basix.ufl.mixed_element([el_u, basix.ufl.element("DG", cell, 1)])
        )
        w = fem.Function(W)
        u, p = ufl.split(w)
        v, q = ufl.TestFunctions(W)
        mu = viscosity(u, p)
        F = (
            2 * mu * ufl.inner(strain(u), strain(v)) * wt * dxf
            - p * kin.divergence(v) * wt * dxr
            - q * (kin.divergence(u) + p / (zeta * mu)) * wt * dxr
            - sigma_ex(v) * wt * dx_hi
        )
        Wu = W.sub(0)
        V, _ = Wu.collapse()
    elif formulation == "penalty" and isinstance(material, Newtonian):
        V = fem.functionspace(msh, el_u)
        W, Wu = V, V
        w = fem.Function(V)
        u, v = w, ufl.TestFunction(V)
        mu = material.mu
        F = (
            2 * mu * ufl.inner(strain(u), strain(v)) * wt * dxf
            + zeta * mu * kin.divergence(u) * kin.divergence(v) * wt * dxr
            - sigma_ex(v) * wt * dx_hi
        )
    else:
        raise ValueError(
            f"formulation = {formulation!r} is out of range: allowed 'mixed', or "
            f"'penalty' with a Newtonian material"
        )

    # Exact velocity on the bottom and the sides; the top is free (exact traction in L).
    g = fem.Function(V)
    g.interpolate(fem.Expression(u_ex, V.element.interpolation_points))
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    facets = mesh.locate_entities_boundary(msh, tdim - 1, lambda X: X[1] < y1 - 1e-12)
    dofs = (
        fem.locate_dofs_topological((Wu, V), tdim - 1, facets)
        if W is not V
        else fem.locate_dofs_topological(V, tdim - 1, facets)
    )
    bc = fem.dirichletbc(g, dofs, Wu) if W is not V else fem.dirichletbc(g, dofs)

    # Start from the interpolated exact solution: this verifies the discretisation, not the
    # globalisation (the solvers are tested elsewhere).
    if W is V:
        w.x.array[:] = g.x.array
    else:
        _, vmap = Wu.collapse()
        w.x.array[vmap] = g.x.array
        Q, qmap = W.sub(1).collapse()
        pi = fem.Function(Q)
        pi.interpolate(fem.Expression(p_ex, Q.element.interpolation_points))
        w.x.array[qmap] = pi.x.array
    problem = dolfinx.fem.petsc.NonlinearProblem(
        F,
        w,
        bcs=[bc],
        petsc_options_prefix=f"mms_{kinematics}_{formulation}_",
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

    def norm(expr, measure=dx_hi):
        local = fem.assemble_scalar(fem.form(expr * wt * measure))
        return math.sqrt(comm.allreduce(local, op=MPI.SUM))

    if W is V:
        # eq. 46 is meaningful at the reduced points only: measure p there
        uh, ph, p_measure = w, -zeta * mu * kin.divergence(w), dxr
    else:
        uh, ph = ufl.split(w)
        p_measure = dx_hi
    e = uh - u_ex
    im = W.dofmap.index_map
    return MMSResult(
        n=n,
        h=(x1 - x0) / n,
        ndofs=im.size_global * W.dofmap.index_map_bs,
        u_l2=norm(ufl.inner(e, e)),
        u_h1=norm(ufl.inner(ufl.grad(e), ufl.grad(e))),
        p_l2=norm((ph - p_ex) ** 2, p_measure),
        newton_iterations=snes.getIterationNumber(),
        seconds=seconds,
    )


def observed_rates(results: list[MMSResult], key: str) -> list[float]:
    """log2 of the error ratio of successive levels (each halving h)."""
    e = [getattr(r, key) for r in results]
    h = [r.h for r in results]
    return [math.log(e[i] / e[i + 1]) / math.log(h[i] / h[i + 1]) for i in range(len(e) - 1)]


def richardson(values, ratio: float = 2.0) -> tuple[float, float]:
    """Richardson extrapolation from the three finest of a sequence refined by ``ratio``.

    Args:
        values: a quantity on successively refined meshes (at least three).
        ratio: refinement ratio between levels.

    Returns:
        (extrapolated value, observed order). The order is
        log(|f1 - f2| / |f2 - f3|) / log(ratio) with f3 the finest.

    Raises:
        ValueError: if fewer than three values, or the differences do not decrease
            monotonically (no asymptotic range: no order can be observed).
    """
    if len(values) < 3:
        raise ValueError(f"richardson needs >= 3 levels, got {len(values)}")
    f1, f2, f3 = (float(v) for v in values[-3:])
    d1, d2 = f2 - f1, f3 - f2
    if d2 == 0.0:
        return f3, math.inf
    if d1 == 0.0 or d1 * d2 < 0 or abs(d2) >= abs(d1):
        raise ValueError(
            f"no asymptotic convergence in {values[-3:]}: differences {d1:.3g}, {d2:.3g}"
        )
    order = math.log(abs(d1 / d2)) / math.log(ratio)
    return f3 + d2 / (ratio**order - 1.0), order


__all__ = ["MMSResult", "MMS_MATERIAL", "observed_rates", "richardson", "solve_mms"]
