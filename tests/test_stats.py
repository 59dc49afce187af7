"""Tests for soadwa_cli.analysis.stats, stat_tests and stats_terminal: values against direct scipy
calls and hand formulas, Holm adjustment, failed-trial handling, degenerate cases and file output."""

from __future__ import annotations

import io
import math
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rich.console import Console
from rich.table import Table
from scipy import stats as sps

from soadwa_cli.errors import InputError
from soadwa_cli.analysis.stat_tests import holm_adjust
from soadwa_cli.analysis.stats import (
    ANOVA_COLUMNS,
    DEFAULT_METRICS,
    PAIRWISE_COLUMNS,
    anova_table,
    compute_stats,
    pairwise_table,
    select_metrics,
    write_stats,
)
from soadwa_cli.analysis.stats_terminal import stats_rich_table

ALGS = ("improved_astar", "dwa", "soa_dwa")
GROUPS = (("static", "map1"), ("dynamic", "map2"))
N_TRIALS = 20
FAILED_DWA = (3, 7)  # dwa fails these trials in the first group


def make_trials(seed: int = 12345) -> pd.DataFrame:
    """Three algorithms, two groups, 20 paired trials with known mean differences."""
    rng = np.random.default_rng(seed)
    length_mean = {"improved_astar": 30.0, "dwa": 33.0, "soa_dwa": 28.0}
    time_mean = {"improved_astar": 0.50, "dwa": 0.20, "soa_dwa": 0.25}
    turns_mean = {"improved_astar": 9.0, "dwa": 14.0, "soa_dwa": 6.0}
    rows = []
    for gi, (scenario, map_name) in enumerate(GROUPS):
        shared = rng.normal(0.0, 1.5, N_TRIALS)  # per-trial perturbation seen by all algorithms
        for alg in ALGS:
            for t in range(N_TRIALS):
                failed = gi == 0 and alg == "dwa" and t in FAILED_DWA
                turns = int(max(0, round(turns_mean[alg] + rng.normal(0, 2))))
                rows.append(
                    {
                        "scenario": scenario,
                        "map": map_name,
                        "algorithm": alg,
                        "trial": t,
                        "seed": 1000 + 17 * t + gi,
                        "success": not failed,
                        "outcome": "collision" if failed else "goal",
                        "path_points": int(100 + 3 * shared[t] + rng.integers(-5, 6) + 10 * gi),
                        "turning_points": turns,
                        "nonsmooth_turning_points": max(0, turns - int(rng.integers(0, 4))),
                        "total_turning_angle_deg": turns * 25.0 + rng.normal(0, 10),
                        # a failed trial gets an absurd value that must never leak into stats
                        "path_length_m": 1e6
                        if failed
                        else length_mean[alg] + shared[t] + rng.normal(0, 0.8) + 5 * gi,
                        "planning_time_s": time_mean[alg] * rng.lognormal(0, 0.2),
                    }
                )
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def trials() -> pd.DataFrame:
    return make_trials()


@pytest.fixture(scope="module")
def computed(trials):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return compute_stats(trials)


def ok_values(trials, scenario, map_name, alg, metric):
    sel = (
        (trials.scenario == scenario)
        & (trials["map"] == map_name)
        & (trials.algorithm == alg)
        & trials.success.astype(bool)
    )
    return trials.loc[sel].sort_values("trial")


def row_of(table, **keys):
    sel = np.ones(len(table), dtype=bool)
    for k, v in keys.items():
        sel &= (table[k] == v).to_numpy()
    assert sel.sum() == 1, keys
    return table[sel].iloc[0]


# --------------------------------------------------------------------------- metrics / columns


def test_select_metrics_defaults_and_extra(trials):
    assert select_metrics(trials) == list(DEFAULT_METRICS)
    partial = trials.drop(columns=["path_points", "planning_time_s"]).assign(steps=1)
    assert select_metrics(partial) == [
        "turning_points",
        "nonsmooth_turning_points",
        "total_turning_angle_deg",
        "path_length_m",
    ]
    assert select_metrics(partial, ["steps"])[-1] == "steps"
    with pytest.raises(InputError):
        select_metrics(partial, ["travel_time_s"])


