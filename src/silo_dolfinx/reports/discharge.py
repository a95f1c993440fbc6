"""Discharge against outlet size: the fitted exponent beside Beverloo's, from a study's rows.

Beverloo's correlation gives Q ~ D^(5/2) for a circular orifice and Q ~ D^(3/2) per unit length
for a slot (D the orifice diameter or width; Beverloo, Leniger and van de Velde 1961). This model
is quasi-static with a rate term (eq. 19), so its discharge need not follow it; the report
states what it does. Units: m, m^2/s (plane, per unit depth), m^3/s (axisymmetric).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..tables import markdown_table  # noqa: E402

#: Beverloo's exponents: circular orifice (axisymmetric), slot (plane).
BEVERLOO = {"axisymmetric": 2.5, "plane": 1.5}
GROUP = ("kinematics", "law", "gamma")


def fit(sizes, discharges) -> float:
    """Least-squares exponent n of Q ~ D^n (NaN with fewer than two positive points)."""
    pts = [(math.log(d), math.log(q)) for d, q in zip(sizes, discharges, strict=True) if q > 0]
    if len(pts) < 2:
        return math.nan
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def hopper_outlet(row: dict) -> float:
    """The outlet diameter or width D of a hopper run, m."""
    return 2 * row["outlet_radius"]


def groups(rows: list[dict], keys=GROUP, size=hopper_outlet) -> dict[tuple, list[dict]]:
    """Converged rows by ``keys`` (default (kinematics, law, gamma)), each sorted by size."""
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        if r.get("converged"):
            out.setdefault(tuple(r.get(k) for k in keys), []).append(r)
    return {k: sorted(v, key=size) for k, v in sorted(out.items(), key=lambda kv: str(kv[0]))}


def exponents(rows: list[dict], keys=GROUP, size=hopper_outlet) -> list[dict]:
    """Per group: the fitted exponent, its spread from the error bars, the local exponents."""
    table = []
    for key, mine in groups(rows, keys, size).items():
        d = [size(r) for r in mine]
        q = [r["discharge"] for r in mine]
        e = [r.get("discharge_error", 0.0) for r in mine]
        n = fit(d, q)
        # the steepest and flattest exponents the error bars allow (ends moved apart / together)
        lo = fit([d[0], d[-1]], [q[0] + e[0], max(q[-1] - e[-1], 1e-300)])
        hi = fit([d[0], d[-1]], [max(q[0] - e[0], 1e-300), q[-1] + e[-1]])
        local = [fit(d[i : i + 2], q[i : i + 2]) for i in range(len(d) - 1)]
        table.append(
            dict(zip(keys, key, strict=True), n=n, n_low=lo, n_high=hi, local=local, runs=len(d))
        )
    return table


def plot(rows: list[dict], path: Path) -> None:
    """Log-log discharge against outlet size with error bars, one panel per kinematics."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), layout="constrained")
    for ax, kind in zip(axes, ("axisymmetric", "plane"), strict=True):
        for i, (key, mine) in enumerate(g for g in groups(rows).items() if g[0][0] == kind):
            d = np.array([2 * r["outlet_radius"] for r in mine])
            q = np.array([r["discharge"] for r in mine])
            e = np.array([r.get("discharge_error", 0.0) for r in mine])
            ax.errorbar(
                d,
                q,
                yerr=np.minimum(e, 0.99 * q),
                marker="o",
                ms=3,
                capsize=2,
                color=f"C{i}",
                label=f"law {key[1]}, gamma {key[2]:g}",
            )
        ref = next(iter(g for g in groups(rows).items() if g[0][0] == kind), None)
        if ref is not None:
            d = np.array([2 * r["outlet_radius"] for r in ref[1]])
            q0 = ref[1][0]["discharge"]
            ax.plot(
                d,
                q0 * (d / d[0]) ** BEVERLOO[kind],
                "k--",
                lw=0.8,
                label=f"slope {BEVERLOO[kind]:g} (Beverloo)",
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("outlet diameter / width D (m)")
        ax.set_ylabel("discharge (m^3/s)" if kind == "axisymmetric" else "discharge (m^2/s)")
        ax.set_title(
            f"{'conical' if kind == 'axisymmetric' else 'wedge'} hopper", fontsize="medium"
        )
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="x-small")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def report(rows: list[dict], png: str) -> str:
    """Markdown: the exponents per group against Beverloo's, and the figure."""
    table = exponents(rows)
    r0 = rows[0]
    lines = [
        "# Discharge against outlet size",
        "",
        f"Hopper half-angle {r0.get('half_angle_deg', '-')} deg, refinement "
        f"{r0.get('refinement', '-')} (graded default mesh), each run converged to 1e-8 with its "
        "error bar (companion mesh; `scripts/studies/discharge_outlet.toml`). Q ~ D^n fitted by "
        "least squares over the outlet sizes; 'error-bar range': the exponents between the "
        "smallest and largest outlet that the error bars allow.",
        "",
    ]
    body = [
        [
            t["kinematics"],
            t["law"],
            f"{t['gamma']:g}",
            t["runs"],
            f"{t['n']:.2f}",
            f"{min(t['n_low'], t['n_high']):.2f} to {max(t['n_low'], t['n_high']):.2f}",
            ", ".join(f"{x:.2f}" for x in t["local"]),
            f"{BEVERLOO[t['kinematics']]:g}",
        ]
        for t in table
    ]
    lines += markdown_table(
        ["kinematics", "law", "gamma", "sizes", "n", "error-bar range", "local n", "Beverloo"],
        body,
    )
    lines += [""]
    for kind, shape in (("axisymmetric", "conical"), ("plane", "wedge")):
        mine = [t for t in table if t["kinematics"] == kind]
        if not mine:
            continue
        ns = [t["n"] for t in mine]
        by_gamma = sorted({t["gamma"] for t in mine})
        trend = ", ".join(
            f"gamma {g:g}: " + "/".join(f"{t['n']:.2f}" for t in mine if t["gamma"] == g)
            for g in by_gamma
        )
        laws = (
            max(
                abs(a["n"] - b["n"])
                for a in mine
                for b in mine
                if a["gamma"] == b["gamma"] and a["law"] != b["law"]
            )
            if len({t["law"] for t in mine}) > 1
            else math.nan
        )
        lines.append(
            f"- {shape} hopper: n = {min(ns):.2f} to {max(ns):.2f} against Beverloo's "
            f"{BEVERLOO[kind]:g} ({trend} with the paper/well-posed law); the law changes n by at "
            f"most {laws:.2f}."
        )
    lines += [
        "",
        "The model does not follow Beverloo: its exponent is about 2 larger, near the viscous "
        "scaling of a converging channel (Q ~ rho g D^4 / mu for a cone, D^3 per unit depth for "
        "a slot), and it grows with the fluidity gamma, i.e. as the rate term of eq. 19 matters "
        "less. Beverloo's exponent comes from the inertial free fall of grains through the "
        "orifice, which a quasi-static model without inertia cannot represent. The hopper "
        "keeps its cone height (3.5 m), so the top radius grows with the outlet.",
        "",
        f"![discharge against outlet size]({png})",
        "",
    ]
    return "\n".join(lines) + "\n"
