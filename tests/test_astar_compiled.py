"""The compiled A* kernel against the pure-Python reference: the same path cell for cell, the
same cost and the same expansion count, on hundreds of seeded random grids of several sizes, in
both connectivities, with and without the straight tie-break; the failure statuses; the dispatch
rule (compiled only on large maps, the reference without numba)."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.global_planning.astar import PlanStatus, astar, astar_compiled, astar_python
from soadwa_cli.grids.grid import GridMap

astar_module = importlib.import_module("soadwa_cli.global_planning.astar")
numba = pytest.importorskip("numba")


def _grid_case(rng: np.random.Generator, width: int, height: int, density: float):
    occ = rng.random((height, width)) < density
    free = np.argwhere(~occ)
    if len(free) < 2:
        occ[0, 0] = occ[-1, -1] = False
        free = np.argwhere(~occ)
    (sy, sx), (gy, gx) = free[rng.choice(len(free), size=2, replace=len(free) < 2)]
    if rng.random() < 0.3:  # far corners: long searches with many ties
        sx, sy, gx, gy = 0, 0, width - 1, height - 1
        occ[0, 0] = occ[-1, -1] = False
    return GridMap(occ), (int(sx), int(sy)), (int(gx), int(gy))


pytestmark = pytest.mark.kernel_contract


def _same(a, b) -> None:
    assert a.status is b.status
    assert a.cells == b.cells
    assert a.cost == b.cost
    assert a.expanded == b.expanded


# sizes: tiny, the article's 30 x 30, oblong, and a few larger ones; 4 settings each
SIZES = [(w, h) for w in (1, 2, 5, 9, 16) for h in (1, 3, 8, 15)] + [(30, 30)] * 20 + [(57, 23), (23, 57)] * 5 \
    + [(80, 80)] * 6 + [(150, 120)] * 2


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("prefer_straight", [False, True])
def test_compiled_equals_reference_on_random_grids(connectivity, prefer_straight, contract_tally):
    rng = np.random.default_rng(1000 + connectivity + 10 * prefer_straight)
    n_found = 0
    for i, (w, h) in enumerate(SIZES * 2):  # 192 grids per setting, 768 in all
        grid, start, goal = _grid_case(rng, w, h, float(rng.choice([0.0, 0.1, 0.2, 0.3, 0.45])))
        ref = astar_python(grid, start, goal, connectivity, prefer_straight=prefer_straight)
        fast = astar_compiled(grid, start, goal, connectivity, prefer_straight=prefer_straight)
        _same(ref, fast)
        n_found += ref.found
        contract_tally["A* searches"] += 1
    assert n_found > 60  # many searches find a path: the comparison covers real paths


@pytest.mark.parametrize("connectivity", [4, 8])
def test_compiled_equals_reference_with_an_inflated_override(connectivity):
    rng = np.random.default_rng(7)
    for _ in range(20):
        grid, start, goal = _grid_case(rng, 40, 40, 0.1)
        blocked = grid.inflated(0.8)
        blocked[start[1], start[0]] = blocked[goal[1], goal[0]] = False
        for ps in (False, True):
            _same(astar_python(grid, start, goal, connectivity, blocked, ps),
                  astar_compiled(grid, start, goal, connectivity, blocked, ps))


def test_compiled_equals_reference_on_an_open_grid_full_of_ties():
    grid = GridMap(np.zeros((60, 60), bool))
    for connectivity in (4, 8):
        for ps in (False, True):
            _same(astar_python(grid, (0, 0), (59, 59), connectivity, prefer_straight=ps),
                  astar_compiled(grid, (0, 0), (59, 59), connectivity, prefer_straight=ps))
            _same(astar_python(grid, (30, 5), (31, 50), connectivity, prefer_straight=ps),
                  astar_compiled(grid, (30, 5), (31, 50), connectivity, prefer_straight=ps))


@pytest.mark.parametrize("start, goal, status", [
    ((0, 0), (0, 0), PlanStatus.FOUND),
    ((1, 1), (0, 0), PlanStatus.START_BLOCKED),
    ((0, 0), (1, 1), PlanStatus.GOAL_BLOCKED),
    ((-1, 0), (0, 0), PlanStatus.OUT_OF_MAP),
    ((0, 0), (9, 0), PlanStatus.OUT_OF_MAP),
    ((0, 0), (4, 4), PlanStatus.NO_PATH),
])
@pytest.mark.parametrize("connectivity", [4, 8])
def test_compiled_failure_statuses(start, goal, status, connectivity):
    occ = np.zeros((5, 5), bool)
    occ[1, 1] = True
    occ[3, :] = True  # a wall cuts the top row off
    grid = GridMap(occ)
    ref = astar_python(grid, start, goal, connectivity)
    fast = astar_compiled(grid, start, goal, connectivity)
    assert fast.status is status
    _same(ref, fast)
    with pytest.raises(ValueError):
        astar_compiled(grid, (0, 0), (2, 2), connectivity=6)


def test_the_heuristic_is_math_hypot():
    """The reference computes h as sqrt(dx*dx + dy*dy) of the exact integer offsets (what the
    kernel computes); on every offset of a 1000 x 1000 map that is math.hypot, bit for bit."""
    dy = np.arange(1000)
    for dx in range(0, 1000, 7):
        exact = np.sqrt(float(dx * dx) + (dy * dy).astype(float))
        assert exact.tolist() == [math.hypot(dx, int(y)) for y in dy]


def test_astar_dispatch(monkeypatch):
    """The kernel at every map size; the reference under SOADWA_REFERENCE=1 (or without numba)."""
    calls = []
    monkeypatch.setattr(astar_module, "astar_compiled", lambda *a, **k: calls.append("compiled") or astar_python(*a, **k))
    small = GridMap(np.zeros((30, 30), bool))
    astar(small, (0, 0), (29, 29))
    assert calls == ["compiled"]
    monkeypatch.setenv(accel.REFERENCE_ENV, "1")
    astar(small, (0, 0), (29, 29))
    assert calls == ["compiled"]  # forced reference: silently the reference


def test_large_map_compiled_equals_reference():
    """One map above the dispatch threshold (a few seconds for the reference)."""
    rng = np.random.default_rng(3)
    occ = rng.random((320, 320)) < 0.2
    occ[0, 0] = occ[-1, -1] = False
    grid = GridMap(occ)
    fast = astar(grid, (0, 0), (319, 319))
    _same(astar_python(grid, (0, 0), (319, 319)), fast)
    assert fast.found


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("prefer_straight", [False, True])
def test_compiled_equals_reference_with_costs(connectivity, prefer_straight, contract_tally):
    """Cost-weighted A* (nav2's inflation cost on random maps, several weights): the same path,
    the same float cost (the same products and sums) and the same expansions."""
    from soadwa_cli.grids.inflation import inflation_costs

    rng = np.random.default_rng(2000 + connectivity + 10 * prefer_straight)
    for i in range(40):
        w, h = [(30, 30), (57, 23), (16, 3), (80, 80)][i % 4]
        grid, start, goal = _grid_case(rng, w, h, float(rng.choice([0.05, 0.1, 0.2, 0.3])))
        grid = GridMap(grid.occupancy, resolution=0.05)
        costs = inflation_costs(grid, 0.1, 0.5, float(rng.choice([1.0, 3.0, 10.0])))
        weight = float(rng.choice([0.5, 2.0, 7.0]))
        ref = astar_python(grid, start, goal, connectivity, prefer_straight=prefer_straight, costs=costs,
                           cost_weight=weight)
        fast = astar_compiled(grid, start, goal, connectivity, prefer_straight=prefer_straight, costs=costs,
                              cost_weight=weight)
        _same(ref, fast)
        contract_tally["A* searches"] += 1


def test_costs_with_weight_zero_are_the_plain_search():
    rng = np.random.default_rng(5)
    grid, start, goal = _grid_case(rng, 40, 40, 0.2)
    costs = rng.integers(0, 253, (40, 40)).astype(np.uint8)
    for fn in (astar_python, astar_compiled):
        for connectivity in (4, 8):
            _same(fn(grid, start, goal, connectivity, costs=costs, cost_weight=0.0), fn(grid, start, goal, connectivity))


@pytest.mark.parametrize("connectivity,heuristic", [(4, "euclidean"), (4, "manhattan"), (8, "euclidean"),
                                                    (8, "octile")])
def test_compiled_equals_reference_with_big_buckets(connectivity, heuristic, contract_tally):
    """Maps of 160 x 160 from corner to corner, with and without the inflation cost (weight 2): f
    ties fill buckets of the open list with hundreds of keys (the bucket sort's introsort path:
    on these maps the 4-connected manhattan searches sort ~150 buckets above 32 keys, up to 1226,
    the 4-connected euclidean ~20 and the octile ~170; the 8-connected euclidean's stay below 30),
    and still the reference's path, cost and expansions."""
    from soadwa_cli.grids.inflation import inflation_costs

    rng = np.random.default_rng(4000 + connectivity)
    for density in (0.0, 0.1, 0.2, 0.3):
        occ = rng.random((160, 160)) < density
        occ[0, 0] = occ[-1, -1] = False
        grid = GridMap(occ)
        costs = inflation_costs(grid, 0.25, 0.7, 3.0)
        for kw in ({}, dict(costs=costs, cost_weight=2.0)):
            for prefer_straight in (False, True):
                ref = astar_python(grid, (0, 0), (159, 159), connectivity, prefer_straight=prefer_straight,
                                   heuristic=heuristic, **kw)
                fast = astar_compiled(grid, (0, 0), (159, 159), connectivity, prefer_straight=prefer_straight,
                                      heuristic=heuristic, **kw)
                _same(ref, fast)
                contract_tally["A* searches"] += 1


def test_the_bucket_sort_orders_like_lexsort():
    """The kernel's in-place bucket sort (insertion sort, introsort, its heapsort fallback) puts
    (f, t) pairs in descending (f, t) order, duplicates and presorted inputs included, and leaves
    the pairs past m alone."""
    from soadwa_cli.global_planning.astar_kernel import _heapsort_descending, _sort_descending

    rng = np.random.default_rng(9)
    stack = np.empty(3 * 64, np.int64)
    for trial in range(400):
        m = int(rng.integers(0, 1500))
        f = rng.integers(0, int(rng.integers(1, 40)), m) / 7.0
        t = rng.integers(0, int(rng.integers(1, 2000)), m).astype(np.int64)
        if trial % 4 == 0:  # presorted, ascending or descending
            order = np.lexsort((t, f))
            f, t = f[order], t[order]
            if trial % 8 == 0:
                f, t = f[::-1].copy(), t[::-1].copy()
        want = np.lexsort((t, f))[::-1]
        for sort in ("intro", "heap"):
            cf, ct = np.append(f, 9e9), np.append(t, 7)
            if sort == "intro":
                _sort_descending(cf, ct, m, stack)
            elif m:
                _heapsort_descending(cf, ct, 0, m - 1)
            assert (cf[:m] == f[want]).all() and (ct[:m] == t[want]).all()
            assert (cf[m], ct[m]) == (9e9, 7)
