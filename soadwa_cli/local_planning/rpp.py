"""nav2's Regulated Pure Pursuit controller (``nav2_regulated_pure_pursuit_controller``).

One control step (``RegulatedPurePursuitController::computeVelocityCommands``), the robot at
(x, y, theta) with last command (v0, omega0):

1. Path (``PathHandler::transformGlobalPlan``): the global path, densified to a pose every
   :data:`PATH_SPACING_M` (nav2's planners give one a cell of the 5 cm global costmap), is pruned
   to its pose closest to the robot among those within ``max_robot_pose_search_dist`` of path
   length from the last one kept (``min_by``: the last of equal distances; one pose earlier when
   it is the last of that stretch, so two remain), and cut at the first pose farther than
   :data:`COSTMAP_EXTENT_M` from the robot (half the 3 m local costmap); the poses go into the
   robot's frame: x_r = c dx + s dy, y_r = -s dx + c dy.
2. Lookahead (``getLookAheadDistance``): L = clamp(|v0| lookahead_time, min_lookahead_dist,
   max_lookahead_dist) with ``use_velocity_scaled_lookahead_dist`` (ON here: the issue asks for a
   lookahead scaled by speed; nav2's default is off), else ``lookahead_dist``.
3. Carrot (``getLookAheadPoint`` of nav2 jazzy, ``circleSegmentIntersection``): the first window
   pose at least L from the robot; between it and the pose before, the point of the segment on
   the circle of radius L (x = (D dy + sgn(dd) dx sqrt(L^2 dr^2 - D^2)) / dr^2, y = (-D dx +
   sgn(dd) dy sqrt(...)) / dr^2, D = x1 y2 - x2 y1, dd = |p2|^2 - |p1|^2); the last pose if none
   is that far. (nav2 rolling now walks the path length instead, with a linear interpolation.)
4. Curvature (``calculateCurvature``): k = 2 y_c / (x_c^2 + y_c^2) (0 when that is <= 0.001).
5. Rotate to the path (``shouldRotateToPath``, ``rotateToHeading``): if ``use_rotate_to_heading``
   and |atan2(y_c, x_c)| > ``rotate_to_heading_min_angle``: v = 0, omega = sgn *
   ``rotate_to_heading_angular_vel`` clamped to omega0 +- ``max_angular_accel`` dt, and to
   sqrt(2 ``max_angular_accel`` |angle|) so as not to overshoot.
6. Otherwise the regulations (``applyConstraints``, ``regulation_functions.hpp``), from
   ``desired_linear_vel``:
   curvature: R = 1 / |k|; if R < r_min (``regulated_linear_scaling_min_radius``), v_k = v (1 - |R - r_min| / r_min);
   cost: the costmap cost c at the robot; if c != 0 (and not unknown), d = (s r_ins - ln c + ln 253) / s
   (s = ``inflation_cost_scaling_factor``, r_ins the robot radius), and if d < ``cost_scaling_dist``,
   v_c = v ``cost_scaling_gain`` d / ``cost_scaling_dist``;
   v = max(min(v_k, v_c), ``regulated_linear_scaling_min_speed``); approach: if the window's path length is
   below ``approach_velocity_scaling_dist``, v = min(v, max(v |p_last| / approach_velocity_scaling_dist,
   ``min_approach_linear_velocity``)); v = clamp(|v|, 0, desired_linear_vel); omega = v k.
7. Collision (``CollisionChecker::isCollisionImminent``, ``use_collision_detection``): the robot
   now, then poses every dt_p along the commanded motion (dt_p = resolution / |v|, or 2 sin(res / 2 /
   r) / |omega| when turning on the spot), up to ``max_allowed_time_to_collision_up_to_carrot``
   and no farther than the carrot; a pose is in collision where the robot's disc touches an obstacle
   (distance <= its radius: nav2's footprint cost of a round footprint reaching LETHAL). nav2 then
   throws NoValidControl and its controller server stops the robot: here the command is (0, 0).
8. soadwa: the command is clipped to the robot's window (speed and yaw limits, from (v0, omega0) by
   the accelerations, as the adapter does; nav2 leaves that to its velocity smoother), omega
   recomputed as v k after a clipped speed while tracking, so the arc stays the carrot's.

Costmap (the common brief): the cost at a point is nav2's inflation cost of its distance d to the
nearest obstacle, d = min(distance field, distance to each visible pedestrian disc's edge): 254 at d
<= 0, 253 at d <= r, trunc(252 exp(-cost_scaling_factor (d - r))) up to ``inflation_radius``, else 0
(``InflationLayer::computeCost``; local costmap of nav2_bringup's ``nav2_params.yaml``: 0.7 m, 3.0).

Not implemented (nav2 defaults off, or nothing to act on here): ``use_dynamic_window`` (DWPP),
``allow_reversing`` (the robot does not reverse), ``use_cancel_deceleration``,
``interpolate_curvature_after_goal``, ``min_distance_to_obstacle``, and the rotation to the goal's
heading (``shouldRotateToGoalHeading``: our goals have no heading; the episode ends at the goal).
``use_fixed_curvature_lookahead`` with ``curvature_lookahead_dist`` is implemented.

:meth:`RPPController.plan_reference` is the numpy / ``math`` reference; :meth:`RPPController.plan`
runs :func:`soadwa_cli.local_planning.rpp_kernel.rpp_step`, the same operations, and falls back to
the reference when the distance field's block does not hold the step's look-ups.
"""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.accel import loop_compiled
from soadwa_cli.grids.distance_field import DistanceField

