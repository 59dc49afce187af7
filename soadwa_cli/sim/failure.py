"""Why a closed-loop episode failed (:mod:`soadwa_cli.sim.episode`): the :data:`FAILURE_COLUMNS`
of its trial row and its ``failure_detail`` sentence, from the episode's arrays and its last
:data:`DIAGNOSED_STEPS` control steps (:class:`StepInputs`), alike for both loops.

* collisions (:func:`explain_failure`): what was hit (a pedestrian, or the nearest true occupied
  cell, :func:`_static_contact`), the robot's commanded speed and braking at contact; for a
  pedestrian its speed, heading relative to the robot's and bearing, and how long it had walked
  its current way (``pedestrian_walking_for_s`` and ``pedestrian_began``, :func:`_walking_for`,
  by the motion of ``Crowd.states_at``);
* stuck / timeout: the position, the local goal and its clearance, the braking share, mean and
  final speed and total turn over the last ``stuck_time_s``, and the DWA term that steered the
  last decisions away from the local goal (:func:`dominant_term`: the largest difference
  w_t norm(s_t)(c) - w_t norm(s_t)(g) between the chosen candidate c and the goal-directed one g,
  from :func:`term_contributions`, the terms of ``critics.score`` recomputed by the reference
  ``DWAPlanner.candidates``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning.critics import CRITICS, weighted_terms
from soadwa_cli.local_planning.dwa import DWAPlanner, Obstacles
from soadwa_cli.robot import RobotState
from soadwa_cli.sim.episode_record import Outcome, SimulationConfig
from soadwa_cli.sim.world import World

DIAGNOSED_STEPS = 10  # the last decisions whose DWA terms are re-examined (1 s at dt = 0.1 s)
MOVING_SPEED = 0.05  # m/s: above this the robot counts as moving at contact
FAILURE_COLUMNS = ("collision_with", "robot_moving_at_contact", "robot_speed_at_contact_mps", "braking_at_contact",
                   "pedestrian_speed_mps", "pedestrian_heading_rel_deg", "pedestrian_bearing_deg",
                   "pedestrian_walking_for_s", "pedestrian_began", "failure_x", "failure_y", "local_goal_x",
                   "local_goal_y", "local_goal_clearance_m", "dominant_term", "moving_candidates", "braking_share",
                   "mean_speed_mps", "final_speed_mps", "turned_deg", "failure_detail")
FINAL_WINDOW_S = 2.0  # final_speed_mps: the mean commanded speed over the episode's last seconds


@dataclass(frozen=True)
class StepInputs:
    """What the local planner was given at one control step, and what it decided (kept for the
    last :data:`DIAGNOSED_STEPS` steps, for :func:`explain_failure`)."""

    state: RobotState
    obstacles: Obstacles
    local_goal: np.ndarray
    segment_start: np.ndarray
    decision: object  # Decision
    revealed: bool  # cells were revealed at this step (the known field changed before the decision)


def _wrap_deg(angle: float) -> float:
    """An angle in radians as degrees in (-180, 180]."""
    deg = math.degrees(math.atan2(math.sin(angle), math.cos(angle)))
    return 180.0 if deg == -180.0 else deg


def term_contributions(planner: DWAPlanner, inputs: StepInputs) -> tuple[dict[str, np.ndarray], np.ndarray] | None:
    """The weighted normalised score w_t * norm(s_t) of every term for every candidate of one step
    (the terms of :func:`soadwa_cli.local_planning.critics.score`, recomputed by the reference
    :meth:`DWAPlanner.candidates`), and the admissible mask; None when nothing was admissible."""
    cands, admissible = planner.candidates(inputs.state, inputs.obstacles, inputs.local_goal, inputs.segment_start)
    if not admissible.any():
        return None
    terms = weighted_terms(cands, planner.weights, admissible, planner.config.normalization)
    zeros = np.zeros(admissible.shape)  # a term that adds nothing still has its (zero) entry
    out = {name: terms.get(name, zeros) for name, w in planner.weights.items() if w != 0}
    out["_heading_raw"] = np.asarray(CRITICS["heading"](cands))
    return out, admissible


def dominant_term(planner: DWAPlanner, inputs: StepInputs) -> str:
    """Which DWA term steered one decision away from the local goal.

    The chosen candidate c (largest G) is compared with the goal-directed one g: the admissible
    candidate whose end heading points most directly at the local goal (largest raw heading score
    pi - |angle|; among equals, the largest G). The dominant term is the one with the largest
    w_t norm(s_t)(c) - w_t norm(s_t)(g), the term that made the planner prefer c. "braking": no
    candidate was admissible; "goal-directed": c is g (the planner drove at the local goal).
    """
    if inputs.decision.braking:
        return "braking"
    found = term_contributions(planner, inputs)
    if found is None:
        return "braking"
    contrib, admissible = found
    heading_raw = contrib.pop("_heading_raw")
    total = sum(contrib.values(), np.zeros(admissible.shape))
    total = np.where(admissible, total, -np.inf)
    c = int(np.argmax(total))
    best_heading = np.where(admissible, heading_raw, -np.inf)
    ties = best_heading >= best_heading.max() - 1e-12
    g = int(np.argmax(np.where(ties, total, -np.inf)))
    if c == g or not contrib:
        return "goal-directed"
    diff = {name: float(v.flat[c] - v.flat[g]) for name, v in contrib.items()}
    return max(diff, key=diff.get)


def explain_failure(world: World, planner, sim: SimulationConfig, outcome: Outcome, hit: int | None,
                    poses: np.ndarray, vels: np.ndarray, recent: list[StepInputs], brakes: list[bool],
                    known_field: DistanceField, track: tuple[np.ndarray, np.ndarray] | None = None,
                    reactive: bool = False) -> dict:
    """The :data:`FAILURE_COLUMNS` of a failed episode (all empty for a reached one), computed
    from the episode's arrays and its last steps alike by both loops.

    * collision: what was hit (``pedestrian i``, or ``static cell (cx, cy)``: the true occupied
      cell whose square is nearest the contact point, ``map edge`` when none is within reach),
      the commanded speed of the contact step (moving: above :data:`MOVING_SPEED`), whether that
      step was braking; for a pedestrian its speed at contact, its walking direction relative
      to the robot's heading (0: same way, 180: head-on) and where it was seen from the robot
      (bearing relative to the heading: 0 ahead, +-180 behind), all from the recorded track
      (`track`: the episode's crowd positions and velocities per pose), and how long it had been
      walking its current way (since it set off or last turned round at a segment end; 0:
      standing; after a walk done once, since it stopped; None, began ``reactive``, for the reactive
      models, whose walks have no such plan);
    * stuck / timeout: the position, the local goal and its clearance on the known map (below the
      robot radius the waypoint is blocked), over the last ``stuck_time_s`` the share of braking
      steps, the mean commanded speed and the total turn |d theta| (0 and 0: it stood still), the
      mean commanded speed over the last :data:`FINAL_WINDOW_S` (a robot that drove up to where it
      stopped has a mean speed above it), the most frequent :func:`dominant_term` of the last decisions, and how many admissible
      candidates of the last decision move (v > 0; 0: only turns on the spot were left; None:
      nothing was admissible).
    """
    row = dict.fromkeys(FAILURE_COLUMNS, None)
    row["collision_with"] = row["failure_detail"] = row["dominant_term"] = row["pedestrian_began"] = ""
    if outcome is Outcome.REACHED:
        return row
    dt = planner.config.dt
    x, y, theta = (float(v) for v in poses[-1])
    row["failure_x"], row["failure_y"] = round(x, 3), round(y, 3)
    steps = len(poses) - 1
    window = max(1, min(steps, int(round(sim.stuck_time_s / dt))))
    row["braking_share"] = float(np.mean(brakes[-window:])) if brakes else 0.0
    row["mean_speed_mps"] = round(float(np.mean(np.abs(vels[-window - 1:-1, 0]))), 4) if steps else 0.0
    final = max(1, min(steps, int(round(FINAL_WINDOW_S / dt))))
    row["final_speed_mps"] = round(float(np.mean(np.abs(vels[-final - 1:-1, 0]))), 4) if steps else 0.0
    row["turned_deg"] = round(float(np.degrees(np.abs(np.diff(poses[-window - 1:, 2])).sum())), 1)
    last = recent[-1] if recent else None
    if last is not None:
        lg = np.asarray(last.local_goal, float)
        row["local_goal_x"], row["local_goal_y"] = round(float(lg[0]), 3), round(float(lg[1]), 3)
        row["local_goal_clearance_m"] = round(float(known_field.at(float(lg[0]), float(lg[1]))), 3)
    # the terms only for the DWA itself (a plugin's or a test's own plan() has none), and only for
    # steps after the last reveal, whose known field is the final one
    exact = []
    for inputs in reversed(recent):
        exact.append(inputs)
        if inputs.revealed:
            break
    terms = []
    if isinstance(planner, DWAPlanner) and type(planner).plan is DWAPlanner.plan:
        terms = [dominant_term(planner, inputs) for inputs in reversed(exact)]
    if terms and outcome is not Outcome.COLLISION:
        cands, admissible = planner.candidates(last.state, last.obstacles, last.local_goal, last.segment_start)
        if admissible.any():  # (None when nothing was admissible: it braked)
            row["moving_candidates"] = int((admissible & (cands.v[:, None] > 1e-9)).sum())
    if terms:
        names, counts = np.unique(terms, return_counts=True)
        top = int(np.argmax(counts))
        row["dominant_term"] = str(names[top])
        share = f"{counts[top]}/{len(terms)}"
    if outcome is Outcome.COLLISION:
        speed = float(vels[-2, 0])  # the command of the contact step
        row["robot_speed_at_contact_mps"] = round(speed, 4)
        row["robot_moving_at_contact"] = bool(abs(speed) > MOVING_SPEED)
        row["braking_at_contact"] = bool(last.decision.braking) if last is not None else None
        if hit is not None and hit >= 0:
            if track is not None:
                pos, vel = track[0][steps], track[1][steps]
            else:  # a caller without the track: the linear walk's
                pos, vel = world.crowd.states(steps * dt)
            px, py = (float(v) for v in pos[hit])
            pvx, pvy = (float(v) for v in vel[hit])
            pspeed = math.hypot(pvx, pvy)
            row["collision_with"] = f"pedestrian {hit}"
            row["pedestrian_speed_mps"] = round(pspeed, 4)
            row["pedestrian_heading_rel_deg"] = (round(_wrap_deg(math.atan2(pvy, pvx) - theta), 1)
                                                 if pspeed > 1e-9 else None)
            row["pedestrian_bearing_deg"] = round(_wrap_deg(math.atan2(py - y, px - x) - theta), 1)
            walked, began = (None, "reactive") if reactive else _walking_for(world.crowd, hit, steps * dt)
            row["pedestrian_walking_for_s"] = None if walked is None else round(walked, 2)
            row["pedestrian_began"] = began
            rel = row["pedestrian_heading_rel_deg"]
            since = (f", {row['pedestrian_walking_for_s']:.1f} s since it {began}" if walked is not None
                     else " (reactive model)")
            walking = (f"walking {pspeed:.2f} m/s at {rel:+.0f} deg to the robot's heading{since}" if rel is not None
                       else "standing" + (f", {walked:.1f} s since it stopped" if began == "stopped" else ""))
            what = f"pedestrian {hit} ({walking}, seen at bearing {row['pedestrian_bearing_deg']:+.0f} deg)"
        else:
            row["collision_with"] = _static_contact(world, poses[-2, :2], poses[-1, :2], planner.robot.radius_m)
            what = row["collision_with"]
        motion = f"robot moving at {speed:.2f} m/s" if row["robot_moving_at_contact"] else "robot (nearly) stopped"
        brake = ", braking" if row["braking_at_contact"] else ""
        row["failure_detail"] = f"hit {what}; {motion}{brake}"
    else:
        parts = [f"at ({x:.2f}, {y:.2f})"]
        if last is not None:
            dist = math.hypot(float(lg[0]) - x, float(lg[1]) - y)
            blocked = " (blocked)" if row["local_goal_clearance_m"] < planner.robot.radius_m else ""
            parts.append(f"local goal ({lg[0]:.2f}, {lg[1]:.2f}) {dist:.2f} m away, clearance "
                         f"{row['local_goal_clearance_m']:.2f} m{blocked}")
        parts.append(f"over the last {window * dt:g} s: braking {row['braking_share']:.0%}, mean speed "
                     f"{row['mean_speed_mps']:.2f} m/s ({row['final_speed_mps']:.2f} m/s over the last "
                     f"{final * dt:g} s), turned {row['turned_deg']:.0f} deg")
        if terms:
            parts.append(f"dominant term {row['dominant_term']} ({share} of the last decisions)")
            if row["moving_candidates"] is not None:
                parts.append(f"{row['moving_candidates']} moving candidates admissible at the last decision")
        row["failure_detail"] = "; ".join(parts)
    return row


def _walking_for(crowd, i: int, t: float) -> tuple[float, str]:
    """Seconds pedestrian i has walked its current way at time t, and how that began: ``set off``
    (from standing at its start), ``turned round`` (at an end of its way) or ``respawned`` (put
    back at its start), as in the motion of ``Crowd.states_at``; (0, ``standing``) before its
    start, and after a walk done once (seconds since it ended, ``stopped``): a pedestrian that has
    just stopped was predicted by the dynamic term to walk on."""
    walk = t + float(crowd.offset[i])
    speed, length = float(crowd.speed[i]), float(crowd.length[i])
    if walk <= 0 or speed <= 0:
        return 0.0, "standing"
    s = walk * speed
    if crowd.once[i]:
        return (walk, "set off") if s < length else (walk - length / speed, "stopped")
    if crowd.respawn[i]:
        return (walk, "set off") if s < length else (float(np.mod(s, length)) / speed, "respawned")
    return (walk, "set off") if s < length else (float(np.mod(s, length)) / speed, "turned round")


def _static_contact(world: World, p0: np.ndarray, p1: np.ndarray, radius: float) -> str:
    """The true occupied cell nearest the contact step's end (exact point-to-square distance)."""
    truth = world.truth
    res = truth.resolution
    reach = radius + res + float(np.hypot(*(p1 - p0)))
    cx0, cy0 = truth.world_to_cell((p1[0] - reach, p1[1] - reach))
    cx1, cy1 = truth.world_to_cell((p1[0] + reach, p1[1] + reach))
    cx0, cy0 = max(cx0, 0), max(cy0, 0)
    cx1, cy1 = min(cx1, truth.width - 1), min(cy1, truth.height - 1)
    if cx1 < cx0 or cy1 < cy0:
        return "map edge"
    ys, xs = np.nonzero(truth.occupancy[cy0:cy1 + 1, cx0:cx1 + 1])
    if len(xs) == 0:
        return "map edge"
    xs, ys = xs + cx0, ys + cy0
    centres = truth.cells_to_world(np.column_stack([xs, ys]))
    d = np.hypot(np.maximum(np.abs(centres[:, 0] - p1[0]) - res / 2, 0.0),
                 np.maximum(np.abs(centres[:, 1] - p1[1]) - res / 2, 0.0))
    i = int(np.argmin(d))
    kind = "unknown" if world.unknown[ys[i], xs[i]] else "known"
    return f"static cell ({xs[i]}, {ys[i]}), {kind} obstacle"
