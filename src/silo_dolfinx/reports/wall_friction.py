"""[walls] item 2: why the wall layer does not mobilise tan(phi_w), and the bin's K, with numbers.

For each case the bin wall's measured ratios (:mod:`silo_dolfinx.wall_ratios`) against the
law's simple-shear ratio at the wall cell's own p and shear rate; Janssen's slice balance with
the model's own K(z) and tau/sigma_n(z) against the model's sigma_n (the closure); and the
split of the model's difference with EN 1991-4's Janssen pressure into its wall-friction and
its K parts. Units: m, kPa, s.
"""

from __future__ import annotations

import math

from mpi4py import MPI

import numpy as np

from ..cases import case_scene
from ..quantities import VERTICAL
from ..quantities import WALL as C
from ..simulation import run
from ..standards import lateral_pressure_ratio
from ..tables import markdown_table
from ..wall_peak import corner_facets
from ..wall_ratios import janssen_closure, simple_shear_friction
from .hopper_pressures import CASES as DESIGN_CASES

DESIGNER = DESIGN_CASES["designer silo"]
#: name -> (case, overrides, heights of the table rows in m): the paper's silo with its default
#: wall (phi_w = phi) and with phi_w = 20 deg (the numbers of the issue), and the designer silo
#: of docs/design/hopper_pressures.md (a circular bin over a cone).
CASES = {
    "paper silo": ("silo", {}, (2.2, 2.0, 1.5, 1.1, 0.9)),
    "paper silo, phi_w = 20": ("silo", {"phi_wall": 20.0}, (2.2, 2.0, 1.5, 1.1, 0.9)),
    "designer silo": (*DESIGNER, (4.8, 4.5, 3.5, 2.5)),
}
#: The closure is judged below this share of the bin height from the free surface, where
#: sigma_n -> 0 and the ratios have no meaning.
SURFACE_SHARE = 0.1


def bin_rows(result) -> dict:
    """The bin wall's columns (vertical wall facets, sigma_n > 0), top first, and its scales."""
    mesh = result.problem.tagged.mesh
    top = result.problem.comm.allreduce(float(mesh.geometry.x[:, 1].max()), op=MPI.MAX)
    w = result.wall
    part = (np.abs(w[:, C.n_y]) < VERTICAL) & np.isfinite(w[:, C.K])
    b = w[part][::-1]
    scene = result.scene
    reach = float(np.abs(b[0, 1]))
    axisymmetric = result.problem.kin.axisymmetric
    return dict(
        rows=b,
        top=top,
        bottom=float(b[:, 0].min()),
        hydraulic_radius=reach / 2 if axisymmetric else reach,
        unit_weight=scene.rho_g,
        top_pressure=scene.top_pressure,
        kinematics=scene.kinematics,
    )


def analyse(name: str, result) -> dict:
    """Measured and explained ratios of one run's bin wall (every rank returns the same)."""
    s = bin_rows(result)
    b = s["rows"]
    scene = result.scene
    phi = scene.bulk.friction_angle_deg
    wall = scene.wall or scene.bulk
    mu_w = math.tan(math.radians(wall.friction_angle_deg))
    k_en = lateral_pressure_ratio(phi)
    rate = 2 * np.sqrt(b[:, C.dii])  # gdot = 2 sqrt(D_II) in simple shear
    layer = scene.wall_friction == "layer"
    shear = simple_shear_friction(wall, b[:, 3], rate, s["kinematics"]) if layer else None
    static = math.sin(math.radians(wall.friction_angle_deg)) * b[:, 3] ** ((wall.m - 1) / 2)
    args = (b[:, 0], s["top"])
    scales = (s["hydraulic_radius"], s["unit_weight"], s["top_pressure"])
    ones = np.ones(b.shape[0])
    closure = {
        "model K, model mu": janssen_closure(*args, b[:, C.friction], b[:, C.K], *scales),
        "EN K, EN mu": janssen_closure(*args, mu_w * ones, k_en * ones, *scales),
        "model K, EN mu": janssen_closure(*args, mu_w * ones, b[:, C.K], *scales),
        "EN K, model mu": janssen_closure(*args, b[:, C.friction], k_en * ones, *scales),
    }
    judged = (s["top"] - b[:, 0]) > SURFACE_SHARE * (s["top"] - s["bottom"])
    error = closure["model K, model mu"] / b[:, 2] - 1
    return dict(
        name=name,
        wall_friction=scene.wall_friction,
        sliding=sliding_deviation(result),
        iterations=result.solve.iterations,
        seconds=result.wall_time_s,
        ncells=result.problem.tagged.num_cells,
        converged=result.solve.converged,
        mu_w=mu_w,
        k_en=k_en,
        m=wall.m,
        gamma=wall.gamma,
        phi_w=wall.friction_angle_deg,
        rows=b,
        rate=rate,
        shear=shear,
        static=static,
        closure=closure,
        closure_max_error=float(np.max(np.abs(error[judged]))),
        judged_from=float(b[judged, 0].max()),
        averages=result.wall_ratios["bin"],
        hopper=result.wall_ratios["hopper"],
        qoi=result.qoi,
    )


