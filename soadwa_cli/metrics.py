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
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class MetricThresholds:
    min_turn_angle_deg: float = 15.0
    corner_angle_deg: float = 15.0
    min_turning_radius_m: float = 0.5
    straight_radius_m: float = 20.0
    min_segment_m: float = 1e-3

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
    turn, curvature = vertex_turns(points, thresholds)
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
    """All metrics of a path; `path_points` is the planner's own output count (SPEC 7)."""
    tps = turning_points(points, thresholds)
    return PathMetrics(
        path_points=int(path_points),
        turning_points=len(tps),
        nonsmooth_turning_points=sum(1 for t in tps if not t["smooth"]),
        total_turning_angle_deg=total_turning_angle_deg(points, thresholds),
        path_length_m=path_length(points),
    )
