"""Where the local planner is heading (SPEC 4.4).

* :class:`GoalGuidance`: traditional DWA, the final goal is the only local goal.
* :class:`WaypointGuidance`: a sequence of waypoints (SOA-DWA: the key points of the improved A*
  path; the fusion stand-ins: A* turning nodes or points sampled along a B-spline). The current
  local goal advances when the robot comes within `switch_radius` of it, or when it is nearer to
  the next waypoint's segment end than the current waypoint is (it has already passed it). The
  previous waypoint and the current one define the segment of the path terms. A waypoint that
  the sensor has shown to lie on or next to an obstacle (clearance below the robot radius) is
  skipped: the robot cannot reach it, and the next one still lies along the global path.
"""

from __future__ import annotations

import numpy as np


class GoalGuidance:
    def __init__(self, start: np.ndarray, goal: np.ndarray):
        self.start = np.asarray(start, float)
        self.goal = np.asarray(goal, float)

    def update(self, position: np.ndarray, clearance=None, radius: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(segment start, local goal) for the robot at `position`."""
        return self.start, self.goal


class WaypointGuidance:
    def __init__(self, waypoints: np.ndarray, switch_radius: float):
        pts = np.asarray(waypoints, float).reshape(-1, 2)
        if len(pts) < 2:
            raise ValueError("need at least a start and a goal waypoint")
        self.points = pts
        self.switch_radius = switch_radius
        self.index = 1  # current local goal; points[index - 1] is the previous one

    def replace(self, waypoints: np.ndarray) -> None:
        """Follow `waypoints` from now on (a replanned path, from the robot's position), from its first segment."""
        pts = np.asarray(waypoints, float).reshape(-1, 2)
        if len(pts) < 2:
            raise ValueError("need at least a start and a goal waypoint")
        self.points = pts
        self.index = 1

    def update(self, position: np.ndarray, clearance=None, radius: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(segment start, local goal); `clearance(x, y)` is the planner's static clearance look-up."""
        p = np.asarray(position, float)
        last = len(self.points) - 1
        while self.index < last:
            here = self.points[self.index]
            blocked = clearance is not None and clearance(here[:1], here[1:])[0] < radius
            if blocked or np.hypot(*(here - p)) <= self.switch_radius or self._passed(p):
                self.index += 1
            else:
                break
        return self.points[self.index - 1], self.points[self.index]

    def _passed(self, p: np.ndarray) -> bool:
        """Past the current waypoint along the next segment's direction (projection beyond it)."""
        here, nxt = self.points[self.index], self.points[self.index + 1]
        seg = nxt - here
        return float(np.dot(p - here, seg)) > 0.0 and np.hypot(*(p - here)) <= 2 * self.switch_radius
