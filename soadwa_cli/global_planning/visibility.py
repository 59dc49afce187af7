"""Line of sight between the nodes of a grid path without testing all O(n^2) pairs: the
visibility graph of path pruning (:mod:`pruning`), from shadow sectors and clearance discs.

Nodes p and q see each other when the straight segment p-q keeps the clearance r from every
occupied square and the map border, measured exactly (``segments_clearance >= r``), or lie on
one straight run of the path (:mod:`path_runs`). :class:`VisibilityGraph` finds all such pairs;
the answers are those of the exact test on every pair, which the tests check against brute force:

* Shadows prove pairs blocked. Every occupied square o, grown by r, contains the open disc of
  radius rho = half a cell + r about its centre c. From a node p at distance delta from c, every
  ray whose direction lies within asin(rho / delta) of the direction to c enters that disc no
  later than distance delta, so p sees no point in that direction at distance >= delta. The
  directions around p are split into ``BINS`` sectors; each sector that lies wholly inside some
  disc's cone gets the smallest such delta as its depth. A pair p, q is a candidate only if |p q|
  is less than the depth of q's sector seen from p and of p's sector seen from q. Squares are
  taken from a window of ``WINDOW0`` cells around the node and, on grids finer than
  ``COARSE_M`` / 2, from a window of blocks of about ``COARSE_M`` that are wholly occupied (the
  map's outside counts as occupied: the border is a wall). A sector that no single disc covers is
  bounded, if it can be, by several: ``SUB_RAYS`` rays across it are marched to the first
  occupied cell (block) each meets, and if the cones of those discs cover the sector, nothing in
  it is seen beyond the farthest of them. A sector still uncovered has unbounded depth.
  The discs are shrunk by 1e-7 cells and depths lengthened by 1e-6 cells, so rounding can only
  make a candidate of a pair, never drop a visible one.
* Clearance discs prove pairs visible. With c_p the exact clearance of node p, every point of p-q
  lies within c_p - r of p or within c_q - r of q when |p q| <= c_p + c_q - 2r (less 1e-9 m for
  rounding), so it keeps r (clearance is 1-Lipschitz).
* The remaining candidates get the exact segment test, in batches.

Candidates come from a k-d tree ball query of radius max depth around nodes whose sectors are all
bounded, and from all pairs of the nodes that have an unbounded sector. The work is therefore
proportional to the nodes that could possibly see each other, not to n^2, on cluttered maps; on
open maps many pairs do see each other and all of them are found (exactly as the O(n^2) reference
would), which is what the dynamic programme needs.
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.global_planning.path_runs import straight_runs
from soadwa_cli.grids.geometry import _ranks, point_clearance, segments_clearance
from soadwa_cli.grids.grid import GridMap

BINS = 64  # direction sectors per node (one bit each of a uint64)
WINDOW0 = 16  # half-width, in cells, of the window of single cells around a node
COARSE_M = 0.4  # on grids finer than half this, wholly occupied blocks of about this side also cast shadows
WINDOW_COARSE = 32  # half-width, in blocks, of the window of those blocks
SUB_RAYS = 8  # rays marched across a sector that no single disc covers
RAY_REACH = 128  # cells: how far those rays are marched
RAY_STEP = 1.0  # cells between the samples of a marched ray (a skipped corner only finds a later cell)
_DISC_SHRINK = 1e-7  # cells
_DEPTH_GROW = 1e-6  # cells
_VISIBLE_SLACK_M = 1e-9


class VisibilityGraph:
    """Which pairs of path nodes see each other (exact answers; see the module docstring)."""

    def __init__(self, grid: GridMap, points: np.ndarray, radius: float):
        self.grid = grid
        self.radius = float(radius)
        self.pts = np.asarray(points, dtype=float).reshape(-1, 2)
        self.n = len(self.pts)
        self.depth = shadow_depths(grid, self.pts, self.radius)
        reach = self.radius + 2 * grid.resolution
        self.clear = point_clearance(grid, self.pts, reach=reach)
        i, j = self._candidate_pairs()
        self.pairs = self._visible(i, j)  # (2, E) visible pairs i < j - 1
        self.run_start, self.run_end = straight_runs(self.pts)
        self._lower: list[np.ndarray] | None = None

    # -- candidates ---------------------------------------------------------------------------
    def _candidate_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Pairs i < j - 1 that no shadow rules out.

        A pair can only be seen if |p_i p_j| is below the depth of p_j's sector around p_i. If
        that sector is bounded, |p_i p_j| <= R_i, the largest bounded depth around p_i (a ball
        query); otherwise p_j lies in an unbounded sector of p_i at a distance beyond R_i (a scan
        of the nodes after i). The two sets are disjoint; each pair is then checked from both ends.
        """
        n = self.n
        finite = np.where(np.isfinite(self.depth), self.depth, 0.0)
        reach = finite.max(axis=1)
        chunks_i, chunks_j = [], []
        from scipy.spatial import cKDTree  # here: it costs a process about 0.3-0.7 s to import

        balls = cKDTree(self.pts).query_ball_point(self.pts, r=reach)
        counts = np.fromiter((len(x) for x in balls), dtype=np.int64, count=n)
        if counts.sum():
            i = np.repeat(np.arange(n), counts)
            j = np.fromiter((k for x in balls for k in x), dtype=np.int64, count=int(counts.sum()))
            keep = j > i + 1
            chunks_i.append(i[keep])
            chunks_j.append(j[keep])
        open_sectors = np.isinf(self.depth)
        scan = np.nonzero(open_sectors.any(axis=1))[0]
        # nodes with an unbounded sector: every later node, in blocks of about a million pairs
        block = max(1, 1_000_000 // max(n, 1))
        for s in range(0, len(scan), block):
            rows = scan[s:s + block]
            i = np.repeat(rows, np.maximum(n - rows - 2, 0))
            j = i + 2 + _ranks(np.maximum(n - rows - 2, 0))
            d = self.pts[j] - self.pts[i]
            far = np.hypot(d[:, 0], d[:, 1]) > reach[i]
            i, j, d = i[far], j[far], d[far]
            sector = direction_bin(np.arctan2(d[:, 1], d[:, 0]))
            hit = open_sectors[i, sector]
            chunks_i.append(i[hit])
            chunks_j.append(j[hit])
        if not chunks_i:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        i = np.concatenate(chunks_i)
        j = np.concatenate(chunks_j)
        ok = self._not_shadowed(i, j) & self._not_shadowed(j, i)
        return i[ok], j[ok]

    def _not_shadowed(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = self.pts[b] - self.pts[a]
        dist = np.hypot(d[:, 0], d[:, 1])
        sector = direction_bin(np.arctan2(d[:, 1], d[:, 0]))
        return dist < self.depth[a, sector]

    # -- exact answers ------------------------------------------------------------------------
    def _visible(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        r = self.radius
        res = self.grid.resolution
        d = self.pts[j] - self.pts[i]
        dist = np.hypot(d[:, 0], d[:, 1])
        seen = dist <= self.clear[i] + self.clear[j] - 2 * r - _VISIBLE_SLACK_M  # proven visible
        test = np.nonzero(~seen)[0]
        # a point of the segment inside an occupied square proves it blocked: probe a few points
        # first (most long blocked segments cross many occupied cells), then one per cell length
        for probes in (8, None):
            if not len(test):
                break
            count = (np.full(len(test), probes) if probes else
                     np.maximum(np.ceil(dist[test] / res).astype(np.int64), 1))
            seg = np.repeat(np.arange(len(test)), count)
            t = (_ranks(count) + 0.5) / count[seg]
            k = test[seg]
            x = self.pts[i[k], 0] + t * d[k, 0]
            y = self.pts[i[k], 1] + t * d[k, 1]
            cx = np.floor((x - self.grid.origin[0]) / res + 0.5).astype(np.int64)
            cy = np.floor((y - self.grid.origin[1]) / res + 0.5).astype(np.int64)
            inside = _occupied(self.grid, cx, cy)
            blocked = np.zeros(len(test), dtype=bool)
            blocked[seg[inside]] = True
            test = test[~blocked]
        # the rest: the exact test (reach = r decides `clearance >= r` exactly like any larger reach),
        # in batches that bound the memory of the stripes of cells examined at once
        cost = np.cumsum((dist[test] / res + 1.0) * (2 * r / res + 3.0))
        start = 0
        while start < len(test):
            base = cost[start - 1] if start else 0.0
            stop = max(int(np.searchsorted(cost, base + 2_000_000, side="right")), start + 1)
            t = test[start:stop]
            seen[t] = segments_clearance(self.grid, self.pts[i[t]], self.pts[j[t]], reach=r) >= r
            start = stop
        return np.vstack([i[seen], j[seen]])

    # -- queries ------------------------------------------------------------------------------
    def lower_neighbours(self) -> list[np.ndarray]:
        """For every node j, the ascending indices i < j that it sees or that lie on its straight
        run (j - 1 included)."""
        if self._lower is None:
            i, j = self.pairs
            order = np.lexsort((i, j))
            i, j = i[order], j[order]
            bounds = np.searchsorted(j, np.arange(self.n + 1))
            self._lower = [np.union1d(i[bounds[k]:bounds[k + 1]], np.arange(self.run_start[k], k)).astype(np.int64)
                           if k else np.zeros(0, np.int64) for k in range(self.n)]
        return self._lower

    def farthest_upper(self) -> np.ndarray:
        """For every node i, the largest j > i that it sees or that lies on its straight run
        (i + 1 at least)."""
        far = self.run_end.copy()
        if self.pairs.shape[1]:
            np.maximum.at(far, self.pairs[0], self.pairs[1])
        return far


def direction_bin(angle: np.ndarray) -> np.ndarray:
    """Sector 0..BINS-1 of directions (radians); sector b is centred on b w, w = 2 pi / BINS, so
    the four axis directions are sector centres."""
    w = 2 * np.pi / BINS
    return np.floor(np.asarray(angle) / w + 0.5).astype(np.int64) % BINS


def _sector_masks(theta: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """uint64 masks of the sectors lying wholly inside the open cones (theta - alpha, theta + alpha)."""
    w = 2 * np.pi / BINS
    b_lo = np.floor((theta - alpha) / w + 0.5).astype(np.int64) + 1
    b_hi = np.ceil((theta + alpha) / w - 0.5).astype(np.int64) - 1
    count = np.clip(b_hi - b_lo + 1, 0, BINS)
    base = np.where(count >= BINS, ~np.uint64(0),
                    (np.uint64(1) << np.minimum(count, BINS - 1).astype(np.uint64)) - np.uint64(1))
    shift = (b_lo % BINS).astype(np.uint64)
    back = ((BINS - shift) % BINS).astype(np.uint64)
    rotated = np.where(shift == 0, base, (base << shift) | (base >> back))
    return np.where(count > 0, rotated, np.uint64(0))


# ring edges of the depth ladder, in cells: a sector first covered by a disc at distance delta gets
# the depth of the smallest edge >= delta
_RING_EDGES = np.unique(np.concatenate([np.arange(1.0, 33.0), np.round(32 * 1.25 ** np.arange(1, 40))]))


def shadow_depths(grid: GridMap, points: np.ndarray, radius: float) -> np.ndarray:
    """(N, BINS) depth of each direction sector around each point: nothing at that distance or
    farther in the sector is seen with clearance `radius` (see the module docstring)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    res = grid.resolution
    rings = np.zeros((n, len(_RING_EDGES)), dtype=np.uint64)
    blind = np.zeros(n, dtype=bool)  # the point itself is closer than `radius`: it sees nothing
    cell = np.floor((pts - np.asarray(grid.origin)) / res + 0.5).astype(np.int64)
    # level 0: single cells around the point's cell, from a table of cones seen from the cell centre
    offset = np.linalg.norm(pts - (cell * res + np.asarray(grid.origin)), axis=1)
    shift = float(offset.max()) + 1e-12 * res if n else 0.0  # rays from the point are these, moved by < shift
    rho = res / 2 + radius - _DISC_SHRINK * res - shift
    off = np.arange(-WINDOW0, WINDOW0 + 1)
    dx, dy = (a.ravel() for a in np.meshgrid(off, off))
    delta = np.hypot(dx, dy) * res
    inside = delta <= rho
    alpha = np.arcsin(np.minimum(rho / np.maximum(delta, 1e-300), 1.0))
    masks = _sector_masks(np.arctan2(dy, dx), np.where(inside, 0.0, alpha))
    ring = np.searchsorted(_RING_EDGES, delta / res * (1 - 1e-12))
    cols = np.nonzero(~inside)[0]
    cols = cols[np.argsort(ring[cols], kind="stable")]  # window cells grouped by ring
    starts = np.nonzero(np.r_[True, np.diff(ring[cols]) != 0])[0]
    ring_of_group = ring[cols[starts]]
    dx_c, dy_c, masks_c = dx[cols], dy[cols], masks[cols]
    inside_cols = np.nonzero(inside)[0]
    for s in range(0, n, 512):
        cs = cell[s:s + 512]
        blind[s:s + 512] |= _occupied(grid, cs[:, 0, None] + dx[None, inside_cols],
                                      cs[:, 1, None] + dy[None, inside_cols]).any(axis=1)
        occ = _occupied(grid, cs[:, 0, None] + dx_c[None, :], cs[:, 1, None] + dy_c[None, :])
        hit = np.where(occ, masks_c[None, :], np.uint64(0))
        rings[s:s + 512, ring_of_group] = np.bitwise_or.reduceat(hit, starts, axis=1)
    # fine grids: coarse blocks of cells that are wholly occupied (their squares are obstacles
    # too) cast the far shadows, with cones computed from each point
    coarse = coarse_grid(grid)
    if coarse is not None:
        cres = coarse.resolution
        cc = np.floor((pts - np.asarray(coarse.origin)) / cres + 0.5).astype(np.int64)
        o = np.arange(-WINDOW_COARSE, WINDOW_COARSE + 1)
        ox, oy = (a.ravel() for a in np.meshgrid(o, o))
        rho_b = cres / 2 + radius - _DISC_SHRINK * res
        for s in range(0, n, 512):
            gx = cc[s:s + 512, 0, None] + ox[None, :]
            gy = cc[s:s + 512, 1, None] + oy[None, :]
            node, slot = np.nonzero(_occupied(coarse, gx, gy))
            if not len(node):
                continue
            cx = coarse.origin[0] + gx[node, slot] * cres
            cy = coarse.origin[1] + gy[node, slot] * cres
            node = node + s
            ddx, ddy = cx - pts[node, 0], cy - pts[node, 1]
            dist = np.hypot(ddx, ddy)
            ins = dist <= rho_b
            blind[node[ins]] = True
            a = np.arcsin(np.minimum(rho_b / np.maximum(dist, 1e-300), 1.0))
            m = _sector_masks(np.arctan2(ddy, ddx), np.where(ins, 0.0, a))
            g = np.minimum(np.searchsorted(_RING_EDGES, dist / res * (1 - 1e-12)), len(_RING_EDGES) - 1)
            np.bitwise_or.at(rings, (node, g), m)
    depth = np.full((n, BINS), np.inf)
    covered = np.zeros(n, dtype=np.uint64)
    bit = np.arange(BINS, dtype=np.uint64)
    for g in np.nonzero(rings.any(axis=0))[0]:
        new = rings[:, g] & ~covered
        rows = np.nonzero(new)[0]
        if len(rows):
            bits = ((new[rows, None] >> bit[None, :]) & np.uint64(1)).astype(bool)
            sub = depth[rows]
            sub[bits] = _RING_EDGES[g] * res * (1 + 1e-12) + _DEPTH_GROW * res
            depth[rows] = sub
            covered |= rings[:, g]
    _bound_open_sectors(grid if coarse is None else coarse, pts, radius, depth, res)
    depth[blind] = 0.0
    return depth


def coarse_grid(grid: GridMap) -> GridMap | None:
    """On grids finer than COARSE_M / 2: blocks of s x s cells (s = ceil(COARSE_M / cell)) that
    are wholly occupied, as a grid of cell s x cell (None on coarser grids). The parts of edge
    blocks beyond the map count as occupied (the border is a wall)."""
    res = grid.resolution
    if res >= COARSE_M / 2:
        return None
    side = int(np.ceil(COARSE_M / res))
    h, w = grid.occupancy.shape
    H, W = -(-h // side), -(-w // side)
    padded = np.ones((H * side, W * side), dtype=bool)
    padded[:h, :w] = grid.occupancy
    full = padded.reshape(H, side, W, side).all(axis=(1, 3))
    origin = (grid.origin[0] + (side - 1) / 2 * res, grid.origin[1] + (side - 1) / 2 * res)
    return GridMap(full, side * res, origin, name="coarse")


def _bound_open_sectors(grid: GridMap, pts: np.ndarray, radius: float, depth: np.ndarray,
                        fine_res: float) -> None:
    """Bound sectors that no single disc of the windows covers by several discs: march SUB_RAYS
    rays across the sector (its two edges included) to the first occupied cell each one meets
    (a sample inside an occupied square, or outside the map), up to RAY_REACH cells. If the
    cones of the discs met cover the whole sector, nothing in it is seen beyond the farthest of
    them. Rays that meet nothing leave the sector unbounded."""
    node, sector = np.nonzero(np.isinf(depth))
    if not len(node):
        return
    res = grid.resolution  # the grid the rays are marched on (coarse blocks on fine grids)
    w = 2 * np.pi / BINS
    frac = np.linspace(-0.5, 0.5, SUB_RAYS)
    theta = (sector[:, None] + frac[None, :]) * w  # (P, K)
    ray_node = np.repeat(node, SUB_RAYS)
    ux, uy = np.cos(theta).ravel(), np.sin(theta).ravel()
    px, py = pts[ray_node, 0], pts[ray_node, 1]
    hit_x = np.full(len(ux), np.nan)
    hit_y = np.full(len(ux), np.nan)
    alive = np.arange(len(ux))
    step = res * RAY_STEP
    chunk = 16
    for first in range(1, int(RAY_REACH / RAY_STEP) + 1, chunk):
        if not len(alive):
            break
        t = (np.arange(first, first + chunk) * step)[None, :]
        x = px[alive, None] + t * ux[alive, None]
        y = py[alive, None] + t * uy[alive, None]
        cx = np.floor((x - grid.origin[0]) / res + 0.5).astype(np.int64)
        cy = np.floor((y - grid.origin[1]) / res + 0.5).astype(np.int64)
        occ = _occupied(grid, cx, cy)
        got = occ.any(axis=1)
        k = occ.argmax(axis=1)[got]
        rows = alive[got]
        hit_x[rows] = cx[got, k] * res + grid.origin[0]  # centre of the occupied cell met
        hit_y[rows] = cy[got, k] * res + grid.origin[1]
        alive = alive[~got]
    hx = hit_x.reshape(-1, SUB_RAYS)
    hy = hit_y.reshape(-1, SUB_RAYS)
    ok = ~np.isnan(hx).any(axis=1)
    if not ok.any():
        return
    node, sector, hx, hy = node[ok], sector[ok], hx[ok], hy[ok]
    rho = res / 2 + radius - _DISC_SHRINK * fine_res
    dx, dy = hx - pts[node, 0, None], hy - pts[node, 1, None]
    delta = np.hypot(dx, dy)
    alpha = np.arcsin(np.minimum(rho / np.maximum(delta, 1e-300), 1.0))
    centre = sector * w
    rel = _wrap(np.arctan2(dy, dx) - centre[:, None])  # cone centres relative to the sector centre
    lo, hi = rel - alpha, rel + alpha
    order = np.argsort(lo, axis=1)
    lo = np.take_along_axis(lo, order, axis=1)
    hi = np.maximum.accumulate(np.take_along_axis(hi, order, axis=1), axis=1)
    # the union of the cones covers [-w/2, w/2] iff it starts before -w/2, has no gap, and ends after w/2
    gapless = (lo[:, 1:] < hi[:, :-1]).all(axis=1)
    covered = (lo[:, 0] < -w / 2) & (hi[:, -1] > w / 2) & gapless & (alpha < np.pi / 2).all(axis=1)
    depth[node[covered], sector[covered]] = delta[covered].max(axis=1) + _DEPTH_GROW * fine_res


def _occupied(grid: GridMap, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """Occupancy of cells (gx, gy); cells outside the map are occupied (the border is a wall)."""
    w, h = grid.width, grid.height
    # as unsigned, a negative index is huge: one comparison per axis tests both bounds
    inside = (gx.astype(np.uint64) < w) & (gy.astype(np.uint64) < h)
    flat = np.where(inside, gy * w + gx, 0)
    return grid.occupancy.ravel().take(flat) | ~inside


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi
