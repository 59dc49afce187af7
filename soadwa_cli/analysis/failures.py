"""How a trial failed, read off its failure columns (``trials.csv``) by fixed rules, the same for
every experiment: its cause (:func:`failure_cause`), its mechanism in one sentence
(:func:`failure_mechanism`), and the numbers behind the failures of a group
(:func:`failure_evidence`, :func:`failure_signature`)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from soadwa_cli.sim.failure import MOVING_SPEED

AHEAD_DEG, BEHIND_DEG = 45.0, 135.0  # |bearing| up to AHEAD_DEG: ahead; from BEHIND_DEG: behind; between: a side
JUST_BEGAN_S = 1.0  # a pedestrian walking its current way for less than this had just set off / turned round


def failure_cause(row) -> str:
    """The cause of one failed trial, from its failure columns (older trials lack them)."""
    outcome = str(row.get("outcome"))
    if outcome == "collision":
        what = str(row.get("collision_with") or "")
        if what.startswith("pedestrian"):
            moving = row.get("robot_moving_at_contact")
            state = {True: "robot moving", False: "robot stopped"}.get(_bool(moving), "")
            return "collision with a pedestrian" + (f", {state}" if state else "")
        return "collision with a static obstacle" if what else "collision"
    if outcome in ("stuck", "timeout"):
        term = row.get("dominant_term")
        return f"{outcome}, dominant term {term}" if isinstance(term, str) and term else outcome
    return outcome


def _bool(value):
    if isinstance(value, str):
        return {"true": True, "false": False}.get(value.lower())
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return None
    return bool(value)


def _num(value) -> float | None:
    """A number from a trials cell (None when missing or not a number)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return None if np.isnan(v) else v


def _text(value) -> str:
    return value if isinstance(value, str) else ""


def bearing_side(bearing_deg) -> str:
    """Where a pedestrian was seen from the robot, from its bearing relative to the robot's heading
    (``explain_failure``: 0 ahead, +90 left, -90 right, +-180 behind): ``ahead`` for |b| <=
    :data:`AHEAD_DEG`, ``behind`` for |b| >= :data:`BEHIND_DEG`, else ``the left side`` /
    ``the right side``; "" when unknown."""
    b = _num(bearing_deg)
    if b is None:
        return ""
    if abs(b) <= AHEAD_DEG:
        return "ahead"
    if abs(b) >= BEHIND_DEG:
        return "behind"
    return "the left side" if b > 0 else "the right side"