def sliding_deviation(result) -> dict:
    """Where the wall slides (|slip| > 10 slip speeds, loaded, not a corner), tau/sigma_n.

    Corner facets (at the outlet, at a bend of the wall, at the free surface) hold a change of
    sigma_n's sign or of the wall's direction along the facet; a facet is loaded where sigma_n
    is at least LOADED of the peak (at the free surface sigma_n -> 0 and the ratio of two
    vanishing numbers says nothing of the friction: 0.007 kPa there at r = 8). Returns the
    share of the wall's facets that slide and the largest |tau/sigma_n / tan(phi_w) - 1| over
    them (None where nothing slides or the wall does not slip).
    """
    w, scene = result.wall, result.scene
    if scene.wall_friction != "coulomb":
        return {"share": 0.0, "max_deviation": None}
    sliding = np.abs(w[:, C.slip]) > 10 * result.problem.slip_constant.value
    sliding &= w[:, C.sigma_n] >= LOADED * w[:, C.sigma_n].max()
    sliding[corner_facets(w)] = False
    dev = np.abs(w[sliding, C.friction] / scene.wall_friction_coefficient - 1)
    return {
        "share": float(np.count_nonzero(sliding) / w.shape[0]),
        "max_deviation": float(dev.max()) if dev.size else None,
    }


#: A wall facet carries load where its sigma_n is at least this share of the peak.
LOADED = 0.05
#: The two walls: the paper's layer and the Coulomb wall ([walls] item 3).
WALLS = ("layer", "coulomb")


def run_cases(refinement: int, comm: MPI.Comm = MPI.COMM_WORLD) -> list[tuple[dict, tuple]]:
    """Solve every case with both walls at ``refinement``; (analysis, table heights) each."""
    out = []
    for name, (case, params, heights) in CASES.items():
        for wall in WALLS:
            scene = case_scene(case, refinement=refinement, wall_friction=wall, **params)
            result = run(scene, comm)
            out.append((analyse(f"{name}, {wall} wall", result), heights))
            del result
    return out


def solver_rows(levels: tuple[int, ...], comm: MPI.Comm = MPI.COMM_WORLD) -> list[dict]:
    """Steps, time and the mobilised friction of both walls per case and refinement."""
    rows = []
    for name, (case, params, _) in CASES.items():
        for r in levels:
            for wall in WALLS:
                result = run(case_scene(case, refinement=r, wall_friction=wall, **params), comm)
                parts = result.wall_ratios
                rows.append(
                    dict(
                        case=name,
                        refinement=r,
                        wall=wall,
                        converged=result.solve.converged,
                        iterations=result.solve.iterations,
                        seconds=result.wall_time_s,
                        bin=parts["bin"]["wall_friction"] if parts["bin"] else math.nan,
                        hopper=parts["hopper"]["wall_friction"] if parts["hopper"] else math.nan,
                        sliding=sliding_deviation(result),
                        discharge=result.qoi["discharge"],
                        peak=result.qoi["max_wall_stress_kPa"],
                    )
                )
                del result
    return rows


def solver_section(rows: list[dict]) -> list[str]:
    """Markdown: both walls side by side, per case and refinement."""

    def dev(r):
        d = r["sliding"]["max_deviation"]
        return "-" if d is None else f"{100 * r['sliding']['share']:.0f} % / {100 * d:.1f} %"

    lines = [
        "## Both walls against refinement",
        "",
        "Steps and wall time of the run (default solver, to 1e-8), the mobilised tau/sigma_n "
        "as resultants of the bin and the hopper wall, and for the Coulomb wall the share of "
        "wall facets that slide (|slip| > 10 slip speeds, sigma_n >= 5 % of the peak, corner "
        "facets left out) with the largest deviation of their tau/sigma_n from tan(phi_w).",
        "",
    ]
    lines += markdown_table(
        [
            "case",
            "r",
            "wall",
            "steps",
            "s",
            "bin tau/sigma_n",
            "hopper tau/sigma_n",
            "sliding / max deviation",
            "discharge",
            "peak sigma_n kPa",
        ],
        [
            [
                r["case"],
                r["refinement"],
                r["wall"],
                f"{r['iterations']}{'' if r['converged'] else ' (NOT converged)'}",
                f"{r['seconds']:.1f}",
                f"{r['bin']:.3f}",
                f"{r['hopper']:.3f}",
                dev(r),
                f"{r['discharge']:.4g}",
                f"{r['peak']:.2f}",
            ]
            for r in rows
        ],
    )
    return lines + [""]


