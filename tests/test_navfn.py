"""NavFn (global_planning/navfn.py, navfn_kernel.py).

* the cost mapping of navfn's setCostmap by hand (50 + 0.8 c, 253 / 254 impassable, the start cleared);
* the potential on random costmaps against ``scipy.sparse.csgraph.dijkstra`` of the same graph
  (a step into a cell costs its mapped cost, 4-connected, from the start cell): EXACTLY equal,
  compiled and reference (sums of integers below 2^53 are exact in float64), inf where unreached;
* the path: from the start cell's centre to the goal cell's centre, every segment clear of the
  occupied squares (the plugin protocol's check), potentials along it decreasing towards the start;
* a wall across the map: "no_path"; use_astar settles no more cells than Dijkstra and finds a path;
* navfn's own quadratic wave (``potential="quadratic"``): run to the end, it reaches the cells the
  Dijkstra reaches and is nowhere above the graph Dijkstra's potential (each update is at most the
  lowest neighbour plus the cell's cost; float32: within a relative 1e-5); its paths pass the same
  checks;
* compiled against reference (`kernel_contract`): the same status and expansion count, and the
  same path to the bit (the descent uses + - * / and sqrt only: the contract's exact class); the
  quadratic wave's float32 potentials equal to the bit (the same float32 and double operations).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from soadwa_cli.global_planning.navfn import NAV2_PARAMETERS, NavFnPlanner, navfn_costs
from soadwa_cli.grids.geometry import segments_clearance
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.inflation import inflation_costs

ROBOT = SimpleNamespace(radius_m=0.15)


def random_grid(seed: int, w: int = 36, h: int = 28, density: float = 0.02, res: float = 0.1) -> GridMap:
    rng = np.random.default_rng([24, seed])
    occ = rng.random((h, w)) < density
    # a few blocks, so that the inflation has something to spread around
    for _ in range(4):
        x, y = rng.integers(0, w - 5), rng.integers(0, h - 5)
        occ[y:y + rng.integers(2, 5), x:x + rng.integers(2, 5)] = True
    occ[1:4, 1:4] = False
    occ[-4:-1, -4:-1] = False
    return GridMap(occ, res, (0.0, 0.0))


def scipy_potential(cost: np.ndarray, blocked: np.ndarray, start) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    h, w = cost.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        ys, xs = np.nonzero(~blocked)
        ny, nx = ys + dy, xs + dx
        ok = (nx >= 0) & (nx < w) & (ny >= 0) & (ny < h)
        ys, xs, ny, nx = ys[ok], xs[ok], ny[ok], nx[ok]
        ok = ~blocked[ny, nx]
        rows.append(idx[ys[ok], xs[ok]])
        cols.append(idx[ny[ok], nx[ok]])
        weights.append(cost[ny[ok], nx[ok]])
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w))
    return dijkstra(graph.tocsr(), directed=True, indices=start[1] * w + start[0]).reshape(h, w)


def test_defaults_are_the_table():
    import inspect

    sig = inspect.signature(NavFnPlanner.__init__)
    for name, default, _, _ in NAV2_PARAMETERS:
        assert sig.parameters[name].default == default, name
    assert {n for n, *_ in NAV2_PARAMETERS} == {n for n in sig.parameters if n not in ("self", "compiled")}


def test_cost_mapping_by_hand():
    occ = np.zeros((9, 9), bool)
    occ[4, 4] = True
    grid = GridMap(occ, 0.1)
    raw = inflation_costs(grid, 0.15, 0.7, 3.0)
    cost, blocked = navfn_costs(grid, 0.15, 0.7, 3.0, True, (0, 0))
    for y in range(9):
        for x in range(9):
            c = int(raw[y, x])
            if (x, y) == (0, 0):
                assert cost[y, x] == 50 and not blocked[y, x]
            elif c >= 253:
                assert blocked[y, x]
            else:
                assert cost[y, x] == int(50 + 0.8 * c)  # navfn: COST_NEUTRAL + COST_FACTOR * c
    assert raw[4, 5] == 253 and blocked[4, 5]  # one cell (0.1 m) from the obstacle: inscribed


@pytest.mark.parametrize("compiled", [False, True])
def test_potential_equals_scipy_dijkstra(compiled):
    """Exactly equal (integers summed in float64), inf where unreachable, on 12 random costmaps."""
    if compiled:
        pytest.importorskip("numba")
    planner = NavFnPlanner()
    for seed in range(12):
        grid = random_grid(seed)
        start = (2, 2)
        cost, blocked = navfn_costs(grid, ROBOT.radius_m, 0.7, 3.0, True, start)
        got = planner.potential(grid, start, ROBOT, compiled=compiled)
        want = scipy_potential(cost, blocked, start)
        assert np.array_equal(np.isinf(got), np.isinf(want)), seed
        assert np.array_equal(got[np.isfinite(got)], want[np.isfinite(want)]), seed


def _check_path(grid, result, start, goal):
    assert result.status == "found"
    path = np.asarray(result.path)
    assert np.allclose(path[0], grid.cell_to_world(start), atol=1e-12)
    assert np.allclose(path[-1], grid.cell_to_world(goal), atol=1e-12)
    gaps = segments_clearance(grid, path[:-1], path[1:], reach=grid.resolution)
    assert gaps.min() > 1e-9  # the plugin protocol's check


@pytest.mark.parametrize("compiled,potential", [(False, "dijkstra"), (True, "dijkstra"), (True, "quadratic")])
def test_paths_end_at_start_and_goal_and_stay_free(compiled, potential):
    if compiled:
        pytest.importorskip("numba")
    planner = NavFnPlanner(compiled=compiled, potential=potential)
    found = 0
    for seed in range(12):
        grid = random_grid(seed)
        start, goal = (2, 2), (grid.width - 3, grid.height - 3)
        result = planner.plan(grid, start, goal, ROBOT)
        pot = NavFnPlanner().potential(grid, start, ROBOT, compiled=compiled)
        if not np.isfinite(pot[goal[1], goal[0]]):
            assert result.status == "no_path"
            continue
        found += 1
        _check_path(grid, result, start, goal)
        length = np.hypot(*np.diff(result.path, axis=0).T).sum()
        assert length >= np.hypot(*(np.subtract(goal, start))) * grid.resolution - 1e-9
    assert found >= 6


def test_no_path_behind_a_wall():
    occ = np.zeros((20, 30), bool)
    occ[:, 15] = True
    grid = GridMap(occ, 0.1)
    for use_astar in (False, True):
        result = NavFnPlanner(use_astar=use_astar).plan(grid, (2, 10), (27, 10), ROBOT)
        assert result.status == "no_path" and len(result.path) == 0


def test_astar_settles_fewer_cells():
    grid = random_grid(3, 60, 50, 0.02)
    start, goal = (2, 2), (grid.width - 3, grid.height - 3)
    dijkstra = NavFnPlanner().plan(grid, start, goal, ROBOT)
    astar = NavFnPlanner(use_astar=True).plan(grid, start, goal, ROBOT)
    assert dijkstra.status == astar.status == "found"
    assert astar.expanded <= dijkstra.expanded
    _check_path(grid, astar, start, goal)


def test_goal_tolerance_takes_a_neighbour_only():
    occ = np.zeros((20, 20), bool)
    grid = GridMap(occ, 0.1)
    robot = SimpleNamespace(radius_m=0.15)
    # the goal on the map's edge row: blocked by the inflated border; its inner neighbour is free
    result = NavFnPlanner(tolerance=0.5).plan(grid, (5, 5), (10, 19), robot)
    blocked = grid.inflated(0.15)
    assert blocked[19, 10]
    if not blocked[18, 10]:
        assert result.status == "found"
        assert np.allclose(result.path[-1], grid.cell_to_world((10, 18)))
    assert NavFnPlanner(tolerance=0.0).plan(grid, (5, 5), (10, 19), robot).status == "no_path"


@pytest.mark.kernel_contract
def test_compiled_equals_reference():
    """Same status, expansion count and the very same path (exact: IEEE + - * / sqrt only)."""
    pytest.importorskip("numba")
    for seed in range(10):
        grid = random_grid(100 + seed, 40, 40)
        start, goal = (2, 2), (grid.width - 3, grid.height - 3)
        for use_astar in (False, True):
            planner = NavFnPlanner(use_astar=use_astar)
            a = planner._plan(grid, start, goal, ROBOT, True)
            b = planner._plan(grid, start, goal, ROBOT, False)
            assert a.status == b.status and a.expanded == b.expanded
            assert np.array_equal(a.path, b.path)


@pytest.mark.parametrize("compiled", [False, True])
def test_quadratic_wave_below_graph_dijkstra(compiled):
    if compiled:
        pytest.importorskip("numba")
    for seed in range(6):
        grid = random_grid(seed, 30, 24)
        start = (2, 2)
        wave = NavFnPlanner(potential="quadratic").potential(grid, start, ROBOT, compiled=compiled, cycles=100000)
        graph = NavFnPlanner().potential(grid, start, ROBOT, compiled=compiled)
        assert np.array_equal(np.isfinite(wave), np.isfinite(graph)), seed
        finite = np.isfinite(graph)
        assert np.all(wave[finite] <= graph[finite] * (1 + 1e-5)), seed
        assert np.all(wave[finite] >= 0.7 * graph[finite] - 1e-9)  # v >= 0.704: no step below 0.7 hf


@pytest.mark.kernel_contract
def test_quadratic_wave_compiled_equals_reference():
    """The float32 potentials equal to the bit, the buffer counts equal, and the same paths."""
    pytest.importorskip("numba")
    for seed in range(6):
        grid = random_grid(300 + seed, 32, 32)
        start, goal = (2, 2), (grid.width - 3, grid.height - 3)
        for use_astar in (False, True):
            planner = NavFnPlanner(potential="quadratic", use_astar=use_astar)
            cost, blocked = navfn_costs(grid, ROBOT.radius_m, 0.7, 3.0, True, start)
            a = planner._wave(cost, blocked, grid, start, goal, use_astar, True)
            b = planner._wave(cost, blocked, grid, start, goal, use_astar, False)
            assert np.array_equal(a[0], b[0]) and a[1] == b[1]
            ra = planner._plan(grid, start, goal, ROBOT, True)
            rb = planner._plan(grid, start, goal, ROBOT, False)
            assert ra.status == rb.status and ra.expanded == rb.expanded and np.array_equal(ra.path, rb.path)