def test_column_lists(computed):
    anova, pairwise = computed
    assert list(anova.columns) == ANOVA_COLUMNS
    assert list(pairwise.columns) == PAIRWISE_COLUMNS
    assert list(pairwise.columns[:5]) == ["scenario", "map", "metric", "reference", "algorithm"]
    assert len(anova) == len(GROUPS) * len(DEFAULT_METRICS)
    assert len(pairwise) == len(GROUPS) * len(DEFAULT_METRICS) * 2
    assert set(pairwise.reference) == {"soa_dwa"}


# --------------------------------------------------------------------------- values vs scipy


@pytest.mark.parametrize("group", GROUPS)
@pytest.mark.parametrize("metric", ["path_length_m", "planning_time_s", "turning_points"])
def test_anova_matches_scipy(trials, computed, group, metric):
    anova, _ = computed
    scenario, map_name = group
    samples = [ok_values(trials, scenario, map_name, a, metric)[metric].to_numpy() for a in ALGS]
    F, p = sps.f_oneway(*samples)
    H, pk = sps.kruskal(*samples)
    row = row_of(anova, scenario=scenario, map=map_name, metric=metric)
    assert row.anova_F == pytest.approx(F, rel=1e-12)
    assert row.anova_p == pytest.approx(p, rel=1e-9, abs=1e-300)
    assert row.kruskal_H == pytest.approx(H, rel=1e-12)
    assert row.kruskal_p == pytest.approx(pk, rel=1e-9, abs=1e-300)
    assert row.k == 3
    assert row.significant == bool(p < 0.05)


def test_known_differences_detected(computed):
    anova, pairwise = computed
    r = row_of(anova, scenario="static", map="map1", metric="path_length_m")
    assert r.significant and r.anova_p < 1e-6
    r = row_of(pairwise, scenario="static", map="map1", metric="path_length_m", algorithm="dwa")
    assert r.significant and r.mean_ref < r.mean_other and r.hedges_g < 0 and r.d_z < 0


@pytest.mark.parametrize("group", GROUPS)
@pytest.mark.parametrize("other", ["dwa", "improved_astar"])
@pytest.mark.parametrize("metric", ["path_length_m", "total_turning_angle_deg"])
def test_pairwise_matches_scipy(trials, computed, group, other, metric):
    _, pairwise = computed
    scenario, map_name = group
    ref_rows = ok_values(trials, scenario, map_name, "soa_dwa", metric)
    oth_rows = ok_values(trials, scenario, map_name, other, metric)
    a, b = ref_rows[metric].to_numpy(), oth_rows[metric].to_numpy()
    both = ref_rows.merge(oth_rows, on=["trial", "seed"], suffixes=("_r", "_o")).sort_values("trial")
    pa, pb = both[f"{metric}_r"].to_numpy(), both[f"{metric}_o"].to_numpy()

    row = row_of(pairwise, scenario=scenario, map=map_name, metric=metric, algorithm=other)
    welch = sps.ttest_ind(a, b, equal_var=False)
    paired = sps.ttest_rel(pa, pb)
    mwu = sps.mannwhitneyu(a, b, alternative="two-sided")
    wil = sps.wilcoxon(pa, pb)
    assert row.welch_t == pytest.approx(welch.statistic, rel=1e-12)
    assert row.p_welch == pytest.approx(welch.pvalue, rel=1e-9, abs=1e-300)
    assert row.paired_t == pytest.approx(paired.statistic, rel=1e-12)
    assert row.p_paired == pytest.approx(paired.pvalue, rel=1e-9, abs=1e-300)
    assert row.mannwhitney_U == pytest.approx(mwu.statistic)
    assert row.p_mannwhitney == pytest.approx(mwu.pvalue, rel=1e-9, abs=1e-300)
    assert row.wilcoxon_W == pytest.approx(wil.statistic)
    assert row.p_wilcoxon == pytest.approx(wil.pvalue, rel=1e-9, abs=1e-300)
    assert row.n_ref == len(a) and row.n_other == len(b) and row.n_paired == len(pa)
    assert row.mean_ref == pytest.approx(np.mean(a)) and row.std_other == pytest.approx(np.std(b, ddof=1))


