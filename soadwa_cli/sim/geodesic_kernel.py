"""numba kernel of the geodesic distance to the goal (the reference: scipy's Dijkstra on the graph of
:func:`soadwa_cli.sim.geodesic.geodesic_to_goal_scipy`).

Dijkstra's result does not depend on the order of equal keys: each distance is the minimum, over the
neighbours settled before it, of ``dist[u] + w`` in float64, so the distances are bit-identical; the
kernel only never stores the graph (8 bytes a cell instead of about 200).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source
from soadwa_cli.global_planning.astar_kernel import _grow


@njit(cache=True)
def grid_dijkstra(free, width, height, source):
    """8-connected grid Dijkstra (diagonals need both orthogonal neighbours free) from `source`.

    Distances in cells (float64, inf where unreachable); edges join free cells only, as in
    the sparse graph of the reference, so an occupied source reaches nothing but itself.
    """
    n = width * height
    dist = np.full(n, np.inf)
    done = np.zeros(n, np.bool_)
    sqrt2 = math.sqrt(2.0)
    mdx = np.array([1, -1, 0, 0, 1, -1, 1, -1])
    mdy = np.array([0, 0, 1, -1, 1, 1, -1, -1])
    mcost = np.array([1.0, 1.0, 1.0, 1.0, sqrt2, sqrt2, sqrt2, sqrt2])
    cap = 1024
    hd = np.empty(cap)
    hi = np.empty(cap, np.int64)
    dist[source] = 0.0
    hd[0] = 0.0
    hi[0] = source
    size = 1
    while size > 0:
        cur = hi[0]
        dcur = hd[0]
        size -= 1
        if size > 0:
            ld, li = hd[size], hi[size]
            pos = 0
            while True:
                child = 2 * pos + 1
                if child >= size:
                    break
                right = child + 1
                if right < size and hd[right] < hd[child]:
                    child = right
                if hd[child] < ld:
                    hd[pos], hi[pos] = hd[child], hi[child]
                    pos = child
                else:
                    break
            hd[pos], hi[pos] = ld, li
        if done[cur] or dcur > dist[cur]:
            continue
        done[cur] = True
        if not free[cur]:
            continue
        cy = cur // width
        cx = cur - cy * width
        for m in range(8):
            dx = mdx[m]
            dy = mdy[m]
            nx = cx + dx
            ny = cy + dy
            if nx < 0 or nx >= width or ny < 0 or ny >= height:
                continue
            nb = ny * width + nx
            if done[nb] or not free[nb]:
                continue
            if dx != 0 and dy != 0 and not (free[cy * width + nx] and free[ny * width + cx]):
                continue
            nd = dcur + mcost[m]
            if nd < dist[nb]:
                dist[nb] = nd
                if size == hd.shape[0]:
                    hd = _grow(hd, size)
                    hi = _grow(hi, size)
                pos = size
                size += 1
                while pos > 0:
                    up = (pos - 1) >> 1
                    if nd < hd[up]:
                        hd[pos], hi[pos] = hd[up], hi[up]
                        pos = up
                    else:
                        break
                hd[pos], hi[pos] = nd, nb
    return dist
