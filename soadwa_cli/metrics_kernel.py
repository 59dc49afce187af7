"""numba kernels of two episode metrics of :mod:`soadwa_cli.metrics` (the references), with the
same floats: only + - * /, sqrt, min and comparisons, in the reference's order, which IEEE 754
rounds alike everywhere.

* :func:`min_time_to_collision`: ``metrics.min_time_to_collision`` after its velocities. With
  d = q - p and w = u - v_r per pose and pedestrian: c = (d_x d_x + d_y d_y) - R R (numpy's sum of
  two terms, then ``R ** 2``), 0 at once when some c <= 0 (in contact), else the least
  t = c / (-d.w + sqrt((d.w)^2 - |w|^2 c)) over the pairs with d.w < 0, a real root and |w| > 0.
* :func:`dedupe_keep`: ``metrics._dedupe``'s mask, point by point (the same hypot of the same
  differences: the C library's in both).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source


@njit(cache=True)
def min_time_to_collision(x, y, vx, vy, q, u, big_r):
    """The least time to contact (inf: none predicted, 0.0: in contact) of poses (x, y) moving at
    (vx, vy) and pedestrians q (N, P, 2) moving at u (N, P, 2) with combined radii big_r (P,)."""
    n, m = q.shape[0], q.shape[1]
    best = np.inf
    for i in range(n):
        for j in range(m):
            dx, dy = q[i, j, 0] - x[i], q[i, j, 1] - y[i]
            if dx * dx + dy * dy - big_r[j] * big_r[j] <= 0:
                return 0.0
    for i in range(n):
        for j in range(m):
            dx, dy = q[i, j, 0] - x[i], q[i, j, 1] - y[i]
            wx, wy = u[i, j, 0] - vx[i], u[i, j, 1] - vy[i]
            c = dx * dx + dy * dy - big_r[j] * big_r[j]
            bw = dx * wx + dy * wy
            a = wx * wx + wy * wy
            disc = bw * bw - a * c
            if bw < 0 and disc >= 0 and a > 0:
                t = c / (-bw + math.sqrt(disc))
                if t < best:
                    best = t
    return best


@njit(cache=True)
def dedupe_keep(px, py, min_segment):
    """``metrics._dedupe``'s kept points (bool, N >= 2): a point closer than `min_segment` to the
    last kept one is dropped; the last point ends the path (it replaces the last kept one, unless
    that is the first)."""
    n = px.shape[0]
    keep = np.ones(n, np.bool_)
    last = 0
    for i in range(1, n):
        if math.hypot(px[i] - px[last], py[i] - py[last]) < min_segment:
            keep[i] = False
        else:
            last = i
    if not keep[n - 1] and last > 0:  # more than one point kept: the last kept one becomes the end
        keep[last] = False
        keep[n - 1] = True
    return keep