def test_effect_sizes_by_hand(trials, computed):
    _, pairwise = computed
    metric = "path_length_m"
    ref_rows = ok_values(trials, "static", "map1", "soa_dwa", metric)
    oth_rows = ok_values(trials, "static", "map1", "dwa", metric)
    a = [float(x) for x in ref_rows[metric]]
    b = [float(x) for x in oth_rows[metric]]
    n1, n2 = len(a), len(b)
    m1, m2 = sum(a) / n1, sum(b) / n2
    v1 = sum((x - m1) ** 2 for x in a) / (n1 - 1)
    v2 = sum((x - m2) ** 2 for x in b) / (n2 - 1)
    sp = math.sqrt(((n1 - 1) * v1 + (n2 - 1) * v2) / (n1 + n2 - 2))
    j = 1 - 3 / (4 * (n1 + n2) - 9)
    g = j * (m1 - m2) / sp

    other_by_trial = dict(zip(oth_rows.trial, oth_rows[metric]))
    d = [float(v) - float(other_by_trial[t]) for t, v in zip(ref_rows.trial, ref_rows[metric]) if t in other_by_trial]
    md = sum(d) / len(d)
    sd = math.sqrt(sum((x - md) ** 2 for x in d) / (len(d) - 1))
    dz = md / sd

    row = row_of(pairwise, scenario="static", map="map1", metric=metric, algorithm="dwa")
    assert row.hedges_g == pytest.approx(g, rel=1e-10)
    assert row.d_z == pytest.approx(dz, rel=1e-10)
    assert len(d) == N_TRIALS - len(FAILED_DWA)


# --------------------------------------------------------------------------- Holm


def test_holm_hand_example():
    # sorted: 0.005*4=0.02, 0.01*3=0.03, 0.03*2=0.06, 0.04*1=0.04 -> running max 0.06
    np.testing.assert_allclose(holm_adjust([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])


def test_holm_nan_left_out_and_capped():
    out = holm_adjust([0.01, np.nan, 0.04, 0.03, 0.005, np.nan])
    np.testing.assert_allclose(out[[0, 2, 3, 4]], [0.03, 0.06, 0.06, 0.02])
    assert np.isnan(out[1]) and np.isnan(out[5])
    np.testing.assert_allclose(holm_adjust([0.6, 0.5, 0.9]), [1.0, 1.0, 1.0])
    assert holm_adjust([]).size == 0
    assert np.isnan(holm_adjust([np.nan, np.nan])).all()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.floats(0, 1), st.just(float("nan"))), max_size=15))
def test_holm_properties(ps):
    p = np.array(ps, dtype=float)
    adj = holm_adjust(p)
    fin = np.isfinite(p)
    assert np.array_equal(np.isnan(adj), ~fin)
    assert np.all(adj[fin] >= p[fin] - 1e-15) and np.all(adj[fin] <= 1.0)
    order = np.argsort(p[fin], kind="mergesort")
    assert np.all(np.diff(adj[fin][order]) >= -1e-15)


def test_holm_family_is_whole_table(computed):
    _, pairwise = computed
    for raw in ("p_welch", "p_paired", "p_mannwhitney", "p_wilcoxon"):
        np.testing.assert_allclose(
            pairwise[f"{raw}_holm"].to_numpy(), holm_adjust(pairwise[raw].to_numpy()), equal_nan=True
        )
    assert (pairwise.significant == (pairwise.p_welch_holm < 0.05)).all()


# --------------------------------------------------------------------------- failed trials


