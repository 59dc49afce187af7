"""A*'s heuristics (global_planning/astar.py): manhattan (4-connected) and octile (8-connected)
against euclidean, the article's. The compiled kernel makes the reference's decisions with each
(the same cells, float cost and expansions, with and without the inflation cost); each finds the
same optimal cost as euclidean; on open maps a tight heuristic expands no more cells; a tight
heuristic with the other connectivity is refused, by the planner and by the config; the soadwa
profile takes the tight heuristic of its connectivity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soadwa_cli.errors import InputError
from soadwa_cli.global_planning.astar import OCTILE, astar, astar_compiled, astar_python, heuristic_value
from soadwa_cli.grids.grid import GridMap

TIGHT = [(4, "manhattan"), (8, "octile")]


def _case(rng: np.random.Generator, width: int, height: int, density: float):
    occ = rng.random((height, width)) < density
    sx, sy, gx, gy = 0, 0, width - 1, height - 1
    if rng.random() < 0.5:
        free = np.argwhere(~occ)
        if len(free) >= 2:
            (sy, sx), (gy, gx) = free[rng.choice(len(free), size=2, replace=False)]
    occ[sy, sx] = occ[gy, gx] = False
    return GridMap(occ), (int(sx), int(sy)), (int(gx), int(gy))


def _same(a, b) -> None:
    assert (a.status, a.cells, a.cost, a.expanded) == (b.status, b.cells, b.cost, b.expanded)


def _costs(rng, grid):
    from soadwa_cli.grids.inflation import inflation_costs

    return inflation_costs(GridMap(grid.occupancy, resolution=0.05), 0.1, 0.5, float(rng.choice([1.0, 3.0, 10.0])))


@pytest.mark.kernel_contract
@pytest.mark.parametrize("connectivity,heuristic", TIGHT)
@pytest.mark.parametrize("prefer_straight", [False, True])
@pytest.mark.parametrize("weighted", [False, True])
def test_compiled_equals_reference(connectivity, heuristic, prefer_straight, weighted, contract_tally):
    pytest.importorskip("numba")
    rng = np.random.default_rng(3000 + connectivity + 10 * prefer_straight + 100 * weighted)
    found = 0
    for i in range(40):
        w, h = [(30, 30), (57, 23), (16, 3), (1, 9), (45, 45)][i % 5]
        grid, start, goal = _case(rng, w, h, float(rng.choice([0.0, 0.1, 0.2, 0.3])))
        kw = dict(costs=_costs(rng, grid), cost_weight=float(rng.choice([0.5, 2.0, 7.0]))) if weighted else {}
        ref = astar_python(grid, start, goal, connectivity, prefer_straight=prefer_straight, heuristic=heuristic, **kw)
        fast = astar_compiled(grid, start, goal, connectivity, prefer_straight=prefer_straight, heuristic=heuristic,
                              **kw)
        _same(ref, fast)
        found += ref.found
        contract_tally["A* searches"] += 1
    assert found > 15


@pytest.mark.parametrize("connectivity,heuristic", TIGHT)
@pytest.mark.parametrize("weighted", [False, True])
def test_the_same_optimal_cost_as_euclidean(connectivity, heuristic, weighted):
    rng = np.random.default_rng(4000 + connectivity + 100 * weighted)
    for i in range(30):
        grid, start, goal = _case(rng, 40, 40, float(rng.choice([0.1, 0.2, 0.3])))
        kw = dict(costs=_costs(rng, grid), cost_weight=2.0) if weighted else {}
        tight = astar(grid, start, goal, connectivity, heuristic=heuristic, **kw)
        plain = astar(grid, start, goal, connectivity, **kw)
        assert tight.status is plain.status
        if plain.found:
            assert math.isclose(tight.cost, plain.cost, rel_tol=1e-12, abs_tol=1e-9)  # sums in other orders


@pytest.mark.parametrize("connectivity,heuristic", TIGHT)
def test_fewer_expansions_on_open_maps(connectivity, heuristic):
    rng = np.random.default_rng(5000 + connectivity)
    for density in (0.0, 0.0, 0.02, 0.05):
        grid, start, goal = _case(rng, 60, 45, density)
        for s, g in ((start, goal), ((0, 0), (59, 44)), ((3, 40), (55, 2))):
            if grid.occupancy[s[1], s[0]] or grid.occupancy[g[1], g[0]]:
                continue
            tight = astar(grid, s, g, connectivity, heuristic=heuristic)
            plain = astar(grid, s, g, connectivity)
            assert tight.expanded <= plain.expanded
    open_grid = GridMap(np.zeros((50, 50), bool))
    assert astar(open_grid, (0, 0), (49, 20), connectivity, heuristic=heuristic).expanded < \
        astar(open_grid, (0, 0), (49, 20), connectivity).expanded / 5  # off the diagonal (on it octile = euclidean)


def test_heuristic_values():
    assert heuristic_value("euclidean", 3, -4) == 5.0
    assert heuristic_value("manhattan", 3, -4) == 7.0
    assert heuristic_value("octile", 3, -4) == 4.0 + OCTILE * 3.0
    assert heuristic_value("octile", -4, 3) == heuristic_value("octile", 3, -4)


def test_the_octile_tie_key_orders_like_h():
    """The kernel packs floor(h * 2^17) of the octile h (astar_kernel): strictly increasing in h."""
    rng = np.random.default_rng(6)
    big, small = rng.integers(0, 32768, (2, 200_000))
    a, b = np.maximum(big, small).astype(float), np.minimum(big, small).astype(float)
    a = np.concatenate([a, [32767.0, 13860.0 + 5741.0, 5741.0]])  # near neighbours of the sqrt 2 - 1 convergents
    b = np.concatenate([b, [32767.0, 0.0, 13860.0]])
    h = np.unique(a + OCTILE * b)
    k = np.floor(h * 131072.0).astype(np.int64)
    assert np.all(np.diff(k) > 0) and k.max() < 2 ** 33


@pytest.mark.parametrize("connectivity,heuristic", [(8, "manhattan"), (4, "octile"), (4, "nearest")])
def test_a_mismatched_pair_is_refused(connectivity, heuristic):
    grid = GridMap(np.zeros((5, 5), bool))
    with pytest.raises(ValueError, match="heuristic"):
        astar(grid, (0, 0), (4, 4), connectivity, heuristic=heuristic)


def test_the_config_refuses_a_mismatched_pair():
    from soadwa_cli.experiments import schema
    from soadwa_cli.experiments.spec import GlobalPlannerConfig

    with pytest.raises(InputError, match=r"key 'global_planner': 'heuristic': heuristic 'manhattan' is for "
                                         r"4-connected moves, got connectivity 8"):
        schema.build(GlobalPlannerConfig, {"connectivity": 8, "heuristic": "manhattan"}, "global_planner", "<t>")
    assert schema.build(GlobalPlannerConfig, {"connectivity": 8, "heuristic": "octile"}, "global_planner",
                        "<t>").heuristic == "octile"


def test_profiles_choose_the_heuristic():
    from soadwa_cli.experiments.profiles import profile_defaults
    from soadwa_cli.experiments.settings import apply_profile

    assert profile_defaults("article", "global_planner")["heuristic"] == "euclidean"
    assert profile_defaults("article", "global_planner", 8)["heuristic"] == "euclidean"
    assert profile_defaults("soadwa", "global_planner")["heuristic"] == "manhattan"
    assert profile_defaults("soadwa", "global_planner", 8)["heuristic"] == "octile"
    data = apply_profile({"profile": "soadwa", "global_planner": {"connectivity": 8}}, "<t>")
    assert data["global_planner"]["heuristic"] == "octile"
    data = apply_profile({"profile": "soadwa"}, "<t>")
    assert data["global_planner"]["heuristic"] == "manhattan"
