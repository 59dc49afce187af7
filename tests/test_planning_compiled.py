"""The compiled planning kernels (exact clearance, pruning's line of sight, the article's B-spline)
against the numpy references, which the other tests check against brute force: the very same
floats, key points, control points, curves and insertion counts, on many seeded random grids;
and the dispatch rule (the kernels at every size, the references without numba)."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.errors import InputError
from soadwa_cli.global_planning import bspline, path_runs, pruning, visibility
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.grids import geometry
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.random_maps import random_map

numba = pytest.importorskip("numba")
from soadwa_cli.grids import geometry_kernel as K  # noqa: E402

pytestmark = pytest.mark.kernel_contract


def _raw(grid: GridMap):
    return (np.ascontiguousarray(grid.occupancy).ravel(), grid.width, grid.height, float(grid.resolution),
            float(grid.origin[0]), float(grid.origin[1]), np.array(grid.bounds, dtype=float))


def test_compiled_clearance_is_the_reference_float():
    rng = np.random.default_rng(0)
    for _ in range(400):
        w, h = rng.integers(1, 20, size=2)
        res = float(rng.choice([1.0, 0.5, 0.05, 2.0]))
        grid = GridMap(rng.random((h, w)) < rng.uniform(0, 0.6), resolution=res, origin=tuple(rng.uniform(-2, 2, 2)))
        xmin, xmax, ymin, ymax = grid.bounds
        p = rng.uniform([xmin - res, ymin - res], [xmax + res, ymax + res], size=(10, 2))
        kind = rng.integers(0, 4)
        if kind == 0:
            q = rng.uniform([xmin - res, ymin - res], [xmax + res, ymax + res], size=(10, 2))
        elif kind == 1:
            q = p + rng.normal(0, 0.3 * res, size=(10, 2))
        elif kind == 2:  # axis-parallel
            q = p.copy()
            q[:, 0] += rng.uniform(-3, 3, 10) * res
        else:  # on cell centres (ties in the canonical orientation, grazing squares)
            p = np.round(p / res) * res
            q = np.round(rng.uniform([xmin, ymin], [xmax, ymax], size=(10, 2)) / res) * res
        reach = float(rng.choice([0.3, 1.35, 3.0, 50.0])) * res
        assert np.array_equal(K.segments_clearance(*_raw(grid), p, q, reach),
                              geometry.segments_clearance(grid, p, q, reach))
        assert np.array_equal(K.point_clearance(*_raw(grid), p, reach), geometry.point_clearance(grid, p, reach))


def _cases(count: int, seed: int):
    """Random maps of several sizes, densities, radii and resolutions (0.1 m cells included), each
    with its A* path; a fifth of the paths moved off the cell centres."""
    rng = np.random.default_rng(seed)
    made = tries = 0
    while made < count:
        tries += 1
        n = int(rng.choice([10, 14, 20, 30, 45], p=[0.3, 0.3, 0.25, 0.1, 0.05]))
        obstacles = int(n * n * rng.choice([0.05, 0.1, 0.2, 0.25]))
        res = float(rng.choice([1.0, 0.5, 0.1]))
        radius = float(rng.choice([0.3, 0.3, 0.6])) * (res if res < 0.5 else 1.0)
        start, goal = (1, 1), (n - 2, n - 2)  # a corner cell is nearer the edge than some radii
        try:
            grid = random_map(n, n, obstacles, start, goal, np.random.default_rng([seed, tries]),
                              clearance=radius, resolution=res, max_tries=50)
        except InputError:
            continue
        found = astar(grid, start, goal, int(rng.choice([4, 8])), blocked=grid.inflated(radius),
                      prefer_straight=True)
        if not found.found:
            continue
        made += 1
        pts = grid.cells_to_world(np.array(found.cells))
        if rng.random() < 0.2:
            pts = pts + rng.uniform(-0.3, 0.3, pts.shape) * res
        yield (seed, tries), grid, pts, radius, rng


def _no_costs(t):
    """The kernels' cost arguments without a cost grid (no cost condition)."""
    return np.zeros(0, np.uint8), np.zeros(len(t), np.int64), np.arange(len(t))


def _compiled_keys(grid, pts, r, method):
    """The kernels' key points, with the run merge that prune_path applies to them."""
    return pts[path_runs.merge_runs(pruning.compiled_keep(grid, pts, r, method), path_runs.straight_runs(pts)[0])]


