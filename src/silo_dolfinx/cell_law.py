"""The constitutive law at the reduced points of each cell: eq. 52 means and the ellipticity.

Both discrete problems (penalty and mixed) evaluate the viscosity of their materials at the
reduced Gauss points (2x2 on a quadrilateral), one law per material group so that the wall layer
uses the wall friction angle, and average it per cell (eq. 52). The average is one DG0-tested
form (:func:`silo_dolfinx.forms.mixed.cell_mean`): assembled it gives the cell means, and its
derivative is the matrix H = dM/dw of the exact linearisation. The same points carry the law's
tangents, from which :mod:`silo_dolfinx.ellipticity` decides per point whether the linearised
steady problem is elliptic; a cell's indicator is the largest of its points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mpi4py import MPI

import numpy as np
import ufl
from dolfinx import fem
from ufl.algorithms.apply_algebra_lowering import apply_algebra_lowering
from ufl.algorithms.apply_derivatives import apply_derivatives
from ufl.corealg.map_dag import map_expr_dag
from ufl.corealg.multifunction import MultiFunction

from . import ellipticity
from .forms import mixed, terms
from .materials import Material
from .meshes.groups import TaggedMesh
from .scene import Scene


class CellMean:
    """The mean of an expression over each owned cell's reduced points, as one compiled form.

    Args:
        space: the DG0 space of the means.
        integrands: (cell tag or None for every cell, UFL scalar) pairs; each is averaged over
            the cells of its tag.
        cell_tags: the mesh's cell tags (for tagged integrands).
    """

    def __init__(self, space: fem.FunctionSpace, integrands, cell_tags=None):
        mesh = space.mesh
        tdim = mesh.topology.dim
        n = mesh.topology.index_map(tdim).size_local
        self._dofs = space.dofmap.list[:n, 0]
        psi = ufl.TestFunction(space)
        dx = terms.reduced_measure(mesh, subdomain_data=cell_tags)
        parts = [mixed.cell_mean(psi, e, dx if tag is None else dx(tag)) for tag, e in integrands]
        #: The UFL form (None without integrands): its derivative is dM/dw.
        self.form = sum(parts[1:], parts[0]) if parts else None
        self._compiled = fem.form(self.form) if parts else None
        self._work = np.zeros(space.dofmap.index_map.size_local + space.dofmap.index_map.num_ghosts)

    def values(self) -> np.ndarray:
        """The mean of each owned cell (0 for cells of no integrand)."""
        self._work[:] = 0.0
        if self._compiled is not None:
            fem.assemble_vector(self._work, self._compiled)
        return self._work[self._dofs]

    def update(self, target: fem.Function) -> None:
        """Store the means in a DG0 field (owned cells; ghosts by scatter)."""
        target.x.array[self._dofs] = self.values()
        target.x.scatter_forward()


@dataclass
class Group:
    """One material group: its owned cells and its law at the reduced points.

    Attributes:
        name: cell group name (``bulk`` or ``wall_layer``).
        tag: physical tag of the group.
        cells: owned local cell indices.
        material: the group's law.
        mu: the viscosity as UFL (None for a constant viscosity).
        tangent_kernel: (r, beta', n_33) of the law at the reduced points (None if constant).
        constants: the law's parameters as dolfinx Constants (forms compiled once serve new
            values of them: a continuation changes them in place).
    """

    name: str
    tag: int
    cells: np.ndarray
    material: Material
    mu: ufl.core.expr.Expr | None
    tangent_kernel: fem.Expression | None = None
    constants: object = None


class CellLaw:
    """The scene's materials evaluated at the reduced points of the owned cells.

    Args:
        tagged: the mesh with its groups.
        scene: the scene (materials, kinematics).
        strain: the rate of deformation D(u) as UFL (gdim x gdim, or 3x3 axisymmetric), 1/s.
        p: the pressure at the points as UFL, kPa.
        space: the problem's DG0 space (the rows of H = dM/dw are its dofs).
    """

    def __init__(self, tagged: TaggedMesh, scene: Scene, strain, p, space: fem.FunctionSpace):
        mesh = tagged.mesh
        self.mesh, self.comm = mesh, mesh.comm
        self.num_cells = mesh.topology.index_map(mesh.topology.dim).size_local
        dii = 0.5 * ufl.inner(strain, strain)
        kind = self.kinematics = scene.kinematics
        points = terms.reduced_points(mesh.basix_cell())
        self.groups: list[Group] = []
        for name, material in scene.materials.items():
            cells = tagged.cells(name)
            group = Group(
                name, tagged.groups[name][1], cells[cells < self.num_cells], material, None
            )
            if material.nonlinear:
                q = group.constants = material.constants(mesh)
                group.mu = material.viscosity(dii, p, q, kind)
                tangents = _tangents(material, q, dii, p, strain, kind)
                group.tangent_kernel = fem.Expression(tangents, points, comm=self.comm)
            self.groups.append(group)
        self.cell_mean = resolve_cell_mean(scene)
        self._mean = CellMean(
            space,
            [(g.tag, self.mean_integrand(g)) for g in self.groups if g.mu is not None],
            tagged.cell_tags,
        )
        #: The eq. 52 form of the nonlinear groups (None if all are constant): d/dw gives H.
        self.mean_form = self._mean.form

    @property
    def nonlinear(self) -> bool:
        """True if some material's viscosity depends on the flow."""
        return any(g.mu is not None for g in self.groups)

    @property
    def bounds(self) -> tuple[float, float]:
        """Smallest and largest viscosity any material can take, kPa s."""
        lows, highs = zip(*(g.material.bounds for g in self.groups), strict=True)
        return min(lows), max(highs)

    @property
    def rigid_viscosity(self) -> float | None:
        """Viscosity from which a cell counts as rigid (at the cap), kPa s; None if no cap.

        The smallest over the regularised materials (mu_max / 2 with the series cap).
        """
        values = [g.material.rigid_viscosity for g in self.groups]
        values = [v for v in values if v is not None]
        return min(values) if values else None

    @property
    def bulk(self) -> Material:
        """The material of the bulk."""
        return self.groups[0].material

    @property
    def geometric(self) -> bool:
        """True if the cell mean is taken of log mu (the geometric mean)."""
        return self.cell_mean == "geometric"

    def mean_integrand(self, group: Group) -> ufl.core.expr.Expr:
        """What the cell mean averages: mu (eq. 52) or log mu (geometric mean)."""
        return ufl.ln(group.mu) if self.geometric else group.mu

    def means(self) -> np.ndarray:
        """Eq. 52 per owned cell: the mean of the law over its reduced points, kPa s.

        Arithmetic (the paper's eq. 52) or geometric, exp(mean log mu), per ``cell_mean``.
        """
        out = self._mean.values().copy()
        if self.geometric:
            out = np.exp(out)
        for g in self.groups:
            if g.mu is None:
                out[g.cells] = g.material.bounds[0]
        return out

    def indicator(self) -> np.ndarray:
        """Per owned cell: max over its points of beta'^2 / beta_crit^2 - 1 (< 0: elliptic).

        A constant viscosity is elliptic with r = 1, beta' = 0 (indicator -1). Collective-free.
        """
        out = np.full(self.num_cells, -1.0)
        for g in self.groups:
            if g.mu is None or not g.cells.size:
                continue
            t = g.tangent_kernel.eval(self.mesh, g.cells).reshape(g.cells.size, -1, 3)
            out[g.cells] = ellipticity.indicator(t[..., 0], t[..., 1], t[..., 2]).max(axis=1)
        return out

    def ill_posed_shares(self, values: np.ndarray) -> dict[str, float]:
        """Share of the cells of each group whose indicator is >= 0 (collective)."""
        shares = {}
        for g in self.groups:
            bad = self.comm.allreduce(int(np.count_nonzero(values[g.cells] >= 0)), op=MPI.SUM)
            total = self.comm.allreduce(int(g.cells.size), op=MPI.SUM)
            shares[g.name] = bad / total if total else 0.0
        return shares

    def rigid_share(self, mu: np.ndarray, total_cells: int) -> float | None:
        """Share of all cells with mu (owned values) at the cap (collective); None if no cap."""
        threshold = self.rigid_viscosity
        if threshold is None:
            return None
        return self.comm.allreduce(int(np.count_nonzero(mu >= threshold)), MPI.SUM) / total_cells


