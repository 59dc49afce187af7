"""numba kernels of nav2's inflation cost (the reference: :func:`soadwa_cli.grids.inflation.inflation_costs_reference`):
the exact squared Euclidean distance transform of an occupancy grid in integers, and the costs read
from a table indexed by that squared distance.

The transform is Felzenszwalb & Huttenlocher's (P. F. Felzenszwalb, D. P. Huttenlocher, "Distance
Transforms of Sampled Functions", Theory of Computing 8 (2012) 415-428), in two 1-D passes:

1. down every column, g(i, j) = the distance in cells from row i to the nearest occupied cell of
   column j (two scans, down and up), capped at `cap` (no obstacle in the column: `cap`);
2. along every row, D(i, x) = min_q ( g(i, q)^2 + (x - q)^2 ), the lower envelope of the parabolas
   rooted at (q, g(i, q)^2) (their algorithm ``DT(f)``, section 2.1), sampled at the integers.

All of it is int64 arithmetic, so D is exact: the intersection of the parabolas of roots q > v,

    s = ((f(q) + q^2) - (f(v) + v^2)) / (2 (q - v)),

is kept as the fraction (numerator, denominator > 0), and the paper's comparisons are made by
cross-multiplying: a root leaves the envelope when s <= z[k], the start of its part (a / b <= c / d
as a d <= c b), and x lies past the part of root k when z[k + 1] < x (c < x d). No division, no
rounding; the products stay below 2^63 for maps up to about 10^5 cells a side (|numerator| <=
cap^2 + width^2, denominator <= 2 width).

The cap: with g capped at C, D(i, x) = the exact squared distance wherever that is below C^2 and
is at least C^2 wherever the exact one is (a capped root is never below the true one, and a value
below C^2 comes from an uncapped root); so the roots at C are left out of the envelope, which on
an open floor leaves few. The costs need the exact value only up to the inflation
reach, so :func:`inflation_lookup` runs with C = reach + 1; :func:`squared_edt` with any C
(C > height + width: the exact transform everywhere, C^2 where the map has no obstacle at all).
"""

from __future__ import annotations

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source


@njit(cache=True)
def _column_distances(occ, cap):
    """Pass 1: g(i, j), the distance in cells down or up column j to its nearest occupied cell,
    at most `cap` (int64, shape of `occ`). Row by row, so that memory is read in its order."""
    h, w = occ.shape
    g = np.empty((h, w), np.int64)
    for j in range(w):
        g[0, j] = 0 if occ[0, j] else cap
    for i in range(1, h):
        for j in range(w):
            if occ[i, j]:
                g[i, j] = 0
            else:
                up = g[i - 1, j] + 1
                g[i, j] = up if up < cap else cap
    for i in range(h - 2, -1, -1):
        for j in range(w):
            down = g[i + 1, j] + 1
            if down < g[i, j]:
                g[i, j] = down
    return g


@njit(cache=True, inline="always")
def _row_envelope(f, n, cap2, v, num, den, out):
    """Pass 2 on one row: out[x] = min_q f[q] + (x - q)^2 for x < n over the roots q with
    f[q] < cap2, or cap2 where there are none (Felzenszwalb & Huttenlocher's ``DT(f)``, its
    intersections as exact fractions num / den, module docstring). `v`, `num`, `den`: work arrays of
    n + 1. Returns whether some root was below cap2."""
    k = -1
    for q in range(n):
        fq = f[q]
        if fq >= cap2:
            continue  # never below cap2 (module docstring)
        hq = fq + q * q
        if k < 0:
            k = 0
            v[0] = q
            continue
        while True:
            p = v[k]
            sn = hq - (f[p] + p * p)  # the intersection with p's parabola: sn / sd
            sd = 2 * (q - p)
            # p leaves if that is at or before where p's part begins (k = 0: from minus infinity)
            if k > 0 and sn * den[k] <= num[k] * sd:
                k -= 1
            else:
                break
        k += 1
        v[k] = q
        num[k] = sn
        den[k] = sd
    if k < 0:
        for x in range(n):
            out[x] = cap2
        return False
    num[k + 1] = 1  # where the last part ends: plus infinity (1 < x * 0 never holds)
    den[k + 1] = 0
    j = 0
    for x in range(n):
        while num[j + 1] < x * den[j + 1]:  # the next part begins before x
            j += 1
        p = v[j]
        out[x] = (x - p) * (x - p) + f[p]
    return True


