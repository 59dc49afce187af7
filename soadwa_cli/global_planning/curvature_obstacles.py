"""The curvature smoother's obstacle distance (:mod:`curvature_problem`'s clearance penalty).

:class:`ObstacleFinder`: the exact distance d from points to the nearest occupied square or the
map border (four walls), capped at `reach`, and the unit vector pointing away from that nearest
obstacle point, which is the penalty's Jacobian dd/dC. Two branches: a window of W x W cells
per point (``__call__``), and the three cells towards the nearest cell corner when `reach` is
below half a cell (``_near_corner``); ``distance`` gives the distance alone.
``curvature_kernel.state`` repeats both branches per point (its :meth:`ObstacleFinder.kernel_args`).
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.grids.grid import GridMap


class ObstacleFinder:
    """Exact distance from points to the nearest occupied square or the border, capped at
    `reach`, and the unit vector pointing away from that nearest obstacle point.

    A square within `reach` of a point lies in the W x W cells from ceil(u - 1/2 - R) on along each
    axis (u the point's coordinate in cells, R = reach / cell, W = floor(2 R + 1) + 1: 2 x 2 cells
    for the 1 m maps' 0.32 m). The occupancy is padded once (free outside: the border is measured
    as four walls), so each query is one gather of those cells per point."""

    def __init__(self, grid: GridMap, reach: float):
        self.grid, self.reach = grid, reach
        self.res, (self.ox, self.oy) = grid.resolution, grid.origin
        R = reach / self.res + 1e-9
        self.R = R
        W = int(np.floor(2 * R + 1)) + 1
        self.pad = W + 2
        self.occ = np.pad(grid.occupancy, self.pad, constant_values=False)
        self.width = self.occ.shape[1]
        off = np.arange(W)
        self.wx, self.wy = (a.ravel() for a in np.meshgrid(off, off))
        self.win = self.wy * self.width + self.wx
        self.flat = self.occ.ravel()
        self.bounds = grid.bounds
        self.normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])

    def kernel_args(self) -> tuple:
        """The finder's parameters as :func:`curvature_kernel.state` takes them."""
        xmin, xmax, ymin, ymax = self.bounds
        W = self.pad - 2
        return (self.flat, int(self.width), int(self.pad), int(self.pad - 2), int(self.grid.width),
                int(self.grid.height), float(self.res), float(self.ox), float(self.oy), float(self.R), int(W),
                float(self.reach), float(xmin), float(xmax), float(ymin), float(ymax))

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if self.R < 0.5:
            return self._near_corner(pts)
        xmin, xmax, ymin, ymax = self.bounds
        walls = np.stack([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]], axis=1)
        wall = np.argmin(walls, axis=1)
        dist = np.minimum(np.maximum(walls[np.arange(len(pts)), wall], 0.0), self.reach)
        normal = self.normals[wall]
        g = self.grid
        u = (pts[:, 0] - self.ox) / self.res
        v = (pts[:, 1] - self.oy) / self.res
        lim = self.pad - 2
        cx0 = np.clip(np.ceil(u - 0.5 - self.R).astype(np.int64), -lim, g.width - 1)
        cy0 = np.clip(np.ceil(v - 0.5 - self.R).astype(np.int64), -lim, g.height - 1)
        occ = self.flat.take(((cy0 + self.pad) * self.width + cx0 + self.pad)[:, None] + self.win[None, :])
        hit = np.flatnonzero(occ.any(axis=1))
        if not len(hit):
            return dist, normal
        occ, p = occ[hit], pts[hit]
        sx = (cx0[hit, None] + self.wx[None, :]) * self.res + self.ox  # square centres
        sy = (cy0[hit, None] + self.wy[None, :]) * self.res + self.oy
        half = self.res / 2
        dx = p[:, 0, None] - np.clip(p[:, 0, None], sx - half, sx + half)  # from each square's nearest point
        dy = p[:, 1, None] - np.clip(p[:, 1, None], sy - half, sy + half)
        d = np.where(occ, np.hypot(dx, dy), np.inf)
        j = np.argmin(d, axis=1)
        sub = np.arange(len(hit))
        dj = d[sub, j]
        closer = dj < dist[hit]
        ddx, ddy = dx[sub, j], dy[sub, j]
        inside = dj <= 1e-12  # inside a square: push away from its centre
        ddx = np.where(inside, p[:, 0] - sx[sub, j], ddx)
        ddy = np.where(inside, p[:, 1] - sy[sub, j], ddy)
        norm = np.maximum(np.hypot(ddx, ddy), 1e-12)
        rows = hit[closer]
        normal[rows, 0] = (ddx / norm)[closer]
        normal[rows, 1] = (ddy / norm)[closer]
        dist[rows] = dj[closer]
        return dist, normal


