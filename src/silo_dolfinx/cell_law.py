"""The constitutive law at the 4 reduced points of each cell: eq. 52 means and the ellipticity.

Both discrete problems (penalty and mixed) evaluate the viscosity of their materials at the
reduced 2x2 Gauss points, one kernel per material group so that the wall layer uses the wall
friction angle, and average it per cell (eq. 52). The same points carry the law's tangents,
from which :mod:`silo_dolfinx.ellipticity` decides per point whether the linearised steady
problem is elliptic; a cell's indicator is the largest of its 4 points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mpi4py import MPI

import basix
import numpy as np
import ufl
from dolfinx import fem

from . import ellipticity
from .forms import penalty
from .meshes.groups import TaggedMesh
from .scene import Scene

#: The reduced 2x2 Gauss points of the reference quadrilateral (Sec. 4.4).
REDUCED_POINTS = basix.make_quadrature(basix.CellType.quadrilateral, penalty.REDUCED_DEGREE)[0]


@dataclass
class Group:
    """One material group: its owned cells and its law at the reduced points.

    Attributes:
        name: cell group name (``bulk`` or ``wall_layer``).
        tag: physical tag of the group.
        cells: owned local cell indices.
        mu: the viscosity as UFL (None for a constant viscosity).
        value: the constant viscosity, kPa s (None for a nonlinear law).
        low, high: bounds of the viscosity, kPa s.
    """

    name: str
    tag: int
    cells: np.ndarray
    mu: ufl.core.expr.Expr | None
    value: float | None
    low: float
    high: float
    mu_kernel: fem.Expression | None = None
    tangent_kernel: fem.Expression | None = None


class CellLaw:
    """The scene's materials evaluated at the reduced points of the owned cells.

    Args:
        tagged: the mesh with its groups.
        scene: the scene (materials, kinematics).
        strain: the rate of deformation D(u) as UFL (2x2, or 3x3 axisymmetric), 1/s.
        p: the pressure at the points as UFL, kPa.
    """

    def __init__(self, tagged: TaggedMesh, scene: Scene, strain, p):
        mesh = tagged.mesh
        self.mesh, self.comm = mesh, mesh.comm
        num_local = mesh.topology.index_map(mesh.topology.dim).size_local
        self.num_cells = num_local
        dii = 0.5 * ufl.inner(strain, strain)
        kind = scene.kinematics
        materials = [("bulk", scene.bulk)] + ([("wall_layer", scene.wall)] if scene.wall else [])
        self.groups: list[Group] = []
        for name, material in materials:
            cells = tagged.cells(name)
            cells = cells[cells < num_local]
            q = material.constants(mesh)
            reg = getattr(material, "reg", None)
            low, high = (reg.mu_min, reg.mu_max) if reg else (material.mu, material.mu)
            mu = material.viscosity(dii, p, q, kind)
            tag = tagged.groups[name][1]
            if isinstance(mu, ufl.constantvalue.ConstantValue):  # Newtonian: no kernel
                self.groups.append(Group(name, tag, cells, None, float(mu), low, high))
                continue
            group = Group(name, tag, cells, mu, None, low, high)
            group.mu_kernel = fem.Expression(mu, REDUCED_POINTS, comm=self.comm)
            group.tangent_kernel = fem.Expression(
                _tangents(material, q, dii, p, strain, kind), REDUCED_POINTS, comm=self.comm
            )
            self.groups.append(group)
        self.kinematics = kind
        self.cell_mean = resolve_cell_mean(scene)

    @property
    def nonlinear(self) -> bool:
        """True if some material's viscosity depends on the flow."""
        return any(g.mu is not None for g in self.groups)

    @property
    def bounds(self) -> tuple[float, float]:
        """Smallest and largest viscosity any material can take, kPa s."""
        return min(g.low for g in self.groups), max(g.high for g in self.groups)

    @property
    def geometric(self) -> bool:
        """True if the cell mean is taken of log mu (the geometric mean)."""
        return self.cell_mean == "geometric"

    def mean_integrand(self, group: Group) -> ufl.core.expr.Expr:
        """What the cell mean averages: mu (eq. 52) or log mu (geometric mean)."""
        return ufl.ln(group.mu) if self.geometric else group.mu

    def means(self) -> np.ndarray:
        """Eq. 52 per owned cell: the mean of the law over its 4 reduced points, kPa s.

        Arithmetic (the paper's eq. 52) or geometric, exp(mean log mu), per ``cell_mean``.
        """
        out = np.empty(self.num_cells)
        for g in self.groups:
            if g.mu is None:
                out[g.cells] = g.value
            elif g.cells.size:
                vals = g.mu_kernel.eval(self.mesh, g.cells)
                if self.geometric:
                    out[g.cells] = np.exp(np.log(vals).mean(axis=1)).reshape(-1)
                else:
                    out[g.cells] = vals.mean(axis=1).reshape(-1)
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


