"""Flow pattern map: mass or funnel flow over hopper half-angle and wall friction angle.

Each run of the study is classified from its field (:func:`silo_dolfinx.quantities.
wall_speed_ratio`: a stagnant zone at the hopper wall makes it funnel flow). The model's
boundary at each wall friction angle lies between the steepest funnel-flow and the shallowest
mass-flow half-angle of the grid. For conical hoppers it is set beside Jenike's mass-flow limit,
computed from his radial stress field (:func:`silo_dolfinx.radial_field.radial_field_limit`),
and checked against the Arnold-McLean fit of that limit (Arnold and McLean 1976, in the form
of Leung et al. 2019, J. Pharm. Sci. 108, 464, eqs. 5-6),

    theta_c = 90 deg - 1/2 arccos[(1 - sin delta) / (2 sin delta)] - eps / 2,
    eps = phi_w + arcsin(sin phi_w / sin delta),

delta the effective angle of internal friction (= phi for a cohesionless material). In a wedge
the radial field bounds nothing, and no closed form for Jenike's plane-flow limit is used: the
wedge boundary is the model's alone. Angles in degrees.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..radial_field import radial_field_limit, wall_yield_angle  # noqa: E402
from ..tables import markdown_table  # noqa: E402


def _arc(delta_deg: float) -> float:
    d = math.radians(delta_deg)
    return math.degrees(math.acos((1 - math.sin(d)) / (2 * math.sin(d))))


def arnold_mclean(delta_deg: float, phi_w_deg):
    """Conical mass-flow limit theta_c (deg) of the Arnold-McLean fit; <= 0: never mass flow."""
    eps = np.vectorize(lambda pw: wall_yield_angle(delta_deg, pw))(phi_w_deg)
    return 90.0 - 0.5 * _arc(delta_deg) - 0.5 * eps


def short_form(delta_deg: float, phi_w_deg):
    """The shorter form often quoted, with phi_w in place of eps / 2 (deg): for comparison only."""
    return 90.0 - 0.5 * _arc(delta_deg) - np.asarray(phi_w_deg, dtype=float)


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


def by_refinement(rows: list[dict]) -> dict[int, list[dict]]:
    """The rows of each refinement, coarsest first (a study without the column: one group)."""
    out: dict[int, list[dict]] = {}
    for r in rows:
        out.setdefault(int(r.get("refinement", 0) or 0), []).append(r)
    return dict(sorted(out.items()))


def _mesh_check(groups: dict[int, list[dict]]) -> list[str]:
    """Markdown: the boundary on every mesh, and the runs that change class on refining."""
    refs = list(groups)
    bounds = {
        ref: {(t["kinematics"], t["phi_wall"]): t["boundary"] for t in boundaries(rows)}
        for ref, rows in groups.items()
    }
    keyed = {
        ref: {(r["kinematics"], r["phi_wall"], r["half_angle_deg"]): r for r in rows}
        for ref, rows in groups.items()
    }
    body = [
        [kind, f"{pw:g}", *(f"{bounds[ref].get((kind, pw), math.nan):.1f}" for ref in refs)]
        for kind, pw in bounds[refs[-1]]
    ]
    lines = [
        "## Mesh check",
        "",
        "The model's boundary (deg) on each mesh of the study:",
        "",
        *markdown_table(["hopper", "phi_w", *(f"refinement {ref}" for ref in refs)], body),
    ]
    for coarse, fine in zip(refs, refs[1:], strict=False):
        same = sum(bounds[coarse].get(k) == v for k, v in bounds[fine].items() if math.isfinite(v))
        flips = [
            k
            for k, r in keyed[fine].items()
            if k in keyed[coarse] and r.get("flow_pattern") != keyed[coarse][k].get("flow_pattern")
        ]
        shift = [
            abs(r["wall_speed_ratio"] - keyed[coarse][k]["wall_speed_ratio"])
            for k, r in keyed[fine].items()
            if k in keyed[coarse]
        ]
        lines += [
            "",
            f"From refinement {coarse} to {fine}: the boundary is the same at {same} of "
            f"{len(bounds[fine])} wall friction angles; {len(flips)} of {len(keyed[fine])} runs "
            "change class"
            + (
                " ("
                + ", ".join(f"{k[0]} phi_w = {k[1]:g}, {k[2]:g} deg" for k in sorted(flips))
                + ")"
                if flips
                else ""
            )
            + f"; the near-wall speed ratio moves by at most {max(shift):.3f} (median "
            f"{float(np.median(shift)):.3f}).",
        ]
    last = [
        abs(v - bounds[refs[-2]][k])
        for k, v in bounds[refs[-1]].items()
        if k in bounds[refs[-2]] and math.isfinite(v)
    ]
    lines += [
        "",
        f"Between the two finest meshes the boundary moves by at most {max(last):g} deg: the "
        "near-wall speed ratio itself converges, but where it lies close to the 0.1 threshold a "
        f"small change flips the class. Take the boundary as known to +-2.5 deg (the grid) "
        f"and {max(last):g} deg (the mesh).",
    ]
    return lines


def plot(rows: list[dict], delta: float, path: Path) -> None:
    """The map on the finest mesh: one panel per hopper shape, mass / funnel, the limits."""
    rows = list(by_refinement(rows).values())[-1]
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
                radial_field_limit(delta, pw),
                "C2-",
                label=f"Jenike limit (radial stress field), delta = {delta:g}",
            )
            ax.plot(
                pw,
                np.maximum(short_form(delta, pw), 0),
                ":",
                color="0.5",
                label="short form, phi_w for eps/2",
            )
        else:
            run_pws = sorted({r["phi_wall"] for r in mine})
            end = float(np.min(radial_field_limit(delta, run_pws, conical=False)))
            ax.text(
                0.03,
                0.97,
                f"radial stress field exists up to >= {end:.0f} deg:\nno Jenike limit drawn",
                transform=ax.transAxes,
                va="top",
                fontsize="x-small",
            )
        ax.set_xlabel("wall friction angle phi_w (deg)")
        ax.set_title(
            "conical hopper" if kind == "axisymmetric" else "wedge hopper", fontsize="medium"
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small", loc="upper right", framealpha=0.9)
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
    ends = radial_field_limit(delta, [pws[0], pws[-1]])
    jenike = float(ends[0] - ends[1])
    return (
        "The near-wall speed falls smoothly as the hopper gets shallower (no sharp transition "
        "in this continuum model), so where the boundary lies depends on the threshold: from "
        f"{thresholds[0]:g} to {thresholds[-1]:g} it moves by {min(shift):g} to {max(shift):g} "
        f"deg. Over phi_w = {pws[0]:g} to {pws[-1]:g} deg the model's boundary moves by "
        f"{drop.get('axisymmetric', math.nan):g} deg in cones, where Jenike's limit falls by "
        f"{jenike:.0f} deg, and by {drop.get('plane', math.nan):g} deg in wedges."
    )


def _limit_check(deltas=(30.0, 40.0, 50.0, 60.0), phi_ws=(10.0, 20.0, 30.0)) -> list[str]:
    """Markdown: Jenike's radial-field limit beside the Arnold-McLean fit and the short form."""
    body = []
    for d in deltas:
        pws = [pw for pw in phi_ws if pw < d]
        cone, wedge = radial_field_limit(d, pws), radial_field_limit(d, pws, conical=False)
        for pw, c, w in zip(pws, cone, wedge, strict=True):
            fit, short = float(arnold_mclean(d, pw)), float(short_form(d, pw))
            body.append(
                [f"{d:g}", f"{pw:g}", f"{c:.2f}", f"{fit:.2f}", f"{fit - c:+.2f}"]
                + [f"{short:.2f}", f"{short - c:+.2f}", f"{w:.1f}"]
            )
    fit_err = [abs(float(r[4])) for r in body]
    short_err = [abs(float(r[6])) for r in body]
    return [
        "## Jenike's limit, computed",
        "",
        "The limit is where Jenike's radial stress field (Jenike and Johanson 1964) stops "
        "existing in a cone: `silo_dolfinx.radial_field` integrates its two equations from the "
        "axis for a range of starting stresses and finds the largest half-angle at which the "
        "wall's friction condition can still be met (to 0.05 deg; 40 to 200 starting "
        "stresses give the same limits to 0.1 deg). Beside it, the Arnold-McLean "
        "fit, 90 - 1/2 arccos[(1 - sin delta) / (2 sin delta)] - eps/2 with eps = phi_w + "
        "arcsin(sin phi_w / sin delta), and the short form quoted with phi_w in place of eps/2:",
        "",
        *markdown_table(
            [
                "delta",
                "phi_w",
                "radial field (cone)",
                "Arnold-McLean",
                "fit - field",
                "short form",
                "short - field",
                "wedge: field exists to at least",
            ],
            body,
        ),
        "",
        f"The fit is within {max(fit_err):.2f} deg of the computed limit here (within "
        f"{max(e for e, r in zip(fit_err, body, strict=True) if float(r[0]) >= 40):.2f} deg for "
        f"delta >= 40); the short form is {min(short_err):.1f} to {max(short_err):.1f} deg off, "
        "always on the unsafe side (a shallower cone). In a wedge the radial field exists to far "
        "larger half-angles (a lower bound: more starting stresses find it further), so it gives "
        "no plane-flow limit; Jenike's plane-flow charts (and EN "
        "1991-4's wedge diagram) rest on another construction that I could not consult here.",
    ]


