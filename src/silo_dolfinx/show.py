"""The per-cell fields as a VTU file any VTK reader opens, and their pictures (pyvista).

``cells.vtu`` holds the cells (quadrilaterals in 2D, hexahedra in 3D) with, per cell, the
velocity at the centre (m/s), its magnitude, the pressure (kPa), the viscosity (kPa s) and its
log10, and the ellipticity indicator (< 0: elliptic). ``silo-dolfinx show RESULTS`` renders
them to PNG off-screen: the meridian section in 2D; in 3D the vertical section on the symmetry
plane y = 0 beside the horizontal slice at mid-height.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

#: The file name of the per-cell fields in a results folder.
VTU = "cells.vtu"
#: What ``show`` draws: array name -> (title, colour map).
PICTURES = {
    "speed": ("speed (m/s)", "viridis"),
    "p": ("pressure p (kPa)", "plasma"),
    "log10_mu": ("log10 viscosity (kPa s)", "cividis"),
    "ellipticity": ("ellipticity indicator (< 0: elliptic)", "coolwarm"),
}


def write_vtu(fields: dict[str, np.ndarray], path: Path) -> None:
    """Write the gathered cell fields (:func:`silo_dolfinx.cell_fields.cell_fields`)."""
    import pyvista as pv

    corners = fields["polygons"]
    n, k, gdim = corners.shape  # k = 4 (2D) or 8 (3D) corners per cell
    points = corners.reshape(-1, gdim)
    if gdim == 2:
        points = np.column_stack([points, np.zeros(k * n)])
    cells = np.column_stack([np.full(n, k), np.arange(k * n).reshape(n, k)]).reshape(-1)
    kind = pv.CellType.QUAD if k == 4 else pv.CellType.HEXAHEDRON
    grid = pv.UnstructuredGrid(cells, np.full(n, kind, dtype=np.uint8), points)
    u = fields["u"] if gdim == 3 else np.column_stack([fields["u"], np.zeros(n)])
    grid.cell_data["u"] = u
    grid.cell_data["speed"] = np.linalg.norm(fields["u"], axis=1)
    grid.cell_data["p"] = fields["p"]
    grid.cell_data["mu"] = fields["mu"]
    grid.cell_data["log10_mu"] = np.log10(fields["mu"])
    grid.cell_data["ellipticity"] = fields["ellipticity"]
    grid.save(str(path))


def render(folder: Path) -> list[Path]:
    """PNG pictures of a results folder's ``cells.vtu``, written into it; returns their paths.

    Raises:
        FileNotFoundError: the folder has no ``cells.vtu`` (run with ``--outputs`` fields).
    """
    import pyvista as pv

    # Off-screen, VTK first tries an X server and logs a warning when there is none (the
    # picture is made all the same): only its errors reach the user.
    pv.vtk_verbosity("error")
    path = Path(folder) / VTU
    if not path.is_file():
        raise FileNotFoundError(
            f"{str(path)!r} does not exist: RESULTS must be a results folder written with the "
            "'fields' output"
        )
    grid = pv.read(str(path))
    label, info = "", {}
    summary = Path(folder) / "summary.json"
    if summary.is_file():
        info = json.loads(summary.read_text())
        state = "converged" if info.get("converged") else "NOT converged"
        label = (
            f"{info.get('scene')}, {info.get('ncells')} cells, {info.get('solver')}: {state}, "
            f"law {info.get('wellposedness', {}).get('law')}"
        )
    if grid.get_cell(0).type == pv.CellType.HEXAHEDRON:
        return _render_3d(grid, Path(folder), label)
    written = []
    for name, (title, cmap) in PICTURES.items():
        plotter = pv.Plotter(off_screen=True, window_size=(700, 1000))
        _add(plotter, grid, name, title, cmap)
        if label:
            plotter.add_text(label, position="upper_left", font_size=9)
        axial = "r" if info.get("kinematics") == "axisymmetric" else "x"
        plotter.show_bounds(
            xtitle=f"{axial} (m)",
            ytitle="y (m)",
            show_zaxis=False,
            show_zlabels=False,
            font_size=10,
        )
        plotter.view_xy()
        out = Path(folder) / f"show_{name}.png"
        plotter.screenshot(str(out))
        plotter.close()
        written.append(out)
    return written


def _add(plotter, grid, name: str, title: str, cmap: str, clim=None) -> None:
    """One field on a grid, its colour bar upright at the right (clear of the axes)."""
    plotter.add_mesh(
        grid,
        scalars=name,
        cmap=cmap,
        clim=(-1.0, 1.0) if name == "ellipticity" else clim,
        lighting=False,
        scalar_bar_args={
            "title": title,
            "vertical": True,
            "position_x": 0.8,
            "position_y": 0.2,
            "height": 0.6,
        },
    )


def _render_3d(grid, folder: Path, label: str) -> list[Path]:
    """Per field: the section y = 0 (x against z) beside the slice at mid-height (x, y)."""
    import pyvista as pv

    x0, x1, y0, y1, z0, z1 = grid.bounds
    # just inside the symmetry plane: the section is the cells' data there, not a face
    section = grid.slice(normal="y", origin=(0.5 * (x0 + x1), y0 + 1e-6 * (y1 - y0), 0.5 * z1))
    level = z0 + 0.5 * (z1 - z0)
    horizontal = grid.slice(normal="z", origin=(0.5 * (x0 + x1), 0.5 * (y0 + y1), level))
    written = []
    for name, (title, cmap) in PICTURES.items():
        values = grid.cell_data[name]
        clim = (float(np.min(values)), float(np.max(values)))
        plotter = pv.Plotter(off_screen=True, shape=(1, 2), window_size=(1400, 1000))
        for col, (cut, what, view) in enumerate(
            (
                (section, "vertical section y = 0", "xz"),
                (horizontal, f"slice z = {level:.3g} m", "xy"),
            )
        ):
            plotter.subplot(0, col)
            _add(plotter, cut, name, title, cmap, clim)
            plotter.add_text(f"{label}\n{what}" if label else what, font_size=9)
            plotter.show_bounds(xtitle="x (m)", ytitle="y (m)", ztitle="z (m)", font_size=10)
            plotter.view_xz() if view == "xz" else plotter.view_xy()
        out = folder / f"show_{name}.png"
        plotter.screenshot(str(out))
        plotter.close()
        written.append(out)
    return written
