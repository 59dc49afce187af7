"""Exact clearance between points / segments and the occupied squares of a grid, computed locally.

A segment is free for a disc robot of radius r when it never comes closer than r to any
occupied cell's square or to the map border. The distance between a segment and a square is
exact: zero when they intersect (slab test), otherwise the smallest of the two end point to
square distances and the four square corner to segment distances (the closest pair of two
disjoint convex polygons always involves a vertex of one of them).

Every query looks only at the cells that can matter. A square within `reach` of a segment has
some point x of the segment within `reach` of it, so along each axis the square's centre lies
within half a cell + `reach` of x. The candidates are therefore enumerated column by column
along the segment's major axis (a "stripe": for each column, the rows within reach of the part
of the segment above that column), which is O(length x (1 + 2 reach)) cells per segment and never
the whole map. The distance kernels (:func:`box_distance`, :func:`segment_box_distance`) are
elementwise, so a brute-force check against every occupied cell (the tests' reference) computes
bit-for-bit the same numbers; the minimum over a superset of the relevant squares, capped at
`reach`, is then identical.

A segment is measured in a canonical orientation (the lexicographically smaller end first), so
the clearance of p-q and q-p are the same float.
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.grids.grid import GridMap

_SLACK = 1e-9  # cells: widens every candidate window against rounding, never narrows it


def box_distance(px, py, cx, cy, half: float):
    """Elementwise distance from points (px, py) to axis-aligned squares of half side `half`."""
    dx = np.maximum(np.abs(px - cx) - half, 0.0)
    dy = np.maximum(np.abs(py - cy) - half, 0.0)
    return np.hypot(dx, dy)


def segment_box_distance(px, py, qx, qy, cx, cy, half: float):
    """Elementwise exact distance from segments p-q to squares centred (cx, cy); 0 if they meet."""
    d = np.minimum(box_distance(px, py, cx, cy, half), box_distance(qx, qy, cx, cy, half))
    sx, sy = qx - px, qy - py
    seg_len2 = np.maximum(sx * sx + sy * sy, 1e-18)
    for ex, ey in ((-half, -half), (-half, half), (half, -half), (half, half)):
        kx, ky = cx + ex, cy + ey
        t = np.clip(((kx - px) * sx + (ky - py) * sy) / seg_len2, 0.0, 1.0)
        d = np.minimum(d, np.hypot(kx - (px + t * sx), ky - (py + t * sy)))
    return np.where(_segment_hits_box(px, py, qx, qy, cx, cy, half), 0.0, d)


def _segment_hits_box(px, py, qx, qy, cx, cy, half: float):
    """Elementwise: does segment p-q meet the closed square? (Liang-Barsky slab test.)"""
    t_lo = np.zeros(np.broadcast(px, cx).shape)
    t_hi = np.ones_like(t_lo)
    for p, q, c in ((px, qx, cx), (py, qy, cy)):
        d = q - p
        lo = c - half - p
        hi = c + half - p
        parallel = np.abs(d) < 1e-15
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(parallel, -np.inf, lo / d)
            b = np.where(parallel, np.inf, hi / d)
        outside = parallel & ((lo > 0) | (hi < 0))
        t_lo = np.maximum(t_lo, np.minimum(a, b))
        t_hi = np.minimum(t_hi, np.maximum(a, b))
        t_hi = np.where(outside, -1.0, t_hi)
    return t_lo <= t_hi


def border_distance(grid: GridMap, points: np.ndarray) -> np.ndarray:
    """Distance from each point to the map border (0 outside the map: the border is a wall)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    xmin, xmax, ymin, ymax = grid.bounds
    d = np.minimum.reduce([points[:, 0] - xmin, xmax - points[:, 0], points[:, 1] - ymin, ymax - points[:, 1]])
    return np.maximum(d, 0.0)


