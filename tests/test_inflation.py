"""nav2's inflation cost (soadwa_cli.grids.inflation) against its formula at hand-chosen distances."""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.inflation import INSCRIBED, LETHAL, MAX_NON_OBSTACLE, inflation_costs

RES = 0.05
R_IN, R_INF, K = 0.22, 0.7, 3.0  # nav2_bringup's global costmap


def _one_obstacle(size: int = 41) -> GridMap:
    occ = np.zeros((size, size), bool)
    occ[20, 20] = True
    return GridMap(occ, resolution=RES)


def _formula(d_cells: float) -> int:
    return int(MAX_NON_OBSTACLE * math.exp(-K * (d_cells * RES - R_IN)))


def test_costs_at_chosen_distances():
    c = inflation_costs(_one_obstacle(), R_IN, R_INF, K)
    assert c.dtype == np.uint8 and c.shape == (41, 41)
    assert c[20, 20] == LETHAL  # d = 0
    assert c[20, 21] == INSCRIBED and c[20, 24] == INSCRIBED  # 0.05 m and 0.20 m <= 0.22 m
    assert c[23, 23] == INSCRIBED  # d = 3 sqrt 2 cells = 0.212 m
    # 0.1 m and 0.2 m beyond the inscribed radius, on the axis: d = 0.32 m (6.4 cells: not a cell
    # centre), so take the cells at 0.30 m and 0.40 m and the formula at their exact distance
    assert c[20, 26] == _formula(6) == int(252 * math.exp(-3.0 * (0.30 - 0.22)))
    assert c[20, 28] == _formula(8)
    assert c[26, 28] == _formula(10)  # d = 10 cells on a diagonal (6, 8): 0.5 m
    assert 0 < c[20, 34] == _formula(14)  # 0.70 m: ceil(0.7 / 0.05) = 14 cells is still inflated
    assert c[20, 35] == 0 and c[25, 34] == 0  # 15 cells, and sqrt(14^2 + 5^2) > 14 cells
    assert c[0, 0] == 0


def test_truncation_and_bounds():
    c = inflation_costs(_one_obstacle(), R_IN, R_INF, K)
    free = c[c < INSCRIBED]
    assert free.max() <= MAX_NON_OBSTACLE
    d = np.hypot(*np.meshgrid(np.arange(41) - 20.0, np.arange(41) - 20.0))
    ring = (d * RES > R_IN) & (d <= 14)
    want = np.trunc(252.0 * np.exp(-K * (d * RES - R_IN)))
    assert (c[ring] == want[ring]).all()
    assert (c[d > 14] == 0).all()


def test_no_obstacles_and_map_edge():
    assert not inflation_costs(GridMap(np.zeros((5, 7), bool), resolution=RES), R_IN, R_INF, K).any()
    occ = np.zeros((5, 7), bool)
    occ[:, 0] = True  # the map edge itself is no obstacle: only the occupied column inflates
    c = inflation_costs(GridMap(occ, resolution=RES), 0.0, R_INF, K)
    assert (c[:, 0] == LETHAL).all() and (c[:, 1] == int(252 * math.exp(-K * RES))).all()
    assert (c[0] == c[2]).all()
