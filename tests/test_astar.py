"""Tests for the grid A*: optimality against scipy's Dijkstra, path validity, the MovingAI
benchmark optimal lengths, failure statuses and determinism."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from soadwa_cli.global_planning.astar import AStarResult, PlanStatus, astar
from soadwa_cli.grids.formats import load_movingai, movingai_cell
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.random_maps import random_map

SQRT2 = math.sqrt(2.0)


def grid_graph(occ: np.ndarray, connectivity: int) -> csr_matrix:
    """The grid as a sparse graph: node y * width + x; diagonals only when both sides are free."""
    h, w = occ.shape
    rows, cols, costs = [], [], []
    moves = [(1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0)]
    if connectivity == 8:
        moves += [(dx, dy, SQRT2) for dx in (-1, 1) for dy in (-1, 1)]
    for y in range(h):
        for x in range(w):
            if occ[y, x]:
                continue
            for dx, dy, c in moves:
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h) or occ[ny, nx]:
                    continue
                if dx and dy and (occ[y, nx] or occ[ny, x]):
                    continue
                rows.append(y * w + x)
                cols.append(ny * w + nx)
                costs.append(c)
    return csr_matrix((costs, (rows, cols)), shape=(h * w, h * w))


def check_path(occ: np.ndarray, res: AStarResult, start, goal, connectivity: int) -> None:
    """Adjacent moves on free cells, no corner cutting, summed move cost equal to `cost`."""
    cells = res.cells
    assert cells[0] == tuple(start) and cells[-1] == tuple(goal)
    h, w = occ.shape
    total = 0.0
    for x, y in cells:
        assert 0 <= x < w and 0 <= y < h and not occ[y, x], (x, y)
    for (x0, y0), (x1, y1) in zip(cells[:-1], cells[1:]):
        dx, dy = x1 - x0, y1 - y0
        if connectivity == 4:
            assert abs(dx) + abs(dy) == 1, ((x0, y0), (x1, y1))
            total += 1.0
        else:
            assert max(abs(dx), abs(dy)) == 1, ((x0, y0), (x1, y1))
            if dx and dy:
                assert not occ[y0, x1] and not occ[y1, x0], f"corner cut at {(x0, y0)} -> {(x1, y1)}"
                total += SQRT2
            else:
                total += 1.0
    assert len(set(cells)) == len(cells)
    assert total == pytest.approx(res.cost, abs=1e-9)


def random_case(rng: np.random.Generator):
    w, h = int(rng.integers(1, 16)), int(rng.integers(1, 16))
    occ = rng.random((h, w)) < rng.uniform(0.0, 0.45)
    free = np.argwhere(~occ)
    if len(free) == 0:
        occ[0, 0] = False
        free = np.array([[0, 0]])
    sy, sx = free[rng.integers(len(free))]
    gy, gx = free[rng.integers(len(free))]
    return occ, (int(sx), int(sy)), (int(gx), int(gy))


@pytest.mark.parametrize("connectivity", [4, 8])
def test_cost_matches_dijkstra_on_random_grids(connectivity):
    rng = np.random.default_rng(100 + connectivity)
    found = no_path = 0
    for _ in range(200):
        occ, start, goal = random_case(rng)
        grid = GridMap(occ)
        w = grid.width
        dist = dijkstra(grid_graph(occ, connectivity), directed=True, indices=start[1] * w + start[0])
        expected = dist[goal[1] * w + goal[0]]
        for prefer_straight in (False, True):
            res = astar(grid, start, goal, connectivity, prefer_straight=prefer_straight)
            if np.isinf(expected):
                assert res.status is PlanStatus.NO_PATH
                assert res.cells == () and math.isinf(res.cost)
                no_path += 1
            else:
                assert res.status is PlanStatus.FOUND
                assert res.cost == pytest.approx(expected, abs=1e-9)
                check_path(occ, res, start, goal, connectivity)
                found += 1
    assert found > 100 and no_path > 10  # both branches exercised


@pytest.mark.parametrize("connectivity", [4, 8])
def test_cost_matches_dijkstra_with_blocked_override(connectivity):
    """`blocked` replaces the occupancy (the planners pass the inflated grid)."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        grid = random_map(20, 20, 25, (1, 1), (18, 18), rng, clearance=0.6)
        blocked = grid.inflated(0.6)
        dist = dijkstra(grid_graph(blocked, connectivity), indices=1 * 20 + 1)
        res = astar(grid, (1, 1), (18, 18), connectivity, blocked=blocked)
        assert res.found
        assert res.cost == pytest.approx(dist[18 * 20 + 18], abs=1e-9)
        check_path(blocked, res, (1, 1), (18, 18), connectivity)


