"""The paper's penalty problem (eq. 47): spaces, DG0 viscosity, forms, boundary conditions, solver.

The velocity is the only unknown; the pressure is eq. 46, p = -alpha_e div u at the reduced
points. Solved by the paper's Picard iteration (:mod:`silo_dolfinx.picard`). Order as in the
dolfinx demos: mesh -> spaces -> boundary conditions -> forms -> linear solver.
The PETSc matrix, vectors, compiled forms, Expressions and the KSP are created once; each
iteration only refills them. Units: m, kPa, s.
"""

from __future__ import annotations

from mpi4py import MPI
from petsc4py import PETSc

import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import fem

from .boundary import apply_lifting, velocity_bcs
from .cell_law import CellLaw, CellMean
from .forms import penalty, terms
from .forms.kinematics import Kinematics
from .linear_solver import LinearSolver
from .meshes.groups import TaggedMesh
from .scene import Scene
from .timing import PhaseTimes


class PenaltyProblem:
    """Spaces, fields, compiled forms, boundary conditions and a persistent linear solver.

    Args:
        tagged: the mesh with its named groups.
        scene: the validated scene.
    """

    def __init__(self, tagged: TaggedMesh, scene: Scene):
        tagged.require(cells=scene.cell_groups, facets=scene.facet_groups)
        self.tagged, self.scene = tagged, scene
        self.times = PhaseTimes()
        mesh = tagged.mesh
        self.comm: MPI.Comm = mesh.comm
        self.kin = Kinematics(scene.kinematics)
        self.kin.check_mesh(tagged.mesh)
        tdim = mesh.topology.dim
        mesh.topology.create_connectivity(tdim - 1, tdim)

        # Spaces: Q2 velocity (the paper's 9-node element), DG0 viscosity, penalty, pressure.
        self.V = fem.functionspace(mesh, ("Lagrange", 2, (mesh.geometry.dim,)))
        Q = fem.functionspace(mesh, ("DG", 0))
        self.u = fem.Function(self.V, name="velocity")
        self.mu = fem.Function(Q, name="viscosity")
        self.alpha = fem.Function(Q, name="penalty")
        self.p = fem.Function(Q, name="pressure")
        self.viscosity_ufl = self.mu  # the viscosity in the stress, kPa s

        # Boundary conditions: zero normal velocity on the axis, prescribed data, no slip.
        V = self.V
        self.bcs = velocity_bcs(tagged, scene, V)

        # Forms: eq. 47 with mu and alpha_e as DG0 coefficients.
        w, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        gravity = fem.Constant(mesh, scene.body_force(mesh.geometry.dim))
        self.a = fem.form(penalty.bilinear_form(self.kin, w, v, self.mu, self.alpha))
        load = penalty.linear_form(self.kin, v, gravity)
        if scene.top_pressure > 0:  # a surcharge on the free top (none: no term)
            ds = ufl.Measure("ds", domain=mesh, subdomain_data=tagged.facet_tags)
            top = fem.Constant(mesh, float(scene.top_pressure))
            load += terms.surcharge(self.kin, v, top, ds(tagged.groups["top"][1]))
        self.L = fem.form(load)

        # Viscosity (eq. 19) and pressure (eq. 46) at the 4 reduced Gauss points, one kernel
        # per material so that the wall layer uses the wall friction angle.
        p_expr = penalty.penalty_pressure(self.kin, self.u, self.alpha)
        self._pressure = CellMean(Q, [(None, p_expr)])
        num_local = mesh.topology.index_map(tdim).size_local
        self._dof_of_cell = Q.dofmap.list[:num_local, 0]
        self.law = CellLaw(tagged, scene, self.kin.strain_rate(self.u), p_expr, Q)

        # Linear algebra, created once.
        self.A = dolfinx.fem.petsc.create_matrix(self.a)
        self.b = dolfinx.fem.petsc.create_vector(V)
        self._r = self.b.duplicate()
        self._lifting = self.b.duplicate()  # work vector of boundary.apply_lifting
        self.linear = LinearSolver(self.comm, self.A, scene.numerics.petsc_options)

    @property
    def ndofs(self) -> int:
        """Global number of velocity degrees of freedom."""
        im = self.V.dofmap.index_map
        return im.size_global * self.V.dofmap.index_map_bs

    @property
    def ndofs_total(self) -> int:
        """Global number of unknowns: the velocity only (the pressure is eliminated, eq. 46)."""
        return self.ndofs

    # -- viscosity and pressure ------------------------------------------------------------

    def set_viscosity(self, values) -> None:
        """Set the DG0 viscosity (kPa s, a number or owned cell values) and alpha_e = zeta mu_e.

        Eq. 53 makes the penalty part of the viscosity of this problem.
        """
        self.mu.x.array[self._dof_of_cell] = values
        self.mu.x.scatter_forward()
        self.alpha.x.array[:] = self.scene.numerics.zeta * self.mu.x.array  # eq. 53

    def viscosity_means(self) -> np.ndarray:
        """M(u): eq. 52, the mean of the law at the reduced points of each owned cell, kPa s."""
        with self.times("viscosity"):
            return self.law.means()

    def update_viscosity(self) -> None:
        """Eq. 52 at the current velocity, then eq. 53."""
        self.set_viscosity(self.viscosity_means())

    def update_pressure(self) -> None:
        """Element pressure: eq. 46 averaged over the reduced points, with the current alpha."""
        self._pressure.update(self.p)

    # -- linear algebra --------------------------------------------------------------------

    def assemble(self) -> None:
        """Reassemble K(mu) and f (with the lifting of prescribed velocities) in place."""
        with self.times("assembly"):
            self.A.zeroEntries()
            dolfinx.fem.petsc.assemble_matrix(self.A, self.a, bcs=self.bcs)
            self.A.assemble()
            with self.b.localForm() as loc:
                loc.set(0.0)
            dolfinx.fem.petsc.assemble_vector(self.b, self.L)
            apply_lifting(self.b, self.a, self.bcs, self._lifting)
            self.b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            dolfinx.fem.petsc.set_bc(self.b, self.bcs)

    def solve(self) -> None:
        """Solve K(mu) a = f for the velocity; raise SolverError on breakdown."""
        with self.times("solve"):
            self.linear.solve(self.b, self.u.x.petsc_vec)
        self.u.x.scatter_forward()

    def relative_residual(self) -> float:
        """Relative residual ||K(mu) a - f|| / ||f|| with the current matrix and velocity."""
        self.A.mult(self.u.x.petsc_vec, self._r)
        self._r.axpy(-1.0, self.b)
        fnorm = self.b.norm()
        return self._r.norm() / fnorm if fnorm > 0 else self._r.norm()
