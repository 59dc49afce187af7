"""nav2's DWB controller (``dwb_core::DWBLocalPlanner``) for a differential-drive disc robot.

One control step, as nav2 does it (``nav2_dwb_controller``, Apache-2.0: read, not copied):

1. **The plan** (``DWBLocalPlanner::transformGlobalPlan`` of nav2 humble's ``dwb_local_planner.cpp``;
   in nav2 main the controller server's path handler does the same): of the global plan (pruned
   so far) keep the poses from the first one nearer than min(d_local, prune_distance) to the robot
   (among those up to ``prune_distance`` of plan length) up to the first one farther than
   min(d_local, forward_prune_distance); d_local = half the local costmap's side (3 m: nav2_bringup
   ``nav2_params.yaml``, ``local_costmap.width``/``height``, resolution 0.05 m). With prune_plan
   the poses before are dropped for good. No pose left: nav2 fails the step (the robot is told to
   stop: we return (0, 0)).
2. **The critics prepare** (:mod:`dwb_critics`): PathDist's grid (Manhattan cells to the plan's
   cells), GoalDist's (to the plan's last cell on the local costmap), the goal window of
   RotateToGoal, PathAlign's zero scale near the goal.
3. **The twists** (``dwb_plugins`` ``XYThetaIterator`` / ``OneDVelocityIterator``): vx_samples
   speeds and vtheta_samples yaw rates evenly over what the accelerations reach from the current
   velocity in the acceleration time (0 added once between a negative and a positive sample),
   every pair in that order that ``KinematicParameters::isValidSpeed`` accepts (never (0, 0)).
4. **The trajectories** (``StandardTrajectoryGenerator::generateTrajectory``): n = ceil(max(|v| T /
   linear_granularity, |omega| T / angular_granularity)) steps of T / n over sim_time T (or
   ceil(T / time_granularity) with discretize_by_time), Euler steps x += v cos(theta) dt,
   theta += omega dt; the poses are the start, each step's end and (include_last_point) the last
   again.
5. **Scoring** (``DWBLocalPlanner::scoreTrajectory``): the sum of scale * raw score of every
   critic, a critic may reject; the legal twist of least total is the command. None legal: nav2
   fails the step; we return (0, 0). The Oscillation critic then learns the command (``debrief``).

Trajectory generator: nav2's default, ``dwb_plugins::StandardTrajectoryGenerator``, samples the
window reached in ``sim_time`` (1.7 s: nearly the whole speed range) and simulates the ramp to
each command at the acceleration limits; its ``LimitedAccelGenerator`` samples the window of one
``sim_period`` (its default 1 / controller_frequency: the control period) and holds the command.
Here the default is the latter (``trajectory_generator_name``), with sim_period = the control
period (observation.dt): the command is then reachable in one period, which is what the robot (and
the plugin adapter's clipping) does. The Standard generator is available with that name.

Where this differs from nav2, and why:

* **Costmap**: exact distances, not cells. The cost of a point is nav2's inflation cost of its
  distance to the nearest obstacle (the episode's distance field, and pedestrian discs), not of
  its cell's centre distance in cells: 254 if d <= 0, 253 if d <= robot radius, trunc(252
  exp(-k (d - r))) if d <= inflation_radius, else 0. The local grid (cells, origin on the
  resolution's lattice, recentred every step, not at update_frequency) is kept for what nav2 does
  in cells: the map-grid critics' distances and "off grid".
* **Pedestrians** are obstacles at their current positions (the laser marks them; nav2's
  controllers predict no motion).
* **Round footprint** (radius = the robot's): ObstacleFootprint is BaseObstacle at the
  circumscribed radius (dwb_critics.obstacle_footprint).
* **Control period** = the config's dt (nav2_bringup runs the controller at 20 Hz).
* **Limits**: the robot's own (observation.robot) cap nav2's when smaller: max_vel_x and
  max_speed_xy by max_speed, min_vel_x raised to min_speed, max_vel_theta by max_yaw_rate,
  acc_lim_x / decel_lim_x by +-max_accel, acc_lim_theta / decel_lim_theta by +-max_yaw_accel.
  Differential drive: no y velocity (nav2_params sets its y limits to 0), so the y parameters
  are not options.
* **Goal orientation**: our goals have none; the goal yaw (RotateToGoal) is the direction of the
  global path's last segment. Without a global path the plan is the guidance's segment from the
  previous waypoint to the local goal.
* **Yaw** is kept unwrapped (nav2 round-trips it through a quaternion), and RotateToGoal's
  lookahead_time >= 0 interpolates the yaw linearly between poses (nav2 slerps).

Parameters with dots in nav2 (``FollowPath.PathAlign.scale``) are keywords with ``_`` for the dot
(``PathAlign_scale``); :data:`NAV2_PARAMETERS` names nav2's source of each default.
"""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.accel import loop_compiled
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning import dwb_critics as dc

