"""DWA evaluation terms (SPEC 4.3), one small function each, and the one weighted scorer.

Each critic maps a :class:`Candidates` batch (every sampled (v, omega) rolled out at once) to a raw
score per candidate, larger = better:

* ``heading``       pi - |angle(theta_end, bearing(end -> local goal))|
* ``velocity``      v
* ``clearance``     min over the rollout of the gap to the nearest known/sensed obstacle or
                    pedestrian, capped at ``clearance_cap``
* ``path_distance`` cos(d) if d <= pi/2 else 0, d = |A x0 + B y0 + C| / sqrt(A^2 + B^2), the distance
                    of the end point (x0, y0) to the line through the previous and current local goal
* ``path_heading``  pi - |angle(theta_end, direction of that segment)|
* ``dynamic``       for the nearest visible pedestrian with walking direction d and the robot's
                    current direction v0: angle(v1, d) when angle(v0, d) < pi/2 (moving with it),
                    else pi - angle(v1, d); v1 is the candidate's final direction. Zero for all
                    candidates (neutral) when no pedestrian is in range or it stands still.

The scorer normalises every term over the admissible candidates (SPEC 4.3's sigma), either by its
sum, s_i / sum_j s_j (the classic choice), or to [0, 1] by its range over the window, multiplies
by its weight and sums: G = sum_term w_term * norm(s_term). Terms with weight 0 are not computed,
so an ablation is just a different set of terms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

TERMS = ("heading", "velocity", "clearance", "path_distance", "path_heading", "dynamic")


@dataclass
class Candidates:
    v: np.ndarray  # (nv,)
    omega: np.ndarray  # (nw,)
    end_x: np.ndarray  # (nv, nw)
    end_y: np.ndarray  # (nv, nw)
    end_theta: np.ndarray  # (nw,) final heading (depends on omega only)
    clearance: np.ndarray  # (nv, nw) smallest gap along the rollout (m), capped
    robot_theta: float
    local_goal: np.ndarray  # (2,)
    segment_start: np.ndarray  # (2,) previous local goal
    pedestrian_velocity: np.ndarray | None  # (2,) of the nearest visible pedestrian, or None
    rollouts: tuple | None = None  # the planner's rollout arrays, kept for braking (see DWAPlanner)
    excluded: tuple[int, int] = (0, 0)  # clear rollouts excluded by Va's speed part, by its yaw part


def _wrap_abs(angle: np.ndarray) -> np.ndarray:
    return np.abs((angle + np.pi) % (2 * np.pi) - np.pi)


def heading(c: Candidates) -> np.ndarray:
    bearing = np.arctan2(c.local_goal[1] - c.end_y, c.local_goal[0] - c.end_x)
    return np.pi - _wrap_abs(c.end_theta[None, :] - bearing)


def velocity(c: Candidates) -> np.ndarray:
    return np.broadcast_to(c.v[:, None], c.end_x.shape)


def clearance(c: Candidates) -> np.ndarray:
    return c.clearance


def _segment(c: Candidates) -> tuple[np.ndarray, float]:
    d = c.local_goal - c.segment_start
    return d, float(np.hypot(d[0], d[1]))


def path_distance(c: Candidates) -> np.ndarray:
    d, length = _segment(c)
    if length < 1e-9:
        dist = np.hypot(c.end_x - c.local_goal[0], c.end_y - c.local_goal[1])
    else:
        # line A x + B y + C = 0 through segment_start and local_goal
        A, B = d[1], -d[0]
        C = -(A * c.segment_start[0] + B * c.segment_start[1])
        dist = np.abs(A * c.end_x + B * c.end_y + C) / length
    return np.where(dist <= np.pi / 2, np.cos(dist), 0.0)


def path_heading(c: Candidates) -> np.ndarray:
    d, length = _segment(c)
    direction = np.arctan2(d[1], d[0]) if length > 1e-9 else np.arctan2(c.local_goal[1] - c.end_y,
                                                                         c.local_goal[0] - c.end_x)
    score = np.pi - _wrap_abs(c.end_theta[None, :] - direction)
    return np.broadcast_to(score, c.end_x.shape)


def dynamic(c: Candidates) -> np.ndarray:
    pv = c.pedestrian_velocity
    if pv is None or np.hypot(pv[0], pv[1]) < 1e-9:
        return np.zeros(c.end_x.shape)
    walk = np.arctan2(pv[1], pv[0])
    a1 = _wrap_abs(c.end_theta - walk)  # (nw,)
    score = a1 if _wrap_abs(np.array(c.robot_theta - walk)) < np.pi / 2 else np.pi - a1
    return np.broadcast_to(score[None, :], c.end_x.shape)


CRITICS: dict[str, Callable[[Candidates], np.ndarray]] = {
    "heading": heading, "velocity": velocity, "clearance": clearance,
    "path_distance": path_distance, "path_heading": path_heading, "dynamic": dynamic,
}


def weighted_terms(c: Candidates, weights: dict[str, float], admissible: np.ndarray,
                   normalization: str = "sum") -> dict[str, np.ndarray]:
    """w_term * norm(s_term) for every candidate, of each term that adds something (weight not 0,
    and not equal for all admissible candidates), in the order of `weights`.

    ``"sum"``: s / sum(s) over the admissible candidates (the classic choice). ``"minmax"``:
    (s - min) / (max - min), so every term spans [0, 1] over the window.
    """
    out = {}
    chosen = np.flatnonzero(admissible)
    for name, w in weights.items():
        if w == 0:
            continue
        raw = CRITICS[name](c)
        vals = raw.take(chosen)
        if normalization == "sum":
            s = float(vals.sum())
            if s > 0:
                out[name] = (w / s) * raw
        else:
            lo, hi = float(vals.min()), float(vals.max())
            if hi - lo > 1e-12:
                out[name] = (w / (hi - lo)) * (raw - lo)
    return out


def score(c: Candidates, weights: dict[str, float], admissible: np.ndarray,
          normalization: str = "sum") -> np.ndarray:
    """G for every candidate (-inf where inadmissible): the sum of :func:`weighted_terms`, added in
    their order (the order the compiled step adds them in)."""
    total = np.zeros(c.end_x.shape)
    for term in weighted_terms(c, weights, admissible, normalization).values():
        total += term
    return np.where(admissible, total, -np.inf)