def test_compiled_pruning_equals_the_reference(contract_tally):
    """The three methods: the kernels' lazy exact tests give the key points of the visibility graph
    (itself checked against the O(n^2) brute force), and of turning_reconnect's lazy reference
    (checked against its written-out form in test_pruning.py), on 150 random maps."""
    for tag, grid, pts, radius, _ in _cases(150, 31):
        for method in ("two_pass", "shortest"):
            fast = _compiled_keys(grid, pts, radius + 0.05 * grid.resolution, method)
            slow = pruning.prune_path_python(grid, pts, radius + 0.05 * grid.resolution, method)
            assert np.array_equal(fast, slow), (tag, method)
        r = radius + 0.05 * grid.resolution
        assert np.array_equal(pts[pruning.compiled_keep(grid, pts, r, "turning_reconnect")],
                              pruning.prune_path_python(grid, pts, r, "turning_reconnect")), tag
        contract_tally["prunings"] += 3


def _staircases(count: int, seed: int):
    """Random maps of 12 to 120 cells a side (1 m, 0.5 m and 0.1 m cells, origins off zero), with
    A* paths that do not prefer straight runs (staircases: many turning points, long scans back),
    some moved off the cell centres; radii 0 included (a grazing segment is seen)."""
    rng = np.random.default_rng(seed)
    made = 0
    while made < count:
        n = int(rng.choice([12, 25, 40, 120], p=[0.3, 0.35, 0.3, 0.05]))
        res = float(rng.choice([1.0, 0.5, 0.1]))
        grid = GridMap(rng.random((n, n)) < rng.uniform(0.0, 0.25), resolution=res,
                       origin=tuple(rng.uniform(-3, 3, 2)))
        radius = float(rng.choice([0.3, 0.45])) * (1.0 if res >= 0.5 else res * 4)
        free = np.argwhere(~grid.inflated(radius))
        if len(free) < 2:
            continue
        a, b = free[rng.choice(len(free), 2, replace=False)][:, ::-1]
        found = astar(grid, tuple(a), tuple(b), int(rng.choice([4, 8])), blocked=grid.inflated(radius),
                      prefer_straight=bool(rng.random() < 0.3))
        if not found.found:
            continue
        made += 1
        pts = grid.cells_to_world(np.array(found.cells))
        if rng.random() < 0.25:
            pts = pts + rng.uniform(-0.3, 0.3, pts.shape) * res
        yield grid, pts, (0.0 if rng.random() < 0.08 else radius + 0.05 * res)


def test_compiled_turning_reconnect_equals_the_reference():
    """turning_reconnect's kernel against its numpy reference, through prune_path (the dispatch)
    and prune_path_python: the same key points on 120 random maps of several sizes, paths of one
    and two nodes, a staircase across an open map (one test back to the start) and a map whose
    walls block most pairs (the thin rays rule them out)."""
    turns_seen = 0
    for grid, pts, r in _staircases(120, 5):
        fast = pruning.prune_path(grid, pts, r, "turning_reconnect")
        assert np.array_equal(fast, pruning.prune_path_python(grid, pts, r, "turning_reconnect")), (len(pts), r)
        turns_seen = max(turns_seen, len(path_runs.turning_points(pts)))
    assert turns_seen > 40
    grid = GridMap(np.zeros((10, 10), bool))
    for pts in (np.array([[2.0, 3.0]]), np.array([[2.0, 3.0], [5.0, 3.0]]), np.zeros((0, 2))):
        assert np.array_equal(pruning.prune_path(grid, pts, 0.35, "turning_reconnect"), pts)
        assert np.array_equal(pruning.compiled_keep(grid, pts, 0.35, "turning_reconnect"), np.arange(len(pts)))
    from soadwa_cli.global_planning import pruning_kernel as pk  # the kernel itself on one and two points
    for t in (np.array([[2.0, 3.0]]), np.array([[2.0, 3.0], [5.0, 3.0]])):
        assert pk.prune_turning_reconnect(*_raw(grid), t, 0.35, 256, *_no_costs(t)).tolist() == list(range(len(t)))
    open_map = GridMap(np.zeros((200, 200), bool))
    cells = [(5, 5)]
    while cells[-1][0] < 190:
        x, y = cells[-1]
        cells.append((x + 1, y) if len(cells) % 2 else (x, y + 1))
    pts = open_map.cells_to_world(np.array(cells))
    assert np.array_equal(pruning.prune_path(open_map, pts, 0.35, "turning_reconnect"), pts[[0, -1]])
    occ = np.zeros((60, 60), bool)
    occ[5:55:6, :] = True  # walls with gaps at alternate ends: a zigzag whose corners see only nearby ones
    occ[5:55:12, :4] = False
    occ[11:55:12, 56:] = False
    walls = GridMap(occ, resolution=0.5)
    found = astar(walls, (1, 1), (58, 58), 8, blocked=walls.inflated(0.3), prefer_straight=False)
    assert found.found
    pts = walls.cells_to_world(np.array(found.cells))
    keys = pruning.prune_path(walls, pts, 0.35, "turning_reconnect")
    assert np.array_equal(keys, pruning.prune_path_python(walls, pts, 0.35, "turning_reconnect"))
    assert len(keys) > 10
    # radius 0: a segment through the corner of an occupied square is seen by the reference (no
    # sample falls in the square); a thin ray from (3, 0) would enter the square at that corner
    occ = np.zeros((5, 5), bool)
    occ[1, 1] = True
    corner = GridMap(occ)
    for t in (np.array([[0.0, 3.0], [0.0, 0.0], [3.0, 0.0]]), np.array([[3.0, 0.0], [3.0, 3.0], [0.0, 3.0]])):
        assert pruning.backward_reconnect(corner, t, 0.0) == [0, 2]
        assert pk.prune_turning_reconnect(*_raw(corner), t, 0.0, 256, *_no_costs(t)).tolist() == [0, 2]


