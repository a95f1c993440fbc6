"""Quick matplotlib figures of the wall and axis profiles (written by rank 0 only)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def wall_plot(
    wall: np.ndarray, path: Path, title: str = "", junction_height: float | None = None
) -> None:
    """Wall normal stress (kPa) against height (m), with the element pressure beside it."""
    fig, ax = plt.subplots(figsize=(4.5, 5.5), layout="constrained")
    if junction_height is not None:
        ax.axhline(junction_height, color="0.7", lw=0.8, ls=":", label="bin-hopper junction")
    ax.plot(wall[:, 2], wall[:, 0], "o-", label=r"$\sigma_n = p - n\cdot S\cdot n$")
    ax.plot(wall[:, 3], wall[:, 0], "--", color="0.5", label="element pressure $p$")
    ax.set_xlabel("wall normal stress (kPa)")
    ax.set_ylabel("height above outlet (m)")
    ax.set_title(f"{title}: wall normal stress")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def axis_plot(axis: np.ndarray, path: Path, title: str = "") -> None:
    """Downward velocity on the symmetry axis (m/s) against height (m)."""
    fig, ax = plt.subplots(figsize=(4.5, 5.5), layout="constrained")
    ax.plot(-axis[:, 1], axis[:, 0], "o-", ms=3)
    ax.set_xlabel("downward velocity on the axis (m/s)")
    ax.set_ylabel("height above outlet (m)")
    ax.set_title(f"{title}: axis velocity")
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=120)
    plt.close(fig)
