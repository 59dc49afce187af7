"""The ``failure_reason`` of an episode that did not reach its goal: what happened, its cause,
and what the user can do about it, in one sentence (the columns that measure it are
:mod:`soadwa_cli.sim.failure`'s).

A stuck or timed-out episode's reason ("no progress for 10 s near (x, y)") gets the first cause
that holds, in this order, all judged on the map as sensed at the end (the known map and the
revealed cells):

1. the goal region is blocked by a sensed obstacle: the goal keeps less than the robot's radius
   from the sensed map while the known map left it room ("goal region blocked by a sensed
   obstacle ...");
2. the last replan found no path on the sensed map ("no way to the goal on the map as sensed");
3. the path the robot follows (its last plan) crosses a sensed obstacle: a revealed cell leaves
   the robot no room where the known map did;
4. a narrow gap: the path ahead within :data:`GAP_LOOK_M` of the robot passes a gap that leaves
   the robot (which fits it) less than :data:`~soadwa_cli.global_planning.gaps.GAP_MARGIN_M` to
   both sides even in its middle (:func:`~soadwa_cli.global_planning.gaps.narrowest_gap`): its width, how much a
   robot of this radius has to spare there, and the radius that passes it comfortably;
5. otherwise a local minimum, with the recoveries tried, or the advice to use an algorithm that
   replans and recovers when this one does neither.

Collisions keep their reason (what was hit, where and when).
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.global_planning.gaps import GAP_MARGIN_M, narrowest_gap
from soadwa_cli.grids.geometry import point_clearance
from soadwa_cli.sim.episode_record import Outcome

GAP_LOOK_M = 1.5  # how far around the robot the path is searched for the gap it is stuck in


def _sampled(poly: np.ndarray, step: float) -> np.ndarray:
    """A polyline's points every `step` (at most) along it."""
    samples = [poly[:1]]
    for a, b in zip(poly[:-1], poly[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        samples.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(samples)


def _guided_path(guidance, position: np.ndarray) -> np.ndarray:
    """The path the robot was following: every waypoint of its (last) plan, skipped ones included
    (goal guidance: the robot to the goal)."""
    points = getattr(guidance, "points", None)
    if points is None:
        return np.array([position, guidance.goal], dtype=float)
    return np.asarray(points, dtype=float)


def _path_ahead(guidance, position: np.ndarray, step: float) -> np.ndarray:
    """The guidance's polyline around the robot, from the previous waypoint to the one after the
    local goal (goal guidance: the robot to the goal), sampled every `step`, within GAP_LOOK_M."""
    points = getattr(guidance, "points", None)
    if points is None:
        poly = np.array([position, guidance.goal], dtype=float)
    else:
        i = int(guidance.index)
        poly = points[max(i - 2, 0):i + 2]
    pts = _sampled(poly, step)
    return pts[np.hypot(*(pts - position).T) <= GAP_LOOK_M]


def failure_sentence(outcome: Outcome, reason: str, world, revealed: np.ndarray, guidance, radius: float,
                     position: np.ndarray, goal: np.ndarray, record=None) -> str:
    """`reason` with its cause and remedy (see the module docstring); `record`: the episode's
    NavigationRecord (None: no navigation)."""
    if outcome not in (Outcome.STUCK, Outcome.TIMEOUT):
        return reason
    position = np.asarray(position, float)[:2]
    known = world.known
    sensed = known.with_occupancy(known.occupancy | revealed)
    goal = np.asarray(goal, float)
    tried = ""
    if record is not None and record.recoveries:
        n = len(record.recoveries)
        tried = f" after {n} recover{'y' if n == 1 else 'ies'} ({', '.join(record.recoveries)})"
    cause = None
    goal_room = float(point_clearance(sensed, goal[None], reach=radius + known.resolution)[0])
    if goal_room < radius and float(point_clearance(known, goal[None], reach=radius + known.resolution)[0]) >= radius:
        cause = (f"goal region blocked by a sensed obstacle: the goal ({goal[0]:.2f}, {goal[1]:.2f}) keeps "
                 f"{goal_room:.2f} m from it, less than the robot's {radius:g} m radius{tried}; choose another goal")
    elif record is not None and record.last_failed_status and record.failed_replans and not record.replans:
        cause = (f"no way to the goal on the map as sensed (replanning: {record.last_failed_status}){tried}; "
                 "the sensed obstacles close every route a robot of this radius fits")
    if cause is None and revealed.any():
        way = _sampled(_guided_path(guidance, position), known.resolution / 2)
        reach = radius + known.resolution
        closed = (point_clearance(sensed, way, reach) < radius) & (point_clearance(known, way, reach) >= radius)
        if closed.any():
            bx, by = way[int(np.argmax(closed))]
            replans = "" if record is None or not record.replans else f" (after {record.replans} replans)"
            remedy = ("this algorithm plans once; soa_dwa_plus replans on the map as sensed (navigation.replan)"
                      if record is None or record.replans + record.failed_replans == 0 else
                      "no replan found a way around it")
            cause = (f"the planned path is blocked by a sensed obstacle near ({bx:.2f}, {by:.2f}){replans}{tried}; "
                     f"{remedy}")
    if cause is None:
        ahead = _path_ahead(guidance, position, known.resolution / 2)
        gap = narrowest_gap(sensed, ahead, radius) if len(ahead) >= 2 else None
        if gap is not None and gap.width_m > 2 * radius:
            spare = gap.width_m / 2 - radius
            cause = (f"stuck in a {gap.width_m:.2f} m gap at ({gap.point[0]:.2f}, {gap.point[1]:.2f}) that a "
                     f"{radius:.2f} m robot passes with {1000 * spare:.0f} mm to spare{tried}; try --robot-radius "
                     f"{gap.radius_advice():.2f} or less (it passes with more than {1000 * GAP_MARGIN_M:.0f} mm to both sides) "
                     "or a wider route")
    if cause is None and outcome is Outcome.STUCK:
        if record is None:
            remedy = ("this algorithm neither replans nor recovers; soa_dwa_plus does (navigation.replan, "
                      "navigation.recoveries)")
        elif not record.recoveries:
            remedy = "no recovery is configured (navigation.recoveries: spin, back_up, wait)"
        else:
            remedy = "none of them freed the robot; a wider route or another goal may"
        cause = f"a local minimum at ({position[0]:.1f}, {position[1]:.1f}){tried}; {remedy}"
    if cause is None and tried:
        cause = f"still under way{tried}"
    return reason if cause is None else f"{reason}: {cause}"
