"""Figures of the paper's kind: profile overlays, viscosity bands, velocity field, zeta plateau.

Matplotlib for plots (written by the calling rank), pyvista off-screen for the velocity field.
Units: heights in m, stresses in kPa, velocities in m/s, viscosity in kPa s.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402

#: The paper's viscosity bands of figs. 6 and 8, kPa s.
MU_BANDS = (0.01, 10.0, 100.0, 1000.0)
_BAND_COLOURS = ("#3b6fb6", "#7fb8d8", "#f2c46d", "#c8553d")


def profile_overlay(
    curves,
    path: Path,
    xlabel: str,
    title: str,
    references=(),
    note: str = "",
    horizontal: float | None = None,
) -> None:
    """Profiles against height: curves = [(label, heights, values[, plot kwargs])].

    References (engineering formulas) are drawn in black, one line style each; ``note`` (which
    formula, which parameters, where it does not apply) is printed under the legend.
    """
    fig, ax = plt.subplots(figsize=(8.2, 6.0), layout="constrained")
    if horizontal is not None:
        ax.axhline(horizontal, color="0.75", lw=0.8, ls=":", label="bin-hopper junction")
    for label, y, x, *style in curves:
        kw = dict(marker="o", ms=2.5, lw=1.3)
        kw.update(style[0] if style else {})
        ax.plot(x, y, label=label, **kw)
    for (label, y, x), style in zip(references, ("--", "-.", ":"), strict=False):
        ax.plot(x, y, color="k", ls=style, lw=1.3, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("height above outlet (m)")
    ax.set_title(title, fontsize="medium")
    ax.grid(alpha=0.3)
    legend = ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
    if note:
        legend.set_title("\n".join(_wrap(note, 48)), prop={"size": "x-small"})
        legend._legend_box.align = "left"
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width)


def viscosity_bands(polygons: np.ndarray, mu: np.ndarray, path: Path, title: str) -> None:
    """Map of the element viscosity in the paper's four bands (figs. 6, 8)."""
    edges = [0.0, *MU_BANDS[1:], np.inf]
    cmap = ListedColormap(_BAND_COLOURS)
    norm = BoundaryNorm(edges, cmap.N)
    width = np.ptp(polygons[..., 0]) + 1e-12
    height = np.ptp(polygons[..., 1]) + 1e-12
    fig, ax = plt.subplots(figsize=(2.2 + 3.5 * width / height, 5.8), layout="constrained")
    pc = PolyCollection(
        polygons,
        array=np.clip(mu, 1e-300, None),
        cmap=cmap,
        norm=norm,
        edgecolors="0.3",
        linewidths=0.2,
    )
    ax.add_collection(pc)
    ax.set_xlim(polygons[..., 0].min(), polygons[..., 0].max())
    ax.set_ylim(polygons[..., 1].min(), polygons[..., 1].max())
    ax.set_aspect("equal")
    ax.set_xlabel("distance from the axis (m)")
    ax.set_ylabel("height above outlet (m)")
    ax.set_title(title, fontsize="medium")
    labels = ["0.01 to 10", "10 to 100", "100 to 1000", ">= 1000"]
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in _BAND_COLOURS]
    ax.legend(
        handles,
        [f"{lab} kPa s" for lab in labels],
        fontsize="x-small",
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
    )
    fig.savefig(path, dpi=130)
    plt.close(fig)


def velocity_field(V, u_values: np.ndarray, path: Path, title: str) -> None:
    """Speed colour map with velocity arrows (pyvista, off-screen); V the Q2 space (serial)."""
    import dolfinx.plot
    import pyvista

    topology, cell_types, x = dolfinx.plot.vtk_mesh(V)
    grid = pyvista.UnstructuredGrid(topology, cell_types, x)
    u = np.zeros((x.shape[0], 3))
    u[:, :2] = u_values.reshape(-1, 2)[: x.shape[0]]
    grid.point_data["u"] = u
    grid.point_data["speed (m/s)"] = np.linalg.norm(u, axis=1)
    pyvista.OFF_SCREEN = True
    plotter = pyvista.Plotter(off_screen=True, window_size=(700, 1000))
    plotter.add_mesh(grid, scalars="speed (m/s)", cmap="viridis", show_edges=False)
    speed = np.linalg.norm(u, axis=1)
    moving = np.flatnonzero(speed > 1e-9 * speed.max())  # no arrows on the no-slip wall
    pick = moving[:: max(1, moving.size // 250)]
    sample = pyvista.PolyData(x[pick])
    sample.point_data["u"] = u[pick]
    # arrows of one length show the direction; the colour shows the speed
    plotter.add_mesh(
        sample.glyph(orient="u", scale=False, factor=0.025 * np.ptp(x[:, 1])), color="white"
    )
    plotter.add_text(title, font_size=10)
    plotter.view_xy()
    plotter.camera.zoom(1.1)
    plotter.screenshot(str(path))
    plotter.close()


def value_against(
    xs, series, path: Path, xlabel: str, ylabel: str, title: str, logx: bool = True
) -> None:
    """A quantity against a parameter (e.g. figs. 21-22 against zeta): series = [(label, ys)]."""
    fig, ax = plt.subplots(figsize=(5.2, 4.0), layout="constrained")
    for label, ys in series:
        ax.plot(xs, ys, "o-", label=label)
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize="medium")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=130)
    plt.close(fig)
