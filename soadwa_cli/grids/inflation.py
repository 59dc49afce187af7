"""Inflation cost of an occupancy grid, in the form of nav2's costmap inflation layer.

nav2 (``nav2_costmap_2d/include/nav2_costmap_2d/inflation_layer.hpp``, ``InflationLayer::computeCost``)
gives every cell a cost from its distance d, in cells between cell centres, to the nearest occupied
cell:

    cost(d) = 254                                              (LETHAL_OBSTACLE)             if d == 0
            = 253                                              (INSCRIBED_INFLATED_OBSTACLE) if d * res <= r_inscribed
            = (unsigned char) (252 * exp(-k (d * res - r_inscribed)))                        if d <= ceil(R / res)
            = 0                                                                               otherwise

with k the cost scaling factor and R the inflation radius; ``(unsigned char)`` is C's cast, which
truncates towards zero. The last bound is nav2's ``cell_inflation_radius_ = cellDistance(R)``
(``Costmap2D::cellDistance``: ``(unsigned int) max(0, ceil(R / res))``): the layer stops spreading
at cells farther than that many cells. The costs fall from 252 just outside the inscribed radius
towards 0 as exp(-k x), x the distance beyond it.

Defaults of nav2: ``InflationLayer``'s own are inflation_radius 0.55 m and cost_scaling_factor
10.0; nav2_bringup's ``nav2_params.yaml`` sets its global costmap to inflation_radius 0.7 m and
cost_scaling_factor 3.0 with robot_radius 0.22 m (the inscribed radius of a round robot is its
radius).

The map's edge: cells outside the map are not obstacles here, as in nav2 (its layer inflates only
the obstacle cells it has); the planners keep their clearance from the map border through
:meth:`~soadwa_cli.grids.grid.GridMap.inflated`, which treats the border as a wall.
"""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.grids.grid import GridMap

LETHAL = 254  # nav2 LETHAL_OBSTACLE
INSCRIBED = 253  # nav2 INSCRIBED_INFLATED_OBSTACLE
MAX_NON_OBSTACLE = 252  # nav2 MAX_NON_OBSTACLE: the highest cost of a cell the robot may occupy


def inflation_radius_cells(grid: GridMap, inflation_radius_m: float) -> int:
    """nav2's ``cellDistance``: ``max(0, ceil(R / res))`` cells."""
    return int(max(0.0, math.ceil(inflation_radius_m / grid.resolution)))


def inflation_costs(grid: GridMap, inscribed_radius_m: float, inflation_radius_m: float,
                    cost_scaling_factor: float) -> np.ndarray:
    """The nav2 inflation cost of every cell (uint8, shape [y, x] like ``grid.occupancy``): the
    formula of ``InflationLayer::computeCost`` in the module docstring, d the exact Euclidean
    distance between cell centres (``scipy.ndimage.distance_transform_edt``) to the nearest
    occupied cell. A map without obstacles costs 0 everywhere."""
    if not inscribed_radius_m >= 0 or not inflation_radius_m >= 0 or not cost_scaling_factor > 0:
        raise ValueError("radii must be >= 0 and the cost scaling factor > 0")
    occ = grid.occupancy
    costs = np.zeros(occ.shape, np.uint8)
    if not occ.any():
        return costs
    from scipy import ndimage  # here, not at module level: `maps info` and `configs` need no scipy

    d = ndimage.distance_transform_edt(~occ)  # cells: 0 on the obstacles
    res = grid.resolution
    reach = inflation_radius_cells(grid, inflation_radius_m)
    dist_m = d * res
    decay = d <= reach
    with np.errstate(over="ignore", under="ignore"):
        factor = np.exp(-1.0 * cost_scaling_factor * (dist_m - inscribed_radius_m))
    falling = MAX_NON_OBSTACLE * factor  # < 252 where d * res > r_inscribed
    costs[decay] = np.trunc(np.minimum(falling[decay], MAX_NON_OBSTACLE)).astype(np.uint8)
    costs[decay & (dist_m <= inscribed_radius_m)] = INSCRIBED  # nav2 reaches no cell beyond the radius
    costs[d == 0] = LETHAL
    return costs
