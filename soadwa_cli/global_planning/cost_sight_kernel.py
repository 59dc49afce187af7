"""numba kernel of the cost condition of a shortcut (the reference:
:mod:`soadwa_cli.global_planning.cost_sight`, the same floats and cells)."""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source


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


# The bound of the condition, max { along[k] : lo <= k <= hi }, by a sparse table: level s holds the
# maximum of each window of 2^s path cells, so a range is the larger of two overlapping windows
# (O(n log n) to build, O(1) a pair; integers, so the same bound as the scan above).


@njit(cache=True)
def range_max_table(along):
    """The sparse table of `along` (int64, n): row s, column k = max(along[k : k + 2^s]) (columns
    beyond n - 2^s unused); row 0 is `along` itself."""
    n = along.shape[0]
    levels = 1
    while (1 << levels) <= n:
        levels += 1
    table = np.zeros((levels, max(n, 1)), np.int64)
    for k in range(n):
        table[0, k] = along[k]
    for s in range(1, levels):
        half = 1 << (s - 1)
        for k in range(n - (1 << s) + 1):
            a = table[s - 1, k]
            b = table[s - 1, k + half]
            table[s, k] = a if a >= b else b
    return table


@njit(cache=True, inline="always")
def range_max(table, lo, hi):
    """max(along[lo : hi + 1]) from :func:`range_max_table` (lo <= hi)."""
    span = hi - lo + 1
    s = 0
    while (2 << s) <= span:
        s += 1
    a = table[s, lo]
    b = table[s, hi - (1 << s) + 1]
    return a if a >= b else b


@njit(cache=True)
def shortcut_allowed_table(costs, width, height, res, ox, oy, pts, table, i, j):
    """:func:`shortcut_allowed` for path points i, j of `pts` with the bound from the sparse table
    of the path's cell costs (:func:`range_max_table`); the segment's cells are traversed only when
    the bound is below the highest cost a cell can have (255). Always True without a cost grid."""
    if costs.shape[0] == 0:
        return True
    bound = range_max(table, min(i, j), max(i, j))
    if bound >= 255:
        return True
    return segment_max_cost(costs, width, height, res, ox, oy, pts[i, 0], pts[i, 1], pts[j, 0], pts[j, 1]) <= bound
