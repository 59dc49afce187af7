"""Quasi-uniform (clamped) cubic B-spline smoothing of the key points (SPEC 3.3).

The curve of order k = 4 (degree p = 3) with control points P_0..P_n is

    C(u) = sum_i N_{i,p}(u) P_i,   u in [0, n - p + 1],

with the Cox-de Boor recursion

    N_{i,0}(u) = 1 if t_i <= u < t_{i+1} else 0,
    N_{i,p}(u) = (u - t_i) / (t_{i+p} - t_i) N_{i,p-1}(u)
               + (t_{i+p+1} - u) / (t_{i+p+1} - t_{i+1}) N_{i+1,p-1}(u)     (0/0 := 0),

on the clamped knot vector t = (0, 0, 0, 0, 1, 2, ..., n-p, n-p+1, n-p+1, n-p+1, n-p+1): the end
knots are repeated k times, so C(0) = P_0 (the start) and C(end) = P_n (the goal); the interior
knots are uniform. The curve is sampled every 0.01 of a unit knot span, as in the article.

With fewer than 4 key points, points are inserted at the middle of the longest leg until there
are 4. Where the sampled curve comes closer than the robot radius to an occupied square (it cut a
corner), two control points are inserted on the legs next to the nearest interior control point,
a quarter of the way from it; the curve then hugs that corner more closely. This repeats until the
curve is free or `max_insertions` is reached (status FAILED, never a silently unsafe curve).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from soadwa_cli.grids.geometry import point_clearance, segments_clearance
from soadwa_cli.grids.grid import GridMap

DEGREE = 3
MIN_HUG_M = 0.02  # a corner hugged closer than this cannot be tightened further
CORNER_REACH_M = 1.0  # a collision farther than this from a leg's ends is fixed on the leg itself


class SmoothingStatus(str, Enum):
    SMOOTHED = "smoothed"
    FAILED = "smoothing_failed"


@dataclass(frozen=True)
class SmoothingResult:
    status: SmoothingStatus
    control_points: np.ndarray  # (N, 2)
    curve: np.ndarray  # (M, 2) samples from start to goal
    insertions: int
    clearance: float  # smallest clearance of the sampled curve, metres


def clamped_knots(n_control: int, degree: int = DEGREE) -> np.ndarray:
    """Clamped uniform knot vector for `n_control` control points."""
    if n_control < degree + 1:
        raise ValueError(f"need at least {degree + 1} control points")
    spans = n_control - degree
    return np.concatenate([np.zeros(degree), np.arange(spans + 1, dtype=float), np.full(degree, float(spans))])


def basis_matrix(knots: np.ndarray, degree: int, u: np.ndarray) -> np.ndarray:
    """(len(u), n_control) matrix of N_{i,degree}(u) by the Cox-de Boor recursion.

    The last knot is included: u == t_end evaluates with the last non-empty span, so the curve
    ends exactly at the last control point.
    """
    t = np.asarray(knots, dtype=float)
    u = np.asarray(u, dtype=float)
    n_basis0 = len(t) - 1
    last_span = np.max(np.nonzero(t[:-1] < t[1:])[0])
    N = ((t[None, :-1] <= u[:, None]) & (u[:, None] < t[None, 1:])).astype(float)
    N[u >= t[-1], :] = 0.0
    N[u >= t[-1], last_span] = 1.0
    for p in range(1, degree + 1):
        n_basis = n_basis0 - p
        left_den = t[p:p + n_basis] - t[:n_basis]
        right_den = t[p + 1:p + 1 + n_basis] - t[1:1 + n_basis]
        with np.errstate(divide="ignore", invalid="ignore"):
            left = np.where(left_den > 0, (u[:, None] - t[None, :n_basis]) / left_den, 0.0)
            right = np.where(right_den > 0, (t[None, p + 1:p + 1 + n_basis] - u[:, None]) / right_den, 0.0)
        N = left * N[:, :n_basis] + right * N[:, 1:n_basis + 1]
    return N


def evaluate(control_points: np.ndarray, step: float = 0.01) -> np.ndarray:
    """Sample the clamped cubic B-spline every `step` of a unit knot span, end included."""
    P = np.asarray(control_points, dtype=float)
    knots = clamped_knots(len(P))
    spans = len(P) - DEGREE
    count = int(round(spans / step))
    u = np.linspace(0.0, float(spans), count + 1)
    return basis_matrix(knots, DEGREE, u) @ P


def ensure_min_points(points: np.ndarray, minimum: int = DEGREE + 1) -> np.ndarray:
    """Insert midpoints of the longest leg until there are `minimum` points."""
    pts = [np.asarray(p, dtype=float) for p in points]
    while len(pts) < minimum:
        legs = [np.hypot(*(pts[i + 1] - pts[i])) for i in range(len(pts) - 1)]
        i = int(np.argmax(legs))
        pts.insert(i + 1, (pts[i] + pts[i + 1]) / 2)
    return np.array(pts)


def corner_polygon(key_points: np.ndarray, hug: dict[int, float]) -> np.ndarray:
    """Control polygon: the key points, with P_i - s e_in and P_i + s e_out around each hugged corner i."""
    P = np.asarray(key_points, dtype=float)
    out = [P[0]]
    for i in range(1, len(P) - 1):
        if i in hug:
            s = hug[i]
            back, fwd = P[i - 1] - P[i], P[i + 1] - P[i]
            out.append(P[i] + s * back / np.hypot(*back))
            out.append(P[i])
            out.append(P[i] + s * fwd / np.hypot(*fwd))
        else:
            out.append(P[i])
    out.append(P[-1])
    return np.array(out)


def smooth_path(grid: GridMap, key_points: np.ndarray, radius: float, step: float = 0.01,
                insert_fraction: float = 0.5, shrink: float = 0.7, max_insertions: int = 60) -> SmoothingResult:
    """Smooth `key_points` into a collision-free clamped cubic B-spline.

    A corner that the curve cuts into an obstacle gets two extra control points on its legs at
    distance s = `insert_fraction` x the shorter leg; while it still collides there, s shrinks by
    `shrink`. A collision far from every corner (the middle of a leg, next to an S-bend) instead
    gets a control point on the leg at the foot of the perpendicular from the collision. The curve hugs a corner only as tightly as the obstacles force it to, which keeps
    its curvature as low as the clearance allows.
    """
    keys = ensure_min_points(np.asarray(key_points, dtype=float))
    hug: dict[int, float] = {}
    insertions = 0
    while True:
        P = corner_polygon(keys, hug)
        curve = evaluate(P, step)
        clear = curve_clearance(grid, curve, radius)
        bad = np.nonzero(clear < radius)[0]
        if len(bad) == 0:
            return SmoothingResult(SmoothingStatus.SMOOTHED, P, curve, insertions, float(clear.min()))
        if insertions >= max_insertions or len(keys) < 3:
            return SmoothingResult(SmoothingStatus.FAILED, P, curve, insertions, float(clear.min()))
        hit = curve[bad[int(np.argmin(clear[bad]))]]
        leg, foot, along = _nearest_leg(keys, hit)
        if min(along, 1.0 - along) * np.hypot(*(keys[leg + 1] - keys[leg])) > CORNER_REACH_M:
            # the curve left the middle of a straight leg: pin it to the leg there
            keys = np.vstack([keys[:leg + 1], foot, keys[leg + 1:]])
            hug = {(i + 1 if i > leg else i): v for i, v in hug.items()}
            insertions += 1
            continue
        interior = np.arange(1, len(keys) - 1)
        by_distance = interior[np.argsort(np.hypot(*(keys[interior] - hit).T), kind="stable")]
        # the nearest corner that can still be hugged more tightly
        open_corners = [int(c) for c in by_distance if hug.get(int(c), np.inf) > MIN_HUG_M]
        if not open_corners:
            return SmoothingResult(SmoothingStatus.FAILED, P, curve, insertions, float(clear.min()))
        corner = open_corners[0]
        if corner in hug:
            hug[corner] *= shrink
        else:
            legs = np.hypot(*(keys[[corner - 1, corner + 1]] - keys[corner]).T)
            hug[corner] = insert_fraction * float(legs.min())
        insertions += 1


def _nearest_leg(keys: np.ndarray, point: np.ndarray) -> tuple[int, np.ndarray, float]:
    """Index of the polygon leg nearest to `point`, the foot of the perpendicular and its fraction."""
    a, b = keys[:-1], keys[1:]
    ab = b - a
    t = np.clip(((point - a) * ab).sum(axis=1) / np.maximum((ab ** 2).sum(axis=1), 1e-12), 0.0, 1.0)
    foot = a + t[:, None] * ab
    i = int(np.argmin(np.hypot(*(foot - point).T)))
    return i, foot[i], float(t[i])


def curve_clearance(grid: GridMap, curve: np.ndarray, radius: float) -> np.ndarray:
    """Exact clearance of each segment of the sampled curve, computed only where it matters.

    Point clearance is 1-Lipschitz, so a segment whose end points are both clear by more than
    radius + half its length is clear by radius; only the other segments get the exact test.
    """
    reach = radius + grid.resolution
    ends = point_clearance(grid, curve, reach=reach)
    seg_len = np.hypot(*np.diff(curve, axis=0).T)
    lower = np.maximum(ends[:-1], ends[1:]) - seg_len / 2
    clear = np.minimum(ends[:-1], ends[1:])
    doubtful = np.nonzero(lower < radius)[0]
    if len(doubtful):
        clear[doubtful] = segments_clearance(grid, curve[doubtful], curve[doubtful + 1], reach=reach)
    return clear