def resolve_cell_mean(scene: Scene) -> str:
    """The scene's cell mean: ``auto`` is the bulk law's own (arithmetic for the paper's law).

    The arithmetic mean of eq. 52 is dominated by the stiffest of a cell's 4 points: one point
    at the rigid cap makes the whole cell rigid, which stiffens its neighbours in turn. On the
    fine silo this feedback gives cells hopping between flowing and rigid from one step to the
    next; the geometric mean weighs the 4 points evenly on the log scale of mu, where the law
    spans 4 decades (docs/wellposedness.md).
    """
    mean = scene.numerics.cell_mean
    if mean != "auto":
        return mean
    laws = {m.default_cell_mean for m in scene.materials.values()}
    return "arithmetic" if "arithmetic" in laws else "geometric"


def _tangents(material: Material, q, dii, p, strain, kinematics: str):
    """(r, beta', n_33) of the law at a point, as a UFL vector.

    r = nu_t / nu = 1 + d log mu / d log gdot = 1 + 2 D_II (d mu / d D_II) / mu, and
    beta' = d tau / d p = gdot d mu / d p (gdot = 2 sqrt(D_II)); n_33 = D_33 / |D| is the hoop
    share of the strain direction (0 in a plane scene). Exact derivatives of the solver's law.
    """
    dv, pv = ufl.variable(dii), ufl.variable(p)
    mu = material.viscosity(dv, pv, q, kinematics)
    r = 1 + 2 * dv * ufl.diff(mu, dv) / mu
    beta = 2 * ufl.sqrt(dv) * ufl.diff(mu, pv)
    if kinematics == "3d":
        n33 = _middle_principal_share(strain)
    elif kinematics == "axisymmetric":
        n33 = strain[2, 2] / ufl.sqrt(2 * dii + 1e-300)
    else:
        n33 = 0.0 * p
    # derivatives taken and the variables stripped: their labels carry a global counter, and
    # the JIT signature with them, so every run would compile the kernel anew (2 per run)
    tangents = apply_derivatives(apply_algebra_lowering(ufl.as_vector([r, beta, n33])))
    return map_expr_dag(_StripVariables(), tangents)