def test_failed_trials_excluded_and_counted(trials, computed):
    anova, pairwise = computed
    row = row_of(pairwise, scenario="static", map="map1", metric="path_length_m", algorithm="dwa")
    assert row.n_failed_ref == 0 and row.n_failed_other == len(FAILED_DWA)
    assert row.n_ref == N_TRIALS and row.n_other == N_TRIALS - len(FAILED_DWA)
    assert row.n_paired == N_TRIALS - len(FAILED_DWA)
    assert row.mean_other < 100  # the 1e6 of failed trials is not in
    a = row_of(anova, scenario="static", map="map1", metric="path_length_m")
    assert a.n_failed_excluded == len(FAILED_DWA)
    assert a.n_total == 3 * N_TRIALS - len(FAILED_DWA)
    b = row_of(anova, scenario="dynamic", map="map2", metric="path_length_m")
    assert b.n_failed_excluded == 0 and b.n_total == 3 * N_TRIALS


def test_success_read_as_strings(trials):
    as_text = trials.assign(success=trials.success.map({True: "True", False: "False"}))
    pd.testing.assert_frame_equal(pairwise_table(as_text), pairwise_table(trials))
    with pytest.raises(InputError):
        pairwise_table(trials.assign(success="maybe"))


# --------------------------------------------------------------------------- reference choice


def test_reference_defaults_and_skip(trials):
    no_soa = trials[trials.algorithm != "soa_dwa"]
    assert set(pairwise_table(no_soa).reference) == {"improved_astar"}
    only_two = trials[trials.algorithm.isin(["soa_dwa", "dwa"])].replace({"soa_dwa": "x_alg"})
    assert set(pairwise_table(only_two).reference) == {"x_alg"}  # last algorithm in frame order
    # a given reference missing from one group skips that group only
    mixed = trials[~((trials.scenario == "dynamic") & (trials.algorithm == "dwa"))]
    tab = pairwise_table(mixed, metrics=["path_length_m"], reference="dwa")
    assert set(tab.scenario) == {"static"} and set(tab.algorithm) == {"improved_astar", "soa_dwa"}
    assert pairwise_table(trials, reference="nope").empty


# --------------------------------------------------------------------------- degenerate cases


def small_frame(ref_vals, other_vals, ref_success=None, other_success=None, metric="path_length_m"):
    rows = []
    for alg, vals, succ in (("soa_dwa", ref_vals, ref_success), ("dwa", other_vals, other_success)):
        for t, v in enumerate(vals):
            ok = True if succ is None else succ[t]
            rows.append(
                dict(scenario="s", map="m", algorithm=alg, trial=t, seed=t + 1, success=ok,
                     outcome="goal" if ok else "timeout", **{metric: v})
            )
    return pd.DataFrame(rows)


