"""Eccentric discharge from a finished sweep ([3d], #25 item 5): wall pressures and the flow.

Reads the runs of ``scripts/studies/eccentric.toml`` (the circular silo, a cylindrical bin over
a cone, its outlet at several eccentricities e: the outlet centre at x = e R) or of
``eccentric_box.toml`` (a rectangular box over a pyramid, the outlet at x = e a/2): per run its
``summary.json``, ``wall.csv`` (each wall facet's height, angle about the silo axis and normal
stress sigma_n) and ``cells.vtu`` (the speed per cell). The angle is measured from the x
axis, the direction of the outlet's offset, about the centre of the wall's horizontal section
(the silo axis in the bin): 0 deg is the side of the outlet. Units: m, kPa, s, degrees.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..meshes.circular import CircularGeometry  # noqa: E402
from ..meshes.rectangular import RectangularGeometry  # noqa: E402
from ..tables import markdown_table, read_rows  # noqa: E402


def load(sweep: Path) -> list[dict]:
    """The converged runs of a sweep folder, by eccentricity: row, summary and wall rows."""
    runs = []
    for row in read_rows(sweep / "sweep.csv"):
        folder = sweep / "runs" / row["run"]
        summary = json.loads((folder / "summary.json").read_text())
        rows = read_rows(folder / "wall.csv")
        wall = {k: np.array([float(w[k]) for w in rows]) for k in rows[0]}
        given = summary["parameters"]["geometry"]
        cls = {c.__name__: c for c in (CircularGeometry, RectangularGeometry)}[given["type"]]
        geometry = cls(**{k: v for k, v in given.items() if k != "type"})
        # recomputed: runs written before the angle was taken about the section's centre
        wall["angle_deg"] = geometry.wall_angle_deg(wall["x_m"], wall["y_m"], wall["height_m"])
        runs.append(
            dict(
                e=geometry.eccentricity,
                geometry=geometry,
                row=row,
                summary=summary,
                wall=wall,
                folder=folder,
            )
        )
    return sorted(runs, key=lambda r: r["e"])


def ring(run: dict, height: float) -> tuple[np.ndarray, np.ndarray, float]:
    """sigma_n against the angle on the wall row nearest ``height``: (angle, sigma_n, its z)."""
    w = run["wall"]
    z = w["height_m"]
    at = z[np.argmin(np.abs(z - height))]
    on = np.abs(z - at) < 1e-9 * max(1.0, abs(at))
    order = np.argsort(w["angle_deg"][on])
    return w["angle_deg"][on][order], w["sigma_n_kPa"][on][order], float(at)


def ring_table(runs: list[dict], heights: list[float]) -> list[list]:
    """Per run and height: the row's z, mean, least and largest sigma_n and their angles."""
    table = []
    for r in runs:
        for h in heights:
            angle, s, z = ring(r, h)
            table.append(
                [
                    f"{r['e']:g}",
                    f"{z:.2f}",
                    f"{s.mean():.3g}",
                    f"{s.min():.3g} at {angle[np.argmin(s)]:.0f}°",
                    f"{s.max():.3g} at {angle[np.argmax(s)]:.0f}°",
                    f"{s.max() / s.mean():.2f}",
                ]
            )
    return table