PATH_SPACING_M = 0.05  # nav2_params.yaml: global_costmap resolution (a planner's pose a cell)
COSTMAP_EXTENT_M = 1.5  # nav2_params.yaml: local_costmap width / height 3 m, rolling: half of it ahead
COSTMAP_RESOLUTION_M = 0.05  # nav2_params.yaml: local_costmap resolution (the collision check's step)
TRACK, ROTATING, STOPPED = 0, 1, 2

_SRC = "nav2_regulated_pure_pursuit_controller/src/parameter_handler.cpp"
NAV2_PARAMETERS = (  # (name, default, unit, where nav2 sets it)
    ("desired_linear_vel", 0.5, "m/s", f"{_SRC}, declare default 0.5 (nav2 rolling: max_linear_vel, this name deprecated)"),
    ("lookahead_dist", 0.6, "m", f"{_SRC}, declare default 0.6"),
    ("min_lookahead_dist", 0.3, "m", f"{_SRC}, declare default 0.3"),
    ("max_lookahead_dist", 0.9, "m", f"{_SRC}, declare default 0.9"),
    ("lookahead_time", 1.5, "s", f"{_SRC}, declare default 1.5"),
    ("use_velocity_scaled_lookahead_dist", True, "", f"{_SRC}, declare default false; soadwa: true (issue 24: a lookahead scaled by speed)"),
    ("use_regulated_linear_velocity_scaling", True, "", f"{_SRC}, declare default true"),
    ("use_cost_regulated_linear_velocity_scaling", True, "", f"{_SRC}, declare default true"),
    ("regulated_linear_scaling_min_radius", 0.9, "m", f"{_SRC}, declare default 0.90"),
    ("regulated_linear_scaling_min_speed", 0.25, "m/s", f"{_SRC}, declare default 0.25"),
    ("cost_scaling_dist", 0.6, "m", f"{_SRC}, declare default 0.6"),
    ("cost_scaling_gain", 1.0, "", f"{_SRC}, declare default 1.0"),
    ("inflation_cost_scaling_factor", 3.0, "1/m", f"{_SRC}, declare default 3.0"),
    ("use_rotate_to_heading", True, "", f"{_SRC}, declare default true"),
    ("rotate_to_heading_min_angle", 0.785, "rad", f"{_SRC}, declare default 0.785"),
    ("rotate_to_heading_angular_vel", 1.8, "rad/s", f"{_SRC}, declare default 1.8"),
    ("max_angular_accel", 3.2, "rad/s^2", f"{_SRC}, declare default 3.2"),
    ("use_collision_detection", True, "", f"{_SRC}, declare default true"),
    ("max_allowed_time_to_collision_up_to_carrot", 1.0, "s", f"{_SRC}, declare default 1.0"),
    ("approach_velocity_scaling_dist", 0.6, "m", f"{_SRC}, declare default 0.6"),
    ("min_approach_linear_velocity", 0.05, "m/s", f"{_SRC}, declare default 0.05"),
    ("use_fixed_curvature_lookahead", False, "", f"{_SRC}, declare default false"),
    ("curvature_lookahead_dist", 0.6, "m", f"{_SRC}, declare default 0.6"),
    ("max_robot_pose_search_dist", 1.5, "m", f"{_SRC} (jazzy), declare default costmap_size_x / 2: 3 m local costmap of nav2_params.yaml"),
    ("inflation_radius", 0.7, "m", "nav2_bringup/params/nav2_params.yaml, local_costmap inflation_layer.inflation_radius"),
    ("cost_scaling_factor", 3.0, "1/m", "nav2_bringup/params/nav2_params.yaml, local_costmap inflation_layer.cost_scaling_factor"),
)