_HUMBLE = "nav2_bringup/params/nav2_params.yaml (humble), FollowPath"
_KIN = "dwb_plugins/src/kinematic_parameters.cpp (source default 0.0); " + _HUMBLE
_GEN = "dwb_plugins/src/standard_traj_generator.cpp"
_DWB = "dwb_core/src/dwb_local_planner.cpp (humble)"
_COSTMAP = "nav2_bringup/params/nav2_params.yaml, local_costmap"
_CRIT = "dwb_critics/src/"
NAV2_PARAMETERS = (  # (name, default, unit, where nav2 sets it)
    ("min_vel_x", 0.0, "m/s", _KIN),
    ("max_vel_x", 0.26, "m/s", _KIN),
    ("max_vel_theta", 1.0, "rad/s", _KIN),
    ("min_speed_xy", 0.0, "m/s", _KIN),
    ("max_speed_xy", 0.26, "m/s", _KIN),
    ("min_speed_theta", 0.0, "rad/s", _KIN),
    ("acc_lim_x", 2.5, "m/s^2", _KIN),
    ("acc_lim_theta", 3.2, "rad/s^2", _KIN),
    ("decel_lim_x", -2.5, "m/s^2", _KIN),
    ("decel_lim_theta", -3.2, "rad/s^2", _KIN),
    ("vx_samples", 20, "", "dwb_plugins/src/xy_theta_iterator.cpp; " + _HUMBLE),
    ("vtheta_samples", 20, "", "dwb_plugins/src/xy_theta_iterator.cpp; " + _HUMBLE),
    ("trajectory_generator_name", "dwb_plugins::LimitedAccelGenerator", "",
     _DWB + ": nav2's default is dwb_plugins::StandardTrajectoryGenerator (module docstring)"),
    ("sim_period", None, "s", "dwb_plugins/src/limited_accel_generator.cpp: 1 / controller_frequency; "
     "None: the control period"),
    ("sim_time", 1.7, "s", _GEN + "; " + _HUMBLE),
    ("discretize_by_time", False, "", _GEN),
    ("time_granularity", 0.5, "s", _GEN),
    ("linear_granularity", 0.05, "m", _HUMBLE + " (source default 0.5)"),
    ("angular_granularity", 0.025, "rad", _GEN + "; " + _HUMBLE),
    ("include_last_point", True, "", _GEN),
    ("limit_vel_cmd_in_traj", False, "", _GEN),
    ("critics", ("RotateToGoal", "Oscillation", "BaseObstacle", "GoalAlign", "PathAlign", "PathDist",
                 "GoalDist"), "", _HUMBLE),
    ("prune_plan", True, "", _DWB),
    ("prune_distance", 2.0, "m", _DWB),
    ("forward_prune_distance", 2.0, "m", _DWB),
    ("shorten_transformed_plan", True, "", _DWB),
    ("short_circuit_trajectory_evaluation", True, "", _DWB + " (changes no decision)"),
    ("xy_goal_tolerance", 0.25, "m", _CRIT + "rotate_to_goal.cpp; " + _HUMBLE),
    ("trans_stopped_velocity", 0.25, "m/s", _CRIT + "rotate_to_goal.cpp; " + _HUMBLE),
    ("path_length_tolerance", 1.0, "m", _CRIT + "rotate_to_goal.cpp (main)"),
    ("local_costmap_width", 3.0, "m", _COSTMAP + " width / height"),
    ("local_costmap_resolution", 0.05, "m", _COSTMAP + " resolution"),
    ("inflation_radius", 0.70, "m", _COSTMAP + " inflation_layer (humble: 0.55)"),
    ("cost_scaling_factor", 3.0, "1/m", _COSTMAP + " inflation_layer"),
    ("BaseObstacle_scale", 0.02, "", _HUMBLE),
    ("BaseObstacle_sum_scores", False, "", _CRIT + "base_obstacle.cpp"),
    ("ObstacleFootprint_scale", 1.0, "", "dwb_core trajectory_critic.hpp (scale default 1.0)"),
    ("ObstacleFootprint_sum_scores", False, "", _CRIT + "base_obstacle.cpp"),
    ("GoalAlign_scale", 24.0, "", _HUMBLE),
    ("GoalAlign_forward_point_distance", 0.1, "m", _HUMBLE + " (source default 0.325)"),
    ("GoalAlign_aggregation_type", "last", "", _CRIT + "map_grid.cpp"),
    ("PathAlign_scale", 32.0, "", _HUMBLE),
    ("PathAlign_forward_point_distance", 0.1, "m", _HUMBLE + " (source default 0.325)"),
    ("PathAlign_aggregation_type", "last", "", _CRIT + "map_grid.cpp"),
    ("GoalDist_scale", 24.0, "", _HUMBLE),
    ("GoalDist_aggregation_type", "last", "", _CRIT + "map_grid.cpp"),
    ("PathDist_scale", 32.0, "", _HUMBLE),
    ("PathDist_aggregation_type", "last", "", _CRIT + "map_grid.cpp"),
    ("RotateToGoal_scale", 32.0, "", _HUMBLE),
    ("RotateToGoal_slowing_factor", 5.0, "s^2/m^2", _CRIT + "rotate_to_goal.cpp; " + _HUMBLE),
    ("RotateToGoal_lookahead_time", -1.0, "s", _CRIT + "rotate_to_goal.cpp; " + _HUMBLE),
    ("Oscillation_scale", 1.0, "", "dwb_core trajectory_critic.hpp (scale default 1.0)"),
    ("Oscillation_oscillation_reset_dist", 0.05, "m", _CRIT + "oscillation.cpp"),
    ("Oscillation_oscillation_reset_angle", 0.2, "rad", _CRIT + "oscillation.cpp"),
    ("Oscillation_oscillation_reset_time", -1.0, "s", _CRIT + "oscillation.cpp"),
    ("Oscillation_x_only_threshold", 0.05, "m/s", _CRIT + "oscillation.cpp"),
    ("Twirling_scale", 1.0, "", "dwb_core trajectory_critic.hpp (twirling.cpp reads the same parameter)"),
    ("PreferForward_scale", 1.0, "", "dwb_core trajectory_critic.hpp"),
    ("PreferForward_penalty", 1.0, "", _CRIT + "prefer_forward.cpp"),
    ("PreferForward_strafe_x", 0.1, "m/s", _CRIT + "prefer_forward.cpp"),
    ("PreferForward_strafe_theta", 0.2, "rad/s", _CRIT + "prefer_forward.cpp"),
    ("PreferForward_theta_scale", 10.0, "s/rad", _CRIT + "prefer_forward.cpp"),
)
GENERATORS = dc.GENERATORS
EPSILON = dc.ITERATOR_EPSILON
OK, NO_LEGAL, EMPTY_PLAN = 0, 1, 2


