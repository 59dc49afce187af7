"""The lowering of a distance field by newly occupied cells in numba: the loop of
:func:`soadwa_cli.grids.distance_field._lower_many` (its numpy reference) over the runs of cells.

For each run of cells of one map row (centres wx_0 <= ... <= wx_m at height wy) and each table
point (px, py) of the run's window: ``min(table, float32(hypot(dy, dx)))`` with
``dy = max(|py - wy| - res / 2, 0)`` and ``dx = max(near - res / 2, 0)``, near the distance to the
nearest centre by numpy's sorted search (``searchsorted`` left, clipped to 1 .. m, then the nearer
of its two neighbours). The same arithmetic in the same order (px = x0 + (j + 0.5) h; hypot the
C library's in both), so the same float32 table; tested in tests/test_distance_field.py. A point
where dy or dx is already at least the table's value is left as it is without its hypot: hypot(dy,
dx) >= max(dy, dx) >= t, and float32 rounding is monotone, so min(t, float32(hypot)) = t.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source


@njit(cache=True)
def lower_runs(table, r0, c0, rows, cols, x0, y0, h, half, reach, xs, ys, starts):
    """Lower `table` (table row / column 0 is the field's r0 / c0; the field is rows x cols) by the
    runs starts[r] .. starts[r + 1] - 1 of the sorted centres (xs, ys), each within `reach` table
    points of its cells (``DistanceField._window``)."""
    t_rows, t_cols = table.shape
    dx = np.empty(cols)
    for r in range(starts.shape[0] - 1):
        lo, hi = starts[r], starts[r + 1]
        wy = ys[lo]
        iy = int((wy - y0) / h)
        a0 = max(max(iy - reach, 0), r0)
        a1 = min(min(iy + reach + 1, rows), r0 + t_rows, rows)
        b0 = max(max(int((xs[lo] - x0) / h) - reach, 0), c0)
        b1 = min(min(int((xs[hi - 1] - x0) / h) + reach + 1, cols), c0 + t_cols, cols)
        if a0 >= a1 or b0 >= b1:
            continue
        m = hi - lo
        ptr = lo
        for b in range(b0, b1):
            px = x0 + (np.float64(b) + 0.5) * h
            if m == 1:
                near = abs(px - xs[lo])
            else:
                while ptr < hi and xs[ptr] < px:  # np.searchsorted(wxs, px): px grows with b
                    ptr += 1
                s = min(max(ptr - lo, 1), m - 1)
                d1, d2 = abs(px - xs[lo + s - 1]), abs(px - xs[lo + s])
                near = d2 if d2 < d1 else d1
            e = near - half
            dx[b - b0] = e if e >= 0.0 else 0.0  # np.maximum(e, 0.0)
        for a in range(a0, a1):
            py = y0 + (np.float64(a) + 0.5) * h
            e = abs(py - wy) - half
            dy = e if e >= 0.0 else 0.0
            row = a - r0
            for b in range(b0, b1):
                t = table[row, b - c0]
                d = dx[b - b0]
                if dy >= t or d >= t:  # hypot >= max(dy, dx) >= t: float32(hypot) >= t, no lowering
                    continue
                local = np.float32(math.hypot(dy, d))
                if local < t:
                    table[row, b - c0] = local
