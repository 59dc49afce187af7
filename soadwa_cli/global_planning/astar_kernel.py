"""numba kernel of the grid A* inner loop (the reference: :func:`soadwa_cli.global_planning.astar.astar_python`).

:func:`astar_grid` makes the same moves in the same order, with the same float operations
(``h = sqrt(dx*dx + dy*dy)`` of exact integers), and an open list that pops the same sequence of keys
(f, then h, then the flat index) as the reference's heap (a bucket queue, see below), so every
expansion, parent and turn count matches. A cell costs 5 bytes (4-connected) or 9 (8-connected)
instead of the reference's lists. Imported only when the kernel is used (it imports numba).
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
def _insert_descending(cf, ct, n, f, t):
    """Insert (f, t) into the first n pairs, kept in descending order (slot n must exist)."""
    j = n - 1
    while j >= 0 and _lt(cf[j], ct[j], f, t):
        cf[j + 1] = cf[j]
        ct[j + 1] = ct[j]
        j -= 1
    cf[j + 1] = f
    ct[j + 1] = t


@njit(cache=True)
def _sort_descending(cf, ct, m):
    """Sort the first m (f, t) pairs in descending order, in place."""
    if m <= 32:  # insertion sort: buckets hold a few keys
        for i in range(1, m):
            _insert_descending(cf, ct, i, cf[i], ct[i])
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
                    _insert_descending(cf, ct, csize, f, t)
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
