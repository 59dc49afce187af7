"""numba kernel of Theta* (the reference: :func:`soadwa_cli.global_planning.theta_star.search_reference`).

:func:`theta_star_search` makes the same moves in the same order with the same float operations
(+ - * / and sqrt of exact integers only), and pops the open list in the same order as the
reference's ``heapq`` of (f, flat index) pairs (a binary heap with lazy deletion, ties to the
smaller index), so every expansion, parent and g value is the reference's, bit for bit.
Imported only when the kernel is used (it imports numba).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.global_planning.navfn_kernel import _pop, _push

# nav2 ThetaStar::moves: the order of the neighbours (the first four are the 4-connected ones)
MOVE_DX = np.array([0, 0, 1, -1, 1, -1, 1, -1], np.int64)
MOVE_DY = np.array([1, -1, 0, 0, -1, 1, 1, -1], np.int64)


@njit(cache=True)
def _line_of_sight(los_ok, los_cost, step_ok, width, x0, y0, x1, y1):
    """nav2 ThetaStar::losCheck: Bresenham from (x0, y0) to (x1, y1); every cell must be safe for a
    line (``los_ok``), and at a diagonal step both cells beside it too (soadwa: the last cell and the
    cells beside a step are checked with ``los_ok``; nav2 skips the last and checks those beside with
    its move rule). Returns (clear, the sum of the visited cells' traversal costs but the last's)."""
    cost = 0.0
    dx = abs(x1 - x0)
    dy = abs(y1 - y0)
    sx = 1 if x0 < x1 else -1
    sy = 1 if y0 < y1 else -1
    cx = x0
    cy = y0
    e = dx - dy
    while cx != x1 or cy != y1:
        k = cy * width + cx
        if not los_ok[k]:
            return False, cost
        cost += los_cost[k]
        e2 = 2 * e
        if e2 > -dy and e2 <= dx:
            if not los_ok[cy * width + cx + sx] or not los_ok[(cy + sy) * width + cx]:
                return False, cost
            cx += sx
            cy += sy
            e += dx - dy
        elif e2 > -dy:
            cx += sx
            e -= dy
        else:
            cy += sy
            e += dx
    return los_ok[y1 * width + x1], cost


@njit(cache=True)
def theta_star_search(step_ok, los_ok, step_cost, los_cost, width, height, sx, sy, gx, gy, corners, w_euc, w_h):
    """Theta* from (sx, sy) to (gx, gy) (see :mod:`soadwa_cli.global_planning.theta_star`).

    Returns (found, parent flat array, g, expanded)."""
    n = width * height
    g = np.full(n, np.inf)
    f = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    in_queue = np.zeros(n, np.bool_)
    keys = np.empty(1024, np.float64)
    ids = np.empty(1024, np.int64)
    src = sy * width + sx
    dst = gy * width + gx
    g[src] = step_cost[src]
    ex = sx - gx
    ey = sy - gy
    f[src] = g[src] + w_h * math.sqrt(float(ex * ex + ey * ey))
    parent[src] = src
    in_queue[src] = True
    keys, ids = _push(keys, ids, 0, f[src], src)
    size = 1
    expanded = 0
    while size > 0:
        key, cur = _pop(keys, ids, size)
        size -= 1
        if not in_queue[cur] or key != f[cur]:
            continue  # a stale entry
        in_queue[cur] = False
        expanded += 1
        if cur == dst:
            return True, parent, g, expanded
        cy = cur // width
        cx = cur - cy * width
        # ThetaStar::resetParent: line of sight to the parent's parent
        gp = parent[parent[cur]]
        gpy = gp // width
        gpx = gp - gpy * width
        clear, line_cost = _line_of_sight(los_ok, los_cost, step_ok, width, cx, cy, gpx, gpy)
        if clear:
            ox = cx - gpx
            oy = cy - gpy
            via = g[gp] + w_euc * math.sqrt(float(ox * ox + oy * oy)) + line_cost
            if via < g[cur]:
                parent[cur] = gp
                hx = cx - gx
                hy = cy - gy
                g[cur] = via
                f[cur] = via + w_h * math.sqrt(float(hx * hx + hy * hy))
        # ThetaStar::setNeighbors
        for k in range(corners):
            mx = cx + MOVE_DX[k]
            my = cy + MOVE_DY[k]
            if mx < 0 or mx >= width or my < 0 or my >= height:
                continue
            nb = my * width + mx
            if not step_ok[nb]:
                continue
            if k >= 4 and (not step_ok[cy * width + mx] or not step_ok[my * width + cx]):
                continue  # soadwa: no diagonal move past a blocked corner
            step = 1.0 if k < 4 else math.sqrt(2.0)
            new_g = g[cur] + w_euc * step + step_cost[nb]
            hx = mx - gx
            hy = my - gy
            new_f = new_g + w_h * math.sqrt(float(hx * hx + hy * hy))
            if f[nb] > new_f:
                g[nb] = new_g
                f[nb] = new_f
                parent[nb] = cur
                in_queue[nb] = True
                keys, ids = _push(keys, ids, size, new_f, nb)
                size += 1
    return False, parent, g, expanded
