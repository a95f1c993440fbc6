"""The mu(I) law: hand values, its ellipticity (criterion against the symbol, both kinematics),
the partial regularisation, and the flat-bottomed silo it is solved on."""

import math

from mpi4py import MPI

import numpy as np
import pytest
from dolfinx import fem, mesh
from test_wellposedness import strain, symbol_changes_sign, tangents

from silo_dolfinx.cases import case_scene
from silo_dolfinx.ellipticity import indicator, worst_critical_sensitivity
from silo_dolfinx.errors import RangeError
from silo_dolfinx.materials import MuI, Regularisation
from silo_dolfinx.materials.mu_i import GLASS_BEADS, jfp
from silo_dolfinx.simulation import run

UNCAPPED = Regularisation(dii_floor=1e-30, mu_min=1e-30, mu_max=1e30, cap="hard")


def test_hand_values():
    # eta = mu(I) p / gdot with I = gdot d / sqrt(p / rho_s), p in Pa: at I = I0 mu is the
    # midpoint of mu_s and mu_2 (above the regularised range)
    mat = MuI(reg=UNCAPPED)
    p = 2.0  # kPa
    gdot = GLASS_BEADS["i0"] * math.sqrt(1000 * p / GLASS_BEADS["rho_s"]) / GLASS_BEADS["d"]
    mu = (GLASS_BEADS["mu_s"] + GLASS_BEADS["mu_2"]) / 2
    assert mat.viscosity_numpy((gdot / 2) ** 2, p) == pytest.approx(mu * p / gdot, rel=1e-12)
    assert mat.density == pytest.approx(0.6 * 2450)
    assert mat.friction_angle_deg == pytest.approx(20.9)
    # no frictional stress without pressure: the floor alone (added: smooth floor)
    floor = MuI(reg=Regularisation(mu_min=1e-5, floor="smooth"))
    assert floor.viscosity_numpy(1.0, -1.0) == pytest.approx(1e-5)


def test_neutral_points_of_glass_beads():
    # Barker et al. (2015): plane well-posed for 0.0194 < I < 0.852; axisymmetric (every hoop
    # share, kappa = 3) narrower
    mat = MuI()
    low, high = mat.neutral("plane")
    assert low == pytest.approx(0.0194, abs=1e-4) and high == pytest.approx(0.852, abs=1e-3)
    low3, high3 = mat.neutral("axisymmetric")
    assert low3 > low and high3 < high
    # tan 35 deg leaves no well-posed range (their Sec. 4): refused, naming --mu-s
    with pytest.raises(RangeError, match="mu_s"):
        MuI(mu_s=math.tan(math.radians(35.0)), mu_2=0.9)


@pytest.mark.parametrize("low_i", ["barker-gray", "none"])
def test_indicator_agrees_with_the_symbol(low_i):
    mat = MuI(low_i=low_i, reg=UNCAPPED)
    rng = np.random.default_rng(11)
    checked = ill = 0
    for _ in range(160):
        p = 10 ** rng.uniform(-2, 1)
        inertial = 10 ** rng.uniform(-4, 0.5)
        gdot = inertial * math.sqrt(1000 * p / mat.rho_s) / mat.d
        n33 = rng.uniform(-0.5, 0.5) if rng.random() < 0.7 else 0.0
        D = strain(gdot, n33, rng.uniform(0, math.pi))
        r, beta = tangents(mat, 0.5 * np.sum(D * D), p)
        value = float(indicator(r, beta, n33))
        if abs(value) < 0.02:
            continue
        assert symbol_changes_sign(mat, D, p) == (value > 0), (p, inertial, n33, value)
        checked, ill = checked + 1, ill + (value > 0)
    assert checked > 120 and ill > 10  # both kinds of state were met


@pytest.mark.parametrize("kinematics", ["plane", "axisymmetric", "3d"])
def test_partial_regularisation_is_well_posed_below_the_upper_neutral_point(kinematics):
    reg, plain = MuI(reg=UNCAPPED), MuI(low_i="none", reg=UNCAPPED)
    low, high = reg.neutral(kinematics)
    p = np.full(300, 3.0)
    inertial = np.logspace(-7, math.log10(0.98 * high), 300)
    dii = (inertial * np.sqrt(1000 * p / reg.rho_s) / reg.d / 2) ** 2

    def worst(mat):
        r, beta = tangents(mat, dii, p, kinematics)
        return beta**2 / worst_critical_sensitivity(r, kinematics) ** 2

    assert np.max(worst(reg)) < 1.0  # elliptic everywhere below I_2^N, in every direction
    assert np.all(worst(plain)[inertial < 0.9 * low] > 1.0)  # the plain law is not
    # the branch joins the JFP law with value and slope (C^1) just above I_1^N, and is
    # sqrt(alpha / ln(A / I)) below
    i_s, alpha, a = reg.branch(kinematics)
    assert low < i_s < 1.2 * low
    h = 1e-6
    for side in (-1, 1):  # one-sided log-slopes nu on both sides of the switch
        x = i_s * (1 + side * np.array([h, 2 * h]))
        nu = np.diff(np.log(reg.friction(x, kinematics))) / np.diff(np.log(x))
        assert float(nu[0]) == pytest.approx(_nu_jfp(reg, i_s), rel=1e-4)
    assert reg.friction(i_s, kinematics) == pytest.approx(
        float(jfp(i_s, reg.mu_s, reg.mu_2, reg.i0))
    )
    assert reg.friction(1e-4, kinematics) == pytest.approx(math.sqrt(alpha / math.log(a / 1e-4)))