def report(rows: list[dict], delta: float, png: str) -> str:
    """Markdown: the boundary per wall friction angle against the conical limit, the map.

    With several refinements in ``rows`` the map is the finest one's, and a mesh check
    compares the boundary across them.
    """
    groups = by_refinement(rows)
    finest = list(groups)[-1]
    rows = groups[finest]
    b = boundaries(rows)
    others = ", ".join(str(ref) for ref in list(groups)[:-1])
    lines = [
        "# Flow pattern map: mass or funnel flow",
        "",
        f"Hopper runs on a grid of half-angle and wall friction angle (phi = {delta:g} deg, "
        f"c = 0, refinement {finest or '-'}"
        + (f", checked against refinement {others} below" if others else "")
        + ", default law and mesh; "
        "`scripts/studies/flow_pattern.toml`). A run is funnel flow when a bulk cell next to "
        "the wall layer in the hopper moves slower than 0.1 of the axis speed at its height, "
        "or a wall-layer cell there is rigid (at the viscosity cap); else mass flow. The "
        "model's boundary is midway between the largest mass-flow and the smallest "
        "funnel-flow half-angle of the grid (5 deg apart), so it is known to +-2.5 deg.",
        "",
    ]
    body = []
    pws = sorted({t["phi_wall"] for t in b})
    cone_limit = dict(zip(pws, radial_field_limit(delta, pws), strict=True))
    wedge_end = dict(zip(pws, radial_field_limit(delta, pws, conical=False), strict=True))
    for t in b:
        cone = t["kinematics"] == "axisymmetric"
        limit = float(cone_limit[t["phi_wall"]]) if cone else math.nan
        diff = t["boundary"] - limit if math.isfinite(limit) else math.nan
        body.append(
            [
                t["kinematics"],
                f"{t['phi_wall']:g}",
                f"{t['last_mass']:g}",
                f"{t['first_funnel']:g}",
                f"{t['boundary']:.1f}",
                f"{limit:.1f}" if cone else f"none (field to >= {wedge_end[t['phi_wall']]:.0f})",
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
            "Jenike limit",
            "model - limit",
            "converged",
        ],
        body,
    )
    cone = [float(r[6]) for r in body if r[0] == "axisymmetric" and r[6] != "-"]
    if cone:
        agree = [r[1] for r in body if r[0] == "axisymmetric" and abs(float(r[6])) <= 2.5]
        lines += [
            "",
            f"Conical hoppers: the model's boundary lies {min(cone):+.1f} to {max(cone):+.1f} deg "
            "from Jenike's limit over these wall friction angles (positive: the model keeps "
            "mass flow in shallower hoppers); "
            + (
                f"within the grid's +-2.5 deg at phi_w = {', '.join(agree)}"
                if agree
                else "nowhere within the grid's +-2.5 deg"
            )
            + ". The model's boundary hardly moves with the wall friction, Jenike's falls "
            "steeply: the model is the more conservative for smooth walls and the less for "
            "rough ones.",
        ]
    lines += ["", *_limit_check()]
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
        *(_mesh_check(groups) + [""] if len(groups) > 1 else []),
        f"![flow pattern map]({png})",
        "",
    ]
    return "\n".join(lines) + "\n"
