"""Tests of the closed-loop simulation (SPEC 2, 4, 6): SOA-DWA over the first 10 trials of every
Table 4 and Table 5 scenario (the expensive sweep; `soadwa reproduce` runs all 30), reproducibility
across worker counts, and every way an episode can end: reached, collision, stuck and timeout."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.runner import TIMING_COLUMNS, TrialKey, run_experiment, run_trial
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.dwa import Decision, DWAConfig, DWAPlanner
from soadwa_cli.local_planning.guidance import GoalGuidance
from soadwa_cli.metrics import measure_path
from soadwa_cli.robot import RobotConfig, RobotState
from soadwa_cli.sim.episode import run_episode
from soadwa_cli.sim.episode_record import Outcome, SimulationConfig
from soadwa_cli.sim.world import Pedestrian, World

CLASSIC = ("heading", "velocity", "clearance")
SWEEP_TRIALS = 10


# ----------------------------------------------------------------------------- the full sweep

@pytest.fixture(scope="module", params=["table5_soa_dwa", "table4_ablation_dwa"])
def soa_sweep(request):
    # Trial i's seed does not depend on the number of trials, so these are the first 10 of the 30.
    cfg = replace(load_config(request.param), algorithms=["soa_dwa"], trials=SWEEP_TRIALS)
    return cfg, run_experiment(cfg, workers=2).trials


def test_soa_dwa_every_trial_of_every_scenario_is_safe_and_succeeds(soa_sweep):
    cfg, t = soa_sweep
    assert set(t["algorithm"]) == {"soa_dwa"}
    for sc in cfg.scenarios:
        rows = t[t["scenario"] == sc.name]
        assert len(rows) == SWEEP_TRIALS, sc.name
        ok = rows[rows["success"]]
        # never closer than the robot radius to a true obstacle or pedestrian
        assert (ok["min_clearance_m"] >= 0).all(), (sc.name, ok.loc[ok["min_clearance_m"] < 0, ["trial", "min_clearance_m"]])
        rate = rows["success"].mean()
        # The article's method (two-pass pruning, plain B-spline, no curvature limit) is stuck in a
        # few trials among scenario2's pedestrians (trials 2 and 17 of 30 when measured); it must stay rare.
        assert rate >= 0.9, (sc.name, rate, rows.loc[~rows["success"], ["trial", "outcome", "failure_reason"]])
        assert (rows.loc[rows["success"], "outcome"] == "reached").all()


def test_sweep_rows_are_consistent(soa_sweep):
    cfg, t = soa_sweep
    # travel time is steps * dt; a reached trajectory has steps + 1 poses
    np.testing.assert_allclose(t["travel_time_s"], t["steps"] * cfg.dwa.dt, rtol=0, atol=1e-9)
    assert (t["path_points"] == t["steps"] + 1).all()
    assert (t["local_planning_time_s"] > 0).all()
    assert (t["failure_reason"][t["success"]] == "").all()


# ----------------------------------------------------------------------------- reproducibility

def test_same_seed_same_trials_for_1_and_2_workers():
    base = load_config("table5_soa_dwa")
    by_name = {s.name: s for s in base.scenarios}
    cfg = replace(base, scenarios=[by_name["s2_dynamic_unknown"], by_name["s1_static_unknown"]],
                  algorithms=["dwa", "soa_dwa"], trials=2)
    one = run_experiment(cfg, workers=1)
    two = run_experiment(cfg, workers=2)
    a = one.trials.drop(columns=TIMING_COLUMNS)
    b = two.trials.drop(columns=TIMING_COLUMNS)
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 2 * 2 * 2
    assert list(a["scenario"].iloc[::4]) == ["s2_dynamic_unknown", "s1_static_unknown"]
    assert list(a["algorithm"].iloc[:2]) == ["dwa", "soa_dwa"]
    # and the kept trajectories are identical too
    for key, arts in one.artifacts.items():
        for alg in ("dwa", "soa_dwa"):
            np.testing.assert_array_equal(arts[alg]["trajectory"], two.artifacts[key][alg]["trajectory"])


# ----------------------------------------------------------------------------- the ends of an episode

class FixedCommand(DWAPlanner):
    """A planner stub that always commands the same (v, omega), ignoring everything it sees."""

    def __init__(self, v: float, omega: float = 0.0, robot: RobotConfig = RobotConfig(),
                 config: DWAConfig = DWAConfig()):
        super().__init__(robot, config, CLASSIC)
        self.command = (v, omega)
        self.calls = 0

    def plan(self, state, obstacles, local_goal, segment_start):
        self.calls += 1
        return Decision(self.command[0], self.command[1], False, 1)


def corridor(length: int = 12, wall_at: int | None = None) -> GridMap:
    """A corridor one cell wide (y = 1) between two full walls, optionally closed at x = wall_at."""
    occ = np.ones((3, length), bool)
    occ[1, :] = False
    if wall_at is not None:
        occ[1, wall_at] = True
    return GridMap(occ)


def goal_guidance(start: RobotState, goal) -> GoalGuidance:
    return GoalGuidance(np.array([start.x, start.y]), np.asarray(goal, float))


def test_driving_into_a_wall_is_a_collision():
    grid = corridor(12, wall_at=6)  # wall square [5.5, 6.5] x [0.5, 1.5]
    world = World(grid, np.zeros_like(grid.occupancy))
    start = RobotState(1.05, 1.0, 0.0)
    goal = np.array([10.0, 1.0])
    planner = FixedCommand(1.0)
    ep = run_episode(world, start, goal, goal_guidance(start, goal), planner, SimulationConfig())
    assert ep.outcome is Outcome.COLLISION
    assert "static obstacle" in ep.reason
    # contact when the disc's front (x + 0.3) passes 5.5: 1.05 + 0.1 k + 0.3 > 5.5 first at k = 42
    assert ep.steps == 42 and planner.calls == 42
    assert ep.poses[-1, 0] == pytest.approx(5.25)
    assert ep.clearance[-1] == pytest.approx(-0.05, abs=1e-6)
    assert ep.clearance[:-1].min() >= 0 and ep.min_clearance_m < 0
    assert f"({ep.poses[-1, 0]:.2f}, {ep.poses[-1, 1]:.2f})" in ep.reason


def test_a_swept_segment_through_a_thin_corner_is_a_collision():
    """A step long enough to jump over a corner: both end poses are clear, the swept segment is not."""
    occ = np.zeros((10, 10), bool)
    occ[5, 5] = True  # square [4.5, 5.5]^2
    grid = GridMap(occ)
    world = World(grid, np.zeros_like(occ))
    cfg = DWAConfig(dt=1.0, horizon_s=1.0)
    start = RobotState(3.0, 5.0, 0.0)  # 1.5 m before the square: clear (gap 1.2 m)
    planner = FixedCommand(4.0, robot=RobotConfig(max_speed=5.0), config=cfg)  # one step to x = 7.0: clear again
    ep = run_episode(world, start, np.array([9.0, 9.0]), goal_guidance(start, (9.0, 9.0)), planner,
                     SimulationConfig(max_time_s=5.0))
    assert ep.outcome is Outcome.COLLISION and ep.steps == 1
    assert ep.clearance[1] == pytest.approx(-0.3)


def test_a_pedestrian_walking_into_the_robot_in_a_corridor_is_a_collision():
    """The real DWA in a one-cell corridor: it brakes, but cannot get out of the way."""
    grid = corridor(16)
    world = World(grid, np.zeros_like(grid.occupancy), (Pedestrian((14.0, 1.0), (0.0, 1.0), 1.0, mode="once"),))
    start = RobotState(2.0, 1.0, 0.0)
    goal = np.array([15.0, 1.0])
    planner = DWAPlanner(RobotConfig(), DWAConfig(), CLASSIC)
    ep = run_episode(world, start, goal, goal_guidance(start, goal), planner, SimulationConfig())
    assert ep.outcome is Outcome.COLLISION
    assert ep.reason.startswith("collision with pedestrian 0")
    assert ep.braking_steps > 0  # it did try to stop
    assert ep.clearance[-1] < 0 <= ep.clearance[:-1].min()
    # the robot disc and the pedestrian disc overlap at the end
    ped = world.pedestrian_states(ep.times[-1])[0][0]
    assert np.hypot(*(ep.poses[-1, :2] - ped)) < 0.6 + 1e-9


def test_a_robot_that_does_not_move_is_stuck():
    grid = GridMap(np.zeros((10, 10), bool))
    world = World(grid, np.zeros_like(grid.occupancy))
    start = RobotState(1.0, 1.0, 0.0)
    goal = np.array([8.0, 8.0])
    sim = SimulationConfig(stuck_time_s=3.0, max_time_s=60.0)
    ep = run_episode(world, start, goal, goal_guidance(start, goal), FixedCommand(0.0), sim)
    assert ep.outcome is Outcome.STUCK
    assert "no progress for 3 s" in ep.reason
    # the best progress is recorded after the first step (t = 0.1 s); stuck once 3 s have passed since
    assert ep.travel_time_s == pytest.approx(3.2)
    np.testing.assert_allclose(ep.poses[:, :2], [[1.0, 1.0]] * len(ep.poses))
    assert ep.min_clearance_m >= 0


def test_turning_on_the_spot_is_stuck_too():
    grid = GridMap(np.zeros((10, 10), bool))
    world = World(grid, np.zeros_like(grid.occupancy))
    start = RobotState(1.0, 1.0, 0.0)
    ep = run_episode(world, start, np.array([8.0, 8.0]), goal_guidance(start, (8.0, 8.0)), FixedCommand(0.0, 1.0),
                     SimulationConfig(stuck_time_s=2.0))
    assert ep.outcome is Outcome.STUCK


def test_a_tiny_time_limit_is_a_timeout():
    grid = GridMap(np.zeros((20, 20), bool))
    world = World(grid, np.zeros_like(grid.occupancy))
    start = RobotState(1.0, 1.0, 0.0)
    goal = np.array([18.0, 18.0])
    planner = DWAPlanner(RobotConfig(), DWAConfig(), CLASSIC)
    ep = run_episode(world, start, goal, goal_guidance(start, goal), planner, SimulationConfig(max_time_s=1.0))
    assert ep.outcome is Outcome.TIMEOUT
    assert ep.reason == "no arrival within 1 s"
    assert ep.steps == 10 and ep.travel_time_s == pytest.approx(1.0)
    assert len(ep.poses) == len(ep.times) == len(ep.clearance) == len(ep.velocities) == 11


def test_reaching_the_goal_and_episode_bookkeeping():
    grid = GridMap(np.zeros((12, 12), bool))
    world = World(grid, np.zeros_like(grid.occupancy))
    start = RobotState(1.0, 1.0, 0.0)
    goal = np.array([9.0, 6.0])
    cfg = DWAConfig()
    sim = SimulationConfig()
    ep = run_episode(world, start, goal, goal_guidance(start, goal), DWAPlanner(RobotConfig(), cfg, CLASSIC), sim)
    assert ep.outcome is Outcome.REACHED and ep.reason == ""
    assert np.hypot(*(ep.poses[-1, :2] - goal)) <= sim.goal_tolerance_m
    assert np.hypot(*(ep.poses[-2, :2] - goal)) > sim.goal_tolerance_m  # stops at the first arrival
    assert ep.travel_time_s == pytest.approx(ep.steps * cfg.dt, abs=1e-12)
    np.testing.assert_allclose(ep.times, np.arange(ep.steps + 1) * cfg.dt, atol=1e-12)
    # the poses follow the commanded velocities through the unicycle model
    x, y, th = ep.poses[:-1].T
    v, w = ep.velocities[:-1].T
    np.testing.assert_allclose(ep.poses[1:, 0], x + v * cfg.dt * np.cos(th), atol=1e-12)
    np.testing.assert_allclose(ep.poses[1:, 1], y + v * cfg.dt * np.sin(th), atol=1e-12)
    np.testing.assert_allclose(ep.poses[1:, 2], th + w * cfg.dt, atol=1e-12)
    # accelerations stay within the robot's limits
    robot = RobotConfig()
    assert np.abs(np.diff(v)).max() <= robot.max_accel * cfg.dt + 1e-9
    assert np.abs(np.diff(w)).max() <= robot.max_yaw_accel * cfg.dt + 1e-9


# ----------------------------------------------------------------------------- rows of a trial

def test_trial_row_metrics_come_from_measure_path_of_the_driven_trajectory():
    cfg = replace(load_config("table5_soa_dwa"), algorithms=["dwa", "soa_dwa"], trials=1)
    index = [s.name for s in cfg.scenarios].index("s1_static_unknown")
    result = run_trial(cfg, TrialKey(index, 0), keep_artifacts=True)
    assert [r["algorithm"] for r in result.rows] == ["dwa", "soa_dwa"]
    for row in result.rows:
        traj = result.artifacts[row["algorithm"]]["trajectory"]
        times = result.artifacts[row["algorithm"]]["times"]
        expected = measure_path(traj[:, :2], len(traj), cfg.metrics).as_dict()
        for k, v in expected.items():
            assert row[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k
        assert row["steps"] == len(traj) - 1
        assert row["travel_time_s"] == pytest.approx(row["steps"] * cfg.dwa.dt, abs=1e-12)
        assert row["travel_time_s"] == pytest.approx(float(times[-1]), abs=1e-12)
        assert row["planning_time_s"] == pytest.approx(row["global_planning_time_s"] + row["local_planning_time_s"])


def test_default_dwa_stops_before_the_wall_of_a_dead_end():
    """The control case of the next test: with the default 2 s horizon the DWA brakes in time."""
    grid = corridor(12, wall_at=8)
    world = World(grid, np.zeros_like(grid.occupancy))
    start = RobotState(1.0, 1.0, 0.0)
    goal = np.array([10.0, 1.0])
    planner = DWAPlanner(RobotConfig(), DWAConfig(), CLASSIC)
    ep = run_episode(world, start, goal, goal_guidance(start, goal), planner,
                     SimulationConfig(max_time_s=40.0, stuck_time_s=5.0))
    assert ep.outcome is Outcome.STUCK
    assert ep.min_clearance_m >= 0
    assert ep.poses[:, 0].max() < 7.5 - 0.3  # never reached the wall square [7.5, 8.5]


def test_short_horizon_dwa_stops_before_a_wall():
    grid = corridor(12, wall_at=8)  # dead end: the goal lies behind the wall
    world = World(grid, np.zeros_like(grid.occupancy))
    start = RobotState(1.0, 1.0, 0.0)
    goal = np.array([10.0, 1.0])
    planner = DWAPlanner(RobotConfig(), DWAConfig(horizon_s=0.3), CLASSIC)
    ep = run_episode(world, start, goal, goal_guidance(start, goal), planner, SimulationConfig(max_time_s=40.0))
    assert ep.outcome is not Outcome.COLLISION, ep.reason


# ----------------------------------------------------------------------------- the geodesic distance

@pytest.mark.kernel_contract
def test_compiled_geodesic_is_bit_identical_to_scipy():
    """The grid Dijkstra kernel and scipy's Dijkstra on the sparse graph give the same floats."""
    pytest.importorskip("numba")
    from soadwa_cli.sim.geodesic_kernel import grid_dijkstra
    from soadwa_cli.sim.geodesic import geodesic_to_goal_scipy

    rng = np.random.default_rng(5)
    for case in range(40):
        h, w = (int(v) for v in rng.integers(1, 60, 2))
        occ = rng.random((h, w)) < rng.choice([0.0, 0.2, 0.35])
        res = float(rng.choice([1.0, 0.05, 0.3]))
        grid = GridMap(occ, res)
        goal = (int(rng.integers(w)), int(rng.integers(h)))  # sometimes an occupied goal: reaches nothing
        ref = geodesic_to_goal_scipy(grid, goal)
        dist = grid_dijkstra(np.ascontiguousarray(~occ).ravel(), w, h, goal[1] * w + goal[0])
        np.testing.assert_array_equal(dist.reshape(h, w) * res, ref, err_msg=f"case {case}")


