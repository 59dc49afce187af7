"""Replanning and recoveries around the local planner: what a navigation stack such as nav2 adds
(its behaviour tree NavigateToPoseWReplanningAndRecovery, its progress checker and behaviours).

The article's method plans once and has no recovery (the article profile: ``navigation`` off).
With ``navigation.replan`` the global path is planned again, from the robot's cell to the goal, on
the map as sensed so far (the known map and every unknown cell the sensor has revealed):

* when a newly revealed cell blocks the remaining path (its square comes within the robot's radius
  of a segment of the remaining key-point polyline);
* when progress stalls (after the recovery, if any);
* never more often than once every ``replan_period_s`` for the first kind (a cap, not a clock:
  nav2 replans at 1 Hz whatever happens; on a map that has not changed such a plan is the one the
  robot follows, so soadwa plans only when something has changed).

Progress stalls when the geodesic distance to the goal has not dropped by the episode's
``stuck_progress_m`` within ``stall_time_s`` (nav2's progress checker: 0.5 m in 10 s); after a
replan on a changed map that distance is measured on the map as sensed. A stall
then starts the next recovery of ``recoveries`` (round-robin, as nav2's RecoveryActions), at most
``max_recoveries`` in an episode (nav2's NavigateRecovery retries, 6); after it the robot replans
and the stall clock starts again. A recovery always ends with a replan (as nav2's tree replans after
its recoveries), ``replan`` or not. A stall with no recovery left, or with neither recoveries nor
replanning, ends the episode as stuck. The recovery after which progress resumed last is the one
that freed the robot (``recovery_freed``).

A replan's CPU time counts as global planning time. The settings: :class:`NavigationConfig`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Literal

import numpy as np

from soadwa_cli.robot import RobotConfig, RobotState
from soadwa_cli.sim.recoveries import Recovery, make_recovery

RecoveryName = Literal["spin", "back_up", "wait"]


@dataclass(frozen=True)
class NavigationConfig:
    """``navigation``: replanning and recoveries (off in the article profile; see the module docstring).
    The defaults of the behaviours are nav2's (nav2_bt_navigator's
    navigate_to_pose_w_replanning_and_recovery.xml and nav2_params.yaml)."""

    replan: bool = False
    replan_period_s: float = field(default=1.0, metadata={"min": 0.0, "max": 1e4})
    recoveries: tuple[RecoveryName, ...] = ()  # in the order tried (round-robin)
    max_recoveries: int = field(default=6, metadata={"min": 0, "max": 1000})
    stall_time_s: float = field(default=10.0, metadata={"min": 0.5, "max": 1e4})
    spin_rad: float = field(default=1.57, metadata={"min": 0.0, "max": 100.0})
    back_up_m: float = field(default=0.30, metadata={"min": 0.0, "max": 100.0})
    back_up_speed: float = field(default=0.15, metadata={"min": 0.01, "max": 10.0})
    wait_s: float = field(default=5.0, metadata={"min": 0.0, "max": 1e4})

    @property
    def enabled(self) -> bool:
        return self.replan or bool(self.recoveries)


@dataclass
class NavigationRecord:
    """What the navigator did in an episode (for the trial row and the failure sentence)."""

    replans: int = 0
    failed_replans: int = 0
    last_failed_status: str = ""  # the last replan that found no path: no_path, goal_blocked, ...
    recoveries: list[str] = field(default_factory=list)
    aborted_back_ups: int = 0
    recovery_freed: str = ""
    replan_time_s: float = 0.0


@dataclass(frozen=True)
class NavStep:
    """The navigator's word at the start of a control step: a recovery's command (None: ask the
    local planner), whether the stall clock restarts now, and whether the path changed."""

    command: tuple[float, float] | None
    reset_stall: bool
    replanned: bool


Replanner = Callable[[np.ndarray, tuple[float, float]], object]  # (occupancy [y, x], (x, y)) -> GlobalPlan


class Navigator:
    """Replanning and recoveries for one episode (mutable; one per episode).

    `replanner(occupancy, (x, y))` plans on the map as sensed from the robot's position to the goal
    and returns a GlobalPlan (None: no replanning, e.g. an algorithm guided by the goal alone);
    `guidance` is the episode's WaypointGuidance (its points are replaced by a new plan's key
    points) or GoalGuidance; `revealed` the episode's mask of revealed cells [y, x] (read, never
    written)."""

    def __init__(self, config: NavigationConfig, robot: RobotConfig, dt: float, guidance, known, revealed: np.ndarray,
                 replanner: Replanner | None, goal: np.ndarray | None = None):
        self.config = config
        self.robot = robot
        self.dt = dt
        self.guidance = guidance
        self.known = known
        self.revealed = revealed
        self.replanner = replanner
        self.record = NavigationRecord()
        self.active: Recovery | None = None
        self.awaiting: str | None = None  # the last recovery, until progress resumes
        self.pending = False
        self.last_replan_t = -math.inf
        self.attempts = 0
        self.goal_cell = None if goal is None else known.world_to_cell((float(goal[0]), float(goal[1])))
        self._geodesic_cells = 0  # revealed cells the progress measure knows (the episode's is on the known map)
        self._new_geodesic: np.ndarray | None = None

    def take_geodesic(self) -> np.ndarray | None:
        """The geodesic distance to the goal on the map as sensed, when a replan has found the map
        changed since the episode's progress measure was made (then once; else None). Progress is
        judged on the map the robot replans on, or a detour around a sensed wall would count as
        going backwards."""
        new, self._new_geodesic = self._new_geodesic, None
        return new

    @property
    def stall_time_s(self) -> float:
        return self.config.stall_time_s

    def sensed(self, cells: np.ndarray) -> None:
        """Newly revealed obstacle cells (N, 2) x, y: a replan is due when one blocks the path."""
        if not self.config.replan or self.replanner is None or not len(cells) or not hasattr(self.guidance, "index"):
            return
        pts = self.guidance.points[max(self.guidance.index - 1, 0):]
        if len(pts) < 2:
            return
        res = self.known.resolution
        centres = np.asarray(self.known.origin) + np.asarray(cells, float) * res
        reach = self.robot.radius_m + res * math.sqrt(0.5)  # the cell's square within the radius
        a, b = pts[:-1], pts[1:]
        ab = b - a
        length2 = np.maximum((ab ** 2).sum(axis=1), 1e-18)
        rel = centres[:, None, :] - a[None, :, :]
        s = np.clip((rel * ab[None]).sum(axis=2) / length2[None], 0.0, 1.0)
        d = np.hypot(*(rel - s[..., None] * ab[None]).transpose(2, 0, 1))
        if (d < reach).any():
            self.pending = True

    def step(self, t: float, state: RobotState, clearance: Callable[[float, float], float]) -> NavStep:
        """The start of a control step at time `t` (`clearance(x, y)`: the known static clearance)."""
        replanned = False
        if self.active is not None:
            cmd = self.active.command(state, clearance)
            if cmd is not None:
                return NavStep(cmd, False, False)
            if getattr(self.active, "aborted", False):
                self.record.aborted_back_ups += 1
            self.active = None
            replanned = self._replan(t, state)
            return NavStep(None, True, replanned)
        if self.pending and t - self.last_replan_t >= self.config.replan_period_s - 1e-9:
            replanned = self._replan(t, state)
        return NavStep(None, False, replanned)

    def on_progress(self) -> None:
        """Progress resumed (the geodesic distance dropped by the stuck rule's amount)."""
        if self.awaiting is not None:
            self.record.recovery_freed = self.awaiting
            self.awaiting = None

    def on_stall(self, t: float, state: RobotState) -> bool:
        """Progress stalled at `t`: True when a recovery (or a replan) starts and the episode goes
        on (the caller restarts the stall clock), False when the episode is stuck."""
        config = self.config
        if self.attempts >= config.max_recoveries or not (config.recoveries or (config.replan and self.replanner)):
            return False
        self.attempts += 1
        self.awaiting = None
        if not config.recoveries:
            self._replan(t, state)
            self.awaiting = "replan"
            return True
        name = config.recoveries[(self.attempts - 1) % len(config.recoveries)]
        self.active = make_recovery(name, config, self.robot, self.dt, self._goal_side(state), self._segment_clearance())
        self.record.recoveries.append(name)
        self.awaiting = name
        return True

    def _segment_clearance(self):
        """The exact clearance of a segment on the map as sensed now (for a behaviour that moves)."""
        from soadwa_cli.grids.geometry import polyline_clearance

        sensed = self.known.with_occupancy(self.known.occupancy | self.revealed)
        reach = self.robot.radius_m + 1.0
        return lambda points: polyline_clearance(sensed, points, reach)

    def _goal_side(self, state: RobotState) -> float:
        """+1 when the local goal lies to the left of the heading, else -1 (where a spin turns)."""
        points = getattr(self.guidance, "points", None)
        goal = points[self.guidance.index] if points is not None else self.guidance.goal
        bearing = math.atan2(goal[1] - state.y, goal[0] - state.x) - state.theta
        return 1.0 if math.sin(bearing) >= 0 else -1.0

    def _replan(self, t: float, state: RobotState) -> bool:
        """Plan again from the robot's position on the map as sensed; True when the path changed."""
        if self.replanner is None:
            return False
        self.pending = False
        self.last_replan_t = t
        plan = self.replanner(self.known.occupancy | self.revealed, (state.x, state.y))
        self.record.replan_time_s += plan.time_s
        if not plan.found or len(plan.key_points) < 2:
            self.record.failed_replans += 1
            self.record.last_failed_status = plan.status
            return False
        self.record.replans += 1
        self.guidance.replace(plan.key_points)
        seen = int(np.count_nonzero(self.revealed))
        if self.goal_cell is not None and seen != self._geodesic_cells:
            from soadwa_cli.sim.geodesic import geodesic_to_goal

            self._geodesic_cells = seen
            self._new_geodesic = geodesic_to_goal(self.known.with_occupancy(self.known.occupancy | self.revealed),
                                                  self.goal_cell)
        return True
