"""Tests for the visibility graph behind pruning: its shadows only ever rule out pairs that are
truly blocked, on coarse and fine grids, for points on and off the cell centres."""

from __future__ import annotations

import numpy as np

import planning_reference as ref
from soadwa_cli.global_planning.astar import astar
import pytest

from soadwa_cli.errors import InputError
from soadwa_cli.global_planning.path_runs import turning_points
from soadwa_cli.global_planning.pruning import prune_path
from soadwa_cli.global_planning.visibility import BINS, direction_bin, shadow_depths
from soadwa_cli.grids.geometry import segments_clearance
from soadwa_cli.grids.grid import GridMap


def _blocks(rng, cells: int, block: int, density: float) -> np.ndarray:
    coarse = rng.random((cells // block, cells // block)) < density
    return np.kron(coarse, np.ones((block, block), bool))


def test_shadow_depths_never_rule_out_a_visible_pair():
    rng = np.random.default_rng(12)
    for case in range(40):
        if case % 2:
            grid = GridMap(rng.random((24, 24)) < rng.uniform(0.05, 0.3), resolution=float(rng.choice([1.0, 0.5])))
        else:  # a fine grid of large blocks: the block levels and the marched rays are used
            grid = GridMap(_blocks(rng, 120, int(rng.choice([8, 20])), 0.2), resolution=0.05)
        radius = float(rng.choice([0.2, 0.35])) * (1.0 if grid.resolution >= 0.5 else 1.0)
        free = np.argwhere(~grid.occupancy)
        cells = free[rng.choice(len(free), size=min(60, len(free)), replace=False)][:, ::-1]
        pts = grid.cells_to_world(cells)
        if case % 3 == 0:  # off the cell centres too
            pts = pts + rng.uniform(-0.3, 0.3, pts.shape) * grid.resolution
        depth = shadow_depths(grid, pts, radius)
        i, j = np.triu_indices(len(pts), 1)
        seen = segments_clearance(grid, pts[i], pts[j], reach=radius) >= radius
        for a, b in ((i[seen], j[seen]), (j[seen], i[seen])):
            d = pts[b] - pts[a]
            sector = direction_bin(np.arctan2(d[:, 1], d[:, 0]))
            assert (np.hypot(d[:, 0], d[:, 1]) < depth[a, sector]).all(), case
        assert depth.shape == (len(pts), BINS)


def test_pruning_on_a_fine_grid_matches_the_reference():
    """0.05 m cells, a 0.25 m robot: the key points equal those of the O(n^2) brute force."""
    for seed in range(20):  # the first seeded map with a path
        occ = _blocks(np.random.default_rng(seed), 80, 16, 0.22)
        occ[:16, :16] = False
        occ[-16:, -16:] = False
        grid = GridMap(occ, resolution=0.05)
        res = astar(grid, (6, 6), (73, 73), 4, blocked=grid.inflated(0.25), prefer_straight=True)
        if res.found:
            break
    assert res.found and len(res.cells) > 100
    pts = grid.cells_to_world(np.array(res.cells))
    for method in ("two_pass", "shortest"):
        assert np.array_equal(prune_path(grid, pts, 0.3, method), ref.prune_path(grid, pts, 0.3, method)), method


def test_pruning_of_any_polyline_matches_the_reference():
    """prune_path takes any polyline, not only A* cells: random walks off the cell centres."""
    rng = np.random.default_rng(4)
    for _ in range(30):
        grid = GridMap(rng.random((15, 15)) < 0.15)
        pts = np.cumsum(rng.normal(0, 0.6, size=(25, 2)), axis=0) + 7.0
        for method in ("two_pass", "shortest"):
            assert np.array_equal(prune_path(grid, pts, 0.3, method), ref.prune_path(grid, pts, 0.3, method))


# ----------------------------------------------------------------------------- the two readings

def _brute_turning_reconnect(grid: GridMap, pts: np.ndarray, radius: float) -> np.ndarray:
    """turning_reconnect written out: the corners of the path, then from the goal back the
    earliest corner seen by the exact segment test (the previous corner always counts)."""
    c = np.round((pts - np.asarray(grid.origin)) / grid.resolution).astype(int)  # A* cells: exact directions
    turns = [0] + [k for k in range(1, len(pts) - 1)
                   if tuple(c[k] - c[k - 1]) != tuple(c[k + 1] - c[k])] + [len(pts) - 1]
    out = [len(turns) - 1]
    while out[-1] > 0:
        j = out[-1]
        seen = segments_clearance(grid, np.repeat(pts[[turns[j]]], j, axis=0), pts[turns[:j]], reach=radius) >= radius
        seen[j - 1] = True
        out.append(int(np.nonzero(seen)[0][0]))
    return pts[[turns[k] for k in out[::-1]]]


def test_pass_one_keeps_the_start_the_goal_and_the_corners():
    cells = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [3, 2], [4, 2], [4, 3], [4, 4]], float)
    assert turning_points(cells).tolist() == [0, 2, 4, 6, 8]
    assert turning_points(cells * 0.05 + 0.3).tolist() == [0, 2, 4, 6, 8]  # world metres, any scale
    assert turning_points(cells[:2]).tolist() == [0, 1]
    assert turning_points(np.array([[0, 0], [1, 0], [0, 0], [1, 0]], float)).tolist() == [0, 1, 2, 3]  # reversals turn
    straight = np.c_[np.arange(10.0), np.zeros(10)]
    assert turning_points(straight).tolist() == [0, 9]


