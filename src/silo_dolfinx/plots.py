"""Quick matplotlib figures of the wall and axis profiles (written by rank 0 only)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .quantities import WALL  # noqa: E402


def wall_plot(
    wall: np.ndarray,
    path: Path,
    title: str = "",
    junction_height: float | None = None,
    references: list | None = None,
    peak: tuple[float, float, float, float] | None = None,
    ratios: tuple[float | None, float | None] = (None, None),
) -> bool:
    """Wall normal stress and shear traction (kPa) against height (m), with reference curves.

    With the columns tau / sigma_n and K (:mod:`silo_dolfinx.wall_ratios`) a second panel shows
    the mobilised wall friction and the lateral pressure ratio against height.

    Args:
        wall: rows (height, x, sigma_n, p, tau) of :func:`silo_dolfinx.quantities.wall_stress`.
        path: the PNG to write.
        title: the run's caption (scene, mesh, solver, converged or not).
        junction_height: height of the bin-hopper junction, m, if any.
        references: (label, heights m, kPa) curves, e.g. EN 1991-4's.
        peak: (sigma_n kPa, height m, their estimated errors) of the peak, drawn as an error
            bar, or None.
        ratios: the given wall friction tan(phi_w) and EN 1991-4's K, drawn as vertical lines
            in the second panel (None: not drawn).

    Returns:
        Whether the caption lies inside the figure.
    """
    panels = wall.shape[1] > WALL.K
    fig, axes = plt.subplots(
        1,
        2 if panels else 1,
        figsize=(9.5 if panels else 5.5, 6.0),
        layout="constrained",
        squeeze=False,
        sharey=True,
    )
    ax = axes[0, 0]
    if junction_height is not None:
        ax.axhline(junction_height, color="0.7", lw=0.8, ls=":", label="bin-hopper junction")
    ax.plot(wall[:, 2], wall[:, 0], "o-", label=r"$\sigma_n = p - n\cdot S\cdot n$")
    ax.plot(wall[:, 3], wall[:, 0], "--", color="0.5", label="element pressure $p$")
    if wall.shape[1] > 4:
        ax.plot(wall[:, 4], wall[:, 0], "s-", ms=3, label=r"wall shear $\tau = t\cdot S\cdot n$")
    if peak is not None:
        ax.errorbar(
            peak[0],
            peak[1],
            xerr=peak[2],
            yerr=peak[3],
            fmt="none",
            ecolor="k",
            capsize=4,
            label="peak with its estimated error",
        )
    for i, (label, y, value) in enumerate(references or []):
        ax.plot(value, y, ls=(0, (4, 2)), color=f"C{i + 2}", label=label)
    ax.set_xlabel("wall traction (kPa)")
    ax.set_ylabel("height above outlet (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    if panels:
        _ratio_panel(axes[0, 1], wall, junction_height, *ratios)
    return _save(fig, ax, title, path)


def _ratio_panel(ax, wall, junction_height, friction_given, k_reference) -> None:
    """Mobilised wall friction tau / sigma_n and lateral ratio K against height."""
    if junction_height is not None:
        ax.axhline(junction_height, color="0.7", lw=0.8, ls=":")
    ax.plot(wall[:, WALL.friction], wall[:, 0], "o-", ms=3, color="C3", label=r"$\tau / \sigma_n$")
    ax.plot(
        wall[:, WALL.K], wall[:, 0], "s-", ms=3, color="C4", label=r"$K = \sigma_n / \bar\sigma_v$"
    )
    if friction_given is not None:
        ax.axvline(friction_given, color="C3", ls="--", lw=1, label=r"given $\tan\phi_w$")
    if k_reference is not None:
        ax.axvline(k_reference, color="C4", ls="--", lw=1, label="EN 1991-4 K = 1.1(1 − sin φ)")
    ratios = wall[:, [WALL.friction, WALL.K]]
    finite = ratios[np.isfinite(ratios)]
    high = min(2.0, float(finite.max())) if finite.size else 1.0
    ax.set_xlim(0.0, max(1.05 * high, 1.1 * (friction_given or 0), 1.1 * (k_reference or 0)))
    ax.set_xlabel("mobilised wall friction, lateral pressure ratio")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def axis_plot(axis: np.ndarray, path: Path, title: str = "") -> bool:
    """Downward velocity on the symmetry axis (m/s) against height (m)."""
    fig, ax = plt.subplots(figsize=(4.5, 5.5), layout="constrained")
    ax.plot(-axis[:, 1], axis[:, 0], "o-", ms=3)
    ax.set_xlabel("downward velocity on the axis (m/s)")
    ax.set_ylabel("height above outlet (m)")
    ax.grid(alpha=0.3)
    return _save(fig, ax, title, path)


def _save(fig, ax, title: str, path: Path) -> bool:
    """Set the caption wrapped to the figure's width, save; True if it lies inside the figure.

    Each caption line is wrapped at the characters a line of the small font holds across the
    figure (about 13 per inch), so a long scene label or warning is not clipped at its sides.
    """
    width = max(20, int(13 * fig.get_figwidth()))
    lines = [textwrap.fill(line, width) for line in title.split("\n")] if title else []
    caption = "\n".join(lines)
    # one panel: its title; several: the figure's, centred over all of them
    text = (
        fig.suptitle(caption, fontsize="small")
        if len(fig.axes) > 1
        else ax.set_title(caption, fontsize="small")
    )
    fig.canvas.draw()  # the layout, then the caption's extent in it
    box, frame = text.get_window_extent(), fig.bbox
    inside = box.x0 >= frame.x0 and box.x1 <= frame.x1 and box.y1 <= frame.y1
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return bool(inside)
