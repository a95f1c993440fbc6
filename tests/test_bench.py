"""The benchmark runs on a tiny mesh, and the fast path (reuse) equals the plain path."""

import runpy
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx import quantities, wall_peak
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
        values = wall_peak.quantities_of_interest(wall, axis, flux, False)
        qoi.append(np.array(list(values.values())))
    assert np.allclose(qoi[0], qoi[1], rtol=1e-10, atol=0)


def test_the_3d_bench_measures_the_cube_and_fits_its_exponents():
    # one measurement in this process: the cube of 2^3 hexahedra, Q2 x DQ1 unknowns counted
    from silo_dolfinx.reports import bench_3d

    n = 2
    row = bench_3d.measure(n, MPI.COMM_WORLD)
    assert row["ndofs"] == 3 * (2 * n + 1) ** 3 + 8 * n**3
    # the LU events counted: at least one factorisation, at most one a step (in 3D the exact
    # Newton steps keep theirs while GMRES on it converges)
    assert 1 <= row["factorisations"] <= row["steps"] and row["peak_mb"] > 0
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


def test_the_sequencing_section_pairs_the_runs_of_a_level():
    # Synthetic rows (the measurement is a 1M-unknown run): per level the single-level and the
    # sequenced run, in any order; the ratio of their totals against the 0.4x target.
    from silo_dolfinx.reports import bench_report

    def row(r, ndofs, sequenced, total, discharge):
        return dict(
            refinement=r,
            ndofs=ndofs,
            sequenced=sequenced,
            converged=True,
            total_s=total,
            iterations=9,
            discharge=discharge,
            peak_mb_max=100.0,
            companion_s=1.0,
            companion_cells="10;40",
        )

    rows = [row(26, 1056954, True, 90.0, 0.1 * (1 + 2e-9)), row(16, 400834, True, 30.0, 0.1)]
    rows += [row(16, 400834, False, 60.0, 0.1), row(26, 1056954, False, 200.0, 0.1)]
    text = "\n".join(bench_report.sequencing_section(rows))
    assert "| 16 | 400834 | 9 | 60.0 | 10, 40 | 1.0 | 9 | 30.0 | 0.50 | 0.0e+00 |" in text
    assert "| 2.0e-09 |" in text
    assert "0.45x the single-level time (90 s against 200 s): NOT met" in text
    rows[0]["total_s"] = 80.0
    text = "\n".join(bench_report.sequencing_section(rows))
    assert "0.40x the single-level time (80 s against 200 s): met" in text


def _lu_rows():
    # Synthetic 3D LU rows with exact power laws (LU time 1e-8 N^2 on 2 ranks, twice that on 1;
    # memory 100 MB + 1e-3 N^1.5), 30 unknowns per hexahedron.
    rows = []
    for n in (10, 20, 40):
        nd = 30 * n**3
        for ranks, factor in ((1, 2.0), (2, 1.0)):
            rows.append(
                dict(
                    converged=True,
                    ranks=ranks,
                    cells_per_side=n,
                    ndofs=nd,
                    numeric_s_per_factorisation=factor * 1e-8 * nd**2,
                    total_mb=100.0 + (1e-3 * nd**1.5 if n > 10 else 0.0),
                )
            )
    return rows


def test_the_industrial_projection_follows_its_fits():
    # The projection's unknowns, time, memory and ranks follow the power laws of _lu_rows.
    # Caught: a wrong domain share, section count, exponent or rank speed-up.
    import math

    from silo_dolfinx.reports import industrial_3d

    rows = _lu_rows()
    grading = read_rows(Path(__file__).resolve().parents[1] / "docs/accuracy/grading.csv")
    assert industrial_3d.section_counts(4, 2.55) == (40, 52)  # the paper silo's own section
    out, basis = industrial_3d.project(rows, grading, 10.0, 30.0, levels=(4,), gb_per_rank=4.0)
    assert basis["per_cell"] == 30 and basis["speedup"] == pytest.approx(2.0)
    assert basis["k_lu"] == pytest.approx(2.0) and basis["k_mem"] == pytest.approx(1.5, abs=0.02)
    quarter, half = out
    assert quarter["cells"] == pytest.approx(0.25 * math.pi * 40**2 * 61)  # 13 * 4 * 3 / 2.55
    assert half["cells"] == pytest.approx(2 * quarter["cells"])
    for r in out:
        assert r["unknowns"] == pytest.approx(30 * r["cells"])
        assert r["seconds_2_ranks"] == pytest.approx(1e-8 * r["unknowns"] ** 2)
        assert r["gb"] / r["ranks"] <= 4.0 < 2 * r["gb"] / r["ranks"]
        assert r["seconds"] == pytest.approx(r["seconds_2_ranks"] * 2 / r["ranks"])
    assert -7 < quarter["discharge_error"] < -5  # the graded silo at r = 4: -6.1 %


