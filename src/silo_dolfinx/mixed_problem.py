"""The solver's discrete problem: Q2 velocity x DQ1 pressure, DG0 viscosity, exact linearisation.

The weak form is the mixed form of the penalty method (:mod:`silo_dolfinx.forms.mixed`): the
same discrete solution as eq. 47, with zeta entering only through 1/zeta, so zeta = 1e10 costs
no accuracy (the penalty matrix has entries zeta mu_e / (2 mu) ~ 1e13 times the viscous ones).

The viscosity is the DG0 element mean of eq. 19 at the reduced points (eq. 52), with the mixed
pressure. For a nonlinear solver the problem also provides the two sparse matrices of the exact
linearisation of the fixed point mu = M(S(mu)), S the (u, p) solution at frozen mu:
C = dF/dmu (one column per cell) and H = dM/dw (one row per cell), applied through the methods
of the :class:`~silo_dolfinx.protocols.NewtonProblem` contract. Units: m, kPa, s.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from mpi4py import MPI
from petsc4py import PETSc

import basix.ufl
import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import fem

from . import field_split, frozen
from .boundary import apply_lifting, coulomb_wall, velocity_bcs
from .cell_law import CellLaw, CellMean
from .forms import mixed, terms
from .forms.kinematics import Kinematics
from .linear_solver import LinearSolver, axpy_structure, solver_options
from .meshes.groups import TaggedMesh
from .scene import Scene
from .spaces import pressure_element, velocity_space
from .timing import PhaseTimes


class MixedProblem:
    """Q2 velocity x DQ1 pressure problem with a DG0 viscosity and its exact linearisation.

    A :class:`~silo_dolfinx.protocols.NewtonProblem`, and a
    :class:`~silo_dolfinx.protocols.SolvedProblem` once :meth:`finalise_fields` has run.

    Args:
        tagged: the mesh with its named groups.
        scene: the validated scene.
        reuse: keep one matrix and one factorisation object for the whole solve (the symbolic
            factorisation is done once). ``False`` is the plain path, kept to check the fast
            one: a new matrix and linear solver for every linear solve.
        load: v -> L(v), the load form (kPa m^2); None: the body force (0, -rho g) of the
            scene. The manufactured-solution study passes the weak form of its exact stress.
    """

    def __init__(
        self,
        tagged: TaggedMesh,
        scene: Scene,
        reuse: bool = True,
        load: Callable[[ufl.Argument], ufl.Form] | None = None,
    ):
        tagged.require(cells=scene.cell_groups, facets=scene.facet_groups)
        self.tagged, self.scene, self.reuse = tagged, scene, reuse
        self.times = PhaseTimes()
        mesh = tagged.mesh
        self.comm: MPI.Comm = mesh.comm
        self.kin = Kinematics(scene.kinematics)
        self.kin.check_mesh(tagged.mesh)
        tdim = mesh.topology.dim
        mesh.topology.create_connectivity(tdim - 1, tdim)

        # Spaces: W = Q2 velocity x DQ1 pressure; DG0 viscosity; Q2 and DG0 fields for output.
        cell, gdim = mesh.basix_cell(), mesh.geometry.dim
        self.gdim = gdim
        el_u = basix.ufl.element("Lagrange", cell, 2, shape=(gdim,))
        el_p = pressure_element(cell, scene.pressure_element)
        self.W = W = fem.functionspace(mesh, basix.ufl.mixed_element([el_u, el_p]))
        self.V, self._v_to_w = velocity_space(W, el_u)
        self._collapsed = {0: (self.V, self._v_to_w)}
        Q = fem.functionspace(mesh, ("DG", 0))
        self.w = fem.Function(W, name="state")
        self.u = fem.Function(self.V, name="velocity")
        self.mu = fem.Function(Q, name="viscosity")
        self.p = fem.Function(Q, name="pressure")

        # Boundary conditions on the velocity block (the pressure is discontinuous and free).
        self.bcs = velocity_bcs(tagged, scene, W.sub(0))

        # Forms, eq. 52 (the law at the reduced points) and the linear algebra, created once.
        num_local = mesh.topology.index_map(tdim).size_local
        self._dof_of_cell = Q.dofmap.list[:num_local, 0]
        self._build_forms(load)
        self._build_linear_algebra()
        self.load_norm = self._load_norm()
        #: GMRES iterations of the last exact Newton step on a kept factorisation (0: factorised).
        self.krylov_iterations = 0

    def _build_forms(self, load) -> None:
        """The residual F(w; mu), its Jacobian dF/dw, the cell law and the derivatives C, H.

        F is the mixed residual of :mod:`silo_dolfinx.forms.mixed`, with the convective term
        rho (u . grad) u when the scene asks for inertia; it is linear in w at frozen mu only
        without it. Eq. 52 at the reduced points (CellLaw): one DG0-tested form gives the cell
        means and, by its derivative, H = dM/dw. The pressure output is the mean of p there.
        """
        mesh, scene, kin, num = self.tagged.mesh, self.scene, self.kin, self.scene.numerics
        u, p = ufl.split(self.w)
        v, q = ufl.TestFunctions(self.W)
        gravity = fem.Constant(mesh, scene.body_force(mesh.geometry.dim))
        self.zeta = fem.Constant(mesh, float(num.zeta)) if math.isfinite(num.zeta) else math.inf
        self.mu_s = fem.Constant(mesh, float(num.mu0))
        #: rho in kPa s^2 / m^2 of the convective term (None without inertia).
        self.inertia = fem.Constant(mesh, scene.density / 1000.0) if scene.inertia else None
        self.load_ufl = terms.body_force(kin, v, gravity) if load is None else load(v)
        if scene.top_pressure > 0:  # a surcharge on the free top (none: no term)
            ds = ufl.Measure("ds", domain=mesh, subdomain_data=self.tagged.facet_tags)
            top = fem.Constant(mesh, float(scene.top_pressure))
            self.load_ufl += terms.surcharge(kin, v, top, ds(self.tagged.groups["top"][1]))
        #: Coulomb wall: (mu_w, slip velocity, penalty, wall measure); None: no-slip wall.
        self._slip = coulomb_wall(self.tagged, scene)
        #: F is nonlinear in w at frozen mu: with inertia, or with the Coulomb wall.
        self.state_nonlinear = self.inertia is not None or self._slip is not None
        F = self.residual_form(self.mu)
        #: The viscosity in the stress, kPa s: the DG0 field here (the law at the points with
        #: the pointwise option, :mod:`silo_dolfinx.pointwise`).
        self.viscosity_ufl = self.mu
        dw = ufl.TrialFunction(self.W)
        self.F = fem.form(F)
        self.J = fem.form(ufl.derivative(F, self.w, dw))
        Q = self.mu.function_space
        self._pressure = CellMean(Q, [(None, p)])
        self.law = CellLaw(self.tagged, scene, kin.strain_rate(u), p, Q)
        self.mu_bounds = self.law.bounds
        self.nonlinear = self.law.nonlinear
        if self.nonlinear:
            self.dF_dmu = fem.form(ufl.derivative(F, self.mu, ufl.TrialFunction(Q)))
            self.dM_dw = fem.form(ufl.derivative(self.law.mean_form, self.w, dw))

    def collapsed(self, i: int) -> tuple[fem.FunctionSpace, np.ndarray]:
        """W.sub(i) collapsed, with its dofs in W (0: velocity, 1: pressure; made once)."""
        if i not in self._collapsed:
            self._collapsed[i] = self.W.sub(i).collapse()
        return self._collapsed[i]

    @property
    def velocity_dofs(self) -> np.ndarray:
        """The local indices of the velocity components in the state w."""
        return self._v_to_w

    @property
    def slip_constant(self) -> fem.Constant | None:
        """The Coulomb wall's slip velocity as a compiled Constant, m/s (None: no-slip wall)."""
        return None if self._slip is None else self._slip[1]

    def residual_form(self, mu) -> ufl.Form:
        """The mixed residual of the state at viscosity ``mu`` (the DG0 field, or the law)."""
        u, p = ufl.split(self.w)
        v, q = ufl.TestFunctions(self.W)
        form = mixed.residual(
            self.kin, u, p, v, q, mu, self.zeta, self.mu_s, self.load_ufl, self.inertia
        )
        if self._slip is not None:
            form += terms.coulomb_slip(self.kin, u, p, v, mu, *self._slip)
        return form

    def _build_linear_algebra(self) -> None:
        """Matrix, vectors and linear solver (MUMPS LU by default), created once.

        A field split gets the velocity/pressure index sets (:func:`field_split.split_fields`)
        and, with an ``a11`` Schur preconditioner, its Pmat (:func:`field_split.schur_pmat_form`).
        """
        W = self.W
        self.R = dolfinx.fem.petsc.create_vector(W)
        #: The last (u, p) Newton step dx, x <- x - dx (work vector of the frozen solve).
        self.step = self.R.duplicate()
        self._lifting = self.R.duplicate()  # work vector of boundary.apply_lifting
        self._fields = self._P_form = None
        options = self.scene.numerics.petsc_options
        if options.get("pc_type") == "fieldsplit":
            self._fields = field_split.split_fields(W, self.V, self._v_to_w, self.kin.axisymmetric)
            self._P_form = field_split.schur_pmat_form(
                W, self.kin, self.mu, self.zeta, self.mu_s, options
            )
        self.A = self.P = self.linear = None
        self._new_linear_solver()
        # Work matrices of shifted_solve, made on first use (their pattern is that of C H).
        self._Hs = self._CH = self._scale = self._means = None
        self._same = None  # C H's pattern against A's, decided on first use
        if self.nonlinear:
            self.C = dolfinx.fem.petsc.create_matrix(self.dF_dmu)
            self.H = dolfinx.fem.petsc.create_matrix(self.dM_dw)

    def _new_linear_solver(self) -> None:
        """Create the matrices and the linear solver (once, or per solve on the plain path)."""
        for obj in (self.linear, self.A, self.P):
            if obj is not None:
                obj.destroy()
        self.A = dolfinx.fem.petsc.create_matrix(self.J)
        self.P = dolfinx.fem.petsc.create_matrix(self._P_form) if self._P_form else None
        num = self.scene.numerics
        options = solver_options(
            num.factorisation, self.gdim, self.tagged.num_cells, num.petsc_options
        )
        self.linear = LinearSolver(self.comm, self.A, options, P=self.P, fields=self._fields)

    # -- the Newton contract (silo_dolfinx.protocols.NewtonProblem) -----------------------------

    def state_vector(self) -> PETSc.Vec:
        """A new vector of the (u, p) state's layout."""
        return self.R.duplicate()

    def state_copy(self, x: PETSc.Vec) -> None:
        """X <- the current state w."""
        self.w.x.petsc_vec.copy(x)

    def cell_vector(self) -> PETSc.Vec:
        """A new vector of the cell viscosities' layout."""
        return self.mu.x.petsc_vec.duplicate()

    def apply_dF_dmu(self, dmu: PETSc.Vec, out: PETSc.Vec) -> None:
        """Out <- C dmu, C = dF/dmu at the last :meth:`linearise`."""
        self.C.mult(dmu, out)

    def apply_dM_dw(self, dw: PETSc.Vec, out: PETSc.Vec) -> None:
        """Out <- H dw, H = dM/dw at the last :meth:`linearise`."""
        self.H.mult(dw, out)

    def back_solve(self, rhs: PETSc.Vec, out: PETSc.Vec) -> None:
        """Out <- J^-1 rhs with the factorisation of the last solve (no new factorisation)."""
        self.linear.ksp.solve(rhs, out)

    def assemble_operators(self) -> None:
        """A <- dF/dw at the current mu (the Picard matrix), and P if an iterative solver."""
        if not self.reuse:
            self._new_linear_solver()
        with self.times("assembly"):
            for mat, form in ((self.A, self.J), (self.P, self._P_form)):
                if mat is not None:
                    mat.zeroEntries()
                    dolfinx.fem.petsc.assemble_matrix(mat, form, bcs=self.bcs)
                    mat.assemble()

    # -- sizes and fields ----------------------------------------------------------------------

    @property
    def ndofs(self) -> int:
        """Global number of velocity degrees of freedom."""
        return self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs

    @property
    def ndofs_total(self) -> int:
        """Global number of (u, p) degrees of freedom."""
        return self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs

    def _load_norm(self) -> float:
        """||f||, the Dirichlet rows left out: -F of the new problem's zero state (w = 0).

        Every term of F but the load vanishes at (u, p) = 0, the convective and the Coulomb
        wall's too, so no form of its own is compiled (one module less per scene). The
        viscosity is 1 meanwhile (0 / 0 in the continuity row otherwise), then 0 again.
        """
        self.mu.x.array[:] = 1.0
        vec = dolfinx.fem.petsc.create_vector(self.W)
        with vec.localForm() as loc:
            loc.set(0.0)
        dolfinx.fem.petsc.assemble_vector(vec, self.F)
        vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        dolfinx.fem.petsc.set_bc(vec, self.bcs, alpha=0.0)
        norm = vec.norm()
        vec.destroy()
        self.mu.x.array[:] = 0.0
        return norm if norm > 0 else 1.0

    def set_state(self, x: PETSc.Vec) -> None:
        """Copy a solver vector into the state w (with ghost update)."""
        x.copy(self.w.x.petsc_vec)
        self.w.x.scatter_forward()

    def set_viscosity(self, values) -> None:
        """Set the DG0 viscosity (kPa s) from a number or an array of owned cell values."""
        self.mu.x.array[self._dof_of_cell] = values
        self.mu.x.scatter_forward()

    def cell_viscosities(self) -> np.ndarray:
        """The current DG0 viscosity of the owned cells, kPa s (a copy)."""
        return self.mu.x.array[self._dof_of_cell].copy()

    def viscosity_means(self) -> np.ndarray:
        """M(w): eq. 52, the mean of the law at the reduced points of each owned cell, kPa s."""
        with self.times("viscosity"):
            return self.law.means()

    def finalise_fields(self) -> None:
        """Fill the output fields u (Q2), p (DG0 mean at the reduced points) and mu = M(w)."""
        self.u.x.array[:] = self.w.x.array[self._v_to_w]
        self.u.x.scatter_forward()
        self._pressure.update(self.p)
        self.set_viscosity(self.viscosity_means())

    # -- residual, Picard solve and linearisation ------------------------------------------------

    def assemble_residual(self, x: PETSc.Vec, F: PETSc.Vec) -> None:
        """F(x; mu) at the current mu; Dirichlet rows hold x - g."""
        self.set_state(x)
        with self.times("residual"):
            with F.localForm() as loc:
                loc.set(0.0)
            dolfinx.fem.petsc.assemble_vector(F, self.F)
            # x0 must hold current ghost values: the state w has them (set_state scatters),
            # a solver vector after an update does not.
            state = self.w.x.petsc_vec
            apply_lifting(F, self.J, self.bcs, self._lifting, x0=state, alpha=-1.0)
            F.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            dolfinx.fem.petsc.set_bc(F, self.bcs, state, -1.0)

    def true_residual(self, x: PETSc.Vec) -> float:
        """||F(x; M(x))|| / ||f||: the residual with the consistent viscosity (mu restored)."""
        mu = self.cell_viscosities()
        self.set_state(x)
        self.set_viscosity(self.viscosity_means())
        self.assemble_residual(x, self.R)
        self.set_viscosity(mu)
        return self.R.norm() / self.load_norm

    def solve_frozen(self, x: PETSc.Vec, rtol: float = 1e-10) -> int:
        """X <- S(mu): the (u, p) solution at the current mu (:func:`frozen.solve_frozen`)."""
        return frozen.solve_frozen(self, x, rtol)

    def linearise(self, means: np.ndarray | None = None) -> None:
        """Assemble C = dF/dmu and H = dM/dw at the current state and mu.

        ``means`` is M(w) at the current state if the caller has it (else it is evaluated): the
        geometric cell mean needs it to scale H.
        """
        with self.times("assembly"):
            for mat, form in ((self.C, self.dF_dmu), (self.H, self.dM_dw)):
                mat.zeroEntries()
                dolfinx.fem.petsc.assemble_matrix(mat, form, bcs=self.bcs)
                mat.assemble()
            if self.law.geometric:  # M = exp(mean log mu): dM/dw = M d(mean log mu)/dw
                if self._means is None:
                    self._means = self.mu.x.petsc_vec.duplicate()
                self._means.array[self._dof_of_cell] = self.law.means() if means is None else means
                self.H.diagonalScale(L=self._means)

    def _add_coupling(self, d: np.ndarray | None = None) -> None:
        """A <- A + C diag(d) H (None: d = 1); C H has A's sparsity pattern."""
        with self.times("assembly"):
            H = self.H
            if d is not None:
                H = self._Hs = self.H.copy(result=self._Hs)
                if self._scale is None:
                    self._scale = self.mu.x.petsc_vec.duplicate()
                self._scale.array[:] = d
                H.diagonalScale(L=self._scale)
            self._CH = self.C.matMult(H, result=self._CH)
            if self._same is None:
                self._same = axpy_structure(self.A, self._CH)
            self.A.axpy(1.0, self._CH, structure=self._same)
            self.A.stateIncrease()  # else the Picard factorisation is reused (axpy_structure)

    def shifted_solve(self, rhs: PETSc.Vec, out: PETSc.Vec, d: np.ndarray | None = None) -> None:
        """Out <- (J + C diag(d) H)^-1 rhs, J the assembled Picard matrix (one factorisation).

        Needs J assembled (:meth:`solve_frozen`) and C, H (:meth:`linearise`) at the current
        state. ``d`` holds one owned value per cell (None: d = 1, the exact Newton matrix).
        C H has J's sparsity pattern, so the factorisation is only refreshed.
        """
        self._add_coupling(d)
        with self.times("solve"):
            self.linear.solve(rhs, out)

    def assemble_jacobian(self, x: PETSc.Vec) -> PETSc.Mat:
        """The exact Jacobian dF/dw + C H of F(w; M(w)) at state x, assembled into ``A``.

        Sets mu = M(x). Dirichlet rows are identity rows. The matrix is the problem's own (the
        next assembly overwrites it).
        """
        self.set_state(x)
        means = self.viscosity_means()
        self.set_viscosity(means)
        self.assemble_operators()
        if self.nonlinear:
            self.linearise(means)
            self._add_coupling()
        return self.A

    def newton_step(self, x: PETSc.Vec) -> None:
        """One exact Newton step on F(w; M(w)) = 0 in (u, p) (in place, one factorisation).

        The Jacobian is dF/dw at mu = M(w) plus C H, the viscosity's dependence on (u, p).
        With ``NewtonOptions.reuse_factorisation`` the step is solved by GMRES on the last
        factorisation (:meth:`LinearSolver.solve_reusing`; its iterations in
        ``krylov_iterations``, 0 when it factorised).
        """
        self.assemble_jacobian(x)
        self.assemble_residual(x, self.R)
        newton = self.scene.numerics.newton
        with self.times("solve"):
            if newton.reuses(self.gdim):
                self.krylov_iterations = self.linear.solve_reusing(
                    self.R, self.step, newton.reuse_iterations
                )
            else:
                self.linear.solve(self.R, self.step)
        x.axpy(-1.0, self.step)
        self.set_state(x)