def occupied_near_segments(grid: GridMap, starts: np.ndarray, ends: np.ndarray,
                           reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(segment index, cell x, cell y) of every occupied cell whose square may lie within `reach`.

    A superset of the occupied squares within `reach` of each segment, grouped by segment in
    increasing order. Work and memory are proportional to the stripe of cells along each segment.
    """
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    q = np.asarray(ends, dtype=float).reshape(-1, 2)
    res = grid.resolution
    ox, oy = grid.origin
    u0, v0 = (p[:, 0] - ox) / res, (p[:, 1] - oy) / res  # cell-index coordinates: centres at integers
    u1, v1 = (q[:, 0] - ox) / res, (q[:, 1] - oy) / res
    R = reach / res + _SLACK
    steep = np.abs(v1 - v0) > np.abs(u1 - u0)
    a0, a1 = np.where(steep, v0, u0), np.where(steep, v1, u1)  # major axis
    b0, b1 = np.where(steep, u0, v0), np.where(steep, u1, v1)
    n_a = np.where(steep, grid.height, grid.width)
    n_b = np.where(steep, grid.width, grid.height)
    alo, ahi = np.minimum(a0, a1), np.maximum(a0, a1)
    c_lo = np.maximum(np.ceil(alo - R - 0.5), 0).astype(np.int64)
    c_hi = np.minimum(np.floor(ahi + R + 0.5), n_a - 1).astype(np.int64)
    n_cols = np.maximum(c_hi - c_lo + 1, 0)
    seg = np.repeat(np.arange(len(p)), n_cols)
    col = c_lo[seg] + _ranks(n_cols)
    da = a1 - a0
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(da != 0, (b1 - b0) / np.where(da != 0, da, 1.0), 0.0)
    lo_a = np.clip(col - 0.5 - R, alo[seg], ahi[seg])  # the part of the segment above this column
    hi_a = np.clip(col + 0.5 + R, alo[seg], ahi[seg])
    b_at_lo = b0[seg] + (lo_a - a0[seg]) * slope[seg]
    b_at_hi = b0[seg] + (hi_a - a0[seg]) * slope[seg]
    r_lo = np.maximum(np.ceil(np.minimum(b_at_lo, b_at_hi) - R - 0.5 - _SLACK), 0).astype(np.int64)
    r_hi = np.minimum(np.floor(np.maximum(b_at_lo, b_at_hi) + R + 0.5 + _SLACK), n_b[seg] - 1).astype(np.int64)
    n_rows = np.maximum(r_hi - r_lo + 1, 0)
    cell_seg = np.repeat(seg, n_rows)
    row = np.repeat(r_lo, n_rows) + _ranks(n_rows)
    col = np.repeat(col, n_rows)
    st = steep[cell_seg]
    cx, cy = np.where(st, row, col), np.where(st, col, row)
    hit = grid.occupancy[cy, cx]
    return cell_seg[hit], cx[hit], cy[hit]


def _ranks(counts: np.ndarray) -> np.ndarray:
    """0, 1, ..., c_0 - 1, 0, 1, ..., c_1 - 1, ... for the given counts."""
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.cumsum(counts) - counts
    return np.arange(total, dtype=np.int64) - np.repeat(starts, counts)


def _min_by_group(values: np.ndarray, groups: np.ndarray, n: int, initial: np.ndarray) -> np.ndarray:
    """out[g] = min(initial[g], min of values with group g); `groups` is sorted."""
    out = initial.copy()
    if len(values):
        first = np.nonzero(np.r_[True, groups[1:] != groups[:-1]])[0]
        g = groups[first]
        out[g] = np.minimum(out[g], np.minimum.reduceat(values, first))
    return out


def point_clearance(grid: GridMap, points: np.ndarray, reach: float = 3.0) -> np.ndarray:
    """Exact distance from each point to the nearest occupied square or the border, capped at `reach`.

    Each point looks at the (2k+1) x (2k+1) cells around its own cell, k = ceil(reach / cell
    + 1/2): every square within `reach` of a point lies there. Runs of consecutive points in the
    same cell (a sampled curve) share one look-up of that window.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.minimum(border_distance(grid, points), reach)
    if not len(points):
        return out
    res, (ox, oy) = grid.resolution, grid.origin
    k = min(int(np.ceil(reach / res + 0.5 + _SLACK)), max(grid.width, grid.height))
    off = np.arange(-k, k + 1)
    wx, wy = (a.ravel() for a in np.meshgrid(off, off))
    cx0 = np.floor((points[:, 0] - ox) / res + 0.5).astype(np.int64)
    cy0 = np.floor((points[:, 1] - oy) / res + 0.5).astype(np.int64)
    starts = np.nonzero(np.r_[True, (cx0[1:] != cx0[:-1]) | (cy0[1:] != cy0[:-1])])[0]
    run = np.cumsum(np.r_[True, (cx0[1:] != cx0[:-1]) | (cy0[1:] != cy0[:-1])]) - 1
    occ_flat = grid.occupancy.ravel()
    chunk = max(1, 2_000_000 // len(wx))
    pair_run, pair_x, pair_y = [], [], []
    for s in range(0, len(starts), chunk):
        r = starts[s:s + chunk]
        gx = cx0[r, None] + wx[None, :]
        gy = cy0[r, None] + wy[None, :]
        inside = (gx >= 0) & (gx < grid.width) & (gy >= 0) & (gy < grid.height)
        flat = np.clip(gy, 0, grid.height - 1) * grid.width + np.clip(gx, 0, grid.width - 1)
        rr, cc = np.nonzero(occ_flat.take(flat) & inside)
        pair_run.append(rr + s)
        pair_x.append(gx[rr, cc])
        pair_y.append(gy[rr, cc])
    pr, px, py = np.concatenate(pair_run), np.concatenate(pair_x), np.concatenate(pair_y)
    if not len(pr):
        return out
    # each point meets the occupied cells of its run's window
    first = np.searchsorted(pr, np.arange(len(starts) + 1))
    count = (first[1:] - first[:-1])[run]
    idx = np.repeat(np.arange(len(points)), count)
    pair = np.repeat(first[:-1][run], count) + _ranks(count)
    d = box_distance(points[idx, 0], points[idx, 1], px[pair] * res + ox, py[pair] * res + oy, res / 2)
    return _min_by_group(d, idx, len(points), out)


def segments_clearance(grid: GridMap, starts: np.ndarray, ends: np.ndarray, reach: float = 3.0) -> np.ndarray:
    """Exact distance from each segment starts[i]-ends[i] to the occupied squares and the border.

    Distances beyond `reach` are reported as `reach` (only nearby squares are examined).
    """
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    q = np.asarray(ends, dtype=float).reshape(-1, 2)
    p, q = canonical_segments(p, q)
    border = np.minimum(border_distance(grid, p), border_distance(grid, q))  # border distance is convex
    out = np.minimum(border, reach)
    out = np.asarray(out, dtype=float)
    # bounded chunks keep memory small on long polylines with many nearby squares
    for s in range(0, len(p), 4096):
        ps, qs = p[s:s + 4096], q[s:s + 4096]
        idx, cx, cy = occupied_near_segments(grid, ps, qs, reach)
        res, (ox, oy) = grid.resolution, grid.origin
        d = segment_box_distance(ps[idx, 0], ps[idx, 1], qs[idx, 0], qs[idx, 1], cx * res + ox, cy * res + oy,
                                 res / 2)
        out[s:s + 4096] = _min_by_group(d, idx, len(ps), out[s:s + 4096])
    return out


def short_segment_clearance(grid: GridMap, p, q, reach: float) -> float:
    """:func:`segments_clearance` of the one segment p-q, for a short segment and a small reach.

    The occupied squares that may lie within `reach` sit in the segment's bounding box grown by
    `reach`: one slice of the occupancy grid, measured by the same formula on the same canonical
    ends, so the value equals :func:`segments_clearance` bit for bit (tested). It saves the
    striping of the general function, which the closed loop would pay at every step near a wall.
    """
    (px, py), (qx, qy) = (float(v) for v in p), (float(v) for v in q)
    if px > qx or (px == qx and py > qy):
        px, py, qx, qy = qx, qy, px, py
    pts = np.array([[px, py], [qx, qy]])
    out = min(float(border_distance(grid, pts).min()), reach)
    res, (ox, oy) = grid.resolution, grid.origin
    R = reach / res + 0.5 + _SLACK  # cell-index units: a square's centre within reach + half a cell
    x_lo = max(int(np.floor((min(px, qx) - ox) / res - R)), 0)
    x_hi = min(int(np.ceil((max(px, qx) - ox) / res + R)), grid.width - 1)
    y_lo = max(int(np.floor((min(py, qy) - oy) / res - R)), 0)
    y_hi = min(int(np.ceil((max(py, qy) - oy) / res + R)), grid.height - 1)
    if x_lo > x_hi or y_lo > y_hi:
        return out
    cy, cx = np.nonzero(grid.occupancy[y_lo:y_hi + 1, x_lo:x_hi + 1])
    if not len(cx):
        return out
    d = segment_box_distance(px, py, qx, qy, (cx + x_lo) * res + ox, (cy + y_lo) * res + oy, res / 2)
    return float(min(out, d.min()))


def canonical_segments(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Swap the ends of each segment so that the lexicographically smaller point comes first."""
    swap = (p[:, 0] > q[:, 0]) | ((p[:, 0] == q[:, 0]) & (p[:, 1] > q[:, 1]))
    if not swap.any():
        return p, q
    p2, q2 = p.copy(), q.copy()
    p2[swap], q2[swap] = q[swap], p[swap]
    return p2, q2


def segment_clearance(grid: GridMap, p, q, reach: float = 3.0) -> float:
    return float(segments_clearance(grid, np.asarray(p), np.asarray(q), reach)[0])


def segment_is_free(grid: GridMap, p, q, radius: float) -> bool:
    """True when segment p-q stays at least `radius` from every occupied square and the border."""
    return segment_clearance(grid, p, q, reach=radius + grid.resolution) >= radius


def polyline_clearance(grid: GridMap, points: np.ndarray, reach: float = 3.0) -> float:
    """Smallest exact clearance along a polyline (a single point is treated as a point), capped at
    `reach`: in the kernels of :mod:`geometry_kernel` (the same floats) unless ``SOADWA_REFERENCE=1``."""
    from soadwa_cli.accel import numba_available

    pts = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    if numba_available():
        from soadwa_cli.grids import geometry_kernel as k

        raw = (np.ascontiguousarray(grid.occupancy).ravel(), grid.width, grid.height, float(grid.resolution),
               float(grid.origin[0]), float(grid.origin[1]), np.array(grid.bounds, dtype=float))
        if len(pts) == 1:
            return float(k.point_clearance(*raw, pts, float(reach))[0])
        return float(k.segments_clearance(*raw, np.ascontiguousarray(pts[:-1]), np.ascontiguousarray(pts[1:]),
                                          float(reach)).min())
    if len(pts) == 1:
        return float(point_clearance(grid, pts, reach)[0])
    return float(segments_clearance(grid, pts[:-1], pts[1:], reach).min())
