"""Collisions are checked swept over each step, not only at its end (SPEC 2, 4): the exact minimum
distance of two linear motions, and an episode in which robot and pedestrian pass through each
other between two control steps."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.dwa import Decision, DWAConfig, DWAPlanner
from soadwa_cli.local_planning.guidance import GoalGuidance
from soadwa_cli.robot import RobotConfig, RobotState
from soadwa_cli.sim.episode import Outcome, SimulationConfig, _pedestrian_gap, run_episode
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
