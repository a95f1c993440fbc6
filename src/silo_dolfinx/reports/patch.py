"""The discrete check of the ellipticity criterion: the solver's linearised operator on a patch.

A homogeneous flowing state (simple shear at rate gdot and pressure p; in an axisymmetric scene
also the radial stretching u_r = a r, u_z = -2 a z, whose hoop rate is a) is set on a unit
square of n x n cells, and the exact Jacobian dF/dw + C H of the solver's own mixed form
(:meth:`~silo_dolfinx.mixed_problem.MixedProblem.assemble_jacobian`: Q2 velocity, DQ1
pressure at the reduced points, eq. 52 cell means) is assembled there, with zero velocity on
the whole boundary.
Its smallest singular values are taken in the norms of the problem at the state's viscosity mu
(the viscous energy 2 mu |D(u)|^2 of the velocity, |p|^2 / mu of the pressure; both r-weighted
when axisymmetric), which makes them independent of the scale of mu.

Where the law is elliptic they fall under refinement only as fast as those of a Newtonian fluid
on the same patch (the Q2-DQ1 pair's own, weakly stable, inf-sup constant: about h). Where it is
not, plane waves along the characteristic directions cost almost nothing at any wavelength, so
the smallest singular value collapses (measured orders 3 to 7). The observed order
-d log sigma / d log n tells the two apart. Dense linear algebra on one rank: n <= 24.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mpi4py import MPI

import dolfinx.fem.petsc
import numpy as np
import scipy.linalg
import ufl
from dolfinx import fem

from ..forms import terms
from ..materials import Material
from ..meshes import ChannelGeometry
from ..mixed_problem import MixedProblem
from ..scene import Numerics, Scene
from ..simulation import build_mesh
from ..tables import markdown_table

#: Singular values below this (relative to the viscosity) are the pressure modes that the
#: all-Dirichlet patch leaves undetermined up to 1/zeta (the constant and one spurious mode).
PRESSURE_MODE_FLOOR = 1e-8


@dataclass(frozen=True)
class PatchState:
    """A homogeneous flowing state of the patch.

    Attributes:
        p: pressure, kPa.
        shear_rate: engineering shear rate gdot of u_x = gdot y (plane) or u_z = gdot r, 1/s.
        hoop_rate: axisymmetric only: a of u_r = a r, u_z = -2 a z (D_33 = a), 1/s.
    """

    p: float
    shear_rate: float
    hoop_rate: float = 0.0

    @classmethod
    def at_rate_ratio(cls, material, p: float, ratio: float) -> PatchState:
        """The simple shear at pressure p whose eq. 19 rate term is ``ratio`` x the yield term.

        J = (gdot / gamma) / Y(p) fixes eq. 19's rate sensitivity r = J / (2 (1 + J)), so states
        at one J and different p differ only in their pressure sensitivity beta'.
        """
        return cls(p, material.gamma * ratio * float(material.yield_term(p)))

    def velocity(self, kinematics: str):
        """The state's velocity as an interpolation callable."""
        g, a = self.shear_rate, self.hoop_rate
        if kinematics == "plane":
            return lambda x: np.vstack([g * (x[1] - 0.5), 0.0 * x[0]])
        return lambda x: np.vstack([a * x[0], -2.0 * a * x[1] + g * x[0]])


@dataclass
class PatchResult:
    """Smallest singular values of one patch, and the state's indicator.

    Attributes:
        n: cells per side.
        sigma: the smallest singular values (pressure modes removed), scale-free.
        pressure_modes: how many singular values fell below :data:`PRESSURE_MODE_FLOOR`.
        indicator: the ellipticity indicator of the state (< 0 elliptic).
        mu: the state's viscosity, kPa s.
    """

    n: int
    sigma: np.ndarray
    pressure_modes: int
    indicator: float
    mu: float


def _zero(x):
    return np.zeros((2, x.shape[1]))


