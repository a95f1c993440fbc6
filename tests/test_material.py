"""Eq. 19 at hand-computed points, its consistency with eq. 17, and the UFL/numpy agreement."""

import math
from itertools import product

import numpy as np
import pytest

from silo_dolfinx.forms.kinematics import KINEMATICS
from silo_dolfinx.materials import GrayStiles, Newtonian, Regularisation

K2_33 = math.sin(math.radians(33.0)) ** 2


def hand_mu(dii, p, phi, m, gamma, c):
    k2 = math.sin(math.radians(phi)) ** 2
    y = k2 * max(p + c, 0.0) ** m * (p - c)
    return math.sqrt((2 / gamma * math.sqrt(dii) + y) / (4 * dii))


@pytest.mark.parametrize(
    "dii, p, c",
    [(1e-2, 10.0, 0.0), (0.25, 3.0, 0.0), (1e-2, 10.0, 2.0), (4.0, 0.5, 0.0)],
)
def test_eq19_hand_values(dii, p, c):
    mat = GrayStiles(
        phi=33.0,
        m=0.65,
        gamma=1.0,
        c=c,
        law="paper",
        reg=Regularisation(mu_max=1e9, cap="hard"),
    )
    assert mat.viscosity_numpy(dii, p) == pytest.approx(
        hand_mu(dii, p, 33.0, 0.65, 1.0, c), rel=1e-14
    )


def test_eq19_explicit_numbers():
    # D_II = 0.01, p = 10 kPa, c = 0, m = 0.65, gamma = 1, phi = 33 deg, worked by hand:
    # radicand = 2 * 0.1 + 0.296632 * 10**1.65 = 0.2 + 13.2502 = 13.4502; mu = sqrt(13.4502/0.04)
    mat = GrayStiles(33.0, 0.65, 1.0, law="paper", reg=Regularisation(cap="hard"))
    radicand = 0.2 + K2_33 * 10**1.65
    assert mat.viscosity_numpy(0.01, 10.0) == pytest.approx(math.sqrt(radicand / 0.04), rel=1e-14)
    assert mat.viscosity_numpy(0.01, 10.0) == pytest.approx(18.3372, rel=1e-5)


def test_cohesion_below_c_and_macaulay():
    reg = Regularisation(mu_min=1e-3, mu_max=1e9, cap="hard")
    mat = GrayStiles(30.0, 1.0, 1.0, c=5.0, law="paper", reg=reg)
    # 0 < p < c: (p - c) < 0 lowers mu below the purely viscous value
    viscous = math.sqrt(2 * math.sqrt(1.0) / 4.0)
    assert mat.viscosity_numpy(1.0, 4.5) < viscous
    # radicand = 2 + 0.25 * 9.5 * (-0.5) = 0.8125, mu = sqrt(0.8125 / 4)
    assert mat.viscosity_numpy(1.0, 4.5) == pytest.approx(math.sqrt(0.8125 / 4), rel=1e-14)
    # p + c < 0: the Macaulay bracket removes the yield term, leaving the viscous part
    assert mat.viscosity_numpy(1.0, -8.0) == pytest.approx(viscous, rel=1e-14)
    # a negative radicand gives the residual viscosity mu_min, never NaN
    assert mat.viscosity_numpy(1e-8, 2.0) == pytest.approx(reg.mu_min)


def test_dii_floor_and_bounds():
    reg = Regularisation(dii_floor=1e-6, mu_min=1e-2, mu_max=1e4)
    mat = GrayStiles(33.0, 0.65, 1.0, law="paper", reg=reg)
    raw_floor = hand_mu(1e-6, 1.0, 33, 0.65, 1.0, 0.0)
    at_floor = raw_floor * reg.mu_max / (raw_floor + reg.mu_max)
    assert mat.viscosity_numpy(0.0, 1.0) == pytest.approx(at_floor, rel=1e-14)
    assert mat.viscosity_numpy(1e-9, 1.0) == pytest.approx(at_floor, rel=1e-14)
    raw = hand_mu(1e-6, 1e4, 33, 0.65, 1.0, 0.0)
    assert raw > 10 * reg.mu_max  # mu_max in series: mu = raw mu_max / (raw + mu_max)
    smooth = mat.viscosity_numpy(1e-12, 1e4)
    assert smooth == pytest.approx(raw * reg.mu_max / (raw + reg.mu_max), rel=1e-13)
    hard = GrayStiles(33.0, 0.65, 1.0, law="paper", reg=Regularisation(1e-6, 1e-2, 1e4, cap="hard"))
    assert hard.viscosity_numpy(1e-12, 1e4) == reg.mu_max
    assert hard.viscosity_numpy(1.0, 1.0) == pytest.approx(hand_mu(1.0, 1.0, 33, 0.65, 1.0, 0.0))
    values = mat.viscosity_numpy(np.array([0.0, 1e300, 1e-300]), np.array([-1e300, 1e100, 1e3]))
    assert np.isfinite(values).all()


