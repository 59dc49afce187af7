"""The cost condition of a shortcut (clearance-aware planning, issue 22): pruning may join path
points i < j by a straight segment only if the segment passes no cell of higher cost than the
highest cost among the A* path's own cells from i to j (the cells the plan already crossed
there), so a shortcut never cuts back into the high cost the A* path went round:

    max { c(cell) : cell on segment p_i p_j }  <=  max { c(path cell k) : i <= k <= j }.

The cells on a segment are those of its grid traversal (Amanatides & Woo): in cell units, cell
(x, y) spans [x - 1/2, x + 1/2) x [y - 1/2, y + 1/2); starting from the cell of p, the traversal
steps into the next cell across whichever cell edge the segment meets first (the y edge on a tie,
at a corner), |x_q - x_p| + |y_q - y_p| steps in all, ending in the cell of q. Cells off the map
cost 0 (they are no obstacles to the inflation either; the clearance test keeps the segment on
the map). :func:`segment_max_cost` is the reference, in plain Python floats;
:mod:`cost_sight_kernel` has the same operations compiled (the same cells, tested).
"""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.grids.grid import GridMap


def segment_max_cost(costs: np.ndarray, grid: GridMap, px: float, py: float, qx: float, qy: float) -> int:
    """The highest cost (costs: uint8 [y, x]) among the cells of the traversal of p-q."""
    width, height, res = grid.width, grid.height, float(grid.resolution)
    ox, oy = grid.origin
    u = (px - ox) / res + 0.5
    v = (py - oy) / res + 0.5
    u1 = (qx - ox) / res + 0.5
    v1 = (qy - oy) / res + 0.5
    dx = u1 - u
    dy = v1 - v
    cx, cy = math.floor(u), math.floor(v)
    steps = abs(math.floor(u1) - cx) + abs(math.floor(v1) - cy)
    if dx > 0:
        sx, tmx, tdx = 1, (cx + 1 - u) / dx, 1.0 / dx
    elif dx < 0:
        sx, tmx, tdx = -1, (cx - u) / dx, -1.0 / dx
    else:
        sx, tmx, tdx = 0, math.inf, math.inf
    if dy > 0:
        sy, tmy, tdy = 1, (cy + 1 - v) / dy, 1.0 / dy
    elif dy < 0:
        sy, tmy, tdy = -1, (cy - v) / dy, -1.0 / dy
    else:
        sy, tmy, tdy = 0, math.inf, math.inf

    def cost(x: int, y: int) -> int:
        return int(costs[y, x]) if 0 <= x < width and 0 <= y < height else 0

    best = cost(cx, cy)
    for _ in range(steps):
        if tmx < tmy:
            cx += sx
            tmx += tdx
        else:
            cy += sy
            tmy += tdy
        best = max(best, cost(cx, cy))
    return best


def path_costs(costs: np.ndarray, grid: GridMap, points: np.ndarray) -> np.ndarray:
    """The cost of each path point's cell (int64; 0 off the map)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    x = np.floor((pts[:, 0] - grid.origin[0]) / grid.resolution + 0.5).astype(np.int64)
    y = np.floor((pts[:, 1] - grid.origin[1]) / grid.resolution + 0.5).astype(np.int64)
    inside = (x >= 0) & (x < grid.width) & (y >= 0) & (y < grid.height)
    out = np.zeros(len(pts), np.int64)
    out[inside] = costs[y[inside], x[inside]]
    return out


def shortcut_allowed(costs: np.ndarray, grid: GridMap, points: np.ndarray, along: np.ndarray, i: int, j: int,
                     index: np.ndarray | None = None) -> bool:
    """The condition of the module docstring for points i, j of `points`, which are the path points
    ``index[i]``, ``index[j]`` (all of them when `index` is None; `along`: :func:`path_costs` of the
    whole path)."""
    a, b = (i, j) if index is None else (int(index[i]), int(index[j]))
    lo, hi = min(a, b), max(a, b)
    bound = int(along[lo:hi + 1].max())
    return segment_max_cost(costs, grid, points[i, 0], points[i, 1], points[j, 0], points[j, 1]) <= bound