def _nearest(rows: np.ndarray, heights: tuple) -> list[int]:
    return [int(np.argmin(np.abs(rows[:, 0] - h))) for h in heights]


def case_section(a: dict, heights: tuple) -> list[str]:
    """Markdown of one case: ratios against the simple-shear law, then the Janssen split."""
    b, idx = a["rows"], _nearest(a["rows"], heights)
    c = a["closure"]
    lines = [
        f"## {a['name']}",
        "",
        f"{a['ncells']} cells, {'converged' if a['converged'] else 'NOT converged'} in "
        f"{a['iterations']} steps; {a['wall_friction']} wall, "
        f"phi_w = {a['phi_w']:.3g} deg (tan = {a['mu_w']:.3f}), m = {a['m']:.3g}, "
        f"gamma = {a['gamma']:.3g} 1/(kPa s); EN 1991-4 K = 1.1 (1 - sin phi) = "
        f"{a['k_en']:.3f}. Bin resultants: tau/sigma_n {a['averages']['wall_friction']:.3f}, K "
        f"{a['averages']['K']:.3f}.",
        "",
    ]
    lines += markdown_table(
        [
            "height m",
            "p kPa",
            "shear rate 1/s",
            "slip m/s",
            "tau/sigma_n",
            "simple shear",
            "static part",
            "K",
            "sigma_n kPa",
            "Janssen, model K and mu",
            "EN (K, mu)",
            "EN mu, model K",
            "EN K, model mu",
        ],
        [
            [
                f"{b[i, 0]:.2f}",
                f"{b[i, 3]:.2f}",
                f"{a['rate'][i]:.3g}",
                f"{b[i, C.slip]:.3g}",
                f"{b[i, C.friction]:.3f}",
                f"{a['shear'][i]:.3f}" if a["shear"] is not None else "-",
                f"{a['static'][i]:.3f}",
                f"{b[i, C.K]:.3f}",
                f"{b[i, 2]:.2f}",
                f"{c['model K, model mu'][i]:.2f}",
                f"{c['EN K, EN mu'][i]:.2f}",
                f"{c['model K, EN mu'][i]:.2f}",
                f"{c['EN K, model mu'][i]:.2f}",
            ]
            for i in idx
        ],
    )
    lines += [
        "",
        f"Closure: Janssen with the model's own K(z) and tau/sigma_n(z) reproduces its sigma_n "
        f"within {100 * a['closure_max_error']:.1f} % on the bin wall below "
        f"{a['judged_from']:.2f} m (the top {100 * SURFACE_SHARE:.0f} % of the bin left out, "
        "where sigma_n -> 0).",
        "",
    ]
    return lines


def report(cases: list[tuple[dict, tuple]], refinement: int, solver: list[dict]) -> str:
    """The markdown report."""
    lines = [
        "# The wall layer's friction and the bin's pressure ratio",
        "",
        f"Written by `scripts/wall_friction.py` (refinement {refinement}, default law and "
        "solver, 2 ranks). Columns: the measured tau/sigma_n of the wall cell; 'simple shear' "
        "the same law's ratio in simple shear at the cell's own p and shear rate "
        "2 sqrt(D_II) (`wall_ratios.simple_shear_friction`); 'static part' sin(phi_w) "
        "p^((m - 1)/2), its value at rest; K = sigma_n / mean vertical stress across the "
        "section; then sigma_n of the model and Janssen's sigma_n = K sigma_v from "
        "d sigma_v/dz = gamma - mu K sigma_v / R with the coefficients named (model: the "
        "measured K(z) and tau/sigma_n(z); EN: constant K = 1.1 (1 - sin phi) and mu = "
        "tan phi_w; the EN filling curve without the discharge factor 1.15).",
        "",
    ]
    for a, heights in cases:
        lines += case_section(a, heights)
    if solver:
        lines += solver_section(solver)
    return "\n".join(lines) + "\n"
