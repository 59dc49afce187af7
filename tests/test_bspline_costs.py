"""The article's B-spline smoother with the planner's cost grid (``smooth_path(..., costs=...)``,
:mod:`soadwa_cli.global_planning.cost_rule`): no cost grid (or one the curve cannot exceed) changes
nothing; on a staged grid the plain curve cuts into a cell above the limit and the cost-aware one
does not, or says why; the kernel makes the reference's decisions with costs too; plan_global
passes its cost grid to the smoother."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli.errors import InputError
from soadwa_cli.global_planning import bspline, plan_global
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.global_planning.cost_rule import cell_costs, polyline_cost_limit
from soadwa_cli.global_planning.pruning import prune_path_python
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.inflation import inflation_costs
from soadwa_cli.grids.random_maps import random_map

RADIUS = 0.3


def _corner() -> tuple[GridMap, np.ndarray, np.ndarray]:
    """An empty 12 x 12 map, the L-shaped key polyline (1, 1), (10, 1), (10, 10), and costs 10 on
    the cells within one cell of it and 100 elsewhere (the limit is 10): the plain curve cuts the
    corner through cost 100."""
    grid = GridMap(np.zeros((12, 12), bool))
    keys = np.array([[1.0, 1.0], [10.0, 1.0], [10.0, 10.0]])
    costs = np.full((12, 12), 100, np.uint8)
    costs[0:3, :] = 10
    costs[:, 9:12] = 10
    return grid, keys, costs


def _both(grid, keys, radius, costs, budget=None):
    """(reference, kernel) results of the same call."""
    slow = bspline.smooth_path_python(grid, keys, radius, max_insertions=budget, costs=costs)
    full = bspline.ensure_min_points(keys)
    b = max(bspline.MIN_INSERTIONS, bspline.INSERTIONS_PER_KEY * len(full)) if budget is None else budget
    try:
        fast = bspline.smooth_path_compiled(grid, full, radius, 0.01, 0.5, 0.7, b, costs)
    except ImportError:  # no numba: the reference alone
        fast = slow
    return slow, fast


def _same(a, b) -> bool:
    return (a.status is b.status and np.array_equal(a.control_points, b.control_points)
            and np.array_equal(a.curve, b.curve) and (a.insertions, a.clearance, a.reason)
            == (b.insertions, b.clearance, b.reason))


def _cases(count: int, seed: int):
    """Random maps (1, 0.5 and 0.1 m cells) with nav2's inflation cost and A* planned through it,
    its key points pruned with the cost condition."""
    rng = np.random.default_rng(seed)
    made = tries = 0
    while made < count:
        tries += 1
        n = int(rng.choice([10, 14, 20]))
        res = float(rng.choice([1.0, 0.5, 0.1]))
        radius = float(rng.choice([0.3, 0.6])) * (res if res < 0.5 else 1.0)
        try:
            grid = random_map(n, n, int(n * n * rng.choice([0.1, 0.2])), (1, 1), (n - 2, n - 2),
                              np.random.default_rng([seed, tries]), clearance=radius, resolution=res, max_tries=50)
        except InputError:
            continue
        costs = inflation_costs(grid, radius, radius + 3.0 * res, float(rng.choice([1.0, 3.0])))
        found = astar(grid, (1, 1), (n - 2, n - 2), 4, blocked=grid.inflated(radius), prefer_straight=True,
                      costs=costs, cost_weight=2.0)
        if not found.found:
            continue
        made += 1
        pts = grid.cells_to_world(np.array(found.cells))
        yield grid, prune_path_python(grid, pts, radius + 0.05 * res, "turning_reconnect", costs), radius, costs, rng


def test_no_costs_or_zero_costs_change_nothing():
    """costs=None and an all-zero cost grid give the floats of the smoother without the keyword,
    in both implementations (through the dispatch and each directly)."""
    cases = [_corner()[:2] + (RADIUS,)] + [(g, k, r) for g, k, r, _, _ in _cases(6, 3)]
    for grid, keys, radius in cases:
        today = bspline.smooth_path(grid, keys, radius)
        zero = np.zeros((grid.height, grid.width), np.uint8)
        for costs in (None, zero):
            assert _same(bspline.smooth_path(grid, keys, radius, costs=costs), today)
            assert all(_same(out, today) for out in _both(grid, keys, radius, costs))


def test_curve_stays_within_the_key_polylines_cost():
    """On the staged grid the plain curve passes cost 100 > the limit 10; the cost-aware curve
    hugs the corner until none of its samples' cells costs more than 10. With no insertions allowed
    it cannot, and the failure names the cost."""
    grid, keys, costs = _corner()
    assert polyline_cost_limit(grid, costs, keys) == 10
    plain = bspline.smooth_path(grid, keys, RADIUS)
    assert plain.status is bspline.SmoothingStatus.SMOOTHED and cell_costs(grid, costs, plain.curve).max() == 100
    for out in _both(grid, keys, RADIUS, costs):
        assert out.status is bspline.SmoothingStatus.SMOOTHED and out.insertions > 0
        assert cell_costs(grid, costs, out.curve).max() <= 10 and out.clearance >= RADIUS
    for out in _both(grid, keys, RADIUS, costs, budget=0):
        assert out.status is bspline.SmoothingStatus.FAILED
        assert out.reason == "insertion budget spent; cost 100 on the curve > 10, the highest on the key points"


def test_costs_must_be_the_grids_uint8():
    grid, keys, _ = _corner()
    for bad in (np.zeros((12, 11), np.uint8), np.zeros((12, 12), np.int64)):
        with pytest.raises(ValueError, match="uint8"):
            bspline.smooth_path(grid, keys, RADIUS, costs=bad)


def _near_polyline(grid: GridMap, keys: np.ndarray) -> np.ndarray:
    """[y, x] mask of the cells within one cell of the key polyline (its points every 1/800 of a leg)."""
    t = np.linspace(0, 1, 800)[:, None]
    pts = np.vstack([keys[i] + (keys[i + 1] - keys[i]) * t for i in range(len(keys) - 1)])
    cells = np.floor((pts - np.asarray(grid.origin)) / grid.resolution + 0.5).astype(int)
    near = np.zeros((grid.height, grid.width), bool)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            near[np.clip(cells[:, 1] + dy, 0, grid.height - 1), np.clip(cells[:, 0] + dx, 0, grid.width - 1)] = True
    return near


def _staged(count: int, seed: int):
    """Zigzag key polylines across a 20 x 20 map (1 and 0.5 m cells) with costs 0..49 within a cell
    of the polyline and 50..254 beyond (where 5 % of the cells are occupied), and insertion budgets
    0, 1, 3 or the default: the plain curve often cuts into the high cost, and small budgets leave
    it there."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n, res, m = 20, float(rng.choice([1.0, 0.5])), int(rng.integers(3, 7))
        keys = np.column_stack([np.linspace(2, n - 3, m), np.where(np.arange(m) % 2, n - 3, 2) + rng.uniform(-1, 1, m)])
        keys = (keys[:, ::-1] if rng.random() < 0.5 else keys) * res
        near = _near_polyline(GridMap(np.zeros((n, n), bool), resolution=res), bspline.ensure_min_points(keys))
        grid = GridMap(~near & (rng.random((n, n)) < 0.05), resolution=res)
        costs = np.where(near, rng.integers(0, 50, (n, n)), rng.integers(50, 255, (n, n))).astype(np.uint8)
        yield grid, np.ascontiguousarray(keys), 0.3 * res, costs, [0, 1, 3, None, None][int(rng.integers(0, 5))]


