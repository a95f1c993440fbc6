"""[robust-2] item 7: a figure's caption lies inside the figure, however long the run's label.

The caption of wall.png and axis.png is the run label, its error bars with the extrapolated rate,
and the console's warnings; at refinement 4 its lines ran past both sides of axis.png. Each
line is wrapped to the figure's width (plots._save); without the wrap these fail.
"""

from mpi4py import MPI

import numpy as np

from silo_dolfinx import plots
from silo_dolfinx.quantities import WALL

CAPTION = (
    "hopper, 43520 cells, newton, law wellposed: converged (residual 3.1e-09) with the floor "
    "continuation 0.1 -> 0.001 -> 1e-05 kPa s\n"
    "peak 23.28 ± 0.31 kPa, discharge 0.0918 ± 0.0061 m^3/s, extrapolated 0.0907 ± 0.0061 "
    "(± est. error)\n"
    "warning: 62 % of cells rigid; 14 ill-posed cells; outlet Froude 16 with inertia off; "
    "funnel flow"
)


def test_long_captions_fit_both_figures(mpi_tmp_path):
    if MPI.COMM_WORLD.rank == 0:  # figures are drawn on rank 0 only
        heights = np.linspace(0.0, 2.0, 9)
        axis = np.column_stack([heights, -np.sqrt(heights + 0.1)])
        wall = np.column_stack([heights, 0 * heights, 10 + heights, 8 + heights, 2 + heights])
        assert plots.axis_plot(axis, mpi_tmp_path / "axis.png", CAPTION)
        assert plots.wall_plot(wall, mpi_tmp_path / "wall.png", CAPTION)
        # with the slip, y, tau / sigma_n and K columns: two panels under one caption
        zero = 0 * heights
        ratios = np.column_stack([zero, zero, zero, zero, 0.3 + zero])
        two = np.column_stack([wall, ratios, 0.5 + 0 * heights])
        assert two.shape[1] == WALL.K + 1
        assert plots.wall_plot(two, mpi_tmp_path / "wall2.png", CAPTION, ratios=(0.36, 0.5))
        assert (mpi_tmp_path / "axis.png").stat().st_size > 0
    MPI.COMM_WORLD.Barrier()
