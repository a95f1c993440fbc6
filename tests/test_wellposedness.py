"""Ellipticity of the law: the criterion against the symbol, the well-posed law's margin, and the
solver's linearised operator on a patch under refinement."""

import math

import numpy as np
import pytest

from silo_dolfinx.ellipticity import KAPPA, critical_sensitivity, indicator, middle_principal_share
from silo_dolfinx.ellipticity import worst_critical_sensitivity as worst
from silo_dolfinx.materials import GrayStiles, Newtonian, Regularisation

SILO = dict(phi=33.0, m=0.65, gamma=1.0)


def paper(**kw):
    return GrayStiles(**{**SILO, **kw}, law="paper", reg=Regularisation(mu_max=1e12, cap="hard"))


def wellposed(margin=0.1, uncapped=False, **kw):
    caps = dict(mu_max=1e12, cap="hard") if uncapped else {}
    return GrayStiles(**{**SILO, **kw}, margin=margin, reg=Regularisation(**caps))


def tangents(mat, dii, p, kinematics="plane"):
    """r = 1 + dlog mu / dlog gdot and beta' = gdot dmu/dp by central differences."""
    mu = lambda d, q: mat.viscosity_numpy(d, q, kinematics)  # noqa: E731
    h = 1e-6
    r = 1 + 2 * (np.log(mu(dii * (1 + h), p)) - np.log(mu(dii * (1 - h), p))) / (
        math.log1p(h) - math.log1p(-h)
    )
    dp = 1e-6 * np.maximum(np.abs(p), 1e-3)
    beta = 2 * np.sqrt(dii) * (mu(dii, p + dp) - mu(dii, p - dp)) / (2 * dp)
    return r, beta


def stress_tangents(mat, D, p, kinematics="plane"):
    """dS/dD (3x3x3x3) and dS/dp (3x3) of S = 2 mu(D_II, p) D by central differences."""

    def stress(E, q):
        return 2 * mat.viscosity_numpy(0.5 * np.sum(E * E), q, kinematics) * E

    C = np.zeros((3, 3, 3, 3))
    s = 1e-7 * np.abs(D).max()
    for k in range(3):
        for m in range(3):
            E = np.zeros((3, 3))
            E[k, m] += 0.5
            E[m, k] += 0.5
            C[:, :, k, m] = (stress(D + s * E, p) - stress(D - s * E, p)) / (2 * s)
    hp = 1e-6 * max(p, 1.0)
    M = (stress(D, p + hp) - stress(D, p - hp)) / (2 * hp)
    return C, M


def symbol_changes_sign(mat, D, p) -> bool:
    """The 3x3 principal symbol [[-C_ijkl k_j k_l, ((M - I) k)_i], [k, 0]] of the law at (D, p)
    changes sign over in-plane wave directions: computed from S = 2 mu(D_II, p) D alone."""
    C, M = stress_tangents(mat, D, p)
    th = np.linspace(0, math.pi, 721)
    k = np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    Z = np.zeros((len(th), 3, 3))  # one symbol per direction, their determinants at once
    Z[:, :2, :2] = -np.einsum("ijkl,nj,nl->nik", C, k, k)[:, :2, :2]
    Z[:, :2, 2] = (k @ (M - np.eye(3)).T)[:, :2]
    Z[:, 2, :2] = k[:, :2]
    dets = np.linalg.det(Z)
    return dets.min() < 0 < dets.max()


def strain(rate, n33, angle):
    """A deviatoric D of engineering rate `rate` whose unit direction has hoop share n33."""
    b = math.sqrt(1 - 1.5 * n33**2)
    P = np.array([[math.cos(angle), math.sin(angle)], [math.sin(angle), -math.cos(angle)]])
    n = np.zeros((3, 3))
    n[:2, :2] = P * b / math.sqrt(2) - n33 / 2 * np.eye(2)
    n[2, 2] = n33
    return n * rate / math.sqrt(2)


@pytest.mark.parametrize("law", [paper, wellposed])
def test_indicator_agrees_with_the_symbol(law):
    # The closed-form criterion (plane and with a hoop component) against a sign change of the
    # determinant of the symbol built numerically from the law: no normalisation shared.
    mat = law()
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(160):
        p = 10 ** rng.uniform(-1, 1.5)
        rate = 10 ** rng.uniform(-3, 1.5)
        n33 = rng.uniform(-0.5, 0.5) if rng.random() < 0.7 else 0.0
        D = strain(rate, n33, rng.uniform(0, math.pi))
        dii = 0.5 * np.sum(D * D)
        r, beta = tangents(mat, dii, p)
        value = float(indicator(r, beta, n33))
        if abs(value) < 0.02:
            continue  # too close to the boundary for the finite differences
        assert symbol_changes_sign(mat, D, p) == (value > 0), (p, rate, n33, value)
        checked += 1
    assert checked > 120