def failure_mechanism(row) -> str:
    """How one trial failed, in one sentence, from its failure columns alone (the same rules for
    every experiment; the numbers stay in :func:`failure_evidence`, so that trials that failed the
    same way share the sentence). The rules, in order:

    * pedestrian collision, robot stopped (commanded speed <= ``episode.MOVING_SPEED``): the
      pedestrian walked into the stopped robot (linear pedestrians never avoid it); whether the
      robot had braked to that stop (``braking_at_contact``: no admissible velocity was left) and
      from where the pedestrian came (:func:`bearing_side` of ``pedestrian_bearing_deg``). A
      standing pedestrian met by a (nearly) stopped robot: the robot crept into it;
    * pedestrian collision, robot moving: the pedestrian had just set off or turned round
      (``pedestrian_began``, walking for under :data:`JUST_BEGAN_S`): the dynamic term's
      constant-velocity prediction saw it standing / walking the other way until then; or it had
      just stopped at the end of a walk done once (``stopped``, under :data:`JUST_BEGAN_S`): the
      prediction had it walking on; else it stood (speed 0) and the robot drove into it; else by
      the bearing: it walked into the robot's
      side, the robot ran into it ahead, or it caught the robot up from behind. "braking" is added
      when the contact step braked (no admissible velocity left: too late);
    * static collision: which obstacle (``collision_with``: the cell, known or unknown);
    * stuck / timeout: came to rest with only turns on the spot admissible (``moving_candidates``
      0: a standstill), nothing admissible at all (braking), kept moving without progress (mean
      speed above ``MOVING_SPEED``: a local minimum; the DWA has no memory and the global path is
      planned once; "then came to rest" when its speed over the last seconds, ``final_speed_mps``,
      is not above it), or stood with moving velocities admissible; then where: the local goal
      blocked (clearance below the robot radius: ``(blocked)`` in
      ``failure_detail``) or free, within 1 m or farther (the dominant term is in
      :func:`failure_cause`, the numbers in :func:`failure_evidence`);
    * anything else (no global path, ...): the outcome and its ``failure_reason``.
    """
    outcome = str(row.get("outcome"))
    if outcome == "collision":
        what = _text(row.get("collision_with"))
        moving = _bool(row.get("robot_moving_at_contact"))
        braking = _bool(row.get("braking_at_contact"))
        if what.startswith("pedestrian"):
            side = bearing_side(row.get("pedestrian_bearing_deg"))
            began = _text(row.get("pedestrian_began"))
            walked = _num(row.get("pedestrian_walking_for_s"))
            standing = began in ("standing", "stopped") or _num(row.get("pedestrian_speed_mps")) == 0.0
            where = {"ahead": "from ahead", "behind": "from behind", "": ""}.get(side, f"from its {side[4:-5]}")
            at = {"ahead": "ahead", "behind": "behind", "": ""}.get(side, f"on its {side[4:-5]}")
            if moving is False:
                if standing:
                    return ("the (nearly) stopped robot crept into a standing pedestrian"
                            + (f" {at}" if at else ""))
                stop = "had braked to a stop (no admissible velocity)" if braking else "stood (nearly) still"
                return (f"the robot {stop} and the pedestrian walked into it"
                        + (f" {where}" if where else ""))
            late = ", braking too late" if braking else ""
            if began in ("set off", "turned round") and walked is not None and walked < JUST_BEGAN_S:
                seen = "standing" if began == "set off" else "walking the other way"
                return (f"the pedestrian had just {began} (under {JUST_BEGAN_S:g} s before contact): the dynamic "
                        f"term's constant-velocity prediction had seen it {seen}; it met the moving robot"
                        + (f" {at}" if at else "") + late)
            if began == "stopped" and walked is not None and walked < JUST_BEGAN_S:
                return (f"the pedestrian had just stopped at the end of its walk (under {JUST_BEGAN_S:g} s before "
                        "contact): the dynamic term's constant-velocity prediction had it walking on; the moving "
                        "robot drove into it" + (f" {at}" if at else "") + late)
            if standing:
                return "the moving robot drove into a standing pedestrian" + (f" {at}" if at else "") + late
            if side in ("the left side", "the right side"):
                return f"the pedestrian walked into the moving robot's {side[4:]}{late}"
            if side == "ahead":
                return f"the moving robot ran into the pedestrian ahead of it{late}"
            if side == "behind":
                return f"the pedestrian caught the moving robot up from behind{late}"
            return f"the moving robot met the pedestrian{late}"
        motion = {True: "moving", False: "(nearly) stopped"}.get(moving, "")
        robot = f"the {motion} robot" if motion else "the robot"
        if what.startswith("static cell"):
            cell, _, kind = what[len("static "):].rpartition(", ")
            return f"{robot} hit the {kind or 'obstacle'} at {cell}"
        if what == "map edge":
            return f"{robot} hit the map edge"
        return f"{robot} collided ({what or 'with what is not recorded'})"
    if outcome in ("stuck", "timeout"):
        lead = "stuck: " if outcome == "stuck" else "timed out: "
        cands = _num(row.get("moving_candidates"))
        speed = _num(row.get("mean_speed_mps"))
        term = _text(row.get("dominant_term"))
        if cands == 0:
            how = "came to rest with only turns on the spot admissible (a standstill)"
        elif cands is None and term == "braking":
            how = "nothing was admissible, it braked and stood"
        elif speed is not None and speed > MOVING_SPEED:
            final = _num(row.get("final_speed_mps"))
            how = ("moved without progress, then came to rest with moving velocities admissible (a local minimum)"
                   if final is not None and final <= MOVING_SPEED else "kept moving without progress (a local minimum)")
        elif speed is not None:
            how = "stood (nearly) still with moving velocities admissible"
        else:
            how = "made no progress"
        gx, gy, fx, fy = (_num(row.get(c)) for c in ("local_goal_x", "local_goal_y", "failure_x", "failure_y"))
        if None not in (gx, gy, fx, fy):
            blocked = "(blocked)" in _text(row.get("failure_detail"))
            near = "within 1 m" if math.hypot(gx - fx, gy - fy) <= 1.0 else "farther than 1 m"
            how += f"; its local goal {'blocked' if blocked else 'free'}, {near}"
        return lead + how
    reason = _text(row.get("failure_reason"))
    return outcome + (f" ({reason})" if reason and reason != outcome else "")


def failure_signature(failed: pd.DataFrame) -> str:
    """The failures an explanation was written for, as a comparable text: per scenario (in order of
    appearance) the failed trials by outcome, e.g. ``s1: 1 collision + 4 stuck; s2: 10 collision``
    (empty: none failed)."""
    parts = []
    for scenario, g in failed.groupby("scenario", sort=False):
        counts = g["outcome"].astype(str).value_counts()
        parts.append(f"{scenario}: " + " + ".join(f"{counts[k]} {k}" for k in sorted(counts.index)))
    return "; ".join(parts)


def _span(values: pd.Series, fmt: str) -> str:
    """'lo to hi' of the values (one value when they are all equal)."""
    lo, hi = format(float(values.min()), fmt), format(float(values.max()), fmt)
    return lo if lo == hi else f"{lo} to {hi}"


