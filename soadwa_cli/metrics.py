"""Path metrics: one definition for grid paths, key-point polylines, smoothed curves and driven
trajectories (SPEC 7). A path is a sequence of (x, y) points in metres.

* path length L = sum_i |p_{i+1} - p_i|.
* heading of segment i: psi_i = atan2(dy_i, dx_i); turn at vertex i: dpsi_i = wrap(psi_i - psi_{i-1})
  into (-180, 180] degrees; total turning angle = sum_i |dpsi_i|.
* discrete curvature at vertex i: kappa_i = |dpsi_i| / ((l_{i-1} + l_i) / 2), the turn divided by
  the mean length of the two segments meeting there. A vertex whose turn exceeds
  ``corner_angle_deg`` is a corner: kappa_i = infinity, whatever the segment lengths (a polyline
  corner has infinite curvature; a finely sampled curve or a driven trajectory turns by small
  steps).
* a vertex is *bending* when it is a corner or kappa_i >= 1 / ``straight_radius_m``.
* turning point: a maximal run of consecutive bending vertices that turn the same way, whose
  total turn reaches ``min_turn_angle_deg``; a corner always forms a run of its own (each
  polyline corner is one turning point, a smooth bend is one however many samples it spans).
* non-smooth turning point: a turning point with some kappa_i > 1 / ``min_turning_radius_m``
  (the robot's minimum turning radius).

Points closer than ``min_segment_m`` to the previous kept point are merged first, so a robot
turning on the spot produces one corner, not a division by zero.

Episode metrics (:func:`episode_metrics`, :data:`EPISODE_METRIC_NAMES`; pure functions of an
episode's arrays, NaN where undefined). Pose i at time t_i holds over [t_i, t_{i+1}), so a time
is the sum of dt_i = t_{i+1} - t_i over the poses that meet the condition (the last pose, the end
of the episode, lasts no time). g_ij = |p_i - q_ij| - r - r_j is the edge-to-edge gap between the
robot disc (centre p_i, radius r) and pedestrian j's disc (q_ij, r_j) at pose i.

* ``min_pedestrian_distance_m`` = min_ij g_ij (negative: the discs overlap).
* ``intimate_time_s``, ``personal_time_s``, ``social_time_s``: time with the nearest pedestrian's
  gap min_j g_ij in Hall's zones as HuNavSim's evaluator bands them (hunav_evaluator/
  hunav_metrics.py, ``indicator_function``): [.., 0.45), [0.45, 1.2), [1.2, 3.6) m. The bands
  do not overlap (time within 1.2 m is intimate + personal). HuNavSim reports the share of
  samples and subtracts the robot's radius only; here it is seconds, edge to edge.
* ``min_time_to_collision_s``: min over poses and pedestrians of the constant-velocity time to
  contact, the least t >= 0 with |d + w t| = r + r_j, d = q_ij - p_i, w = u_ij - v_i (cos theta_i,
  sin theta_i) (u: the pedestrian's velocity, v_i: the robot's commanded speed): 0 when the discs
  touch, else t = (-d.w - sqrt((d.w)^2 - |w|^2 (|d|^2 - R^2))) / |w|^2 when d.w < 0 and the root is
  real; NaN when no contact is ever predicted (no cap).
* ``jerk_rms`` (m/s^3): RMS of the jerk of the linear speed, d^2 v / dt^2 by finite differences of
  the executed speeds (the command v_i of each step, which the unicycle model holds over it):
  accelerations between step midpoints, then their differences; for a constant dt,
  j_k = (v_{k+2} - 2 v_{k+1} + v_k) / dt^2. NaN with fewer than 3 steps.
* ``path_irregularity`` (rad): SocNavBench's (Biswas et al. 2022; CMU-TBD/SocNavBench,
  metrics/cost_functions.py ``path_irregularity`` at commit 2724ea8): the mean over poses of the
  absolute angle between the robot's heading and the direction to the goal, where the goal is the
  trajectory's last point for a reached episode and the goal otherwise (as its
  metrics_sim_utils.py passes it). SocNavBench's code takes the angle between the goal ray and
  the position vector p_i itself (``traj_xy``), which depends on where the map's origin lies and
  contradicts its own comment; we use the heading, as its comment and the metric's name say.
  Poses at the goal point (no direction; SocNavBench's epsilon makes them pi/2) are left out.
* ``safety_time_share``: MRPB's (Wen et al. 2021) share of time with the clearance (the gap to
  the nearest true obstacle or pedestrian) below ``safety_distance_m``: sum of dt_i over those
  poses / total time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from soadwa_cli.accel import numba_available

# from this many points (pose x pedestrian pairs), _dedupe and min_time_to_collision run their
# kernels (metrics_kernel.py, the same floats; a shorter path is not worth the kernel's call)
COMPILED_MIN_POINTS = 64


@dataclass(frozen=True)
class MetricThresholds:
    min_turn_angle_deg: float = 15.0
    corner_angle_deg: float = 15.0
    min_turning_radius_m: float = 0.5
    straight_radius_m: float = 20.0
    min_segment_m: float = 1e-3
    safety_distance_m: float = field(default=0.5, metadata={"min": 0.0, "max": 100.0})  # safety_time_share

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class PathMetrics:
    path_points: int
    turning_points: int
    nonsmooth_turning_points: int
    total_turning_angle_deg: float
    path_length_m: float

    def as_dict(self) -> dict:
        return asdict(self)


METRIC_NAMES = ("path_points", "turning_points", "nonsmooth_turning_points", "total_turning_angle_deg",
                "path_length_m")


def _dedupe(points: np.ndarray, min_segment: float) -> np.ndarray:
    """Drop each point closer than `min_segment` to the last point kept (the goal always stays).

    While the last point kept is the previous one, a point is kept exactly when its step is long
    enough, so those stretches are read off the steps at once; only after a short step is the
    distance to the last kept point followed point by point."""
    n = len(points)
    if n < 2:
        return points
    if n >= COMPILED_MIN_POINTS and numba_available():
        from soadwa_cli import metrics_kernel

        keep = metrics_kernel.dedupe_keep(np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]),
                                          float(min_segment))
        return points if keep.all() else points[keep]
    step = np.hypot(*np.diff(points, axis=0).T)  # step[i - 1]: from point i - 1 to point i
    short = np.flatnonzero(step < min_segment) + 1  # points whose own step is too short
    if not len(short):
        return points
    keep = np.ones(n, dtype=bool)
    i = int(short[0])
    while i < n:
        last = i - 1  # kept: the stretch before i had long steps only
        keep[i] = False
        i += 1
        while i < n and np.hypot(*(points[i] - points[last])) < min_segment:
            keep[i] = False
            i += 1
        if i >= n:
            break
        # point i is kept (far enough from `last`); the next short step starts the next search
        nxt = np.searchsorted(short, i + 1)
        if nxt >= len(short):
            break
        i = int(short[nxt])
    idx = np.flatnonzero(keep)
    if len(idx) > 1 and idx[-1] != n - 1:
        idx[-1] = n - 1  # always end exactly at the last point
    return points[idx]


def vertex_turns(points: np.ndarray, thresholds: MetricThresholds) -> tuple[np.ndarray, np.ndarray]:
    """Signed turn (radians) and discrete curvature (1/m, inf at corners) at each interior vertex."""
    pts = _dedupe(np.asarray(points, dtype=float).reshape(-1, 2), thresholds.min_segment_m)
    if len(pts) < 3:
        return np.zeros(0), np.zeros(0)
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    turn = np.angle(np.exp(1j * np.diff(heading)))  # wrapped to (-pi, pi]
    turn = np.where(np.isclose(turn, -np.pi), np.pi, turn)
    mean_len = (lengths[:-1] + lengths[1:]) / 2
    curvature = np.abs(turn) / mean_len
    curvature[np.abs(turn) > np.radians(thresholds.corner_angle_deg)] = np.inf
    return turn, curvature


def turning_points(points: np.ndarray, thresholds: MetricThresholds) -> list[dict]:
    """The turning points of a path: each with total turn (deg), max curvature and smoothness.

    Runs are found at once over the bending vertices with a non-zero turn: vertex i continues the
    run of the bending vertex before it when it is not a corner, directly follows it (i - 1), that
    vertex is no corner, and both turn the same way; otherwise it starts a run."""
    return _turning_points(*vertex_turns(points, thresholds), thresholds)


def _turning_points(turn: np.ndarray, curvature: np.ndarray, thresholds: MetricThresholds) -> list[dict]:
    """:func:`turning_points` from the path's :func:`vertex_turns`."""
    corner = np.isinf(curvature)
    idx = np.flatnonzero((corner | (curvature >= 1.0 / thresholds.straight_radius_m)) & (turn != 0))
    if not len(idx):
        return []
    sign = np.sign(turn[idx])
    joins = (~corner[idx[1:]]) & (idx[:-1] == idx[1:] - 1) & (~corner[idx[:-1]]) & (sign[:-1] == sign[1:])
    starts = np.flatnonzero(np.concatenate(([True], ~joins)))
    first = idx[starts]  # a run is the consecutive vertices first .. last
    last = idx[np.append(starts[1:], len(idx)) - 1]
    # Sums of one or two terms are exact in any order; longer runs (smooth bends, few per path)
    # are summed as numpy sums a slice, so the totals are bit-identical to turn[run].sum().
    sums = np.add.reduceat(turn[idx], starts)
    for r in np.flatnonzero(last - first >= 2):
        sums[r] = turn[first[r]:last[r] + 1].sum()
    total = np.degrees(np.abs(sums))
    kmax = np.maximum.reduceat(curvature[idx], starts)
    keep = np.flatnonzero(total >= thresholds.min_turn_angle_deg)
    smooth_limit = 1.0 / thresholds.min_turning_radius_m
    return [{"vertex": int(first[r]), "angle_deg": float(total[r]), "max_curvature": float(kmax[r]),
             "smooth": bool(kmax[r] <= smooth_limit)} for r in keep]


