"""The world of a trial (sim/scenario.py) and its per-scenario cache: cached and recomputed trials
are the same (timing columns aside), a cached plan reports the CPU time it was planned in, random
maps are never cached, keys are contents (a rewritten map file is read again), the cache is bounded."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.runner import TIMING_COLUMNS, TrialKey, run_experiment, run_trial
from soadwa_cli.sim import scenario
from soadwa_cli.sim.geodesic import geodesic_to_goal
from soadwa_cli.sim.scenario import ScenarioCache
from tests.limits import capped_address_space


@pytest.fixture(autouse=True)
def _fresh_cache(monkeypatch):
    """Each test starts from an empty cache of its own (and leaves the process's alone)."""
    monkeypatch.setattr(scenario, "CACHE", ScenarioCache())
    with capped_address_space(6 << 30):
        yield


def _mixed_config(small_config: Path):
    """Closed-loop scenarios with unknown cells and pedestrians, plus the small config's random map
    and fixed map (global planners only), 2 trials each."""
    t5 = load_config("table5_soa_dwa")
    keep = [s for s in t5.scenarios if s.name in ("s1_static_unknown", "s2_dynamic_unknown")]
    small = load_config(small_config)
    cfg = replace(t5, scenarios=keep, algorithms=["astar", "soa_dwa"], trials=2)
    return cfg, replace(small, trials=2)


def _table(cfg) -> pd.DataFrame:
    return run_experiment(cfg, workers=1).trials


def test_cached_trials_are_recomputed_trials(small_config, monkeypatch):
    configs = _mixed_config(small_config)
    cached = [_table(c) for c in configs]
    again = [_table(c) for c in configs]  # a repeated run in this process: all from the cache
    hits = scenario.CACHE.hits
    assert hits > 0
    monkeypatch.setattr(scenario, "CACHE", ScenarioCache(max_entries=0))  # keeps nothing: recomputes all
    fresh = [_table(c) for c in configs]
    assert scenario.CACHE.hits == 0
    for a, b, c in zip(cached, again, fresh):
        assert len(a) > 0
        pd.testing.assert_frame_equal(a.drop(columns=TIMING_COLUMNS), c.drop(columns=TIMING_COLUMNS))
        pd.testing.assert_frame_equal(b.drop(columns=TIMING_COLUMNS), c.drop(columns=TIMING_COLUMNS))


def test_a_cached_plan_reports_the_time_it_was_planned_in(small_config):
    cfg = replace(load_config(small_config), trials=3)
    t = _table(cfg)
    fixed = t[t["scenario"] == "fixed_scenario1"]
    for _, rows in fixed.groupby("algorithm"):
        times = rows["global_planning_time_s"].to_numpy()
        assert (times > 0).all() and (times == times[0]).all()  # the one plan's measured time, every trial
    plans = [v for k, (v, _) in scenario.CACHE._items.items() if k[0] == "plan"]
    assert sorted(p.time_s for p in plans) == sorted(fixed.groupby("algorithm")["planning_time_s"].first())


def test_random_maps_are_never_cached(small_config):
    cfg = replace(load_config(small_config), trials=3)
    cfg = replace(cfg, scenarios=[s for s in cfg.scenarios if s.map.random is not None])
    scenario.CACHE.clear()  # the config's validation read its fixed map
    t = _table(cfg)
    assert t["map"].str.startswith("random").all()
    assert len(scenario.CACHE) == 0
    # every trial draws its own map: the same trials in a new process order give the same rows
    again = run_trial(cfg, TrialKey(0, 2))
    rows = t[t["trial"] == 2].drop(columns=TIMING_COLUMNS).reset_index(drop=True)
    pd.testing.assert_frame_equal(pd.DataFrame(again.rows).drop(columns=TIMING_COLUMNS)[rows.columns], rows,
                                  check_dtype=False)


def test_the_geodesic_field_is_keyed_by_the_goal():
    cfg = load_config("table5_soa_dwa")
    sc = next(s for s in cfg.scenarios if s.name == "s1_static_unknown")
    grid = scenario.scenario_map(cfg, sc, np.random.default_rng(0))
    assert scenario.scenario_map(cfg, sc, np.random.default_rng(1)) is grid  # the fixed map, cached
    plan = scenario.global_plan(cfg, sc, grid, "improved_astar", cfg.global_planner)
    plan_for = lambda m: plan  # noqa: E731
    other = replace(sc, goal=(3, 25))
    assert not grid.occupancy[other.goal[1], other.goal[0]]
    a = scenario.build_episode_setup(cfg, sc, grid, np.random.default_rng(0), plan_for)
    b = scenario.build_episode_setup(cfg, other, grid, np.random.default_rng(0), plan_for)
    a2 = scenario.build_episode_setup(cfg, sc, grid, np.random.default_rng(5), plan_for)
    assert a2.geodesic is a.geodesic and a2.fields is a.fields  # cached
    assert b.geodesic is not a.geodesic and b.fields is a.fields  # another goal, the same fields
    np.testing.assert_array_equal(a.geodesic, geodesic_to_goal(grid, sc.goal))
    np.testing.assert_array_equal(b.geodesic, geodesic_to_goal(grid, other.goal))
    assert a2.start.theta != a.start.theta  # the trial's own draws are not cached


def test_the_cache_key_is_the_map_file_content(tmp_path):
    cfg = load_config("table5_soa_dwa")
    sc = next(s for s in cfg.scenarios if s.name == "s1_static_known")
    path = tmp_path / "room.txt"
    path.write_text("....\n.#..\n....\n")
    sc = replace(sc, map=replace(sc.map, file=str(path)))
    first = scenario.load_scenario_map(cfg, sc)
    assert scenario.load_scenario_map(cfg, sc) is first
    path.write_text("....\n.##.\n....\n.....\n"[:-2] + "\n")  # new content: a new size and time
    second = scenario.load_scenario_map(cfg, sc)
    assert second is not first and second.occupancy.sum() == first.occupancy.sum() + 1


def test_the_cache_is_a_bounded_lru():
    cache = ScenarioCache(max_entries=2, max_bytes=1000)
    made = []

    def make(n):
        made.append(n)
        return np.zeros(n, np.uint8)

    a = cache.get("a", lambda: make(10))
    cache.get("b", lambda: make(10))
    assert cache.get("a", lambda: make(10)) is a  # a hit, and now the most recent
    cache.get("c", lambda: make(10))  # evicts b, the least recently used
    assert len(cache) == 2 and cache.peek("b") is None and cache.peek("a") is a
    cache.get("big", lambda: make(2000))  # beyond the byte budget: returned, not kept
    assert cache.peek("big") is None
    cache.get("d", lambda: make(600))
    cache.get("e", lambda: make(600))  # 1200 bytes > 1000: d goes
    assert cache.peek("d") is None and cache.peek("e") is not None
    assert cache.get("g", lambda: make(1), keep=lambda v: False) is not None and cache.peek("g") is None
    with pytest.raises(ZeroDivisionError):
        cache.get("f", lambda: 1 / 0)
    assert cache.peek("f") is None  # a failure is not kept
    assert made == [10, 10, 10, 2000, 600, 600, 1]


def test_fields_in_tiles_are_not_kept(monkeypatch):
    """A large map's fields are tiles built as episodes reach them: never cached (memory)."""
    from soadwa_cli.grids import distance_field

    monkeypatch.setattr(distance_field, "DENSE_MAX_SUBCELLS", 1000)  # every field in tiles
    cfg = load_config("table5_soa_dwa")
    sc = next(s for s in cfg.scenarios if s.name == "s1_static_unknown")
    grid = scenario.scenario_map(cfg, sc, np.random.default_rng(0))
    plan = scenario.global_plan(cfg, sc, grid, "improved_astar", cfg.global_planner)
    a = scenario.build_episode_setup(cfg, sc, grid, np.random.default_rng(0), lambda m: plan)
    b = scenario.build_episode_setup(cfg, sc, grid, np.random.default_rng(0), lambda m: plan)
    assert a.fields.known._tiles is not None and b.fields is not a.fields
    assert b.geodesic is a.geodesic and b.world.unknown is a.world.unknown  # the rest is kept
