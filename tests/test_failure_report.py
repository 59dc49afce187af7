"""The report's "Why trials fail" (analysis/failures.py, analysis/failure_report.py): each rule of failure_mechanism gives its
sentence from the failure columns alone, every failing group gets a cause (no "not looked into"),
and a hand-written explanation whose group now fails otherwise is flagged. Trials frames are built
by hand: fast, no episodes run."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from soadwa_cli.analysis.failure_report import FAILURE_EXPLANATIONS, Explanation, why_trials_fail
from soadwa_cli.analysis.failures import bearing_side, failure_evidence, failure_mechanism, failure_signature
from soadwa_cli.analysis.reproduction import EXPERIMENTS
from soadwa_cli.sim.failure import MOVING_SPEED


def ped(moving: bool, bearing: float, began: str = "set off", walked: float = 5.0, braking: bool = True,
        speed: float = 0.7, **extra) -> dict:
    return dict(outcome="collision", success=False, collision_with="pedestrian 1",
                robot_moving_at_contact=moving, braking_at_contact=braking,
                robot_speed_at_contact_mps=0.4 if moving else 0.0, pedestrian_bearing_deg=bearing,
                pedestrian_began=began, pedestrian_walking_for_s=walked, pedestrian_speed_mps=speed, **extra)


def stuck(moving_candidates, mean_speed: float, term: str = "clearance", blocked: bool = False,
          outcome: str = "stuck", goal=(9.0, 10.0)) -> dict:
    detail = "at (1.00, 2.00); local goal ... clearance 0.10 m (blocked)" if blocked else "at (1.00, 2.00)"
    return dict(outcome=outcome, success=False, failure_x=1.0, failure_y=2.0, local_goal_x=goal[0],
                local_goal_y=goal[1], local_goal_clearance_m=0.1 if blocked else 0.5, mean_speed_mps=mean_speed,
                turned_deg=300.0, dominant_term=term, moving_candidates=moving_candidates, failure_detail=detail)


@pytest.mark.parametrize("bearing, side", [(0.0, "ahead"), (45.0, "ahead"), (-45.0, "ahead"), (90.0, "the left side"),
                                           (-90.0, "the right side"), (134.0, "the left side"), (135.0, "behind"),
                                           (-180.0, "behind"), (None, ""), (float("nan"), "")])
def test_bearing_side(bearing, side):
    assert bearing_side(bearing) == side


def test_pedestrian_walks_into_the_stopped_robot():
    m = failure_mechanism(ped(False, 170.0, began="turned round", walked=3.0))
    assert m == "the robot had braked to a stop (no admissible velocity) and the pedestrian walked into it from behind"
    m = failure_mechanism(ped(False, -90.0, braking=False))
    assert m == "the robot stood (nearly) still and the pedestrian walked into it from its right"
    assert failure_mechanism(ped(False, 10.0)).endswith("walked into it from ahead")
    # a stopped robot and a standing pedestrian: the robot crept into it
    assert failure_mechanism(ped(False, 80.0, began="standing", walked=0.0, speed=0.0)).startswith(
        "the (nearly) stopped robot crept into a standing pedestrian on its left")


def test_moving_robot_and_a_pedestrian_that_had_just_set_off_or_turned_round():
    m = failure_mechanism(ped(True, 110.0, began="set off", walked=0.7))
    assert "had just set off" in m and "had seen it standing" in m and "on its left" in m and "braking too late" in m
    m = failure_mechanism(ped(True, 0.0, began="turned round", walked=0.2, braking=False))
    assert "had just turned round" in m and "walking the other way" in m and m.endswith("the moving robot ahead")
    # walking for 1 s or more: not "just", the bearing decides
    assert "just" not in failure_mechanism(ped(True, 100.0, began="set off", walked=1.0))


def test_moving_robot_by_bearing_and_a_standing_pedestrian():
    assert failure_mechanism(ped(True, -100.0)) == \
        "the pedestrian walked into the moving robot's right side, braking too late"
    assert failure_mechanism(ped(True, 60.0, braking=False)) == \
        "the pedestrian walked into the moving robot's left side"
    assert failure_mechanism(ped(True, 20.0)).startswith("the moving robot ran into the pedestrian ahead of it")
    assert failure_mechanism(ped(True, -160.0)).startswith("the pedestrian caught the moving robot up from behind")
    m = failure_mechanism(ped(True, 85.0, began="standing", walked=0.0, speed=0.0))
    assert m == "the moving robot drove into a standing pedestrian on its left, braking too late"
    # a reactive model's pedestrian has no walk plan: the bearing decides
    assert failure_mechanism(ped(True, 100.0, began="reactive", walked=None)).startswith("the pedestrian walked into")


def test_static_collision_names_the_obstacle():
    row = dict(outcome="collision", collision_with="static cell (12, 7), unknown obstacle",
               robot_moving_at_contact=True)
    assert failure_mechanism(row) == "the moving robot hit the unknown obstacle at cell (12, 7)"
    row = dict(outcome="collision", collision_with="static cell (3, 4), known obstacle", robot_moving_at_contact=False)
    assert failure_mechanism(row) == "the (nearly) stopped robot hit the known obstacle at cell (3, 4)"
    row = dict(outcome="collision", collision_with="map edge", robot_moving_at_contact="True")  # as read from CSV
    assert failure_mechanism(row) == "the moving robot hit the map edge"


def test_stuck_standstill_local_minimum_braking_and_where():
    m = failure_mechanism(stuck(0, 0.17, term="goal-directed"))
    assert m.startswith("stuck: came to rest with only turns on the spot admissible (a standstill)")
    assert m.endswith("its local goal free, farther than 1 m")
    m = failure_mechanism(stuck(120, MOVING_SPEED + 0.2))
    assert m.startswith("stuck: kept moving without progress (a local minimum)")
    m = failure_mechanism(stuck(np.nan, 0.0, term="braking", blocked=True, goal=(1.5, 2.5)))
    assert m == "stuck: nothing was admissible, it braked and stood; its local goal blocked, within 1 m"
    m = failure_mechanism(stuck(30, MOVING_SPEED / 2))
    assert "stood (nearly) still with moving velocities admissible" in m
    assert failure_mechanism(stuck(0, 0.0, outcome="timeout")).startswith("timed out: came to rest")
    # a failure of the global planner says its reason
    assert failure_mechanism(dict(outcome="no_path", failure_reason="global planner: no_path")) == \
        "no_path (global planner: no_path)"


def test_evidence_says_the_pedestrian_was_standing():
    rows = pd.DataFrame([ped(True, 80.0, began="standing", walked=0.0, speed=0.0),
                         ped(True, 90.0, began="standing", walked=0.0, speed=0.0),
                         ped(False, 170.0, began="turned round", walked=2.5)])
    ev = failure_evidence(rows)
    assert "had standing" not in ev
    assert "the pedestrian was standing x2, had turned round 2.5 s before x1, at bearing +80 to +170 deg" in ev


def _frame(rows: list[dict], scenario: str, algorithm: str, n: int) -> pd.DataFrame:
    ok = [dict(scenario=scenario, algorithm=algorithm, success=True, outcome="reached") for _ in range(n - len(rows))]
    return pd.DataFrame(ok + [dict(r, scenario=scenario, algorithm=algorithm) for r in rows])


def test_every_failing_group_gets_its_mechanism_and_none_is_not_looked_into():
    t = pd.concat([_frame([ped(False, 170.0), stuck(0, 0.1)], "s1_static_unknown", "some_new_algorithm", 5),
                   _frame([ped(True, -100.0)], "s1_static_unknown", "dwa", 4)])
    text = "\n".join(why_trials_fail({"table5_soa_dwa": t}))
    assert "not looked into" not in text
    line = next(ln for ln in text.splitlines() if "| s1_static_unknown / some_new_algorithm |" in ln)
    assert "| 2 of 5 failed: " in line
    assert ("| the robot had braked to a stop (no admissible velocity) and the pedestrian walked into it from "
            "behind (x1); stuck: came to rest with only turns on the spot admissible (a standstill)") in line
    assert "- **some_new_algorithm**" not in text  # no hand-written entry: the mechanisms stand alone
    assert "| the pedestrian walked into the moving robot's right side, braking too late (x1) |" in text


def test_signature_counts_failures_by_scenario_and_outcome():
    failed = pd.DataFrame([dict(scenario="s1", outcome="stuck")] * 4 + [dict(scenario="s1", outcome="collision")]
                          + [dict(scenario="s2", outcome="collision")] * 10)
    assert failure_signature(failed) == "s1: 1 collision + 4 stuck; s2: 10 collision"
    assert failure_signature(failed.iloc[:0]) == ""


def test_a_stale_explanation_is_flagged_and_a_current_one_is_not():
    entry = FAILURE_EXPLANATIONS[("table6_lab", "soa_dwa")]
    assert entry.written_for == "lab: 4 collision + 7 stuck"
    current = _frame([ped(False, 10.0)] * 4 + [stuck(11, 0.34, term="goal-directed")] * 7, "lab", "soa_dwa", 30)
    text = "\n".join(why_trials_fail({"table6_lab": current}))
    assert f"- **soa_dwa**: {entry.text}" in text and "(*written for" not in text
    changed = _frame([stuck(11, 0.34)] * 2, "lab", "soa_dwa", 30)
    text = "\n".join(why_trials_fail({"table6_lab": changed}))
    assert ("- **soa_dwa** (*written for lab: 4 collision + 7 stuck; this run: lab: 2 stuck: it may no longer be "
            "true, check it against the trials*): " + entry.text) in text


def test_explanations_name_existing_experiments_and_their_algorithms():
    from soadwa_cli.experiments.config import load_config

    names = {name for _, name in EXPERIMENTS}
    for (name, algorithm), entry in FAILURE_EXPLANATIONS.items():
        assert name in names, name
        assert isinstance(entry, Explanation) and entry.text and entry.written_for
        cfg = load_config(name)
        assert algorithm in cfg.algorithms, (name, algorithm)
        scenarios = {s.name for s in cfg.scenarios}
        for part in entry.written_for.split("; "):  # "scenario: k outcome + ..." of that experiment
            scenario, _, counts = part.partition(": ")
            assert scenario in scenarios and counts, (name, part)
        assert "not looked into" not in entry.text


def test_moving_robot_and_a_pedestrian_that_had_just_stopped():
    m = failure_mechanism(ped(True, 85.0, began="stopped", walked=0.7, speed=0.0))
    assert "had just stopped at the end of its walk" in m and "had it walking on" in m and "on its left" in m
    # stopped long before: a standing pedestrian
    assert failure_mechanism(ped(True, 85.0, began="stopped", walked=5.0, speed=0.0, braking=False)) == \
        "the moving robot drove into a standing pedestrian on its left"


def test_a_robot_that_drove_up_and_then_rested_is_not_kept_moving():
    row = {**stuck(3, 0.34), "final_speed_mps": 0.0}  # the mean includes its drive up to where it stopped
    assert failure_mechanism(row).startswith("stuck: moved without progress, then came to rest")
    row = {**stuck(3, 0.34), "final_speed_mps": 0.3}
    assert failure_mechanism(row).startswith("stuck: kept moving without progress")


def test_a_standing_reactive_pedestrian_is_standing():
    """A reactive model's pedestrian has no walk plan (``pedestrian_began`` is ``reactive``), but
    one at speed 0 at contact stood: a moving robot drove into a standing pedestrian, a stopped
    one crept into it (speed 0 is enough, whatever ``pedestrian_began`` says); at any speed above
    0 the bearing decides as for a walker."""
    m = failure_mechanism(ped(True, 85.0, began="reactive", walked=None, speed=0.0))
    assert m == "the moving robot drove into a standing pedestrian on its left, braking too late"
    m = failure_mechanism(ped(False, 10.0, began="reactive", walked=None, speed=0.0))
    assert m == "the (nearly) stopped robot crept into a standing pedestrian ahead"
    assert failure_mechanism(ped(True, 85.0, began="reactive", walked=None, speed=0.05)) == \
        "the pedestrian walked into the moving robot's left side, braking too late"


def test_a_braking_term_with_moving_candidates_is_not_nothing_admissible():
    """"nothing was admissible" needs both a braking dominant term and no candidate count (None:
    nothing was admissible at the last decision). With 12 moving candidates admissible at the
    last decision the robot, though it braked on most of the last decisions, stood with moving
    velocities admissible (or kept moving, by its mean speed)."""
    m = failure_mechanism(stuck(12, MOVING_SPEED / 2, term="braking"))
    assert m.startswith("stuck: stood (nearly) still with moving velocities admissible"), m
    m = failure_mechanism(stuck(12, MOVING_SPEED + 0.2, term="braking"))
    assert m.startswith("stuck: kept moving without progress (a local minimum)"), m
    assert failure_mechanism(stuck(None, 0.0, term="braking")).startswith("stuck: nothing was admissible")


@pytest.mark.parametrize("goal, near", [((1.5, 2.5), "within 1 m"),  # 0.71 m from (1, 2)
                                        ((2.0, 2.0), "within 1 m"),  # 1 m
                                        ((2.01, 2.0), "farther than 1 m"),  # 1.01 m
                                        ((2.5, 2.0), "farther than 1 m"),  # 1.5 m
                                        ((1.0, 3.9), "farther than 1 m")],  # 1.9 m
                         ids=["0.71m", "1m", "1.01m", "1.5m", "1.9m"])
def test_within_1_m_of_the_local_goal_is_1_m(goal, near):
    """The stuck sentence says the local goal was "within 1 m" of where the robot stopped (at
    (1, 2)) up to 1 m (inclusive) and "farther than 1 m" beyond it: 1.01, 1.5 and 1.9 m are
    farther."""
    m = failure_mechanism(stuck(0, 0.0, goal=goal))
    assert m.endswith(f"its local goal free, {near}"), m
