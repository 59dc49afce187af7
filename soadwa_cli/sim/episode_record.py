"""A closed-loop episode's terms (:mod:`soadwa_cli.sim.episode`): its settings
(:class:`SimulationConfig`: sensor range, goal tolerance, time limit, the stuck rule
``stuck_progress_m`` within ``stuck_time_s``, the distance fields' subdivision), how it ended
(:class:`Outcome`: reached / collision / timeout / stuck) and what it recorded (:class:`Episode`:
poses, commands, times, clearances, counters, the failure columns, the pedestrians' track).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class Outcome(str, Enum):
    REACHED = "reached"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    STUCK = "stuck"


@dataclass(frozen=True)
class SimulationConfig:
    sensor_range_m: float = field(default=5.0, metadata={"min": 0.1})
    goal_tolerance_m: float = field(default=0.3, metadata={"min": 0.01})
    switch_radius_m: float = field(default=1.0, metadata={"min": 0.01})
    max_time_s: float = field(default=240.0, metadata={"min": 1.0})
    stuck_time_s: float = field(default=20.0, metadata={"min": 1.0})
    stuck_progress_m: float = field(default=0.5, metadata={"min": 0.0})
    field_subdivision: int = field(default=20, metadata={"min": 2, "max": 100})


@dataclass
class Episode:
    outcome: Outcome
    reason: str
    poses: np.ndarray  # (N, 3) x, y, theta; N = steps + 1
    velocities: np.ndarray  # (N, 2) v, omega commanded for the step that starts at each pose
    times: np.ndarray  # (N,)
    clearance: np.ndarray  # (N,) gap between the robot disc and the nearest true obstacle/pedestrian
    local_time_s: float  # CPU time of the local planner (time.thread_time)
    braking_steps: int
    candidates_scored: int = 0  # admissible (v, omega) pairs scored over the episode: a work count
    va_excluded_speed: int = 0  # clear rollouts dropped by Va's speed part, summed over the steps
    va_excluded_yaw: int = 0  # ... by its yaw-rate part
    failure: dict = field(default_factory=dict)  # the FAILURE_COLUMNS (see sim.failure.explain_failure)
    # the pedestrians' true positions and velocities (N, P, 2) at each pose's time (P = 0: none)
    crowd_positions: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 2)))
    crowd_velocities: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 2)))
    navigation: object = None  # the NavigationRecord (sim.navigation) when the episode replanned / recovered

    @property
    def replans(self) -> int:
        return 0 if self.navigation is None else self.navigation.replans

    @property
    def recoveries(self) -> int:
        return 0 if self.navigation is None else len(self.navigation.recoveries)

    @property
    def recovery_freed(self) -> str:
        return "" if self.navigation is None else self.navigation.recovery_freed

    @property
    def steps(self) -> int:
        return len(self.poses) - 1

    @property
    def travel_time_s(self) -> float:
        return float(self.times[-1])

    @property
    def min_clearance_m(self) -> float:
        return float(self.clearance.min())