def test_compiled_pruning_beyond_the_thin_rays_reach():
    """An open map: pairs farther apart than the thin rays' T_max (the centre-line check)."""
    occ = np.zeros((8, 90), bool)
    occ[3, 40:44] = True
    grid = GridMap(occ, resolution=1.0)
    for prefer in (True, False):
        res = astar(grid, (0, 0), (89, 7), 4, blocked=grid.inflated(0.3), prefer_straight=prefer)
        pts = grid.cells_to_world(np.array(res.cells))
        for method in ("two_pass", "shortest", "turning_reconnect"):
            assert np.array_equal(pruning.prune_path(grid, pts, 0.35, method),
                                  pruning.prune_path_python(grid, pts, 0.35, method)), method


def test_compiled_pruning_along_a_wall_equals_the_reference():
    """0.05 m cells, nodes closer to a wall than the pruning radius (they see nothing): the
    straight-run rule gives the same key points in the kernels and the reference, raw and merged."""
    occ = np.zeros((60, 120), bool)
    occ[20:, 30:90] = True
    occ[:3, :] = True
    grid = GridMap(occ, resolution=0.05)
    for goal in ((110, 50), (20, 50), (110, 12)):
        res = astar(grid, (9, 9), goal, 4, blocked=grid.inflated(0.3), prefer_straight=True)
        pts = grid.cells_to_world(np.array(res.cells))
        vis = visibility.VisibilityGraph(grid, pts, 0.35)
        assert np.array_equal(pruning.compiled_keep(grid, pts, 0.35, "two_pass"),
                              pruning.backward_pass(vis, pruning.forward_pass(vis)))
        assert np.array_equal(pruning.compiled_keep(grid, pts, 0.35, "shortest"), pruning.shortest_subsequence(vis, pts))
        for method in ("two_pass", "shortest"):
            assert np.array_equal(_compiled_keys(grid, pts, 0.35, method),
                                  pruning.prune_path_python(grid, pts, 0.35, method)), (goal, method)
        assert np.array_equal(pruning.prune_path(grid, pts, 0.35, "turning_reconnect"),
                              pruning.prune_path_python(grid, pts, 0.35, "turning_reconnect")), goal


def test_compiled_bspline_equals_the_reference():
    """The kernel's corner hugging returns float for float what the numpy loop returns (status,
    control points, curve, insertions, clearance), from both prunings and the raw A* path (one of
    the three in turn), and with small insertion budgets (the FAILED branch)."""
    failed = 0
    for k, (tag, grid, pts, radius, rng) in enumerate(_cases(150, 47)):
        r = radius + 0.05 * grid.resolution
        inputs = [lambda: pruning.prune_path_python(grid, pts, r, "two_pass"),
                  lambda: pruning.prune_path_python(grid, pts, r, "shortest"), lambda: pts]
        for keys in [inputs[k % 3]()]:
            budget = int(rng.integers(0, 6)) if rng.random() < 0.15 else None
            slow = bspline.smooth_path_python(grid, keys, radius, max_insertions=budget)
            full = bspline.ensure_min_points(keys)
            b = max(bspline.MIN_INSERTIONS, bspline.INSERTIONS_PER_KEY * len(full)) if budget is None else budget
            fast = bspline.smooth_path_compiled(grid, full, radius, 0.01, 0.5, 0.7, b)
            assert fast.status is slow.status, tag
            assert np.array_equal(fast.control_points, slow.control_points), tag
            assert np.array_equal(fast.curve, slow.curve), tag
            assert (fast.insertions, fast.clearance, fast.reason) == (slow.insertions, slow.clearance, slow.reason), tag
            failed += slow.status is not bspline.SmoothingStatus.SMOOTHED
    assert failed >= 10  # the failure branches are compared too


