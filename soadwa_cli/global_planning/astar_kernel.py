"""numba kernel of the grid A* inner loop (the reference: :func:`soadwa_cli.global_planning.astar.astar_python`).

:func:`astar_grid` makes the same moves in the same order, with the same float operations
(the heuristic of exact integers: ``sqrt(dx*dx + dy*dy)``, ``|dx| + |dy|`` or ``M + OCTILE * m``), and an open list that pops the same sequence of keys
(f, then h, then the flat index) as the reference's heap (a bucket queue, see below), so every
expansion, parent and turn count matches; with a cost grid a step costs ``base * step_scale[c]``,
the reference's product of the same floats. A cell costs 5 bytes (4-connected, no costs) or 9
(otherwise; 10 with costs) instead of the reference's lists. Imported only when the kernel is used (it imports numba).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source


# The open list of the A* kernel. The reference pops the smallest (f, h, flat index) from a binary
# heap; the kernel pops the same key sequence from a bucket queue, which is faster:
#
# * the tie key (h, index) is packed as ``t = k << 30 | y << 15 | x`` with an integer k that is
#   strictly increasing in the float h: euclidean k = dx^2 + dy^2 (h = sqrt(k); distinct integers
#   below 2^31 have distinct square roots in float64), manhattan k = |dx| + |dy| (= h), octile
#   k = floor(h * 2^17) (h < 46340 < 2^16, so k < 2^33 and t < 2^63; two octile values of offsets
#   below 32768 differ by at least 2.55e-5, |p + q (sqrt 2 - 1)| at q = 13860, minus rounding of
#   1e-11, which is more than 3 steps of 2^-17 = 7.6e-6, so floor keeps them apart and in order;
#   equal values give equal k). (y, x) orders like the flat index y * width + x (x < 32768), so
#   (f, t) orders exactly like (f, h, index); the cell comes out of t without a division;
# * entries go to bucket ``int((f - f_start) * BUCKETS_PER_CELL)``, kept in a ring of slots (a push
#   never lands more than 2 sqrt(2) cells of f beyond the key being expanded, the step cost plus
#   the change of h (at most the step's length: each heuristic is consistent for its connectivity), so the ring never wraps onto a live bucket); a slot holds SLOT entries and
#   spills the rest into a linked overflow pool;
# * the current bucket is a small array sorted in descending (f, t) order and popped from its
#   end; a push into the current bucket or an earlier one (f rounding can put a key a hair below
#   the one just expanded) is inserted into it in order. With costs, a step costs at most
#   base * max(step_scale), so the ring spans sqrt(2) (max scale + 2) cells of f. So the current array always holds every
#   key of buckets <= the current one, and every other key is larger: each pop is the global min.
BUCKETS_PER_CELL = 256.0
SLOT = 8
OCTILE = math.sqrt(2.0) - 1.0  # astar.OCTILE
OCTILE_KEY_SCALE = 131072.0  # 2^17: the octile tie key floor(h * 2^17)


@njit(cache=True, inline="always")
def _h_and_key(kind, ex, ey):
    """(h, k) of the integer offset (ex, ey) to the goal: kind 0 euclidean (sqrt(e2), e2 = ex^2 + ey^2),
    1 manhattan (|ex| + |ey|), 2 octile (M + OCTILE m, floor(h * 2^17)); the packed tie key's k (above)."""
    if kind == 0:
        e2 = ex * ex + ey * ey
        return math.sqrt(float(e2)), e2
    ax = abs(ex)
    ay = abs(ey)
    if kind == 1:
        return float(ax + ay), ax + ay
    if ax > ay:
        h = float(ax) + OCTILE * float(ay)
    else:
        h = float(ay) + OCTILE * float(ax)
    return h, np.int64(h * OCTILE_KEY_SCALE)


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


@njit(cache=True, inline="always")
def _swap(cf, ct, i, j):
    """Swap the pairs i and j."""
    a = cf[i]
    cf[i] = cf[j]
    cf[j] = a
    b = ct[i]
    ct[i] = ct[j]
    ct[j] = b


@njit(cache=True)
def _insertion_descending(cf, ct, lo, hi):
    """Sort the pairs lo..hi (inclusive) in descending order, in place (insertion sort)."""
    for i in range(lo + 1, hi + 1):
        f = cf[i]
        t = ct[i]
        j = i - 1
        while j >= lo and _lt(cf[j], ct[j], f, t):
            cf[j + 1] = cf[j]
            ct[j + 1] = ct[j]
            j -= 1
        cf[j + 1] = f
        ct[j + 1] = t


