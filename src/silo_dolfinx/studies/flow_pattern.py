"""Flow pattern map: mass or funnel flow over hopper half-angle and wall friction angle.

Each run of the study is classified from its field (:func:`silo_dolfinx.quantities.
wall_speed_ratio`: a stagnant zone at the hopper wall makes it funnel flow). The model's
boundary at each wall friction angle lies between the steepest funnel-flow and the shallowest
mass-flow half-angle of the grid. For conical hoppers it is set beside the Arnold-McLean fit of
Jenike's mass-flow limit (Arnold and McLean 1976, the form quoted in the design literature
and used with EN 1991-4's flow-pattern classification),

    theta_c = 90 deg - 1/2 arccos[(1 - sin delta) / (2 sin delta)] - phi_w,

delta the effective angle of internal friction (= phi for a cohesionless material). No
closed form for the wedge limit is used here: the wedge boundary is the model's alone. Angles
in degrees.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..tables import markdown_table  # noqa: E402


def arnold_mclean(delta_deg: float, phi_w_deg):
    """Conical mass-flow limit theta_c (deg) of the Arnold-McLean fit; <= 0: never mass flow."""
    d = math.radians(delta_deg)
    arc = math.degrees(math.acos((1 - math.sin(d)) / (2 * math.sin(d))))
    return 90.0 - 0.5 * arc - np.asarray(phi_w_deg, dtype=float)


def boundaries(rows: list[dict]) -> list[dict]:
    """Per (kinematics, phi_wall): the half-angle interval where mass flow turns to funnel."""
    out = []
    keys = sorted({(r["kinematics"], r["phi_wall"]) for r in rows})
    for kind, pw in keys:
        mine = sorted(
            (r for r in rows if r["kinematics"] == kind and r["phi_wall"] == pw),
            key=lambda r: r["half_angle_deg"],
        )
        done = [r for r in mine if r.get("converged")]
        mass = [r["half_angle_deg"] for r in done if r.get("flow_pattern") == "mass flow"]
        funnel = [r["half_angle_deg"] for r in done if r.get("flow_pattern") == "funnel flow"]
        last_mass = max(mass, default=math.nan)
        first_funnel = min(funnel, default=math.nan)
        consistent = not mass or not funnel or last_mass < first_funnel
        out.append(
            dict(
                kinematics=kind,
                phi_wall=pw,
                last_mass=last_mass,
                first_funnel=first_funnel,
                boundary=0.5 * (last_mass + first_funnel),
                consistent=consistent,
                runs=len(mine),
                converged=len(done),
            )
        )
    return out


def plot(rows: list[dict], delta: float, path: Path) -> None:
    """The map: one panel per hopper shape, mass / funnel markers, the limits."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), layout="constrained", sharey=True)
    pw = np.linspace(5, 40, 50)
    for ax, kind in zip(axes, ("axisymmetric", "plane"), strict=True):
        mine = [r for r in rows if r["kinematics"] == kind and r.get("converged")]
        for pattern, marker, color in (("mass flow", "o", "C0"), ("funnel flow", "x", "C3")):
            pts = [
                (r["phi_wall"], r["half_angle_deg"])
                for r in mine
                if r.get("flow_pattern") == pattern
            ]
            if pts:
                x, y = zip(*pts, strict=True)
                ax.scatter(x, y, marker=marker, color=color, label=f"model: {pattern}")
        b = [t for t in boundaries(rows) if t["kinematics"] == kind]
        ax.plot(
            [t["phi_wall"] for t in b],
            [t["boundary"] for t in b],
            "k-",
            lw=1,
            label="model boundary",
        )
        if kind == "axisymmetric":
            ax.plot(
                pw,
                np.maximum(arnold_mclean(delta, pw), 0),
                "C2--",
                label=f"Arnold-McLean (Jenike) limit, delta = {delta:g}",
            )
        ax.set_xlabel("wall friction angle phi_w (deg)")
        ax.set_title(
            "conical hopper" if kind == "axisymmetric" else "wedge hopper", fontsize="medium"
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small")
    axes[0].set_ylabel("hopper half-angle from the vertical (deg)")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _summary(b: list[dict], sens: list[list], delta: float, thresholds) -> str:
    """The findings in words, every number from the rows."""
    shift = [float(row[2]) - float(row[-1]) for row in sens]
    pws = sorted({t["phi_wall"] for t in b})
    drop = {
        kind: max(t["boundary"] for t in b if t["kinematics"] == kind)
        - min(t["boundary"] for t in b if t["kinematics"] == kind)
        for kind in {t["kinematics"] for t in b}
    }
    jenike = float(arnold_mclean(delta, pws[0]) - arnold_mclean(delta, pws[-1]))
    return (
        "The near-wall speed falls smoothly as the hopper gets shallower (no sharp transition "
        "in this continuum model), so where the boundary lies depends on the threshold: from "
        f"{thresholds[0]:g} to {thresholds[-1]:g} it moves by {min(shift):g} to {max(shift):g} "
        f"deg. Over phi_w = {pws[0]:g} to {pws[-1]:g} deg the model's boundary moves by "
        f"{drop.get('axisymmetric', math.nan):g} deg in cones, where Jenike's limit falls by "
        f"{jenike:.0f} deg, and by {drop.get('plane', math.nan):g} deg in wedges."
    )


def report(rows: list[dict], delta: float, png: str) -> str:
    """Markdown: the boundary per wall friction angle against the conical limit, the map."""
    b = boundaries(rows)
    r0 = rows[0]
    lines = [
        "# Flow pattern map: mass or funnel flow",
        "",
        f"Hopper runs on a grid of half-angle and wall friction angle (phi = {delta:g} deg, "
        f"c = 0, refinement {r0.get('refinement', '-')}, default law and mesh; "
        "`scripts/studies/flow_pattern.toml`). A run is funnel flow when a bulk cell next to "
        "the wall layer in the hopper moves slower than 0.1 of the axis speed at its height, "
        "or a wall-layer cell there is rigid (at the viscosity cap); else mass flow. The "
        "model's boundary is midway between the largest mass-flow and the smallest "
        "funnel-flow half-angle of the grid (5 deg apart), so it is known to +-2.5 deg.",
        "",
    ]
    body = []
    for t in b:
        limit = (
            float(arnold_mclean(delta, t["phi_wall"]))
            if t["kinematics"] == "axisymmetric"
            else math.nan
        )
        diff = t["boundary"] - limit if math.isfinite(limit) else math.nan
        body.append(
            [
                t["kinematics"],
                f"{t['phi_wall']:g}",
                f"{t['last_mass']:g}",
                f"{t['first_funnel']:g}",
                f"{t['boundary']:.1f}",
                f"{limit:.1f}" if math.isfinite(limit) else "-",
                f"{diff:+.1f}" if math.isfinite(diff) else "-",
                f"{t['converged']}/{t['runs']}" + ("" if t["consistent"] else " (not monotone)"),
            ]
        )
    lines += markdown_table(
        [
            "hopper",
            "phi_w",
            "largest mass-flow angle",
            "smallest funnel-flow angle",
            "model boundary",
            "Arnold-McLean",
            "model - limit",
            "converged",
        ],
        body,
    )
    cone = [float(r[6]) for r in body if r[0] == "axisymmetric" and r[6] != "-"]
    if cone:
        lines += [
            "",
            f"Conical hoppers: the model's boundary lies {min(cone):+.1f} to {max(cone):+.1f} deg "
            "from the Arnold-McLean limit over these wall friction angles (positive: the model "
            "keeps mass flow in shallower hoppers).",
        ]
    thresholds = (0.02, 0.05, 0.1, 0.2)
    sens = []
    for kind, pw in sorted({(r["kinematics"], r["phi_wall"]) for r in rows}):
        mine = [r for r in rows if r["kinematics"] == kind and r["phi_wall"] == pw]
        largest = [
            max((r["half_angle_deg"] for r in mine if r.get("wall_speed_ratio", 0) >= t), default=0)
            for t in thresholds
        ]
        sens.append([kind, f"{pw:g}", *(f"{a:g}" for a in largest)])
    lines += [
        "",
        "## How much the boundary depends on the stagnation threshold",
        "",
        "Largest mass-flow half-angle if the threshold on the near-wall speed ratio is (from "
        "the same runs; rigid wall-layer cells not counted here):",
        "",
        *markdown_table(["hopper", "phi_w", *(f"{t:g}" for t in thresholds)], sens),
        "",
        _summary(b, sens, delta, thresholds),
        "",
        f"![flow pattern map]({png})",
        "",
    ]
    return "\n".join(lines) + "\n"
