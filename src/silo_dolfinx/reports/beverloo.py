"""A discharge that is a prediction: the flat-bottomed silo against Beverloo, from study rows.

Beverloo, Leniger and van de Velde (1961): the mass rate of a circular orifice is
W = C rho_b sqrt(g) (D - k d)^(5/2), of a slot W = C' rho_b sqrt(g) L (b - k d)^(3/2); with
C ~ 0.58 (0.55-0.65 for glass beads) and k ~ 1.4-1.5 for spheres (Nedderman 1992) [recalled,
docs/design/beverloo.md]. The model's volume discharge Q = W / rho_b is fitted in that form with
the exponent fixed (Q^(1/n) is linear in D), and a free power law Q ~ D^n gives its exponent
with the range its error bars allow (:func:`silo_dolfinx.reports.discharge.exponents`).
Rose and Tanaka's hopper factor (tan theta tan phi_d)^-0.35 for theta < 90 deg - phi_d, phi_d
~ 45 deg (as quoted by Nedderman 1992) [recalled] is set beside the hopper runs. Units: m, s;
Q in m^3/s (axisymmetric) or m^2/s per unit depth (plane).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..materials.mu_i import GLASS_BEADS  # noqa: E402
from .discharge import BEVERLOO, exponents  # noqa: E402

#: Beverloo's constants as usually quoted for spheres (circular orifice; slot C' ~ 1.03).
C_BEVERLOO = {"axisymmetric": 0.58, "plane": 1.03}
K_BEVERLOO = 1.5
#: Rose and Tanaka's stagnant-zone angle, degrees.
PHI_D = 45.0
G = 9.81


def orifice(row: dict) -> float:
    """The orifice diameter or width D of a flat-silo run, m."""
    return float(row["orifice_width"])


def grain(row: dict) -> float:
    """The grain diameter d of a run, m (the glass beads' unless the run set it)."""
    return float(row.get("d") or GLASS_BEADS["d"])


def beverloo(size, kinematics: str, c: float | None = None, k: float = K_BEVERLOO, d=None):
    """Beverloo's volume discharge C sqrt(g) (D - k d)^n, m^3/s or m^2/s."""
    c = C_BEVERLOO[kinematics] if c is None else c
    d = GLASS_BEADS["d"] if d is None else d
    return c * math.sqrt(G) * np.maximum(np.asarray(size) - k * d, 0.0) ** BEVERLOO[kinematics]


def fit_beverloo(sizes, discharges, kinematics: str, d: float) -> tuple[float, float]:
    """(C, k) of Q = C sqrt(g) (D - k d)^n, n Beverloo's: Q^(1/n) is linear in D."""
    n = BEVERLOO[kinematics]
    slope, intercept = np.polyfit(np.asarray(sizes), np.asarray(discharges) ** (1 / n), 1)
    return float(slope**n / math.sqrt(G)), float(-intercept / (slope * d))


def rose_tanaka(half_angle_deg: float) -> float:
    """Rose and Tanaka's factor for a hopper of half-angle theta (1 for theta >= 90 - phi_d)."""
    if half_angle_deg >= 90.0 - PHI_D:
        return 1.0
    return (math.tan(math.radians(half_angle_deg)) * math.tan(math.radians(PHI_D))) ** -0.35


def orifice_table(rows: list[dict], keys=("kinematics", "law", "gamma")) -> list[dict]:
    """Per group: the exponent (error-bar range), Beverloo's C and k fitted, and the runs."""
    out = []
    for e in exponents(rows, keys, orifice):
        mine = [r for r in rows if r.get("converged") and all(r.get(k) == e[k] for k in keys)]
        mine.sort(key=orifice)
        sizes = [orifice(r) for r in mine]
        c, k = fit_beverloo(sizes, [r["discharge"] for r in mine], e["kinematics"], grain(mine[0]))
        out.append(
            {
                **e,
                "C": c,
                "k": k,
                "D_over_d": (sizes[0] / grain(mine[0]), sizes[-1] / grain(mine[0])),
            }
        )
    return out


def changes(values: list[float]) -> list[float]:
    """Relative change from each value to the next."""
    return [b / a - 1 for a, b in zip(values, values[1:], strict=False)]


def plot(orifice_rows: list[dict], gray_rows: list[dict], path: Path) -> None:
    """Log-log Q against D with error bars, Beverloo's line and the paper's law, per kind."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), layout="constrained")
    for ax, kind in zip(axes, ("axisymmetric", "plane"), strict=True):
        mine = sorted(
            (r for r in orifice_rows if r["kinematics"] == kind and r["converged"]), key=orifice
        )
        if mine:
            d = np.array([orifice(r) for r in mine])
            q = np.array([r["discharge"] for r in mine])
            e = np.array([r.get("discharge_error") or 0.0 for r in mine])
            ax.errorbar(
                d,
                q,
                yerr=np.minimum(e, 0.99 * q),
                marker="o",
                ms=4,
                capsize=2,
                color="C0",
                label="mu(I) + inertia (error bar)",
            )
            dd = np.linspace(d[0] * 0.9, d[-1] * 1.1, 50)
            ax.plot(
                dd,
                beverloo(dd, kind),
                "k--",
                lw=1,
                label=f"Beverloo, C = {C_BEVERLOO[kind]:g}, k = {K_BEVERLOO:g}",
            )
            c, k = fit_beverloo(d, q, kind, grain(mine[0]))
            ax.plot(
                dd, beverloo(dd, kind, c, k), "C0:", lw=1, label=f"fit: C = {c:.3g}, k = {k:.2g}"
            )
        for i, gamma in enumerate(
            sorted({r["gamma"] for r in gray_rows if r["kinematics"] == kind})
        ):
            g = sorted(
                (
                    r
                    for r in gray_rows
                    if r["kinematics"] == kind and r["gamma"] == gamma and r["converged"]
                ),
                key=orifice,
            )
            if g:
                ax.plot(
                    [orifice(r) for r in g],
                    [r["discharge"] for r in g],
                    marker="s",
                    ms=3,
                    lw=0.8,
                    color=f"C{i + 1}",
                    label=f"paper's law + inertia, gamma {gamma:g}",
                )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("orifice diameter / slot width D (m)")
        ax.set_ylabel("discharge (m^3/s)" if kind == "axisymmetric" else "discharge (m^2/s)")
        ax.set_title("circular orifice" if kind == "axisymmetric" else "slot", fontsize="medium")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="x-small")
    fig.savefig(path, dpi=120)
    plt.close(fig)