def test_the_low_rank_industrial_projection_follows_its_fits():
    # Synthetic 2-rank low-rank runs whose Newton step on the run's mesh takes 1e-5 N^1.2 s and
    # whose largest rank peaks at 1e-3 N^1.1 MB, at 5 and 8 steps, and back-to-back pairs in
    # which a step is 1.8x slower on one rank: the projection of given sections follows them.
    # A run below the fits' threshold, another variant, a failed run and a 1-rank row among
    # the 2-rank ones are left out.
    # Caught: one rank's memory taken for the total, the run's time instead of a step's, the
    # DQ1 unknowns per hexahedron, the speed-up from another level, the small run in the fit.
    import math

    from silo_dolfinx.reports import industrial_3d

    def run(level, n, steps, ranks=2, factor=1.0, variant="kept_blr", converged=True):
        return dict(
            level=level,
            variant=variant,
            ranks=ranks,
            converged=converged,
            ndofs=n,
            steps=steps,
            companion_s=7.0,
            total_s=7.0 + steps * factor * 1e-5 * n**1.2,
            peak_mb=1e-3 * n**1.1 * (3.0 if n < 1e5 else 1.0),
        )

    two = [run(k, n, st) for k, n, st in ((4, 5e4, 11), (6, 2e5, 5), (8, 4e5, 5), (9, 8e5, 8))]
    two += [run(8, 4e5, 5, variant="kept"), run(10, 1.6e6, 9, converged=False)]
    two += [run(6, 2e5, 5, ranks=1, factor=9.0)]  # in the wrong file: not a speed-up
    pairs = [run(4, 5e4, 11, ranks=1, factor=1.5), run(4, 5e4, 11)]
    pairs += [run(6, 2e5, 5, ranks=1, factor=1.8 * 1.1), run(6, 2e5, 5, factor=1.1)]
    sections = [dict(level=4, domain="quarter (centric)", cells=1e6, discharge_error=-6.0)]
    sections += [dict(level=8, domain="half (eccentric)", cells=1e7, discharge_error=-2.5)]
    out, b = industrial_3d.project_low_rank(two, pairs, sections, per_cell_dq1=34.0)
    assert b["per_cell"] == 30.0 and b["steps"] == (5, 8) and b["fits_from"] == 2e5
    assert b["k_step"] == pytest.approx(1.2) and b["k_mem"] == pytest.approx(1.1)
    assert b["speedup"] == pytest.approx(1.8)
    for r, sec in zip(out, sections, strict=True):
        n = 30.0 * sec["cells"]
        assert r["unknowns"] == pytest.approx(n) and r["level"] == sec["level"]
        assert r["seconds_2_ranks"] == pytest.approx(1e-5 * n**1.2)
        assert r["gb"] == pytest.approx(2 * 1e-3 * n**1.1 / 1e3)
        assert r["gb"] / r["ranks"] <= 4.0 < 2 * r["gb"] / r["ranks"]
        assert r["seconds"] == pytest.approx(
            r["seconds_2_ranks"] / 1.8 ** math.log2(r["ranks"] / 2)
        )
    with pytest.raises(ValueError, match="two converged 2-rank"):
        industrial_3d.project_low_rank(two[:2], pairs, sections, per_cell_dq1=34.0)
    grading = read_rows(Path(__file__).resolve().parents[1] / "docs/accuracy/grading.csv")
    text = industrial_3d.projection(_lu_rows(), grading, two, pairs, levels=(4,))
    assert "block low-rank factors kept" in text and "26.0 unknowns per hexahedron" in text


def test_the_reuse_report_projects_with_the_measured_exponents():
    # Two levels of a variant whose time per Newton step grows as N^1.5 and memory as N^1.25,
    # at 5 and 8 steps: the projection gives those exponents and the values they imply at 1M
    # unknowns; a failed or single row gives none. Caught: the exponents from the wrong pair,
    # total time instead of time per step, the memory of one rank reported as the total.
    from silo_dolfinx.reports import reuse_3d

    rows = [
        dict(
            level=k,
            variant="kept",
            converged=True,
            ndofs=n,
            steps=steps,
            total_s=10.0 + steps * 1e-6 * n**1.5,
            companion_s=10.0,
            peak_mb=1e-3 * n**1.25,
            factorisations=3,
            gmres="3;0",
            qoi_discharge=1.0,
        )
        for k, n, steps in ((6, 2.5e5, 5), (8, 5e5, 8))
    ] + [dict(level=9, variant="kept", converged=False, reason="timeout")]
    text = reuse_3d.projection(rows, "kept")
    step = 1e-6 * 1e9
    assert "N^1.50" in text and "N^1.25" in text
    assert f"{step:.0f} s a step, {5 * step / 60:.0f}-{8 * step / 60:.0f} min" in text
    assert f"and {2 * 1e-3 * 1e6**1.25 / 1e3:.0f} GB" in text
    assert reuse_3d.projection(rows[:1], "kept") is None
    assert "Projected to 1M" in reuse_3d.report(rows)


def test_the_discharge_bench_reports_both_time_ratios():
    # One level, cold and sequenced, with and without inertia: the report gives the cold ratio
    # (3/6 = 0.50) and the sequenced one (4/2 = 2.00, at the 2x target), and "no" past it.
    # Caught: a ratio inverted, the sequenced ratio against the cold run, the verdict dropped.
    from silo_dolfinx.reports.bench_discharge import report

    def row(inertia, sequenced, seconds):
        return dict(
            scene="flat",
            refinement=4,
            inertia=inertia,
            sequenced=sequenced,
            converged=True,
            steps=9,
            seconds=seconds,
            cells=10,
            unknowns=100,
        )

    rows = [row(True, False, 3.0), row(False, False, 6.0), row(True, True, 4.0)]
    line = [ln for ln in report([*rows, row(False, True, 2.0)], 2).splitlines() if "| flat" in ln]
    assert line == [
        "| flat | 4 | 10 | 100 | 9 | 3.0 | 9 | 6.0 | 0.50 | yes | 9 | 4.0 | 9 | 2.0 | "
        "2.00 | yes | yes |"
    ]
    slow = [ln for ln in report([*rows, row(False, True, 1.0)], 2).splitlines() if "| flat" in ln]
    assert "| 4.00 | **no** |" in slow[0]
