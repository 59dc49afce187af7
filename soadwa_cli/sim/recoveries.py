"""Recovery behaviours, as nav2's behaviour server has them (nav2_behaviors: Spin, BackUp, Wait):
what the robot does when its progress has stalled, before the episode is declared stuck.

Each behaviour commands (v, omega) step by step in place of the local planner, within the
robot's acceleration limits (|dv| <= max_accel dt, |domega| <= max_yaw_accel dt per step), and
says when it is done. Every step it commands is driven and checked against the true world like
any other (a behaviour can collide).

* ``spin``: turn on the spot by `spin_rad` (nav2's BT: spin_dist 1.57), towards the side of the
  current local goal, at up to the robot's max_yaw_rate, braking so as to stop at the angle
  (omega^2 / (2 max_yaw_accel) before it);
* ``back_up``: reverse `back_up_m` at `back_up_speed` (nav2's BT: backup_dist 0.30, backup_speed
  0.15), the only motion backwards soadwa ever commands. Like nav2's BackUp, which simulates the
  motion ahead and fails before a collision, it stops early when the segment from the robot to
  one look-ahead behind it (2 s of the motion, nav2's simulate_ahead_time, at most the distance
  left, plus the braking distance) keeps less than the robot's radius + `BACK_UP_MARGIN_M` from
  the map as sensed when the behaviour began (the exact distance to the occupied squares, not the
  planner's look-up table, whose error at 5 cm cells is of the order of the margin);
* ``wait``: stop, then stand for `wait_s` (nav2's BT: wait_duration 5 s), for a way to clear.
"""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.robot import RobotConfig, RobotState

RECOVERY_NAMES = ("spin", "back_up", "wait")
BACK_UP_MARGIN_M = 0.02  # the sensed clearance a backing robot keeps (beyond its radius)
LOOK_AHEAD_S = 2.0  # nav2 behaviour server's simulate_ahead_time
_STOPPED = 1e-9


def _approach(value: float, target: float, limit: float) -> float:
    """`value` moved towards `target` by at most `limit` (reaching it when within a rounding error of
    `limit`, so that a behaviour comes to rest exactly)."""
    return target if abs(target - value) <= limit * (1 + 1e-9) else value + math.copysign(limit, target - value)


class Recovery:
    """One behaviour in progress: :meth:`command` gives the next step's (v, omega), or None when
    it is done (the robot has stopped)."""

    name = ""

    def __init__(self, robot: RobotConfig, dt: float):
        self.robot = robot
        self.dt = dt
        self.elapsed_s = 0.0

    def _brake(self, state: RobotState) -> tuple[float, float] | None:
        """Commands that bring the robot to rest, or None once it is at rest."""
        if abs(state.v) <= _STOPPED and abs(state.omega) <= _STOPPED:
            return None
        return (_approach(state.v, 0.0, self.robot.max_accel * self.dt),
                _approach(state.omega, 0.0, self.robot.max_yaw_accel * self.dt))


class Spin(Recovery):
    name = "spin"

    def __init__(self, robot: RobotConfig, dt: float, angle: float, direction: float):
        super().__init__(robot, dt)
        self.angle = angle
        self.sign = 1.0 if direction >= 0 else -1.0
        self.turned = 0.0
        self.braking = False

    def command(self, state: RobotState, clearance) -> tuple[float, float] | None:
        self.elapsed_s += self.dt
        self.turned += self.sign * state.omega * self.dt if self.elapsed_s > self.dt else 0.0
        r = self.robot
        stop_angle = state.omega ** 2 / (2 * r.max_yaw_accel)
        if not self.braking and self.turned + stop_angle >= self.angle:
            self.braking = True
        if self.braking:
            return self._brake(state)
        return (_approach(state.v, 0.0, r.max_accel * self.dt),
                _approach(state.omega, self.sign * r.max_yaw_rate, r.max_yaw_accel * self.dt))


class BackUp(Recovery):
    name = "back_up"

    def __init__(self, robot: RobotConfig, dt: float, distance: float, speed: float, segment_clearance):
        """`segment_clearance(points (2, 2))`: the exact clearance of a segment on the sensed map."""
        super().__init__(robot, dt)
        self.distance = distance
        self.speed = speed
        self.segment_clearance = segment_clearance
        self.travelled = 0.0
        self.stopping = False
        self.aborted = False

    def command(self, state: RobotState, clearance) -> tuple[float, float] | None:
        self.elapsed_s += self.dt
        self.travelled += abs(state.v) * self.dt if self.elapsed_s > self.dt else 0.0
        left = self.distance - self.travelled
        if not self.stopping:
            braking = self.speed ** 2 / (2 * self.robot.max_accel) + self.speed * self.dt
            ahead = min(self.speed * LOOK_AHEAD_S, max(left, 0.0)) + braking
            behind = [[state.x, state.y], [state.x - ahead * math.cos(state.theta), state.y - ahead * math.sin(state.theta)]]
            if left <= 0.0:
                self.stopping = True
            elif self.segment_clearance(np.array(behind)) < self.robot.radius_m + BACK_UP_MARGIN_M:
                self.stopping = self.aborted = True
        if self.stopping:
            return self._brake(state)
        return (_approach(state.v, -self.speed, self.robot.max_accel * self.dt),
                _approach(state.omega, 0.0, self.robot.max_yaw_accel * self.dt))


class Wait(Recovery):
    name = "wait"

    def __init__(self, robot: RobotConfig, dt: float, duration: float):
        super().__init__(robot, dt)
        self.duration = duration

    def command(self, state: RobotState, clearance) -> tuple[float, float] | None:
        self.elapsed_s += self.dt
        brake = self._brake(state)
        if brake is not None:
            return brake
        return (0.0, 0.0) if self.elapsed_s <= self.duration + 1e-9 else None


def make_recovery(name: str, config, robot: RobotConfig, dt: float, direction: float,
                  segment_clearance) -> Recovery:
    """The behaviour `name` with the settings of `config` (a NavigationConfig); `segment_clearance`
    as :class:`BackUp` takes it."""
    if name == "spin":
        return Spin(robot, dt, config.spin_rad, direction)
    if name == "back_up":
        return BackUp(robot, dt, config.back_up_m, config.back_up_speed, segment_clearance)
    if name == "wait":
        return Wait(robot, dt, config.wait_s)
    raise ValueError(f"unknown recovery {name!r} (known: {', '.join(RECOVERY_NAMES)})")
