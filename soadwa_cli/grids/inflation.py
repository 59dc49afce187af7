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


STAMP_MAX_REACH = 2  # up to this reach (cells) the costs are stamped from the obstacles (inflation_kernel)


def inflation_radius_cells(grid: GridMap, inflation_radius_m: float) -> int:
    """nav2's ``cellDistance``: ``max(0, ceil(R / res))`` cells."""
    return int(max(0.0, math.ceil(inflation_radius_m / grid.resolution)))


def inflation_costs(grid: GridMap, inscribed_radius_m: float, inflation_radius_m: float,
                    cost_scaling_factor: float) -> np.ndarray:
    """The nav2 inflation cost of every cell (uint8, shape [y, x] like ``grid.occupancy``): the
    formula of ``InflationLayer::computeCost`` in the module docstring, d the exact Euclidean
    distance between cell centres to the nearest occupied cell. A map without obstacles costs 0
    everywhere.

    Compiled (:mod:`soadwa_cli.grids.inflation_kernel`, unless ``SOADWA_REFERENCE=1``): the exact
    squared distance d^2 in integers (Felzenszwalb & Huttenlocher's two-pass transform, capped at
    reach + 1 cells), and the cost of each d^2 <= reach^2 read from a table of
    :func:`cost_table` (nav2 caches its costs by cell distance alike, ``cached_costs_``). Every
    value is that of :func:`inflation_costs_reference`: the table applies the same arithmetic to
    d = sqrt(d^2), the very float scipy's transform gives (the square root of the same integer,
    correctly rounded). Where the table would be larger than the map (an inflation reach of more
    than sqrt(cells) cells) the same arithmetic runs on every cell's d instead."""
    _check(inscribed_radius_m, inflation_radius_m, cost_scaling_factor)
    from soadwa_cli.accel import use_compiled

    occ = grid.occupancy
    if not use_compiled(occ.size):
        return inflation_costs_reference(grid, inscribed_radius_m, inflation_radius_m, cost_scaling_factor)
    if not occ.any():  # before the reach, as the reference
        return np.zeros(occ.shape, np.uint8)
    from soadwa_cli.grids import inflation_kernel

    reach = inflation_radius_cells(grid, inflation_radius_m)
    occ = np.ascontiguousarray(occ, dtype=np.bool_)
    if reach * reach + 1 <= max(occ.size, 1 << 12):
        table = cost_table(grid.resolution, reach, inscribed_radius_m, cost_scaling_factor)
        if reach <= STAMP_MAX_REACH:  # a disc of at most 25 cells per obstacle: stamping is cheaper
            return inflation_kernel.inflation_stamp(occ, reach, table)
        return inflation_kernel.inflation_lookup(occ, reach, table)
    d2 = inflation_kernel.squared_edt(occ, reach + 1)
    return _costs_of_distance(np.sqrt(d2.astype(np.float64)), grid.resolution, reach,
                              inscribed_radius_m, cost_scaling_factor)


def cost_table(resolution: float, reach: int, inscribed_radius_m: float, cost_scaling_factor: float) -> np.ndarray:
    """The cost of a cell at squared distance d^2 = 0, 1, ..., reach^2 cells from the nearest
    obstacle (uint8, reach^2 + 1 entries): :func:`_costs_of_distance` of d = sqrt(d^2), each d^2
    as a float64 (exact) and its square root correctly rounded, as numpy computes it."""
    d = np.sqrt(np.arange(reach * reach + 1, dtype=np.float64))
    return _costs_of_distance(d, resolution, reach, inscribed_radius_m, cost_scaling_factor)


def _check(inscribed_radius_m: float, inflation_radius_m: float, cost_scaling_factor: float) -> None:
    if not inscribed_radius_m >= 0 or not inflation_radius_m >= 0 or not cost_scaling_factor > 0:
        raise ValueError("radii must be >= 0 and the cost scaling factor > 0")


def _costs_of_distance(d: np.ndarray, res: float, reach: int, inscribed_radius_m: float,
                       cost_scaling_factor: float) -> np.ndarray:
    """nav2's cost (module docstring) of cells at distances `d` (float64 cells, any shape): 254 at
    d = 0, 253 where d * res <= r_inscribed, trunc(min(252 exp(-k (d * res - r_inscribed)), 252))
    for d <= reach, 0 beyond (uint8)."""
    costs = np.zeros(d.shape, np.uint8)
    dist_m = d * res
    decay = d <= reach
    with np.errstate(over="ignore", under="ignore"):
        factor = np.exp(-1.0 * cost_scaling_factor * (dist_m - inscribed_radius_m))
    falling = MAX_NON_OBSTACLE * factor  # < 252 where d * res > r_inscribed
    costs[decay] = np.trunc(np.minimum(falling[decay], MAX_NON_OBSTACLE)).astype(np.uint8)
    costs[decay & (dist_m <= inscribed_radius_m)] = INSCRIBED  # nav2 reaches no cell beyond the radius
    costs[d == 0] = LETHAL
    return costs


def inflation_costs_reference(grid: GridMap, inscribed_radius_m: float, inflation_radius_m: float,
                              cost_scaling_factor: float) -> np.ndarray:
    """:func:`inflation_costs` in numpy and scipy (the reference of its kernel): d from
    ``scipy.ndimage.distance_transform_edt`` (exact, in cells between cell centres), then the
    formula on every cell."""
    _check(inscribed_radius_m, inflation_radius_m, cost_scaling_factor)
    occ = grid.occupancy
    if not occ.any():
        return np.zeros(occ.shape, np.uint8)
    from scipy import ndimage  # here, not at module level: `maps info` and `configs` need no scipy

    d = ndimage.distance_transform_edt(~occ)  # cells: 0 on the obstacles
    return _costs_of_distance(d, grid.resolution, inflation_radius_cells(grid, inflation_radius_m),
                              inscribed_radius_m, cost_scaling_factor)
