"""numba kernel of the cost condition of a shortcut (the reference:
:mod:`soadwa_cli.global_planning.cost_sight`, the same floats and cells)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _cell_cost(costs, width, height, x, y):
    if x < 0 or x >= width or y < 0 or y >= height:
        return 0
    return np.int64(costs[y * width + x])


@njit(cache=True)
def segment_max_cost(costs, width, height, res, ox, oy, px, py, qx, qy):
    """:func:`soadwa_cli.global_planning.cost_sight.segment_max_cost` (costs flat, y * width + x)."""
    u = (px - ox) / res + 0.5
    v = (py - oy) / res + 0.5
    u1 = (qx - ox) / res + 0.5
    v1 = (qy - oy) / res + 0.5
    dx = u1 - u
    dy = v1 - v
    cx = int(math.floor(u))
    cy = int(math.floor(v))
    steps = abs(int(math.floor(u1)) - cx) + abs(int(math.floor(v1)) - cy)
    if dx > 0:
        sx, tmx, tdx = 1, (cx + 1 - u) / dx, 1.0 / dx
    elif dx < 0:
        sx, tmx, tdx = -1, (cx - u) / dx, -1.0 / dx
    else:
        sx, tmx, tdx = 0, np.inf, np.inf
    if dy > 0:
        sy, tmy, tdy = 1, (cy + 1 - v) / dy, 1.0 / dy
    elif dy < 0:
        sy, tmy, tdy = -1, (cy - v) / dy, -1.0 / dy
    else:
        sy, tmy, tdy = 0, np.inf, np.inf
    best = _cell_cost(costs, width, height, cx, cy)
    for _ in range(steps):
        if tmx < tmy:
            cx += sx
            tmx += tdx
        else:
            cy += sy
            tmy += tdy
        best = max(best, _cell_cost(costs, width, height, cx, cy))
    return best


@njit(cache=True)
def shortcut_allowed(costs, width, height, res, ox, oy, pts, along, index, i, j):
    """:func:`soadwa_cli.global_planning.cost_sight.shortcut_allowed` for points i, j of `pts`, which
    are the path points ``index[i]``, ``index[j]`` (`along`: the costs of the path's cells); always
    True when `costs` is empty (no cost grid)."""
    if costs.shape[0] == 0:
        return True
    lo = min(index[i], index[j])
    hi = max(index[i], index[j])
    bound = along[lo]
    for k in range(lo + 1, hi + 1):
        if along[k] > bound:
            bound = along[k]
    return segment_max_cost(costs, width, height, res, ox, oy, pts[i, 0], pts[i, 1], pts[j, 0], pts[j, 1]) <= bound