def quiet_stats(frame, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any escaping warning fails the test
        return compute_stats(frame, **kw)


NUMERIC = ["welch_t", "p_welch", "paired_t", "p_paired", "mannwhitney_U", "p_mannwhitney",
           "wilcoxon_W", "p_wilcoxon", "hedges_g", "d_z", "p_welch_holm"]


def test_n_less_than_two():
    frame = small_frame([1.0, 2.0, 3.0, 4.0], [2.0, 3.0, 5.0, 4.5], ref_success=[True, False, False, False])
    anova, pw = quiet_stats(frame)
    row = pw.iloc[0]
    assert row.n_ref == 1 and row.n_failed_ref == 3
    assert all(np.isnan(row[c]) for c in NUMERIC)
    assert "n < 2 for soa_dwa" in row.note
    assert not row.significant
    a = anova.iloc[0]
    assert "n < 2 for soa_dwa" in a.note  # ANOVA still defined with 5 values in 2 groups
    assert np.isfinite(a.anova_p)


def test_zero_variance_both_groups():
    _, pw = quiet_stats(small_frame([2.0] * 6, [3.0] * 6))
    row = pw.iloc[0]
    for c in ("welch_t", "p_welch", "hedges_g", "paired_t", "p_paired", "d_z"):
        assert np.isnan(row[c]), c
    assert "zero variance in both groups" in row.note
    assert "zero variance of paired differences" in row.note
    assert np.isfinite(row.p_mannwhitney)  # perfect separation is still a valid rank test


def test_identical_samples():
    anova, pw = quiet_stats(small_frame([5.0] * 6, [5.0] * 6))
    row = pw.iloc[0]
    assert all(np.isnan(row[c]) for c in NUMERIC)
    assert "identical samples" in row.note and "paired differences all zero" in row.note
    a = anova.iloc[0]
    assert np.isnan(a.anova_F) and np.isnan(a.anova_p) and np.isnan(a.kruskal_p)
    assert "identical samples" in a.note and not a.significant


def test_no_paired_trials():
    even = [t % 2 == 0 for t in range(8)]
    odd = [not x for x in even]
    vals_a = [1.0, 2.5, 1.7, 3.1, 2.2, 2.9, 1.1, 2.0]
    vals_b = [3.0, 4.1, 3.3, 5.0, 4.4, 3.9, 4.6, 3.2]
    _, pw = quiet_stats(small_frame(vals_a, vals_b, ref_success=even, other_success=odd))
    row = pw.iloc[0]
    assert row.n_paired == 0 and row.n_ref == 4 and row.n_other == 4
    for c in ("paired_t", "p_paired", "wilcoxon_W", "p_wilcoxon", "d_z", "p_paired_holm"):
        assert np.isnan(row[c]), c
    assert np.isfinite(row.p_welch) and np.isfinite(row.hedges_g)
    assert "no paired trials" in row.note


def test_metric_all_nan():
    frame = small_frame([1.0, 2.0, 3.0], [2.0, 3.0, 4.0]).assign(planning_time_s=np.nan)
    anova, pw = quiet_stats(frame)
    row = pw[pw.metric == "planning_time_s"].iloc[0]
    assert all(np.isnan(row[c]) for c in NUMERIC)
    assert "metric all NaN for soa_dwa" in row.note and "n < 2 for dwa" in row.note
    a = anova[anova.metric == "planning_time_s"].iloc[0]
    assert a.k == 0 and a.n_total == 0 and np.isnan(a.anova_p)
    assert "no data" in a.note
    # the other metric is unaffected
    assert np.isfinite(pw[pw.metric == "path_length_m"].iloc[0].p_welch)


def test_single_algorithm_group():
    frame = small_frame([1.0, 2.0, 3.0], [])
    anova, pw = quiet_stats(frame)
    assert pw.empty and list(pw.columns) == PAIRWISE_COLUMNS
    assert "fewer than 2 algorithms" in anova.iloc[0].note and np.isnan(anova.iloc[0].anova_p)


def test_missing_column_raises(trials):
    with pytest.raises(InputError, match="outcome"):
        compute_stats(trials.drop(columns=["outcome"]))


# --------------------------------------------------------------------------- files and terminal


def test_write_stats_files_next_to_trials(tmp_path, trials):
    run = tmp_path / "run1"
    run.mkdir()
    trials.to_csv(run / "trials.csv", index=False)
    anova_path, pairwise_path = write_stats(run)
    assert anova_path == run / "stats_anova.csv" and pairwise_path == run / "stats_pairwise.csv"
    anova = pd.read_csv(anova_path)
    pairwise = pd.read_csv(pairwise_path)
    exp_anova, exp_pw = compute_stats(trials)
    assert list(anova.columns) == ANOVA_COLUMNS and list(pairwise.columns) == PAIRWISE_COLUMNS
    np.testing.assert_allclose(pairwise.p_welch_holm, exp_pw.p_welch_holm, rtol=1e-12)
    np.testing.assert_allclose(anova.anova_p, exp_anova.anova_p, rtol=1e-12)
    # a path to the file itself works too
    assert write_stats(run / "trials.csv", reference="dwa")[1] == pairwise_path
    assert set(pd.read_csv(pairwise_path).reference) == {"dwa"}
    assert not list(run.glob("*.part"))


def test_write_stats_errors(tmp_path, trials):
    with pytest.raises(InputError) as err:
        write_stats(tmp_path)
    assert err.value.source == str(tmp_path / "trials.csv")
    with pytest.raises(InputError):
        write_stats(tmp_path / "nowhere" / "trials.csv")
    trials.drop(columns=["seed"]).to_csv(tmp_path / "trials.csv", index=False)
    with pytest.raises(InputError, match="seed") as err:
        write_stats(tmp_path)
    assert err.value.source == str(tmp_path / "trials.csv")
    assert not (tmp_path / "stats_anova.csv").exists()


def test_rich_table(computed):
    anova, pairwise = computed
    table = stats_rich_table(anova, pairwise)
    assert isinstance(table, Table)
    headers = [c.header for c in table.columns]
    assert headers[:3] == ["group", "metric", "ANOVA p"]
    assert any("dwa" in h for h in headers[3:]) and any("improved_astar" in h for h in headers[3:])
    assert table.row_count == len(anova)
    buf = io.StringIO()
    Console(file=buf, width=160).print(table)
    assert "path_length_m" in buf.getvalue()
    empty = stats_rich_table(anova.iloc[0:0], pairwise.iloc[0:0])
    assert empty.row_count == 0


def test_zero_paired_differences_noted():
    _, pw = quiet_stats(small_frame([1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 2.0, 3.1, 4.0, 6.0]))
    row = pw.iloc[0]
    assert "3 zero paired difference(s) dropped by Wilcoxon" in row.note
    assert row.p_wilcoxon == pytest.approx(sps.wilcoxon([1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 2.0, 3.1, 4.0, 6.0]).pvalue)


def test_anova_alpha_and_metric_subset(trials):
    tab = anova_table(trials, ["path_points"], alpha=0.999)
    assert list(tab.metric.unique()) == ["path_points"] and len(tab) == len(GROUPS)
    assert (tab.significant == (tab.anova_p < 0.999)).all()
    with pytest.raises(InputError):
        anova_table(trials, ["no_such_metric"])


def test_wilson_interval_against_newcombe():
    """Newcombe (1998), Table I, example 81/263: Wilson score interval 0.2553 to 0.3662; the ends
    at 0 and n successes are exactly 0 and 1, and n = 0 gives NaN."""
    from soadwa_cli.analysis.stat_tests import wilson_interval

    low, high = wilson_interval(81, 263)
    assert round(low, 4) == 0.2553 and round(high, 4) == 0.3662
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    assert round(wilson_interval(0, 10)[1], 4) == 0.2775  # 1 - the lower end at 10/10, by symmetry
    assert all(np.isnan(v) for v in wilson_interval(0, 0))


def test_episode_metrics_are_tested_where_the_table_has_them(trials):
    """The social and motion metrics join the default selection when a column has any value (a
    pedestrian metric NaN throughout, e.g. no pedestrians, stays out), and are tested."""
    from soadwa_cli.analysis.stats import EPISODE_METRICS

    rng = np.random.default_rng(5)
    table = trials.assign(jerk_rms=rng.normal(3.0, 0.5, len(trials)), min_pedestrian_distance_m=np.nan)
    chosen = select_metrics(table)
    assert chosen == list(DEFAULT_METRICS) + ["jerk_rms"]
    assert "jerk_rms" in EPISODE_METRICS and "min_pedestrian_distance_m" in EPISODE_METRICS
    anova, pairwise = compute_stats(table)
    assert set(anova["metric"]) == set(chosen) and (pairwise["metric"] == "jerk_rms").any()
    assert anova.loc[anova["metric"] == "jerk_rms", "anova_p"].notna().all()


def test_a_memo_of_each_groups_rows_gives_the_whole_tables_statistics(trials):
    """reproduce computes the test rows scenario by scenario while the trials run (from each
    scenario's rows as trials.csv holds them) and the whole table's statistics then take them
    from the memo: the same tables as from scratch, nothing tested again; a group whose data
    differ in any way is tested anew, never given another group's rows."""
    from soadwa_cli.analysis.stat_sides import StatsMemo

    scratch = compute_stats(trials, reference="soa_dwa")
    memo = StatsMemo()
    for _, part in trials.groupby("scenario", sort=False):
        as_read = pd.read_csv(io.StringIO(part.to_csv(index=False)))  # turning_points etc. as trials.csv gives them
        compute_stats(as_read, reference="soa_dwa", memo=memo)
    filled = len(memo)
    again = compute_stats(trials, reference="soa_dwa", memo=memo)
    assert len(memo) == filled  # every row was found
    for a, b in zip(scratch, again):
        pd.testing.assert_frame_equal(a, b)
        assert a.to_csv(index=False) == b.to_csv(index=False)
    changed = trials.copy()
    first = changed.index[(changed["scenario"] == "static") & (changed["algorithm"] == "dwa")][0]
    changed.loc[first, "path_length_m"] += 1.0
    for a, b in zip(compute_stats(changed, reference="soa_dwa"), compute_stats(changed, reference="soa_dwa", memo=memo)):
        pd.testing.assert_frame_equal(a, b)
    assert len(memo) > filled  # the changed group's path-length rows were computed


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(-3, 3), st.integers(-3, 3), st.sampled_from([1.0, 0.5, 0.1])),
                min_size=2, max_size=16))
