"""The report's "Why trials fail": per experiment, scenario and algorithm the failed trials by
cause and mechanism (the rules of :mod:`soadwa_cli.analysis.failures`) with their evidence, and
what we found behind them by replaying trials (:data:`FAILURE_EXPLANATIONS`)."""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from soadwa_cli.analysis.failures import failure_cause, failure_evidence, failure_mechanism, failure_signature
from soadwa_cli.analysis.reproduction import EXPERIMENTS


@dataclass(frozen=True)
class Explanation:
    """What we found behind the failures of one (experiment, algorithm), and the failures it was
    written for (:func:`~soadwa_cli.analysis.failures.failure_signature` of that run), so that a report can flag the text when
    this run's failures differ."""

    written_for: str
    text: str


# What we found behind the failures of a (config, algorithm), by replaying trials (`soadwa simulate
# --plot`) and reading their failure columns (episode.FAILURE_COLUMNS). Each entry is keyed to the
# failures it was written for; the numbers that back it are computed from the trials by
# failure_evidence(), and the mechanism of each trial by failure_mechanism(), never written here.
FAILURE_EXPLANATIONS: dict[tuple[str, str], Explanation] = {
    ("table4_ablation_dwa", "dwa_baseline"): Explanation(
        "s1_dynamic_unknown: 1 stuck",
        "Trial 22 replayed: giving way to pedestrian 2, which steps out of the gap at x = 22.5, at the key "
        "point (24, 23), the robot is pushed north up the gap west of the wall block at (25-26, 24-29), "
        "away from its local goal (28, 23) round the block's lower corner, and keeps moving there "
        "(clearance term dominant): a local minimum, the method's (no memory, no replanning)."),
    ("table4_ablation_dwa", "dwa_dynamic_term"): Explanation(
        "s1_dynamic_unknown: 3 stuck",
        "Trial 6 replayed: giving way to pedestrian 0, which crosses the first leg, the robot cuts the "
        "corner at the key point (9, 0) above it, heading east, and makes for the next one, (9, 10), behind "
        "the block at (10-15, 3-7): too fast to turn north at once, it slides along the block's lower face "
        "into the pocket before the wall stub at x = 13 and keeps moving there (velocity term dominant: "
        "the fastest arcs lead on east). A local minimum, the method's (no memory, no replanning)."),
    ("table4_ablation_dwa", "dwa_path_terms"): Explanation(
        "s2_dynamic_unknown: 2 collision",
        "Trial 21 replayed: pedestrian 1 walks once north across the path by the last key points, "
        "(22.54, 27.08) to (22.27, 29.06); the robot, without the dynamic term (the score that steers away "
        "from a pedestrian's direction; the collision check still uses its predicted walk), turns into "
        "the pedestrian's way round the corner, brakes, and the pedestrian walks into it from behind. "
        "The method's (this ablation row lacks that term; pedestrians do not avoid the robot)."),
    ("table5_soa_dwa", "dwa"): Explanation(
        "s1_static_unknown: 2 stuck",
        "Goal-only DWA (trial 24 replayed): on the way up the right side it is drawn into the pocket west "
        "of the wall block at (25-26, 24-29), the goal (29, 29) straight behind it, and keeps moving there "
        "(clearance term dominant): the local minimum that goal-only DWA meets, the method's."),
    ("figure15_comparison", "fusion_keynode"): Explanation(
        "s1_comparison: 1 collision + 18 stuck; s2_comparison: 9 collision",
        "s1 stuck (trial 0 replayed): the unknown box at cells (2-3, 1-2) on the first leg sends the robot "
        "round above it and into pedestrian 0's crossing; it comes down past its waypoint (9, 0) heading "
        "east, slides along the lower face of the block at (10-15, 3-7) into the pocket before the wall "
        "stub at x = 13, its next waypoint (9, 10) behind the block, and keeps moving there (clearance "
        "term dominant): a local minimum, the method's (the "
        "stand-in follows A* waypoints without the article's path terms). s1's collision: pedestrian 1 had "
        "just turned round. s2 (trial 3 replayed): as soa_dwa's s2 collisions below, the robot brakes to a "
        "stop in front of the unknown box at (11-12, 10-11) on pedestrian 0's line and the pedestrian "
        "walks into it: the method's, with non-reactive pedestrians."),
    ("figure15_comparison", "fusion_bspline"): Explanation(
        "s2_comparison: 2 collision",
        "Trial 13 replayed: the B-spline samples it tracks run through the unknown box at cells (11-12, "
        "10-11); the robot circles round the box, comes back west to the samples it missed, brakes to a "
        "stop on pedestrian 0's line at x = 9.9, and the pedestrian, back from its turn, walks into it. "
        "The method's (the stand-in tracks samples planned on the known map), with non-reactive "
        "pedestrians."),
    ("figure15_comparison", "soa_dwa"): Explanation(
        "s1_comparison: 1 collision + 4 stuck; s2_comparison: 10 collision",
        "s2's collisions (trial 0 replayed): the unknown box at cells (11-12, 10-11) lies on the key-point "
        "segment (10, 10) -> (14, 10), just past the line pedestrian 0 walks back and forth, (9.72, 7.96) "
        "- (9.22, 11.93). Round the key point (10, 10) the robot brakes to a stop in front of the box, on "
        "that line, and the pedestrian, back from its turn, walks into it from behind or its right. s1's "
        "collision (trial 28) is the same at the unknown box (17-18, 15-16), which lies on pedestrian 1's "
        "plaza diagonal. s1's stuck trials (trial 10): the unknown box at (2-3, 1-2) on the first leg "
        "sends the robot round above it and into pedestrian 0's crossing; it comes down past the key point "
        "(9, 0) heading east and into the pocket under the block at (10-15, 3-7), before the wall stub at "
        "x = 13, the next key point (9, 10) behind the block. All the method's: the DWA stops "
        "in front of an obstacle and cannot back away, the pedestrians do not avoid the robot, and nothing "
        "takes the robot out of a local minimum."),
    ("figure15_comparison", "soa_dwa_plus"): Explanation(
        "s2_comparison: 2 stuck",
        "Trials 0 and 1 (0 replayed): pedestrian 1 walks once north across the way to the last key point "
        "(23, 29), (22.54, 27.08) to (22.27, 29.06); braking for it at full deceleration (the standstill "
        "recovery's braking), the robot comes to rest at (23.3, 28.8), 0.35 m (radius and margin, exactly) "
        "from the corner (23.5, 28.5) of the block at cells (24-25, 27-28), in the 1 m passage between that "
        "block and the map's edge. Every arc from rest first closes on that corner, so even the article's "
        "window leaves only turns on the spot, and the heading terms keep it facing the local goal (29, 29): "
        "a standstill no window rule undoes, since the DWA cannot back away (the method's). Before the "
        "recovery also braked as the article does, this scenario's 2 failures were collisions with "
        "pedestrian 1 stopping at its walk's end beside the robot's way (trials 17 and 23)."),
    ("table6_lab", "soa_dwa"): Explanation(
        "lab: 4 collision + 7 stuck",
        "Stuck (trial 0 replayed): on the 32 m key-point segment (10, 18) -> (42, 18) the robot meets "
        "pedestrian 0, which walks the corridor towards it, near x = 25; giving way, it turns up through "
        "the door at x = 26 into the room above the corridor, drives east in it towards its local goal, "
        "the key point (42, 18) 12 m on, and halts against that room's lower wall at (30.1, 19.9), right "
        "above the unknown boxes (31-32, 18), facing the local goal through the wall and turning to and "
        "fro (goal-directed: the heading terms pull it straight at the local goal). A local minimum: the "
        "DWA has no memory and the article plans the global path once, the method's. Collisions (trial 14 "
        "replayed): pedestrian 1 crosses the last room once along y = 21.5; the robot, come up through "
        "the door at x = 42, brakes to a stop in its way and the pedestrian walks into it: the method's, "
        "with non-reactive pedestrians."),
    ("table6_lab", "soa_dwa_plus"): Explanation(
        "lab: 1 collision + 1 stuck",
        "Stuck (trial 29 replayed): after giving way to pedestrian 0 it creeps up to the unknown boxes at "
        "cells (31-32, 18) on the key-point segment (10, 16) -> (42, 18) (about 0.1 m/s for 10 s), then "
        "it turns on the spot to face up beside them (the standstill recovery's window), edges up and "
        "turns back down: 20 s without progress. A local minimum in front of an unknown obstacle on a long "
        "key-point segment, the method's (no replanning), which soadwa's recovery turns out of but does "
        "not drive round. Collision (trial 3 replayed): pedestrian 1, "
        "crossing the last room once, walks into the robot's side as it comes up through the door at "
        "x = 42, braking: the method's, with non-reactive pedestrians."),
    ("rooms_local_minima", "dwa"): Explanation(
        "s2r_static_known: 30 stuck; s2r_dynamic_unknown: 30 stuck",
        "Goal-only DWA: the final goal is its only local goal, and the robot is caught in the wall pockets "
        "that face it, which is what this experiment shows: the method's. At (5.5, 12.5) it keeps moving "
        "in the pocket (clearance term dominant); at (20.1, 20.1), in the corner of the upper wall at "
        "y = 21 and the wall at x = 21, it comes to rest facing the corner with only turns on the spot "
        "admissible (trial 15 replayed)."),
    ("rooms_local_minima", "soa_dwa"): Explanation(
        "s2r_dynamic_unknown: 3 stuck",
        "Trials 18 and 29 replayed: crossing the centre room the robot gives way to pedestrian 0, which "
        "walks the room's diagonal from (15.0, 19.8), and drifts north-east past its key point (17, 18); "
        "heading for the next one, (17, 26), behind the room's upper wall, it ends against that wall east "
        "of the door, at (18.5-20, 20), the pocket where goal-only DWA stops. There it comes to rest "
        "facing the wall with only turns on the spot admissible (trial 29) or keeps moving along it "
        "(trial 18). A local minimum: the method's (no memory, no replanning)."),
    ("rooms_local_minima", "soa_dwa_plus"): Explanation(
        "s2r_dynamic_unknown: 2 collision",
        "Both with pedestrian 0 (trial 17 replayed). Its walk is synchronised to a robot driving the path "
        "at guidance.sync_speed, so until then it stands at its segment start (15.0, 19.8), beside the "
        "path at the centre room's upper door; soadwa's robot passes there as it sets off, and it walks "
        "into the robot's left side within a second, the robot braking. The constant-velocity prediction "
        "sees a standing pedestrian until it moves. A scenario artefact (a waiting pedestrian beside the "
        "path) meeting the method's limit; not the sensing or the collision check."),
}