def test_planning_dispatch(monkeypatch):
    """The kernels at every map size; the references under SOADWA_REFERENCE=1 (or without numba)."""
    calls = []
    monkeypatch.setattr(pruning, "compiled_keep", lambda *a: calls.append("prune") or np.array([0, 3]))
    monkeypatch.setattr(bspline, "smooth_path_compiled", lambda *a: calls.append("smooth"))
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    small = GridMap(np.zeros((30, 30), bool))
    pruning.prune_path(small, pts, 0.3)
    bspline.smooth_path(small, pts, 0.3)
    pruning.prune_path(small, pts, 0.3, "turning_reconnect")
    assert calls == ["prune", "smooth", "prune"]
    monkeypatch.setenv(accel.REFERENCE_ENV, "1")
    pruning.prune_path(small, pts, 0.3)
    bspline.smooth_path(small, pts, 0.3)
    pruning.prune_path(small, pts, 0.3, "turning_reconnect")
    assert calls == ["prune", "smooth", "prune"]  # forced reference: silently the references


def test_large_map_kernels_equal_the_references():
    """One map above the threshold, through the dispatching functions."""
    grid = random_map(320, 320, 320 * 320 // 5, (0, 0), (319, 319), np.random.default_rng(8), clearance=0.3)
    res = astar(grid, (0, 0), (319, 319), 4, blocked=grid.inflated(0.3), prefer_straight=True)
    pts = grid.cells_to_world(np.array(res.cells))
    for method in ("turning_reconnect", "two_pass", "shortest"):
        keys = pruning.prune_path(grid, pts, 0.35, method)
        assert np.array_equal(keys, pruning.prune_path_python(grid, pts, 0.35, method))
        fast, slow = bspline.smooth_path(grid, keys, 0.3), bspline.smooth_path_python(grid, keys, 0.3)
        assert np.array_equal(fast.control_points, slow.control_points) and np.array_equal(fast.curve, slow.curve)
        assert fast.insertions == slow.insertions > 0


def test_compiled_pruning_with_costs_equals_the_reference(contract_tally):
    """With a cost grid (nav2's inflation cost) the kernels ask the same cost condition of the same
    pairs as the references (the same key points), on random maps."""
    from soadwa_cli.grids.inflation import inflation_costs

    for tag, grid, pts, radius, rng in _cases(60, 57):
        costs = inflation_costs(grid, radius, 3.0 * grid.resolution + radius, float(rng.choice([1.0, 3.0])))
        r = radius + 0.05 * grid.resolution
        for method in ("two_pass", "shortest"):
            fast = pts[path_runs.merge_runs(pruning.compiled_keep(grid, pts, r, method, costs),
                                            path_runs.straight_runs(pts)[0])]
            assert np.array_equal(fast, pruning.prune_path_python(grid, pts, r, method, costs)), (tag, method)
        assert np.array_equal(pts[pruning.compiled_keep(grid, pts, r, "turning_reconnect", costs)],
                              pruning.prune_path_python(grid, pts, r, "turning_reconnect", costs)), tag
        contract_tally["prunings"] += 3


def test_segment_cost_kernel_equals_the_reference():
    from soadwa_cli.global_planning import cost_sight, cost_sight_kernel

    rng = np.random.default_rng(8)
    grid = GridMap(rng.random((30, 40)) < 0.1, resolution=0.1, origin=(0.3, -0.2))
    costs = rng.integers(0, 255, (30, 40)).astype(np.uint8)
    flat = costs.ravel()
    for _ in range(500):
        p, q = rng.uniform(-0.5, 4.5, 2), rng.uniform(-0.5, 3.5, 2)
        if rng.random() < 0.3:  # cell centres, axis-parallel and diagonal: the traversal's ties
            p = grid.cells_to_world(rng.integers(0, 30, (1, 2)))[0]
            q = p + rng.integers(-5, 6) * grid.resolution * np.array([1.0, rng.choice([0.0, 1.0, -1.0])])
        want = cost_sight.segment_max_cost(costs, grid, *p, *q)
        assert cost_sight_kernel.segment_max_cost(flat, 40, 30, 0.1, 0.3, -0.2, *p, *q) == want
