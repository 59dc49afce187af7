"""The smoothers' cost rule (keyword ``costs`` of :func:`bspline.smooth_path` and of
:func:`curvature_smoothing.smooth_curvature`): when the global planner plans through a cost grid
(uint8 [y, x], e.g. nav2's inflation costs), the smoothed curve may not cut back into higher cost
than the path it smooths.

The limit is the highest cost of the cells the key-point polyline passes and of their eight
neighbours, over the whole polyline (:func:`polyline_cost_limit`): a smooth curve has to round the
polyline's corners, and within a cell of the plan it stays where the plan went. (Without the
neighbours the rule was unmeetable at coarse cells: a curve rounding a corner one cell inside
could not avoid a cell one step nearer a wall.) The curve fails the rule at every sample whose
cell costs more than that (:func:`cost_violations`).

Cells are those of ``GridMap.world_to_cell``: the cell of a point p is
(floor((p_x - o_x) / res + 1/2), floor((p_y - o_y) / res + 1/2)) (cell i covers [i - 1/2, i + 1/2)
cells around its centre); a point off the map has no cost here (-1: the clearance check keeps the
curve on the map). The polyline's cells are those of its points every 1/64 cell along each segment
(with both ends), the curve's those of its samples (the plan's spline step, 0.01 m: a segment
between two samples can clip the corner of a cell by less than the step).
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.grids.grid import GridMap

POLYLINE_STEPS_PER_CELL = 64


def cell_costs(grid: GridMap, costs: np.ndarray, points: np.ndarray) -> np.ndarray:
    """costs[y, x] of the cell of each point (x = floor((px - ox) / res + 1/2), likewise y); -1 off the map."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    cx = np.floor((pts[:, 0] - grid.origin[0]) / grid.resolution + 0.5).astype(np.int64)
    cy = np.floor((pts[:, 1] - grid.origin[1]) / grid.resolution + 0.5).astype(np.int64)
    inside = (cx >= 0) & (cx < grid.width) & (cy >= 0) & (cy < grid.height)
    out = np.full(len(pts), -1, dtype=np.int64)
    out[inside] = costs[cy[inside], cx[inside]]
    return out


def _with_neighbours(grid: GridMap, costs: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The highest cost in the 3 x 3 cells around each point's cell (cells on the map only; -1 when
    none is). A neighbour the robot cannot occupy (nav2's 253 inscribed and 254 lethal) does not
    count: next to a wall it would raise the limit to 254 and the rule would bind nothing."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    cx = np.floor((pts[:, 0] - grid.origin[0]) / grid.resolution + 0.5).astype(np.int64)
    cy = np.floor((pts[:, 1] - grid.origin[1]) / grid.resolution + 0.5).astype(np.int64)
    cells = np.unique(np.column_stack([cx, cy]), axis=0)
    out = np.full(len(cells), -1, dtype=np.int64)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            x, y = cells[:, 0] + dx, cells[:, 1] + dy
            inside = (x >= 0) & (x < grid.width) & (y >= 0) & (y < grid.height)
            vals = costs[y[inside], x[inside]].astype(np.int64)
            if dx or dy:
                vals[vals >= 253] = -1
            np.maximum.at(out, np.flatnonzero(inside), vals)
    return out


def polyline_cost_limit(grid: GridMap, costs: np.ndarray, keys: np.ndarray) -> int:
    """The highest cost of the cells the key polyline passes and of their eight neighbours: its
    points every 1 / 64 cell along each segment, ends included (-1 for a polyline entirely off the
    map)."""
    K = np.asarray(keys, dtype=float).reshape(-1, 2)
    if len(K) < 2:
        return int(_with_neighbours(grid, costs, K).max(initial=-1))
    seg = np.diff(K, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / grid.resolution * POLYLINE_STEPS_PER_CELL)).astype(np.int64)
    which = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(len(which)) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    pts = np.vstack([K[which] + t[:, None] * seg[which], K[-1:]])
    return int(_with_neighbours(grid, costs, pts).max())


def cost_violations(grid: GridMap, costs: np.ndarray, curve: np.ndarray, limit: int) -> np.ndarray:
    """Indices of the curve samples whose cell costs more than `limit`."""
    return np.flatnonzero(cell_costs(grid, costs, curve) > limit)


def cost_reason(worst: int, limit: int) -> str:
    """The failure's words for a curve whose highest sample cell cost `worst` exceeds `limit`."""
    return f"cost {worst} on the curve > {limit}, the highest on the key points"


def check_costs(costs: np.ndarray | None, grid: GridMap) -> np.ndarray | None:
    """`costs` as a uint8 [y, x] array of the grid's shape (None stays None); ValueError otherwise."""
    if costs is None:
        return None
    c = np.asarray(costs)
    if c.shape != (grid.height, grid.width) or c.dtype != np.uint8:
        raise ValueError(f"costs must be a uint8 array of shape {(grid.height, grid.width)} (y, x), "
                         f"not {c.dtype} {c.shape}")
    return c