# ----------------------------------------------------------------------------- twists, trajectories


def project_velocity(v0, accel, decel, dt, target):
    """one_d_velocity_iterator.hpp ``projectVelocity``: towards target by accel (decel) dt, not past it."""
    v0 = np.asarray(v0, np.float64)
    return np.where(v0 < target, np.minimum(target, v0 + accel * dt), np.maximum(target, v0 + decel * dt))


def one_d_samples(current: float, vmin: float, vmax: float, accel: float, decel: float, acc_time: float,
                  n: int) -> list[float]:
    """The values an ``OneDVelocityIterator`` yields, in order."""
    current = min(max(current, vmin), vmax)
    hi = float(project_velocity(current, accel, decel, acc_time, vmax))
    lo = float(project_velocity(current, accel, decel, acc_time, vmin))
    inc = 1.0 if abs(lo - hi) < EPSILON else (hi - lo) / max(1, max(2, n) - 1)
    out, cur, return_zero, zero_now = [], lo, True, False
    while not cur > hi + EPSILON:
        out.append(0.0 if zero_now else cur)
        if return_zero and cur < 0.0 and cur + inc > 0.0 and cur + inc <= hi + EPSILON:
            zero_now, return_zero = True, False
        else:
            cur += inc
            zero_now = False
    return out


def valid_speed(x: float, theta: float, kin: dict) -> bool:
    """``KinematicParameters::isValidSpeed`` with no y velocity."""
    eps = dc.FLOAT_EPSILON
    sq = x * x
    if kin["max_speed_xy"] >= 0.0 and sq > kin["max_speed_xy"] * kin["max_speed_xy"] + eps:
        return False
    if (kin["min_speed_xy"] >= 0.0 and sq + eps < kin["min_speed_xy"] * kin["min_speed_xy"]
            and kin["min_speed_theta"] >= 0.0
            and abs(theta) + eps < kin["min_speed_theta"]):
        return False
    return not (sq == 0.0 and theta == 0.0)


