"""nav2 DWB's trajectory critics in numpy (the reference of :mod:`dwb_kernel`), one function each.

Every critic maps the M scored trajectories of a control step to a raw score (M,) and a legality
mask (M,) (nav2's critics throw ``IllegalTrajectoryException`` to reject one). :func:`weighted_score`
combines them as ``DWBLocalPlanner::scoreTrajectory`` does (``dwb_core/src/dwb_local_planner.cpp``):

    total = sum over the critics with a scale s != 0 of  s * raw,

a critic of scale 0 is skipped (it can reject nothing either), and a trajectory that any critic
rejects is illegal; the command is the legal trajectory of least total, the first of equal ones
(``coreScoringAlgorithm``: ``score.total < best.total``). nav2 stops adding critics once the
partial total exceeds the best so far (``short_circuit_trajectory_evaluation``): that trajectory
cannot become the best, so the decision is the same without it.

A trajectory's poses are nav2's ``Trajectory2D.poses`` (:func:`dwb.generate_trajectories`): the
start pose, the pose after each time step and, with ``include_last_point``, the last pose again.
Poses are given padded to a common length L with the number of poses ``count`` (M,) of each.

Sources (nav2 ``nav2_dwb_controller/dwb_critics/src/``, Apache-2.0, read, not copied): each
function names its file. The scales of the map-grid critics are ``resolution * 0.5 * scale``
(``map_grid.hpp`` ``getScale``), ObstacleFootprint's ``resolution * scale``
(``obstacle_footprint.hpp``): :func:`effective_scale`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LETHAL, INSCRIBED, MAX_NON_OBSTACLE = 254, 253, 252  # nav2_costmap_2d cost_values.hpp
CRITICS = ("BaseObstacle", "ObstacleFootprint", "GoalAlign", "PathAlign", "GoalDist", "PathDist",
           "RotateToGoal", "Oscillation", "Twirling", "PreferForward")
AGGREGATIONS = ("last", "sum", "product")  # map_grid.cpp aggregation_type
FLOAT_EPSILON = float(np.finfo(np.float32).eps)  # std::numeric_limits<float>::epsilon()
# shared with dwb and dwb_kernel (here, so that neither imports the other)
GENERATORS = ("dwb_plugins::LimitedAccelGenerator", "dwb_plugins::StandardTrajectoryGenerator")
ITERATOR_EPSILON = 1e-5  # one_d_velocity_iterator.hpp EPSILON


def effective_scale(name: str, scale: float, resolution: float) -> float:
    """The scale nav2 multiplies a critic's raw score by (``getScale``)."""
    if name in ("GoalAlign", "PathAlign", "GoalDist", "PathDist"):
        return resolution * 0.5 * scale
    if name == "ObstacleFootprint":
        return resolution * scale
    return scale


# ----------------------------------------------------------------------------- the costmap


def costmap_cost(d, inscribed_radius: float, inflation_radius: float, cost_scaling_factor: float) -> np.ndarray:
    """nav2's inflation cost of a distance d (m) to the nearest obstacle (``InflationLayer::computeCost``):
    254 (lethal) if d <= 0, 253 (inscribed) if d <= r, trunc(252 exp(-k (d - r))) if d <= R, else 0
    (the cast to unsigned char truncates). Exact distances, no cells (the module docstring of
    :mod:`dwb` says why). Float64 array of integral values."""
    d = np.asarray(d, np.float64)
    with np.errstate(over="ignore", under="ignore"):
        falling = np.trunc(MAX_NON_OBSTACLE * np.exp(-cost_scaling_factor * (d - inscribed_radius)))
    cost = np.where(d <= inflation_radius, np.minimum(falling, MAX_NON_OBSTACLE), 0.0)
    cost = np.where(d <= inscribed_radius, float(INSCRIBED), cost)
    return np.where(d <= 0.0, float(LETHAL), cost)


def clearance(x: np.ndarray, y: np.ndarray, field, ped_pos: np.ndarray, ped_radius: np.ndarray) -> np.ndarray:
    """Distance (m) from points to the nearest obstacle of our costmap: the distance field (static
    obstacles, the map border) and every pedestrian disc at its current position (the laser marks
    it; nav2's controllers do not predict motion): min(field, |p - c_j| - r_j)."""
    d = np.asarray(field(x, y), np.float64)
    for (px, py), r in zip(np.asarray(ped_pos, np.float64).reshape(-1, 2), np.asarray(ped_radius, np.float64)):
        d = np.minimum(d, np.hypot(x - px, y - py) - r)
    return d