def singular_values(
    material: Material, state: PatchState, n: int, kinematics: str = "plane", count: int = 4
) -> PatchResult:
    """Smallest singular values of the linearised operator on an n x n patch (one rank).

    Args:
        material: the law (a GrayStiles material, or Newtonian for the reference).
        state: the homogeneous state the law is linearised at.
        n: cells per side of the unit square.
        kinematics: ``"plane"`` or ``"axisymmetric"`` (the patch spans r = 0 to 1).
        count: how many singular values to return.
    """
    comm = MPI.COMM_SELF
    scene = Scene(
        "patch",
        kinematics,
        ChannelGeometry(1.0, 1.0, n, n),
        material,
        prescribed={"axis": _zero, "top": _zero, "outlet": _zero},
        numerics=Numerics(zeta=1e12),
    )
    pb = MixedProblem(build_mesh(scene, comm), scene)
    pb.w.sub(0).interpolate(state.velocity(kinematics))
    pb.w.sub(1).interpolate(lambda x: np.full(x.shape[1], state.p))
    pb.w.x.scatter_forward()
    x = pb.w.x.petsc_vec.copy()
    K = pb.assemble_jacobian(x)
    mu = float(pb.mu.x.array[0])
    indicator = float(np.max(pb.law.indicator()))

    # The norms of the problem at this viscosity: viscous energy 2 mu |D(u)|^2 for the
    # velocity, (1/mu) |p|^2 for the pressure. They make the singular values independent of
    # the viscosity's scale (an unweighted pair would give the Schur mode ~ beta^2 / mu).
    v, q = ufl.TestFunctions(pb.W)
    du, dp = ufl.TrialFunctions(pb.W)
    mesh, kin = pb.W.mesh, pb.kin
    mu_c = fem.Constant(mesh, mu)
    norm = fem.form(  # the solver's viscous term and (positive) 1/mu pressure mass
        terms.viscous(kin, du, v, mu_c) - terms.pressure_mass(kin, dp, q, mu_c, math.inf, 1.0)
    )
    N = dolfinx.fem.petsc.assemble_matrix(norm)
    N.assemble()
    fixed = np.unique(np.concatenate([bc.dof_indices()[0] for bc in pb.bcs]))
    free = np.setdiff1d(np.arange(K.getSize()[0]), fixed)

    def dense(mat):
        return mat.convert("dense").getDenseArray()[np.ix_(free, free)]

    L = np.linalg.cholesky(dense(N))
    # L^-1 K L^-T by two triangular solves (a third of the time of inverting L and multiplying)
    half = scipy.linalg.solve_triangular(L, dense(K), lower=True)
    weighted = scipy.linalg.solve_triangular(L, half.T, lower=True).T
    s = np.sort(np.linalg.svd(weighted, compute_uv=False))
    N.destroy()
    modes = int(np.count_nonzero(s < PRESSURE_MODE_FLOOR))
    return PatchResult(n, s[modes : modes + count], modes, indicator, mu)


def observed_order(coarse: PatchResult, fine: PatchResult) -> float:
    """-d log sigma_min / d log n between two patches."""
    return -math.log(fine.sigma[0] / coarse.sigma[0]) / math.log(fine.n / coarse.n)


def series(cases: dict, sizes: tuple[int, ...] = (4, 8, 12, 16)) -> list[dict]:
    """Smallest singular value and its observed order per case and patch size (one rank).

    Args:
        cases: label -> (material, state, kinematics).
        sizes: cells per side, ascending.
    """
    rows = []
    for label, (material, state, kinematics) in cases.items():
        previous = None
        for n in sizes:
            res = singular_values(material, state, n, kinematics)
            rows.append(
                dict(
                    case=label,
                    kinematics=kinematics,
                    n=n,
                    indicator=res.indicator,
                    mu=res.mu,
                    sigma_min=float(res.sigma[0]),
                    order=observed_order(previous, res) if previous else math.nan,
                )
            )
            previous = res
    return rows


def report(rows: list[dict]) -> str:
    """Markdown table of :func:`series` rows: sigma_min (order) per size, one line per case."""
    sizes = sorted({r["n"] for r in rows})
    head = ["state", "kinematics", "indicator", "mu kPa s"]
    head += [f"n = {n}: sigma_min (order)" for n in sizes]
    table = []
    for label in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == label]
        cells = [
            f"{r['sigma_min']:.3g}" + ("" if math.isnan(r["order"]) else f" ({r['order']:.2f})")
            for r in mine
        ]
        first = mine[0]
        table.append(
            [label, first["kinematics"], f"{first['indicator']:+.2f}", f"{first['mu']:.3g}", *cells]
        )
    return "\n".join(markdown_table(head, table)) + "\n"
