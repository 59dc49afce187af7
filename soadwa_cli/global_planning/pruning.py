"""Redundant-node removal for a grid path (SPEC 3.2).

Line of sight: nodes p and q see each other when the straight segment p-q keeps the clearance r
(robot radius + margin) from every occupied square and the map border, measured exactly
(:func:`soadwa_cli.grids.geometry.segments_clearance` >= r). Nodes of one straight run of the
path (between consecutive turning points, :func:`turning_points`), consecutive nodes included, are
always joined: the segment between them is the path itself, which the planner has already
accepted. Without that rule a node closer than r to an obstacle sees nothing, so on a fine grid
every node of a run along a wall became a key point: A* keeps the robot radius clear, the
pruning radius r adds the safety margin (0.05 m, one cell of a 0.05 m map), and nav2's smoother
world left runs of ~150 such key points along straight walls. Below, "sees" means "is joined
to" in this sense. Key points inside one straight run between their neighbours are dropped
(:func:`merge_runs`: the polyline is the same).

``two_pass`` (forward line of sight, then a backward pass over its key points):

* Pass 1: from the last kept node, the farthest later node that it sees makes the nodes in
  between redundant; it is kept and becomes the next anchor. Start and goal are always kept.
* Pass 2: walk back from the goal; from the current key point, connect to the earliest key
  point that it sees, dropping the key points in between. On the output of pass 1 this never
  changes anything: if key point k_j saw an earlier key point k_i with i < j - 1, then by the
  symmetry of line of sight (and of sharing a run) k_i sees k_j, a node later than k_{i+1},
  whereas pass 1 chose k_{i+1} as the farthest node k_i sees. So pass 2 always steps to
  k_{j-1} and ``two_pass`` is the forward greedy pass alone (kept as it was: the tests check
  that pass 2 changes nothing and compare both with brute force).

``turning_reconnect`` (the other reading of SPEC 3.2, "keep the start, the goal and the nodes
where the path must turn; then walk back from the goal and reconnect turning points"):

* Pass 1: keep the start, the goal and the nodes where the path's direction changes (node k
  with p_k - p_{k-1} and p_{k+1} - p_k not pointing the same way); the nodes of each straight
  run between them are redundant. Nothing is tested here: consecutive turning points are
  joined by the straight run of the path itself.
* Pass 2: walk back from the goal; from the current turning point, connect to the earliest
  (farthest back) turning point that it sees, by the same exact line-of-sight test and radius
  as above, dropping the turning points in between; the previous turning point always counts.
  Unlike pass 2 of ``two_pass`` this does change the result: on a staircase every step is a
  turning point and pass 2 is what cuts across them. It can only join turning points, never a
  node in the middle of a straight run, so it keeps more of the grid path's shape (and length)
  than ``two_pass``. It is the ``article`` profile's pruning: its astar_pruned lengths are the
  closer to the article's Table 3 (scenario1 57.1 m against 55.7 m; two_pass 52.5 m). Its
  candidates are tested lazily (:func:`backward_reconnect`), without the visibility graph; the
  kernel ``pruning_kernel.prune_turning_reconnect`` scans them in the same order with the same
  sampled exact test, after thin rays from the current point have ruled out pairs that cannot be
  seen (the same key points, tested).

Both only ever replace a sub-path by a straight segment between two of its points, so by the
triangle inequality pruning never lengthens the path.

How line of sight is found without testing all O(n^2) node pairs (:class:`VisibilityGraph`); the
answers are those of the exact test on every pair, which the tests check against brute force:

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

from soadwa_cli.accel import PLANNING_MIN_CELLS, use_compiled
from soadwa_cli.grids.geometry import _ranks, point_clearance, segments_clearance
from soadwa_cli.grids.grid import GridMap

PRUNING_METHODS = ("shortest", "two_pass", "turning_reconnect")
COMPILED_PRUNING = ("shortest", "two_pass", "turning_reconnect")  # methods with numba kernels (pruning_kernel.py)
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
RAY_DIRECTIONS = 256  # thin rays per node of the compiled line of sight (pruning_kernel.prune_two_pass, ...)


def prune_path(grid: GridMap, points: np.ndarray, radius: float, method: str = "shortest") -> np.ndarray:
    """Key points (K, 2) of the polyline `points` (N, 2), in world metres.

    ``"two_pass"``: the forward and backward passes above. ``"turning_reconnect"``: turning
    points, then the backward reconnection above. ``"shortest"`` (default): the shortest
    subsequence of the path nodes whose consecutive nodes see each other. It removes every node
    the two passes remove, and no further reconnection can shorten it.

    The kernels of :func:`compiled_keep` answer (unless ``SOADWA_REFERENCE=1``) (the same key
    points, tested); otherwise :func:`prune_path_python`.
    """
    if method not in PRUNING_METHODS:
        raise ValueError(f"unknown pruning method {method!r}; choose from {PRUNING_METHODS}")
    if method in COMPILED_PRUNING and use_compiled(grid.width * grid.height, PLANNING_MIN_CELLS):
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) <= 2:
            return pts.copy()
        keep = compiled_keep(grid, pts, radius, method)
        if method == "turning_reconnect":  # key points are turning points: nothing to merge
            return pts[keep]
        return pts[merge_runs(keep, straight_runs(pts)[0])]
    return prune_path_python(grid, points, radius, method)


def prune_path_python(grid: GridMap, points: np.ndarray, radius: float, method: str = "shortest") -> np.ndarray:
    """:func:`prune_path` by the visibility graph below: the pure numpy reference."""
    if method not in PRUNING_METHODS:
        raise ValueError(f"unknown pruning method {method!r}; choose from {PRUNING_METHODS}")
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) <= 2:
        return pts.copy()
    if method == "turning_reconnect":
        turns = turning_points(pts)
        return pts[turns[backward_reconnect(grid, pts[turns], radius)]]
    vis = VisibilityGraph(grid, pts, radius)
    if method == "two_pass":
        keep = backward_pass(vis, forward_pass(vis))
    else:
        keep = shortest_subsequence(vis, pts)
    return pts[merge_runs(keep, vis.run_start)]


def compiled_keep(grid: GridMap, points: np.ndarray, radius: float, method: str) -> np.ndarray:
    """Indices of the key points, from the numba kernels (:func:`soadwa_cli.global_planning.pruning_kernel.prune_two_pass`,
    ``prune_shortest``, ``prune_turning_reconnect``): the same key points as the reference below,
    by lazy exact tests (raises ImportError without numba). For ``two_pass`` and ``shortest``
    before :func:`merge_runs`; ``turning_reconnect`` needs none."""
    if method not in COMPILED_PRUNING:
        raise ValueError(f"no pruning kernel for {method!r}; kernels: {COMPILED_PRUNING}")
    pts = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    if len(pts) <= 2:
        return np.arange(len(pts))
    from soadwa_cli.global_planning import pruning_kernel as k

    raw = (np.ascontiguousarray(grid.occupancy).ravel(), grid.width, grid.height, float(grid.resolution),
           float(grid.origin[0]), float(grid.origin[1]), np.array(grid.bounds, dtype=float))
    if method == "turning_reconnect":
        turns = turning_points(pts)
        return turns[k.prune_turning_reconnect(*raw, np.ascontiguousarray(pts[turns]), float(radius), RAY_DIRECTIONS)]

    run_start, run_end = straight_runs(pts)
    fn = k.prune_two_pass if method == "two_pass" else k.prune_shortest
    return fn(*raw, pts, float(radius), RAY_DIRECTIONS, run_start, run_end)


def shortest_subsequence(vis: "VisibilityGraph", pts: np.ndarray) -> list[int]:
    n = len(pts)
    length = np.full(n, np.inf)
    length[0] = 0.0
    parent = np.zeros(n, dtype=int)
    lower = vis.lower_neighbours()
    for j in range(1, n):
        i = lower[j]  # ascending, j - 1 included
        cost = length[i] + np.hypot(*(pts[i] - pts[j]).T)
        k = int(np.argmin(cost))  # ties: the earliest node, i.e. the longest shortcut
        length[j], parent[j] = cost[k], i[k]
    keep = [n - 1]
    while keep[-1] != 0:
        keep.append(int(parent[keep[-1]]))
    return keep[::-1]


def forward_pass(vis: "VisibilityGraph") -> list[int]:
    """From each kept node jump to the farthest later node it sees (the next node always counts)."""
    far = vis.farthest_upper()
    keep = [0]
    last = vis.n - 1
    while keep[-1] < last:
        keep.append(int(far[keep[-1]]))
    return keep


def backward_pass(vis: "VisibilityGraph", keep: list[int]) -> list[int]:
    """From the goal back: connect each key point to the earliest key point it sees."""
    position = np.full(vis.n, -1)
    position[keep] = np.arange(len(keep))
    lower = vis.lower_neighbours()
    out = [keep[-1]]
    j = len(keep) - 1
    while j > 0:
        pos = position[lower[keep[j]]]
        pos = pos[(pos >= 0) & (pos < j)]
        i = int(pos.min()) if len(pos) else j - 1
        i = min(i, j - 1)  # the previous key point is joined by pass 1
        out.append(keep[i])
        j = i
    return out[::-1]


def turning_points(pts: np.ndarray) -> np.ndarray:
    """Indices of the start, the goal and the nodes where the polyline's direction changes
    (pass 1 of ``turning_reconnect``). A node turns unless the step into it and the step out of
    it point the same way (cross product 0 and dot product > 0, to 1e-9 of |a| |b|); a repeated
    node (a zero step) counts as a turn, so nothing is dropped on a step of unknown direction."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(pts) <= 2:
        return np.arange(len(pts))
    a = pts[1:-1] - pts[:-2]
    b = pts[2:] - pts[1:-1]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    scale = np.hypot(a[:, 0], a[:, 1]) * np.hypot(b[:, 0], b[:, 1])
    straight = (np.abs(cross) <= 1e-9 * scale) & (dot > 1e-9 * scale)
    return np.r_[0, 1 + np.nonzero(~straight)[0], len(pts) - 1]


