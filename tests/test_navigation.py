"""Tests of replanning and recoveries (sim/navigation.py, sim/recoveries.py) and of the failure
sentences (sim/failure_reason.py), on small staged maps: an unknown wall that closes the short
way (a replan takes the long one), the same wall as a pocket the robot drives into (a recovery
and its replan get it out), and the causes a stuck episode names."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soadwa_cli import accel
from soadwa_cli.experiments.config import config_from_mapping, navigation_settings
from soadwa_cli.experiments.runner import TIMING_COLUMNS, TrialKey, run_trial
from soadwa_cli.global_planning.gaps import closed_by_margin
from soadwa_cli.grids.formats import load_map
from soadwa_cli.local_planning.guidance import WaypointGuidance
from soadwa_cli.robot import RobotConfig, RobotState
from soadwa_cli.sim.episode_record import Outcome
from soadwa_cli.sim.failure_reason import failure_sentence
from soadwa_cli.sim.navigation import NavigationConfig, NavigationRecord
from soadwa_cli.sim.world import World
from soadwa_cli.sim.recoveries import BackUp, Spin, Wait

NO_NAV = {"name": "plus_none", "base": "soa_dwa_plus", "navigation": {"replan": False, "recoveries": []}}
RECOVER_ONLY = {"name": "plus_recover", "base": "soa_dwa_plus", "navigation": {"replan": False}}


def two_ways(path: Path) -> Path:
    """30 x 14 cells of 0.5 m: a wall across the middle with a short opening (x 13-15) in front of
    the start and a far one (x 25-27); the scenarios close the short one with an unknown wall."""
    w, h = 30, 14
    g = [["."] * w for _ in range(h)]
    for x in range(w):
        g[0][x] = g[h - 1][x] = g[7][x] = "#"
    for y in range(h):
        g[y][0] = g[y][w - 1] = "#"
    for x in (13, 14, 15, 25, 26, 27):
        g[7][x] = "."
    path.write_text("\n".join("".join(r) for r in g[::-1]) + "\n")
    return path


def staged(tmp_path: Path, algorithms: list, **extra):
    two_ways(tmp_path / "two_ways.txt")
    data = {"name": "staged", "trials": 1, "algorithms": algorithms,
            "scenarios": [{"name": "closed", "kind": "static_unknown", "map": {"file": "two_ways.txt", "resolution": 0.5},
                           "start": [14, 2], "goal": [14, 11], "unknown_obstacles": [[13, 7, 15, 7]]}], **extra}
    return config_from_mapping(data, tmp_path / "staged.yaml")


def rows_by_algorithm(cfg) -> dict[str, dict]:
    return {r["algorithm"]: r for r in run_trial(cfg, TrialKey(0, 0)).rows}


@pytest.fixture(scope="module")
def closed_way(tmp_path_factory):
    cfg = staged(tmp_path_factory.mktemp("nav"), ["soa_dwa", "soa_dwa_plus", NO_NAV, RECOVER_ONLY])
    return rows_by_algorithm(cfg)


def test_a_replan_takes_the_long_way_when_an_unknown_wall_blocks_the_path(closed_way):
    plus = closed_way["soa_dwa_plus"]
    assert plus["outcome"] == "reached"
    assert plus["replans"] >= 1 and plus["recoveries"] == 0 and plus["recovery_freed"] == ""
    once = closed_way["soa_dwa"]  # the article's method plans once
    assert once["outcome"] == "stuck" and once["replans"] == 0 and once["recoveries"] == 0
    assert "the planned path is blocked by a sensed obstacle" in once["failure_reason"]
    assert "soa_dwa_plus replans" in once["failure_reason"]


def test_the_pocket_is_stuck_without_recoveries_and_left_with_them(closed_way):
    # without replanning the robot drives into the pocket the unknown wall closes
    assert closed_way["plus_none"]["outcome"] == "stuck"
    assert closed_way["plus_none"]["recoveries"] == 0
    freed = closed_way["plus_recover"]
    assert freed["outcome"] == "reached"
    assert freed["recoveries"] >= 1 and freed["replans"] >= 1  # a recovery ends with a replan
    assert freed["recovery_freed"] in ("spin", "wait", "back_up")


def test_the_counts_reach_trials_csv(tmp_path, run_cli):
    staged(tmp_path, ["soa_dwa"])  # writes the map
    (tmp_path / "c.yaml").write_text(
        "name: staged\ntrials: 1\nalgorithms:\n  - soa_dwa\n  - {name: plus_recover, base: soa_dwa_plus, "
        "navigation: {replan: false}}\nscenarios:\n  - {name: closed, kind: static_unknown, map: {file: two_ways.txt, "
        "resolution: 0.5}, start: [14, 2], goal: [14, 11], unknown_obstacles: [[13, 7, 15, 7]]}\n")
    code, _, err = run_cli("run", "c.yaml", "--out", str(tmp_path / "out"), "--workers", "1")
    assert code == 0, err
    t = pd.read_csv(tmp_path / "out" / "trials.csv").set_index("algorithm")
    assert {"replans", "recoveries", "recovery_freed"} <= set(t.columns)
    assert t.loc["soa_dwa", "recoveries"] == 0 and t.loc["soa_dwa", "replans"] == 0
    assert t.loc["plus_recover", "recoveries"] >= 1 and t.loc["plus_recover", "outcome"] == "reached"
    assert t.loc["plus_recover", "recovery_freed"] in ("spin", "wait", "back_up")


@pytest.mark.kernel_contract
def test_the_compiled_and_reference_loops_replan_and_recover_alike(tmp_path, monkeypatch):
    cfg = staged(tmp_path, ["soa_dwa_plus", RECOVER_ONLY])
    compiled = run_trial(cfg, TrialKey(0, 0)).rows
    monkeypatch.setattr(accel, "loop_compiled", lambda: False)
    reference = run_trial(cfg, TrialKey(0, 0)).rows
    for a, b in zip(compiled, reference):
        for key in a:
            if key in TIMING_COLUMNS:
                continue
            if isinstance(a[key], float) and isinstance(b[key], float) and not (math.isnan(a[key]) and math.isnan(b[key])):
                assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-9), key
            elif not (isinstance(a[key], float) and math.isnan(a[key])):
                assert a[key] == b[key], key


def test_the_article_profile_plans_once_and_the_soadwa_profile_recovers(tmp_path):
    cfg = staged(tmp_path, ["soa_dwa", "soa_dwa_plus"])
    assert navigation_settings(cfg, cfg.algorithm("soa_dwa")) == NavigationConfig()
    assert not NavigationConfig().enabled
    plus = navigation_settings(cfg, cfg.algorithm("soa_dwa_plus"))
    assert plus.replan and plus.recoveries == ("spin", "wait", "back_up")  # nav2's order


# ----------------------------------------------------------------------------- the behaviours

def drive(behaviour, state: RobotState, dt: float = 0.1, clearance=lambda x, y: 10.0, limit: int = 500):
    """Run a behaviour to its end; the states it drove through."""
    states = [state]
    for _ in range(limit):
        cmd = behaviour.command(state, clearance)
        if cmd is None:
            return states
        v, w = cmd
        state = RobotState(state.x + v * dt * math.cos(state.theta), state.y + v * dt * math.sin(state.theta),
                           state.theta + w * dt, v, w)
        states.append(state)
    raise AssertionError("the behaviour never ended")


def within_limits(states, robot: RobotConfig, dt: float = 0.1) -> bool:
    return all(abs(b.v - a.v) <= robot.max_accel * dt * (1 + 1e-9) and abs(b.omega - a.omega)
               <= robot.max_yaw_accel * dt * (1 + 1e-9) for a, b in zip(states, states[1:]))


def test_spin_turns_by_its_angle_within_the_limits_and_stops():
    robot = RobotConfig()
    states = drive(Spin(robot, 0.1, 1.57, -1.0), RobotState(0, 0, 0, 0, 0))
    assert states[-1].v == 0 and states[-1].omega == 0
    assert states[-1].theta == pytest.approx(-1.57, abs=0.25)  # braking to rest within a step's turn
    assert within_limits(states, robot) and all(abs(s.x) < 1e-12 for s in states)


def test_back_up_reverses_its_distance_and_stops_before_a_wall_behind():
    robot = RobotConfig()
    states = drive(BackUp(robot, 0.1, 0.30, 0.15, lambda seg: 10.0), RobotState(0, 0, 0, 0, 0))
    assert states[-1].x == pytest.approx(-0.30, abs=0.03) and states[-1].v == 0
    assert within_limits(states, robot)
    # a wall 0.45 m behind (x = -0.45): the segment behind the robot comes within radius + 2 cm of it
    wall = BackUp(robot, 0.1, 0.30, 0.15, lambda seg: 0.45 + float(np.min(seg[:, 0])))
    states = drive(wall, RobotState(0, 0, 0, 0, 0))
    assert wall.aborted and states[-1].x > -0.30 and min(0.45 + s.x for s in states) >= robot.radius_m + 0.02


def test_wait_stops_and_stands_for_its_time():
    robot = RobotConfig()
    states = drive(Wait(robot, 0.1, 2.0), RobotState(0, 0, 0, 0.5, 0.0))
    assert states[-1].v == 0 and within_limits(states, robot)
    assert (len(states) - 1) * 0.1 == pytest.approx(2.0 + 0.1, abs=0.11)


# ----------------------------------------------------------------------------- the failure sentences

def run_rows(tmp_path: Path, data: dict) -> dict[str, dict]:
    return rows_by_algorithm(config_from_mapping({"name": "c", "trials": 1, **data}, tmp_path / "c.yaml"))


def gap_map(path: Path, cells: int = 13) -> Path:
    """4 m x 4 m of 5 cm cells, a wall across with a gap of `cells` cells (13: 0.65 m)."""
    occ = np.zeros((80, 80), bool)
    occ[40, :] = True
    occ[40, 34:34 + cells] = False
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    np.save(path, occ)
    return path


def test_stuck_in_a_narrow_gap_names_the_gap_and_the_radius_that_passes(tmp_path):
    gap_map(tmp_path / "gap.npy")
    rows = run_rows(tmp_path, {"algorithms": ["soa_dwa", "soa_dwa_plus"], "scenarios": [
        {"name": "gap", "map": {"file": "gap.npy", "resolution": 0.05}, "start": [40, 15], "goal": [40, 65]}]})
    # soadwa's plan keeps the DWA's margin: it closes the gap before any driving, and says why
    plus = rows["soa_dwa_plus"]
    assert plus["outcome"] == "no_path" and "steps" not in plus  # no episode
    assert plus["failure_reason"] == (
        "global planner: no_path: every way to the goal passes a gap narrower than 0.70 m, which a 0.3 m robot passes "
        "with less than the local planner's 0.05 m to both sides; a smaller --robot-radius, or "
        "global_planner.plan_margin_m: 0 to try it anyway")
    row = rows["soa_dwa"]  # the article's A* plans through it, and the DWA sticks there
    assert row["outcome"] == "stuck"
    reason = row["failure_reason"]
    assert "stuck in a 0.65 m gap at (2.00, 1.98) that a 0.30 m robot passes with 24 mm to spare" in reason, reason
    assert "try --robot-radius 0.27 or less" in reason


def u_trap(path: Path) -> Path:
    """A U of walls opening towards the start, the goal behind its bottom: the local minimum of a
    DWA that heads for the goal."""
    w, h = 24, 16
    g = [["."] * w for _ in range(h)]
    for x in range(w):
        g[0][x] = g[h - 1][x] = "#"
    for y in range(h):
        g[y][0] = g[y][w - 1] = "#"
    for x in range(8, 16):
        g[10][x] = "#"
    for y in range(6, 11):
        g[y][8] = g[y][15] = "#"
    path.write_text("\n".join("".join(r) for r in g[::-1]) + "\n")
    return path


def test_a_local_minimum_names_the_recoveries_tried_or_the_algorithm_that_has_them(tmp_path):
    u_trap(tmp_path / "u.txt")
    rows = run_rows(tmp_path, {"algorithms": ["dwa", {"name": "dwa_rec", "base": "dwa", "navigation": {
        "recoveries": ["spin", "wait"], "max_recoveries": 2}}], "scenarios": [
        {"name": "u", "map": {"file": "u.txt", "resolution": 0.5}, "start": [12, 2], "goal": [12, 13],
         "start_heading_deg": 90, "perturbation": {"heading_deg": 0}}]})
    assert rows["dwa"]["outcome"] == "stuck"
    assert "a local minimum at (" in rows["dwa"]["failure_reason"]
    assert "this algorithm neither replans nor recovers; soa_dwa_plus does" in rows["dwa"]["failure_reason"]
    rec = rows["dwa_rec"]
    assert rec["outcome"] == "stuck" and rec["recoveries"] == 2 and rec["replans"] == 0  # dwa has no path to replan
    assert "after 2 recoveries (spin, wait); none of them freed the robot" in rec["failure_reason"]


def sentence(tmp_path: Path, revealed_cells, record=None, goal_cell=(14, 11)) -> str:
    """The failure sentence of a robot stuck at (7, 3) m below the closed short way of two_ways."""
    grid = load_map(two_ways(tmp_path / "two_ways.txt"), resolution=0.5)
    unknown = np.zeros_like(grid.occupancy)
    for x, y in revealed_cells:
        unknown[y, x] = True
    world = World(grid, unknown)
    goal = np.array(grid.cell_to_world(goal_cell))
    guidance = WaypointGuidance(np.array([[7.0, 1.0], [7.0, 3.5], goal]), 1.0)
    return failure_sentence(Outcome.STUCK, "no progress for 10 s near (7.00, 3.00)", world, unknown.copy(), guidance,
                            0.3, np.array([7.0, 3.0]), goal, record)


def test_a_goal_region_blocked_by_a_sensed_obstacle_is_named(tmp_path):
    reason = sentence(tmp_path, [(15, 11)], NavigationRecord(failed_replans=1, last_failed_status="goal_blocked"))
    assert reason.startswith("no progress for 10 s near (7.00, 3.00): goal region blocked by a sensed obstacle: "
                             "the goal (7.00, 5.50) keeps 0.25 m from it, less than the robot's 0.3 m radius")


def test_no_way_on_the_sensed_map_is_named(tmp_path):
    closed = [(x, 7) for x in (13, 14, 15, 25, 26, 27)]
    reason = sentence(tmp_path, closed, NavigationRecord(failed_replans=2, last_failed_status="no_path",
                                                         recoveries=["spin"]))
    assert "no way to the goal on the map as sensed (replanning: no_path) after 1 recovery (spin)" in reason


def test_a_path_blocked_by_a_sensed_obstacle_is_named_for_an_algorithm_that_plans_once(tmp_path):
    reason = sentence(tmp_path, [(13, 7), (14, 7), (15, 7)])
    assert "the planned path is blocked by a sensed obstacle near (7.00, 3.00)" in reason
    assert "this algorithm plans once; soa_dwa_plus replans on the map as sensed" in reason


def test_plan_says_before_any_driving_that_the_gap_is_too_narrow(tmp_path, run_cli):
    path = gap_map(tmp_path / "gap.npy")
    args = ("plan", "--map", str(path), "--resolution", "0.05", "--start", "40,15", "--goal", "40,65", "--json")
    code, out, err = run_cli(*args, "--profile", "soadwa")
    data = json.loads(out)
    assert code == 1 and data["status"] == "no_path"
    assert data["warnings"] == [f"warning: no_path: {closed_by_margin(0.3, 0.05)}"] and err.strip() == data["warnings"][0]
    code, out, _ = run_cli(*args)  # the article's A* finds the way, and warns of the gap
    assert code == 0 and json.loads(out)["warnings"][0].startswith("warning: the path passes a gap about 0.65 m wide")
    wide = gap_map(tmp_path / "wide.npy", 15)  # 0.75 m: the soadwa plan passes it
    code, out, _ = run_cli("plan", "--map", str(wide), *args[3:], "--profile", "soadwa")
    assert code == 0 and json.loads(out)["status"] == "found"