@njit(cache=True)
def squared_edt(occ, cap):
    """The squared Euclidean distance, in cells between cell centres, from every cell of `occ`
    (bool [y, x]) to its nearest occupied cell (0 on them), exact where below cap^2 and at least
    cap^2 elsewhere (int64, shape of `occ`; module docstring)."""
    h, w = occ.shape
    g = _column_distances(occ, np.int64(cap))
    d2 = np.empty((h, w), np.int64)
    cap2 = np.int64(cap) * np.int64(cap)
    f = np.empty(w, np.int64)
    v = np.empty(w + 1, np.int64)
    num = np.empty(w + 1, np.int64)
    den = np.empty(w + 1, np.int64)
    for i in range(h):
        for j in range(w):
            f[j] = g[i, j] * g[i, j]
        _row_envelope(f, w, cap2, v, num, den, d2[i])
    return d2


@njit(cache=True)
def inflation_lookup(occ, reach, table):
    """nav2's inflation cost of every cell of `occ` (bool [y, x]): table[d^2] for the exact squared
    distance d^2 <= reach^2 to the nearest occupied cell, 0 beyond (uint8, shape of `occ`).
    `table`: uint8 of reach^2 + 1 entries. The distances are capped at reach + 1 (module docstring),
    and a row whose every column is that far from an obstacle costs 0 without its envelope."""
    h, w = occ.shape
    cap = np.int64(reach) + 1
    limit = np.int64(reach) * np.int64(reach)
    g = _column_distances(occ, cap)
    costs = np.zeros((h, w), np.uint8)
    cap2 = cap * cap
    f = np.empty(w, np.int64)
    v = np.empty(w + 1, np.int64)
    num = np.empty(w + 1, np.int64)
    den = np.empty(w + 1, np.int64)
    d2 = np.empty(w, np.int64)
    for i in range(h):
        for j in range(w):
            f[j] = g[i, j] * g[i, j]
        if not _row_envelope(f, w, cap2, v, num, den, d2):
            continue  # the whole row is farther than the reach
        row = costs[i]
        for j in range(w):
            if d2[j] <= limit:
                row[j] = table[d2[j]]
    return costs


@njit(cache=True)
def inflation_stamp(occ, reach, table):
    """:func:`inflation_lookup` by stamping: every occupied cell lowers d^2 to dx^2 + dy^2 on the
    offsets of its disc (dx^2 + dy^2 <= reach^2), which gives the same exact squared distance to
    the nearest occupied cell wherever it is within the reach, and then the same table[d^2] (0
    beyond). O(occupied cells x disc) instead of O(cells): the cheaper for a reach of a cell or two
    (nav2's 0.7 m at 1 m cells is one). A reach of at most 11 cells (2 reach^2 < 256, in uint8)."""
    if reach > 11:
        raise ValueError("inflation_stamp takes a reach of at most 11 cells")
    h, w = occ.shape
    limit = np.int64(reach) * np.int64(reach)
    best = np.full((h, w), np.uint8(limit + 1), np.uint8)  # d^2 <= 2 reach^2 < 256
    for y in range(h):
        for x in range(w):
            if not occ[y, x]:
                continue
            for dy in range(-reach, reach + 1):
                yy = y + dy
                if yy < 0 or yy >= h:
                    continue
                for dx in range(-reach, reach + 1):
                    xx = x + dx
                    if xx < 0 or xx >= w:
                        continue
                    q = dx * dx + dy * dy
                    if q < best[yy, xx]:
                        best[yy, xx] = np.uint8(q)
    costs = np.zeros((h, w), np.uint8)
    for y in range(h):
        for x in range(w):
            if best[y, x] <= limit:
                costs[y, x] = table[best[y, x]]
    return costs