def twist_samples(v0: float, w0: float, kin: dict, acc_time: float, nx: int, ntheta: int):
    """``XYThetaIterator``: (vx, vtheta) arrays of every valid pair, x the outer loop."""
    xs = one_d_samples(v0, kin["min_vel_x"], kin["max_vel_x"], kin["acc_lim_x"], kin["decel_lim_x"], acc_time, nx)
    ths = one_d_samples(w0, -kin["max_vel_theta"], kin["max_vel_theta"], kin["acc_lim_theta"],
                        kin["decel_lim_theta"], acc_time, ntheta)
    pairs = [(x, t) for x in xs for t in ths if valid_speed(x, t, kin)]
    arr = np.array(pairs, np.float64).reshape(-1, 2)
    return arr[:, 0].copy(), arr[:, 1].copy()


def time_steps(vx, vtheta, sim_time, discretize_by_time, time_granularity, linear_granularity,
               angular_granularity) -> np.ndarray:
    """``StandardTrajectoryGenerator::getTimeSteps``: the number of equal steps of each trajectory."""
    if discretize_by_time:
        n = np.full(len(vx), math.ceil(sim_time / time_granularity), np.int64)
    else:
        n = np.ceil(np.maximum(np.abs(vx) * sim_time / linear_granularity,
                               np.abs(vtheta) * sim_time / angular_granularity)).astype(np.int64)
    return np.maximum(n, 1)


def generate_trajectories(x, y, theta, v0, w0, vx, vtheta, steps, sim_time, kin, ramp, include_last,
                          limit_vel_cmd):
    """Every trajectory's poses, padded to one length: xs, ys, yaws (M, L), count (M,), and the
    twist nav2 commands for each (``traj.velocity``: the command, or its first ramped velocity with
    limit_vel_cmd_in_traj). `ramp`: the Standard generator's ``computeNewVelocity`` (towards the
    command at the acceleration limits each step); else LimitedAccelGenerator's (the command)."""
    m, k_max = len(vx), int(steps.max()) if len(vx) else 1
    dt = sim_time / steps
    length = k_max + 1 + int(include_last)
    xs, ys, yaws = (np.empty((m, length)) for _ in range(3))
    cx, cy, cth = np.full(m, float(x)), np.full(m, float(y)), np.full(m, float(theta))
    xs[:, 0], ys[:, 0], yaws[:, 0] = cx, cy, cth
    vel_x, vel_th = np.full(m, float(v0)), np.full(m, float(w0))
    cmd_x, cmd_th = vx.copy(), vtheta.copy()
    for k in range(k_max):
        active = k < steps
        if ramp:
            vel_x = project_velocity(vel_x, kin["acc_lim_x"], kin["decel_lim_x"], dt, vx)
            vel_th = project_velocity(vel_th, kin["acc_lim_theta"], kin["decel_lim_theta"], dt, vtheta)
            if k == 0 and limit_vel_cmd:
                cmd_x, cmd_th = vel_x.copy(), vel_th.copy()
        else:
            vel_x, vel_th = vx, vtheta
        cx = np.where(active, cx + vel_x * np.cos(cth) * dt, cx)
        cy = np.where(active, cy + vel_x * np.sin(cth) * dt, cy)
        cth = np.where(active, cth + vel_th * dt, cth)
        xs[:, k + 1], ys[:, k + 1], yaws[:, k + 1] = cx, cy, cth
    if include_last:
        xs[:, -1], ys[:, -1], yaws[:, -1] = cx, cy, cth
    return xs, ys, yaws, steps + 1 + int(include_last), cmd_x, cmd_th


def yaw_at(yaws: np.ndarray, steps: np.ndarray, sim_time: float, t: float) -> np.ndarray:
    """The yaw at time t (pose k at k T / n), linearly between poses, clamped to the trajectory."""
    out = np.empty(len(steps))
    for i, n in enumerate(steps):
        dt = sim_time / n
        k = 0
        while k < n and not (t < (k + 1) * dt):
            k += 1
        if k >= n or t <= 0.0:
            out[i] = yaws[i, n] if k >= n else yaws[i, 0]
        else:
            out[i] = yaws[i, k] + (yaws[i, k + 1] - yaws[i, k]) * ((t - k * dt) / dt)
    return out


# ----------------------------------------------------------------------------- the plan


def transform_plan(plan: np.ndarray, x: float, y: float, dist_threshold: float, prune_plan: bool,
                   prune_distance: float, forward_prune_distance: float, shorten: bool) -> tuple[int, int]:
    """``transformGlobalPlan``: the [begin, end) of the plan handed to the critics (module docstring)."""
    n = len(plan)
    start_thr = min(dist_threshold, prune_distance) if prune_plan else dist_threshold
    end_thr = min(dist_threshold, forward_prune_distance) if shorten else dist_threshold
    cum = np.cumsum(np.hypot(np.diff(plan[:, 0]), np.diff(plan[:, 1])))  # sequential, as nav2's loop
    over = np.flatnonzero(cum > prune_distance)
    prune_point = int(over[0]) + 1 if len(over) else n
    d = np.hypot(plan[:, 0] - x, plan[:, 1] - y)
    near = np.flatnonzero(d[:prune_point] < start_thr)
    begin = int(near[0]) if len(near) else prune_point
    far = np.flatnonzero(d[begin:] > end_thr)
    return begin, (begin + int(far[0]) if len(far) else n)


