"""Tests for the summaries' Wilson intervals and outcome rates, and the report's collision
section: a known count's interval, two staged collisions (one with the robot at fault, one with
it stopped) counted right through summary.csv, summary.md and report.md."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from soadwa_cli.analysis.summary import RATE_METRICS, format_rate, summarise, summary_markdown

sys.path.insert(0, str(Path(__file__).parent))


def _wilson(k: int, n: int) -> tuple[float, float]:
    """The Wilson score interval written out again (Wilson 1927), independently of stats.py."""
    z = sps.norm.ppf(0.975)
    p = k / n
    centre = (k + z * z / 2) / (n + z * z)
    half = z * np.sqrt(n) / (n + z * z) * np.sqrt(p * (1 - p) + z * z / (4 * n))
    return centre - half, centre + half


def _rows(successes: int, n: int, **extra) -> list[dict]:
    return [dict(scenario="s", scenario_kind="dynamic_unknown", map="m", algorithm="soa_dwa", trial=i, seed=i,
                 success=i < successes, outcome="reached" if i < successes else "timeout", path_length_m=10.0 + i,
                 **extra) for i in range(n)]


def test_summary_rows_carry_the_wilson_interval_of_a_known_count():
    summary = summarise(pd.DataFrame(_rows(23, 30)))
    lo, hi = _wilson(23, 30)
    assert lo == pytest.approx(0.5907, abs=5e-4) and hi == pytest.approx(0.8820, abs=5e-4)
    assert (summary["success_rate"] == 23 / 30).all()
    np.testing.assert_allclose(summary["success_ci_low"], lo, rtol=1e-12)
    np.testing.assert_allclose(summary["success_ci_high"], hi, rtol=1e-12)
    assert format_rate(23, 30) == "23/30 (59-88 %)"
    md = summary_markdown(summary, "t")
    assert "| soa_dwa | 23/30 (59-88 %) |" in md
    # the article-layout table has only the article-layout metrics; the rates go to their own table
    table = md.split("## Outcomes")[0]
    assert "timeout" not in table and "jerk" not in table
    timeouts = summary[summary["metric"] == "timeout_rate"].iloc[0]
    assert timeouts["count"] == 7 and timeouts["n"] == 30 and timeouts["mean"] == pytest.approx(7 / 30)
    assert (timeouts["ci_low"], timeouts["ci_high"]) == pytest.approx(_wilson(7, 30))
    # all or none: the exact ends
    s = summarise(pd.DataFrame(_rows(5, 5)))
    assert s["success_ci_high"].iloc[0] == 1.0 and s["success_ci_low"].iloc[0] == pytest.approx(_wilson(5, 5)[0])


def test_global_only_groups_get_no_outcome_rates():
    rows = [dict(scenario="s", scenario_kind="random", map="m", algorithm="astar", trial=i, seed=i, success=True,
                 outcome="found", path_length_m=1.0) for i in range(3)]
    summary = summarise(pd.DataFrame(rows))
    assert not summary["metric"].isin(RATE_METRICS).any()
    assert "## Outcomes" not in summary_markdown(summary, "t")


def _staged_collisions():
    """Two real episodes: the robot driving at 1 m/s into a standing pedestrian (at fault), and a
    pedestrian walking into the robot standing still (not)."""
    from test_episode_kernel import FixedCommand

    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.local_planning.guidance import GoalGuidance
    from soadwa_cli.robot import RobotState
    from soadwa_cli.sim.episode import run_episode
    from soadwa_cli.sim.episode_record import SimulationConfig
    from soadwa_cli.sim.world import Pedestrian, World

    grid = GridMap(np.zeros((21, 21), bool))
    goal = np.array([15.0, 10.0])
    out = []
    for v, ped in ((1.0, Pedestrian((6.0, 10.0), (6.0, 12.0), 0.0)),
                   (0.0, Pedestrian((6.0, 10.0), (1.0, 10.0), 1.0, mode="once"))):
        world = World(grid, np.zeros_like(grid.occupancy), (ped,))
        ep = run_episode(world, RobotState(2.0, 10.0, 0.0), goal, GoalGuidance(np.array([2.0, 10.0]), goal),
                         FixedCommand(v), SimulationConfig(stuck_time_s=100.0), None, None)
        out.append(ep)
    return out


def test_two_staged_collisions_are_counted_with_their_fault(tmp_path):
    moving, stopped = _staged_collisions()
    assert moving.outcome.value == stopped.outcome.value == "collision"
    assert moving.failure["robot_moving_at_contact"] is True and stopped.failure["robot_moving_at_contact"] is False
    base = dict(scenario="s1", scenario_kind="dynamic_unknown", map="m", algorithm="soa_dwa")
    rows = [{**base, "trial": i, "seed": i, "success": False, "outcome": "collision", **ep.failure}
            for i, ep in enumerate((moving, stopped))]
    rows += [{**base, "trial": 2, "seed": 2, "success": True, "outcome": "reached", "collision_with": ""},
             {**base, "trial": 3, "seed": 3, "success": False, "outcome": "stuck", "collision_with": ""}]
    # through trials.csv, as `soadwa stats` and the report read it back (flags become text there)
    pd.DataFrame(rows).to_csv(tmp_path / "trials.csv", index=False)
    trials = pd.read_csv(tmp_path / "trials.csv")
    summary = summarise(trials).set_index("metric")
    expect = {"collision_rate": 2, "robot_at_fault_collision_rate": 1, "pedestrian_collision_rate": 2,
              "static_collision_rate": 0, "timeout_rate": 0, "stuck_rate": 1}
    for metric, count in expect.items():
        row = summary.loc[metric]
        assert row["count"] == count and row["n"] == 4, metric
        lo, hi = _wilson(count, 4)
        assert row["ci_low"] == pytest.approx(max(lo, 0.0), abs=1e-12) and row["ci_high"] == pytest.approx(hi)
    assert summary.loc["robot_at_fault_collision_rate", "mean_std"] == "1/4 (5-70 %)"
    md = summary_markdown(summarise(trials), "t")
    assert ("| s1 | soa_dwa | 2/4 (15-85 %) | 1/4 (5-70 %) | 2/4 (15-85 %) | 0/4 (0-49 %) | 0/4 (0-49 %) | "
            "1/4 (5-70 %) |") in md

    from soadwa_cli.analysis.collisions import collision_section

    text = "\n".join(collision_section({"table6_lab": trials}))
    assert ("Of 4 closed-loop trials, 2/4 (15-85 %) ended in a collision: 2 with a pedestrian and 0 with a static "
            "obstacle. In 1 of the 2 the robot was at fault") in text
    assert "in the other 1 it had (nearly) stopped" in text
    assert "| Table 6 | s1 | soa_dwa | 2/4 (15-85 %) | 2 | 0 | 1 |" in text
    assert collision_section({}) == []


def test_report_gives_success_counts_with_their_interval(tmp_path):
    from soadwa_cli.analysis.report import report_markdown
    from soadwa_cli.analysis.reproduction import Reproduction

    comparison = pd.DataFrame([dict(method="article", table=5, our_config="table5_soa_dwa", our_scenario="s1",
                                    our_algorithm="soa_dwa", metric="path_length_m", our_metric="path_length_m",
                                    our_mean=50.0, our_std=1.0, our_n=23, our_n_trials=30, our_success_rate=23 / 30,
                                    paper_mean=49.0, paper_std=np.nan, diff_pct=2.04)])
    claim_cols = ["claim", "statement", "metric", "paper_change_pct", "our_change_pct", "direction_holds",
                  "significant", "algorithm_success_rate", "baseline_success_rate", "weak", "note", "evidence",
                  "soadwa_our_algorithm", "soadwa_our_change_pct", "soadwa_direction_holds", "soadwa_significant"]
    claim = dict.fromkeys(claim_cols, None)
    claim.update(claim="c1", statement="shorter", metric="path_length_m", note="", evidence="", weak=False)
    trials = pd.DataFrame(_rows(23, 30))
    rep = Reproduction(tmp_path, {"table5_soa_dwa": tmp_path / "table5_soa_dwa"}, comparison,
                       pd.DataFrame([claim]), 1.0, (), {"table5_soa_dwa": trials})
    text = report_markdown(rep, 30, False, {})
    assert "| s1 | soa_dwa | path_length_m | 50.00 ± 1.00 m | 23/30 (59-88 %) | 49 m | +2.0 % |" in text
    assert "## Collisions" in text and "Of 30 closed-loop trials, 0/30 (0-11 %) ended in a collision. Counted" in text


def test_a_claims_success_is_its_worst_scenarios_count_with_the_interval():
    """SOA-DWA succeeds in 7 of 10 s1 trials and 4 of 10 s2 trials (test_claims' staging): the
    claim's success is s2's, "4/10 (17-69 %)", and the baselines' (all succeed) "10/10 (72-100 %)"."""
    from test_claims import _c17_frame, _evaluate

    out = _evaluate("c17", _c17_frame(45.0, 1.0, {"s1": [0, 1, 2], "s2": [0, 1, 2, 3, 4, 5]}))
    lo, hi = _wilson(4, 10)
    assert out["algorithm_success_rate"] == pytest.approx(0.4)
    assert out["algorithm_success"] == f"4/10 ({100 * lo:.0f}-{100 * hi:.0f} %)" == "4/10 (17-69 %)"
    assert out["baseline_success"] == "10/10 (72-100 %)"


def test_sweep_tables_give_the_interval_too():
    from soadwa_cli.analysis.sweeps import sweep_markdown

    summary = summarise(pd.DataFrame(_rows(23, 30)))
    summary.insert(0, "point", "p01")
    assert "| p01 | 23/30 (59-88 %) |" in sweep_markdown(summary, [], "t")