def symbol_3d_changes_sign(mat, D, p, directions) -> bool:
    """The 4x4 symbol [[-C_ijkl k_j k_l, ((M - I) k)_i], [k_j, 0]] for wave vectors k in every
    direction of space (rows of ``directions``) changes sign."""
    C, M = stress_tangents(mat, D, p, "3d")
    n = len(directions)
    Z = np.zeros((n, 4, 4))
    Z[:, :3, :3] = -np.einsum("ijkl,nj,nl->nik", C, directions, directions)
    Z[:, :3, 3] = directions @ (M - np.eye(3)).T
    Z[:, 3, :3] = directions
    dets = np.linalg.det(Z)
    return dets.min() < 0 < dets.max()


def hemisphere(count):
    """Nearly uniform unit vectors with z >= 0 (the symbol is even in k): a Fibonacci lattice."""
    i = np.arange(count) + 0.5
    z = i / count
    phi = math.pi * (1 + math.sqrt(5)) * i
    rho = np.sqrt(1 - z**2)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


@pytest.mark.parametrize("law", [paper, wellposed])
def test_3d_indicator_agrees_with_the_symbol(law):
    # A general 3D state (random principal values and axes), wave vectors over the whole
    # sphere: the indicator with the middle principal value as its n_33 against the symbol.
    # Mutations caught: n_33 taken as the largest principal value, as D_33, or as 0.
    mat = law()
    rng = np.random.default_rng(11)
    directions = hemisphere(4000)
    checked = wrong = 0
    worst = -math.inf
    for _ in range(120):
        p = 10 ** rng.uniform(-1, 1.5)
        rate = 10 ** rng.uniform(-3, 1.5)
        axes, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        values = rng.normal(size=3)
        values -= values.mean()
        n = axes @ np.diag(values / np.linalg.norm(values)) @ axes.T
        D = n * rate / math.sqrt(2)
        r, beta = tangents(mat, 0.5 * np.sum(D * D), p, "3d")
        middle = float(middle_principal_share(D))
        assert abs(middle) <= 1 / math.sqrt(6) + 1e-12
        value = float(indicator(r, beta, middle))
        if abs(value) < 0.05:
            continue  # too close to the boundary for the finite differences and the lattice
        assert symbol_3d_changes_sign(mat, D, p, directions) == (value > 0), (p, rate, value)
        checked += 1
        largest = np.linalg.eigvalsh(n)[2] * (1 if beta >= 0 else -1)
        wrong += any((float(indicator(r, beta, v)) > 0) != (value > 0) for v in (0.0, largest))
        worst = max(worst, value)
    assert checked > 80
    if law is paper:  # ill-posed states, where the middle value is the one that decides
        assert wrong >= 5 and worst > 0
    else:  # with the 3D constant the well-posed law is elliptic in every direction
        assert worst < 0


def test_the_solvers_3d_indicator_is_the_criterion():
    # The solver's per-cell indicator on hexahedra (the UFL middle principal value of
    # cell_law) at homogeneous 3D states u = G x against the closed form at the numpy law's
    # tangents and ellipticity.middle_principal_share. Fails with n_33 = D_33 or 0 in 3D.
    from mpi4py import MPI

    from silo_dolfinx.meshes import ChannelGeometry
    from silo_dolfinx.mixed_problem import MixedProblem
    from silo_dolfinx.reports.verification import mms_mesh
    from silo_dolfinx.scene import Scene

    mat = paper()
    zero = lambda x: np.zeros((3, x.shape[1]))  # noqa: E731
    scene = Scene("patch", "3d", ChannelGeometry(), mat, prescribed={"outlet": zero})
    pb = MixedProblem(mms_mesh(2, "3d", MPI.COMM_WORLD), scene)
    rng = np.random.default_rng(5)
    ill = 0
    for _ in range(12):
        p, rate = 10 ** rng.uniform(-1, 1.5), 10 ** rng.uniform(-4, -1)
        axes, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        values = rng.normal(size=3)
        values -= values.mean()
        G = rate / math.sqrt(2) * axes @ np.diag(values / np.linalg.norm(values)) @ axes.T
        pb.w.sub(0).interpolate(lambda x, G=G: G @ x)
        pb.w.sub(1).interpolate(lambda x, p=p: np.full(x.shape[1], p))
        pb.w.x.scatter_forward()
        r, beta = tangents(mat, 0.5 * np.sum(G * G), p, "3d")
        want = float(indicator(r, beta, middle_principal_share(G)))
        got = pb.law.indicator()
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-7)
        ill += want > 0
    assert 2 <= ill <= 10  # both kinds of state were checked