def _cell(text: str) -> str:
    return str(text).replace("|", "/").replace("\n", " ")


def failure_rows(label: str, name: str, t: pd.DataFrame | None) -> tuple[list[str], list[str]]:
    """One experiment's part of :func:`why_trials_fail`: its rows of the table and its write-ups."""
    rows: list[str] = []
    writeups: list[str] = []
    if t is None or "success" not in t:
        return rows, writeups
    failed_all = t[~t["success"].astype(bool)]
    if not len(failed_all):
        return rows, writeups
    anchor = f"failures-{name.replace('_', '-')}"
    written = {a for a in dict.fromkeys(failed_all["algorithm"]) if (name, a) in FAILURE_EXPLANATIONS}
    sizes = t.groupby(["scenario", "algorithm"], sort=False).size()
    for (scenario, algorithm), failed in failed_all.groupby(["scenario", "algorithm"], sort=False):
        n = int(sizes[(scenario, algorithm)])
        causes = failed.apply(failure_cause, axis=1).value_counts()
        how = failed.apply(failure_mechanism, axis=1).value_counts()
        ev = failure_evidence(failed)
        link = f"[{algorithm}](#{anchor})" if algorithm in written else ""
        rows.append(f"| {label} | {scenario} / {algorithm} | {len(failed)} of {n} failed: "
                    + ", ".join(f"{v} {k}" for k, v in causes.items()) + " | "
                    + _cell("; ".join(f"{m} (x{v})" for m, v in how.items())) + f" | {_cell(ev)} | {link} |")
    if not written:
        return rows, writeups
    writeups += [f'<a id="{anchor}"></a>', "", f"#### {label}: {name}", ""]
    for algorithm in dict.fromkeys(failed_all["algorithm"]):
        entry = FAILURE_EXPLANATIONS.get((name, algorithm))
        if entry is None:
            continue
        now = failure_signature(failed_all[failed_all["algorithm"] == algorithm])
        stale = ("" if now == entry.written_for else
                 f" (*written for {entry.written_for}; this run: {now}: it may no longer be true, "
                 "check it against the trials*)")
        writeups.append(f"- **{algorithm}**{stale}: {entry.text}")
    writeups.append("")
    return rows, writeups


