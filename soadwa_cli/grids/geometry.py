"""Exact clearance between points / segments and the occupied squares of a grid.

A segment is free for a disc robot of radius r when it never comes closer than r to any
occupied cell's square or to the map border. The distance between a segment and a square is
exact: zero when they intersect (slab test), otherwise the smallest of the two end point to
square distances and the four square corner to segment distances (the closest pair of two
disjoint convex polygons always involves a vertex of one of them).
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.grids.grid import GridMap


def _boxes_near(grid: GridMap, lo: np.ndarray, hi: np.ndarray, margin: float) -> np.ndarray:
    """Centres (B, 2) of occupied cells whose square lies within `margin` of the box [lo, hi]."""
    res = grid.resolution
    ox, oy = grid.origin
    x0 = max(int(np.floor((lo[0] - margin - ox) / res)), 0)
    x1 = min(int(np.ceil((hi[0] + margin - ox) / res)), grid.width - 1)
    y0 = max(int(np.floor((lo[1] - margin - oy) / res)), 0)
    y1 = min(int(np.ceil((hi[1] + margin - oy) / res)), grid.height - 1)
    if x1 < x0 or y1 < y0:
        return np.empty((0, 2))
    ys, xs = np.nonzero(grid.occupancy[y0:y1 + 1, x0:x1 + 1])
    return np.column_stack([(xs + x0) * res + ox, (ys + y0) * res + oy])


def _point_box_distance(points: np.ndarray, centres: np.ndarray, half: float) -> np.ndarray:
    """(P, B) distances from points to axis-aligned squares."""
    dx = np.maximum(np.abs(points[:, None, 0] - centres[None, :, 0]) - half, 0.0)
    dy = np.maximum(np.abs(points[:, None, 1] - centres[None, :, 1]) - half, 0.0)
    return np.hypot(dx, dy)


def _border_distance(grid: GridMap, points: np.ndarray) -> np.ndarray:
    xmin, xmax, ymin, ymax = grid.bounds
    d = np.minimum.reduce([points[:, 0] - xmin, xmax - points[:, 0], points[:, 1] - ymin, ymax - points[:, 1]])
    return np.maximum(d, 0.0)  # outside the map counts as touching the wall


def point_clearance(grid: GridMap, points: np.ndarray, reach: float = 3.0) -> np.ndarray:
    """Exact distance from each point to the nearest occupied square or the border, capped at `reach`."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.minimum(_border_distance(grid, points), reach)
    boxes = _boxes_near(grid, points.min(axis=0), points.max(axis=0), reach)
    if len(boxes):
        out = np.minimum(out, _point_box_distance(points, boxes, grid.resolution / 2).min(axis=1))
    return out


def segments_clearance(grid: GridMap, starts: np.ndarray, ends: np.ndarray, reach: float = 3.0) -> np.ndarray:
    """Exact distance from each segment starts[i]-ends[i] to the occupied squares and the border.

    Distances beyond `reach` are reported as `reach` (only nearby squares are examined).
    """
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    q = np.asarray(ends, dtype=float).reshape(-1, 2)
    border = np.minimum(_border_distance(grid, p), _border_distance(grid, q))  # border distance is convex
    out = np.minimum(border, reach)
    boxes = _boxes_near(grid, np.minimum(p, q).min(axis=0), np.maximum(p, q).max(axis=0), reach)
    if len(boxes) == 0:
        return out
    half = grid.resolution / 2
    # Process in chunks to bound memory on long polylines.
    for s in range(0, len(p), 256):
        ps, qs = p[s:s + 256], q[s:s + 256]
        d = np.minimum(_point_box_distance(ps, boxes, half), _point_box_distance(qs, boxes, half))
        seg = qs - ps
        seg_len2 = np.maximum((seg ** 2).sum(axis=1), 1e-18)
        for cx, cy in ((-half, -half), (-half, half), (half, -half), (half, half)):
            corner = boxes + np.array([cx, cy])
            rel = corner[None, :, :] - ps[:, None, :]
            t = np.clip((rel * seg[:, None, :]).sum(axis=2) / seg_len2[:, None], 0.0, 1.0)
            closest = ps[:, None, :] + t[..., None] * seg[:, None, :]
            d = np.minimum(d, np.hypot(*(corner[None] - closest).transpose(2, 0, 1)))
        d[_segments_hit_boxes(ps, qs, boxes, half)] = 0.0
        out[s:s + 256] = np.minimum(out[s:s + 256], d.min(axis=1))
    return out


def _segments_hit_boxes(p: np.ndarray, q: np.ndarray, centres: np.ndarray, half: float) -> np.ndarray:
    """(P, B) bool: does segment i intersect square j? (Liang-Barsky slab test.)"""
    t_lo = np.zeros((len(p), len(centres)))
    t_hi = np.ones((len(p), len(centres)))
    for axis in (0, 1):
        d = (q[:, axis] - p[:, axis])[:, None]
        lo = centres[None, :, axis] - half - p[:, axis][:, None]
        hi = centres[None, :, axis] + half - p[:, axis][:, None]
        parallel = np.abs(d) < 1e-15
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(parallel, -np.inf, lo / d)
            b = np.where(parallel, np.inf, hi / d)
        outside = parallel & ((lo > 0) | (hi < 0))
        t_lo = np.maximum(t_lo, np.minimum(a, b))
        t_hi = np.minimum(t_hi, np.maximum(a, b))
        t_hi = np.where(outside, -1.0, t_hi)
    return t_lo <= t_hi


def segment_clearance(grid: GridMap, p, q, reach: float = 3.0) -> float:
    return float(segments_clearance(grid, np.asarray(p), np.asarray(q), reach)[0])


def segment_is_free(grid: GridMap, p, q, radius: float) -> bool:
    """True when segment p-q stays at least `radius` from every occupied square and the border."""
    return segment_clearance(grid, p, q, reach=radius + grid.resolution) >= radius


def polyline_clearance(grid: GridMap, points: np.ndarray, reach: float = 3.0) -> float:
    """Smallest exact clearance along a polyline (a single point is treated as a point)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) == 1:
        return float(point_clearance(grid, pts, reach)[0])
    return float(segments_clearance(grid, pts[:-1], pts[1:], reach).min())