def test_wilcoxon_matches_scipy_with_ties_and_zeros(pairs):
    """The signed-rank test's own exact permutation case (n <= 13 with ties or zero differences)
    gives scipy.stats.wilcoxon's statistic and p exactly, as does every other case (scipy's)."""
    from soadwa_cli.analysis.stat_tests import _quiet, wilcoxon

    x = np.array([a * s for a, _, s in pairs])
    y = np.array([b * 0.5 for _, b, _ in pairs])
    if np.all(x == y):
        return
    ours, theirs = wilcoxon(x, y), _quiet(sps.wilcoxon, x, y)
    assert (np.isnan(ours[0]) and np.isnan(theirs[0])) or ours == theirs


def test_wilcoxon_permutation_case_made_without_scipy_permutations(monkeypatch):
    """13 tied pairs: scipy would run its permutation test (a Python call per sign flip, about
    half a second); ours gives the same p from the matrix of flips, without calling it."""
    from soadwa_cli.analysis import stat_tests

    x, y = np.array([1, 2, 2, 3, 3, 3, 0, 1, 4, 4, 2, 2, 1.0]), np.array([0, 1, 2, 1, 1, 2, 0, 3, 1, 2, 2, 0, 0.0])
    expected = stat_tests._quiet(sps.wilcoxon, x, y)

    def refuse(*args, **kwargs):
        raise AssertionError("scipy's permutation test was called")

    monkeypatch.setattr(sps, "permutation_test", refuse)
    assert stat_tests.wilcoxon(x, y) == expected