@pytest.mark.parametrize("c, m", [(0.0, 0.65), (3.0, 1.5), (1.0, 2.0)])
def test_eq19_satisfies_eq17(c, m):
    mat = GrayStiles(
        25.0, m, 0.7, c=c, law="paper", reg=Regularisation(mu_min=1e-12, mu_max=1e12, cap="hard")
    )
    dii = np.array([1e-4, 1e-2, 1.0, 30.0])
    p = np.array([15.0, 4.0, 8.0, 20.0])
    mu = mat.viscosity_numpy(dii, p)
    s_ii = 4 * mu**2 * dii  # S = 2 mu D  =>  S_II = 4 mu^2 D_II (eqs. 16, 18)
    np.testing.assert_allclose(mat.viscosity_from_stress(s_ii, p), mu, rtol=1e-10)


def test_ufl_matches_numpy():
    from mpi4py import MPI

    import ufl
    from dolfinx import fem, mesh

    msh = mesh.create_unit_square(MPI.COMM_SELF, 1, 1, mesh.CellType.quadrilateral)
    cases = [(1e-2, 10.0), (1e-16, 3.0), (0.3, 1.0), (1e-3, -4.0), (1e-6, 60.0), (1e-4, 1.6)]
    for law, kind, c in product(GrayStiles.LAWS, KINEMATICS, (0.0, 1.5)):
        mat = GrayStiles(33.0, 0.65, 2.0, c=c, law=law)
        for dii, p in cases:
            for q in (None, mat.constants(msh)):  # numbers, and Constants compiled once
                expr = mat.viscosity(fem.Constant(msh, dii), fem.Constant(msh, p), q, kind)
                value = fem.Expression(expr, np.array([[0.5, 0.5]]), comm=MPI.COMM_SELF).eval(
                    msh, np.array([0], dtype=np.int32)
                )
                assert float(value.ravel()[0]) == pytest.approx(
                    float(mat.viscosity_numpy(dii, p, kind)), rel=1e-13
                ), (law, kind, c, dii, p)
    assert isinstance(Newtonian(3.0).viscosity(fem.Constant(msh, 1.0), 0.0) * 1, ufl.core.expr.Expr)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(phi=95.0, m=1.0, gamma=1.0), "phi"),
        (dict(phi=0.0, m=1.0, gamma=1.0), "phi"),
        (dict(phi=30.0, m=2.5, gamma=1.0), "m"),
        (dict(phi=30.0, m=0.0, gamma=1.0), "m"),
        (dict(phi=30.0, m=1.0, gamma=0.0), "gamma"),
        (dict(phi=30.0, m=1.0, gamma=1.0, c=-1.0), "c"),
        (dict(phi=30.0, m=1.0, gamma=float("nan")), "gamma"),
    ],
)
def test_material_range_errors(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name} = .* allowed"):
        GrayStiles(**kwargs)


def test_regularisation_range_errors():
    with pytest.raises(ValueError, match="dii_floor"):
        Regularisation(dii_floor=0.0)
    with pytest.raises(ValueError, match="mu_max"):
        Regularisation(mu_min=10.0, mu_max=1.0)
    with pytest.raises(ValueError, match="cap = 'soft' is out of range"):
        Regularisation(cap="soft")
    with pytest.raises(ValueError, match="^mu = "):
        Newtonian(-1.0)
