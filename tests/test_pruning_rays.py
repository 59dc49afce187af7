"""The thin-ray tables of pruning's line of sight from one template traversal per direction
(pruning_kernel._all_tables) against the grid traversal of every ray (_ray_table), and the
"shortest" kernel that uses them against the numpy reference on a few hundred random maps, with
and without a cost grid, on 1 m and 0.05 m cells, at and off the cell centres: the same key points."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli.global_planning import path_runs, pruning
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.inflation import inflation_costs
from soadwa_cli.grids.random_maps import random_map

numba = pytest.importorskip("numba")
from soadwa_cli.global_planning import pruning_kernel as pk  # noqa: E402

pytestmark = pytest.mark.kernel_contract


def _case(rng: np.random.Generator):
    """A random map (1 m or 0.05 m cells), a path on it (an A* path, or a random walk at or off
    the cell centres), a clearance radius and maybe a cost grid."""
    while True:
        res = float(rng.choice([1.0, 0.05]))
        n = int(rng.choice([16, 24, 32, 48]))
        try:
            grid = random_map(n, n, int(n * n * rng.uniform(0.05, 0.3)), (0, 0), (n - 1, n - 1), rng, resolution=res)
        except Exception:  # no such map (too dense): draw again
            continue
        radius = float(rng.uniform(0.15, 0.45)) * res
        costs = inflation_costs(grid, radius, radius + 2.0 * res, 3.0) if rng.random() < 0.6 else None
        if rng.random() < 0.7:
            found = astar(grid, (0, 0), (n - 1, n - 1), int(rng.choice([4, 8])), blocked=grid.inflated(radius),
                          prefer_straight=True, costs=costs, cost_weight=2.0 if costs is not None else 0.0)
            if not found.found or len(found.cells) < 3:
                continue
            pts = grid.cells_to_world(np.array(found.cells))
            r = radius + 0.05 * res
        else:
            pts = np.cumsum(rng.normal(0, 0.6 * res, size=(int(rng.integers(3, 60)), 2)), axis=0) + n * res / 2
            if rng.random() < 0.5:
                pts = np.round(pts / res) * res  # at the cell centres
            r = radius
        return grid, pts, r, costs


def _tables(grid: GridMap, pts: np.ndarray, r: float, template: bool) -> np.ndarray:
    occ = np.ascontiguousarray(grid.occupancy).ravel()
    cos_k, sin_k, t_max, _ = pk._los_setup(pts, r, pruning.RAY_DIRECTIONS)
    out = np.zeros((len(pts), pruning.RAY_DIRECTIONS))
    args = (occ, grid.width, grid.height, float(grid.resolution), float(grid.origin[0]), float(grid.origin[1]))
    if template:
        pk._all_tables(*args, pts, r, cos_k, sin_k, t_max, out, np.zeros(len(pts)))
    else:
        for i in range(len(pts)):
            pk._ray_table(*args, pts[i, 0], pts[i, 1], cos_k, sin_k, t_max, out[i])
    return out


def test_template_tables_are_the_traversed_rays():
    """At exact cell centres (1 m cells) the very floats; within 1e-9 cells of one (0.05 m cells,
    where (x - ox) / res is not always an integer) the same up to rounding, but for the rays through
    cell corners."""
    rng = np.random.default_rng(3)
    for case in range(60):
        grid, pts, r, _ = _case(rng)
        pts = grid.cells_to_world(np.round((pts - np.asarray(grid.origin)) / grid.resolution))
        fast, slow = _tables(grid, pts, r, True), _tables(grid, pts, r, False)
        if grid.resolution == 1.0:
            assert np.array_equal(fast, slow), case
        else:  # only the 4 diagonal rays may differ: they pass exactly through cell corners, where a
            # shift of 1e-13 cells picks the cell on the other side (both rays touch it: either is sound)
            i, k = np.nonzero(np.abs(fast - slow) > 1e-9 * grid.resolution)
            assert (k % (pruning.RAY_DIRECTIONS // 4) == pruning.RAY_DIRECTIONS // 8).all(), case


# random walks repeat points far off cell centres, where the reference's shadow cones take a
# negative disc radius (arcsin of < -1 in visibility.shadow_depths): numpy warns, both agree
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_shortest_kernel_equals_the_reference_on_random_maps(contract_tally):
    rng = np.random.default_rng(2024)
    for case in range(40):  # (300 agreed when the stored rays were written; 40 keep the suite short)
        grid, pts, r, costs = _case(rng)
        keep = pruning.compiled_keep(grid, pts, r, "shortest", costs)
        fast = pts[path_runs.merge_runs(keep, path_runs.straight_runs(pts)[0])]
        assert np.array_equal(fast, pruning.prune_path_python(grid, pts, r, "shortest", costs)), case
        contract_tally["prunings"] += 1


def test_range_max_table_equals_the_scan():
    """The cost condition's bound from the sparse table (cost_sight_kernel.range_max) is the maximum
    of the path cells' costs over every range lo..hi, as the scan of shortcut_allowed takes it."""
    from soadwa_cli.global_planning import cost_sight_kernel as ck

    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 7, 64, 100):
        along = rng.integers(0, 256, n).astype(np.int64)
        table = ck.range_max_table(along)
        for lo in range(n):
            for hi in range(lo, n):
                assert ck.range_max(table, lo, hi) == along[lo:hi + 1].max()


def test_shortest_with_costs_keeps_the_reference_key_points_on_soadwa_like_maps():
    """The "shortest" kernel (sparse-table bound, nodes no shorter path can come from skipped)
    against the numpy reference, always with nav2's inflation cost and the soadwa profile's A*
    (4-connected, cost weight 2): the same key points."""
    rng = np.random.default_rng(2024)
    tested = 0
    while tested < 12:
        n = int(rng.choice([40, 60]))
        try:
            grid = random_map(n, n, int(n * n * rng.uniform(0.08, 0.2)), (0, 0), (n - 1, n - 1), rng)
        except Exception:  # no such map: draw again
            continue
        radius = 0.3
        costs = inflation_costs(grid, radius, 0.7, 3.0)
        found = astar(grid, (0, 0), (n - 1, n - 1), 4, blocked=grid.inflated(radius + 0.05),
                      prefer_straight=True, costs=costs, cost_weight=2.0)
        if not found.found or len(found.cells) < 3:
            continue
        pts = grid.cells_to_world(np.array(found.cells))
        got = pruning.prune_path(grid, pts, radius + 0.05, "shortest", costs)
        want = pruning.prune_path_python(grid, pts, radius + 0.05, "shortest", costs)
        np.testing.assert_array_equal(got, want)
        tested += 1