@pytest.mark.kernel_contract
def test_kernel_equals_the_reference_with_costs(contract_tally):
    """On staged cost grids (:func:`_staged`) and with nav2's inflation cost through the planner
    (:func:`_cases`), the kernel returns the reference's status, control points, curve, insertions,
    clearance and reason; every smoothed curve meets the rule, and curves that broke it before were
    fixed or failed with the cost named."""
    pytest.importorskip("numba")
    inflation = ((g, k, r, c, None if rng.random() < 0.8 else int(rng.integers(0, 4))) for g, k, r, c, rng in _cases(20, 11))
    fixed = named = 0
    for n, (grid, keys, radius, costs, budget) in enumerate([*_staged(40, 7), *inflation]):
        slow, fast = _both(grid, keys, radius, costs, budget)
        assert _same(fast, slow), n
        limit = polyline_cost_limit(grid, costs, bspline.ensure_min_points(keys))
        plain = bspline.smooth_path(grid, keys, radius, max_insertions=budget)
        broke = cell_costs(grid, costs, plain.curve).max() > limit
        if slow.status is bspline.SmoothingStatus.SMOOTHED:
            assert cell_costs(grid, costs, slow.curve).max() <= limit, n
            fixed += broke
        elif cell_costs(grid, costs, slow.curve).max() > limit:
            assert f"; cost {cell_costs(grid, costs, slow.curve).max()} on the curve > {limit}" in slow.reason, n
            named += 1
        contract_tally["B-splines with costs"] += 1
    assert fixed >= 5 and named >= 2  # both ways out of a cost violation are compared


def test_plan_global_passes_its_cost_grid():
    """improved_astar with cost_weight > 0 and smoothing "bspline" smooths with the inflation cost:
    the curve is smooth_path's with costs, and no sample's cell costs more than the limit."""
    occ = np.zeros((40, 40), bool)
    occ[10:30, 18:22] = True
    grid = GridMap(occ, resolution=0.1)
    plan = plan_global(grid, (5, 20), (35, 20), cost_weight=2.0, smoothing="bspline")
    assert plan.found
    costs = inflation_costs(grid, 0.3, 0.7, 3.0)
    want = bspline.smooth_path(grid, plan.key_points, 0.3, costs=costs)
    assert np.array_equal(plan.path, want.curve) and np.array_equal(plan.control_points, want.control_points)
    limit = polyline_cost_limit(grid, costs, bspline.ensure_min_points(plan.key_points))
    assert cell_costs(grid, costs, plan.path).max() <= limit
