"""Slow, obviously correct reference implementations of the planners' geometry, for the tests.

* Clearance: every occupied square of the map against every point / segment, with the same
  elementwise distance kernels as :mod:`soadwa_cli.grids.geometry` (so the floats are the same).
* Pruning: the article's passes and the shortest-subsequence DP over all O(n^2) node pairs, each
  pair decided by the brute-force exact segment test.
* Smoothing: the corner-hugging loop re-evaluating the whole curve and its brute-force clearance
  after every insertion.

The fast implementations must return exactly what these return.
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.global_planning import bspline
from soadwa_cli.grids import geometry
from soadwa_cli.grids.grid import GridMap


def _occupied_centres(grid: GridMap) -> tuple[np.ndarray, np.ndarray]:
    ys, xs = np.nonzero(grid.occupancy)
    return xs * grid.resolution + grid.origin[0], ys * grid.resolution + grid.origin[1]


def point_clearance(grid: GridMap, points: np.ndarray, reach: float = 3.0) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.minimum(geometry.border_distance(grid, p), reach)
    cx, cy = _occupied_centres(grid)
    for s in range(0, len(p), 512):
        q = p[s:s + 512]
        if len(cx):
            d = geometry.box_distance(q[:, None, 0], q[:, None, 1], cx[None], cy[None], grid.resolution / 2)
            out[s:s + 512] = np.minimum(out[s:s + 512], d.min(axis=1))
    return out


def segments_clearance(grid: GridMap, starts: np.ndarray, ends: np.ndarray, reach: float = 3.0) -> np.ndarray:
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    q = np.asarray(ends, dtype=float).reshape(-1, 2)
    p, q = geometry.canonical_segments(p, q)
    out = np.minimum(np.minimum(geometry.border_distance(grid, p), geometry.border_distance(grid, q)), reach)
    cx, cy = _occupied_centres(grid)
    if not len(cx):
        return out
    for s in range(0, len(p), 128):
        a, b = p[s:s + 128], q[s:s + 128]
        d = geometry.segment_box_distance(a[:, None, 0], a[:, None, 1], b[:, None, 0], b[:, None, 1],
                                          cx[None], cy[None], grid.resolution / 2)
        out[s:s + 128] = np.minimum(out[s:s + 128], d.min(axis=1))
    return out


# ----------------------------------------------------------------------------- pruning

def _visible(grid: GridMap, radius: float, origin: np.ndarray, targets: np.ndarray) -> np.ndarray:
    targets = np.asarray(targets, dtype=float).reshape(-1, 2)
    starts = np.broadcast_to(origin, targets.shape)
    return segments_clearance(grid, starts, targets, reach=radius + grid.resolution) >= radius


def prune_path(grid: GridMap, points: np.ndarray, radius: float, method: str = "shortest") -> np.ndarray:
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) <= 2:
        return pts.copy()
    from soadwa_cli.global_planning.path_runs import straight_runs

    run_start, run_end = straight_runs(pts)  # nodes of one straight run are joined
    if method == "two_pass":
        keep = [0]
        last = len(pts) - 1
        while keep[-1] < last:
            anchor = keep[-1]
            seen = _visible(grid, radius, pts[anchor], pts[anchor + 1:])
            seen[:run_end[anchor] - anchor] = True
            keep.append(anchor + 1 + int(np.nonzero(seen)[0][-1]))
        out = [keep[-1]]
        j = len(keep) - 1
        while j > 0:
            seen = _visible(grid, radius, pts[keep[j]], pts[keep[:j]])
            seen[j - 1] = True
            seen[np.array(keep[:j]) >= run_start[keep[j]]] = True
            i = int(np.nonzero(seen)[0][0])
            out.append(keep[i])
            j = i
        return pts[out[::-1]]
    n = len(pts)
    length = np.full(n, np.inf)
    length[0] = 0.0
    parent = np.zeros(n, dtype=int)
    for j in range(1, n):
        seen = _visible(grid, radius, pts[j], pts[:j])
        seen[run_start[j]:] = True
        i = np.nonzero(seen)[0]
        cost = length[i] + np.hypot(*(pts[i] - pts[j]).T)
        k = int(np.argmin(cost))
        length[j], parent[j] = cost[k], i[k]
    keep = [n - 1]
    while keep[-1] != 0:
        keep.append(int(parent[keep[-1]]))
    keep = keep[::-1]
    merged = [keep[0]]  # key points inside one straight run between their neighbours are dropped
    for s in range(1, len(keep) - 1):
        if not all(run_start[k] <= merged[-1] for k in keep[s:s + 2]):
            merged.append(keep[s])
    return pts[merged + [keep[-1]]]


# ----------------------------------------------------------------------------- smoothing

def curve_clearance(grid: GridMap, curve: np.ndarray, radius: float) -> np.ndarray:
    reach = radius + grid.resolution
    ends = point_clearance(grid, curve, reach=reach)
    seg_len = np.hypot(*np.diff(curve, axis=0).T)
    lower = (ends[:-1] + ends[1:] - seg_len) / 2
    clear = np.minimum(ends[:-1], ends[1:])
    doubtful = np.nonzero(lower < radius)[0]
    if len(doubtful):
        clear[doubtful] = segments_clearance(grid, curve[doubtful], curve[doubtful + 1], reach=reach)
    return clear


def smooth_path(grid: GridMap, key_points: np.ndarray, radius: float, step: float = 0.01,
                insert_fraction: float = 0.5, shrink: float = 0.7, max_insertions: int | None = None):
    keys = bspline.ensure_min_points(np.asarray(key_points, dtype=float))
    budget = (max(bspline.MIN_INSERTIONS, bspline.INSERTIONS_PER_KEY * len(keys)) if max_insertions is None
              else max_insertions)
    hug = np.full(len(keys), np.nan)
    insertions = 0
    while True:
        P, used_in, used_out = bspline.hug_polygon(keys, hug)
        curve = bspline.evaluate(P, step)
        clear = curve_clearance(grid, curve, radius)
        bad = np.nonzero(clear < radius)[0]
        if len(bad) == 0:
            return bspline.SmoothingStatus.SMOOTHED, P, curve, insertions, float(clear.min())
        if insertions >= budget or len(keys) < 3:
            return bspline.SmoothingStatus.FAILED, P, curve, insertions, float(clear.min())
        hit = curve[bad[int(np.argmin(clear[bad]))]]
        leg, foot, along = bspline.nearest_leg(keys, hit)
        if min(along, 1.0 - along) * np.hypot(*(keys[leg + 1] - keys[leg])) > bspline.CORNER_REACH_M:
            keys = np.vstack([keys[:leg + 1], foot, keys[leg + 1:]])
            hug = np.insert(hug, leg + 1, np.nan)
            insertions += 1
            continue
        interior = np.arange(1, len(keys) - 1)
        by_distance = interior[np.argsort(np.hypot(*(keys[interior] - hit).T), kind="stable")]
        used = np.fmax(used_in, used_out)
        open_corners = [int(c) for c in by_distance if np.isnan(used[c]) or used[c] > bspline.MIN_HUG_M]
        if not open_corners:
            return bspline.SmoothingStatus.FAILED, P, curve, insertions, float(clear.min())
        corner = open_corners[0]
        if np.isnan(used[corner]):
            legs = np.hypot(*(keys[[corner - 1, corner + 1]] - keys[corner]).T)
            hug[corner] = insert_fraction * float(legs.min())
        else:
            hug[corner] = shrink * float(used[corner])
        insertions += 1
