"""Inertia: the convective term through the solver's own forms, exact flows, the Froude number.

The manufactured solution carries the solver's own convective term in its load, so it checks
the discretisation (orders unchanged with inertia). The two Navier-Stokes flows without body
force (Kovasznay, and the potential stagnation flow, plane and axisymmetric) are loaded only by
their exact traction on the free top: a wrong convective term fails them (the transposed
gradient fails Kovasznay, a missing r weight the axisymmetric stagnation flow: both tried).
"""

import logging

from mpi4py import MPI

import pytest

from silo_dolfinx.cases import case_scene
from silo_dolfinx.errors import RangeError
from silo_dolfinx.materials import Newtonian
from silo_dolfinx.reports.rates import observed_rates
from silo_dolfinx.reports.verification import ZETA_3D, solve_mms
from silo_dolfinx.simulation import run


@pytest.mark.parametrize("kinematics", ["plane", "axisymmetric"])
def test_manufactured_orders_unchanged_with_inertia(kinematics):
    # rho = 1000 kg/m^3: the convective term is as large as the viscous one (mu ~ 1 kPa s)
    # as test_verification's pair (12, 24 cells: both rates within 0.08 of their order)
    res = [solve_mms(n, kinematics, viscosity="geometric", density=1000.0) for n in (12, 24)]
    assert abs(observed_rates(res, "u_l2")[-1] - 2.0) <= 0.2
    assert abs(observed_rates(res, "u_h1")[-1] - 1.0) <= 0.2


def test_kovasznay_flow():
    # Re = 20, Newtonian, Q2 / DQ1: u L2 order 3 and H1 2; the exact traction on top only
    res = [
        solve_mms(n, "plane", material=Newtonian(1.0), density=2e4, solution="kovasznay")
        for n in (8, 16)
    ]
    assert observed_rates(res, "u_l2")[-1] > 2.7 and observed_rates(res, "u_h1")[-1] > 1.8
    assert res[-1].u_l2 < 3e-4


def test_kovasznay_flow_in_3d_in_a_rotated_frame():
    # [3d]: the plane flow in a frame none of whose axes is a coordinate direction (every
    # velocity component and gradient direction carries it), hexahedra, Q2 / P1disc (the 3D
    # default), loaded by its exact traction on the top alone. Measured at 3 -> 6 cells a side:
    # orders 2.98 (u L2), 2.05 (u H1), 2.02 (p L2). Caught: the transposed gradient (Newton
    # stalls at a residual of 2), the convective term dropped (a Stokes flow).
    res = [
        solve_mms(
            n,
            "3d",
            material=Newtonian(1.0),
            density=2e4,
            solution="kovasznay",
            zeta=ZETA_3D,
            pressure_element="p1",
        )
        for n in (3, 6)
    ]
    assert observed_rates(res, "u_l2")[-1] > 2.7 and observed_rates(res, "u_h1")[-1] > 1.8
    assert observed_rates(res, "p_l2")[-1] > 1.8
    assert res[-1].u_l2 < 2.5e-3


@pytest.mark.parametrize("kinematics", ["plane", "axisymmetric"])
def test_potential_stagnation_flow_with_the_bernoulli_pressure(kinematics):
    res = [
        solve_mms(n, kinematics, material=Newtonian(1.0), density=1e3, solution="stagnation")
        for n in (4, 8)
    ]
    assert res[-1].u_l2 < 2e-6 and observed_rates(res, "u_l2")[-1] > 3.0
    assert observed_rates(res, "p_l2")[-1] > 1.8


def test_inertia_caps_the_fluidity_set_discharge_and_reports_the_froude_number(caplog):
    # The paper's silo at gamma = 10: without inertia the outlet Froude number is ~13 and the
    # run says that the slow-flow assumption fails; with inertia the discharge drops by more
    # than half (it no longer scales with the fitted fluidity) and the wall stress stays.
    comm = MPI.COMM_WORLD
    with caplog.at_level(logging.WARNING, logger="silo_dolfinx"):
        off = run(case_scene("silo", gamma=10.0), comm)
    on = run(case_scene("silo", gamma=10.0, inertia=True), comm)
    assert off.inertia["outlet_froude"] > 5 and off.inertia["quasi_static_violated"]
    assert not on.inertia["quasi_static_violated"] and on.inertia["inertia"]
    if comm.rank == 0:
        assert "quasi-static" in caplog.text
    assert on.qoi["discharge"] < 0.5 * off.qoi["discharge"]
    assert on.qoi["max_wall_stress_kPa"] == pytest.approx(off.qoi["max_wall_stress_kPa"], rel=0.02)
    assert on.solve.converged and on.solve.residual < 1e-8
    assert off.inertia["outlet_size_m"] == pytest.approx(0.2)
    v = off.qoi["axis_velocity_outlet_m_s"]
    assert off.inertia["outlet_froude"] == pytest.approx(v**2 / (9.81 * 0.2))


def test_inertia_needs_the_newton_solver():
    with pytest.raises(RangeError, match="inertia"):
        case_scene("silo", inertia=True, solver="picard")


def test_mu_i_keeps_inertia_on_unless_told_otherwise():
    # Without inertia nothing but the viscosity floor holds mu(I)'s free outlet (the paper's
    # hopper: 6600 m/s): --law mu-i turns it on in every case; --inertia off stays possible.
    assert case_scene("hopper", law="mu-i").inertia and case_scene("silo", law="mu-i").inertia
    assert not case_scene("hopper", law="mu-i", inertia=False).inertia
    assert not case_scene("hopper").inertia
