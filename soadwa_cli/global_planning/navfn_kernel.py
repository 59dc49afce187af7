"""numba kernels of NavFn (the reference: :mod:`soadwa_cli.global_planning.navfn`, ``*_reference``).

* :func:`navfn_potential`: the graph Dijkstra (or A*) potential over the 4-connected grid, a step
  into cell n costing ``cell_cost[n]``; the open list is a binary heap of (key, flat index) pairs
  with lazy deletion, popped in the order of the reference's ``heapq`` of the same tuples, so every
  settled cell, potential and the expansion count are the reference's (the potentials are sums of
  integers below 2^53: exact);
* :func:`navfn_descent`: nav2's ``NavFn::calcPath`` in float64, the same operations in the same
  order as :func:`soadwa_cli.global_planning.navfn.descent_reference` (+ - * / and sqrt only: the
  same bits).

Imported only when the kernels are used (it imports numba).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

COST_NEUTRAL = 50.0  # navfn.hpp: the cost of a free cell
PATH_STEP = 0.5  # NavFn::pathStep, cells
# NavFn::calcPath's order of the eight neighbours in its grid walk (row y - 1 first, then y, y + 1)
WALK_DX = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
WALK_DY = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)


@njit(cache=True, inline="always")
def _less(k1, i1, k2, i2):
    return k1 < k2 or (k1 == k2 and i1 < i2)


@njit(cache=True)
def _push(keys, ids, size, key, idx):
    """Push (key, idx) onto the heap of `size` entries; the (possibly grown) arrays."""
    if size == keys.shape[0]:
        grown_k = np.empty(2 * size, np.float64)
        grown_i = np.empty(2 * size, np.int64)
        grown_k[:size] = keys[:size]
        grown_i[:size] = ids[:size]
        keys, ids = grown_k, grown_i
    j = size
    while j > 0:
        parent = (j - 1) >> 1
        if _less(key, idx, keys[parent], ids[parent]):
            keys[j] = keys[parent]
            ids[j] = ids[parent]
            j = parent
        else:
            break
    keys[j] = key
    ids[j] = idx
    return keys, ids


@njit(cache=True)
def _pop(keys, ids, size):
    """Remove the smallest entry of the heap of `size` entries; (key, idx) of it."""
    key, idx = keys[0], ids[0]
    last = size - 1
    lk, li = keys[last], ids[last]
    j = 0
    while True:
        child = 2 * j + 1
        if child >= last:
            break
        if child + 1 < last and _less(keys[child + 1], ids[child + 1], keys[child], ids[child]):
            child += 1
        if _less(keys[child], ids[child], lk, li):
            keys[j] = keys[child]
            ids[j] = ids[child]
            j = child
        else:
            break
    if last > 0:
        keys[j] = lk
        ids[j] = li
    return key, idx


@njit(cache=True)
def navfn_potential(cell_cost, blocked, width, height, source, target, use_astar, hx, hy):
    """Potential of every cell (inf where unreached) from `source`, and the number of cells settled.

    Stops once `target` is settled (target < 0: never, the whole potential). With `use_astar` the
    heap key is g + COST_NEUTRAL * sqrt((x - hx)^2 + (y - hy)^2) (navfn's A* heuristic, towards
    the cell (hx, hy)); else g."""
    n = width * height
    pot = np.full(n, np.inf)
    closed = np.zeros(n, np.bool_)
    keys = np.empty(1024, np.float64)
    ids = np.empty(1024, np.int64)
    pot[source] = 0.0
    h0 = 0.0
    if use_astar:
        ex = source % width - hx
        ey = source // width - hy
        h0 = COST_NEUTRAL * math.sqrt(float(ex * ex + ey * ey))
    keys, ids = _push(keys, ids, 0, h0, source)
    size = 1
    expanded = 0
    while size > 0:
        _, cur = _pop(keys, ids, size)
        size -= 1
        if closed[cur]:
            continue
        closed[cur] = True
        expanded += 1
        if cur == target:
            break
        cy = cur // width
        cx = cur - cy * width
        g = pot[cur]
        for k in range(4):
            nx = cx + (1 if k == 0 else (-1 if k == 1 else 0))
            ny = cy + (1 if k == 2 else (-1 if k == 3 else 0))
            if nx < 0 or nx >= width or ny < 0 or ny >= height:
                continue
            nb = ny * width + nx
            if blocked[nb] or closed[nb]:
                continue
            ng = g + cell_cost[nb]
            if ng < pot[nb]:
                pot[nb] = ng
                key = ng
                if use_astar:
                    ex = nx - hx
                    ey = ny - hy
                    key = ng + COST_NEUTRAL * math.sqrt(float(ex * ex + ey * ey))
                keys, ids = _push(keys, ids, size, key, nb)
                size += 1
    return pot, expanded


@njit(cache=True, inline="always")
def _pot(pot, width, height, x, y):
    if x < 0 or x >= width or y < 0 or y >= height:
        return np.inf
    return pot[y * width + x]


@njit(cache=True, inline="always")
def _blocked(blocked, width, height, x, y):
    if x < 0 or x >= width or y < 0 or y >= height:
        return True
    return blocked[y * width + x]


@njit(cache=True, inline="always")
def _round_half_away(v):
    """C's round(): halves away from zero."""
    if v >= 0.0:
        return int(math.floor(v + 0.5))
    return -int(math.floor(-v + 0.5))


