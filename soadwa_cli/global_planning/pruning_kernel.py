"""numba kernels of path pruning's line of sight (the references: the two-pass, shortest and
turning-reconnect pruning of :mod:`soadwa_cli.global_planning.pruning`), which keep the same key points.

Each kernel takes a cost grid (``costs``, flat uint8, or empty: none) and the costs of the path's
cells (``along``): a pair that passes the line of sight must also pass the cost condition of
:mod:`soadwa_cli.global_planning.cost_sight` (``cost_sight_kernel.shortcut_allowed``); with no
cost grid the condition always holds and the kernels are what they were.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source
from soadwa_cli.global_planning.cost_sight_kernel import range_max_table, shortcut_allowed, shortcut_allowed_table
from soadwa_cli.grids.geometry_kernel import segment_clearance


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


# Template rays. From the centre of a cell, U - floor(U) = V - floor(V) = 1/2, the traversal of a
# ray is the same sequence of cell offsets with the same entry parameters t for every cell: one
# grid traversal per direction from (1/2, 1/2), the same operations as :func:`_ray_free`, recorded
# once (:func:`_ray_template`) answers the ray of every node at a cell centre with one array read
# per cell entered (:func:`_template_table`): the same floats as _ray_free there. A node within
# _CENTRE_TOL cells of a cell centre (x0.05 m maps: (x - ox) / res is not an exact integer) gets the
# template of that centre: its rays are shifted by at most 1.5e-9 cells, far inside the margin
# r - m = 0.01 r of the thin-ray condition (required: r >= _TEMPLATE_MIN_R * res), so a pair
# with clearance >= r still passes it. Other nodes get _ray_free.

_CENTRE_TOL = 1e-9
_TEMPLATE_MIN_R = 1e-5


@njit(cache=True)
def _ray_template(cos_k, sin_k, tcap, width):
    """The traversal from (1/2, 1/2) of the ray of each direction k up to parameter `tcap` (cells):
    the cells entered, as offsets (offx, offy) and flat offsets offy * width + offx, their entry
    parameters tv (the t at which _ray_free would stop there) and their number cnt[k]; and the
    largest |offset| (ext)."""
    n_dir = cos_k.shape[0]
    size = int(math.ceil(2.0 * tcap)) + 4  # a ray enters at most |dx| t + |dy| t + 2 cells
    off = np.zeros((n_dir, size), np.int64)
    offx = np.zeros((n_dir, size), np.int64)
    offy = np.zeros((n_dir, size), np.int64)
    tv = np.zeros((n_dir, size))
    cnt = np.zeros(n_dir, np.int64)
    ext = 0
    for k in range(n_dir):
        dx = cos_k[k]
        dy = sin_k[k]
        cx = 0
        cy = 0
        if dx > 0:
            sx, tmx, tdx = 1, (cx + 1 - 0.5) / dx, 1.0 / dx
        elif dx < 0:
            sx, tmx, tdx = -1, (cx - 0.5) / dx, -1.0 / dx
        else:
            sx, tmx, tdx = 0, np.inf, np.inf
        if dy > 0:
            sy, tmy, tdy = 1, (cy + 1 - 0.5) / dy, 1.0 / dy
        elif dy < 0:
            sy, tmy, tdy = -1, (cy - 0.5) / dy, -1.0 / dy
        else:
            sy, tmy, tdy = 0, np.inf, np.inf
        m = 0
        while m < size:
            if tmx < tmy:
                t = tmx
                cx += sx
                tmx += tdx
            else:
                t = tmy
                cy += sy
                tmy += tdy
            if t >= tcap:
                break
            off[k, m] = cy * width + cx
            offx[k, m] = cx
            offy[k, m] = cy
            tv[k, m] = t
            m += 1
            ext = max(ext, max(abs(cx), abs(cy)))
        cnt[k] = m
    return off, offx, offy, tv, cnt, ext


@njit(cache=True)
def _template_table(occ, width, height, cx, cy, off, offx, offy, tv, cnt, ext, tcap, res, out):
    """:func:`_ray_table` for a node at the centre of cell (cx, cy), from the template: out[k] =
    the entry parameter of the first occupied or off-map cell of ray k (tcap if none) times res."""
    if cx < 0 or cx >= width or cy < 0 or cy >= height or occ[cy * width + cx]:
        for k in range(out.shape[0]):
            out[k] = 0.0
        return
    base = cy * width + cx
    inside = cx - ext >= 0 and cx + ext < width and cy - ext >= 0 and cy + ext < height
    for k in range(out.shape[0]):
        v = tcap
        if inside:  # no cell of the template leaves the map
            for s in range(cnt[k]):
                if occ[base + off[k, s]]:
                    v = tv[k, s]
                    break
        else:
            for s in range(cnt[k]):
                x = cx + offx[k, s]
                y = cy + offy[k, s]
                if x < 0 or x >= width or y < 0 or y >= height or occ[y * width + x]:
                    v = tv[k, s]
                    break
        out[k] = v * res


@njit(cache=True)
def _all_tables(occ, width, height, res, ox, oy, pts, r, cos_k, sin_k, t_max, tables, lmax):
    """The thin-ray table of every node (tables[i, k], in metres, capped at t_max) and its largest
    entry lmax[i]: from the template for the nodes at a cell centre (when there are enough nodes
    to pay for the template's traversals), by :func:`_ray_table` for the others."""
    n = pts.shape[0]
    n_dir = cos_k.shape[0]
    tcap = t_max / res
    use = r >= _TEMPLATE_MIN_R * res and 2.0 * tcap + 4 <= 4.0 * n and n_dir * (2.0 * tcap + 4) <= 4e6
    if use:
        off, offx, offy, tv, cnt, ext = _ray_template(cos_k, sin_k, tcap, width)
    for i in range(n):
        U = (pts[i, 0] - ox) / res + 0.5
        V = (pts[i, 1] - oy) / res + 0.5
        cx = math.floor(U)
        cy = math.floor(V)
        if use and abs(U - cx - 0.5) <= _CENTRE_TOL and abs(V - cy - 0.5) <= _CENTRE_TOL:
            _template_table(occ, width, height, int(cx), int(cy), off, offx, offy, tv, cnt, ext, tcap, res,
                            tables[i])
        else:
            _ray_table(occ, width, height, res, ox, oy, pts[i, 0], pts[i, 1], cos_k, sin_k, t_max, tables[i])
        m = 0.0
        for k in range(n_dir):
            if tables[i, k] > m:
                m = tables[i, k]
        lmax[i] = m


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
def prune_two_pass(occ, width, height, res, ox, oy, bounds, pts, r, n_dir, run_start, run_end, costs, along):
    """The two passes (:func:`soadwa_cli.global_planning.pruning.forward_pass` and
    ``backward_pass`` over the exact line of sight, nodes of one straight run joined:
    ``path_runs.straight_runs``): the indices of the key points."""
    n = pts.shape[0]
    index = np.arange(n)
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
        far = run_end[a]  # the end of its straight run, a + 1 at least
        cs = np.sort(cand[:c])
        for s in range(c - 1, -1, -1):  # the farthest along the path first
            if cs[s] <= far:
                break
            if (_visible(occ, width, height, res, ox, oy, bounds, pts, a, cs[s], r)
                    and shortcut_allowed(costs, width, height, res, ox, oy, pts, along, index, a, cs[s])):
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
            if a >= run_start[b]:  # on b's straight run
                i = s
                break
            if not _bounds_allow(occ, width, height, res, ox, oy, pts, tables, b, a, reach, t_max, w, n_dir):
                continue
            if (_visible(occ, width, height, res, ox, oy, bounds, pts, a, b, r)
                    and shortcut_allowed(costs, width, height, res, ox, oy, pts, along, index, a, b)):
                i = s
                break
        out.append(kp[i])
        j = i
    res_keep = np.empty(len(out), np.int64)
    for s in range(len(out)):
        res_keep[s] = out[len(out) - 1 - s]
    return res_keep


@njit(cache=True)
def prune_shortest(occ, width, height, res, ox, oy, bounds, pts, r, n_dir, run_start, run_end, costs, along):
    """The shortest subsequence of the path nodes whose consecutive nodes see each other
    (:func:`soadwa_cli.global_planning.pruning.shortest_subsequence`): the same dynamic programme,
    L(j) = min over visible i of L(i) + |p_i p_j|, ties to the earliest i, with the candidates of
    each j tested in increasing (cost, index) order until the first visible one (which is the
    argmin the reference takes over all visible i); the nodes of j's straight run are joined
    without a test."""
    n = pts.shape[0]
    cos_k, sin_k, t_max, w = _los_setup(pts, r, n_dir)
    tables = np.zeros((n, n_dir))
    lmax = np.zeros(n)
    size = max(4.0 * res, 2.0)
    x0, y0, nx, ny, start, members = _buckets(pts, size)
    near = np.empty(n, np.int64)
    cand = np.empty(n, np.int64)
    ccost = np.empty(n)
    length = np.full(n, np.inf)
    length[0] = 0.0
    parent = np.zeros(n, np.int64)
    _all_tables(occ, width, height, res, ox, oy, pts, r, cos_k, sin_k, t_max, tables, lmax)
    bounds_table = range_max_table(along)  # the cost condition's bound of a pair in O(1)
    for j in range(1, n):
        best = j - 1
        best_cost = length[j - 1] + math.hypot(pts[j - 1, 0] - pts[j, 0], pts[j - 1, 1] - pts[j, 1])
        for i in range(run_start[j], j - 1):  # j's straight run, ascending (ties: the earliest)
            cost = length[i] + math.hypot(pts[i, 0] - pts[j, 0], pts[i, 1] - pts[j, 1])
            if cost < best_cost or (cost == best_cost and i < best):
                best, best_cost = i, cost
        reach = _reach(lmax, j, t_max, res)
        if reach < np.inf:
            m = _near(pts, j, reach, size, x0, y0, nx, ny, start, members, near)
        else:  # every node may be seen: those before j - 1, without the bucket grid
            m = max(j - 1, 0)
            for s in range(m):
                near[s] = s
        c = 0
        for s in range(m):
            i = near[s]
            if i >= j - 1 or length[i] > best_cost:  # length[i] + |p_i p_j| >= length[i]: no better
                continue
            dx = pts[i, 0] - pts[j, 0]
            dy = pts[i, 1] - pts[j, 1]
            dist = math.hypot(dx, dy)
            cost = length[i] + dist
            if cost > best_cost or (cost == best_cost and i > best):
                continue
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
            if (_visible(occ, width, height, res, ox, oy, bounds, pts, i, j, r)
                    and shortcut_allowed_table(costs, width, height, res, ox, oy, pts, bounds_table, i, j)):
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


@njit(cache=True)
def _sees_sampled(occ, width, height, res, ox, oy, bounds, px, py, qx, qy, r):
    """:func:`soadwa_cli.global_planning.pruning._sees` for one pair, with its floats: a sample
    of p-q (one per cell length, at t = (k + 1/2) / count from p) inside an occupied cell or off
    the map proves it blocked; otherwise ``segment_clearance >= r`` decides."""
    dx = qx - px
    dy = qy - py
    count = max(int(math.ceil(math.hypot(dx, dy) / res)), 1)
    for k in range(count):
        t = (k + 0.5) / count
        cx = int(math.floor((px + t * dx - ox) / res + 0.5))
        cy = int(math.floor((py + t * dy - oy) / res + 0.5))
        if cx < 0 or cx >= width or cy < 0 or cy >= height or occ[cy * width + cx]:
            return False
    return segment_clearance(occ, width, height, res, ox, oy, bounds, px, py, qx, qy, r, r) >= r


@njit(cache=True)
def prune_turning_reconnect(occ, width, height, res, ox, oy, bounds, turns, r, n_dir, costs, along, index):
    """Pass 2 of ``turning_reconnect`` (:func:`soadwa_cli.global_planning.pruning.backward_reconnect`)
    over the turning points `turns` (T, 2), the path points `index`: from the goal back, connect
    each one to the earliest one it sees (the previous one always counts); the indices into `turns`
    of the kept ones.

    The candidates i = 0, 1, ... of the current point j are scanned in the reference's order, and
    the first one seen is kept, so the answer is the reference's. Before a pair gets the sampled
    exact test of the reference (:func:`_sees_sampled`), j's thin rays (the reach of its longest
    ray, the ray nearest the pair's direction, the centre-line march beyond T_max: see the top of
    this module) may prove it blocked; they never rule out a pair whose clearance is >= r, and a
    pair the reference sees has clearance >= r."""
    n = turns.shape[0]
    out = np.empty(n, np.int64)
    m = 0
    out[m] = n - 1
    m += 1
    if n <= 1:
        return out[:1] if n == 1 else out[:0]
    rays = r > 0  # with r = 0 a pair grazing a square is seen, which the thin rays do not allow for
    cos_k, sin_k, t_max, w = _los_setup(turns, max(r, 1e-300), n_dir)
    table = np.zeros((1, n_dir))
    lmax = np.zeros(1)
    done = np.zeros(1, np.bool_)
    here = np.empty((1, 2))
    j = n - 1
    while j > 0:
        here[0, 0] = turns[j, 0]
        here[0, 1] = turns[j, 1]
        reach = np.inf
        if rays:
            done[0] = False
            _ensure_table(0, table, done, lmax, occ, width, height, res, ox, oy, here, cos_k, sin_k, t_max)
            reach = _reach(lmax, 0, t_max, res)
        i = j - 1
        for s in range(j - 1):
            if rays:
                dx = turns[s, 0] - turns[j, 0]
                dy = turns[s, 1] - turns[j, 1]
                dist = math.hypot(dx, dy)
                if min(dist, t_max) * (1 - _SLACK) > reach:
                    continue
                if not _ray_allows(table, 0, dx, dy, dist, t_max, w, n_dir, res):
                    continue
                if not _far_ray_allows(occ, width, height, res, ox, oy, here, 0, dx, dy, dist, t_max):
                    continue
            if (_sees_sampled(occ, width, height, res, ox, oy, bounds, turns[j, 0], turns[j, 1],
                              turns[s, 0], turns[s, 1], r)
                    and shortcut_allowed(costs, width, height, res, ox, oy, turns, along, index, s, j)):
                i = s
                break
        out[m] = i
        m += 1
        j = i
    keep = np.empty(m, np.int64)
    for s in range(m):
        keep[s] = out[m - 1 - s]
    return keep
