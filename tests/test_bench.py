"""The benchmark runs on a tiny mesh, and the fast path (reuse) equals the plain path."""

import runpy
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx import quantities
from silo_dolfinx.cases import case_scene
from silo_dolfinx.mixed_problem import MixedProblem
from silo_dolfinx.newton import solve_newton
from silo_dolfinx.reports import bench, bench_jobs, rates
from silo_dolfinx.simulation import build_mesh
from silo_dolfinx.tables import read_rows

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench.py"


def test_measure_counts_one_symbolic_factorisation():
    comm = MPI.COMM_WORLD
    row = bench.measure(1, comm)
    assert row["converged"] and row["ranks"] == comm.size
    assert row["symbolic_count"] == 1  # the MUMPS analysis is reused by every solve
    assert row["numeric_count"] == row["linear_solves"] >= row["iterations"]
    per_it = [row[f"{p}_s_per_it"] for p in bench.PHASES if p != "krylov"]
    assert all(v >= 0 for v in per_it) and row["numeric_s_per_it"] > 0
    assert 0 < row["overhead_ratio"] < 100 and row["peak_mb_max"] > 10


def test_fit_exponent_recovers_a_power_law():
    n = np.array([1e3, 1e4, 1e5])
    assert rates.fit_exponent(n, 3e-7 * n**1.5) == pytest.approx(1.5, abs=1e-12)
    assert np.isnan(rates.fit_exponent([1e3], [1.0]))


def test_bench_script_on_a_tiny_mesh(mpi_tmp_path, on_rank0):
    out = mpi_tmp_path / "bench"
    args = ["--out", str(out), "--levels", "1", "--ranks", "1,2", "--linear-levels", "1"]
    # the script launches its own mpiexec jobs (1 and 2 ranks)
    code = on_rank0(lambda: runpy.run_path(str(SCRIPT))["main"](args + ["--ceiling-level", "1"]))
    assert code == 0
    rows = read_rows(out / "bench.csv")
    assert [(r["ranks"], r["converged"]) for r in rows] == [(1, True), (2, True)]
    assert rows[0]["ndofs"] == rows[1]["ndofs"]
    # the same discrete problem on 1 and 2 ranks
    rel = abs(rows[0]["max_wall_stress_kPa"] / rows[1]["max_wall_stress_kPa"] - 1)
    assert rel < 1e-8
    linear = read_rows(out / "linear.csv")
    assert {r["viscosity"] for r in linear} == {"constant mu0", "converged"}
    # with its rigid-body modes GAMG makes the field split converge on the constant-mu0 system
    first = next(r for r in linear if r["viscosity"] == "constant mu0")
    assert first["fieldsplit_converged"] and first["fieldsplit_iterations"] < 500
    text = (out / "bench.md").read_text()
    assert "## Cost exponents" in text and "| 1 | 2 | default | 1654 |" in text
    # the ceiling: one run alone and two at once, all the same discrete problem
    ceiling = read_rows(out / "ceiling.csv")
    assert [r["mode"] for r in ceiling] == ["alone", "concurrent", "concurrent"]
    stress = [r["max_wall_stress_kPa"] for r in ceiling]
    assert max(stress) - min(stress) < 1e-10 * stress[0]
    assert 0 < bench_jobs.ceiling_speedup(ceiling) < 4
    assert "## The machine's ceiling for the 2-rank speed-up" in text


def test_fast_path_equals_plain_path():
    scene = case_scene("silo")
    qoi = []
    for reuse in (True, False):
        pb = MixedProblem(build_mesh(scene, MPI.COMM_WORLD), scene, reuse=reuse)
        res = solve_newton(pb, scene.numerics.mu0)
        assert res.converged
        wall, axis = quantities.wall_stress(pb), quantities.axis_velocity(pb)
        flux = quantities.boundary_flux(pb, "outlet")
        values = quantities.quantities_of_interest(wall, axis, flux, False)
        qoi.append(np.array(list(values.values())))
    assert np.allclose(qoi[0], qoi[1], rtol=1e-10, atol=0)


def test_the_3d_bench_measures_the_cube_and_fits_its_exponents():
    # one measurement in this process: the cube of 2^3 hexahedra, Q2 x DQ1 unknowns counted
    from silo_dolfinx.reports import bench_3d

    n = 2
    row = bench_3d.measure(n, MPI.COMM_WORLD)
    assert row["ndofs"] == 3 * (2 * n + 1) ** 3 + 8 * n**3
    assert row["factorisations"] >= row["steps"] > 0 and row["peak_mb"] > 0
    # the report's fit on a synthetic power law: LU ~ N^2, memory above the smallest ~ N^1.3
    synthetic = [dict(row, ndofs=1e4, numeric_s_per_factorisation=1.0, total_mb=300.0)]
    for nd in (3e4, 6e4, 1.2e5):
        cost, mem = 1e-8 * nd**2, 300.0 + 1e-3 * nd**1.3
        synthetic.append(dict(row, ndofs=nd, numeric_s_per_factorisation=cost, total_mb=mem))
    synthetic = [dict(r, ranks=1) for r in synthetic]
    text = bench_3d.report(synthetic)
    assert "| 1 | 3 | 2.00 | 1.30 |" in text
    # 1M unknowns: 1e-8 (1e6)^2 = 1e4 s per factorisation
    assert "1M unknowns in 3D would take 10000 s per numeric factorisation" in text
