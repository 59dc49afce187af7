"""`soadwa bench`: how fast the hot loop is, as printed figures (never a timed test).

Step times are the median over the replayed states of the best of three timings of each state.

* ``dwa_step_default_ms``: median time of one DWA control step (window, rollouts of every
  candidate, clearance from the distance field and the pedestrians' predictions, all six critics,
  the choice) as `DWAPlanner.plan` runs it (the compiled step unless ``SOADWA_REFERENCE=1``) with
  the default window, on scenario2 with its pedestrians in sensor range;
  ``dwa_step_default_reference_ms`` the numpy reference (`DWAPlanner.plan_reference`) on the same
  states in the same run, timed alternately with it, and ``dwa_step_default_speedup`` the ratio of
  the two medians;
* ``dwa_step_5x80_ms`` (``_reference_ms``, ``_speedup``): the same with a 5 x 80 sample window and a
  3.0 s horizon at 0.1 s (31 states per rollout, counting the start), the window other public DWA
  implementations are often timed with;
* ``episode_s``: median wall time of one full SOA-DWA trial on scenario2 with pedestrians (its setup
  comes from the per-scenario cache after the first), ``episode_reference_s`` the same with every
  reference path (``SOADWA_REFERENCE=1``), timed alternately with it, and ``episode_speedup`` their
  ratio;
* ``field_planners``: the rows of the field's planners (nav2's MPPI, DWB, RPP, NavFn and Theta*),
  each module's compiled step beside its numpy reference timed in the same run, as their bench
  modules give them (:data:`FIELD_BENCH_MODULES`: ``bench_rows()``, a list of dicts with
  ``name``, ``reference_s``, ``compiled_s``, ``ratio`` and ``note``); ``field_planners_skipped``
  says which modules are not there.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from soadwa_cli.experiments.registry import get_algorithm
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.runner import TrialKey, run_trial
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning.dwa import DWAPlanner, Obstacles
from soadwa_cli.robot import RobotState

# the field's planners' bench modules (issue 24), in the order their rows are printed
FIELD_BENCH_MODULES = ("soadwa_cli.local_planning.mppi_bench", "soadwa_cli.local_planning.dwb_bench",
                       "soadwa_cli.local_planning.rpp_bench", "soadwa_cli.global_planning.planners_bench")
FIELD_ROW_KEYS = ("name", "reference_s", "compiled_s", "ratio", "note")
BENCH_CONFIG = "table4_ablation_dwa"
BENCH_SCENARIO = "s2_dynamic_unknown"


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1000)


def _episode_pair(trial, repeats: int) -> tuple[float, float]:
    """Median wall times (s) of `trial` as installed and with every reference path
    (``SOADWA_REFERENCE=1``), timed alternately, after one warm-up of each."""
    import os

    from soadwa_cli.accel import REFERENCE_ENV

    def timed(reference: bool) -> float:
        before = os.environ.get(REFERENCE_ENV)
        if reference:
            os.environ[REFERENCE_ENV] = "1"
        try:
            t0 = time.perf_counter()
            trial()
            return time.perf_counter() - t0
        finally:
            if before is None:
                os.environ.pop(REFERENCE_ENV, None)
            else:
                os.environ[REFERENCE_ENV] = before

    timed(False), timed(True)
    pairs = [(timed(False), timed(True)) for _ in range(repeats)]
    return float(np.median([a for a, _ in pairs])), float(np.median([b for _, b in pairs]))


def _episode_states(cfg, setup, waypoints):
    """Replay states of one SOA-DWA episode at which some pedestrian is within sensor range."""
    from soadwa_cli.local_planning.guidance import WaypointGuidance
    from soadwa_cli.sim.episode import run_episode
    from soadwa_cli.sim.world import Sensor

    spec = get_algorithm("soa_dwa")
    guidance = WaypointGuidance(waypoints, cfg.simulation.switch_radius_m)
    ep = run_episode(setup.world, setup.start, setup.goal, guidance, DWAPlanner(cfg.robot, cfg.dwa, spec.terms),
                     cfg.simulation, setup.geodesic)
    sensor = Sensor(cfg.simulation.sensor_range_m)
    replay = WaypointGuidance(waypoints, cfg.simulation.switch_radius_m)
    states = []
    for i in range(1, len(ep.poses) - 1):
        x, y, theta = ep.poses[i]
        seg, goal = replay.update(np.array([x, y]))
        if not ep.crowd_positions.shape[1]:
            continue
        # the walkers' recorded states, of whatever model the scenario's crowd is
        pos, vel, rad = sensor.in_range(ep.crowd_positions[i], ep.crowd_velocities[i], setup.world.crowd.radius,
                                        x, y)
        if len(pos):
            v, omega = ep.velocities[i - 1]
            states.append((RobotState(x, y, theta, v, omega), pos, vel, rad, goal, seg))
    return states


def _step_args(replayed, field):
    state, pos, vel, rad, goal, seg = replayed
    return state, Obstacles(field, pos, vel, rad), goal, seg


def field_planner_rows(modules: tuple[str, ...] = FIELD_BENCH_MODULES) -> tuple[list[dict], list[str]]:
    """The rows of each module's ``bench_rows()`` (each with the keys of :data:`FIELD_ROW_KEYS`,
    plus ``module``), and a note for each module that is not there. A module that is there and
    fails raises: that is a bug, not a missing planner."""
    import importlib
    import importlib.util

    rows, skipped = [], []
    for module in modules:
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:  # its package is missing
            found = False
        if not found:
            skipped.append(f"{module}: not installed, no rows")
            continue
        for row in importlib.import_module(module).bench_rows():
            missing = [k for k in FIELD_ROW_KEYS if k not in row]
            if missing:
                raise ValueError(f"{module}.bench_rows(): a row without {', '.join(missing)}: {row!r}")
            rows.append({**{k: row[k] for k in FIELD_ROW_KEYS}, "module": module})
    return rows, skipped


def run_bench(step_repeats: int = 3, episodes: int = 5, field_planners: bool = True) -> dict:
    """The figures of the module docstring, plus what they were measured on (without
    `field_planners`, not the field's planners' rows)."""
    from soadwa_cli.experiments.runner import build_episode_setup, guidance_waypoints, scenario_map, trial_seed_sequence
    from soadwa_cli.global_planning import plan_global

    cfg = load_config(BENCH_CONFIG)
    index = [s.name for s in cfg.scenarios].index(BENCH_SCENARIO)
    cfg = replace(cfg, algorithms=["soa_dwa"], scenarios=[cfg.scenarios[index]], trials=1, keep_trajectories=0)
    sc = cfg.scenarios[0]
    rng = np.random.default_rng(trial_seed_sequence(cfg.base_seed, 1, 0, 1, 0))
    grid = scenario_map(cfg, sc, rng)
    plans = {}

    def plan_for(method):
        return plans.setdefault(method, plan_global(grid, sc.start, sc.goal, method))

    setup = build_episode_setup(cfg, sc, grid, rng, plan_for)
    spec = get_algorithm("soa_dwa")
    waypoints = guidance_waypoints(cfg, spec, plan_for, grid)
    states = _episode_states(cfg, setup, waypoints)
    field = DistanceField(grid, grid.occupancy, cfg.simulation.field_subdivision)
    out = {}
    for key, dwa in (("dwa_step_default_ms", cfg.dwa),
                     ("dwa_step_5x80_ms", replace(cfg.dwa, v_samples=5, omega_samples=80, horizon_s=3.0, dt=0.1))):
        planner = DWAPlanner(cfg.robot, dwa, spec.terms)
        planner.plan(*_step_args(states[0], field))  # compiles (or loads) the kernel before timing
        per_state, per_state_ref = [], []
        for replayed in states:
            args = _step_args(replayed, field)
            best, best_ref = np.inf, np.inf
            for _ in range(step_repeats):  # best of a few: the step's own cost, not the machine's hiccups
                t0 = time.perf_counter()
                planner.plan(*args)
                t1 = time.perf_counter()
                planner.plan_reference(*args)
                t2 = time.perf_counter()
                best, best_ref = min(best, t1 - t0), min(best_ref, t2 - t1)
            per_state.append(best)
            per_state_ref.append(best_ref)
        step_s, ref_s = float(np.median(per_state)), float(np.median(per_state_ref))
        out[key] = round(step_s * 1000, 4)
        out[key.replace("_ms", "_reference_ms")] = round(ref_s * 1000, 4)
        out[key.replace("_ms", "_speedup")] = round(ref_s / step_s, 2)
    compiled_s, reference_s = _episode_pair(lambda: run_trial(cfg, TrialKey(0, 0)), episodes)
    out["episode_s"] = round(compiled_s, 4)
    out["episode_reference_s"] = round(reference_s, 4)
    out["episode_speedup"] = round(reference_s / compiled_s, 2)
    out["steps_timed"] = len(states)
    out["default_window"] = f"{cfg.dwa.v_samples} x {cfg.dwa.omega_samples} samples, {cfg.dwa.steps + 1} states"
    out["dwa_step_compiled"] = planner.compiled
    if field_planners:
        out["field_planners"], out["field_planners_skipped"] = field_planner_rows()
    return out
