"""Collisions are checked swept over each step, not only at its end (SPEC 2, 4): the exact minimum
distance of two linear motions, and an episode in which robot and pedestrian pass through each
other between two control steps."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.dwa import Decision, DWAConfig, DWAPlanner, Obstacles
from soadwa_cli.local_planning.guidance import GoalGuidance
from soadwa_cli.robot import RobotConfig, RobotState
from soadwa_cli.sim.episode import _pedestrian_gap, run_episode
from soadwa_cli.sim.episode_record import Outcome, SimulationConfig
from soadwa_cli.sim.failure import FAILURE_COLUMNS, StepInputs, dominant_term
from soadwa_cli.sim.world import Pedestrian, World


def test_gap_of_two_linear_motions_is_their_closest_approach():
    # head-on swap: both ends are 2 m apart, the middle of the step is a meeting
    gap = _pedestrian_gap(np.array([[0.0, 0.0]]), np.array([[2.0, 0.0]]), np.array([[2.0, 0.0]]),
                          np.array([[0.0, 0.0]]), 0.6)
    assert gap[0] == pytest.approx(-0.6)
    # parallel motion keeps its distance
    gap = _pedestrian_gap(np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]), np.array([[0.0, 2.0]]),
                          np.array([[1.0, 2.0]]), 0.6)
    assert gap[0] == pytest.approx(1.4)
    # crossing paths at right angles, passing the crossing at different times
    gap = _pedestrian_gap(np.array([[-1.0, 0.0]]), np.array([[1.0, 0.0]]), np.array([[0.0, -3.0]]),
                          np.array([[0.0, -1.0]]), 0.0)
    # relative position (-1, 3) + s (2, -2): closest at s = 1 -> (1, 1): distance sqrt 2
    assert gap[0] == pytest.approx(np.sqrt(2.0))


class Straight(DWAPlanner):
    def __init__(self, v, config):
        super().__init__(RobotConfig(max_speed=5.0), config, ("heading", "velocity", "clearance"))
        self.v = v

    def plan(self, state, obstacles, local_goal, segment_start):
        return Decision(self.v, 0.0, False, 1)


def test_passing_through_a_pedestrian_between_two_steps_is_a_collision():
    """With 1 s steps the robot (4 m/s) and a pedestrian (4 m/s towards it) swap places within one
    step: both step ends are 3 m apart, but they met half-way."""
    grid = GridMap(np.zeros((5, 20), bool))
    ped = Pedestrian((8.0, 2.0), (0.0, 2.0), 4.0, mode="once")
    world = World(grid, np.zeros_like(grid.occupancy), (ped,))
    start = RobotState(5.0, 2.0, 0.0)  # 3 m from the pedestrian
    cfg = DWAConfig(dt=1.0, horizon_s=1.0)
    ep = run_episode(world, start, np.array([18.0, 2.0]), GoalGuidance(np.array([5.0, 2.0]), np.array([18.0, 2.0])),
                     Straight(4.0, cfg), SimulationConfig(max_time_s=5.0, sensor_range_m=10.0))
    end_gap = np.hypot(*(ep.poses[1, :2] - world.pedestrian_states(1.0)[0][0])) - 0.6
    assert end_gap > 2.0  # nothing touches at the step's end...
    assert ep.outcome is Outcome.COLLISION and ep.steps == 1  # ...but the swept check finds the meeting
    assert ep.reason.startswith("collision with pedestrian 0")


# ----------------------------------------------------------------------------- failure explanations

def test_a_pedestrian_collision_is_explained():
    """The head-on swap above: the robot drove at 4 m/s into a pedestrian walking straight at it."""
    grid = GridMap(np.zeros((5, 20), bool))
    world = World(grid, np.zeros_like(grid.occupancy), (Pedestrian((8.0, 2.0), (0.0, 2.0), 4.0, mode="once"),))
    cfg = DWAConfig(dt=1.0, horizon_s=1.0)
    ep = run_episode(world, RobotState(5.0, 2.0, 0.0), np.array([18.0, 2.0]),
                     GoalGuidance(np.array([5.0, 2.0]), np.array([18.0, 2.0])), Straight(4.0, cfg),
                     SimulationConfig(max_time_s=5.0, sensor_range_m=10.0))
    f = ep.failure
    assert set(f) == set(FAILURE_COLUMNS)
    assert f["collision_with"] == "pedestrian 0"
    assert f["robot_moving_at_contact"] is True and f["robot_speed_at_contact_mps"] == 4.0
    assert f["braking_at_contact"] is False
    assert f["pedestrian_speed_mps"] == 4.0 and f["pedestrian_walking_for_s"] == 1.0
    assert f["pedestrian_began"] == "set off"
    assert abs(f["pedestrian_heading_rel_deg"]) == 180.0  # head-on
    assert f["pedestrian_bearing_deg"] == 180.0  # they swapped places: it is behind the robot now
    assert f["failure_detail"].startswith("hit pedestrian 0 (walking 4.00 m/s")


def test_a_standing_pedestrian_hit_by_a_slow_robot_and_a_wall_are_explained():
    grid = GridMap(np.zeros((5, 20), bool))
    world = World(grid, np.zeros_like(grid.occupancy), (Pedestrian((7.0, 2.0), (9.0, 2.0), 0.5, offset_s=-100.0),))
    goal = np.array([18.0, 2.0])
    guidance = GoalGuidance(np.array([5.0, 2.0]), goal)
    ep = run_episode(world, RobotState(5.0, 2.0, 0.0), goal, guidance, Straight(0.04, DWAConfig()),
                     SimulationConfig(max_time_s=60.0, stuck_time_s=100.0))
    f = ep.failure
    assert ep.outcome is Outcome.COLLISION and f["collision_with"] == "pedestrian 0"
    assert f["robot_moving_at_contact"] is False  # 0.04 m/s: creeping, below MOVING_SPEED
    assert f["pedestrian_speed_mps"] == 0.0 and f["pedestrian_heading_rel_deg"] is None
    assert f["pedestrian_walking_for_s"] == 0.0 and f["pedestrian_bearing_deg"] == 0.0  # ahead
    assert f["pedestrian_began"] == "standing"
    occ = np.zeros((5, 20), bool)
    occ[:, 9] = True  # a wall across, known
    wall = World(GridMap(occ), np.zeros_like(occ))
    ep = run_episode(wall, RobotState(5.0, 2.0, 0.0), goal, guidance, Straight(1.0, DWAConfig()),
                     SimulationConfig(max_time_s=60.0))
    assert ep.outcome is Outcome.COLLISION
    assert ep.failure["collision_with"] == "static cell (9, 2), known obstacle"
    assert ep.failure["robot_moving_at_contact"] is True
    unknown = World(GridMap(np.zeros_like(occ)), occ)  # the same wall, missing from the map
    ep = run_episode(unknown, RobotState(5.0, 2.0, 0.0), goal, guidance, Straight(1.0, DWAConfig()),
                     SimulationConfig(max_time_s=60.0))
    assert ep.failure["collision_with"] == "static cell (9, 2), unknown obstacle"


def test_a_reached_goal_has_no_explanation_and_a_stuck_robot_has_one():
    grid = GridMap(np.zeros((5, 20), bool))
    world = World(grid, np.zeros_like(grid.occupancy))
    goal = np.array([10.0, 2.0])
    ep = run_episode(world, RobotState(5.0, 2.0, 0.0), goal, GoalGuidance(np.array([5.0, 2.0]), goal),
                     Straight(1.0, DWAConfig()), SimulationConfig())
    assert ep.outcome is Outcome.REACHED
    assert ep.failure["failure_detail"] == "" and ep.failure["failure_x"] is None
    ep = run_episode(world, RobotState(5.0, 2.0, 0.0), goal, GoalGuidance(np.array([5.0, 2.0]), goal),
                     Straight(0.0, DWAConfig()), SimulationConfig(stuck_time_s=3.0))
    f = ep.failure
    assert ep.outcome is Outcome.STUCK
    assert (f["failure_x"], f["failure_y"], f["local_goal_x"], f["local_goal_y"]) == (5.0, 2.0, 10.0, 2.0)
    assert f["mean_speed_mps"] == 0.0 and f["turned_deg"] == 0.0 and f["braking_share"] == 0.0
    assert f["final_speed_mps"] == 0.0
    assert f["dominant_term"] == ""  # a planner with its own plan(): no DWA terms to read
    assert "mean speed 0.00 m/s" in f["failure_detail"]


def test_the_dominant_term_names_what_turned_the_robot_from_its_local_goal():
    """A robot heading at an open local goal drives at it (goal-directed). With the goal straight
    to its left at 0.5 m/s, the candidate turning hardest towards it is the slowest (0.4 m/s, full
    yaw rate); the DWA picks 0.6 m/s, 0.4 rad/s instead: the velocity term. Braking: no terms."""
    planner = DWAPlanner(RobotConfig(), DWAConfig(), ("heading", "velocity", "clearance"))
    grid = GridMap(np.zeros((11, 20), bool))
    field = DistanceField(grid, grid.occupancy, 20)
    state = RobotState(2.0, 5.0, 0.0, 0.5, 0.0)
    obstacles = Obstacles(field, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    goal, start = np.array([15.0, 5.0]), np.array([2.0, 5.0])
    decision = planner.plan(state, obstacles, goal, start)
    assert dominant_term(planner, StepInputs(state, obstacles, goal, start, decision, False)) == "goal-directed"
    goal = np.array([2.0, 10.0])
    decision = planner.plan(state, obstacles, goal, start)
    assert (decision.v, decision.omega) == (0.6, 0.4)
    assert dominant_term(planner, StepInputs(state, obstacles, goal, start, decision, False)) == "velocity"
    braking = Decision(0.0, 0.0, True, 0)
    assert dominant_term(planner, StepInputs(state, obstacles, goal, start, braking, False)) == "braking"


def test_a_robot_at_rest_before_a_wall_with_only_turns_on_the_spot_left_is_explained():
    """soadwa's curvature-limited window at rest 0.08 m before a wall across its way with the local
    goal beyond it (the Table 6 standstill): every arc it allows touches the wall within the
    horizon, only turns on the spot are admissible, and it keeps facing the wall, as the heading
    terms prefer (its choice is the goal-directed one: the goal lies straight beyond the wall)."""
    occ = np.zeros((9, 20), bool)
    occ[:, 10] = True  # a wall from side to side
    world = World(GridMap(occ), np.zeros_like(occ))
    dwa = DWAPlanner(RobotConfig(), DWAConfig(min_turning_radius_m=0.5), ("heading", "velocity", "clearance",
                                                                          "path_heading"))
    start, goal = RobotState(9.5 - 0.38, 4.0, 0.0), np.array([15.0, 4.0])
    ep = run_episode(world, start, goal, GoalGuidance(np.array([start.x, start.y]), goal), dwa,
                     SimulationConfig(stuck_time_s=3.0))
    f = ep.failure
    assert ep.outcome is Outcome.STUCK, ep.reason
    assert f["moving_candidates"] == 0 and f["mean_speed_mps"] == 0.0 and f["braking_share"] == 0.0
    assert f["dominant_term"] == "goal-directed" and f["turned_deg"] == 0.0
    assert "0 moving candidates admissible at the last decision" in f["failure_detail"]


def test_a_pedestrian_that_ended_its_walk_says_since_when_it_stopped():
    """A walk done once ends standing: the failure columns say ``stopped`` and how long before
    contact (the dynamic term's prediction had it walking on until then)."""
    grid = GridMap(np.zeros((5, 20), bool))
    # walks (12, 4) -> (12, 2) at 1 m/s, from t = 0 to 2 s, then stands in the robot's way
    world = World(grid, np.zeros_like(grid.occupancy), (Pedestrian((12.0, 4.0), (12.0, 2.0), 1.0, mode="once"),))
    goal = np.array([18.0, 2.0])
    guidance = GoalGuidance(np.array([5.0, 2.0]), goal)
    ep = run_episode(world, RobotState(5.0, 2.0, 0.0), goal, guidance, Straight(1.0, DWAConfig()),
                     SimulationConfig(max_time_s=60.0, stuck_time_s=100.0))
    f = ep.failure
    assert ep.outcome is Outcome.COLLISION and f["collision_with"] == "pedestrian 0"
    assert f["pedestrian_began"] == "stopped" and f["pedestrian_speed_mps"] == 0.0
    # contact at t = (12 - 5 - 0.3 - 0.3) / 1 m/s = 6.4 s: 4.4 s after the walk ended at t = 2 s
    assert f["pedestrian_walking_for_s"] == pytest.approx(ep.times[-1] - 2.0, abs=1e-9)
    assert "since it stopped" in f["failure_detail"]


def test_a_pedestrian_that_had_just_turned_round_says_so_and_since_when():
    """A patrolling pedestrian (10, 2) <-> (14, 2) at 1 m/s walks ahead of the robot, which follows
    it at 1 m/s 1.7 m behind; it turns round at (14, 2) at t = 4 s and meets the robot 0.55 s later,
    within the step that ends at 4.6 s. Its way is L = 4 m long: it turns round every L / speed,
    at one end and then the other, so the time since the last turn is (s mod L) / speed (0.6 s),
    not (s mod 2L) / speed (4.6 s). The failure columns say ``turned round`` 0.6 s before, and the
    report's sentence that it had just turned round (the dynamic term's constant-velocity
    prediction had it walking the other way), not that the moving robot ran into it."""
    from soadwa_cli.analysis.failures import failure_mechanism

    grid = GridMap(np.zeros((5, 20), bool))
    world = World(grid, np.zeros_like(grid.occupancy), (Pedestrian((10.0, 2.0), (14.0, 2.0), 1.0, mode="patrol"),))
    goal = np.array([18.0, 2.0])
    ep = run_episode(world, RobotState(8.3, 2.0, 0.0), goal, GoalGuidance(np.array([8.3, 2.0]), goal),
                     Straight(1.0, DWAConfig()), SimulationConfig(max_time_s=20.0, stuck_time_s=100.0))
    f = ep.failure
    assert ep.outcome is Outcome.COLLISION and f["collision_with"] == "pedestrian 0"
    # contact when 8.3 + t + 0.6 = 14 - (t - 4): t = 4.55 s, within the step that ends at 4.6 s
    assert ep.times[-1] == pytest.approx(4.6, abs=1e-9)
    assert f["pedestrian_began"] == "turned round"
    assert f["pedestrian_walking_for_s"] == pytest.approx(0.6, abs=1e-9)  # (4.6 mod 4) / 1 m/s
    assert f["pedestrian_bearing_deg"] == 0.0 and f["robot_moving_at_contact"] is True  # ahead, moving
    assert "0.6 s since it turned round" in f["failure_detail"]
    m = failure_mechanism({**f, "outcome": ep.outcome.value})
    assert m.startswith("the pedestrian had just turned round (under 1 s before contact)"), m
    assert "walking the other way" in m and "ran into" not in m
