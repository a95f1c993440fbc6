"""The per-cell fields as a VTU file any VTK reader opens, and their pictures (pyvista).

``cells.vtu`` holds the quadrilateral cells with, per cell, the velocity at the centre (m/s),
its magnitude, the pressure (kPa), the viscosity (kPa s) and its log10, and the ellipticity
indicator (< 0: elliptic). ``silo-dolfinx show RESULTS`` renders them to PNG off-screen.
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
    """Write the gathered cell fields (:func:`silo_dolfinx.quantities.cell_fields`)."""
    import pyvista as pv

    polygons = fields["polygons"]
    n = polygons.shape[0]
    points = np.column_stack([polygons.reshape(-1, 2), np.zeros(4 * n)])
    cells = np.column_stack([np.full(n, 4), np.arange(4 * n).reshape(n, 4)]).reshape(-1)
    grid = pv.UnstructuredGrid(cells, np.full(n, pv.CellType.QUAD, dtype=np.uint8), points)
    u = np.column_stack([fields["u"], np.zeros(n)])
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
    written = []
    for name, (title, cmap) in PICTURES.items():
        plotter = pv.Plotter(off_screen=True, window_size=(700, 1000))
        clim = (-1.0, 1.0) if name == "ellipticity" else None
        plotter.add_mesh(
            grid,
            scalars=name,
            cmap=cmap,
            clim=clim,
            lighting=False,
            scalar_bar_args={  # upright at the right: clear of the axes below the domain
                "title": title,
                "vertical": True,
                "position_x": 0.8,
                "position_y": 0.2,
                "height": 0.6,
            },
        )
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