def test_worst_strain_direction():
    r = np.array([1e-3, 0.02, 0.1, 0.3, 0.5])
    for kind, kappa in KAPPA.items():
        np.testing.assert_allclose(worst(r, kind) ** 2 / (r * (1 - r)), kappa, rtol=2e-3)
    # hoop shortening lowers the threshold below the plane value, hoop stretching raises it
    assert float(critical_sensitivity(0.05, -0.05)) < float(critical_sensitivity(0.05, 0.0))
    assert float(critical_sensitivity(0.05, 0.05)) > float(critical_sensitivity(0.05, 0.0))


GRID_P = np.logspace(-4, 3, 71)
GRID_RATE = np.logspace(-6, 4, 101)


@pytest.mark.parametrize("kinematics", ["plane", "axisymmetric"])
@pytest.mark.parametrize("m", [0.02, 0.1, 0.2, 0.4, 0.65, 1.0, 1.5, 2.0])
def test_wellposed_law_keeps_its_margin(kinematics, m):
    G, P = np.meshgrid(GRID_RATE, GRID_P)
    dii = (G / 2) ** 2
    ratio = {}
    for name, mat in (("paper", paper(m=m)), ("wellposed", wellposed(m=m))):
        r, beta = tangents(mat, dii, P, kinematics)
        ratio[name] = beta**2 / worst(r, kinematics) ** 2
    assert ratio["paper"].max() > 1.5  # eq. 19 itself is ill-posed on this grid
    assert ratio["wellposed"].max() <= 0.9 * (1 + 3e-3)  # margin 0.1 kept everywhere
    if m >= 0.4:  # the pivot is built with the margin itself: it is used, no larger change
        assert ratio["wellposed"].max() >= 0.85


def test_wellposed_law_is_eq19_where_elliptic_and_c1_at_the_pivot():
    mat, raw = wellposed(uncapped=True), paper()
    p = np.full(2001, 15.0)
    rate = np.logspace(-3, 2, 2001)
    dii = (rate / 2) ** 2
    mu, mu_raw = mat.viscosity_numpy(dii, p), raw.viscosity_numpy(dii, p)
    r, beta = tangents(raw, dii, p)
    keeps = beta**2 <= 0.9 * KAPPA["plane"] * r * (1 - r)
    assert keeps.any() and (~keeps).any()
    np.testing.assert_allclose(mu[keeps], mu_raw[keeps], rtol=1e-14)
    assert np.all(mu[~keeps] < mu_raw[~keeps])  # the creep law is softer below the pivot
    # C^1 at the pivot: no jump in mu or in its rate sensitivity between neighbouring rates
    lm = np.log(mu)
    slope = np.diff(lm) / np.diff(np.log(rate))
    assert np.max(np.abs(np.diff(slope))) < 2e-3


def test_constant_viscosity_is_elliptic():
    assert float(indicator(1.0, 0.0)) == pytest.approx(-1.0)
    assert Newtonian(2.0).viscosity_numpy(np.ones(3), np.ones(3)).tolist() == [2.0] * 3


def test_linearised_operator_on_a_patch_under_refinement():
    # The solver's own exact Jacobian (Q2 / DQ1 mixed form, eq. 52) at a homogeneous shear,
    # smallest singular value in the problem's (viscosity-weighted) norms. Two states of eq. 19
    # with the same rate sensitivity r = 0.05 (J = 1/9) differ only in beta': the elliptic one
    # (p = 3 kPa) falls like a Newtonian fluid (the pair's inf-sup constant, order ~1 in h),
    # the ill-posed one (p = 0.05 kPa) much faster; the well-posed law at that state does not.
    from mpi4py import MPI

    from silo_dolfinx.reports.patch import PatchState, observed_order, singular_values

    uncapped = paper()
    low, high = (PatchState.at_rate_ratio(uncapped, p, 1.0 / 9.0) for p in (0.05, 3.0))
    fixed_law = wellposed(uncapped=True)
    cases = [(Newtonian(1.0), high), (uncapped, low), (uncapped, high), (fixed_law, low)]
    # each patch is a one-rank dense problem: under mpiexec the ranks share the eight of them
    jobs = [(i, n) for n in (12, 8) for i in range(len(cases))]  # two of each size a rank
    comm = MPI.COMM_WORLD
    mine = {job: singular_values(*cases[job[0]], job[1]) for job in jobs[comm.rank :: comm.size]}
    patches = {k: v for part in comm.allgather(mine) for k, v in part.items()}

    def order(i):
        a, b = patches[i, 8], patches[i, 12]
        assert a.pressure_modes == b.pressure_modes == 2
        return observed_order(a, b), a.indicator

    (newtonian, _), (ill, ind_ill), (ell, ind_ell), (fixed, ind_fixed) = map(order, range(4))
    assert ind_ill > 1 and ind_ell < -0.2 and ind_fixed < -0.1
    assert 0.6 < newtonian < 1.2
    assert ill > newtonian + 1.0
    assert ell < newtonian + 0.3 and fixed < newtonian + 0.3