def test_start_equals_goal():
    grid = GridMap(np.zeros((3, 3), bool))
    res = astar(grid, (1, 1), (1, 1))
    assert res.found and res.cells == ((1, 1),) and res.cost == 0.0


def test_diagonal_needs_both_sides_free():
    occ = np.zeros((2, 2), bool)
    occ[0, 1] = True  # cell (1, 0)
    grid = GridMap(occ)
    res = astar(grid, (0, 0), (1, 1), connectivity=8)
    assert res.cells == ((0, 0), (0, 1), (1, 1)) and res.cost == 2.0
    occ[1, 0] = True  # and (0, 1): diagonal squeeze between two blocked cells
    res = astar(GridMap(occ), (0, 0), (1, 1), connectivity=8)
    assert res.status is PlanStatus.NO_PATH
    res = astar(GridMap(np.zeros((2, 2), bool)), (0, 0), (1, 1), connectivity=8)
    assert res.cells == ((0, 0), (1, 1)) and res.cost == pytest.approx(SQRT2)


# ----------------------------------------------------------------------------- MovingAI benchmark

def read_scenarios(path: Path) -> list[tuple[int, int, int, int, float]]:
    """(start x, start row, goal x, goal row, optimal length) of every scenario line; skips the
    'version' header and the citation block at the end of the arena file."""
    out = []
    for line in path.read_text().splitlines():
        fields = line.split("\t")
        if len(fields) != 9:
            continue
        try:
            sx, sy, gx, gy = (int(v) for v in fields[4:8])
            opt = float(fields[8])
        except ValueError:
            continue
        out.append((sx, sy, gx, gy, opt))
    return out


@pytest.mark.parametrize("map_name,scen_name,min_count", [
    ("arena.map", "arena.map.scen", 100),
    ("random-32-32-20.map", "random-32-32-20-random-1.scen", 400),
])
def test_movingai_optimal_lengths(movingai_dir: Path, map_name, scen_name, min_count):
    grid = load_movingai(movingai_dir / map_name)
    scenarios = read_scenarios(movingai_dir / scen_name)
    assert len(scenarios) >= min_count
    mismatches = []
    for sx, sy, gx, gy, opt in scenarios:
        start, goal = movingai_cell(grid, sx, sy), movingai_cell(grid, gx, gy)
        res = astar(grid, start, goal, connectivity=8)
        if not res.found or abs(res.cost - opt) > 1e-6:
            mismatches.append((sx, sy, gx, gy, opt, res.status.value, res.cost))
    assert not mismatches, f"{len(mismatches)} of {len(scenarios)} differ, e.g. {mismatches[:5]}"


def test_movingai_spot_check_paths(movingai_dir: Path):
    grid = load_movingai(movingai_dir / "random-32-32-20.map")
    for sx, sy, gx, gy, _ in read_scenarios(movingai_dir / "random-32-32-20-random-1.scen")[:20]:
        start, goal = movingai_cell(grid, sx, sy), movingai_cell(grid, gx, gy)
        check_path(grid.occupancy, astar(grid, start, goal, connectivity=8), start, goal, 8)


# ----------------------------------------------------------------------------- statuses

@pytest.fixture
def walled() -> GridMap:
    occ = np.zeros((5, 5), bool)
    occ[2, :] = True  # a full wall at y = 2
    occ[4, 4] = True
    return GridMap(occ)


@pytest.mark.parametrize("start,goal,status", [
    ((0, 2), (0, 0), PlanStatus.START_BLOCKED),
    ((0, 0), (4, 4), PlanStatus.GOAL_BLOCKED),
    ((-1, 0), (0, 0), PlanStatus.OUT_OF_MAP),
    ((0, 0), (5, 0), PlanStatus.OUT_OF_MAP),
    ((0, 0), (0, 5), PlanStatus.OUT_OF_MAP),
    ((0, 0), (0, 4), PlanStatus.NO_PATH),
])
@pytest.mark.parametrize("connectivity", [4, 8])
def test_failure_statuses(walled, start, goal, status, connectivity):
    res = astar(walled, start, goal, connectivity)
    assert res.status is status
    assert res.cells == ()
    assert math.isinf(res.cost)
    assert not res.found


def test_bad_connectivity(walled):
    with pytest.raises(ValueError):
        astar(walled, (0, 0), (1, 0), connectivity=6)