def test_pass_two_reconnects_corners_and_changes_the_result():
    """A staircase on an open map: pass 1 keeps every step, pass 2 joins start and goal. With a
    wall in the way it stops at the corner of the wall, and never at a node inside a straight run."""
    grid = GridMap(np.zeros((20, 20), bool))
    cells = [(5, 5)]
    for k in range(10):
        x, y = cells[-1]
        cells.append((x + 1, y) if k % 2 == 0 else (x, y + 1))
    pts = grid.cells_to_world(np.array(cells))
    assert len(turning_points(pts)) == 11
    assert np.array_equal(prune_path(grid, pts, 0.35, "turning_reconnect"), pts[[0, -1]])
    # an L around a block: right 8 along y = 2, then up 8; the block sits inside the L's corner
    occ = np.zeros((20, 20), bool)
    occ[4:9, 5:9] = True  # rows are y
    grid = GridMap(occ)
    cells = [(2 + k, 2) for k in range(9)] + [(10, 2)] + [(10, 3 + k) for k in range(8)]
    pts = grid.cells_to_world(np.array(cells))
    keys = prune_path(grid, pts, 0.35, "turning_reconnect")
    assert np.array_equal(keys, pts[[0, 9, len(pts) - 1]])  # only the corner remains
    two = prune_path(grid, pts, 0.35, "two_pass")
    assert len(two) == 3 and not np.array_equal(two, keys)  # two_pass cuts from a node inside the first run
    assert np.array_equal(keys, _brute_turning_reconnect(grid, pts, 0.35))


def _random_paths(count: int, seed: int):
    rng = np.random.default_rng(seed)
    made = 0
    while made < count:
        n = int(rng.choice([12, 20, 30]))
        res = float(rng.choice([1.0, 0.5, 0.1]))
        grid = GridMap(rng.random((n, n)) < rng.uniform(0.05, 0.25), resolution=res)
        radius = float(rng.choice([0.3, 0.45])) * (1.0 if res >= 0.5 else res * 4)
        free = np.argwhere(~grid.inflated(radius))
        if len(free) < 2:
            continue
        a, b = free[rng.choice(len(free), 2, replace=False)][:, ::-1]
        res_ = astar(grid, tuple(a), tuple(b), int(rng.choice([4, 8])), blocked=grid.inflated(radius),
                     prefer_straight=bool(rng.random() < 0.5))  # staircases too: many corners, long scans
        if not res_.found or len(res_.cells) < 4:
            continue
        made += 1
        yield grid, grid.cells_to_world(np.array(res_.cells)), radius + 0.05 * res


def test_turning_reconnect_equals_the_brute_force_and_keeps_the_radius():
    """On random A* paths: the key points of the written-out method; every new segment (one that
    is not the path's own straight run between consecutive corners) keeps the radius, for both
    readings; neither is longer than the path; two_pass's pass 2 changes nothing. prune_path runs
    the kernels (unless SOADWA_REFERENCE=1); turning_reconnect's numpy reference is checked too."""
    from soadwa_cli.global_planning.pruning import backward_pass, forward_pass, prune_path_python
    from soadwa_cli.global_planning.visibility import VisibilityGraph

    changed = most_turns = 0
    for grid, pts, r in _random_paths(60, 3):
        turns = turning_points(pts)
        most_turns = max(most_turns, len(turns))
        for method in ("turning_reconnect", "two_pass"):
            keys = prune_path(grid, pts, r, method)
            idx = [int(np.nonzero((pts == k).all(axis=1))[0][0]) for k in keys]
            assert idx[0] == 0 and idx[-1] == len(pts) - 1 and idx == sorted(idx)
            run = np.searchsorted(turns, np.arange(len(pts)), side="right") - 1  # the run starting at or before k
            # segments on one straight run of the path are the path itself; every other one keeps r
            new = [(a, b) for a, b in zip(idx[:-1], idx[1:]) if b > turns[min(run[a] + 1, len(turns) - 1)]]
            if new:
                a, b = np.array(new).T
                assert (segments_clearance(grid, pts[a], pts[b], reach=r) >= r).all(), method
            if method == "turning_reconnect":
                assert set(idx) <= set(turns.tolist())
                assert np.array_equal(keys, _brute_turning_reconnect(grid, pts, r))
                assert np.array_equal(prune_path_python(grid, pts, r, method), keys)  # the numpy reference too
                changed += len(keys) < len(turns)
        vis = VisibilityGraph(grid, pts, r)
        assert backward_pass(vis, forward_pass(vis)) == forward_pass(vis)
    assert changed >= 30  # pass 2 of turning_reconnect removes corners on most paths
    assert most_turns > 17  # the lazy scan goes past its first block of 16 candidates


