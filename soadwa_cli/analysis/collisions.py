"""The report's "Collisions": how many of the reproduction's closed-loop trials ended in a
collision, with what, and with the robot at fault, counted from the trials."""

from __future__ import annotations

import pandas as pd

from soadwa_cli.analysis.reproduction import EXPERIMENTS
from soadwa_cli.analysis.summary import EPISODE_OUTCOMES, format_rate, grouped_outcome_counts
from soadwa_cli.sim.failure import MOVING_SPEED


_TOTALS = ("trials", "collision_rate", "pedestrian_collision_rate", "static_collision_rate",
           "robot_at_fault_collision_rate")


def collision_rows(label: str, name: str, t: pd.DataFrame | None) -> tuple[list[str], dict[str, int]]:
    """One experiment's part of :func:`collision_section`: its rows (scenario and algorithm with a
    collision) and its counts."""
    rows, total = [], dict.fromkeys(_TOTALS, 0)
    if t is None or "outcome" not in t:
        return rows, total
    episodes = t[t["outcome"].astype(str).isin(EPISODE_OUTCOMES)]
    counted = grouped_outcome_counts(episodes, ["scenario", "algorithm"])
    sizes = t.groupby(["scenario", "algorithm"], sort=False).size()  # every trial, incl. no global path
    for (scenario, algorithm), g in episodes.groupby(["scenario", "algorithm"], sort=False):
        n = int(sizes[(scenario, algorithm)])
        c = counted[(scenario, algorithm)]
        total["trials"] += n
        for key in total:
            total[key] += c.get(key, 0)
        if c["collision_rate"]:
            rows.append(f"| {label} | {scenario} | {algorithm} | {format_rate(c['collision_rate'], n)} | "
                        f"{c['pedestrian_collision_rate']} | {c['static_collision_rate']} | "
                        f"{c['robot_at_fault_collision_rate']} |")
    return rows, total


def collision_section(trials_by_config: dict[str, pd.DataFrame], parts: dict | None = None) -> list[str]:
    """The report's "Collisions": over every closed-loop trial of the reproduction, how many ended
    in a collision, with what (a pedestrian, a static obstacle) and how many with the robot at
    fault (moving at contact); then per experiment, scenario and algorithm that had any. Every
    number is counted from the trials (:func:`~soadwa_cli.analysis.summary.outcome_counts`).
    `parts` (experiment -> :func:`collision_rows`) holds the parts already made."""
    rows, total = [], dict.fromkeys(_TOTALS, 0)
    for label, name in EXPERIMENTS:
        part = (parts or {}).get(name)
        if part is None:
            part = collision_rows(label, name, trials_by_config.get(name))
        rows += part[0]
        for key in total:
            total[key] += part[1][key]
    if not total["trials"]:
        return []
    k, fault = total["collision_rate"], total["robot_at_fault_collision_rate"]
    stopped = f", in the other {k - fault} it had (nearly) stopped" if k > fault else ""
    what = (f": {total['pedestrian_collision_rate']} with a pedestrian and {total['static_collision_rate']} with a "
            f"static obstacle. In {fault} of the {k} the robot was at fault (moving at contact: its commanded "
            f"speed above {MOVING_SPEED:g} m/s){stopped}" if k else "")
    lines = ["## Collisions", "",
             f"Of {total['trials']} closed-loop trials, {format_rate(k, total['trials'])} ended in a collision{what}. "
             "Counted from the trials' `outcome`, `collision_with` and `robot_moving_at_contact`; each "
             "experiment's `summary.csv` has these rates per scenario and algorithm with Wilson 95 % intervals.", ""]
    if rows:
        lines += ["| experiment | scenario | algorithm | collisions (Wilson 95 %) | with a pedestrian | "
                  "with a static obstacle | robot at fault |", "|---|---|---|---|---|---|---|", *rows, ""]
    return lines
