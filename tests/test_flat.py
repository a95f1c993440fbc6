"""The flat-bottomed silo: its mesh and groups, a converged mu(I) discharge, the command line."""

import json
import math

from mpi4py import MPI

import numpy as np
import pytest
import ufl
from dolfinx import fem

from silo_dolfinx.cases import case_scene
from silo_dolfinx.cli import main as cli_main
from silo_dolfinx.companions import run_with_error_bar
from silo_dolfinx.error_bar import companion_geometry
from silo_dolfinx.errors import RangeError
from silo_dolfinx.meshes import FlatSiloGeometry
from silo_dolfinx.simulation import build_mesh, run


def _measure(tagged, what, group=None, r_weight=False):
    mesh = tagged.mesh
    data = tagged.facet_tags if what == "ds" else tagged.cell_tags
    m = ufl.Measure(what, domain=mesh, subdomain_data=data)
    m = m(tagged.groups[group][1]) if group else m
    w = ufl.SpatialCoordinate(mesh)[0] if r_weight else 1.0
    return mesh.comm.allreduce(fem.assemble_scalar(fem.form(w * m)), op=MPI.SUM)


@pytest.mark.parametrize("extension", [0.0, 0.02])
def test_mesh_groups_and_sizes(extension):
    g = FlatSiloGeometry(outlet_extension=extension, refinement=2)
    tagged = build_mesh(case_scene("flat", geometry=g), MPI.COMM_WORLD)
    assert tagged.num_cells == g.num_cells
    a, e, h = g.orifice_width / 2, g.width / 2, g.fill_height
    # the cylinder's volume (over 2 pi) and the jet's, and each boundary where it belongs
    assert _measure(tagged, "dx", r_weight=True) == pytest.approx(
        e**2 * h / 2 + a**2 * extension / 2
    )
    assert _measure(tagged, "ds", "floor") == pytest.approx(e - a)
    assert _measure(tagged, "ds", "wall") == pytest.approx(h)
    assert _measure(tagged, "ds", "top") == pytest.approx(e)
    assert _measure(tagged, "ds", "outlet") == pytest.approx(a + extension)
    assert _measure(tagged, "ds", "axis") == pytest.approx(h + extension)
    layer = _measure(tagged, "dx", "wall_layer")
    t = g.layer_thickness
    assert layer == pytest.approx(t * (e - a) + t * (h - t))


def test_companion_and_range_errors():
    half = companion_geometry(FlatSiloGeometry(refinement=4))
    assert (half.n_orifice, half.n_floor, half.n_height, half.refinement) == (12, 16, 24, 1)
    with pytest.raises(RangeError, match="orifice_width"):
        FlatSiloGeometry(orifice_width=0.3)
    with pytest.raises(RangeError, match="outlet_extension"):
        FlatSiloGeometry(outlet_extension=-1.0)
    with pytest.raises(ValueError, match="--rho cannot be given with --law mu-i"):
        case_scene("flat", rho=1500.0)


@pytest.fixture(scope="module")
def cold():
    """The default flat silo (refinement 1), solved from mu0 by the floor continuation."""
    return run(case_scene("flat"), MPI.COMM_WORLD)


def test_mu_i_discharge_conserves_mass_and_sticks_to_the_floor(cold):
    result = cold
    assert result.solve.converged and result.solve.residual < 1e-8
    q = result.qoi["discharge"]
    assert result.top_flux == pytest.approx(q, rel=1e-5)  # penalty: div u = -p / (zeta mu)
    # Beverloo's order of magnitude (C 0.58, k 1.5, glass beads) within a factor 2
    d, dia = 0.53e-3, 0.03
    beverloo = 0.58 * math.sqrt(9.81) * (dia - 1.5 * d) ** 2.5
    assert 0.5 < q / beverloo < 2.0
    # no slip on the floor: the velocity vanishes at its nodes
    pb = result.problem
    V = pb.V
    dofs = fem.locate_dofs_topological(V, 1, pb.tagged.facets("floor"))
    bs = V.dofmap.index_map_bs
    values = np.concatenate([pb.u.x.array[dofs * bs + i] for i in range(bs)])
    assert np.abs(values).max(initial=0.0) == 0.0
    assert result.inertia["inertia"] and result.inertia["outlet_froude"] > 0.5
    assert result.flow_pattern is None


def test_cli_runs_the_flat_case(mpi_tmp_path):
    out = mpi_tmp_path / "flat"
    code = cli_main(
        ["run", "flat", "--out", str(out), "--kinematics", "plane", "--outputs", "summary"]
    )
    assert code == 0
    MPI.COMM_WORLD.Barrier()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"]["bulk"]["type"] == "MuI"
    assert summary["inertia"]["inertia"] is True
    assert summary["wellposedness"]["law"] == "mu-i"
    assert "floor continuation" in summary["reason"]


def test_a_run_without_error_bar_starts_from_the_coarser_mesh():
    # refinement 2: the same converged flow as from scratch, in fewer steps on the run's mesh;
    # a mutation that drops the start (or starts from a wrong state) fails here
    scene = case_scene("flat", refinement=2)
    cold = run(scene, MPI.COMM_WORLD)
    assert "floor continuation" in cold.solve.reason
    result = run_with_error_bar(scene, MPI.COMM_WORLD, "off")
    assert result.solve.converged and "coarser mesh (195 cells)" in result.solve.reason
    assert result.solve.iterations < cold.solve.iterations
    assert result.qoi_error is None and set(result.error_bar["sequenced_from_cells"]) == {"half"}
    for key, value in cold.qoi.items():
        assert result.qoi[key] == pytest.approx(value, rel=1e-5, abs=1e-9), key


def test_the_top_surcharge_enters_both_problems():
    # a surcharge q on the free top adds q to the wall normal stress at the top of the bin, in
    # the mixed (Newton) and in the penalty (Picard) problem alike
    comm = MPI.COMM_WORLD
    for solver in ("newton", "picard"):
        kw = dict(solver=solver, epsilon=1e-3) if solver == "picard" else {}
        low, high = (run(case_scene("silo", top_pressure=q, **kw), comm).wall for q in (0.0, 2.0))
        top = np.argmax(low[:, 0])
        assert high[top, 2] - low[top, 2] == pytest.approx(2.0, rel=0.25), solver
    with pytest.raises(RangeError, match="top_pressure"):
        case_scene("silo", top_pressure=-1.0)