def test_turning_reconnect_is_selected_by_config_and_plan_option(tmp_path):
    from cli_in_process import main_in_process
    from soadwa_cli import api
    from soadwa_cli.experiments.config import load_config

    path = tmp_path / "c.yaml"
    path.write_text("global_planner: {pruning: turning_reconnect}\nscenarios: [s1_static_known]\nalgorithms: [astar]\n")
    assert load_config(path, validate_maps=False).global_planner.pruning == "turning_reconnect"
    path.write_text("global_planner: {pruning: turning}\nscenarios: [s1_static_known]\nalgorithms: [astar]\n")
    with pytest.raises(InputError, match="turning_reconnect"):
        load_config(path, validate_maps=False)
    out = {p: api.plan_once("scenario1", (0, 0), (29, 29), "astar_pruned", pruning=p)
           for p in ("two_pass", "turning_reconnect")}
    assert out["turning_reconnect"]["settings"]["pruning"] == "turning_reconnect"
    assert out["two_pass"]["key_points"] != out["turning_reconnect"]["key_points"]
    cells = np.array(api.plan_once("scenario1", (0, 0), (29, 29), "astar")["path"])
    keys = np.array(out["turning_reconnect"]["key_points"])
    assert np.array_equal(keys, cells[turning_points(cells)][np.isin(turning_points(cells), [
        int(np.nonzero((cells == k).all(axis=1))[0][0]) for k in keys])])  # corners of the A* path only
    assert 2 < len(keys) < len(turning_points(cells))
    code, stdout, _ = main_in_process(["plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29",
                                       "--algorithm", "astar_pruned", "--pruning", "turning_reconnect", "--json"])
    assert code == 0 and '"pruning": "turning_reconnect"' in stdout
    code, _, err = main_in_process(["plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29",
                                    "--pruning", "corners"])
    assert code != 0 and "turning_reconnect" in err


def test_no_dense_key_points_along_a_wall_on_a_fine_grid():
    """0.05 m cells: A* keeps the robot radius (0.3 m) clear and runs along a wall with its
    nodes 0.325 m from it, closer than the pruning radius (0.35 m with the margin), so those
    nodes see nothing. Nodes of one straight run are joined, so the run is one segment for every
    method, not a key point per cell; the brute force agrees."""
    occ = np.zeros((60, 120), bool)
    occ[20:, 30:90] = True
    occ[:3, :] = True  # a wall: row 9 is 0.325 m from it
    grid = GridMap(occ, resolution=0.05)
    res = astar(grid, (9, 9), (110, 50), 4, blocked=grid.inflated(0.3), prefer_straight=True)
    pts = grid.cells_to_world(np.array(res.cells))
    from soadwa_cli.grids.geometry import point_clearance

    assert (point_clearance(grid, pts, reach=1.0) < 0.35).sum() > 50  # many nodes closer than the radius
    for method in ("two_pass", "turning_reconnect", "shortest"):
        keys = prune_path(grid, pts, 0.35, method)
        assert len(keys) <= len(turning_points(pts)) < 10, method
        assert np.array_equal(keys, ref.prune_path(grid, pts, 0.35, method) if method != "turning_reconnect"
                              else _brute_turning_reconnect(grid, pts, 0.35)), method


def test_cost_aware_pruning_does_not_cut_through_a_higher_cost_band():
    """An inverted U round a band of cost 200 on an open map: plain line of sight joins the U's
    feet straight through the band; with the cost grid no kept segment enters the band (the A*
    path's own cells cost 0), in the reference and in the kernels, for the three methods."""
    from soadwa_cli.global_planning import path_runs, pruning
    from soadwa_cli.global_planning.cost_sight import segment_max_cost

    grid = GridMap(np.zeros((40, 50), bool), resolution=0.1)
    costs = np.zeros((40, 50), np.uint8)
    costs[12:22, 10:40] = 200
    cells = [(5, y) for y in range(15, 30)] + [(x, 30) for x in range(6, 45)] + [(45, y) for y in range(30, 14, -1)]
    pts = grid.cells_to_world(np.array(cells))
    for method in ("shortest", "two_pass", "turning_reconnect"):
        plain = pruning.prune_path_python(grid, pts, 0.15, method)
        assert len(plain) == 2  # the feet see each other across the band
        aware = pruning.prune_path_python(grid, pts, 0.15, method, costs)
        keep = pruning.compiled_keep(grid, pts, 0.15, method, costs)
        fast = pts[keep] if method == "turning_reconnect" else pts[path_runs.merge_runs(keep, path_runs.straight_runs(pts)[0])]
        assert np.array_equal(aware, fast), method
        assert len(aware) > 2
        for a, b in zip(aware, aware[1:]):
            assert segment_max_cost(costs, grid, *a, *b) == 0, method
        assert np.array_equal(pruning.prune_path_python(grid, pts, 0.15, method, np.zeros_like(costs)), plain)
