"""A new law is one class and one registration line: its flags, its scene, its solve.

The power-law fluid below is a test law, not one of the package's: it is registered for one
test only, and every other part (cases, command line, solver, outputs) must take it as it is.
"""

import math
from dataclasses import dataclass, field
from typing import ClassVar

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx import materials
from silo_dolfinx.cli import parser, scene_from_args
from silo_dolfinx.materials.base import Material, Regularisation, require
from silo_dolfinx.simulation import run


@dataclass(frozen=True)
class PowerLaw(Material):
    """A power-law fluid, mu = K (2 sqrt(D_II))^(n - 1), bounded by the guards.

    Attributes:
        consistency: K, kPa s^n, > 0.
        index: flow index n, in (0, 1].
        reg: guards.
    """

    LAWS: ClassVar[tuple[str, ...]] = ("power-law",)
    WALL_FIELDS: ClassVar[tuple[str, ...]] = ("consistency",)

    consistency: float = 2.0
    index: float = 0.5
    reg: Regularisation = field(default_factory=Regularisation)

    def __post_init__(self):
        require("consistency", self.consistency, self.consistency > 0, "consistency > 0")
        require("index", self.index, 0 < self.index <= 1, "0 < index <= 1")

    def numbers(self):
        return {"consistency": self.consistency, "index": self.index, **self.reg.numbers()}

    def _mu(self, dii, q, ops):
        gdot = 2 * ops.sqrt(ops.maximum(dii, q.dii_floor))
        return self.reg.bound(q.consistency * gdot ** (q.index - 1), q.mu_min, q.mu_max, ops)

    def viscosity(self, dii, p, q=None, kinematics="plane"):
        from types import SimpleNamespace

        from silo_dolfinx.materials.base import UFL_OPS

        return self._mu(dii, q or SimpleNamespace(**self.numbers()), UFL_OPS)

    def viscosity_numpy(self, dii, p, kinematics="plane"):
        from types import SimpleNamespace

        from silo_dolfinx.materials.base import NUMPY_OPS

        return self._mu(np.asarray(dii, float), SimpleNamespace(**self.numbers()), NUMPY_OPS)


@pytest.fixture
def registered():
    materials.REGISTRY.append(PowerLaw)  # the registration line
    try:
        yield
    finally:
        materials.REGISTRY.remove(PowerLaw)


def test_a_registered_law_gets_flags_a_scene_and_a_solve(registered):
    args = parser().parse_args(
        ["run", "silo", "--out", "x", "--law", "power-law", "--consistency", "3", "--index"]
        + ["0.6", "--consistency-wall", "1.5"]
    )
    scene = scene_from_args(args)
    assert scene.bulk == PowerLaw(3.0, 0.6) and scene.wall == PowerLaw(1.5, 0.6)
    result = run(scene, MPI.COMM_WORLD)
    assert result.solve.converged and result.solve.residual < 1e-8
    assert result.wellposedness["law"] == "power-law"
    # the solver used the law: the cell viscosities are the law at their own strain rates
    mu = result.problem.mu.x.array
    assert np.ptp(mu) > 0.1 and math.isfinite(result.qoi["discharge"])
    # flags of one law are refused with another, and a bad value names its flag
    with pytest.raises(ValueError, match="--phi: a parameter of --law wellposed or paper"):
        scene_from_args(
            parser().parse_args(
                ["run", "silo", "--out", "x", "--law"] + ["power-law", "--phi", "30"]
            )
        )
    with pytest.raises(ValueError, match="^index = 2.0 is out of range"):
        scene_from_args(
            parser().parse_args(
                ["run", "silo", "--out", "x", "--law"] + ["power-law", "--index", "2"]
            )
        )


def test_an_unregistered_law_is_not_offered():
    with pytest.raises(SystemExit):
        parser().parse_args(["run", "silo", "--out", "x", "--law", "power-law"])
    assert "power-law" not in materials.law_names()


def test_the_shear_thinning_index_enters_the_solve(registered):
    # n = 1 is a Newtonian fluid of viscosity K; n = 0.5 is stiffer at the silo's rates < 1/s
    def discharge(index):
        scene = scene_from_args(
            parser().parse_args(
                ["run", "silo", "--out", "x", "--law", "power-law"]
                + ["--consistency", "50", "--index", str(index)]
            )
        )
        return run(scene, MPI.COMM_WORLD).qoi["discharge"]

    assert discharge(1.0) > 5 * discharge(0.5)
    # and with n = 1 the viscosity is K everywhere, in series with mu_max (the smooth cap)
    scene = scene_from_args(
        parser().parse_args(
            ["run", "silo", "--out", "x", "--law", "power-law", "--consistency"]
            + ["50", "--index", "1"]
        )
    )
    assert np.allclose(run(scene, MPI.COMM_WORLD).problem.mu.x.array, 50.0 * 1e4 / (50.0 + 1e4))