def densify(points: np.ndarray, spacing: float = PATH_SPACING_M) -> tuple[np.ndarray, np.ndarray]:
    """(xs, ys) of the polyline with a pose at most `spacing` apart along every segment (float64,
    contiguous); repeated points dropped."""
    pts = np.asarray(points, float).reshape(-1, 2)
    keep = np.ones(len(pts), bool)
    keep[1:] = np.any(np.diff(pts, axis=0) != 0, axis=1)
    pts = pts[keep]
    if len(pts) < 2:
        pts = np.vstack([pts, pts])
    seg = np.diff(pts, axis=0)
    k = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing)).astype(np.int64)  # poses a segment
    which = np.repeat(np.arange(len(seg)), k)
    j = np.arange(len(which)) - np.repeat(np.cumsum(k) - k, k) + 1  # 1 .. k along each segment
    t = (j / k[which])[:, None]
    dense = np.vstack([pts[:1], pts[which] + seg[which] * t])
    return np.ascontiguousarray(dense[:, 0]), np.ascontiguousarray(dense[:, 1])


def pose_cost(d: float, radius: float, inflation_radius: float, cost_scaling_factor: float) -> float:
    """nav2's inflation cost (InflationLayer::computeCost) of a point at distance d from the nearest obstacle."""
    if d <= 0.0:
        return 254.0
    if d <= radius:
        return 253.0
    if d <= inflation_radius:
        return float(int(min(252.0 * math.exp(-1.0 * cost_scaling_factor * (d - radius)), 252.0)))
    return 0.0


def curvature_constraint(v: float, curvature: float, min_radius: float) -> float:
    """heuristics::curvatureConstraint."""
    if curvature == 0.0:
        return v
    radius = abs(1.0 / curvature)
    return v * (1.0 - abs(radius - min_radius) / min_radius) if radius < min_radius else v


def cost_constraint(v: float, cost: float, inscribed_radius: float, factor: float, scaling_dist: float,
                    gain: float) -> float:
    """heuristics::costConstraint: the distance the cost implies, and the speed scaled by it."""
    if cost == 0.0 or cost == 255.0:
        return v
    d_min = (factor * inscribed_radius - math.log(cost) + math.log(253.0)) / factor
    return v * (gain * d_min / scaling_dist) if d_min < scaling_dist else v


def circle_segment_intersection(x1: float, y1: float, x2: float, y2: float, r: float) -> tuple[float, float]:
    """nav2 circleSegmentIntersection: the point of segment p1 p2 on the circle of radius r about the
    origin (p1 inside, p2 outside)."""
    dx, dy = x2 - x1, y2 - y1
    dr2 = dx * dx + dy * dy
    big_d = x1 * y2 - x2 * y1
    dd = (x2 * x2 + y2 * y2) - (x1 * x1 + y1 * y1)
    root = math.sqrt(max(r * r * dr2 - big_d * big_d, 0.0))
    sign = math.copysign(1.0, dd)
    return (big_d * dy + sign * dx * root) / dr2, (-big_d * dx + sign * dy * root) / dr2