def why_trials_fail(trials_by_config: dict[str, pd.DataFrame], parts: dict | None = None) -> list[str]:
    """The report's "Why trials fail": one table, a row per failing (experiment, scenario,
    algorithm) group: its failed trials by cause (counts, from each trial's failure columns), how
    each failed (:func:`~soadwa_cli.analysis.failures.failure_mechanism`, counted), the evidence
    (:func:`~soadwa_cli.analysis.failures.failure_evidence`) and a link to the write-up below it:
    per algorithm what we found by replaying trials (:data:`FAILURE_EXPLANATIONS`), flagged when
    this run's failures (:func:`~soadwa_cli.analysis.failures.failure_signature`) are not those it
    was written for. Without an entry the mechanisms stand alone: every failing group gets its cause.
    `parts` (experiment -> :func:`failure_rows`) holds the parts already made."""
    lines = ["## Why trials fail", "",
             "One row per scenario and algorithm with failed trials. *Mechanism* follows from each failed "
             "trial's columns in `trials.csv` (`failure_reason`, `collision_with`, `robot_moving_at_contact`, "
             "`pedestrian_walking_for_s`, `dominant_term`, `failure_detail`, ...) by fixed rules "
             "(`failure_mechanism` in `soadwa_cli/analysis/failures.py`); *evidence* is read off the same columns. "
             "The dominant term of a stuck robot is the DWA term that most favoured the chosen velocity over the "
             "admissible one heading most directly at the local goal, over the last decisions "
             "(`goal-directed`: they were the same). Pedestrians that walk their lines (the linear model) never "
             "avoid the robot. A local minimum: the robot keeps moving without progress, and nothing takes it "
             "out, since the DWA has no memory and the global path is planned once. What we found by replaying "
             "trials is written up below the table, per experiment and algorithm; a text written for other "
             "failures than this run's says so.", "",
             "| experiment | group (scenario / algorithm) | trials | mechanism | evidence | write-up |",
             "|---|---|---|---|---|---|"]
    writeups: list[str] = []
    for label, name in EXPERIMENTS:
        t = trials_by_config.get(name)
        part = (parts or {}).get(name)
        if part is None:
            part = failure_rows(label, name, t)
        lines += part[0]
        writeups += part[1]
    if len(lines) == 6:  # nothing failed: no table
        return lines[:4]
    lines.append("")
    if writeups:
        lines += ["### What replaying trials found", ""] + writeups
    return lines