def adjust_plan_resolution(points: np.ndarray, resolution: float) -> np.ndarray:
    """nav_2d_utils ``adjustPlanResolution``: points inserted into gaps of more than two cells."""
    out = [points[0]]
    last = points[0]
    min_sq = resolution * resolution * 4.0
    for p in points[1:]:
        sq = (p[0] - last[0]) * (p[0] - last[0]) + (p[1] - last[1]) * (p[1] - last[1])
        if sq > min_sq:
            steps = int((math.sqrt(sq) - math.sqrt(min_sq)) / resolution) - 1
            if steps > 1:
                dx, dy = (p[0] - last[0]) / steps, (p[1] - last[1]) / steps
                out.extend((last[0] + j * dx, last[1] + j * dy) for j in range(1, steps))
        out.append(p)
        last = p
    return np.array(out, np.float64).reshape(-1, 2)


def plan_seeds(adjusted: np.ndarray, grid: dc.LocalGrid) -> tuple[np.ndarray, np.ndarray | None]:
    """PathDist's seed cells (the plan's cells from the first on the grid until it leaves) and
    GoalDist's (``getLastPoseOnCostmap``: the last cell on the grid before the plan leaves it)."""
    mx, my, on = grid.cells(adjusted[:, 0], adjusted[:, 1])
    first = np.flatnonzero(on)
    if not len(first):
        return np.empty((0, 2), np.int64), None
    leave = np.flatnonzero(~on[first[0]:])
    stop = first[0] + (int(leave[0]) if len(leave) else len(on) - first[0])
    seeds = np.stack([mx[first[0]:stop], my[first[0]:stop]], axis=1)
    return seeds, seeds[-1]


# ----------------------------------------------------------------------------- the controller


