"""Tests for the visibility graph behind pruning: its shadows only ever rule out pairs that are
truly blocked, on coarse and fine grids, for points on and off the cell centres."""

from __future__ import annotations

import numpy as np

import planning_reference as ref
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.global_planning.pruning import BINS, direction_bin, prune_path, shadow_depths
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
