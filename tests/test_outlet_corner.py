"""The wall's peak (quantities): between the facets, and beyond the outlet edge's corner spike."""

from mpi4py import MPI

import numpy as np
import pytest

from silo_dolfinx import wall_peak
from silo_dolfinx.cases import case_scene
from silo_dolfinx.io import summary
from silo_dolfinx.quantities import WALL
from silo_dolfinx.simulation import run


def _wall(heights, sigma_n) -> np.ndarray:
    rows = np.zeros((len(heights), 11))
    rows[:, WALL.height], rows[:, WALL.sigma_n] = heights, sigma_n
    return rows


def test_a_spike_at_the_outlet_edge_is_flagged_with_the_peak_beyond_its_decay():
    # The default silo at r = 16 (cell viscosity), its first facets and the junction: 22.78 kPa
    # at the outlet edge, 13.4 one facet up, the junction's 22.77 at 0.772 m. Caught: the decay
    # not skipped (the peak beyond would be the next facet's), the spike's threshold ignored,
    # a spike flagged where the largest stress is not at the lower end.
    heights = [0.001, 0.0031, 0.0054, 0.2, 0.5, 0.772, 0.9, 1.5]
    sigma = [22.78, 13.42, 10.66, 9.0, 16.0, 22.77, 20.0, 5.0]
    corner = wall_peak.outlet_corner(_wall(heights, sigma))
    # beyond: the junction's facet value, at the vertex of the parabola through it and its
    # neighbours (a straight vertical wall: the arc length is the height)
    a, b, _ = np.polyfit(heights[4:7], sigma[4:7], 2)
    assert corner.keys() == {"height_m", "kPa", "next_kPa", "beyond_kPa", "beyond_height_m"}
    assert (corner["height_m"], corner["kPa"], corner["next_kPa"]) == (0.001, 22.78, 13.42)
    assert corner["beyond_kPa"] == 22.77
    assert corner["beyond_height_m"] == pytest.approx(-b / (2 * a))
    assert 0.5 < corner["beyond_height_m"] < 0.772
    # the qoi's peak is the one beyond the spike (caught: the spike left as the qoi)
    axis = np.array([[0.0, -0.5]])
    qoi = wall_peak.quantities_of_interest(_wall(heights, sigma), axis, 0.1, False, True, corner)
    assert (qoi["max_wall_stress_kPa"], qoi["max_wall_stress_height_m"]) == (
        corner["beyond_kPa"],
        corner["beyond_height_m"],
    )
    # finer, the spike's second facet above the junction: still the junction beyond the decay
    finer = wall_peak.outlet_corner(_wall(heights, [30.0, 24.0, 18.0, *sigma[3:]]))
    assert (finer["kPa"], finer["beyond_kPa"]) == (30.0, 22.77)
    assert finer["beyond_height_m"] == pytest.approx(-b / (2 * a))
    # the flat silo's wall: largest at the floor, but 1.04x the next facet (Janssen, no spike)
    flat = _wall([0.001, 0.005, 0.011, 0.018], [1.85, 1.78, 1.66, 1.52])
    assert wall_peak.outlet_corner(flat) is None
    assert wall_peak.outlet_corner(_wall([0.001, 0.005, 0.011], [1.2, 1.01, 0.9])) is None
    assert wall_peak.outlet_corner(_wall(heights, [9.0] + sigma[1:])) is None
    # a wall that falls all the way up has no peak beyond a spike; tension is no spike
    assert wall_peak.outlet_corner(_wall([0.001, 0.01, 0.5], [3.0, 1.0, 0.5])) is None
    assert wall_peak.outlet_corner(_wall([0.001, 0.01, 0.5], [0.1, -0.2, 0.05])) is None


def test_the_peak_of_a_straight_wall_lies_between_its_facets():
    # sigma_n = 20 - 50 s^2 in the arc length s from the peak at 0.78 m on an inclined wall,
    # sampled at uneven facet midpoints: the vertex is exact, the value the facet's (19.98 kPa
    # at 0.76 m). Caught: the facet's midpoint, a wrong second difference, the height not
    # interpolated, the parabola's maximum as the value (20 kPa).
    heights = np.array([0.5, 0.7, 0.76, 0.81, 1.0, 1.2])
    rows = _wall(heights, 20.0 - 50.0 * 1.25 * (heights - 0.78) ** 2)
    rows[:, WALL.x], rows[:, WALL.n_y] = 0.3 + 0.5 * heights, -0.45  # arc length sqrt(1.25) dy
    axis = np.array([[0.0, -0.5]])
    qoi = wall_peak.quantities_of_interest(rows, axis, 0.1, False)
    assert qoi["max_wall_stress_kPa"] == rows[2, WALL.sigma_n] == pytest.approx(19.975)
    assert qoi["max_wall_stress_height_m"] == pytest.approx(0.78, abs=1e-12)
    # in 3D (the rows no line), on a plateau, and on a corner facet: the facet's own
    facet = (rows[2, WALL.sigma_n], 0.76)
    qoi = wall_peak.quantities_of_interest(rows, axis, 0.1, False, profile=False)
    assert (qoi["max_wall_stress_kPa"], qoi["max_wall_stress_height_m"]) == facet
    rows[1:4, WALL.sigma_n] = 19.0
    assert wall_peak.peak_height(rows, 2) == 0.76
    # a vertical bin from the fifth facet up: the fourth, the peak's neighbour, is beside the
    # bend (the kink below the silo's junction, which the parabola does not follow)
    rows[4:, WALL.n_y] = 0.0
    rows[2, WALL.sigma_n] = 19.5
    assert wall_peak.peak_height(rows, 2) == 0.76


def test_a_silo_with_a_fine_outlet_corner_reports_the_junction_peak():
    # The default silo at r = 3 with its rows graded to 0.003 and a 2 mm wall layer: the facet
    # at the outlet edge holds 27.6 kPa, the junction 25.3 kPa at 0.78 m (measured). Caught:
    # the spike not passed to the qoi (the peak would be the spike's, at 0.0005 m), the check
    # skipped in a run, summary.json without it.
    scene = case_scene("silo", refinement=3, row_grading=0.003, layer_thickness=0.002)
    result = run(scene, MPI.COMM_WORLD)
    assert result.solve.converged
    corner = result.outlet_corner
    assert corner is not None and corner["height_m"] < 0.001
    assert corner["kPa"] == result.wall[0, WALL.sigma_n] > result.qoi["max_wall_stress_kPa"]
    assert (
        result.qoi["max_wall_stress_kPa"]
        == corner["beyond_kPa"]
        == max(result.wall[result.wall[:, WALL.height] > 0.1, WALL.sigma_n])
    )
    assert 0.7 < result.qoi["max_wall_stress_height_m"] < 0.85
    assert summary(result)["outlet_corner"] == corner