@njit(cache=True)
def _grad(pot, width, height, x, y):
    """NavFn::gradCell: the normalised gradient (towards lower potential) at cell (x, y)."""
    cv = _pot(pot, width, height, x, y)
    left = _pot(pot, width, height, x - 1, y)
    right = _pot(pot, width, height, x + 1, y)
    down = _pot(pot, width, height, x, y - 1)
    up = _pot(pot, width, height, x, y + 1)
    gx = 0.0
    gy = 0.0
    if cv == np.inf:  # in an obstacle: point out of it, towards a finite neighbour
        if left < np.inf:
            gx = -254.0
        elif right < np.inf:
            gx = 254.0
        if down < np.inf:
            gy = -254.0
        elif up < np.inf:
            gy = 254.0
    else:
        if left < np.inf:
            gx += left - cv
        if right < np.inf:
            gx += cv - right
        if down < np.inf:
            gy += down - cv
        if up < np.inf:
            gy += cv - up
    norm = math.sqrt(gx * gx + gy * gy)
    if norm > 0.0:
        inv = 1.0 / norm
        return inv * gx, inv * gy
    return 0.0, 0.0


@njit(cache=True)
def navfn_descent(pot, blocked, width, height, from_x, from_y, source_x, source_y, max_cycles):
    """NavFn::calcPath from cell (from_x, from_y) down the potential to the source cell.

    Returns (ok, xs, ys): the path in cell coordinates (floats), from the starting cell to the
    source. The module docstring of :mod:`navfn` lists the steps and where they differ from nav2."""
    xs = np.empty(2 * max_cycles + 2)
    ys = np.empty(2 * max_cycles + 2)
    npath = 0
    cx = from_x
    cy = from_y
    dx = 0.0
    dy = 0.0
    for _ in range(max_cycles):
        nx = min(max(cx + _round_half_away(dx), 0), width - 1)
        ny = min(max(cy + _round_half_away(dy), 0), height - 1)
        if pot[ny * width + nx] < COST_NEUTRAL:
            xs[npath] = float(source_x)
            ys[npath] = float(source_y)
            return True, xs[:npath + 1], ys[:npath + 1]
        xs[npath] = cx + dx
        ys[npath] = cy + dy
        npath += 1
        oscillation = npath > 2 and xs[npath - 1] == xs[npath - 3] and ys[npath - 1] == ys[npath - 3]
        boundary = oscillation
        if not boundary:
            for oy in range(-1, 2):
                for ox in range(-1, 2):
                    if _pot(pot, width, height, cx + ox, cy + oy) == np.inf:
                        boundary = True
        if boundary:  # follow the grid: the lowest of the eight neighbours
            if dx != 0.0 or dy != 0.0:  # soadwa: through the cell's centre first
                xs[npath] = float(cx)
                ys[npath] = float(cy)
                npath += 1
            best_x = cx
            best_y = cy
            best_p = _pot(pot, width, height, cx, cy)
            for k in range(8):
                ox = WALK_DX[k]
                oy = WALK_DY[k]
                p = _pot(pot, width, height, cx + ox, cy + oy)
                if p < best_p:
                    if ox != 0 and oy != 0 and (_blocked(blocked, width, height, cx + ox, cy)
                                                or _blocked(blocked, width, height, cx, cy + oy)):
                        continue  # soadwa: no diagonal step past a blocked corner
                    best_p = p
                    best_x = cx + ox
                    best_y = cy + oy
            cx = best_x
            cy = best_y
            dx = 0.0
            dy = 0.0
            if best_p == np.inf:
                return False, xs[:0], ys[:0]
        else:  # a good gradient: bilinear interpolation of the four cells' gradients
            g00x, g00y = _grad(pot, width, height, cx, cy)
            g10x, g10y = _grad(pot, width, height, cx + 1, cy)
            g01x, g01y = _grad(pot, width, height, cx, cy + 1)
            g11x, g11y = _grad(pot, width, height, cx + 1, cy + 1)
            x1 = (1.0 - dx) * g00x + dx * g10x
            x2 = (1.0 - dx) * g01x + dx * g11x
            gx = (1.0 - dy) * x1 + dy * x2
            y1 = (1.0 - dx) * g00y + dx * g10y
            y2 = (1.0 - dx) * g01y + dx * g11y
            gy = (1.0 - dy) * y1 + dy * y2
            if gx == 0.0 and gy == 0.0:
                return False, xs[:0], ys[:0]
            ss = PATH_STEP / math.sqrt(gx * gx + gy * gy)
            dx += gx * ss
            dy += gy * ss
            if dx > 1.0:
                cx += 1
                dx -= 1.0
            if dx < -1.0:
                cx -= 1
                dx += 1.0
            if dy > 1.0:
                cy += 1
                dy -= 1.0
            if dy < -1.0:
                cy -= 1
                dy += 1.0
    return False, xs[:0], ys[:0]