@dataclass(frozen=True)
class LocalGrid:
    """nav2's rolling local costmap: `size` x `size` cells of `resolution` from (origin_x, origin_y)."""

    origin_x: float
    origin_y: float
    resolution: float
    size: int

    @classmethod
    def around(cls, x: float, y: float, width: float, resolution: float) -> "LocalGrid":
        """Centred on the robot, its origin on the resolution's lattice (``Costmap2D::updateOrigin``)."""
        size = int(round(width / resolution))
        half = size * resolution / 2
        return cls(np.floor((x - half) / resolution) * resolution, np.floor((y - half) / resolution) * resolution,
                   resolution, size)

    def cells(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Costmap2D::worldToMap``: the cell (mx, my) of each point and whether it is on the grid."""
        x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
        fx, fy = (x - self.origin_x) / self.resolution, (y - self.origin_y) / self.resolution
        on = (x >= self.origin_x) & (y >= self.origin_y) & (fx < self.size) & (fy < self.size)
        mx = np.where(on, fx, 0.0).astype(np.int64)
        my = np.where(on, fy, 0.0).astype(np.int64)
        on &= (mx < self.size) & (my < self.size)
        return mx, my, on


def manhattan_grid(seeds: np.ndarray, size: int) -> np.ndarray:
    """MapGridCritic's cell values ([my, mx], float64) after ``propagateManhattanDistances``.

    nav2 floods the grid from the seed cells with a priority queue (``costmap_queue``, Manhattan
    priorities) and gives every cell |x - x_s| + |y - y_s| to the seed whose wave reached it
    first; its ``MapGridQueue::validCellToQueue`` admits every cell (no obstacle stops the wave),
    so that wave comes from a nearest seed and the value is min over seeds of |dx| + |dy| (the
    graph distance of the 4-connected grid). That minimum is computed here directly, the kernel
    floods it in two passes; tests check both against a replica of nav2's queue. Without seeds
    every cell keeps ``unreachable_score_`` = size^2 + 1 (``reset``)."""
    seeds = np.asarray(seeds, np.int64).reshape(-1, 2)
    if len(seeds) == 0:
        return np.full((size, size), float(size * size + 1))
    idx = np.arange(size)
    dx = np.abs(idx[None, :] - seeds[:, 0:1])  # (S, size): over mx
    dy = np.abs(idx[None, :] - seeds[:, 1:2])  # over my
    return (dy[:, :, None] + dx[:, None, :]).min(axis=0).astype(np.float64)


# ----------------------------------------------------------------------------- pose critics


def _last(values: np.ndarray, count: np.ndarray) -> np.ndarray:
    return values[np.arange(len(count)), count - 1]


def _aggregate_cost(costs: np.ndarray, count: np.ndarray, sum_scores: bool) -> np.ndarray:
    """BaseObstacleCritic::scoreTrajectory: score = sum_scores * score + pose_score over the poses:
    the last pose's cost, or the sum of all."""
    valid = np.arange(costs.shape[1])[None, :] < count[:, None]
    return np.where(valid, costs, 0.0).sum(axis=1) if sum_scores else _last(costs, count)


def base_obstacle(d: np.ndarray, on_grid: np.ndarray, count: np.ndarray, inscribed_radius: float,
                  inflation_radius: float, cost_scaling_factor: float, sum_scores: bool = False):
    """BaseObstacle (``base_obstacle.cpp``): every pose's centre cost; a pose off the local grid,
    lethal (254) or inscribed (253) rejects the trajectory; the raw score is the last pose's cost
    (``sum_scores`` false, nav2's default) or the sum of them all. `d`, `on_grid`: (M, L)."""
    valid = np.arange(d.shape[1])[None, :] < count[:, None]
    costs = costmap_cost(d, inscribed_radius, inflation_radius, cost_scaling_factor)
    legal = ~(valid & (~on_grid | (costs >= INSCRIBED))).any(axis=1)
    return _aggregate_cost(costs, count, sum_scores), legal


def obstacle_footprint(d: np.ndarray, box_on_grid: np.ndarray, count: np.ndarray, radius: float,
                       inflation_radius: float, cost_scaling_factor: float, sum_scores: bool = False):
    """ObstacleFootprint (``obstacle_footprint.cpp``): the largest cost along the footprint's
    outline at every pose; a footprint point off the grid or a lethal cost on it rejects.

    A round robot's outline is the circle of its radius r about the centre: its nearest point to
    the obstacles is d - r away, and the cost falls with distance, so the outline's cost is the
    cost at d - r: BaseObstacle at the circumscribed radius (nav2 rasterises a 16-gon's edges into
    cells; ours is exact). Lethal there is d <= r: the disc touches an obstacle; inscribed costs
    (253) on the outline are allowed, as nav2 allows them. Off the grid: the disc's bounding box
    (`box_on_grid`, (M, L)) leaves it."""
    valid = np.arange(d.shape[1])[None, :] < count[:, None]
    costs = costmap_cost(d - radius, radius, inflation_radius, cost_scaling_factor)
    legal = ~(valid & (~box_on_grid | (costs >= LETHAL))).any(axis=1)
    return _aggregate_cost(costs, count, sum_scores), legal


def map_grid_score(values: np.ndarray, on_grid: np.ndarray, count: np.ndarray, aggregation: str,
                   stop_on_failure: bool, size: int):
    """MapGridCritic::scoreTrajectory (``map_grid.cpp``) over the grid values at the poses (M, L).

    With ``stop_on_failure`` (PathDist, GoalDist) every pose is scored and a value equal to
    ``obstacle_score_`` (size^2) or ``unreachable_score_`` (size^2 + 1) rejects; without it
    (PathAlign, GoalAlign) ``last`` scores the last pose only. A scored pose off the grid rejects
    (``scorePose``). Aggregation: last: the last value; sum: their sum; product: from 1, times each
    value while the product is positive."""
    L = values.shape[1]
    first = count - 1 if (aggregation == "last" and not stop_on_failure) else np.zeros_like(count)
    k = np.arange(L)[None, :]
    scored = (k >= first[:, None]) & (k < count[:, None])
    failed = scored & ~on_grid
    if stop_on_failure:
        failed |= scored & on_grid & (values >= size * size)
    legal = ~failed.any(axis=1)
    v = np.where(scored & on_grid, values, 0.0)
    if aggregation == "last":
        score = _last(v, count)
    elif aggregation == "sum":
        score = v.sum(axis=1)
    else:  # product: a zero stays zero, as "if (score > 0) score *= grid_dist"
        score = np.where(scored, v, 1.0).prod(axis=1)
    return score, legal


def grid_values(grid_values_yx: np.ndarray, mx: np.ndarray, my: np.ndarray, on: np.ndarray) -> np.ndarray:
    """The cell values at the cells of the poses (0 where off the grid; masked by `on`)."""
    return np.where(on, grid_values_yx[np.where(on, my, 0), np.where(on, mx, 0)], 0.0)


def path_dist(values, on_grid, count, aggregation, size):
    """PathDist (``path_dist.cpp``): distance in cells from each pose's cell to the nearest cell of
    the transformed plan (adjusted to the costmap's resolution, ``adjustPlanResolution``);
    ``stop_on_failure``; default aggregation last: the trajectory's end."""
    return map_grid_score(values, on_grid, count, aggregation, True, size)


def goal_dist(values, on_grid, count, aggregation, size):
    """GoalDist (``goal_dist.cpp``): distance in cells to the last cell of the transformed plan on
    the local costmap; ``stop_on_failure``; aggregation last by default."""
    return map_grid_score(values, on_grid, count, aggregation, True, size)


def path_align(values_fwd, on_grid_fwd, count, aggregation, size):
    """PathAlign (``path_align.cpp``): PathDist's grid read at the point ``forward_point_distance``
    ahead of each pose (``getForwardPose``), not stopping on failure (only the last pose's point is
    scored with ``last``); its scale is 0 once the robot is within forward_point_distance of the
    goal (``zero_scale_``, set by the caller)."""
    return map_grid_score(values_fwd, on_grid_fwd, count, aggregation, False, size)


def goal_align(values_fwd, on_grid_fwd, count, aggregation, size):
    """GoalAlign (``goal_align.cpp``): GoalDist's grid, seeded at the plan's last point moved
    ``forward_point_distance`` further along the robot-to-goal direction, read at the point
    forward_point_distance ahead of each pose; not stopping on failure."""
    return map_grid_score(values_fwd, on_grid_fwd, count, aggregation, False, size)


# ----------------------------------------------------------------------------- velocity critics


def angle_between(a, b) -> np.ndarray:
    """|angles::shortest_angular_distance(a, b)|: the absolute difference wrapped into [0, pi]."""
    diff = np.mod(np.asarray(b, np.float64) - a + np.pi, 2 * np.pi) - np.pi
    return np.abs(diff)


def rotate_to_goal(vx: np.ndarray, end_yaw: np.ndarray, in_window: bool, rotating: bool,
                   current_xy_speed_sq: float, goal_yaw: float, slowing_factor: float):
    """RotateToGoal (``rotate_to_goal.cpp``): 0 far from the goal; in the goal window (within
    xy_goal_tolerance of the goal, the transformed plan no longer than path_length_tolerance),
    until stopped: a command not slower than the current speed is illegal, else
    slowing_factor v^2 + |yaw error at the end|; once stopped (speed <= trans_stopped_velocity):
    any translation is illegal, the score is the end's yaw error. ``lookahead_time`` >= 0 reads the
    yaw at that time instead of the end (the caller passes `end_yaw` accordingly)."""
    m = len(vx)
    if not in_window:
        return np.zeros(m), np.ones(m, bool)
    err = angle_between(end_yaw, goal_yaw)
    if not rotating:
        speed_sq = vx * vx
        return speed_sq * slowing_factor + err, speed_sq < current_xy_speed_sq
    return err, np.abs(vx) == 0


@dataclass
class CommandTrend:
    """OscillationCritic::CommandTrend of one velocity component (sign 0 / 1 / -1 and the flags)."""

    sign: int = 0
    positive_only: bool = False
    negative_only: bool = False

    def update(self, velocity: float) -> bool:
        """A sign flip sets the flag that forbids going back; True when a flag was set."""
        flag = False
        if velocity < 0.0:
            if self.sign == 1:
                self.negative_only = flag = True
            self.sign = -1
        elif velocity > 0.0:
            if self.sign == -1:
                self.positive_only = flag = True
            self.sign = 1
        return flag

    def oscillating(self, velocity: np.ndarray) -> np.ndarray:
        return (self.positive_only & (velocity < 0.0)) | (self.negative_only & (velocity > 0.0))

    @property
    def flipped(self) -> bool:
        return self.positive_only or self.negative_only


def oscillation(vx: np.ndarray, vtheta: np.ndarray, x_trend: CommandTrend, theta_trend: CommandTrend):
    """Oscillation (``oscillation.cpp``): a command whose x or theta velocity goes back against a
    sign flip of the commands since the last reset is illegal; raw score 0. The trends are updated
    with each chosen command (``debrief``, in :class:`dwb.DWBController`): theta only while
    |v_x| <= x_only_threshold; reset once the robot moved oscillation_reset_dist, turned
    oscillation_reset_angle or (when >= 0) oscillation_reset_time passed since the last flip."""
    legal = ~(x_trend.oscillating(vx) | theta_trend.oscillating(vtheta))
    return np.zeros(len(vx)), legal


def twirling(vtheta: np.ndarray):
    """Twirling (``twirling.cpp``): |v_theta|, never illegal."""
    return np.abs(vtheta), np.ones(len(vtheta), bool)


def prefer_forward(vx: np.ndarray, vtheta: np.ndarray, penalty: float, strafe_x: float, strafe_theta: float,
                   theta_scale: float):
    """PreferForward (``prefer_forward.cpp``): penalty for backing up (v_x < 0) and for a command
    that neither drives (v_x < strafe_x) nor turns (|v_theta| < strafe_theta), else
    theta_scale |v_theta|; never illegal."""
    turn = np.abs(vtheta)
    raw = np.where((vx < 0.0) | ((vx < strafe_x) & (turn < strafe_theta)), penalty, turn * theta_scale)
    return raw, np.ones(len(vx), bool)


# ----------------------------------------------------------------------------- the scorer


def weighted_score(raw: dict, legal: dict, scales: dict) -> tuple[np.ndarray, np.ndarray]:
    """DWBLocalPlanner::scoreTrajectory: the sum of scale * raw over the critics (in their order)
    whose scale is not 0, and the trajectories no such critic rejects."""
    total = None
    ok = None
    for name, scale in scales.items():
        if scale == 0.0:
            continue
        term = scale * raw[name]
        total = term if total is None else total + term
        ok = legal[name].copy() if ok is None else ok & legal[name]
    if total is None:
        m = len(next(iter(raw.values())))
        return np.zeros(m), np.ones(m, bool)
    return total, ok


def best_trajectory(total: np.ndarray, legal: np.ndarray) -> int:
    """The first legal trajectory of least total, or -1 when none is legal
    (``NoLegalTrajectoriesException``)."""
    if not legal.any():
        return -1
    return int(np.argmin(np.where(legal, total, np.inf)))