def plot_rings(runs: list[dict], heights: list[float], path: Path) -> None:
    """Circumferential sigma_n at each height, one line per eccentricity."""
    fig, axes = plt.subplots(1, len(heights), figsize=(4 * len(heights), 3.6), sharey=False)
    for ax, h in zip(np.atleast_1d(axes), heights, strict=True):
        for r in runs:
            angle, s, z = ring(r, h)
            ax.plot(angle, s, "o-", ms=3, label=f"e = {r['e']:g}")
        ax.set_title(f"z = {z:.2f} m")
        ax.set_xlabel("angle about the axis (deg; 0: the outlet side)")
        ax.set_xlim(0, 180)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel(r"wall normal stress $\sigma_n$ (kPa)")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_maps(runs: list[dict], path: Path) -> None:
    """The unrolled wall: sigma_n over (angle, height), one panel per eccentricity."""
    top = max(float(r["wall"]["sigma_n_kPa"].max()) for r in runs)
    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 4.2), sharey=True)
    for ax, r in zip(np.atleast_1d(axes), runs, strict=True):
        w = r["wall"]
        angle = w["angle_deg"]
        if r["e"] == 0:  # the quarter: mirror it onto the half turn
            angle = np.concatenate([angle, 180.0 - angle])
            z, s = np.tile(w["height_m"], 2), np.tile(w["sigma_n_kPa"], 2)
        else:
            z, s = w["height_m"], w["sigma_n_kPa"]
        art = ax.tripcolor(angle, z, s, shading="gouraud", vmin=0, vmax=top, cmap="plasma")
        ax.set_title(f"e = {r['e']:g}")
        ax.set_xlabel("angle (deg)")
        ax.set_xlim(0, 180)
    np.atleast_1d(axes)[0].set_ylabel("height z (m)")
    fig.colorbar(art, ax=axes, label=r"$\sigma_n$ (kPa)")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_channels(runs: list[dict], path: Path) -> None:
    """log10 of the speed over its largest, on the section y = 0, one panel per eccentricity."""
    import pyvista as pv

    pv.vtk_verbosity("error")
    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 4.4), sharey=True)
    for ax, r in zip(np.atleast_1d(axes), runs, strict=True):
        grid = pv.read(str(r["folder"] / "cells.vtu"))
        y0, y1 = grid.bounds[2], grid.bounds[3]
        cut = grid.slice(normal="y", origin=(0.0, y0 + 1e-6 * (y1 - y0), 0.0))
        centres = cut.cell_centers().points
        speed = np.asarray(cut.cell_data["speed"])
        x, z = centres[:, 0], centres[:, 2]
        if r["e"] == 0:
            x, z, speed = np.concatenate([x, -x]), np.tile(z, 2), np.tile(speed, 2)
        level = np.log10(np.maximum(speed / speed.max(), 1e-6))
        art = ax.tripcolor(x, z, level, shading="gouraud", vmin=-4, vmax=0, cmap="viridis")
        ax.set_aspect("equal")
        ax.set_title(f"e = {r['e']:g}")
        ax.set_xlabel("x (m)")
    np.atleast_1d(axes)[0].set_ylabel("z (m)")
    fig.colorbar(art, ax=axes, label="log10(speed / its largest)")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_discharge(runs: list[dict], path: Path) -> None:
    """The discharge against the eccentricity, with its error bar."""
    e = [r["e"] for r in runs]
    q = [r["summary"]["qoi"]["discharge"] for r in runs]
    bar = [(r["summary"]["qoi_error"] or {}).get("discharge", math.nan) for r in runs]
    fig, ax = plt.subplots(figsize=(4.5, 3.4))
    ax.errorbar(e, q, yerr=bar, fmt="o-", capsize=3)
    ax.set_xlabel("outlet eccentricity e (share of the radius or half-width)")
    ax.set_ylabel(r"discharge Q (m$^3$/s)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_table(runs: list[dict]) -> list[list]:
    """One line per run: size, solve, discharge and peak wall stress with their bars."""
    table = []
    for r in runs:
        s = r["summary"]
        q, err = s["qoi"], s["qoi_error"] or {}
        rows = r["wall"]
        peak = int(np.argmax(rows["sigma_n_kPa"]))
        table.append(
            [
                f"{r['e']:g}",
                s["ncells"],
                s["ndofs_total"],
                f"{s['iterations']} ({'converged' if s['converged'] else 'NOT converged'})",
                f"{s['wall_time_s']:.0f}",
                f"{q['discharge']:.4g} ± {err.get('discharge', math.nan):.2g}",
                f"{q['max_wall_stress_kPa']:.3g} ± {err.get('max_wall_stress_kPa', math.nan):.2g}",
                f"{rows['height_m'][peak]:.2f} m, {rows['angle_deg'][peak]:.0f}°",
            ]
        )
    return table


def _circular_header(g: dict) -> list[str]:
    """The circular study's title and scene."""
    radius = g["outlet_radius"] + g["cone_height"] * math.tan(math.radians(g["half_angle_deg"]))
    return [
        "# Eccentric discharge of a circular silo ([3d], #25 item 5)",
        "",
        "Generated by `mpiexec -n 2 silo-dolfinx sweep scripts/studies/eccentric_fine.toml --out",
        "DIR` (2 ranks: the centric run took 206 s, an eccentric one 267 s in a fresh process;",
        "`eccentric.toml`: the same with the counts / 1.5, 5 min) and",
        "`python scripts/eccentric.py DIR --out docs/design`",
        "(`silo_dolfinx.reports.eccentric`): the solver's own 3D scene (`run hopper --kinematics",
        "3d --eccentricity e`), each run with its error bar (`--error-bar on`: companion meshes",
        "with every count halved and quartered).",
        "",
        f"The scene: a cylindrical bin of radius R = {radius:.3f} m and height "
        f"{g['bin_height']:g} m over the hopper case's cone (half-angle {g['half_angle_deg']:g}°, "
        f"{g['cone_height']:g} m high, outlet radius {g['outlet_radius']:g} m), the well-posed "
        "law with the hopper case's material (φ = 25°, wall layer φ_w = 15°, ρ = 150 kg/m³,",
        "inertia off). With the outlet centre at x = e R the cone is oblique: each section is the",
        "centric section moved by e R (1 − z / h_cone). The centric silo is meshed as a quarter,",
        "the eccentric ones as the half y ≥ 0 (its symmetry plane). The angle runs from the",
        "outlet's side (0°) to the far side (180°) about the centre of the wall's horizontal",
        "section (the silo axis in the bin).",
        "",
        "## Runs",
        "",
    ]


def _box_header(runs: list[dict], heights: list[float]) -> list[str]:
    """The rectangular study's title and scene, from its first run's parameters."""
    par = runs[0]["summary"]["parameters"]
    g, bulk, wall = par["geometry"], par["bulk"], par["wall"] or par["bulk"]
    return [
        "# Eccentric discharge of a rectangular silo ([3d], #25)",
        "",
        "Generated by `mpiexec -n 2 silo-dolfinx sweep scripts/studies/eccentric_box.toml --out",
        "DIR` and `python scripts/eccentric.py DIR --out docs/design/eccentric_box --heights",
        ",".join(f"{h:g}" for h in heights) + "` (`silo_dolfinx.reports.eccentric`):",
        "the solver's own 3D scene (`run silo --kinematics 3d --eccentricity e`), each run with",
        "its error bar (`--error-bar on`: companion meshes with every count halved and",
        "quartered).",
        "",
        f"The scene: a box {g['bin_width']:g} m wide (x) and {g['depth']:g} m deep (y), "
        f"{g['bin_height']:g} m high, over a {g['hopper_shape']} hopper {g['hopper_height']:g} m "
        f"high with an outlet {g['outlet_width']:g} m wide, the {bulk.get('law', '')} law with "
        f"the silo case's material (φ = {bulk['phi']:g}°, wall layer φ_w = {wall['phi']:g}°, "
        f"ρ = {par['density']:g} kg/m³, inertia {'on' if par['inertia'] else 'off'}). With the "
        "outlet centre at x = e a/2 (a the width) the hopper is oblique: each section is the",
        "centric one moved by e a/2 (1 − z / h_hopper). The centric silo is meshed as a quarter,",
        "the eccentric ones as the half y ≥ 0 (its symmetry plane). The angle runs from the",
        "outlet's side (0°) to the far side (180°) about the centre of the wall's horizontal",
        "section (the silo axis in the bin); on a square box the corners are at 45° and 135°.",
        "",
        "## Runs",
        "",
    ]


def _finding(last: float, in_hopper: float, in_bin: float, box: bool) -> list[str]:
    """The first finding: the ring spread at the largest eccentricity, and what it means."""
    head = (
        f"- At e = {last:g} the wall pressure round a ring varies by up to "
        f"{100 * in_hopper:.0f} % in the hopper and {100 * in_bin:.1f} % in the bin"
    )
    if box:  # where the least and largest sit: the table
        return [head + " (largest", "  over least; the angles of both in the table above)."]
    return [
        head + ": the",
        "  eccentric outlet changes the pressures only in the cone, where they are lowest on the",
        "  outlet's side and highest on the far side (the angles in the table); the bin above",
        "  flows as a whole and its pressure stays round-symmetric. The flow channel stays in",
        "  the cone (figure above): it never reaches the bin wall, which is the load case of",
        "  EN 1991-4's eccentric discharge.",
    ]


_CIRCULAR_EN = [
    "- **EN 1991-4** (Sec. 5.2.4, eccentric discharge: a flow channel against the wall, a",
    "  pressure below the filling pressure where the channel touches the wall and above it",
    "  beside the channel) could not be consulted here beyond its first pages",
    "  (`../shared/notes/discharge.md`): no number of it is compared. Its large-eccentricity",
    "  case concerns a channel in the bin of a squat or flat-bottomed silo, which this scene",
    "  (a steep cone under the bin) does not form.",
]
_BOX_EN = [
    "- **EN 1991-4**'s eccentric-discharge pressures could not be consulted here",
    "  (`../shared/notes/discharge.md`): no number of it is compared.",
]


def _against_bars(runs: list[dict]) -> str:
    """Whether every run's change from the centric one is inside that run's error bars."""
    first = runs[0]["summary"]["qoi"]
    outside = []
    for r in runs[1:]:
        q, err = r["summary"]["qoi"], r["summary"]["qoi_error"] or {}
        for key, name in (("discharge", "discharge"), ("max_wall_stress_kPa", "peak")):
            if abs(q[key] - first[key]) > err.get(key, math.nan):
                outside.append(f"{name} at e = {r['e']:g}")
            elif math.isnan(err.get(key, math.nan)):
                outside.append(f"{name} at e = {r['e']:g} (no bar)")
    return "smaller than those bars" if not outside else "outside them for " + ", ".join(outside)


def report(runs: list[dict], heights: list[float], figures: dict[str, str]) -> str:
    """docs/design/eccentric.md (circular silo) or eccentric_box/eccentric.md from the runs."""
    g = runs[0]["summary"]["parameters"]["geometry"]
    box = isinstance(runs[0]["geometry"], RectangularGeometry)
    q0 = runs[0]["summary"]["qoi"]["discharge"]
    lines = _box_header(runs, heights) if box else _circular_header(g)
    head = ["e", "cells", "unknowns", "Newton steps", "s", "discharge (m³/s) ± bar"]
    head += ["peak σ_n (kPa) ± bar", "peak at"]
    lines += markdown_table(head, run_table(runs)) + [""]
    change = ", ".join(
        f"{100 * (r['summary']['qoi']['discharge'] / q0 - 1):+.1f} % at e = {r['e']:g}"
        for r in runs[1:]
    )
    lines += [
        f"The discharge against the centric silo's: {change} (![discharge]({figures['q']})).",
        "",
        "## Circumferential wall pressure",
        "",
        f"σ_n on the wall row nearest each height (![rings]({figures['rings']})); the",
        f"unrolled wall, height against angle: ![map]({figures['map']}).",
        "",
    ]
    head = ["e", "z (m)", "mean σ_n (kPa)", "least", "largest", "largest / mean"]
    lines += markdown_table(head, ring_table(runs, heights)) + [""]
    spread = {  # the largest ring spread (largest / least) of each run, in the hopper and bin
        r["e"]: [(lambda s: s.max() / s.min() - 1)(ring(r, h)[1]) for h in heights] for r in runs
    }
    cone = runs[0]["geometry"].sheared_height()
    low = [h for h in heights if h < cone]
    high = [h for h in heights if h >= cone]
    last = runs[-1]["e"]
    in_hopper = max(spread[last][heights.index(h)] for h in low) if low else math.nan
    in_bin = max(spread[last][heights.index(h)] for h in high) if high else math.nan

    def share(key: str) -> list[float]:
        return [
            (r["summary"]["qoi_error"] or {}).get(key, math.nan) / r["summary"]["qoi"][key]
            for r in runs
        ]

    bar_q, bar_s = share("discharge"), share("max_wall_stress_kPa")
    lines += [
        "## The flow channel",
        "",
        f"The speed on the section y = 0: ![channels]({figures['channels']}).",
        "",
        "## What it shows, and what it cannot",
        "",
        *_finding(last, in_hopper, in_bin, box),
        f"- The mesh: {g['n_across']} bulk columns, {g['n_hopper']} {'hopper' if box else 'cone'}"
        f" rows and {g['n_bin']} bin rows"
        + (f", {g['n_depth']} layers across the half depth" if box else "")
        + f" (times the refinement {g['refinement']})"
        + ("," if box else ", near the largest this machine's 24 GB holds with MUMPS LU,"),
        f"  and their error bars are wide: discharge ±{100 * min(bar_q):.0f}–{100 * max(bar_q):.0f}"
        f" % of its value, peak wall stress ±{100 * min(bar_s):.0f}–{100 * max(bar_s):.0f} %.",
        "  The differences between eccentricities are of one mesh",
        f"  family and {_against_bars(runs)}; no bar has been computed for the differences",
        "  themselves. A converged study needs the solver that scales (#25 item 3).",
        *(_BOX_EN if box else _CIRCULAR_EN),
        "",
    ]
    return "\n".join(lines) + "\n"