class DWBController:
    """nav2's DWB, one instance per episode (it keeps the pruned plan, RotateToGoal's window and
    Oscillation's trends). :meth:`plan` runs the compiled step (:mod:`dwb_kernel`),
    :meth:`plan_reference` the numpy reference; both make the same decision."""

    def __init__(self, *, min_vel_x=0.0, max_vel_x=0.26, max_vel_theta=1.0, min_speed_xy=0.0, max_speed_xy=0.26,
                 min_speed_theta=0.0, acc_lim_x=2.5, acc_lim_theta=3.2, decel_lim_x=-2.5, decel_lim_theta=-3.2,
                 vx_samples=20, vtheta_samples=20, trajectory_generator_name="dwb_plugins::LimitedAccelGenerator",
                 sim_period=None, sim_time=1.7, discretize_by_time=False, time_granularity=0.5,
                 linear_granularity=0.05, angular_granularity=0.025, include_last_point=True,
                 limit_vel_cmd_in_traj=False,
                 critics=("RotateToGoal", "Oscillation", "BaseObstacle", "GoalAlign", "PathAlign", "PathDist",
                          "GoalDist"),
                 prune_plan=True, prune_distance=2.0, forward_prune_distance=2.0, shorten_transformed_plan=True,
                 short_circuit_trajectory_evaluation=True, xy_goal_tolerance=0.25, trans_stopped_velocity=0.25,
                 path_length_tolerance=1.0, local_costmap_width=3.0, local_costmap_resolution=0.05,
                 inflation_radius=0.70, cost_scaling_factor=3.0,
                 BaseObstacle_scale=0.02, BaseObstacle_sum_scores=False,
                 ObstacleFootprint_scale=1.0, ObstacleFootprint_sum_scores=False,
                 GoalAlign_scale=24.0, GoalAlign_forward_point_distance=0.1, GoalAlign_aggregation_type="last",
                 PathAlign_scale=32.0, PathAlign_forward_point_distance=0.1, PathAlign_aggregation_type="last",
                 GoalDist_scale=24.0, GoalDist_aggregation_type="last",
                 PathDist_scale=32.0, PathDist_aggregation_type="last",
                 RotateToGoal_scale=32.0, RotateToGoal_slowing_factor=5.0, RotateToGoal_lookahead_time=-1.0,
                 Oscillation_scale=1.0, Oscillation_oscillation_reset_dist=0.05,
                 Oscillation_oscillation_reset_angle=0.2, Oscillation_oscillation_reset_time=-1.0,
                 Oscillation_x_only_threshold=0.05, Twirling_scale=1.0,
                 PreferForward_scale=1.0, PreferForward_penalty=1.0, PreferForward_strafe_x=0.1,
                 PreferForward_strafe_theta=0.2, PreferForward_theta_scale=10.0, seed: int = 0):
        opts = {k: v for k, v in locals().items() if k not in ("self", "seed")}
        unknown = [c for c in critics if c not in dc.CRITICS]
        if unknown or not critics:
            raise ValueError(f"critics must be a non-empty list of {dc.CRITICS}; got {list(critics)}")
        if trajectory_generator_name not in GENERATORS:
            raise ValueError(f"trajectory_generator_name must be one of {GENERATORS}")
        for name in ("GoalAlign", "PathAlign", "GoalDist", "PathDist"):
            if opts[f"{name}_aggregation_type"].lower() not in dc.AGGREGATIONS:
                raise ValueError(f"{name}_aggregation_type must be one of {dc.AGGREGATIONS}")
            opts[f"{name}_aggregation_type"] = opts[f"{name}_aggregation_type"].lower()
        opts["critics"] = tuple(critics)
        self.options = opts
        self.seed = seed  # DWB draws nothing at random
        self.compiled = loop_compiled()  # read once, as DWAPlanner does
        self.reference_steps = 0  # plan(): steps that fell back to the reference
        self._path_object = None  # the observation's global_path last seen (identity: no comparison)
        self._path_source = None  # its values
        self._plan = None  # the plan as pruned so far
        self._kernel_constants = None  # dwb_kernel.run's inputs that stay the same over an episode
        self.reset_critics()
        self._prev_pose = (0.0, 0.0, 0.0)  # Oscillation's prev_stationary_pose_ and reset time
        self._prev_time = 0.0

    def reset_critics(self) -> None:
        """``newPathReceived``: RotateToGoal's window and Oscillation's trends start afresh."""
        self.in_window = False
        self.rotating = False
        self.x_trend, self.theta_trend = dc.CommandTrend(), dc.CommandTrend()

    # ------------------------------------------------------------------ shared parts of a step

    def kinematics(self, robot) -> dict:
        """nav2's kinematic limits capped by the robot's own (module docstring)."""
        o = self.options
        return {"min_vel_x": max(o["min_vel_x"], robot.min_speed), "max_vel_x": min(o["max_vel_x"], robot.max_speed),
                "max_vel_theta": min(o["max_vel_theta"], robot.max_yaw_rate),
                "min_speed_xy": o["min_speed_xy"], "max_speed_xy": min(o["max_speed_xy"], robot.max_speed),
                "min_speed_theta": o["min_speed_theta"], "acc_lim_x": min(o["acc_lim_x"], robot.max_accel),
                "decel_lim_x": max(o["decel_lim_x"], -robot.max_accel),
                "acc_lim_theta": min(o["acc_lim_theta"], robot.max_yaw_accel),
                "decel_lim_theta": max(o["decel_lim_theta"], -robot.max_yaw_accel)}

    def _acc_time(self, obs) -> float:
        if self.options["trajectory_generator_name"] == GENERATORS[1]:
            return self.options["sim_time"]
        return obs.dt if self.options["sim_period"] is None else self.options["sim_period"]

    def _take_path(self, obs) -> None:
        """A new global path (or guidance segment) starts a new plan and resets the critics
        (``newPathReceived``); the same one (the same object, or equal values) keeps the pruned plan."""
        given = obs.global_path
        if given is not None and given is self._path_object:
            return
        src = np.array([obs.previous_waypoint, obs.local_goal], np.float64) if given is None else given
        src = np.asarray(src, np.float64).reshape(-1, 2)
        self._path_object = given
        if self._path_source is not None and np.array_equal(src, self._path_source):
            return
        self._path_source = src.copy()
        self._plan = np.ascontiguousarray(src.copy())
        seg = np.diff(src, axis=0)
        moves = np.flatnonzero(np.hypot(seg[:, 0], seg[:, 1]) > 0)
        last = seg[moves[-1]] if len(moves) else np.array([1.0, 0.0])
        self.goal_yaw = math.atan2(last[1], last[0])
        self.reset_critics()

    def _finish(self, obs, status: int, v: float, w: float, begin: int, in_window: bool, rotating: bool):
        """Keep what the step changed (pruned plan, RotateToGoal's window) and debrief Oscillation."""
        keep = min(begin, len(self._plan) - 1)  # nav2 may erase the whole plan; the goal stays here
        if self.options["prune_plan"] and keep > 0:
            self._plan = self._plan[keep:]
        self.in_window, self.rotating = bool(in_window), bool(rotating)
        cmd = (float(v), float(w)) if status == OK else (0.0, 0.0)
        o = self.options
        x, y, th = (float(c) for c in obs.pose)
        flag = self.x_trend.update(cmd[0])
        if o["Oscillation_x_only_threshold"] < 0.0 or abs(cmd[0]) <= o["Oscillation_x_only_threshold"]:
            flag |= self.theta_trend.update(cmd[1])
        if flag:
            self._prev_pose, self._prev_time = (x, y, th), float(obs.time_s)
        if self.x_trend.flipped or self.theta_trend.flipped:
            px, py, pth = self._prev_pose
            reset = (o["Oscillation_oscillation_reset_dist"] >= 0.0
                     and (x - px) ** 2 + (y - py) ** 2 > o["Oscillation_oscillation_reset_dist"] ** 2)
            reset |= (o["Oscillation_oscillation_reset_angle"] >= 0.0
                      and float(dc.angle_between(pth, th)) > o["Oscillation_oscillation_reset_angle"])
            reset |= (o["Oscillation_oscillation_reset_time"] >= 0.0
                      and float(obs.time_s) - self._prev_time > o["Oscillation_oscillation_reset_time"])
            if reset:
                self.x_trend, self.theta_trend = dc.CommandTrend(), dc.CommandTrend()
        return cmd

    # ------------------------------------------------------------------ the two implementations

    def plan(self, observation) -> tuple[float, float]:
        """One control step, compiled (:func:`dwb_kernel.dwb_step`); the reference where the
        kernel cannot run it (no numba, a field that is not a :class:`DistanceField`, a local
        window over two tiles of a tiled field)."""
        if self.compiled and isinstance(observation.static_clearance, DistanceField):
            from soadwa_cli.local_planning import dwb_kernel

            self._take_path(observation)
            out = dwb_kernel.run(self, observation)
            if out is not None:
                return self._finish(observation, *out[:6])
        self.reference_steps += 1
        return self.plan_reference(observation)

    def plan_reference(self, observation) -> tuple[float, float]:
        """One control step in numpy (the module docstring's five parts)."""
        self._take_path(observation)
        status, v, w, begin, in_window, rotating, _, _ = self.step_reference(observation)
        return self._finish(observation, status, v, w, begin, in_window, rotating)

    def step_reference(self, obs, details: bool = False):
        """(status, v, omega, begin, in_window, rotating, legal count, best total) of one step,
        changing no state (for :meth:`plan_reference` and the tests); with `details`, also every
        twist's (vx, vtheta, total, legal) arrays (None where the step ends before scoring)."""
        out = self._step(obs)
        return out if details else out[:8]

    def _step(self, obs):
        o = self.options
        x, y, th = (float(c) for c in obs.pose)
        v0, w0 = float(obs.velocity[0]), float(obs.velocity[1])
        robot = obs.robot
        grid = dc.LocalGrid.around(x, y, o["local_costmap_width"], o["local_costmap_resolution"])
        res, size = grid.resolution, grid.size
        plan = self._plan
        begin, end = transform_plan(plan, x, y, size * res / 2.0, o["prune_plan"], o["prune_distance"],
                                    o["forward_prune_distance"], o["shorten_transformed_plan"])
        in_window, rotating = self.in_window, self.rotating
        if end <= begin:
            return EMPTY_PLAN, 0.0, 0.0, begin, in_window, rotating, 0, 0.0, None
        local = plan[begin:end]
        gx, gy = float(plan[-1, 0]), float(plan[-1, 1])
        # RotateToGoal::prepare
        dxy_sq = (x - gx) * (x - gx) + (y - gy) * (y - gy)
        seg = np.hypot(np.diff(local[:, 0]), np.diff(local[:, 1]))
        path_length = float(np.cumsum(seg)[-1]) if len(seg) else 0.0  # summed in order, as nav2
        tol, stopped = o["xy_goal_tolerance"], o["trans_stopped_velocity"]
        in_window = in_window or (dxy_sq <= tol * tol and path_length <= o["path_length_tolerance"])
        speed_sq = v0 * v0
        rotating = rotating or (in_window and speed_sq <= stopped * stopped)
        # the map-grid critics' grids
        path_cells, goal_cell = plan_seeds(adjust_plan_resolution(local, res), grid)
        path_grid = dc.manhattan_grid(path_cells, size)
        goal_grid = dc.manhattan_grid([] if goal_cell is None else goal_cell[None], size)
        angle = math.atan2(gy - y, gx - x)
        shifted = local.copy()
        shifted[-1, 0] += o["GoalAlign_forward_point_distance"] * math.cos(angle)
        shifted[-1, 1] += o["GoalAlign_forward_point_distance"] * math.sin(angle)
        _, align_cell = plan_seeds(adjust_plan_resolution(shifted, res), grid)
        align_grid = dc.manhattan_grid([] if align_cell is None else align_cell[None], size)
        # twists and trajectories
        kin = self.kinematics(robot)
        vx, vth = twist_samples(v0, w0, kin, self._acc_time(obs), o["vx_samples"], o["vtheta_samples"])
        if len(vx) == 0:
            return NO_LEGAL, 0.0, 0.0, begin, in_window, rotating, 0, 0.0, None
        steps = time_steps(vx, vth, o["sim_time"], o["discretize_by_time"], o["time_granularity"],
                           o["linear_granularity"], o["angular_granularity"])
        ramp = o["trajectory_generator_name"] == GENERATORS[1]
        xs, ys, yaws, count, cmd_x, cmd_th = generate_trajectories(
            x, y, th, v0, w0, vx, vth, steps, o["sim_time"], kin, ramp, o["include_last_point"],
            ramp and o["limit_vel_cmd_in_traj"])
        r, R, k = robot.radius_m, o["inflation_radius"], o["cost_scaling_factor"]
        mx, my, on = grid.cells(xs, ys)
        raw, legal = {}, {}
        names = o["critics"]
        if "BaseObstacle" in names or "ObstacleFootprint" in names:
            d = dc.clearance(xs, ys, obs.static_clearance, obs.pedestrian_pos, obs.pedestrian_radius)
            raw["BaseObstacle"], legal["BaseObstacle"] = dc.base_obstacle(d, on, count, r, R, k,
                                                                          o["BaseObstacle_sum_scores"])
            box_on = grid.cells(xs - r, ys - r)[2] & grid.cells(xs + r, ys + r)[2]
            raw["ObstacleFootprint"], legal["ObstacleFootprint"] = dc.obstacle_footprint(
                d, box_on, count, r, R, k, o["ObstacleFootprint_sum_scores"])
        raw["PathDist"], legal["PathDist"] = dc.path_dist(dc.grid_values(path_grid, mx, my, on), on, count,
                                                          o["PathDist_aggregation_type"], size)
        raw["GoalDist"], legal["GoalDist"] = dc.goal_dist(dc.grid_values(goal_grid, mx, my, on), on, count,
                                                          o["GoalDist_aggregation_type"], size)
        for name, values in (("PathAlign", path_grid), ("GoalAlign", align_grid)):
            fpd = o[f"{name}_forward_point_distance"]
            fmx, fmy, fon = grid.cells(xs + fpd * np.cos(yaws), ys + fpd * np.sin(yaws))
            critic = dc.path_align if name == "PathAlign" else dc.goal_align
            raw[name], legal[name] = critic(dc.grid_values(values, fmx, fmy, fon), fon, count,
                                            o[f"{name}_aggregation_type"], size)
        t = o["RotateToGoal_lookahead_time"]
        end_yaw = yaws[np.arange(len(count)), count - 1] if t < 0 else yaw_at(yaws, steps, o["sim_time"], t)
        raw["RotateToGoal"], legal["RotateToGoal"] = dc.rotate_to_goal(
            cmd_x, end_yaw, in_window, rotating, speed_sq, self.goal_yaw, o["RotateToGoal_slowing_factor"])
        raw["Oscillation"], legal["Oscillation"] = dc.oscillation(cmd_x, cmd_th, self.x_trend, self.theta_trend)
        raw["Twirling"], legal["Twirling"] = dc.twirling(cmd_th)
        raw["PreferForward"], legal["PreferForward"] = dc.prefer_forward(
            cmd_x, cmd_th, o["PreferForward_penalty"], o["PreferForward_strafe_x"], o["PreferForward_strafe_theta"],
            o["PreferForward_theta_scale"])
        scales = self.effective_scales(x, y, gx, gy)
        total, ok = dc.weighted_score(raw, legal, scales)
        best = dc.best_trajectory(total, ok)
        scored = (cmd_x, cmd_th, total, ok)
        if best < 0:
            return NO_LEGAL, 0.0, 0.0, begin, in_window, rotating, 0, 0.0, scored
        return (OK, float(cmd_x[best]), float(cmd_th[best]), begin, in_window, rotating, int(ok.sum()),
                float(total[best]), scored)

    def effective_scales(self, x: float, y: float, gx: float, gy: float) -> dict:
        """{critic: nav2's getScale()} in the critics' order; PathAlign's is 0 within its forward
        point distance of the goal (``zero_scale_``)."""
        o = self.options
        out = {}
        for name in o["critics"]:
            s = dc.effective_scale(name, o[f"{name}_scale"], o["local_costmap_resolution"])
            fpd = o["PathAlign_forward_point_distance"]
            if name == "PathAlign" and (x - gx) * (x - gx) + (y - gy) * (y - gy) <= fpd * fpd:
                s = 0.0
            out[name] = s
        return out