def path_length(points: np.ndarray) -> float:
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0


def total_turning_angle_deg(points: np.ndarray, thresholds: MetricThresholds) -> float:
    turn, _ = vertex_turns(points, thresholds)
    return float(np.degrees(np.abs(turn).sum()))


def measure_path(points: np.ndarray, path_points: int, thresholds: MetricThresholds) -> PathMetrics:
    """All metrics of a path; `path_points` is the planner's own output count (SPEC 7). The
    vertices' turns are computed once for the turning points and the total turning angle."""
    turn, curvature = vertex_turns(points, thresholds)
    tps = _turning_points(turn, curvature, thresholds)
    return PathMetrics(
        path_points=int(path_points),
        turning_points=len(tps),
        nonsmooth_turning_points=sum(1 for t in tps if not t["smooth"]),
        total_turning_angle_deg=float(np.degrees(np.abs(turn).sum())),  # total_turning_angle_deg
        path_length_m=path_length(points),
    )


# ----------------------------------------------------------------------------- episode metrics

PROXEMIC_ZONES_M = (("intimate", -np.inf, 0.45), ("personal", 0.45, 1.2), ("social", 1.2, 3.6))
EPISODE_METRIC_NAMES = ("min_pedestrian_distance_m", "intimate_time_s", "personal_time_s", "social_time_s",
                        "min_time_to_collision_s", "jerk_rms", "path_irregularity", "safety_time_share")