# ----------------------------------------------------------------------------- navfn's own wave

POT_HIGH = np.float32(1.0e10)  # navfn.hpp: an unassigned cell
INVSQRT2 = 0.707106781  # navfn.cpp


@njit(cache=True)
def navfn_wave(cost, nx, ny, source, goal_x, goal_y, use_astar, cycles, stop_at_goal):
    """nav2's ``NavFn::propNavFnDijkstra`` / ``propNavFnAstar`` (float32 potentials, the planar-wave
    update of ``updateCell`` / ``updateCellAstar`` and the three priority buffers), on a cost array
    (uint8, navfn's values, 254 impassable) of nx x ny cells whose outer ring is impassable.
    Propagates from `source` until the cell (goal_x, goal_y) has a potential (if `stop_at_goal`),
    the buffers run dry or `cycles` rounds pass. Returns (potential float32, cells put into the buffers)."""
    ns = nx * ny
    pot = np.full(ns, POT_HIGH, np.float32)
    pending = np.zeros(ns, np.bool_)
    cur = np.empty(ns, np.int64)
    nxt = np.empty(ns, np.int64)
    over = np.empty(ns, np.int64)
    cur_n = 0
    nxt_n = 0
    over_n = 0
    cur_t = np.float32(254.0)
    pri_inc = np.float32(100.0)  # 2 COST_NEUTRAL
    target = goal_y * nx + goal_x
    if use_astar:
        sx = source % nx
        sy = source // nx
        cur_t = np.float32(math.sqrt(float((sx - goal_x) ** 2 + (sy - goal_y) ** 2)) * 50.0) + cur_t
    pot[source] = np.float32(0.0)
    for nb in (source + 1, source - 1, source - nx, source + nx):  # initCost
        if 0 <= nb < ns and not pending[nb] and cost[nb] < 254:
            cur[cur_n] = nb
            cur_n += 1
            pending[nb] = True
    visited = 0
    for _ in range(cycles):
        if cur_n == 0 and nxt_n == 0:
            break
        visited += cur_n
        for i in range(cur_n):
            pending[cur[i]] = False
        for i in range(cur_n):
            n = cur[i]
            left = pot[n - 1]
            right = pot[n + 1]
            up = pot[n - nx]
            down = pot[n + nx]
            tc = left if left < right else right
            ta = up if up < down else down
            if cost[n] >= 254:
                continue
            hf = np.float32(cost[n])
            dc = np.float32(tc - ta)
            if dc < 0:
                dc = -dc
                ta = tc
            if dc >= hf:
                new = np.float32(ta + hf)
            else:
                div = np.float32(dc / hf)
                v = np.float32(-0.2301 * div * div + 0.5307 * div + 0.7040)
                new = np.float32(ta + np.float32(hf * v))
            if new < pot[n]:
                le = np.float32(INVSQRT2 * np.float32(cost[n - 1]))
                re = np.float32(INVSQRT2 * np.float32(cost[n + 1]))
                ue = np.float32(INVSQRT2 * np.float32(cost[n - nx]))
                de = np.float32(INVSQRT2 * np.float32(cost[n + nx]))
                pot[n] = new
                key = new
                if use_astar:
                    x = n % nx
                    y = n // nx
                    key = np.float32(new + np.float32(math.sqrt(float((x - goal_x) ** 2 + (y - goal_y) ** 2)) * 50.0))
                to_next = key < cur_t
                for nb, edge, p in ((n - 1, le, left), (n + 1, re, right), (n - nx, ue, up), (n + nx, de, down)):
                    if p > np.float32(key + edge) and 0 <= nb < ns and not pending[nb] and cost[nb] < 254:
                        if to_next:
                            nxt[nxt_n] = nb
                            nxt_n += 1
                        else:
                            over[over_n] = nb
                            over_n += 1
                        pending[nb] = True
        cur, nxt = nxt, cur
        cur_n = nxt_n
        nxt_n = 0
        if cur_n == 0:
            cur_t = np.float32(cur_t + pri_inc)
            cur, over = over, cur
            cur_n = over_n
            over_n = 0
        if stop_at_goal and pot[target] < POT_HIGH:
            break
    return pot, visited