@njit(cache=True)
def _heapsort_descending(cf, ct, lo, hi):
    """Sort the pairs lo..hi (inclusive) in descending order, in place: a min-heap whose root goes
    to the end, one pair at a time (introsort's fallback: O(n log n) whatever the input)."""
    n = hi - lo + 1
    for r in range(n // 2 - 1, -1, -1):
        _sift_min(cf, ct, lo, r, n)
    for end in range(n - 1, 0, -1):
        _swap(cf, ct, lo, lo + end)
        _sift_min(cf, ct, lo, 0, end)


@njit(cache=True)
def _sift_min(cf, ct, lo, root, n):
    """Sift the pair at heap position `root` down the min-heap of the n pairs from lo."""
    while True:
        c = 2 * root + 1
        if c >= n:
            return
        if c + 1 < n and _lt(cf[lo + c + 1], ct[lo + c + 1], cf[lo + c], ct[lo + c]):
            c += 1
        if not _lt(cf[lo + c], ct[lo + c], cf[lo + root], ct[lo + root]):
            return
        _swap(cf, ct, lo + c, lo + root)
        root = c


@njit(cache=True)
def _sort_descending(cf, ct, m, stack):
    """Sort the first m (f, t) pairs in descending order, in place, without allocating: insertion
    sort up to 32 pairs, else an introsort (quicksort on a median of three, the smaller side
    first from the explicit `stack` (3 * 64 int64: depth <= log2 m), insertion sort below 16 pairs,
    heapsort past 2 log2 m levels). Pairs are compared by `_lt`; equal pairs are interchangeable,
    so the order is the one order of the keys (no stability needed)."""
    if m <= 32:  # buckets mostly hold a few keys
        _insertion_descending(cf, ct, 0, m - 1)
        return
    depth = 0
    n = m
    while n > 1:
        depth += 2
        n >>= 1
    sp = 0
    lo = 0
    hi = m - 1
    while True:
        if hi - lo < 16:
            _insertion_descending(cf, ct, lo, hi)
        elif depth == 0:
            _heapsort_descending(cf, ct, lo, hi)
        else:
            depth -= 1
            mid = (lo + hi) >> 1
            if _lt(cf[lo], ct[lo], cf[mid], ct[mid]):
                _swap(cf, ct, lo, mid)
            if _lt(cf[mid], ct[mid], cf[hi], ct[hi]):
                _swap(cf, ct, mid, hi)
                if _lt(cf[lo], ct[lo], cf[mid], ct[mid]):
                    _swap(cf, ct, lo, mid)
            # lo >= mid >= hi; the pivot (mid) to hi - 1: lo and hi - 1 stop the scans
            _swap(cf, ct, mid, hi - 1)
            pf = cf[hi - 1]
            pt = ct[hi - 1]
            i = lo
            j = hi - 1
            while True:
                i += 1
                while _lt(pf, pt, cf[i], ct[i]):
                    i += 1
                j -= 1
                while _lt(cf[j], ct[j], pf, pt):
                    j -= 1
                if i >= j:
                    break
                _swap(cf, ct, i, j)
            _swap(cf, ct, i, hi - 1)  # lo..i-1 >= pivot >= i+1..hi
            if i - lo < hi - i:  # the larger side waits on the stack
                stack[sp] = i + 1
                stack[sp + 1] = hi
                stack[sp + 2] = depth
                hi = i - 1
            else:
                stack[sp] = lo
                stack[sp + 1] = i - 1
                stack[sp + 2] = depth
                lo = i + 1
            sp += 3
            continue
        if sp == 0:
            return
        sp -= 3
        lo = stack[sp]
        hi = stack[sp + 1]
        depth = stack[sp + 2]


@njit(cache=True)
def astar_grid(occ, g, width, height, start, goal, diagonal, prefer_straight, costs, step_scale, heuristic):
    """A* on a flat occupancy (bool, y * width + x); returns (found, cost, path flat indices, expanded).

    `g` is the cost array to fill, one entry per cell of the grid framed by one blocked cell on
    each side ((width + 2) * (height + 2), flat ``(y + 1) * (width + 2) + x + 1``), all "infinite"
    on entry: int32 (filled with 2^31 - 1) for the 4-connected grid without costs, whose costs are
    whole numbers, float64 (inf) otherwise. The frame spares the bounds checks of the moves.

    `costs` (uint8, y * width + x, or empty) weighs the moves: entering a cell of cost c costs
    ``base * step_scale[c]`` (base 1 or sqrt 2; the reference's formula, see
    :func:`soadwa_cli.global_planning.astar.step_scales`). With `costs` empty a move costs its base.

    `heuristic` is the index in ``astar.HEURISTICS``: 0 euclidean, 1 manhattan (4-connected), 2
    octile (8-connected); the caller checks the pair.

    A cell keeps one byte besides: blocked, closed, and the move that reached it (the path is
    walked back along the moves). Needs width, height < 32768 (the packed tie key).
    """
    wp = width + 2
    npad = wp * (height + 2)
    weighted = costs.shape[0] > 0
    turns = np.zeros(npad if prefer_straight else 1, np.int32)  # only the tie-break reads turns
    # per cell: bit 7 blocked, bit 6 closed, bits 0-3 the move that reached it (15: none)
    info = np.full(npad, 0x8F, np.uint8)
    cpad = np.zeros(npad if weighted else 1, np.uint8)
    for y in range(height):
        row = y * width
        prow = (y + 1) * wp + 1
        for x in range(width):
            info[prow + x] = 0x8F if occ[row + x] else 0x0F
        if weighted:
            for x in range(width):
                cpad[prow + x] = costs[row + x]
    gx = goal % width
    gy = goal // width
    sqrt2 = math.sqrt(2.0)
    mdx = np.array([1, -1, 0, 0, 1, -1, 1, -1])
    mdy = np.array([0, 0, 1, -1, 1, 1, -1, -1])
    mcost = np.array([1.0, 1.0, 1.0, 1.0, sqrt2, sqrt2, sqrt2, sqrt2])
    moff = mdy * wp + mdx
    n_moves = 8 if diagonal else 4
    inv = BUCKETS_PER_CELL
    # a push lands at most (step + base) beyond the key expanded: base * (largest scale + 1)
    top = 1.0
    if weighted:
        for c in range(step_scale.shape[0]):
            top = max(top, step_scale[c])
    ring = 1
    while ring < sqrt2 * (top + 2.0) * inv + 4.0:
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
    stack = np.empty(3 * 64, np.int64)  # _sort_descending's ranges

    sx = start % width
    sy = start // width
    pstart = (sy + 1) * wp + sx + 1
    pgoal = (gy + 1) * wp + gx + 1
    g[pstart] = 0.0
    f0, k0 = _h_and_key(heuristic, sx - gx, sy - gy)
    bucket = 0
    cf[0] = f0
    ct[0] = (k0 << 30) | (sy << 15) | sx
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
            _sort_descending(cf, ct, m, stack)
            csize = m
        csize -= 1
        tc_key = ct[csize]
        cx = tc_key & 0x7FFF
        cy = (tc_key >> 15) & 0x7FFF
        cur = (cy + 1) * wp + cx + 1
        ic = info[cur]
        if ic & 0x40:
            continue
        info[cur] = ic | 0x40
        expanded += 1
        if cur == pgoal:
            break
        gc = g[cur]
        pm = ic & 0x0F
        poff = moff[pm] if pm != 15 else 0
        tc = turns[cur] if prefer_straight else 0
        for mv in range(n_moves):
            nb = cur + moff[mv]
            if info[nb] & 0xC0:
                continue  # blocked (the frame included) or closed
            if mv >= 4 and ((info[cur + mdx[mv]] & 0x80) or (info[cur + mdy[mv] * wp] & 0x80)):
                continue  # a diagonal that would cut an obstacle corner
            if weighted:
                ng = gc + mcost[mv] * step_scale[cpad[nb]]
            elif diagonal:
                ng = gc + mcost[mv]
            else:
                ng = gc + 1
            nt = tc
            if prefer_straight and pm != 15 and poff != moff[mv]:
                nt += 1
            if ng < g[nb]:
                g[nb] = ng
                info[nb] = mv  # open, reached by move mv
                if prefer_straight:
                    turns[nb] = nt
                nx = cx + mdx[mv]
                ny = cy + mdy[mv]
                h, k = _h_and_key(heuristic, nx - gx, ny - gy)
                f = ng + h
                t = (k << 30) | (ny << 15) | nx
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
    if not info[pgoal] & 0x40:
        return False, np.inf, np.empty(0, np.int64), expanded
    length = 1
    cur = pgoal
    while info[cur] & 0x0F != 15:
        cur -= moff[info[cur] & 0x0F]
        length += 1
    path = np.empty(length, np.int64)
    cur = pgoal
    for k in range(length - 1, -1, -1):
        py = cur // wp
        path[k] = (py - 1) * width + (cur - py * wp - 1)
        if k:
            cur -= moff[info[cur] & 0x0F]
    return True, g[pgoal] + 0.0, path, expanded
