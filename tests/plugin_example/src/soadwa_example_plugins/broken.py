"""Plugins that break the protocol (for the tests of soadwa's error messages)."""

from __future__ import annotations

import numpy as np

from soadwa_cli.experiments.plugins import GlobalPlanResult

NOT_A_PLANNER = 42


class NanCommand:
    def plan(self, obs):
        return float("nan"), 0.0


class ThreeNumbers:
    def plan(self, obs):
        return 0.5, 0.0, 1.0


class Raises:
    def plan(self, obs):
        raise RuntimeError("the planner lost its way")


class WrongShapePath:
    def plan(self, grid, start, goal, robot):
        return GlobalPlanResult("found", np.zeros((4, 3)))


class NoStatus:
    def plan(self, grid, start, goal, robot):
        return [[0.0, 0.0], [1.0, 1.0]]


class ThroughWalls:
    """The straight line from start to goal, whatever lies between."""

    def plan(self, grid, start, goal, robot):
        return GlobalPlanResult("found", grid.cells_to_world(np.array([start, goal])))


class NeedsGain:
    def __init__(self, gain):
        self.gain = gain

    def plan(self, obs):
        return 0.0, 0.0