def _near_corner_impl(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The finder when `reach` is less than half a cell: a point at offset (fx, fy) from the centre
    of its cell can only be within reach of the squares of the three cells towards its nearest
    cell corner (sx, sy) = the signs of the offset: across the x edge at h - |fx|, across the y
    edge at h - |fy|, and the diagonal one at the corner, hypot of both (h = half a cell)."""
    xmin, xmax, ymin, ymax = self.bounds
    x, y = pts[:, 0], pts[:, 1]
    walls = np.stack([x - xmin, xmax - x, y - ymin, ymax - y], axis=1)
    wall = np.argmin(walls, axis=1)
    dist = np.minimum(np.maximum(walls[np.arange(len(pts)), wall], 0.0), self.reach)
    normal = self.normals[wall]
    res, h, g = self.res, self.res / 2, self.grid
    lim = self.pad - 2
    u = (x - self.ox) / res
    v = (y - self.oy) / res
    cx = np.clip(np.floor(u + 0.5).astype(np.int64), -lim, g.width + lim - 1)
    cy = np.clip(np.floor(v + 0.5).astype(np.int64), -lim, g.height + lim - 1)
    fx, fy = (u - cx) * res, (v - cy) * res
    sx = np.where(fx < 0, -1, 1)
    sy = np.where(fy < 0, -1, 1)
    base = (cy + self.pad) * self.width + cx + self.pad
    flat = self.flat
    own = flat[base]
    ox_, oy_, od = flat[base + sx], flat[base + sy * self.width], flat[base + sy * self.width + sx]
    ex, ey = h - np.abs(fx), h - np.abs(fy)
    inf = np.inf
    d_x = np.where(ox_, ex, inf)
    d_y = np.where(oy_, ey, inf)
    d_d = np.where(od, np.hypot(ex, ey), inf)
    d = np.minimum(np.minimum(d_x, d_y), d_d)
    d = np.where(own, 0.0, d)
    closer = np.flatnonzero(d < dist)
    if len(closer):
        k = closer
        nx_ = np.where(own[k], fx[k], np.where(d[k] == d_x[k], -sx[k] * 1.0, np.where(d[k] == d_y[k], 0.0, -sx[k] * ex[k])))
        ny_ = np.where(own[k], fy[k], np.where(d[k] == d_x[k], 0.0, np.where(d[k] == d_y[k], -sy[k] * 1.0, -sy[k] * ey[k])))
        norm = np.hypot(nx_, ny_)
        bad = norm <= 1e-12
        nx_ = np.where(bad, 1.0, nx_ / np.where(bad, 1.0, norm))
        ny_ = np.where(bad, 0.0, ny_ / np.where(bad, 1.0, norm))
        normal[k, 0] = nx_
        normal[k, 1] = ny_
        dist[k] = d[k]
    return dist, normal


def _distance_impl(self, pts: np.ndarray) -> np.ndarray:
    """Only the distance (the same value as the first result of the call)."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    xmin, xmax, ymin, ymax = self.bounds
    x, y = pts[:, 0], pts[:, 1]
    dist = np.minimum(np.minimum(np.minimum(x - xmin, xmax - x), np.minimum(y - ymin, ymax - y)), self.reach)
    dist = np.maximum(dist, 0.0)
    g = self.grid
    lim = self.pad - 2
    cx0 = np.clip(np.ceil((x - self.ox) / self.res - 0.5 - self.R).astype(np.int64), -lim, g.width - 1)
    cy0 = np.clip(np.ceil((y - self.oy) / self.res - 0.5 - self.R).astype(np.int64), -lim, g.height - 1)
    occ = self.flat.take(((cy0 + self.pad) * self.width + cx0 + self.pad)[:, None] + self.win[None, :])
    half = self.res / 2
    dx = np.maximum(np.abs(x[:, None] - ((cx0[:, None] + self.wx) * self.res + self.ox)) - half, 0.0)
    dy = np.maximum(np.abs(y[:, None] - ((cy0[:, None] + self.wy) * self.res + self.oy)) - half, 0.0)
    d = np.where(occ, np.hypot(dx, dy), np.inf).min(axis=1)
    return np.minimum(dist, d)


ObstacleFinder._near_corner = _near_corner_impl
ObstacleFinder.distance = _distance_impl


def nearest_obstacle(grid: GridMap, points: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact distance to the nearest occupied square or the border (capped at `reach`) and the unit
    vector pointing away from that nearest obstacle point (:class:`ObstacleFinder`)."""
    return ObstacleFinder(grid, reach)(points)
