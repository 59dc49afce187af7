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

With a cost grid (``costs``, clearance-aware planning), every method also asks the cost condition
of :mod:`cost_sight` of a pair it would join by a test (not of the nodes of one straight run,
joined as the path itself): the segment passes no cell of higher cost than the highest cost of
the A* path's cells between the two nodes. Line of sight then means "sees, and does not cut into
higher cost". Without costs, the pruning is what it was.

Which pairs see each other, for ``two_pass`` and ``shortest``, comes from the visibility graph
(:class:`~soadwa_cli.global_planning.visibility.VisibilityGraph`: shadow sectors prove pairs
blocked, clearance discs prove them visible, the rest get the exact test); the straight runs from
:mod:`path_runs`.
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.accel import PLANNING_MIN_CELLS, use_compiled
from soadwa_cli.global_planning.cost_sight import path_costs, shortcut_allowed
from soadwa_cli.global_planning.path_runs import merge_runs, straight_runs, turning_points
from soadwa_cli.global_planning.visibility import VisibilityGraph, _occupied
from soadwa_cli.grids.geometry import _ranks, segments_clearance
from soadwa_cli.grids.grid import GridMap

PRUNING_METHODS = ("shortest", "two_pass", "turning_reconnect")
COMPILED_PRUNING = ("shortest", "two_pass", "turning_reconnect")  # methods with numba kernels (pruning_kernel.py)
RAY_DIRECTIONS = 256  # thin rays per node of the compiled line of sight (pruning_kernel.prune_two_pass, ...)


def prune_path(grid: GridMap, points: np.ndarray, radius: float, method: str = "shortest",
               costs: np.ndarray | None = None) -> np.ndarray:
    """Key points (K, 2) of the polyline `points` (N, 2), in world metres.

    ``"two_pass"``: the forward and backward passes above. ``"turning_reconnect"``: turning
    points, then the backward reconnection above. ``"shortest"`` (default): the shortest
    subsequence of the path nodes whose consecutive nodes see each other. It removes every node
    the two passes remove, and no further reconnection can shorten it.

    The kernels of :func:`compiled_keep` answer (unless ``SOADWA_REFERENCE=1``) (the same key
    points, tested); otherwise :func:`prune_path_python`. `costs` (uint8 [y, x], or None): the
    cost condition of the module docstring.
    """
    if method not in PRUNING_METHODS:
        raise ValueError(f"unknown pruning method {method!r}; choose from {PRUNING_METHODS}")
    if method in COMPILED_PRUNING and use_compiled(grid.width * grid.height, PLANNING_MIN_CELLS):
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) <= 2:
            return pts.copy()
        keep = compiled_keep(grid, pts, radius, method, costs)
        if method == "turning_reconnect":  # key points are turning points: nothing to merge
            return pts[keep]
        return pts[merge_runs(keep, straight_runs(pts)[0])]
    return prune_path_python(grid, points, radius, method, costs)


def prune_path_python(grid: GridMap, points: np.ndarray, radius: float, method: str = "shortest",
                      costs: np.ndarray | None = None) -> np.ndarray:
    """:func:`prune_path` by the visibility graph (:class:`VisibilityGraph`): the pure numpy reference."""
    if method not in PRUNING_METHODS:
        raise ValueError(f"unknown pruning method {method!r}; choose from {PRUNING_METHODS}")
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) <= 2:
        return pts.copy()
    along = None if costs is None else path_costs(costs, grid, pts)
    if method == "turning_reconnect":
        turns = turning_points(pts)
        return pts[turns[backward_reconnect(grid, pts[turns], radius, costs, along, turns)]]
    vis = VisibilityGraph(grid, pts, radius)
    if costs is not None:  # the cost condition on every pair it sees
        i, j = vis.pairs
        ok = [shortcut_allowed(costs, grid, pts, along, int(a), int(b)) for a, b in zip(i, j)]
        vis.pairs = vis.pairs[:, np.array(ok, dtype=bool).reshape(-1)]
    if method == "two_pass":
        keep = backward_pass(vis, forward_pass(vis))
    else:
        keep = shortest_subsequence(vis, pts)
    return pts[merge_runs(keep, vis.run_start)]


def compiled_keep(grid: GridMap, points: np.ndarray, radius: float, method: str,
                  costs: np.ndarray | None = None) -> np.ndarray:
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
    if costs is None:
        flat, along = np.zeros(0, np.uint8), np.zeros(len(pts), np.int64)
    else:
        flat, along = np.ascontiguousarray(costs, dtype=np.uint8).ravel(), path_costs(costs, grid, pts)
    if method == "turning_reconnect":
        turns = turning_points(pts)
        return turns[k.prune_turning_reconnect(*raw, np.ascontiguousarray(pts[turns]), float(radius), RAY_DIRECTIONS,
                                               flat, along, turns.astype(np.int64))]

    run_start, run_end = straight_runs(pts)
    fn = k.prune_two_pass if method == "two_pass" else k.prune_shortest
    return fn(*raw, pts, float(radius), RAY_DIRECTIONS, run_start, run_end, flat, along)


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


def backward_reconnect(grid: GridMap, turns: np.ndarray, radius: float, costs: np.ndarray | None = None,
                       along: np.ndarray | None = None, index: np.ndarray | None = None) -> list[int]:
    """Pass 2 of ``turning_reconnect`` over the turning points `turns` (T, 2): from the goal
    back, connect each one to the earliest one it sees by the exact test (the previous one is
    joined by the path). Candidates are tested lazily from the start on, in blocks that double
    (16, 32, ...), so the work follows the pairs tested, never all T^2 of them: a staircase of
    2000 corners on an open 1000 x 1000 map needs one test per key point. With `costs`, a pair
    seen must also pass the cost condition (`along`: the path's cell costs; `index`: the path
    index of each turning point)."""
    out = [len(turns) - 1]
    while out[-1] > 0:
        j = out[-1]
        i, lo, size = j - 1, 0, 16
        while lo < j - 1:
            hi = min(j - 1, lo + size)
            seen = _sees(grid, turns[j], turns[lo:hi], radius)
            if costs is not None:
                for s in np.nonzero(seen)[0]:
                    seen[s] = shortcut_allowed(costs, grid, turns, along, lo + int(s), j, index)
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