# ----------------------------------------------------------------------------- determinism, size

@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("prefer_straight", [False, True])
def test_deterministic(connectivity, prefer_straight):
    grid = random_map(30, 30, 180, (0, 0), (29, 29), np.random.default_rng(5))
    a = astar(grid, (0, 0), (29, 29), connectivity, prefer_straight=prefer_straight)
    b = astar(grid, (0, 0), (29, 29), connectivity, prefer_straight=prefer_straight)
    assert a.found
    assert a.cells == b.cells and a.cost == b.cost and a.expanded == b.expanded


def _turns(cells) -> int:
    moves = np.diff(np.array(cells), axis=0)
    return int((np.abs(np.diff(moves, axis=0)).sum(axis=1) > 0).sum())


def test_prefer_straight_reduces_turns_on_random_maps():
    """The straight tie-break keeps the optimal cost and, summed over random maps, turns less."""
    straight = first = 0
    for seed in range(10):
        grid = random_map(30, 30, 180, (0, 0), (29, 29), np.random.default_rng(seed))
        a = astar(grid, (0, 0), (29, 29), 4, prefer_straight=True)
        b = astar(grid, (0, 0), (29, 29), 4, prefer_straight=False)
        assert a.cost == b.cost
        straight += _turns(a.cells)
        first += _turns(b.cells)
    assert straight < first


def test_prefer_straight_has_fewer_turns_on_open_grid():
    grid = GridMap(np.zeros((30, 30), bool))
    straight = astar(grid, (0, 0), (29, 29), 4, prefer_straight=True)
    first = astar(grid, (0, 0), (29, 29), 4, prefer_straight=False)
    assert straight.cost == first.cost == 58.0
    assert _turns(straight.cells) < _turns(first.cells)


def test_large_grid_plans():
    grid = random_map(300, 300, 300 * 300 // 5, (0, 0), (299, 299), np.random.default_rng(1))
    res = astar(grid, (0, 0), (299, 299), connectivity=8)
    assert res.found
    check_path(grid.occupancy, res, (0, 0), (299, 299), 8)
    res4 = astar(grid, (0, 0), (299, 299), connectivity=4)
    assert res4.found and res4.cost >= res.cost


def _two_openings() -> GridMap:
    """A 1.5 m thick wall across a 6 m x 5 m room (0.05 m cells) with a narrow opening (0.55 m)
    on the straight line from start to goal and a wide one (1.6 m) 1.4 m to the side."""
    occ = np.zeros((100, 120), bool)
    occ[:, 45:75] = True
    occ[45:56, 45:75] = False
    occ[62:94, 45:75] = False
    return GridMap(occ, resolution=0.05)


@pytest.mark.parametrize("connectivity", [4, 8])
def test_cost_aware_plan_takes_the_wide_opening(connectivity):
    from soadwa_cli.global_planning import plan_global

    grid = _two_openings()
    plain = plan_global(grid, (10, 50), (110, 50), "astar", connectivity, 0.22)
    aware = plan_global(grid, (10, 50), (110, 50), "astar", connectivity, 0.22, cost_weight=2.0)
    assert plain.found and aware.found
    assert max(y for _, y in plain.cells) <= 55  # the shorter, narrow opening
    assert min(y for x, y in aware.cells if 45 <= x < 75) >= 62  # the wide one
    assert aware.astar_cost_m > plain.astar_cost_m  # a length, longer
    assert aware.astar_cost_m == pytest.approx(
        sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(aware.cells, aware.cells[1:])) * 0.05)
    same = plan_global(grid, (10, 50), (110, 50), "astar", connectivity, 0.22, cost_weight=0.0,
                       inflation_radius=1.0, cost_scaling_factor=9.0)
    assert same.cells == plain.cells and same.expanded == plain.expanded  # weight 0: the plain search


def test_lethal_and_inscribed_cells_are_blocked_by_the_inflated_grid():
    """plan_global blocks grid.inflated(r); every cell of inflation cost 253 or 254 is blocked there."""
    from soadwa_cli.grids.inflation import INSCRIBED, inflation_costs

    rng = np.random.default_rng(4)
    for r in (0.0, 0.02, 0.025, 0.05, 0.1, 0.22, 0.3):
        grid = GridMap(rng.random((60, 70)) < 0.1, resolution=0.05)
        costs = inflation_costs(grid, r, 0.7, 3.0)
        assert not (costs[~grid.inflated(r)] >= INSCRIBED).any()
