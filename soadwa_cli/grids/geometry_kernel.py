"""numba kernels of exact clearance: the distance from points and segments to the nearest occupied
square (the references: :mod:`soadwa_cli.grids.geometry`), with the same floats.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source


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
def walk_clear(occ, width, height, res, ox, oy, bounds, ax, ay, bx, by, fractions, reach, radius):
    """Is the walk a-b, in pieces between the points a + f (b - a) of `fractions` f (0 to 1), at
    least `radius` clear (``segments_clearance(...).min() >= radius``, pieces capped at `reach`)?
    Each piece stops at the first square closer than `radius` (its ``stop_below``), and the answer
    at the first such piece: the same decision."""
    dx, dy = bx - ax, by - ay
    px, py = ax + fractions[0] * dx, ay + fractions[0] * dy
    for i in range(1, fractions.shape[0]):
        qx, qy = ax + fractions[i] * dx, ay + fractions[i] * dy
        if segment_clearance(occ, width, height, res, ox, oy, bounds, px, py, qx, qy, reach, radius) < radius:
            return False
        px, py = qx, qy
    return True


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
