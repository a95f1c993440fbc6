"""The Beverloo report: markdown from the rows of the beverloo_*.toml and paper_inertia studies."""

from __future__ import annotations

import math

from ..meshes.flat import FlatSiloGeometry
from ..tables import markdown_table
from .beverloo import (
    BEVERLOO,
    C_BEVERLOO,
    K_BEVERLOO,
    beverloo,
    changes,
    grain,
    orifice,
    orifice_table,
    rose_tanaka,
)
from .rates import richardson

#: Target of [discharge] item 4: exponent within this of Beverloo's, fill-height change below.
EXPONENT_TOLERANCE = 0.15
FILL_TOLERANCE = 0.03


def _pm(value, error, digits=3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    text = f"{value:.{digits}g}"
    return text + (f" ± {error:.2g}" if error else "")


def _ok(condition: bool) -> str:
    return "yes" if condition else "**no**"


def _orifice_section(rows: list[dict], title: str, keys) -> list[str]:
    head = [
        "kinematics",
        *keys[1:],
        "D/d",
        "exponent n",
        "error-bar range",
        "Beverloo n",
        "within ±0.15",
        "fitted C",
        "fitted k",
    ]
    body = []
    for t in orifice_table(rows, keys):
        kind = t["kinematics"]
        body.append(
            [
                kind,
                *[f"{t[k]:g}" if isinstance(t[k], float) else str(t[k]) for k in keys[1:]],
                f"{t['D_over_d'][0]:.0f}-{t['D_over_d'][1]:.0f}",
                f"{t['n']:.3f}",
                f"{t['n_low']:.2f} to {t['n_high']:.2f}",
                f"{BEVERLOO[kind]:g}",
                _ok(abs(t["n"] - BEVERLOO[kind]) <= EXPONENT_TOLERANCE),
                f"{t['C']:.3f}",
                f"{t['k']:.2f}",
            ]
        )
    return [f"### {title}", "", *markdown_table(head, body), ""]


def _runs_table(rows: list[dict]) -> list[str]:
    head = [
        "kinematics",
        "D (mm)",
        "Q",
        "error bar",
        "Beverloo (C, k usual)",
        "model / Beverloo",
        "outlet Fr",
        "steps",
        "ill-posed bulk %",
        "s",
    ]
    body = []
    for r in sorted(
        (r for r in rows if r.get("converged")), key=lambda r: (r["kinematics"], orifice(r))
    ):
        bev = float(beverloo(orifice(r), r["kinematics"], d=grain(r)))
        body.append(
            [
                r["kinematics"],
                f"{1000 * orifice(r):.0f}",
                f"{r['discharge']:.4g}",
                f"{r.get('discharge_error') or 0:.2g}",
                f"{bev:.4g}",
                f"{r['discharge'] / bev:.3f}",
                f"{r['outlet_froude']:.2f}",
                str(r["iterations"]),
                f"{r.get('ill_posed_bulk_percent', 0):.1f}",
                f"{r['seconds']:.0f}",
            ]
        )
    return markdown_table(head, body)


def _bin_width(row: dict) -> float:
    """The bin's diameter (width) of a flat-silo run, m (the geometry's default unless set)."""
    return float(row.get("width", FlatSiloGeometry().width))


def _fill_section(rows: list[dict], label: str, per=orifice, name: str = "D") -> list[str]:
    """One line per kind: Q at each fill height H (as H / per(row), named H/name) and the change."""
    lines = []
    for kind in ("axisymmetric", "plane"):
        mine = sorted(
            (r for r in rows if r["kinematics"] == kind and r.get("converged")),
            key=lambda r: r["fill_height"],
        )
        if not mine:
            continue
        q = [r["discharge"] for r in mine]
        ch = changes(q)
        worst = max((abs(c) for c in ch), default=math.nan)
        cells = ", ".join(
            f"H/{name} {r['fill_height'] / per(r):.0f}: "
            + _pm(r["discharge"], r.get("discharge_error"), 4)
            for r in mine
        )
        lines.append(
            f"- {label}, {kind}: {cells}; change per doubling "
            + ", ".join(f"{100 * c:+.2f} %" for c in ch)
            + f" (largest {100 * worst:.2f} %; below 3 %: {_ok(worst < FILL_TOLERANCE)})"
        )
    return lines


def _fill_limit(levels: dict[int, list[dict]]) -> list[str]:
    """The change H/D 2 -> 4 (circular) against the mesh, extrapolated from the three finest."""
    change = {}
    for r, rows in sorted(levels.items()):
        q = {
            round(x["fill_height"] / orifice(x)): x["discharge"]
            for x in rows
            if x["kinematics"] == "axisymmetric" and x.get("converged")
        }
        if 2 in q and 4 in q:
            change[r] = q[4] / q[2] - 1.0
    if len(change) < 3:
        return []
    values = [change[r] for r in sorted(change)]
    text = ", ".join(f"r = {r}: {100 * c:+.2f} %" for r, c in sorted(change.items()))
    try:
        limit, order = richardson(values)
    except ValueError as exc:
        return [f"- the change H/D 2 -> 4, circular, against the mesh: {text}; {exc}"]
    bar = abs(limit - values[-1])
    return [
        f"- the change H/D 2 -> 4, circular, against the mesh: {text}; extrapolated "
        f"{100 * limit:+.2f} % (observed order {order:.2f}; +- {100 * bar:.2f} %, the distance "
        f"to the finest mesh): below 3 %: {_ok(abs(limit) + bar < FILL_TOLERANCE)} "
        "(at the threshold; at H/D 2 the fill, 0.06 m, is shallower than the bin's radius, "
        "0.1 m)"
    ]


def _hopper_section(hopper: list[dict], flat: dict | None) -> list[str]:
    if not hopper or flat is None:
        return ["(no hopper runs)"]
    head = [
        "half-angle (deg)",
        "Q (m^3/s)",
        "error bar",
        "Q / Q_flat",
        "Rose-Tanaka factor",
        "model / Rose-Tanaka",
        "steps",
    ]
    body = []
    for r in sorted(hopper, key=lambda r: r["half_angle_deg"]):
        if not r.get("converged"):
            body.append(
                [f"{r['half_angle_deg']:g}", "not converged", "", "", "", "", str(r["iterations"])]
            )
            continue
        ratio, rt = r["discharge"] / flat["discharge"], rose_tanaka(r["half_angle_deg"])
        body.append(
            [
                f"{r['half_angle_deg']:g}",
                f"{r['discharge']:.4g}",
                f"{r.get('discharge_error') or 0:.2g}",
                f"{ratio:.3f}",
                f"{rt:.3f}",
                f"{ratio / rt:.3f}",
                str(r["iterations"]),
            ]
        )
    body.append(
        [
            "90 (flat)",
            f"{flat['discharge']:.4g}",
            f"{flat.get('discharge_error') or 0:.2g}",
            "1",
            "1",
            "1",
            str(flat["iterations"]),
        ]
    )
    return markdown_table(head, body)


def _floor_section(rows: list[dict]) -> list[str]:
    head = [
        "kinematics",
        "floor mu_min (kPa s)",
        "Q",
        "error bar",
        "change from the next larger floor",
        "ill-posed bulk %",
        "steps",
    ]
    body = []
    for kind in ("axisymmetric", "plane"):
        mine = sorted(
            (r for r in rows if r["kinematics"] == kind and r.get("converged")),
            key=lambda r: -r["mu_min"],
        )
        prev = None
        for r in mine:
            ch = f"{100 * (r['discharge'] / prev - 1):+.2f} %" if prev else "-"
            body.append(
                [
                    kind,
                    f"{r['mu_min']:g}",
                    f"{r['discharge']:.4g}",
                    f"{r.get('discharge_error') or 0:.2g}",
                    ch,
                    f"{r.get('ill_posed_bulk_percent', 0):.2f}",
                    str(r["iterations"]),
                ]
            )
            prev = r["discharge"]
    return markdown_table(head, body)


def _extension_section(rows: list[dict]) -> list[str]:
    lines = []
    for kind in ("axisymmetric", "plane"):
        mine = {
            r["outlet_extension"]: r for r in rows if r["kinematics"] == kind and r.get("converged")
        }
        if 0.0 not in mine or len(mine) < 2:
            continue
        base = mine[0.0]
        for length, r in sorted(mine.items()):
            if length == 0.0:
                continue
            diff = r["discharge"] - base["discharge"]
            bar = max(base.get("discharge_error") or 0, r.get("discharge_error") or 0)
            lines.append(
                f"- {kind}: jet of length {1000 * length:.0f} mm below the orifice: Q "
                f"{r['discharge']:.4g} against {base['discharge']:.4g} "
                f"({100 * diff / base['discharge']:+.2f} %; the error bar is "
                f"{100 * bar / base['discharge']:.2f} %: "
                + ("within it" if abs(diff) <= bar else "**larger than the error bar**")
                + ")"
            )
    return lines


def _inertia_section(rows: list[dict]) -> list[str]:
    head = [
        "gamma (1/(kPa s))",
        "inertia",
        "peak wall stress (kPa)",
        "discharge (m^2/s)",
        "outlet axis velocity (m/s)",
        "outlet Fr",
        "steps",
    ]
    body = []
    for r in sorted(rows, key=lambda r: (r["gamma"], str(r["inertia"]))):
        body.append(
            [
                f"{r['gamma']:g}",
                "on" if r["inertia"] in (True, "True") else "off",
                _pm(r["max_wall_stress_kPa"], r.get("max_wall_stress_kPa_error"), 4),
                _pm(r["discharge"], r.get("discharge_error"), 4),
                _pm(r["axis_velocity_outlet_m_s"], r.get("axis_velocity_outlet_m_s_error"), 3),
                f"{r['outlet_froude']:.3g}",
                str(r["iterations"]),
            ]
        )
    return markdown_table(head, body)


def report(studies: dict[str, list[dict]], png: str, refinement: int) -> str:
    """The markdown report of the studies (keys: the study files' names without .toml)."""
    fill = studies.get("beverloo_fill", [])
    flat = next(
        (
            r
            for r in fill
            if r["kinematics"] == "axisymmetric"
            and abs(r["fill_height"] - 0.12) < 1e-9
            and r.get("converged")
        ),
        None,
    )
    lines = [
        "# A discharge that is a prediction: the flat-bottomed silo against Beverloo",
        "",
        f"Glass beads (mu(I) of Jop, Forterre & Pouliquen 2006: mu_s = tan 20.9 deg, mu_2 = tan "
        f"32.76 deg, I_0 = 0.279, d = 0.53 mm, rho_s = 2450 kg/m^3, solid fraction 0.6), "
        f"partially regularised at low I (Barker & Gray 2017), a smooth viscosity floor of 1e-5 "
        f"kPa s reached by continuation, inertia on; bin 0.2 m wide, refinement {refinement}, "
        "every run converged to 1e-8 with its error bar (companion meshes with the counts "
        "halved and quartered; the grid convergence index of :mod:`silo_dolfinx.error_bar`, "
        "three grids for the flow rates where monotone). Beverloo's W = C rho_b sqrt(g) "
        "(D - k d)^n, "
        "n = 5/2 (circular orifice) and 3/2 (slot), with the usual C = "
        f"{C_BEVERLOO['axisymmetric']} (slot C' = {C_BEVERLOO['plane']}) and k = {K_BEVERLOO} "
        "[recalled: Nedderman 1992]; the "
        "model's volume discharge Q = W / rho_b. Regenerated by `scripts/beverloo.py` from the "
        "study files `scripts/studies/beverloo_*.toml` and `paper_inertia.toml`.",
        "",
        "![discharge against orifice size](beverloo.png)",
        "",
        "## Discharge against the orifice size",
        "",
    ]
    lines += _orifice_section(
        studies.get("beverloo_orifice", []), "mu(I) with inertia", ("kinematics",)
    )
    lines += _runs_table(studies.get("beverloo_orifice", []))
    lines += [""]
    lines += _orifice_section(
        studies.get("beverloo_gray_stiles", []),
        "the paper's law (well-posed, eq. 19) with inertia",
        ("kinematics", "gamma"),
    )
    lines += ["## Fill height: hour-glass or clepsydra", ""]
    lines += _fill_section(fill, "mu(I)")
    lines += _fill_section(studies.get("beverloo_fill_r8", []), "mu(I), refinement 8")
    lines += _fill_section(studies.get("beverloo_fill_r16", []), "mu(I), refinement 16")
    lines += _fill_section(studies.get("beverloo_fill_r32", []), "mu(I), refinement 32")
    lines += _fill_limit(
        {
            4: fill,
            8: studies.get("beverloo_fill_r8", []),
            16: studies.get("beverloo_fill_r16", []),
            32: studies.get("beverloo_fill_r32", []),
        }
    )
    lines += _fill_section(
        studies.get("beverloo_fill_bin", []),
        "mu(I), H counted in bin diameters D_bin (0.2 m)",
        _bin_width,
        "D_bin",
    )
    lines += _fill_section(
        studies.get("beverloo_fill_gray_stiles", []), "the paper's law, gamma 1e5"
    )
    lines += ["", "## Hopper half-angle (conical, D = 30 mm, bin radius 0.1 m)", ""]
    lines += _hopper_section(studies.get("beverloo_hopper", []), flat)
    lines += ["", "## The remedy for the high-I range: the viscosity floor (D = 32 mm)", ""]
    lines += _floor_section(studies.get("beverloo_floor", []))
    lines += ["", "## The outlet condition (D = 32 mm)", ""]
    lines += _extension_section(studies.get("beverloo_extension", []))
    lines += ["", "## The paper's silo with inertia (refinement 4)", ""]
    lines += _inertia_section(studies.get("paper_inertia", []))
    return "\n".join(lines) + "\n"