_BLOCK = 1 << 18  # pose x pedestrian pairs per block: bounds the memory of a long episode in a big crowd


def _blocks(n: int, p: int):
    step = max(1, _BLOCK // max(p, 1))
    for a in range(0, n, step):
        yield slice(a, min(n, a + step))


def pose_durations(times: np.ndarray) -> np.ndarray:
    """dt_i = t_{i+1} - t_i for every pose, 0 for the last one (the time each pose holds)."""
    t = np.asarray(times, dtype=float)
    return np.append(np.diff(t), 0.0) if len(t) else t


def nearest_pedestrian_gaps(positions: np.ndarray, robot_radius: float, crowd_positions: np.ndarray,
                            crowd_radii: np.ndarray) -> np.ndarray:
    """min_j g_ij per pose (N,): the edge-to-edge gap to the nearest pedestrian (inf: none)."""
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    q = np.asarray(crowd_positions, dtype=float).reshape(len(p), -1, 2)
    radii = np.asarray(crowd_radii, dtype=float).reshape(-1)
    out = np.full(len(p), np.inf)
    if q.shape[1] == 0:
        return out
    for b in _blocks(len(p), q.shape[1]):
        d = q[b] - p[b, None, :]
        out[b] = (np.hypot(d[..., 0], d[..., 1]) - radii[None, :]).min(axis=1) - robot_radius
    return out


def min_pedestrian_distance(gaps: np.ndarray) -> float:
    """min_ij g_ij from :func:`nearest_pedestrian_gaps`; NaN without pedestrians."""
    g = np.asarray(gaps, dtype=float)
    return float(g.min()) if len(g) and np.isfinite(g).any() else np.nan


def proxemic_times(gaps: np.ndarray, times: np.ndarray) -> dict[str, float]:
    """Seconds with the nearest pedestrian's gap in each of :data:`PROXEMIC_ZONES_M` (NaN without
    pedestrians): ``{"intimate_time_s": .., "personal_time_s": .., "social_time_s": ..}``."""
    g = np.asarray(gaps, dtype=float)
    names = [f"{name}_time_s" for name, _, _ in PROXEMIC_ZONES_M]
    if not len(g) or not np.isfinite(g).any():
        return dict.fromkeys(names, np.nan)
    dt = pose_durations(times)
    return {key: float(dt[(g >= lo) & (g < hi)].sum()) for key, (_, lo, hi) in zip(names, PROXEMIC_ZONES_M)}


def min_time_to_collision(poses: np.ndarray, speeds: np.ndarray, robot_radius: float, crowd_positions: np.ndarray,
                          crowd_velocities: np.ndarray, crowd_radii: np.ndarray) -> float:
    """Least constant-velocity time to contact over poses and pedestrians (see the module
    docstring); NaN when no contact is ever predicted or there are no pedestrians."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    n = len(poses)
    q = np.asarray(crowd_positions, dtype=float).reshape(n, -1, 2)
    u = np.asarray(crowd_velocities, dtype=float).reshape(n, -1, 2)
    big_r = robot_radius + np.asarray(crowd_radii, dtype=float).reshape(-1)[None, :]
    v = np.asarray(speeds, dtype=float).reshape(-1)
    vr = np.column_stack([v * np.cos(poses[:, 2]), v * np.sin(poses[:, 2])])
    best = np.inf
    if q.shape[1] == 0:
        return np.nan
    if n * q.shape[1] >= COMPILED_MIN_POINTS and numba_available():
        from soadwa_cli import metrics_kernel

        best = metrics_kernel.min_time_to_collision(np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1]),
                                                    np.ascontiguousarray(vr[:, 0]), np.ascontiguousarray(vr[:, 1]),
                                                    np.ascontiguousarray(q), np.ascontiguousarray(u),
                                                    np.ascontiguousarray(big_r[0]))
        return best if np.isfinite(best) else np.nan
    for b in _blocks(n, q.shape[1]):
        d = q[b] - poses[b, None, :2]
        w = u[b] - vr[b, None, :]
        c = (d * d).sum(-1) - big_r ** 2
        if (c <= 0).any():
            return 0.0  # in contact
        bw = (d * w).sum(-1)
        a = (w * w).sum(-1)
        disc = bw * bw - a * c
        ok = (bw < 0) & (disc >= 0) & (a > 0)
        if ok.any():
            # the smaller root, written as c / (-bw + sqrt(disc)) (the same value, no cancellation)
            t = c[ok] / (-bw[ok] + np.sqrt(disc[ok]))
            best = min(best, float(t.min()))
    return best if np.isfinite(best) else np.nan


def jerk_rms(speeds: np.ndarray, times: np.ndarray) -> float:
    """RMS jerk (m/s^3) of the linear speed: ``speeds[i]`` is executed over [t_i, t_{i+1}) (one
    per step: the episode's commanded v without its last row); see the module docstring."""
    t = np.asarray(times, dtype=float)
    s = np.asarray(speeds, dtype=float)[: max(len(t) - 1, 0)]
    if len(s) < 3:
        return np.nan
    mid = (t[:-1] + t[1:])[: len(s)] / 2
    acc = np.diff(s) / np.diff(mid)
    jerk = np.diff(acc) / np.diff((mid[:-1] + mid[1:]) / 2)
    return float(np.sqrt(np.mean(jerk ** 2)))


def path_irregularity(poses: np.ndarray, goal, reached: bool, at_goal_m: float = 1e-9) -> float:
    """SocNavBench's path irregularity (rad), with the heading (see the module docstring)."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if not len(poses):
        return np.nan
    target = poses[-1, :2] if reached else np.asarray(goal, dtype=float).reshape(2)
    ray = target[None, :] - poses[:, :2]
    keep = np.hypot(ray[:, 0], ray[:, 1]) > at_goal_m
    if not keep.any():
        return np.nan
    off = np.arctan2(ray[keep, 1], ray[keep, 0]) - poses[keep, 2]
    return float(np.abs(np.arctan2(np.sin(off), np.cos(off))).mean())


def safety_time_share(clearance: np.ndarray, times: np.ndarray, safety_distance: float) -> float:
    """MRPB's share of time with clearance below `safety_distance` (NaN for an episode of no time)."""
    dt = pose_durations(times)
    total = float(dt.sum())
    if total <= 0:
        return np.nan
    return float(dt[np.asarray(clearance, dtype=float) < safety_distance].sum() / total)


def episode_metrics(poses: np.ndarray, velocities: np.ndarray, times: np.ndarray, clearance: np.ndarray,
                    robot_radius: float, crowd_positions: np.ndarray, crowd_velocities: np.ndarray,
                    crowd_radii: np.ndarray, goal, reached: bool, thresholds: MetricThresholds) -> dict[str, float]:
    """Every :data:`EPISODE_METRIC_NAMES` value of one episode, from its arrays: poses (N, 3),
    commanded (v, omega) (N, 2), times (N,), clearance (N,), the pedestrians' true positions and
    velocities (N, P, 2) and radii (P,), the final goal (x, y) and whether it was reached."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    speeds = np.asarray(velocities, dtype=float).reshape(-1, 2)[:, 0]
    gaps = nearest_pedestrian_gaps(poses[:, :2], robot_radius, crowd_positions, crowd_radii)
    return {"min_pedestrian_distance_m": min_pedestrian_distance(gaps), **proxemic_times(gaps, times),
            "min_time_to_collision_s": min_time_to_collision(poses, speeds, robot_radius, crowd_positions,
                                                             crowd_velocities, crowd_radii),
            "jerk_rms": jerk_rms(speeds, times), "path_irregularity": path_irregularity(poses, goal, reached),
            "safety_time_share": safety_time_share(clearance, times, thresholds.safety_distance_m)}