def straight_runs(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every node k: the turning point that starts its straight run (the largest turning
    index < k; 0 for k = 0) and the one that ends it (the smallest turning index > k; n - 1 for
    the goal). Nodes i < j are on one run iff i >= run_start[j], iff j <= run_end[i]."""
    n = len(pts)
    turns = turning_points(pts)
    k = np.arange(n)
    run_start = turns[np.maximum(np.searchsorted(turns, k, side="left") - 1, 0)]
    run_end = turns[np.minimum(np.searchsorted(turns, k, side="right"), len(turns) - 1)]
    return run_start.astype(np.int64), run_end.astype(np.int64)


def merge_runs(keep, run_start: np.ndarray) -> np.ndarray:
    """Drop key points that lie inside one straight run of the path between their neighbours
    (the polyline is the same). The dynamic programme of ``shortest`` otherwise keeps some: the
    cost of going on along a run through an intermediate node differs from the direct one by
    rounding only, and the last bit decides. Nothing changes for the other methods."""
    keep = np.asarray(keep, dtype=np.int64)
    out = [int(keep[0])]
    for s in range(1, len(keep) - 1):
        if run_start[keep[s + 1]] > out[-1]:  # the next key point is not on the run of the last one kept
            out.append(int(keep[s]))
    if len(keep) > 1:
        out.append(int(keep[-1]))
    return np.array(out, dtype=np.int64)


def backward_reconnect(grid: GridMap, turns: np.ndarray, radius: float) -> list[int]:
    """Pass 2 of ``turning_reconnect`` over the turning points `turns` (T, 2): from the goal
    back, connect each one to the earliest one it sees by the exact test (the previous one is
    joined by the path). Candidates are tested lazily from the start on, in blocks that double
    (16, 32, ...), so the work follows the pairs tested, never all T^2 of them: a staircase of
    2000 corners on an open 1000 x 1000 map needs one test per key point."""
    out = [len(turns) - 1]
    while out[-1] > 0:
        j = out[-1]
        i, lo, size = j - 1, 0, 16
        while lo < j - 1:
            hi = min(j - 1, lo + size)
            seen = _sees(grid, turns[j], turns[lo:hi], radius)
            if seen.any():
                i = lo + int(np.argmax(seen))  # the first seen is the farthest back
                break
            lo, size = hi, min(2 * size, 512)
        out.append(i)
    return out[::-1]


def _sees(grid: GridMap, p: np.ndarray, qs: np.ndarray, radius: float) -> np.ndarray:
    """Exact line of sight p-q for each q: a sample of the segment (one per cell length) inside
    an occupied square proves it blocked; the rest get ``segments_clearance >= radius``."""
    d = qs - p
    count = np.maximum(np.ceil(np.hypot(d[:, 0], d[:, 1]) / grid.resolution).astype(np.int64), 1)
    seg = np.repeat(np.arange(len(qs)), count)
    t = (_ranks(count) + 0.5) / count[seg]
    cx = np.floor((p[0] + t * d[seg, 0] - grid.origin[0]) / grid.resolution + 0.5).astype(np.int64)
    cy = np.floor((p[1] + t * d[seg, 1] - grid.origin[1]) / grid.resolution + 0.5).astype(np.int64)
    blocked = np.zeros(len(qs), dtype=bool)
    blocked[seg[_occupied(grid, cx, cy)]] = True
    seen = np.zeros(len(qs), dtype=bool)
    test = np.nonzero(~blocked)[0]
    if len(test):
        seen[test] = segments_clearance(grid, np.repeat(p[None, :], len(test), axis=0), qs[test],
                                        reach=radius) >= radius
    return seen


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