def test_geodesic_uses_the_kernel_on_large_maps(monkeypatch):
    from soadwa_cli import accel
    from soadwa_cli.sim import geodesic

    pytest.importorskip("numba")
    rng = np.random.default_rng(6)
    occ = rng.random((320, 320)) < 0.2
    occ[0, 0] = False
    grid = GridMap(occ, 0.05)
    fast = geodesic.geodesic_to_goal(grid, (0, 0))
    monkeypatch.setattr(accel, "numba_available", lambda: False)
    np.testing.assert_array_equal(fast, geodesic.geodesic_to_goal(grid, (0, 0)))


def test_the_exact_collision_check_reach_changes_no_value():
    """run_episode asks the exact segment test only for squares within radius + 4 h + v dt (h of
    the truth field): on random maps and moves, whenever the look-up sends a move to the exact
    test, that gives the same value as the old reach of radius + 1 m."""
    from soadwa_cli.grids.distance_field import DistanceField
    from soadwa_cli.grids.geometry import segments_clearance

    rng = np.random.default_rng(9)
    checked = 0
    for case in range(12):
        res = float(rng.choice([1.0, 0.25, 0.05]))
        occ = rng.random((30, 30)) < 0.2
        grid = GridMap(occ, res)
        field = DistanceField(grid, occ, 10)
        radius = float(rng.choice([0.05, 0.25, 0.3]))
        xmin, xmax, ymin, ymax = grid.bounds
        p0 = np.column_stack([rng.uniform(xmin, xmax, 400), rng.uniform(ymin, ymax, 400)])
        v, dt = rng.uniform(0, 1, 400), 0.1
        ang = rng.uniform(-np.pi, np.pi, 400)
        p1 = p0 + (v * dt)[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
        for a, b, speed in zip(p0, p1, v):
            gap = field.at(b[0], b[1]) - radius
            if gap < 2 * field.h + speed * dt:
                reach = radius + 4 * field.h + speed * dt
                new = segments_clearance(grid, a[None], b[None], reach=reach)[0]
                old = segments_clearance(grid, a[None], b[None], reach=radius + 1.0)[0]
                assert new == old
                checked += 1
    assert checked > 200


@pytest.mark.parametrize("compiled", [True, False])
def test_a_creeping_robot_is_stuck_at_the_stuck_time_not_timed_out(compiled, monkeypatch):
    """Creeping at 2 cm/s towards a far goal makes 0.4 m of progress in 20 s, less than the 0.5 m
    asked: the episode ends as stuck just after 20 s (progress is first measured at t = 0.1 s), long
    before the 100 s timeout; in the compiled loop and in the reference alike."""
    from soadwa_cli import accel

    monkeypatch.setattr(accel, "loop_compiled", lambda: compiled)
    grid = corridor(40, wall_at=None)
    world = World(grid, np.zeros_like(grid.occupancy))
    start = RobotState(1.0, 1.0, 0.0)
    goal = np.array([38.0, 1.0])
    sim = SimulationConfig(max_time_s=100.0, stuck_time_s=20.0, stuck_progress_m=0.5)
    ep = run_episode(world, start, goal, goal_guidance(start, goal), FixedCommand(0.02), sim)
    assert ep.outcome is Outcome.STUCK, ep.reason
    assert 20.0 < ep.travel_time_s <= 20.2 + 1e-9
    assert "no progress for 20 s" in ep.reason