def _middle_principal_share(strain):
    """The middle eigenvalue of dev(D) / |dev(D)| (3D: the criterion's n_33), as UFL.

    A unit deviatoric n has the eigenvalues sqrt(2/3) cos(theta - 2 pi k / 3), k = 0, 1, 2,
    with cos 3 theta = 3 sqrt 6 det n; k = 1 is the middle one (ellipticity.middle_principal_share).
    """
    dev = ufl.dev(strain)
    n = dev / ufl.sqrt(ufl.inner(dev, dev) + 1e-300)
    c = ufl.max_value(ufl.min_value(3 * math.sqrt(6.0) * ufl.det(n), 1.0), -1.0)
    return math.sqrt(2.0 / 3.0) * ufl.cos(ufl.acos(c) / 3 - 2 * math.pi / 3)


class _StripVariables(MultiFunction):
    """Each variable replaced by its expression, once per node of the DAG.

    UFL's ``strip_variables`` walks the tree and compares the rebuilt operands: 60 ms per
    kernel, against 2 ms here for the same expression.
    """

    expr = MultiFunction.reuse_if_untouched

    def variable(self, o, expression, label):
        return expression


def finite(values: np.ndarray) -> np.ndarray:
    """The indicator clipped to a finite range for output files (+inf: no ellipticity at all)."""
    return np.clip(np.nan_to_num(values, nan=math.inf), -1.0, 1e6)
