"""The layer that turns trials into the article's verdicts, on small synthetic trial tables with
hand-computed answers: summaries never average failed trials, a claim's change has the right sign,
direction, significance and -100 % rule, c14 is about SOA-DWA alone, weak claims are marked, and
soadwa's rows answer for their article twins."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from soadwa_cli.analysis import paper
from soadwa_cli.analysis.claims import (claim_scope, compare_tables, evaluate_claim, evaluate_claims,
                                        method_view)
from soadwa_cli.analysis.summary import summarise
from soadwa_cli.analysis.stats import compute_stats

KINDS = {"s1_static_known": "static_known", "s2_static_known": "static_known",
         "s1_static_unknown": "static_unknown", "s2_static_unknown": "static_unknown",
         "s1_dynamic_unknown": "dynamic_unknown", "s2_dynamic_unknown": "dynamic_unknown"}


def trials_frame(values: dict, n: int = 10, success: dict | None = None, spread: float = 1.0) -> pd.DataFrame:
    """values[(scenario, algorithm)] = {metric: mean}; every trial adds a small deterministic offset
    (-spread .. +spread, mean 0) so that means are exact; success[(scenario, algorithm)] = list of
    failed trial indices (their metric values are set to 1e6, which no mean may ever include)."""
    rows = []
    offsets = np.linspace(-spread, spread, n)
    for (scen, alg), metrics in values.items():
        failed = set((success or {}).get((scen, alg), []))
        for i in range(n):
            row = {"scenario": scen, "scenario_kind": KINDS.get(scen, "static_known"), "map": scen.split("_")[0],
                   "algorithm": alg, "trial": i, "seed": 1000 + i, "success": i not in failed,
                   "outcome": "failed" if i in failed else "reached"}
            for m, v in metrics.items():
                row[m] = 1e6 if i in failed else v + (offsets[i] if v else 0.0)
            rows.append(row)
    return pd.DataFrame(rows)


def claim(cid: str):
    return next(c for c in paper.paper_claims().itertuples(index=False) if c.claim == cid)


def test_summary_leaves_failed_trials_out_and_counts_them():
    t = trials_frame({("s1_static_known", "dwa"): {"path_length_m": 40.0}}, n=10,
                     success={("s1_static_known", "dwa"): [2, 7]})
    s = summarise(t).set_index("metric").loc["path_length_m"]
    assert s["n"] == 8 and s["n_trials"] == 10 and s["n_failed"] == 2
    assert s["success_rate"] == pytest.approx(0.8)
    ok = t[t["success"]]["path_length_m"]
    assert s["mean"] == pytest.approx(ok.mean()) and s["mean"] < 100  # the 1e6 of failed trials never enter
    assert s["std"] == pytest.approx(ok.std(ddof=1))


def test_summary_success_rate_zero_when_nothing_succeeds():
    t = trials_frame({("s2_static_known", "dwa"): {"path_length_m": 40.0}}, n=4,
                     success={("s2_static_known", "dwa"): [0, 1, 2, 3]})
    s = summarise(t).set_index("metric").loc["path_length_m"]
    assert s["success_rate"] == 0 and s["n"] == 0 and np.isnan(s["mean"])


def _evaluate(cid, t, metric=None, config="table5_soa_dwa", method="article"):
    c = claim(cid)
    view = method_view(t, method)
    anova, pairwise = compute_stats(view)
    return evaluate_claim(c, metric or paper.METRIC_NAMES.get(c.metric, c.metric), view, pairwise, anova, 0.05, method)


def test_change_sign_and_direction_by_hand():
    # c13: SOA-DWA shorter than DWA among pedestrians in scenario2 (paper -3.9 %)
    t = trials_frame({("s2_dynamic_unknown", "soa_dwa"): {"path_length_m": 45.0},
                      ("s2_dynamic_unknown", "dwa"): {"path_length_m": 50.0}})
    out = _evaluate("c13", t)
    assert out["our_change_pct"] == pytest.approx(-10.0)  # 100 (45 - 50) / 50
    assert out["direction_holds"] is True and out["significant"] is True
    # the other way round the direction does not hold
    t2 = trials_frame({("s2_dynamic_unknown", "soa_dwa"): {"path_length_m": 55.0},
                       ("s2_dynamic_unknown", "dwa"): {"path_length_m": 50.0}})
    out2 = _evaluate("c13", t2)
    assert out2["our_change_pct"] == pytest.approx(10.0) and out2["direction_holds"] is False


def test_smoothness_is_an_improvement_in_turning():
    # c27: smoother than fusion [24] in scenario1 (+26 %): 100 (400 - 300) / 400 = +25 %
    t = trials_frame({("s1_comparison", "soa_dwa"): {"total_turning_angle_deg": 300.0},
                      ("s1_comparison", "fusion_keynode"): {"total_turning_angle_deg": 400.0}})
    out = _evaluate("c27", t, config="figure15_comparison")
    assert out["our_change_pct"] == pytest.approx(25.0) and out["direction_holds"] is True


def test_not_significant_when_the_difference_is_within_the_noise():
    t = trials_frame({("s2_dynamic_unknown", "soa_dwa"): {"path_length_m": 49.9},
                      ("s2_dynamic_unknown", "dwa"): {"path_length_m": 50.0}}, spread=5.0)
    out = _evaluate("c13", t)
    assert out["direction_holds"] is True and out["significant"] is False


def test_minus_100_rule_is_about_the_algorithm_alone():
    """c14: no non-smooth points for SOA-DWA in any scenario. DWA failing everywhere in scenario2
    must not drop scenario2 from the verdict."""
    values = {(s, a): {"nonsmooth_turning_points": v} for s in KINDS for a, v in (("soa_dwa", 0.0), ("dwa", 1.0))}
    failed = {(s, "dwa"): list(range(10)) for s in KINDS if s.startswith("s2")}
    out = _evaluate("c14", trials_frame(values, success=failed))
    assert out["direction_holds"] is True
    assert "no successful trials for dwa in s2_static_known" in out["note"]
    # one non-smooth point for SOA-DWA in a scenario where DWA never succeeds: the claim fails
    values[("s2_static_unknown", "soa_dwa")] = {"nonsmooth_turning_points": 1.0}
    out = _evaluate("c14", trials_frame(values, success=failed))
    assert out["direction_holds"] is False
    # the evidence: the mean, and how many successful trials keep any (offsets -1..1: trial 0 has 0)
    assert "s2_static_unknown: soa_dwa 1 point per trial, in 9 of 10 successful trials" in out["evidence"]
    assert "s1_static_known: soa_dwa 0 points per trial, in 0 of 10 successful trials" in out["evidence"]


def test_claims_resting_on_rare_successes_are_weak():
    t = trials_frame({("s2_dynamic_unknown", "soa_dwa"): {"path_length_m": 45.0},
                      ("s2_dynamic_unknown", "dwa"): {"path_length_m": 50.0}},
                     success={("s2_dynamic_unknown", "dwa"): [0, 1, 2, 3, 4, 5]})
    out = _evaluate("c13", t)
    assert out["baseline_success_rate"] == pytest.approx(0.4) and out["algorithm_success_rate"] == 1.0
    assert out["weak"] is True and "weak" in out["note"]
    # dwa's mean over its successful trials 6-9 only: 50 + mean(linspace(-1, 1, 10)[6:]) = 50.667
    assert out["evidence"] == "s2_dynamic_unknown: soa_dwa 45 m vs dwa 50.67 m (-11.2 %)"


def test_traditional_baselines_are_astar_and_dwa_where_they_run():
    c = claim("c15")  # static scenarios, shorter than the traditional algorithms
    t = trials_frame({("s1_static_known", "soa_dwa"): {"path_length_m": 40.0},
                      ("s1_static_known", "astar"): {"path_length_m": 50.0},
                      ("s1_static_known", "dwa"): {"path_length_m": 80.0},
                      ("s1_static_unknown", "soa_dwa"): {"path_length_m": 45.0},
                      ("s1_static_unknown", "dwa"): {"path_length_m": 60.0}})
    config, scenarios, baselines = claim_scope(c, t)
    assert scenarios == ["s1_static_known", "s1_static_unknown"] and baselines == ["astar", "dwa"]
    out = _evaluate("c15", t)
    # mean of -20 % (vs A*), -50 % (vs DWA) and -25 % (vs DWA, unknown): A* does not run there
    assert out["n_pairs"] == 3 and out["our_change_pct"] == pytest.approx((-20 - 50 - 25) / 3)


def test_soadwa_rows_answer_for_their_twins():
    t = trials_frame({("s2_dynamic_unknown", "soa_dwa"): {"path_length_m": 55.0},
                      ("s2_dynamic_unknown", "soa_dwa_plus"): {"path_length_m": 45.0},
                      ("s2_dynamic_unknown", "dwa"): {"path_length_m": 50.0}})
    article = method_view(t, "article")
    assert set(article["algorithm"]) == {"soa_dwa", "dwa"}
    plus = method_view(t, "soadwa")
    assert set(plus["algorithm"]) == {"soa_dwa", "dwa"}
    assert plus[plus["algorithm"] == "soa_dwa"]["path_length_m"].mean() == pytest.approx(45.0)
    claims = evaluate_claims({"table5_soa_dwa": t}).set_index("claim")
    assert claims.loc["c13", "direction_holds"] == False  # noqa: E712  (55 vs 50)
    assert claims.loc["c13", "soadwa_direction_holds"] == True  # noqa: E712  (45 vs 50)
    assert claims.loc["c13", "soadwa_our_algorithm"] == "soa_dwa_plus"
    assert claims.loc["c13", "our_change_pct"] == pytest.approx(10.0)
    assert claims.loc["c13", "soadwa_our_change_pct"] == pytest.approx(-10.0)


def test_c31_is_read_on_travel_time_and_on_planning_time():
    t = trials_frame({(s, a): {"travel_time_s": tt, "planning_time_s": pt}
                      for s in ("s1_dynamic_unknown", "s2_dynamic_unknown")
                      for a, tt, pt in (("dwa_dynamic_term", 50.0, 0.2), ("dwa_baseline", 48.0, 0.3))})
    claims = evaluate_claims({"table4_ablation_dwa": t}).set_index("claim")
    assert claims.loc["c31", "our_metric"] == "travel_time_s"
    assert claims.loc["c31", "our_change_pct"] == pytest.approx(100 * 2 / 48)
    assert claims.loc["c31", "direction_holds"] == False  # noqa: E712
    assert claims.loc["c31-planning", "our_metric"] == "planning_time_s"
    assert claims.loc["c31-planning", "direction_holds"] == True  # noqa: E712
    assert list(claims.index[:3]) == ["c01", "c02", "c03"]
    assert [c for c in claims.index if not c.startswith("c31-")] == list(paper.paper_claims()["claim"])


@pytest.mark.parametrize("planning, holds", [(0.28, None), (0.36, None), (0.2, True), (0.4, False)])
def test_planning_time_changes_within_the_load_band_are_ties(planning, holds):
    """c31-planning: -6.7 % and +20 % are ties (|change| < 25 %); -33 % holds, +33 % does not."""
    t = trials_frame({(s, a): {"travel_time_s": 50.0, "planning_time_s": pt}
                      for s in ("s1_dynamic_unknown", "s2_dynamic_unknown")
                      for a, pt in (("dwa_dynamic_term", planning), ("dwa_baseline", 0.3))}, spread=0.001)
    row = evaluate_claims({"table4_ablation_dwa": t}).set_index("claim").loc["c31-planning"]
    assert row["our_change_pct"] == pytest.approx(100 * (planning - 0.3) / 0.3)
    assert row["direction_holds"] == holds
    assert ("tie: every scenario's CPU-time change" in row["note"]) == (holds is None)
    if holds is None:
        assert row["significant"] is None  # a tie's test is not reported either: load moves it too


def test_comparison_rows_for_both_methods_with_success_rates():
    t = trials_frame({("s1_static_known", a): {"path_length_m": v, "turning_points": 3.0,
                                               "nonsmooth_turning_points": 0.0, "total_turning_angle_deg": 100.0}
                      for a, v in (("astar", 58.0), ("dwa", 60.0), ("soa_dwa", 50.0), ("soa_dwa_plus", 45.0))},
                     success={("s1_static_known", "dwa"): [0, 1, 2]})
    cmp_ = compare_tables({"table5_soa_dwa": t})
    cell = cmp_[(cmp_["table"] == 5) & (cmp_["scenario_type"] == "static_known") & (cmp_["scenario"] == "scenario1")
                & (cmp_["metric"] == "path_length_m")]
    by = cell.set_index(["method", "our_algorithm"])
    assert by.loc[("article", "soa_dwa"), "our_mean"] == pytest.approx(50.0)
    assert by.loc[("soadwa", "soa_dwa_plus"), "our_mean"] == pytest.approx(45.0)
    assert by.loc[("article", "dwa"), "our_success_rate"] == pytest.approx(0.7)
    assert ("soadwa", "dwa_plus") not in by.index  # no twin, no soadwa row
    paper_mean = by.loc[("article", "soa_dwa"), "paper_mean"]
    assert by.loc[("article", "soa_dwa"), "diff_pct"] == pytest.approx(100 * (50.0 - paper_mean) / paper_mean)


def _noisy_trials(algorithms, rng, n: int = 5) -> pd.DataFrame:
    """Trials of every kind of scenario with random metric values (some algorithms differ, some
    do not) and a few failures, so that p-values are neither all small nor all large."""
    rows = []
    for scen, kind in KINDS.items():
        for k, alg in enumerate(algorithms):
            for i in range(n):
                ok = rng.random() > 0.1
                row = {"scenario": scen, "scenario_kind": kind, "map": scen.split("_")[0], "algorithm": alg,
                       "trial": i, "seed": 1000 + i, "success": ok, "outcome": "reached" if ok else "collision"}
                for j, m in enumerate(("path_length_m", "total_turning_angle_deg", "planning_time_s",
                                       "travel_time_s")):
                    row[m] = 10.0 + j + 2.0 * (k % 3) + rng.normal(0, 0.5)
                rows.append(row)
    return pd.DataFrame(rows)


def test_claims_from_the_reproductions_statistics_equal_those_from_scratch(tmp_path):
    """reproduce writes each experiment's statistics once and hands them to the claims; the claims
    and the table cells made from them are those computed from the trials alone."""
    from soadwa_cli.analysis.reproduce import experiment_statistics

    rng = np.random.default_rng(5)
    runs = {"table5_soa_dwa": (["dwa", "soa_dwa", "soa_dwa_plus", "dwa_plus"], "soa_dwa"),
            "table4_ablation_dwa": (["dwa_baseline", "dwa_dynamic_term", "soa_dwa"], "soa_dwa")}
    trials_by, references, views = {}, {}, {}
    for name, (algorithms, ref) in runs.items():
        folder = tmp_path / name
        folder.mkdir()
        _noisy_trials(algorithms, rng).to_csv(folder / "trials.csv", index=False)
        views[name] = experiment_statistics(folder, ref, 0.05)
        trials_by[name] = pd.read_csv(folder / "trials.csv")
        references[name] = ref
        written = pd.read_csv(folder / "stats_pairwise.csv")
        assert len(written) and (written["p_welch_holm"] < 0.05).any() and (written["p_welch_holm"] > 0.05).any()
    assert set(views["table5_soa_dwa"]) == {"article", "soadwa"} and set(views["table4_ablation_dwa"]) == {"article"}
    # the run without soadwa's rows takes the written statistics as they are
    written = pd.read_csv(tmp_path / "table4_ablation_dwa" / "stats_pairwise.csv")
    reused_p = views["table4_ablation_dwa"]["article"].pairwise
    assert np.array_equal(written["p_welch_holm"].to_numpy(), reused_p["p_welch_holm"].to_numpy(), equal_nan=True)

    for name, by_method in views.items():  # each view's statistics are its own (Holm over the view's table)
        for method, view in by_method.items():
            anova, pairwise = compute_stats(method_view(trials_by[name], method), reference="soa_dwa")
            pd.testing.assert_frame_equal(view.pairwise, pairwise, check_exact=True)
            pd.testing.assert_frame_equal(view.anova, anova, check_exact=True)
    scratch = evaluate_claims(trials_by, 0.05, references)
    reused = evaluate_claims(trials_by, 0.05, references, views)
    pd.testing.assert_frame_equal(reused, scratch, check_exact=True)
    assert scratch["significant"].isin([True]).any() and scratch["significant"].isin([False]).any()
    assert scratch["soadwa_direction_holds"].notna().any()
    pd.testing.assert_frame_equal(compare_tables(trials_by, views), compare_tables(trials_by), check_exact=True)


def _c17_frame(s2_soa: float, s2_spread: float, soa_failed: dict) -> pd.DataFrame:
    """c17 covers both dynamic scenarios (SOA-DWA against DWA on path length)."""
    one = trials_frame({("s1_dynamic_unknown", "soa_dwa"): {"path_length_m": 45.0},
                        ("s1_dynamic_unknown", "dwa"): {"path_length_m": 50.0}},
                       success={("s1_dynamic_unknown", "soa_dwa"): soa_failed.get("s1", [])})
    two = trials_frame({("s2_dynamic_unknown", "soa_dwa"): {"path_length_m": s2_soa},
                        ("s2_dynamic_unknown", "dwa"): {"path_length_m": 50.0}}, spread=s2_spread,
                       success={("s2_dynamic_unknown", "soa_dwa"): soa_failed.get("s2", [])})
    return pd.concat([one, two], ignore_index=True)


def test_a_claim_is_significant_only_when_every_pair_is():
    """c17 over two scenarios: clearly shorter in s1 (p << 0.05), within the noise in s2: the
    direction holds (mean change below 0) but the claim is not significant."""
    out = _evaluate("c17", _c17_frame(49.9, 5.0, {}))
    assert out["n_pairs"] == 2 and out["direction_holds"] is True
    assert out["significant"] is False
    both = _evaluate("c17", _c17_frame(45.0, 1.0, {}))
    assert both["significant"] is True


def test_a_claims_success_rate_is_its_worst_scenarios_and_half_is_not_weak():
    """SOA-DWA succeeds in 7 of 10 s1 trials and 4 of 10 s2 trials: the claim rests on 40 %, the
    worst scenario (not the pooled 55 %), so it is weak; at exactly 5 of 10 it is not (weak means
    under half)."""
    out = _evaluate("c17", _c17_frame(45.0, 1.0, {"s1": [0, 1, 2], "s2": [0, 1, 2, 3, 4, 5]}))
    assert out["algorithm_success_rate"] == pytest.approx(0.4) and out["weak"] is True
    half = _evaluate("c17", _c17_frame(45.0, 1.0, {"s1": [0, 1, 2], "s2": [0, 1, 2, 3, 4]}))
    assert half["algorithm_success_rate"] == pytest.approx(0.5) and half["weak"] is False


def test_the_tie_rule_is_applied_scenario_by_scenario():
    """c31-planning over two scenarios: +10 % (a tie) and +30 % (outside the band). The claim is
    decided on the +30 % scenario alone (does not hold), though the mean change is +20 %."""
    t = trials_frame({("s1_dynamic_unknown", "dwa_dynamic_term"): {"travel_time_s": 50.0, "planning_time_s": 0.33},
                      ("s1_dynamic_unknown", "dwa_baseline"): {"travel_time_s": 50.0, "planning_time_s": 0.3},
                      ("s2_dynamic_unknown", "dwa_dynamic_term"): {"travel_time_s": 50.0, "planning_time_s": 0.39},
                      ("s2_dynamic_unknown", "dwa_baseline"): {"travel_time_s": 50.0, "planning_time_s": 0.3}},
                     spread=0.001)
    row = evaluate_claims({"table4_ablation_dwa": t}).set_index("claim").loc["c31-planning"]
    assert row["our_change_pct"] == pytest.approx(20.0)
    assert row["direction_holds"] == False  # noqa: E712
    assert "decided on the 1 of 2 scenarios outside the ±25 % tie band (mean +30.0 %)" in row["note"]
    assert "tie: every scenario" not in row["note"]


def test_a_near_zero_baseline_gives_an_absolute_difference_not_a_percentage():
    """Against dwa's 0.2 m (under the 0.5 m floor) the pair's change is +1.8 m, not +900 %."""
    t = trials_frame({("s2_dynamic_unknown", "soa_dwa"): {"path_length_m": 2.0},
                      ("s2_dynamic_unknown", "dwa"): {"path_length_m": 0.2}}, spread=0.01)
    out = _evaluate("c13", t)
    assert np.isnan(out["our_change_pct"])
    assert out["our_difference"] == pytest.approx(1.8)
    assert out["near_zero_baselines"] == "s2_dynamic_unknown: dwa 0.2 m"
    assert "(+1.8 m; baseline near zero)" in out["evidence"]
    assert out["direction_holds"] is False  # read on the sign of the absolute difference