def test_every_run_reports_its_ellipticity(caplog):
    # The paper's law leaves a large share of the default silo ill-posed: the run says so in
    # its record, its per-cell field and a warning; the default law leaves no cell ill-posed.
    from mpi4py import MPI

    from silo_dolfinx.cases import case_scene
    from silo_dolfinx.simulation import run

    comm = MPI.COMM_WORLD
    with caplog.at_level("WARNING", logger="silo_dolfinx.simulation"):
        paper_run = run(case_scene("silo", law="paper"), comm)
    record = paper_run.wellposedness
    assert (record["law"], record["margin"], record["cell_mean"]) == ("paper", None, "arithmetic")
    assert 0.2 < record["ill_posed_share"]["bulk"] < 0.6
    assert 0.2 < record["ill_posed_share"]["wall_layer"] < 0.8
    owned = paper_run.problem.tagged.mesh.topology.index_map(2).size_local
    field = paper_run.ellipticity.x.array[:owned]
    assert (
        comm.allreduce(int(np.count_nonzero(field >= 0)), op=MPI.SUM) == record["ill_posed_cells"]
    )
    if comm.rank == 0:
        assert any("not elliptic" in r.getMessage() for r in caplog.records)
        # [trust] item 3: the start picks one of its discrete solutions (docs/wellposedness.md)
        assert any("more than one solution" in r.getMessage() for r in caplog.records)
    assert "more than one solution" in record["more_than_one_solution"]
    default = run(case_scene("silo"), comm).wellposedness
    assert default["more_than_one_solution"] is None
    assert (default["law"], default["margin"], default["cell_mean"]) == (
        "wellposed",
        0.1,
        "geometric",
    )
    assert default["ill_posed_cells"] == 0 and default["max_indicator"] < 0


@pytest.mark.parametrize("kinematics", ["plane", "axisymmetric"])
@pytest.mark.parametrize("c, m", [(1.0, 0.65), (5.0, 0.65), (20.0, 0.65), (5.0, 1.5)])
def test_wellposed_law_with_cohesion(kinematics, c, m):
    # Below p = c eq. 9's yield term is negative and eq. 19 loses ellipticity where its radicand
    # vanishes (W0: Y = 0 there); just above p = c the pivot J_1(p) varies steeply, which the
    # pivot margin delta' covers. The margin is kept over the whole pressure range.
    p = np.concatenate([np.linspace(-0.99 * c, 0.999 * c, 40), c * (1 + np.logspace(-4, 0.3, 80))])
    p = np.concatenate([p, np.logspace(np.log10(3 * c), 3, 30)])
    G, P = np.meshgrid(GRID_RATE, p)
    dii = (G / 2) ** 2
    ratio = {}
    for name, mat in (("paper", paper(c=c, m=m)), ("wellposed", wellposed(c=c, m=m))):
        r, beta = tangents(mat, dii, P, kinematics)
        ratio[name] = beta**2 / worst(r, kinematics) ** 2
    assert np.nanmax(ratio["wellposed"]) <= 0.9 * (1 + 3e-3)
    assert np.nanmax(ratio["paper"]) > 1.5
    below = P < c
    assert np.nanmax(ratio["wellposed"][below]) < 1e-12  # W0: rate-only below p = c


def test_a_nearly_rigid_run_is_flagged(caplog):
    # The paper's law leaves the paper's 130-element hopper nearly rigid (about 92 % of the cells at
    # the cap): the run warns and flags it; the well-posed law's hopper flows, unflagged.
    from mpi4py import MPI

    from silo_dolfinx.cases import case_scene
    from silo_dolfinx.simulation import run

    with caplog.at_level("WARNING", logger="silo_dolfinx.simulation"):
        rigid = run(case_scene("hopper", law="paper", row_grading=1.0), MPI.COMM_WORLD).rigidity
    assert rigid["mostly_rigid"] and rigid["cells_at_cap_share"] > 0.8
    if MPI.COMM_WORLD.rank == 0:
        assert any("viscosity cap" in r.getMessage() for r in caplog.records)
    flowing = run(case_scene("hopper", row_grading=1.0), MPI.COMM_WORLD).rigidity
    assert not flowing["mostly_rigid"] and flowing["cells_at_cap_share"] < 0.2