def _began(col: pd.DataFrame) -> str:
    """How the hit pedestrians' current walks began, with how long before contact: ``had set off
    8.4 to 10.0 s before x4, was standing x2``."""
    walked = pd.to_numeric(col["pedestrian_walking_for_s"], errors="coerce")
    began = (col["pedestrian_began"] if "pedestrian_began" in col else pd.Series("", index=col.index))
    began = began.fillna("").astype(str).replace("", "n/a")
    parts = []
    for kind, idx in began.groupby(began, sort=False).groups.items():
        w = walked.loc[idx].dropna()
        if kind == "standing":
            parts.append(f"was standing x{len(idx)}")
        elif kind == "reactive":
            parts.append(f"was moved by a reactive model x{len(idx)}")
        elif kind == "n/a":
            parts.append(f"walk not recorded x{len(idx)}")
        else:
            parts.append(f"had {kind}" + (f" {_span(w, '.1f')} s before" if len(w) else "") + f" x{len(idx)}")
    return ", ".join(parts)


def failure_evidence(failed: pd.DataFrame) -> str:
    """The numbers behind an explanation: for collisions, what was hit, moving / braking at contact,
    how the pedestrian's current walk began and how long before, and its bearing; for stuck or
    timed-out trials, where the robot stood (to 0.5 m), its local goal, its mean speed, the
    dominant DWA term and how often only turns on the spot were left."""
    parts = []
    col = failed[failed["outcome"] == "collision"]
    if len(col) and "collision_with" in col:
        hit = col["collision_with"].fillna("").value_counts()
        parts.append("hit " + ", ".join(f"{k} x{v}" for k, v in hit.items()))
        moving = col["robot_moving_at_contact"].map(_bool)
        braking = col["braking_at_contact"].map(_bool)
        speed = pd.to_numeric(col["robot_speed_at_contact_mps"], errors="coerce")
        parts.append(f"moving at contact {int((moving == True).sum())} of {len(col)} "  # noqa: E712
                     f"(speed {_span(speed, '.2f')} m/s), braking {int((braking == True).sum())}")  # noqa: E712
        peds = col[col["collision_with"].fillna("").astype(str).str.startswith("pedestrian")]
        if len(peds) and "pedestrian_walking_for_s" in peds:
            bearing = pd.to_numeric(peds["pedestrian_bearing_deg"], errors="coerce").dropna()
            parts.append(f"the pedestrian {_began(peds)}"
                         + (f", at bearing {_span(bearing, '+.0f')} deg" if len(bearing) else ""))
    stuck = failed[failed["outcome"].isin(["stuck", "timeout"])]
    if len(stuck) and "failure_x" in stuck:
        where = [(stuck[c].astype(float) * 2).round() / 2 for c in ("failure_x", "failure_y")]
        places = pd.Series(list(zip(*where))).value_counts()
        parts.append("stopped at " + ", ".join(f"({x:g}, {y:g}) x{n}" for (x, y), n in places.head(3).items())
                     + (f" and {len(places) - 3} more places" if len(places) > 3 else ""))
        if "local_goal_x" in stuck:
            dist = np.hypot(stuck["local_goal_x"].astype(float) - stuck["failure_x"].astype(float),
                            stuck["local_goal_y"].astype(float) - stuck["failure_y"].astype(float))
            goals = pd.Series(list(zip(stuck["local_goal_x"], stuck["local_goal_y"]))).value_counts()
            clear = (f", clearance {_span(pd.to_numeric(stuck['local_goal_clearance_m'], errors='coerce'), '.2f')} m"
                     if "local_goal_clearance_m" in stuck
                     and pd.to_numeric(stuck["local_goal_clearance_m"], errors="coerce").notna().any() else "")
            parts.append("local goal " + ", ".join(f"({x:g}, {y:g}) x{n}" for (x, y), n in goals.head(3).items())
                         + f", {_span(dist, '.1f')} m away{clear}")
        speed = pd.to_numeric(stuck["mean_speed_mps"], errors="coerce")
        parts.append(f"mean speed over the stuck window {_span(speed, '.2f')} m/s")
        if "turned_deg" in stuck and pd.to_numeric(stuck["turned_deg"], errors="coerce").notna().any():
            parts.append(f"turned {_span(pd.to_numeric(stuck['turned_deg'], errors='coerce'), '.0f')} deg in it")
        terms = stuck["dominant_term"].fillna("").replace("", "n/a").value_counts()
        parts.append("dominant term " + ", ".join(f"{k} x{v}" for k, v in terms.items()))
        if "moving_candidates" in stuck:
            moving = pd.to_numeric(stuck["moving_candidates"], errors="coerce")
            if moving.notna().any():
                parts.append(f"only turns on the spot admissible at the last decision in {int((moving == 0).sum())} "
                             f"of {len(stuck)}")
    return "; ".join(parts)
