"""numba kernels: the grid A* inner loop and the grid Dijkstra of the geodesic distance.

Import this module only through :func:`soadwa_cli.accel.kernels` (it imports numba). Each kernel
mirrors a reference implementation step by step and gives identical answers:

* :func:`astar_grid` is :func:`soadwa_cli.global_planning.astar.astar_python`: the same moves in
  the same order, the same float operations (``h = sqrt(dx*dx + dy*dy)`` of exact integers), and
  an open list that pops the same sequence of keys (f, then h, then the flat index) as the
  reference's heap (a bucket queue, see below), so every expansion, parent and turn count
  matches. A cell costs 5 bytes (4-connected) or 9 (8-connected) instead of the reference's lists.
* :func:`grid_dijkstra` is scipy's Dijkstra on the graph of
  :func:`soadwa_cli.sim.episode.geodesic_to_goal`. Dijkstra's result does not depend on the order
  of equal keys: each distance is the minimum, over the neighbours settled before it, of
  ``dist[u] + w`` in float64, so the distances are bit-identical; the kernel only never stores
  the graph (8 bytes a cell instead of about 200).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


# The open list of the A* kernel. The reference pops the smallest (f, h, flat index) from a binary
# heap; the kernel pops the same key sequence from a bucket queue, which is faster:
#
# * the tie key (h, index) is packed as ``t = (dx*dx + dy*dy) << 32 | index``: h = sqrt(dx^2 + dy^2)
#   is strictly increasing in the integer dx^2 + dy^2 (distinct integers below 2^31 have distinct
#   square roots in float64), so (f, t) orders exactly like (f, h, index);
# * entries go to bucket ``int((f - f_start) * BUCKETS_PER_CELL)``, kept in a ring of slots (a push
#   never lands more than 2 sqrt(2) cells of f beyond the key being expanded, the step cost plus
#   the change of h, so the ring never wraps onto a live bucket); a slot holds SLOT entries and
#   spills the rest into a linked overflow pool;
# * the current bucket is a small array sorted in descending (f, t) order and popped from its
#   end; a push into the current bucket or an earlier one (f rounding can put a key a hair below
#   the one just expanded) is inserted into it in order. So the current array always holds every
#   key of buckets <= the current one, and every other key is larger: each pop is the global min.
BUCKETS_PER_CELL = 256.0
SLOT = 8


@njit(cache=True, inline="always")
def _lt(f1, t1, f2, t2):
    return f1 < f2 or (f1 == f2 and t1 < t2)


@njit(cache=True)
def _grow(arr, size):
    out = np.empty(2 * size, arr.dtype)
    out[:size] = arr[:size]
    return out


@njit(cache=True)
def _sort_descending(cf, ct, m):
    """Sort the first m (f, t) pairs in descending order, in place."""
    if m <= 32:  # insertion sort: buckets hold a few keys
        for i in range(1, m):
            f = cf[i]
            t = ct[i]
            j = i - 1
            while j >= 0 and _lt(cf[j], ct[j], f, t):
                cf[j + 1] = cf[j]
                ct[j + 1] = ct[j]
                j -= 1
            cf[j + 1] = f
            ct[j + 1] = t
        return
    by_t = np.argsort(ct[:m], kind="mergesort")
    order = by_t[np.argsort(cf[:m][by_t], kind="mergesort")]  # stable: by f, then t
    sf = cf[:m][order]
    st = ct[:m][order]
    for i in range(m):
        cf[i] = sf[m - 1 - i]
        ct[i] = st[m - 1 - i]


@njit(cache=True)
def astar_grid(occ, g, width, height, start, goal, diagonal, prefer_straight):
    """A* on a flat occupancy (bool, y * width + x); returns (found, cost, path flat indices, expanded).

    `g` is the cost array to fill, all "infinite" on entry: int32 (filled with 2^31 - 1) for the
    4-connected grid, whose costs are whole numbers, float64 (inf) for the 8-connected one. A cell
    keeps one byte besides: blocked, closed, and the move that reached it (the path is walked back
    along the moves). Needs width, height < 32768 (the packed tie key) and width * height < 2^31.
    """
    n = width * height
    turns = np.zeros(n if prefer_straight else 1, np.int32)  # only the tie-break reads turns
    # per cell: bit 7 blocked, bit 6 closed, bits 0-3 the move that reached it (15: none)
    info = np.empty(n, np.uint8)
    for i in range(n):
        info[i] = 0x8F if occ[i] else 0x0F
    gx = goal % width
    gy = goal // width
    sqrt2 = math.sqrt(2.0)
    mdx = np.array([1, -1, 0, 0, 1, -1, 1, -1])
    mdy = np.array([0, 0, 1, -1, 1, 1, -1, -1])
    mcost = np.array([1.0, 1.0, 1.0, 1.0, sqrt2, sqrt2, sqrt2, sqrt2])
    moff = mdy * width + mdx
    n_moves = 8 if diagonal else 4
    inv = BUCKETS_PER_CELL
    ring = 1
    while ring < 3.0 * sqrt2 * inv + 4.0:
        ring *= 2
    mask = ring - 1
    bf = np.empty((ring, SLOT))
    bt = np.empty((ring, SLOT), np.int64)
    count = np.zeros(ring, np.int64)
    spill = np.full(ring, -1, np.int64)  # head of each slot's overflow list
    pf = np.empty(64)
    pt = np.empty(64, np.int64)
    pn = np.empty(64, np.int64)
    free = -1
    pool_used = 0
    cf = np.empty(64)  # the current bucket, descending
    ct = np.empty(64, np.int64)
    queued = 0  # keys in the ring (not in the current bucket)

    sx = start % width
    sy = start // width
    g[start] = 0.0
    d2 = (sx - gx) * (sx - gx) + (sy - gy) * (sy - gy)
    f0 = math.sqrt(float(d2))
    bucket = 0
    cf[0] = f0
    ct[0] = (d2 << 32) | start
    csize = 1
    expanded = 0
    while True:
        if csize == 0:
            if queued == 0:
                break
            while True:  # the next non-empty bucket
                bucket += 1
                slot = bucket & mask
                if count[slot] > 0 or spill[slot] != -1:
                    break
            k = count[slot]
            m = k
            e = spill[slot]
            while e != -1:
                m += 1
                e = pn[e]
            if m > cf.shape[0]:
                cap = cf.shape[0]
                while cap < m:
                    cap *= 2
                cf = np.empty(cap)
                ct = np.empty(cap, np.int64)
            for i in range(k):
                cf[i] = bf[slot, i]
                ct[i] = bt[slot, i]
            e = spill[slot]
            i = k
            while e != -1:
                cf[i] = pf[e]
                ct[i] = pt[e]
                nxt = pn[e]
                pn[e] = free
                free = e
                e = nxt
                i += 1
            count[slot] = 0
            spill[slot] = -1
            queued -= m
            _sort_descending(cf, ct, m)
            csize = m
        csize -= 1
        cur = ct[csize] & 0xFFFFFFFF
        ic = info[cur]
        if ic & 0x40:
            continue
        info[cur] = ic | 0x40
        expanded += 1
        if cur == goal:
            break
        cy = cur // width
        cx = cur - cy * width
        gc = g[cur] + 0.0
        pm = ic & 0x0F
        poff = moff[pm] if pm != 15 else 0
        tc = turns[cur] if prefer_straight else 0
        for mv in range(n_moves):
            dx = mdx[mv]
            dy = mdy[mv]
            nx = cx + dx
            ny = cy + dy
            if nx < 0 or nx >= width or ny < 0 or ny >= height:
                continue
            nb = ny * width + nx
            if info[nb] & 0xC0:
                continue  # blocked or closed
            if dx != 0 and dy != 0 and ((info[cy * width + nx] & 0x80) or (info[ny * width + cx] & 0x80)):
                continue  # a diagonal that would cut an obstacle corner
            ng = gc + mcost[mv]
            nt = tc
            if prefer_straight and pm != 15 and poff != moff[mv]:
                nt += 1
            if ng < g[nb]:
                g[nb] = ng
                info[nb] = mv  # open, reached by move mv
                if prefer_straight:
                    turns[nb] = nt
                ex = nx - gx
                ey = ny - gy
                e2 = ex * ex + ey * ey
                f = ng + math.sqrt(float(e2))
                t = (e2 << 32) | nb
                bk = int((f - f0) * inv)
                if bk <= bucket:  # into the current bucket, in order
                    if csize == cf.shape[0]:
                        cf = _grow(cf, csize)
                        ct = _grow(ct, csize)
                    j = csize - 1
                    while j >= 0 and _lt(cf[j], ct[j], f, t):
                        cf[j + 1] = cf[j]
                        ct[j + 1] = ct[j]
                        j -= 1
                    cf[j + 1] = f
                    ct[j + 1] = t
                    csize += 1
                else:
                    slot = bk & mask
                    k = count[slot]
                    if k < SLOT:
                        bf[slot, k] = f
                        bt[slot, k] = t
                        count[slot] = k + 1
                    else:
                        if free != -1:
                            e = free
                            free = pn[e]
                        else:
                            if pool_used == pf.shape[0]:
                                pf = _grow(pf, pool_used)
                                pt = _grow(pt, pool_used)
                                pn = _grow(pn, pool_used)
                            e = pool_used
                            pool_used += 1
                        pf[e] = f
                        pt[e] = t
                        pn[e] = spill[slot]
                        spill[slot] = e
                    queued += 1
            elif prefer_straight and nt < turns[nb] and abs(ng - g[nb]) < 1e-9:
                info[nb] = mv  # same cost, fewer turns
                turns[nb] = nt
    if not info[goal] & 0x40:
        return False, np.inf, np.empty(0, np.int64), expanded
    length = 1
    cur = goal
    while info[cur] & 0x0F != 15:
        cur -= moff[info[cur] & 0x0F]
        length += 1
    path = np.empty(length, np.int64)
    cur = goal
    for k in range(length - 1, -1, -1):
        path[k] = cur
        if k:
            cur -= moff[info[cur] & 0x0F]
    return True, g[goal] + 0.0, path, expanded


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


# ----------------------------------------------------------------------------- exact clearance
#
# The float operations below are those of :mod:`soadwa_cli.grids.geometry` (``box_distance``,
# ``segment_box_distance``, ``_segment_hits_box``, ``border_distance``), one element at a time and in
# the same order, so every distance is the very float the numpy reference computes (tested).

@njit(cache=True, inline="always")
def _box_distance(px, py, cx, cy, half):
    dx = max(abs(px - cx) - half, 0.0)
    dy = max(abs(py - cy) - half, 0.0)
    return math.hypot(dx, dy)


@njit(cache=True, inline="always")
def _segment_hits_box(px, py, qx, qy, cx, cy, half):
    t_lo = 0.0
    t_hi = 1.0
    for axis in range(2):
        if axis == 0:
            p, q, c = px, qx, cx
        else:
            p, q, c = py, qy, cy
        d = q - p
        lo = c - half - p
        hi = c + half - p
        if abs(d) < 1e-15:  # parallel to this slab
            a = -np.inf
            b = np.inf
            outside = lo > 0 or hi < 0
        else:
            a = lo / d
            b = hi / d
            outside = False
        t_lo = max(t_lo, min(a, b))
        t_hi = min(t_hi, max(a, b))
        if outside:
            t_hi = -1.0
    return t_lo <= t_hi


@njit(cache=True)
def segment_box_distance(px, py, qx, qy, cx, cy, half):
    """Exact distance from segment p-q to the square of half side `half` centred (cx, cy); 0 if they meet."""
    if _segment_hits_box(px, py, qx, qy, cx, cy, half):
        return 0.0
    d = min(_box_distance(px, py, cx, cy, half), _box_distance(qx, qy, cx, cy, half))
    sx = qx - px
    sy = qy - py
    seg_len2 = max(sx * sx + sy * sy, 1e-18)
    for k in range(4):
        ex = -half if k < 2 else half
        ey = -half if k % 2 == 0 else half
        kx = cx + ex
        ky = cy + ey
        t = ((kx - px) * sx + (ky - py) * sy) / seg_len2
        t = min(max(t, 0.0), 1.0)
        d = min(d, math.hypot(kx - (px + t * sx), ky - (py + t * sy)))
    return d


@njit(cache=True, inline="always")
def _border_distance(x, y, xmin, xmax, ymin, ymax):
    d = min(min(min(x - xmin, xmax - x), y - ymin), ymax - y)
    return max(d, 0.0)


@njit(cache=True)
def segment_clearance(occ, width, height, res, ox, oy, bounds, px, py, qx, qy, reach, stop_below):
    """Exact clearance of segment p-q (distance to the occupied squares of `occ` [y, x] and to the
    map border), capped at `reach`: the value of ``geometry.segments_clearance``. With
    ``stop_below`` > 0, returns as soon as some square is found closer than it (a value below
    ``stop_below``, not necessarily the minimum): enough to decide ``clearance >= stop_below``.

    The squares examined are those of ``geometry.occupied_near_segments`` (the stripe of cells
    within `reach` of the segment, column by column along its major axis).
    """
    if px > qx or (px == qx and py > qy):  # the canonical orientation of the reference
        px, py, qx, qy = qx, qy, px, py
    xmin, xmax, ymin, ymax = bounds[0], bounds[1], bounds[2], bounds[3]
    out = min(min(_border_distance(px, py, xmin, xmax, ymin, ymax), _border_distance(qx, qy, xmin, xmax, ymin, ymax)),
              reach)
    if out < stop_below:
        return out
    half = res / 2
    u0 = (px - ox) / res
    v0 = (py - oy) / res
    u1 = (qx - ox) / res
    v1 = (qy - oy) / res
    R = reach / res + 1e-9
    steep = abs(v1 - v0) > abs(u1 - u0)
    if steep:
        a0, a1, b0, b1 = v0, v1, u0, u1
        n_a, n_b = height, width
    else:
        a0, a1, b0, b1 = u0, u1, v0, v1
        n_a, n_b = width, height
    alo = min(a0, a1)
    ahi = max(a0, a1)
    c_lo = max(int(math.ceil(alo - R - 0.5)), 0)
    c_hi = min(int(math.floor(ahi + R + 0.5)), n_a - 1)
    da = a1 - a0
    slope = (b1 - b0) / da if da != 0 else 0.0
    for col in range(c_lo, c_hi + 1):
        lo_a = min(max(col - 0.5 - R, alo), ahi)
        hi_a = min(max(col + 0.5 + R, alo), ahi)
        b_lo = b0 + (lo_a - a0) * slope
        b_hi = b0 + (hi_a - a0) * slope
        r_lo = max(int(math.ceil(min(b_lo, b_hi) - R - 0.5 - 1e-9)), 0)
        r_hi = min(int(math.floor(max(b_lo, b_hi) + R + 0.5 + 1e-9)), n_b - 1)
        for row in range(r_lo, r_hi + 1):
            if steep:
                cx, cy = row, col
            else:
                cx, cy = col, row
            if occ[cy * width + cx]:
                d = segment_box_distance(px, py, qx, qy, cx * res + ox, cy * res + oy, half)
                if d < out:
                    out = d
                    if out < stop_below:
                        return out
    return out


@njit(cache=True)
def segments_clearance(occ, width, height, res, ox, oy, bounds, p, q, reach):
    """:func:`segment_clearance` of every segment p[i]-q[i]."""
    out = np.empty(p.shape[0])
    for i in range(p.shape[0]):
        out[i] = segment_clearance(occ, width, height, res, ox, oy, bounds, p[i, 0], p[i, 1], q[i, 0], q[i, 1],
                                   reach, -1.0)
    return out


@njit(cache=True)
def point_clearance(occ, width, height, res, ox, oy, bounds, pts, reach):
    """Exact distance of each point to the occupied squares and the border, capped at `reach`:
    the value of ``geometry.point_clearance`` (the (2k+1)^2 cells around the point's cell)."""
    n = pts.shape[0]
    out = np.empty(n)
    k = min(int(math.ceil(reach / res + 0.5 + 1e-9)), max(width, height))
    half = res / 2
    for i in range(n):
        x = pts[i, 0]
        y = pts[i, 1]
        d = min(_border_distance(x, y, bounds[0], bounds[1], bounds[2], bounds[3]), reach)
        cx0 = int(math.floor((x - ox) / res + 0.5))
        cy0 = int(math.floor((y - oy) / res + 0.5))
        for gy in range(max(cy0 - k, 0), min(cy0 + k, height - 1) + 1):
            for gx in range(max(cx0 - k, 0), min(cx0 + k, width - 1) + 1):
                if occ[gy * width + gx]:
                    e = _box_distance(x, y, gx * res + ox, gy * res + oy, half)
                    if e < d:
                        d = e
        out[i] = d
    return out


# ----------------------------------------------------------------------------- line of sight for pruning
#
# Pruning asks whether two path nodes see each other: ``segment_clearance(p, q) >= r`` exactly. Most
# pairs never need that test, by a necessary condition that is cheap to check:
#
# * Thin rays. From a node p, the free length F_k of the ray in direction phi_k = 2 pi k / K is the
#   distance to the first occupied square or the map edge (a grid traversal of the ray's cells). If
#   p sees q (every point of p-q keeps r), then for the direction phi_k nearest to that of q
#   (|phi_k - theta| <= pi / K) the ray stays within t sin(pi / K) <= m of the segment for
#   t <= T = min(|pq|, m / sin(pi / K)), so its points keep r - m > 0 and are in no occupied square:
#   F_k >= T. With m = 0.99 r, a pair with F_k < T (less a relative 1e-9 for rounding) is blocked.
# * The node's largest F_k bounds T for all its directions, so only nodes within that distance are
#   looked at (a bucket grid of the nodes).
#
# A pair that passes gets the exact test. The answers are therefore those of the exact test on every
# pair, as in the reference (tested against it and against brute force).

_RAY_MARGIN = 0.99  # m = 0.99 r
_SLACK = 1e-9


@njit(cache=True)
def _ray_free(occ, width, height, U, V, dx, dy, tcap):
    """Free length, in cells, of the ray from (U, V) (cell units: cell (x, y) spans [x, x + 1) x
    [y, y + 1)) along the unit vector (dx, dy): the parameter at which it enters an occupied cell or
    leaves the map, capped at `tcap`."""
    cx = int(math.floor(U))
    cy = int(math.floor(V))
    if cx < 0 or cx >= width or cy < 0 or cy >= height or occ[cy * width + cx]:
        return 0.0
    if dx > 0:
        sx, tmx, tdx = 1, (cx + 1 - U) / dx, 1.0 / dx
    elif dx < 0:
        sx, tmx, tdx = -1, (cx - U) / dx, -1.0 / dx
    else:
        sx, tmx, tdx = 0, np.inf, np.inf
    if dy > 0:
        sy, tmy, tdy = 1, (cy + 1 - V) / dy, 1.0 / dy
    elif dy < 0:
        sy, tmy, tdy = -1, (cy - V) / dy, -1.0 / dy
    else:
        sy, tmy, tdy = 0, np.inf, np.inf
    while True:
        if tmx < tmy:
            t = tmx
            cx += sx
            tmx += tdx
        else:
            t = tmy
            cy += sy
            tmy += tdy
        if t >= tcap:
            return tcap
        if cx < 0 or cx >= width or cy < 0 or cy >= height or occ[cy * width + cx]:
            return t


@njit(cache=True)
def _ray_table(occ, width, height, res, ox, oy, x, y, cos_k, sin_k, cap_m, out):
    """out[k] = free length in metres of the ray from (x, y) in direction k, capped at cap_m."""
    U = (x - ox) / res + 0.5
    V = (y - oy) / res + 0.5
    cap = cap_m / res
    for k in range(cos_k.shape[0]):
        out[k] = _ray_free(occ, width, height, U, V, cos_k[k], sin_k[k], cap) * res


@njit(cache=True)
def _los_setup(pts, r, n_dir):
    """Constants of the thin-ray condition: (directions cos, sin; T_max; the direction width)."""
    w = 2 * np.pi / n_dir
    ang = np.arange(n_dir) * w
    delta = (np.pi / n_dir) * (1 + 1e-6) + 1e-12
    t_max = _RAY_MARGIN * r / math.sin(delta)
    return np.cos(ang), np.sin(ang), t_max, w


@njit(cache=True)
def _ensure_table(i, tables, done, lmax, occ, width, height, res, ox, oy, pts, cos_k, sin_k, t_max):
    if not done[i]:
        _ray_table(occ, width, height, res, ox, oy, pts[i, 0], pts[i, 1], cos_k, sin_k, t_max, tables[i])
        m = 0.0
        for k in range(tables.shape[1]):
            if tables[i, k] > m:
                m = tables[i, k]
        lmax[i] = m
        done[i] = True


@njit(cache=True, inline="always")
def _ray_allows(tables, i, dx, dy, dist, t_max, w, n_dir, res):
    """The thin-ray condition for the pair (i, i + (dx, dy)) seen from i (True: may be visible)."""
    k = int(math.floor(math.atan2(dy, dx) / w + 0.5)) % n_dir
    need = min(dist, t_max)
    return tables[i, k] * (1 + _SLACK) + _SLACK * res >= need * (1 - _SLACK)


@njit(cache=True)
def _buckets(pts, size):
    """A bucket grid of the points: (x0, y0, nx, ny, start (nx*ny + 1), members sorted by bucket)."""
    n = pts.shape[0]
    x0 = pts[:, 0].min()
    y0 = pts[:, 1].min()
    nx = int((pts[:, 0].max() - x0) / size) + 1
    ny = int((pts[:, 1].max() - y0) / size) + 1
    b = np.empty(n, np.int64)
    count = np.zeros(nx * ny + 1, np.int64)
    for i in range(n):
        bx = int((pts[i, 0] - x0) / size)
        by = int((pts[i, 1] - y0) / size)
        b[i] = by * nx + bx
        count[b[i] + 1] += 1
    for k in range(nx * ny):
        count[k + 1] += count[k]
    members = np.empty(n, np.int64)
    fill = count[:-1].copy()
    for i in range(n):  # ascending within each bucket
        members[fill[b[i]]] = i
        fill[b[i]] += 1
    return x0, y0, nx, ny, count, members


@njit(cache=True)
def _near(pts, j, reach, size, x0, y0, nx, ny, start, members, out):
    """Indices of the points within the buckets that meet the disc of radius `reach` about point j
    (every point when `reach` is infinite); returns their number (written to out)."""
    if not reach < np.inf:
        for i in range(pts.shape[0]):
            out[i] = i
        return pts.shape[0]
    bx0 = max(int((pts[j, 0] - reach - x0) / size), 0)
    bx1 = min(int((pts[j, 0] + reach - x0) / size), nx - 1)
    by0 = max(int((pts[j, 1] - reach - y0) / size), 0)
    by1 = min(int((pts[j, 1] + reach - y0) / size), ny - 1)
    m = 0
    for by in range(by0, by1 + 1):
        for bx in range(bx0, bx1 + 1):
            b = by * nx + bx
            for s in range(start[b], start[b + 1]):
                out[m] = members[s]
                m += 1
    return m


@njit(cache=True, inline="always")
def _reach(lmax, i, t_max, res):
    """How far node i may see: its largest thin-ray length, or without bound when some ray reached
    T_max (beyond T_max the thin rays bound nothing)."""
    if lmax[i] >= t_max * (1 - _SLACK):
        return np.inf
    return lmax[i] * (1 + _SLACK) + _SLACK * res


@njit(cache=True, inline="always")
def _far_ray_allows(occ, width, height, res, ox, oy, pts, i, dx, dy, dist, t_max):
    """Beyond T_max: the segment's own centre line must be free (no occupied cell on it)."""
    if dist <= t_max or dist == 0.0:
        return True
    U = (pts[i, 0] - ox) / res + 0.5
    V = (pts[i, 1] - oy) / res + 0.5
    cap = dist / res
    return _ray_free(occ, width, height, U, V, dx / dist, dy / dist, cap) >= cap * (1 - _SLACK)


@njit(cache=True)
def _visible(occ, width, height, res, ox, oy, bounds, pts, i, j, r):
    return segment_clearance(occ, width, height, res, ox, oy, bounds, pts[i, 0], pts[i, 1], pts[j, 0], pts[j, 1],
                             r, r) >= r


@njit(cache=True, inline="always")
def _bounds_allow(occ, width, height, res, ox, oy, pts, tables, a, j, reach, t_max, w, n_dir):
    """May node a see node j? The cheap bounds from a's side only: the reach of a's thin rays and
    the far ray march (False: certainly not; True: the exact test decides)."""
    dx = pts[j, 0] - pts[a, 0]
    dy = pts[j, 1] - pts[a, 1]
    dist = math.hypot(dx, dy)
    if min(dist, t_max) * (1 - _SLACK) > reach:
        return False
    return (_ray_allows(tables, a, dx, dy, dist, t_max, w, n_dir, res)
            and _far_ray_allows(occ, width, height, res, ox, oy, pts, a, dx, dy, dist, t_max))


@njit(cache=True)
def prune_two_pass(occ, width, height, res, ox, oy, bounds, pts, r, n_dir):
    """The article's two passes (:func:`soadwa_cli.global_planning.pruning.forward_pass` and
    ``backward_pass`` over the exact line of sight): the indices of the key points."""
    n = pts.shape[0]
    cos_k, sin_k, t_max, w = _los_setup(pts, r, n_dir)
    tables = np.zeros((n, n_dir))
    done = np.zeros(n, np.bool_)
    lmax = np.zeros(n)
    size = max(4.0 * res, 2.0)
    x0, y0, nx, ny, start, members = _buckets(pts, size)
    near = np.empty(n, np.int64)
    cand = np.empty(n, np.int64)
    keep = [0]
    a = 0
    while a < n - 1:
        _ensure_table(a, tables, done, lmax, occ, width, height, res, ox, oy, pts, cos_k, sin_k, t_max)
        reach = _reach(lmax, a, t_max, res)
        m = _near(pts, a, reach, size, x0, y0, nx, ny, start, members, near)
        c = 0
        for s in range(m):
            j = near[s]
            if j <= a + 1:
                continue
            if _bounds_allow(occ, width, height, res, ox, oy, pts, tables, a, j, reach, t_max, w, n_dir):
                cand[c] = j
                c += 1
        far = a + 1
        cs = np.sort(cand[:c])
        for s in range(c - 1, -1, -1):  # the farthest along the path first
            if _visible(occ, width, height, res, ox, oy, bounds, pts, a, cs[s], r):
                far = cs[s]
                break
        keep.append(far)
        a = far
    # backward: from the goal, connect each key point to the earliest key point it sees
    nk = len(keep)
    kp = np.empty(nk, np.int64)
    for s in range(nk):
        kp[s] = keep[s]
    out = [kp[nk - 1]]
    j = nk - 1
    while j > 0:
        i = j - 1
        b = kp[j]
        _ensure_table(b, tables, done, lmax, occ, width, height, res, ox, oy, pts, cos_k, sin_k, t_max)
        reach = _reach(lmax, b, t_max, res)
        for s in range(j - 1):
            a = kp[s]
            if a >= b - 1:
                break
            if not _bounds_allow(occ, width, height, res, ox, oy, pts, tables, b, a, reach, t_max, w, n_dir):
                continue
            if _visible(occ, width, height, res, ox, oy, bounds, pts, a, b, r):
                i = s
                break
        out.append(kp[i])
        j = i
    res_keep = np.empty(len(out), np.int64)
    for s in range(len(out)):
        res_keep[s] = out[len(out) - 1 - s]
    return res_keep


@njit(cache=True)
def prune_shortest(occ, width, height, res, ox, oy, bounds, pts, r, n_dir):
    """The shortest subsequence of the path nodes whose consecutive nodes see each other
    (:func:`soadwa_cli.global_planning.pruning.shortest_subsequence`): the same dynamic programme,
    L(j) = min over visible i of L(i) + |p_i p_j|, ties to the earliest i, with the candidates of
    each j tested in increasing (cost, index) order until the first visible one (which is the
    argmin the reference takes over all visible i)."""
    n = pts.shape[0]
    cos_k, sin_k, t_max, w = _los_setup(pts, r, n_dir)
    tables = np.zeros((n, n_dir))
    done = np.zeros(n, np.bool_)
    lmax = np.zeros(n)
    size = max(4.0 * res, 2.0)
    x0, y0, nx, ny, start, members = _buckets(pts, size)
    near = np.empty(n, np.int64)
    cand = np.empty(n, np.int64)
    ccost = np.empty(n)
    length = np.full(n, np.inf)
    length[0] = 0.0
    parent = np.zeros(n, np.int64)
    for j in range(n):
        _ensure_table(j, tables, done, lmax, occ, width, height, res, ox, oy, pts, cos_k, sin_k, t_max)
    for j in range(1, n):
        best = j - 1
        best_cost = length[j - 1] + math.hypot(pts[j - 1, 0] - pts[j, 0], pts[j - 1, 1] - pts[j, 1])
        reach = _reach(lmax, j, t_max, res)
        m = _near(pts, j, reach, size, x0, y0, nx, ny, start, members, near)
        c = 0
        for s in range(m):
            i = near[s]
            if i >= j - 1:
                continue
            dx = pts[i, 0] - pts[j, 0]
            dy = pts[i, 1] - pts[j, 1]
            cost = length[i] + math.hypot(dx, dy)
            if cost > best_cost or (cost == best_cost and i > best):
                continue
            dist = math.hypot(dx, dy)
            if min(dist, t_max) * (1 - _SLACK) > min(reach, _reach(lmax, i, t_max, res)):
                continue
            if not _ray_allows(tables, j, dx, dy, dist, t_max, w, n_dir, res):
                continue
            if not _ray_allows(tables, i, -dx, -dy, dist, t_max, w, n_dir, res):
                continue
            if not _far_ray_allows(occ, width, height, res, ox, oy, pts, j, dx, dy, dist, t_max):
                continue
            cand[c] = i
            ccost[c] = cost
            c += 1
        while c > 0:  # the cheapest untested candidate (ties: the smaller index)
            k = 0
            for s in range(1, c):
                if ccost[s] < ccost[k] or (ccost[s] == ccost[k] and cand[s] < cand[k]):
                    k = s
            i = cand[k]
            if _visible(occ, width, height, res, ox, oy, bounds, pts, i, j, r):
                best, best_cost = i, ccost[k]
                break
            c -= 1
            cand[k] = cand[c]
            ccost[k] = ccost[c]
        length[j] = best_cost
        parent[j] = best
    count = 1
    cur = n - 1
    while cur != 0:
        cur = parent[cur]
        count += 1
    out = np.empty(count, np.int64)
    cur = n - 1
    for s in range(count - 1, -1, -1):
        out[s] = cur
        cur = parent[cur]
    return out


# ----------------------------------------------------------------------------- the article's B-spline
#
# :func:`smooth_bspline` is :func:`soadwa_cli.global_planning.bspline.smooth_path` (the corner-hugging
# loop over an ``IncrementalCurve``) in one kernel, with the same floats at every step: the control
# polygon of ``hug_polygon``, the span samples of ``spans_curve`` (the same basis tables and the same
# order of products and sums), the point and segment clearances of ``geometry``, the bound of
# ``segment_clearance_from_ends``, ``nearest_leg`` and the choice of the corner. Spans whose control
# points and type did not change keep their values, as in ``IncrementalCurve``; a span keeps only its
# first and last sample and the smallest clearance of its segments, not all its samples (the curve is
# evaluated once at the end, by ``bspline.evaluate``).

@njit(cache=True)
def _hug_polygon(K, nk, hug, hug_gap, P, used_in, used_out):
    """``bspline.hug_polygon`` of the first nk key points: writes P and the hugs used; returns len(P)."""
    count = 0
    for i in range(nk):
        used_in[i] = np.nan
        used_out[i] = np.nan
    for i in range(nk):
        hugged = 0 < i < nk - 1 and not np.isnan(hug[i])
        if not hugged:
            P[count, 0] = K[i, 0]
            P[count, 1] = K[i, 1]
            count += 1
            continue
        # the leg before i (from i - 1) and after i (to i + 1)
        s_in = 0.0
        s_out = 0.0
        for leg in range(2):
            a = i - 1 + leg
            dx = K[a + 1, 0] - K[a, 0]
            dy = K[a + 1, 1] - K[a, 1]
            length = math.hypot(dx, dy)
            want_out = hug[a] if (0 < a < nk - 1 and not np.isnan(hug[a])) else 0.0
            want_in = hug[a + 1] if (0 < a + 1 < nk - 1 and not np.isnan(hug[a + 1])) else 0.0
            cap = max(length * (1.0 - hug_gap), 0.0)
            half = cap / 2
            if leg == 0:
                s_in = max(min(want_in, max(half, cap - want_out)), 0.0)
                ex_in = dx / length if length > 0 else 0.0
                ey_in = dy / length if length > 0 else 0.0
            else:
                s_out = max(min(want_out, max(half, cap - want_in)), 0.0)
                ex_out = dx / length if length > 0 else 0.0
                ey_out = dy / length if length > 0 else 0.0
        P[count, 0] = K[i, 0] - s_in * ex_in
        P[count, 1] = K[i, 1] - s_in * ey_in
        P[count + 1, 0] = K[i, 0]
        P[count + 1, 1] = K[i, 1]
        P[count + 2, 0] = K[i, 0] + s_out * ex_out
        P[count + 2, 1] = K[i, 1] + s_out * ey_out
        used_in[i] = s_in
        used_out[i] = s_out
        count += 3
    return count


@njit(cache=True, inline="always")
def _span_kind(j, n_spans):
    return min(j, 3) * 8 + min(n_spans - j, 4)


@njit(cache=True, inline="always")
def _sample(P, j, k, B):
    """Sample k of span j, from its basis table B (m, 4): the floats of ``bspline.spans_curve``."""
    x = B[k, 0] * P[j, 0]
    y = B[k, 0] * P[j, 1]
    x = x + B[k, 1] * P[j + 1, 0]
    y = y + B[k, 1] * P[j + 1, 1]
    x = x + B[k, 2] * P[j + 2, 0]
    y = y + B[k, 2] * P[j + 2, 1]
    x = x + B[k, 3] * P[j + 3, 0]
    y = y + B[k, 3] * P[j + 3, 1]
    return x, y


@njit(cache=True)
def _points_clearance_runs(occ, width, height, res, ox, oy, bounds, pts, count, reach, out, buf):
    """:func:`point_clearance` of pts[:count] (the same floats); consecutive points in one cell
    share one look-up of their window's occupied cells (buf: scratch of (2k+1)^2 x 2 ints)."""
    k = min(int(math.ceil(reach / res + 0.5 + 1e-9)), max(width, height))
    half = res / 2
    run_x = -(1 << 40)
    run_y = -(1 << 40)
    n_occ = 0
    for i in range(count):
        x = pts[i, 0]
        y = pts[i, 1]
        cx0 = int(math.floor((x - ox) / res + 0.5))
        cy0 = int(math.floor((y - oy) / res + 0.5))
        if cx0 != run_x or cy0 != run_y:
            run_x, run_y = cx0, cy0
            n_occ = 0
            for gy in range(max(cy0 - k, 0), min(cy0 + k, height - 1) + 1):
                for gx in range(max(cx0 - k, 0), min(cx0 + k, width - 1) + 1):
                    if occ[gy * width + gx]:
                        buf[n_occ, 0] = gx
                        buf[n_occ, 1] = gy
                        n_occ += 1
        d = min(_border_distance(x, y, bounds[0], bounds[1], bounds[2], bounds[3]), reach)
        for s in range(n_occ):
            e = _box_distance(x, y, buf[s, 0] * res + ox, buf[s, 1] * res + oy, half)
            if e < d:
                d = e
        out[i] = d


@njit(cache=True, inline="always")
def _seg_from_ends(occ, width, height, res, ox, oy, bounds, ax, ay, bx, by, ca, cb, radius):
    """``bspline.segment_clearance_from_ends`` of one segment."""
    seg_len = math.hypot(bx - ax, by - ay)
    lower = (ca + cb - seg_len) / 2
    if lower < radius:
        return segment_clearance(occ, width, height, res, ox, oy, bounds, ax, ay, bx, by, radius + res, -1.0)
    return min(ca, cb)


@njit(cache=True)
def smooth_bspline(keys_in, occ, width, height, res, ox, oy, bounds, radius, bases, insert_fraction, shrink,
                   budget, hug_gap, min_hug, corner_reach):
    """``bspline.smooth_path`` (see the section comment). Returns (status, P, insertions, lowest,
    reason): status 0 smoothed, 1 failed; reason 0 none, 1 budget spent, 2 too few key points,
    3 every corner fully hugged. `bases` is (64, m, 4): the basis table of each span kind
    (left * 8 + right, ``bspline.span_types``)."""
    m = bases.shape[1]
    reach = radius + res
    nk = keys_in.shape[0]
    cap_k = nk + budget + 2
    K = np.empty((cap_k, 2))
    K[:nk] = keys_in
    hug = np.full(cap_k, np.nan)
    cap_p = 3 * cap_k + 4
    P = np.empty((cap_p, 2))
    old = np.empty((cap_p, 2))
    n_old_p = -1
    used_in = np.empty(cap_k)
    used_out = np.empty(cap_k)
    cap_s = cap_p
    fmin = np.empty(cap_s)  # smallest clearance of segments 0..m-2 of the span
    fk = np.empty(cap_s, np.int64)
    last = np.empty(cap_s)  # clearance of its last segment (to the next span's first sample)
    first_pt = np.empty((cap_s, 2))
    first_pc = np.empty(cap_s)
    last_pt = np.empty((cap_s, 2))
    last_pc = np.empty(cap_s)
    kwin = min(int(math.ceil(reach / res + 0.5 + 1e-9)), max(width, height))
    buf = np.empty(((2 * kwin + 1) ** 2, 2), np.int64)
    spts = np.empty((m, 2))
    spc = np.empty(m)
    end_clear = 0.0
    insertions = 0
    while True:
        n_p = _hug_polygon(K, nk, hug, hug_gap, P, used_in, used_out)
        n_spans = n_p - 3
        # -- IncrementalCurve.update
        pre = 0
        suf = 0
        if n_old_p >= 0:
            n_old = n_old_p - 3
            n = min(n_p, n_old_p)
            same_head = n
            for i in range(n):
                if P[i, 0] != old[i, 0] or P[i, 1] != old[i, 1]:
                    same_head = i
                    break
            pre = max(0, min(same_head - 3, n_spans - 3 - 1, n_old - 3 - 1))
            same_tail = n
            for t in range(n):
                if P[n_p - 1 - t, 0] != old[n_old_p - 1 - t, 0] or P[n_p - 1 - t, 1] != old[n_old_p - 1 - t, 1]:
                    same_tail = t
                    break
            suf = max(0, min(same_tail - 3, n_spans - pre - 3, n_old - pre - 3))
            if same_head == n and same_tail == n and n_p == n_old_p:
                pre, suf = n_spans, 0
            # move the suffix spans to their new indices
            shift = n_spans - n_old
            if shift > 0:
                rng = range(suf - 1, -1, -1)
            else:
                rng = range(suf)
            for t in rng:
                a = n_old - suf + t
                b = n_spans - suf + t
                fmin[b] = fmin[a]
                fk[b] = fk[a]
                last[b] = last[a]
                first_pt[b, 0] = first_pt[a, 0]
                first_pt[b, 1] = first_pt[a, 1]
                first_pc[b] = first_pc[a]
                last_pt[b, 0] = last_pt[a, 0]
                last_pt[b, 1] = last_pt[a, 1]
                last_pc[b] = last_pc[a]
        else:
            ep = np.empty((1, 2))
            ep[0, 0] = P[n_p - 1, 0]
            ep[0, 1] = P[n_p - 1, 1]
            eo = np.empty(1)
            _points_clearance_runs(occ, width, height, res, ox, oy, bounds, ep, 1, reach, eo, buf)
            end_clear = eo[0]
        lo_new = pre
        hi_new = n_spans - suf
        if hi_new > lo_new:
            for j in range(lo_new, hi_new):
                B = bases[_span_kind(j, n_spans)]
                for k in range(m):
                    x, y = _sample(P, j, k, B)
                    spts[k, 0] = x
                    spts[k, 1] = y
                _points_clearance_runs(occ, width, height, res, ox, oy, bounds, spts, m, reach, spc, buf)
                best = np.inf
                bk = 0
                for k in range(m - 1):
                    c = _seg_from_ends(occ, width, height, res, ox, oy, bounds, spts[k, 0], spts[k, 1],
                                       spts[k + 1, 0], spts[k + 1, 1], spc[k], spc[k + 1], radius)
                    if c < best:
                        best = c
                        bk = k
                fmin[j] = best
                fk[j] = bk
                first_pt[j, 0] = spts[0, 0]
                first_pt[j, 1] = spts[0, 1]
                first_pc[j] = spc[0]
                last_pt[j, 0] = spts[m - 1, 0]
                last_pt[j, 1] = spts[m - 1, 1]
                last_pc[j] = spc[m - 1]
            # last segments: of the new spans and of the span before them
            for j in range(max(lo_new - 1, 0), hi_new):
                if j + 1 < n_spans:
                    nx_, ny_, nc = first_pt[j + 1, 0], first_pt[j + 1, 1], first_pc[j + 1]
                else:
                    nx_, ny_, nc = P[n_p - 1, 0], P[n_p - 1, 1], end_clear
                last[j] = _seg_from_ends(occ, width, height, res, ox, oy, bounds, last_pt[j, 0], last_pt[j, 1],
                                         nx_, ny_, last_pc[j], nc, radius)
        for i in range(n_p):
            old[i, 0] = P[i, 0]
            old[i, 1] = P[i, 1]
        n_old_p = n_p
        # the first smallest segment clearance
        span = 0
        lowest = np.inf
        for j in range(n_spans):
            v = fmin[j] if fmin[j] <= last[j] else last[j]
            if v < lowest:
                lowest = v
                span = j
        k_hit = fk[span] if fmin[span] <= last[span] else m - 1
        # -- smooth_path's decision
        if lowest >= radius:
            return 0, P[:n_p].copy(), insertions, lowest, 0
        if insertions >= budget or nk < 3:
            return 1, P[:n_p].copy(), insertions, lowest, 1 if nk >= 3 else 2
        hx, hy = _sample(P, span, k_hit, bases[_span_kind(span, n_spans)])
        # nearest_leg
        leg = 0
        best = np.inf
        foot_x = foot_y = along = 0.0
        for i in range(nk - 1):
            abx = K[i + 1, 0] - K[i, 0]
            aby = K[i + 1, 1] - K[i, 1]
            t = ((hx - K[i, 0]) * abx + (hy - K[i, 1]) * aby) / max(abx * abx + aby * aby, 1e-12)
            t = min(max(t, 0.0), 1.0)
            fx = K[i, 0] + t * abx
            fy = K[i, 1] + t * aby
            d = math.hypot(fx - hx, fy - hy)
            if d < best:
                best = d
                leg = i
                foot_x, foot_y, along = fx, fy, t
        if min(along, 1.0 - along) * math.hypot(K[leg + 1, 0] - K[leg, 0], K[leg + 1, 1] - K[leg, 1]) > corner_reach:
            for i in range(nk, leg, -1):
                K[i, 0] = K[i - 1, 0]
                K[i, 1] = K[i - 1, 1]
                hug[i] = hug[i - 1]
            K[leg + 1, 0] = foot_x
            K[leg + 1, 1] = foot_y
            hug[leg + 1] = np.nan
            nk += 1
            insertions += 1
            continue
        corner = -1
        best = np.inf
        for i in range(1, nk - 1):
            u = used_in[i]
            if np.isnan(u) or (not np.isnan(used_out[i]) and used_out[i] > u):
                u = used_out[i]  # np.fmax
            if not (np.isnan(u) or u > min_hug):
                continue
            d = math.hypot(K[i, 0] - hx, K[i, 1] - hy)
            if d < best:
                best = d
                corner = i
        if corner < 0:
            return 1, P[:n_p].copy(), insertions, lowest, 3
        u = used_in[corner]
        if np.isnan(u) or (not np.isnan(used_out[corner]) and used_out[corner] > u):
            u = used_out[corner]
        if np.isnan(u):
            l1 = math.hypot(K[corner - 1, 0] - K[corner, 0], K[corner - 1, 1] - K[corner, 1])
            l2 = math.hypot(K[corner + 1, 0] - K[corner, 0], K[corner + 1, 1] - K[corner, 1])
            hug[corner] = insert_fraction * min(l1, l2)
        else:
            hug[corner] = shrink * u
        insertions += 1