class ReducedPointMean:
    """A DG0 field kept equal to the mean of an expression over each cell's 4 reduced points.

    Used for the element pressure (eq. 46 averaged, or the mixed pressure) of both problems.

    Args:
        expr: the expression (UFL scalar).
        target: the DG0 field to fill (owned cells; ghosts by scatter).
    """

    def __init__(self, expr, target: fem.Function):
        mesh = target.function_space.mesh
        n = mesh.topology.index_map(mesh.topology.dim).size_local
        self.mesh, self.target = mesh, target
        self._cells = np.arange(n, dtype=np.int32)
        self._dofs = target.function_space.dofmap.list[:n, 0]
        self._kernel = fem.Expression(expr, REDUCED_POINTS, comm=mesh.comm)

    def update(self) -> None:
        """Evaluate the expression at the points and store the cell means."""
        values = self._kernel.eval(self.mesh, self._cells)
        self.target.x.array[self._dofs] = values.mean(axis=1).reshape(-1)
        self.target.x.scatter_forward()


def rigid_viscosity(scene: Scene) -> float | None:
    """Viscosity from which a cell counts as rigid (at the cap), kPa s; None if no cap.

    The smallest over the scene's regularised materials (mu_max / 2 with the series cap).
    """
    regs = [m.reg for m in (scene.bulk, scene.wall) if getattr(m, "reg", None)]
    return min(r.rigid_viscosity for r in regs) if regs else None


def uses_paper_law(scene: Scene) -> bool:
    """True if any material of the scene has the paper's law (eq. 19 as printed)."""
    materials = [scene.bulk] + ([scene.wall] if scene.wall else [])
    return any(getattr(getattr(m, "reg", None), "law", None) == "paper" for m in materials)


def resolve_cell_mean(scene: Scene) -> str:
    """The scene's cell mean: ``auto`` is arithmetic for the paper's law, else geometric.

    The arithmetic mean of eq. 52 is dominated by the stiffest of a cell's 4 points: one point
    at the rigid cap makes the whole cell rigid, which stiffens its neighbours in turn. On the
    fine silo this feedback gives cells hopping between flowing and rigid from one step to the
    next; the geometric mean weighs the 4 points evenly on the log scale of mu, where the law
    spans 4 decades (docs/wellposedness.md).
    """
    mean = scene.numerics.cell_mean
    if mean != "auto":
        return mean
    return "arithmetic" if uses_paper_law(scene) else "geometric"


def _tangents(material, q, dii, p, strain, kinematics: str):
    """(r, beta', n_33) of the law at a point, as a UFL vector.

    r = nu_t / nu = 1 + d log mu / d log gdot = 1 + 2 D_II (d mu / d D_II) / mu, and
    beta' = d tau / d p = gdot d mu / d p (gdot = 2 sqrt(D_II)); n_33 = D_33 / |D| is the hoop
    share of the strain direction (0 in a plane scene). Exact derivatives of the solver's law.
    """
    dv, pv = ufl.variable(dii), ufl.variable(p)
    mu = material.viscosity(dv, pv, q, kinematics)
    r = 1 + 2 * dv * ufl.diff(mu, dv) / mu
    beta = 2 * ufl.sqrt(dv) * ufl.diff(mu, pv)
    n33 = strain[2, 2] / ufl.sqrt(2 * dii + 1e-300) if kinematics == "axisymmetric" else 0.0 * p
    return ufl.as_vector([r, beta, n33])


def finite(values: np.ndarray) -> np.ndarray:
    """The indicator clipped to a finite range for output files (+inf: no ellipticity at all)."""
    return np.clip(np.nan_to_num(values, nan=math.inf), -1.0, 1e6)