def _nu_jfp(mat, i):
    """nu = I mu'(I) / mu of the JFP law, by hand."""
    mu = float(jfp(i, mat.mu_s, mat.mu_2, mat.i0))
    return i * (mat.mu_2 - mat.mu_s) * mat.i0 / (mat.i0 + i) ** 2 / mu


def test_barker_grays_plane_alpha_is_ill_posed_in_an_axisymmetric_scene():
    # the branch has nu = mu^2 / (2 alpha): well-posed iff 2 alpha (1 - nu/2)^2 < kappa (1 - nu),
    # so alpha < 3/2 with a hoop direction; Barker & Gray's 1.9 (plane) is not
    def worst(alpha, kinematics, inertial=1e-4):
        mu = math.sqrt(alpha / math.log(30.0 / inertial))
        nu = mu**2 / (2 * alpha)
        beta = mu * (1 - nu / 2)
        return beta**2 / float(worst_critical_sensitivity(nu, kinematics)) ** 2

    assert worst(1.9, "plane") < 1 < worst(1.9, "axisymmetric")
    assert worst(0.95 * 1.5, "axisymmetric") < 1
    assert MuI().branch("plane")[1] == pytest.approx(1.9)
    assert MuI().branch("axisymmetric")[1] == pytest.approx(0.95 * 1.5)
    # 3D: the worst strain direction has a middle principal share within the axisymmetric
    # range, so the same bound holds (kappa = 3): the plane's 1.9 is ill-posed there too, and
    # the 3D scene's branch and neutral points are the axisymmetric ones
    assert worst(0.95 * 1.5, "3d") < 1 < worst(1.9, "3d")
    assert MuI().branch("3d") == pytest.approx(MuI().branch("axisymmetric"), rel=1e-12)
    assert MuI().neutral("3d") == pytest.approx(MuI().neutral("axisymmetric"), rel=1e-12)


def test_ufl_matches_numpy():
    msh = mesh.create_unit_square(MPI.COMM_SELF, 1, 1, mesh.CellType.quadrilateral)
    cell = np.array([0], dtype=np.int32)
    for low_i in ("barker-gray", "none"):
        mat = MuI(low_i=low_i)
        for kind in ("plane", "axisymmetric", "3d"):
            for dii, p in [(1e-6, 2.0), (1.0, 0.5), (400.0, 0.01), (1e-2, -1.0), (1e-12, 5.0)]:
                for q in (None, mat.constants(msh)):  # numbers, and Constants compiled once
                    expr = mat.viscosity(fem.Constant(msh, dii), fem.Constant(msh, p), q, kind)
                    value = fem.Expression(expr, np.array([[0.5, 0.5]]), comm=MPI.COMM_SELF)
                    got = float(value.eval(msh, cell).ravel()[0])
                    want = float(mat.viscosity_numpy(dii, p, kind))
                    assert got == pytest.approx(want, rel=1e-12), (low_i, kind, dii, p)


def test_flat_silo_discharge_depends_on_the_laws_parameters():
    # every parameter of the law that enters the flow: a coarse flat silo, converged each time
    # (the variants from the base's solution: 6-14 steps instead of 33-86, the same discrete
    # solution to 1e-12)
    comm = MPI.COMM_WORLD
    first = run(case_scene("flat", kinematics="plane"), comm)

    def discharge(**kw):
        result = run(case_scene("flat", kinematics="plane", **kw), comm, start=first.problem)
        assert result.solve.converged and result.solve.residual < 1e-8
        return result.qoi["discharge"]

    assert first.solve.converged and first.solve.residual < 1e-8
    base = first.qoi["discharge"]
    changes = (
        dict(mu_s=0.35),
        dict(mu_2=0.7),
        dict(i0=0.2),
        dict(d=2e-3),
        dict(rho_s=4900.0, solid_fraction=0.3),  # the same bulk density, I up by sqrt(2)
    )
    for kw in changes:
        assert abs(discharge(**kw) / base - 1) > 2e-3, kw
    # at a fixed solid fraction the grain density cancels (I = gdot d / sqrt(phi g h), inertia
    # and weight both scale with rho_b): the volume discharge stays, to the guards' effect
    assert discharge(rho_s=4900.0) == pytest.approx(base, rel=2e-3)