def lookahead_point(xr: np.ndarray, yr: np.ndarray, dist: float) -> tuple[float, float]:
    """getLookAheadPoint (nav2 jazzy) on the window in the robot frame."""
    far = np.nonzero(np.sqrt(xr * xr + yr * yr) >= dist)[0]
    if len(far) == 0:
        return float(xr[-1]), float(yr[-1])
    j = int(far[0])
    if j == 0:
        return float(xr[0]), float(yr[0])
    return circle_segment_intersection(float(xr[j - 1]), float(yr[j - 1]), float(xr[j]), float(yr[j]), dist)


def curvature_of(x: float, y: float) -> float:
    d2 = x * x + y * y
    return 2.0 * y / d2 if d2 > 0.001 else 0.0


def _window(v0: float, rate: float, hi: float, lo: float, dt: float) -> tuple[float, float]:
    a, b = max(lo, v0 - rate * dt), min(hi, v0 + rate * dt)
    if a > b:
        a = b = min(max(v0, lo), hi)
    return a, b


class RPPController:
    """Regulated Pure Pursuit as a local planner plugin (module docstring). Options: nav2's names and
    defaults (:data:`NAV2_PARAMETERS`), metres, seconds, radians. One instance an episode: it keeps
    the pruned path between steps. `seed` is accepted for the protocol (RPP draws nothing)."""

    def __init__(self, *, desired_linear_vel: float = 0.5, lookahead_dist: float = 0.6,
                 min_lookahead_dist: float = 0.3, max_lookahead_dist: float = 0.9, lookahead_time: float = 1.5,
                 use_velocity_scaled_lookahead_dist: bool = True, use_regulated_linear_velocity_scaling: bool = True,
                 use_cost_regulated_linear_velocity_scaling: bool = True,
                 regulated_linear_scaling_min_radius: float = 0.9, regulated_linear_scaling_min_speed: float = 0.25,
                 cost_scaling_dist: float = 0.6, cost_scaling_gain: float = 1.0,
                 inflation_cost_scaling_factor: float = 3.0, use_rotate_to_heading: bool = True,
                 rotate_to_heading_min_angle: float = 0.785, rotate_to_heading_angular_vel: float = 1.8,
                 max_angular_accel: float = 3.2, use_collision_detection: bool = True,
                 max_allowed_time_to_collision_up_to_carrot: float = 1.0,
                 approach_velocity_scaling_dist: float = 0.6, min_approach_linear_velocity: float = 0.05,
                 use_fixed_curvature_lookahead: bool = False, curvature_lookahead_dist: float = 0.6,
                 max_robot_pose_search_dist: float = 1.5, inflation_radius: float = 0.7,
                 cost_scaling_factor: float = 3.0, seed: int = 0, compiled: bool | None = None):
        values = dict(locals())
        for name in ("self", "seed", "compiled", "__class__"):
            values.pop(name, None)
        for name, value in values.items():
            if not isinstance(value, bool) and not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        for name in ("desired_linear_vel", "min_lookahead_dist", "max_lookahead_dist", "regulated_linear_scaling_min_radius",
                     "cost_scaling_dist", "inflation_cost_scaling_factor", "approach_velocity_scaling_dist",
                     "cost_scaling_factor"):
            if not values[name] > 0:
                raise ValueError(f"{name} must be > 0")
        if min_lookahead_dist > max_lookahead_dist:
            raise ValueError("min_lookahead_dist must not exceed max_lookahead_dist")
        self.params = values
        self.seed = int(seed)
        self.compiled = loop_compiled() if compiled is None else bool(compiled)
        self.reference_steps = 0
        self._source = None  # the global path the dense path was made from
        self._px = self._py = None
        self._begin = 0  # nav2 erases the poses before this one (path pruning)
        self.last_mode = TRACK
        if self.compiled:
            self._setup_kernel()

    def _setup_kernel(self) -> None:
        from soadwa_cli.local_planning import rpp_kernel

        self._kernel = rpp_kernel
        p = self.params
        self._kflags = np.array([p["use_velocity_scaled_lookahead_dist"], p["use_regulated_linear_velocity_scaling"],
                                 p["use_cost_regulated_linear_velocity_scaling"], p["use_rotate_to_heading"],
                                 p["use_collision_detection"], p["use_fixed_curvature_lookahead"]], np.int64)
        self._kparams_robot = None

    def _kernel_params(self, robot) -> np.ndarray:
        key = (robot.radius_m, robot.min_speed, robot.max_speed, robot.max_yaw_rate, robot.max_accel, robot.max_yaw_accel)
        if self._kparams_robot != key:
            p = self.params
            self._kparams = np.array([
                p["desired_linear_vel"], p["lookahead_dist"], p["min_lookahead_dist"], p["max_lookahead_dist"],
                p["lookahead_time"], p["regulated_linear_scaling_min_radius"], p["regulated_linear_scaling_min_speed"],
                p["cost_scaling_dist"], p["cost_scaling_gain"], p["inflation_cost_scaling_factor"],
                p["rotate_to_heading_min_angle"], p["rotate_to_heading_angular_vel"], p["max_angular_accel"],
                p["max_allowed_time_to_collision_up_to_carrot"], p["approach_velocity_scaling_dist"],
                p["min_approach_linear_velocity"], p["curvature_lookahead_dist"], p["max_robot_pose_search_dist"],
                COSTMAP_EXTENT_M, COSTMAP_RESOLUTION_M, robot.radius_m, p["inflation_radius"], p["cost_scaling_factor"],
                robot.min_speed, robot.max_speed, robot.max_yaw_rate, robot.max_accel, robot.max_yaw_accel], np.float64)
            self._kparams_robot = key
        return self._kparams

    # ------------------------------------------------------------------ the path

    def _path(self, obs) -> tuple[np.ndarray, np.ndarray]:
        """The dense path of this step's global path (made again, and the pruning reset, when it changes)."""
        src = obs.global_path
        if src is None:  # no global path: the straight line from where the robot is to the goal
            if self._px is None or self._source is not None:
                start = np.asarray(obs.pose[:2], float)
                self._px, self._py = densify(np.vstack([start, np.asarray(obs.goal, float)]))
                self._source, self._begin = None, 0
            return self._px, self._py
        if src is not self._source:
            same = (self._source is not None and self._px is not None and np.shape(src) == np.shape(self._source)
                    and np.array_equal(src, self._source))
            if not same:
                self._px, self._py = densify(src)
                self._begin = 0
            self._source = src
        return self._px, self._py

    # ------------------------------------------------------------------ the step

    def plan(self, observation) -> tuple[float, float]:
        """The command of one step: compiled (:mod:`rpp_kernel`) where it can run, else the reference."""
        if self.compiled:
            command = self._plan_compiled(observation)
            if command is not None:
                return command
            self.reference_steps += 1
        return self.plan_reference(observation)

    def _plan_compiled(self, obs):
        field = obs.static_clearance
        if not isinstance(field, DistanceField):
            return None
        px, py = self._path(obs)
        x, y, theta = float(obs.pose[0]), float(obs.pose[1]), float(obs.pose[2])
        box = COSTMAP_EXTENT_M + max(self.params["max_lookahead_dist"], self.params["lookahead_dist"]) + 2 * field.h
        block = field.block(x - box, x + box, y - box, y + box)
        if block is None:
            return None
        table, row0, col0 = block
        robot = obs.robot
        ped_pos = np.ascontiguousarray(obs.pedestrian_pos, np.float64).reshape(-1, 2)
        ped_rad = np.ascontiguousarray(obs.pedestrian_radius, np.float64).reshape(-1)
        status, v, w, begin, mode = self._kernel.rpp_step(
            px, py, self._begin, x, y, theta, math.cos(theta), math.sin(theta), float(obs.velocity[0]),
            float(obs.velocity[1]), float(obs.dt), table, row0, col0, float(field.x0), float(field.y0),
            float(field.inv_h), field.shape[0], field.shape[1], ped_pos, ped_rad, self._kernel_params(robot),
            self._kflags)
        if status:
            return None
        self._begin = begin
        self.last_mode = mode
        return v, w

    def _clearance(self, obs, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Distance to the nearest obstacle at the points: the field (its float32 look-up) or a
        pedestrian disc's edge."""
        d = np.asarray(obs.static_clearance(xs.astype(np.float32), ys.astype(np.float32)), np.float64)
        pos = np.asarray(obs.pedestrian_pos, np.float64).reshape(-1, 2)
        rad = np.asarray(obs.pedestrian_radius, np.float64).reshape(-1)
        for (qx, qy), r in zip(pos.tolist(), rad.tolist()):
            dx, dy = qx - xs, qy - ys
            d = np.minimum(d, np.sqrt(dx * dx + dy * dy) - r)
        return d

    def plan_reference(self, observation) -> tuple[float, float]:
        """One step in numpy and ``math`` (the module docstring's steps 1 to 8)."""
        obs, p = observation, self.params
        px, py = self._path(obs)
        x, y, theta = float(obs.pose[0]), float(obs.pose[1]), float(obs.pose[2])
        v0, w0, dt = float(obs.velocity[0]), float(obs.velocity[1]), float(obs.dt)
        robot = obs.robot
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        b, n_path = self._begin, len(px)
        # 1. prune and window
        seg = np.sqrt(np.diff(px[b:]) ** 2 + np.diff(py[b:]) ** 2)
        over = np.nonzero(np.cumsum(seg) > p["max_robot_pose_search_dist"])[0]
        upper = b + int(over[0]) + 1 if len(over) else n_path
        dist = np.sqrt((x - px[b:upper]) ** 2 + (y - py[b:upper]) ** 2)
        closest = b + int(len(dist) - 1 - np.argmin(dist[::-1]))  # the last minimum
        if closest == upper - 1 and upper - 2 >= b:
            closest = upper - 2
        far = np.nonzero(np.sqrt((px[closest:] - x) ** 2 + (py[closest:] - y) ** 2) > COSTMAP_EXTENT_M)[0]
        end = closest + (int(far[0]) if len(far) else n_path - closest)
        end = max(end, closest + 1)
        dx, dy = px[closest:end] - x, py[closest:end] - y
        xr, yr = cos_t * dx + sin_t * dy, -sin_t * dx + cos_t * dy
        # 2. - 4. lookahead, carrot, curvature
        lookahead = p["lookahead_dist"]
        if p["use_velocity_scaled_lookahead_dist"]:
            lookahead = min(max(abs(v0) * p["lookahead_time"], p["min_lookahead_dist"]), p["max_lookahead_dist"])
        cx, cy = lookahead_point(xr, yr, lookahead)
        curvature = curvature_of(cx, cy)
        rx, ry = cx, cy
        if p["use_fixed_curvature_lookahead"]:
            rx, ry = lookahead_point(xr, yr, p["curvature_lookahead_dist"])
            curvature = curvature_of(rx, ry)
        here = float(self._clearance(obs, np.array([x]), np.array([y]))[0])
        # 5. rotate to the path, or 6. the regulations
        angle = math.atan2(ry, rx)
        mode = TRACK
        if p["use_rotate_to_heading"] and abs(angle) > p["rotate_to_heading_min_angle"]:
            mode, v = ROTATING, 0.0
            sign = 1.0 if angle > 0.0 else -1.0
            acc = p["max_angular_accel"]
            w = min(max(sign * p["rotate_to_heading_angular_vel"], w0 - acc * dt), w0 + acc * dt)
            stop = math.sqrt(2.0 * acc * abs(angle))
            if abs(w) > stop:
                w = sign * stop
        else:
            v = p["desired_linear_vel"]
            curv_v = cost_v = v
            if p["use_regulated_linear_velocity_scaling"]:
                curv_v = curvature_constraint(v, curvature, p["regulated_linear_scaling_min_radius"])
            if p["use_cost_regulated_linear_velocity_scaling"]:
                cost = pose_cost(here, robot.radius_m, p["inflation_radius"], p["cost_scaling_factor"])
                cost_v = cost_constraint(v, cost, robot.radius_m, p["inflation_cost_scaling_factor"],
                                         p["cost_scaling_dist"], p["cost_scaling_gain"])
            v = max(min(cost_v, curv_v), p["regulated_linear_scaling_min_speed"])
            remaining = float(np.cumsum(np.sqrt(np.diff(xr) ** 2 + np.diff(yr) ** 2))[-1]) if len(xr) > 1 else 0.0
            scaling = 1.0
            if remaining < p["approach_velocity_scaling_dist"]:
                scaling = math.sqrt(xr[-1] * xr[-1] + yr[-1] * yr[-1]) / p["approach_velocity_scaling_dist"]
            v = min(v, max(v * scaling, p["min_approach_linear_velocity"]))
            v = min(max(abs(v), 0.0), p["desired_linear_vel"])
            w = v * curvature
        # 7. the collision check along the commanded motion
        if p["use_collision_detection"] and self._collision_imminent(obs, x, y, theta, v, w, math.sqrt(cx * cx + cy * cy), here):
            mode, v, w = STOPPED, 0.0, 0.0
        # 8. the robot's window
        v_lo, v_hi = _window(v0, robot.max_accel, robot.max_speed, robot.min_speed, dt)
        w_lo, w_hi = _window(w0, robot.max_yaw_accel, robot.max_yaw_rate, -robot.max_yaw_rate, dt)
        v = min(max(v, v_lo), v_hi)
        if mode == TRACK:
            w = v * curvature
        w = min(max(w, w_lo), w_hi)
        self._begin = closest
        self.last_mode = mode
        return float(v), float(w)

    def _collision_imminent(self, obs, x, y, theta, v, w, carrot, here) -> bool:
        """CollisionChecker::isCollisionImminent (module docstring, step 7)."""
        radius = obs.robot.radius_m
        if here <= radius:
            return True
        if abs(v) < 0.01 and abs(w) > 0.01:
            step_t = 2.0 * math.sin((COSTMAP_RESOLUTION_M / 2) / radius) / abs(w)
        elif v != 0.0:
            step_t = COSTMAP_RESOLUTION_M / abs(v)
        else:
            return False  # nothing moves: nav2's projection time is infinite
        xs, ys = [], []
        qx, qy, heading, i = x, y, theta, 1
        while i * step_t < self.params["max_allowed_time_to_collision_up_to_carrot"]:
            i += 1
            qx += step_t * (v * math.cos(heading))
            qy += step_t * (v * math.sin(heading))
            heading += step_t * w
            if math.sqrt((qx - x) * (qx - x) + (qy - y) * (qy - y)) > carrot:
                break
            xs.append(qx)
            ys.append(qy)
        if not xs:
            return False
        return bool((self._clearance(obs, np.array(xs), np.array(ys)) <= radius).any())


def warm_up() -> None:
    """Compile (or load) the RPP kernel for the argument types real steps pass: one step with a
    pedestrian, one without (for soadwa_cli.warmup)."""
    from types import SimpleNamespace

    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.robot import RobotConfig

    grid = GridMap(np.zeros((30, 30), bool), 0.1)
    field = DistanceField(grid, grid.occupancy)
    path = np.array([[0.5, 0.5], [2.5, 1.5]])
    controller = RPPController(compiled=True)
    for peds in (np.empty((0, 2)), np.array([[1.5, 1.5]])):
        obs = SimpleNamespace(dt=0.1, pose=np.array([0.5, 0.5, 0.0]), velocity=np.array([0.2, 0.0]), robot=RobotConfig(),
                              static_clearance=field, grid=grid, pedestrian_pos=peds, pedestrian_vel=np.zeros_like(peds),
                              pedestrian_radius=np.full(len(peds), 0.3), local_goal=path[-1], previous_waypoint=path[0],
                              goal=path[-1], global_path=path)
        controller.plan(obs)