@pytest.mark.parametrize("test, samples", [
    (sps.ttest_ind, 2), (sps.ttest_rel, 2), (sps.mannwhitneyu, 2), (sps.wilcoxon, 2), (sps.f_oneway, 3),
    (sps.kruskal, 3)])
def test_undecorated_scipy_tests_give_scipys_floats(test, samples):
    """_quiet calls a test's own function on plain samples: the same floats as scipy's decorated
    call; a sample with NaN or of one value still goes through the decorator (its NaN result)."""
    from soadwa_cli.analysis.stat_tests import _plain_samples, _quiet

    rng = np.random.default_rng(3)
    for n in (2, 3, 7, 14, 40):
        data = [np.round(rng.normal(i * 0.3, 1.0, n), 1) for i in range(samples)]  # rounded: ties
        assert _plain_samples(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            expected = test(*data)
        got = _quiet(test, *data)
        assert [float(expected[0]), float(expected[1])] == pytest.approx(list(got), rel=0, abs=0, nan_ok=True)
    with_nan = [np.array([1.0, np.nan, 2.0])] + [np.array([1.0, 2.0, 3.0])] * (samples - 1)
    assert not _plain_samples(with_nan) and not _plain_samples([np.array([1.0])])
    assert all(math.isnan(x) for x in _quiet(test, *with_nan))
