"""Pure pursuit: steer along the arc through a point one look-ahead distance down the path."""

from __future__ import annotations

import math

import numpy as np


class PurePursuit:
    def __init__(self, lookahead_m: float = 1.0, speed: float = 0.8, slow_clearance_m: float = 0.8):
        self.lookahead = lookahead_m
        self.speed = speed
        self.slow = slow_clearance_m

    def plan(self, obs):
        x, y, theta = obs.pose
        target = self._target(obs, np.array([x, y]))
        alpha = math.atan2(target[1] - y, target[0] - x) - theta
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        clearance = float(obs.static_clearance(np.array([x]), np.array([y]))[0]) - obs.robot.radius_m
        v = self.speed * min(1.0, max(0.2, clearance / self.slow))
        near = np.hypot(*(obs.pedestrian_pos - [x, y]).T) - obs.pedestrian_radius if len(obs.pedestrian_pos) else []
        if abs(alpha) > math.pi / 2 or (len(near) and float(np.min(near)) < 1.0):
            v = 0.0  # turn in place, or wait for a pedestrian to pass
        omega = 2 * v * math.sin(alpha) / self.lookahead if v > 0 else math.copysign(obs.robot.max_yaw_rate, alpha)
        return v, omega

    def _target(self, obs, p):
        path = obs.global_path
        if path is None or len(path) < 2:
            return obs.local_goal
        # the first path point at least one look-ahead away, after the point nearest to the robot
        nearest = int(np.argmin(np.hypot(*(path - p).T)))
        ahead = np.hypot(*(path[nearest:] - p).T) >= self.lookahead
        return path[nearest + int(np.argmax(ahead))] if ahead.any() else path[-1]
