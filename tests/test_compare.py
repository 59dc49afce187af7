"""Statistics across runs and for success rates, against scipy: paired tests where the trials
match, unpaired ones otherwise, Fisher's exact and chi-square tests, Holm; and `soadwa stats`
with several folders or a sweep folder."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from soadwa_cli import api
from soadwa_cli.analysis.compare import (RUNS_COLUMNS, runs_pairwise_table, runs_success_table, success_table)
from soadwa_cli.analysis.stat_tests import cohens_dz, hedges_g, holm_adjust
from soadwa_cli.errors import InputError


def frame(algorithms: dict[str, tuple], trials: int = 12, seed_offset: int = 0, scenario: str = "s",
          rng_seed: int = 0) -> pd.DataFrame:
    """A trials table: per algorithm (metric mean, success probability)."""
    rng = np.random.default_rng(rng_seed)
    rows = []
    for i in range(trials):
        for alg, (mean, p_success) in algorithms.items():
            ok = bool(rng.random() < p_success)
            rows.append({"scenario": scenario, "map": "m", "algorithm": alg, "trial": i, "seed": 1000 + i + seed_offset,
                         "success": ok, "outcome": "reached" if ok else "collision",
                         "path_length_m": mean + rng.normal(0, 1.0) + 0.05 * i, "travel_time_s": 2 * mean + i % 3})
    return pd.DataFrame(rows)


def test_paired_when_the_trials_match():
    a = frame({"soa": (40, 0.9), "dwa": (45, 0.6)}, rng_seed=1)
    b = frame({"soa": (41, 0.8), "dwa": (45, 0.6)}, rng_seed=2)
    t = runs_pairwise_table({"A": a, "B": b}, metrics=["path_length_m"])
    assert list(t.columns) == RUNS_COLUMNS and len(t) == 2
    row = t[t["algorithm"] == "soa"].iloc[0]
    assert row["design"] == "paired" and row["mean_test"] == "paired_t" and row["rank_test"] == "wilcoxon"
    sa, sb = a[(a["algorithm"] == "soa") & a["success"]], b[(b["algorithm"] == "soa") & b["success"]]
    both = sa.merge(sb, on=["trial", "seed"], suffixes=("_a", "_b"))
    x, y = both["path_length_m_a"].to_numpy(), both["path_length_m_b"].to_numpy()
    assert row["n_paired"] == len(both) and row["n_ref"] == len(sa) and row["n_other"] == len(sb)
    assert row["n_failed_ref"] == 12 - len(sa)
    assert row["mean_stat"] == pytest.approx(sps.ttest_rel(x, y).statistic)
    assert row["p_mean"] == pytest.approx(sps.ttest_rel(x, y).pvalue)
    assert row["rank_stat"] == pytest.approx(sps.wilcoxon(x, y).statistic)
    assert row["p_rank"] == pytest.approx(sps.wilcoxon(x, y).pvalue)
    assert row["effect_name"] == "d_z" and row["effect"] == pytest.approx(cohens_dz(x - y))
    assert row["mean_ref"] == pytest.approx(sa["path_length_m"].mean())
    np.testing.assert_allclose(t["p_mean_holm"], holm_adjust(t["p_mean"]))
    np.testing.assert_allclose(t["p_rank_holm"], holm_adjust(t["p_rank"]))


def test_unpaired_when_the_seeds_differ():
    a = frame({"soa": (40, 0.9)}, rng_seed=1)
    b = frame({"soa": (42, 0.9)}, seed_offset=500, rng_seed=3)
    row = runs_pairwise_table({"A": a, "B": b}, metrics=["path_length_m"]).iloc[0]
    x = a[a["success"]]["path_length_m"].to_numpy()
    y = b[b["success"]]["path_length_m"].to_numpy()
    assert row["design"] == "unpaired" and row["n_paired"] == 0
    welch = sps.ttest_ind(x, y, equal_var=False)
    assert row["mean_test"] == "welch" and row["mean_stat"] == pytest.approx(welch.statistic)
    assert row["p_mean"] == pytest.approx(welch.pvalue)
    mwu = sps.mannwhitneyu(x, y, alternative="two-sided")
    assert row["rank_test"] == "mannwhitney" and row["rank_stat"] == pytest.approx(mwu.statistic)
    assert row["p_rank"] == pytest.approx(mwu.pvalue)
    assert row["effect_name"] == "hedges_g" and row["effect"] == pytest.approx(hedges_g(x, y))


def test_partly_matching_trials_are_paired_on_the_common_ones():
    a = frame({"soa": (40, 1.0)}, trials=10, rng_seed=1)
    b = frame({"soa": (41, 1.0)}, trials=16, rng_seed=2)  # the same seeds for trials 0-9, then six more
    row = runs_pairwise_table({"A": a, "B": b}, metrics=["path_length_m"]).iloc[0]
    assert row["design"] == "paired" and row["n_paired"] == 10 and row["n_other"] == 16
    assert "6 trial(s) only one run has left out" in row["note"]
    x = a["path_length_m"].to_numpy()
    y = b["path_length_m"].to_numpy()[:10]
    assert row["p_mean"] == pytest.approx(sps.ttest_rel(x, y).pvalue)


def test_degenerate_cells_are_nan_with_a_note():
    a = frame({"soa": (40, 1.0)}, trials=4)
    b = a.copy()
    row = runs_pairwise_table({"A": a, "B": b}, metrics=["path_length_m"]).iloc[0]
    assert np.isnan(row["p_mean"]) and "paired differences all zero" in row["note"]
    lonely = runs_pairwise_table({"A": a.iloc[:1], "B": b.iloc[:1].assign(seed=5)}, metrics=["path_length_m"]).iloc[0]
    assert np.isnan(lonely["p_mean"]) and "n < 2" in lonely["note"]


def test_success_within_a_run_against_scipy():
    t = frame({"soa_dwa": (40, 0.95), "dwa": (45, 0.4), "fusion": (44, 0.7)}, trials=30, rng_seed=4)
    s = success_table(t)
    chi = s[s["test"] == "chi2"].iloc[0]
    counts = [[int(t[(t.algorithm == a)].success.sum()), int((~t[(t.algorithm == a)].success).sum())]
              for a in ("soa_dwa", "dwa", "fusion")]
    expected = sps.chi2_contingency(np.array(counts), correction=False)
    assert chi["statistic"] == pytest.approx(expected[0]) and chi["p"] == pytest.approx(expected[1])
    assert chi["dof"] == 2 and chi["k"] == 3 and chi["other"] == "all"
    fisher = s[s["test"] == "fisher"].set_index("other")
    assert list(fisher.index) == ["dwa", "fusion"] and set(fisher["reference"]) == {"soa_dwa"}
    for i, other in ((1, "dwa"), (2, "fusion")):
        odds, p = sps.fisher_exact([counts[0], counts[i]])
        assert fisher.loc[other, "p"] == pytest.approx(p) and fisher.loc[other, "odds_ratio"] == pytest.approx(odds)
        assert fisher.loc[other, "rate_other"] == pytest.approx(counts[i][0] / 30)
    np.testing.assert_allclose(fisher["p_holm"], holm_adjust(fisher["p"]))
    assert bool(fisher.loc["dwa", "significant"]) == (fisher.loc["dwa", "p_holm"] < 0.05)


def test_fisher_hand_example_and_degenerate_tables():
    rows = []
    for i in range(10):
        rows.append({"scenario": "s", "map": "m", "algorithm": "a", "trial": i, "seed": i, "success": i < 8,
                     "outcome": "x"})
        rows.append({"scenario": "s", "map": "m", "algorithm": "b", "trial": i, "seed": i, "success": i < 1,
                     "outcome": "x"})
    s = success_table(pd.DataFrame(rows), reference="a")
    fisher = s[s["test"] == "fisher"].iloc[0]
    assert fisher["p"] == pytest.approx(0.005477, abs=1e-6)  # [[8, 2], [1, 9]], two-sided
    assert fisher["odds_ratio"] == pytest.approx(36.0)
    everyone = pd.DataFrame(rows).assign(success=True)
    s = success_table(everyone, reference="a")
    chi = s[s["test"] == "chi2"].iloc[0]
    assert np.isnan(chi["p"]) and chi["note"] == "every trial succeeded: no test"
    f = s[s["test"] == "fisher"].iloc[0]
    assert f["p"] == 1.0 and f["note"] == "no failures in either group"


def test_success_across_runs_against_scipy():
    runs = {name: frame({"soa": (40, p)}, trials=25, rng_seed=k) for k, (name, p) in
            enumerate((("A", 0.9), ("B", 0.5), ("C", 0.7)))}
    s = runs_success_table(runs)
    counts = [[int(f.success.sum()), int((~f.success).sum())] for f in runs.values()]
    chi = s[s["test"] == "chi2"].iloc[0]
    assert chi["scenario"] == "s" and chi["algorithm"] == "soa" and chi["k"] == 3
    assert chi["p"] == pytest.approx(sps.chi2_contingency(np.array(counts), correction=False)[1])
    fisher = s[s["test"] == "fisher"].set_index("other")
    assert fisher.loc["B", "p"] == pytest.approx(sps.fisher_exact([counts[0], counts[1]])[1])
    assert fisher.loc["C", "reference"] == "A"
    s_b = runs_success_table(runs, reference="B")
    assert set(s_b[s_b["test"] == "fisher"]["other"]) == {"A", "C"}


# ----------------------------------------------------------------------------- through the CLI

CONFIG = textwrap.dedent("""\
    name: {name}
    trials: 4
    base_seed: {seed}
    algorithms: [astar, improved_astar]
    global_planner: {{connectivity: {conn}}}
    scenarios:
      - {{name: rand, kind: static_known, map: {{random: {{width: 14, height: 14, obstacles: 40}}}},
         start: [0, 0], goal: [13, 13]}}
    """)


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("compare")
    folders = {}
    for name, seed, conn in (("four", 3, 4), ("eight", 3, 8), ("other_seed", 4, 8)):
        path = tmp / f"{name}.yaml"
        path.write_text(CONFIG.format(name=name, seed=seed, conn=conn))
        folders[name] = api.run_config(path, workers=1, out=tmp / name)[1]
    return tmp, folders


def test_stats_two_runs_cli(two_runs, run_cli):
    tmp, f = two_runs
    rc, out, err = run_cli("stats", f["four"], f["eight"], f["other_seed"], "--json")
    assert rc == 0, err
    result = json.loads(out)
    assert result["mode"] == "runs" and result["runs"] == ["four", "eight", "other_seed"]
    assert result["reference"] == "four" and result["files"] == {}
    designs = {(r["run"], r["algorithm"]): r["design"] for r in result["pairwise"]}
    assert designs[("eight", "astar")] == "paired" and designs[("other_seed", "astar")] == "unpaired"
    eight = next(r for r in result["pairwise"] if r["run"] == "eight" and r["algorithm"] == "astar"
                 and r["metric"] == "path_length_m")
    assert eight["mean_other"] <= eight["mean_ref"]  # 8-connected A* is no longer
    assert {r["test"] for r in result["success"]} == {"chi2", "fisher"}
    rc, out, err = run_cli("stats", f["four"], f["eight"], "--out", tmp / "cmp", "--reference", "eight")
    assert rc == 0, err
    assert (tmp / "cmp" / "stats_runs.csv").is_file() and (tmp / "cmp" / "stats_runs_success.csv").is_file()
    manifest = json.loads((tmp / "cmp" / "manifest.json").read_text())
    assert manifest["kind"] == "comparison" and manifest["reference"] == "eight"
    assert set(pd.read_csv(tmp / "cmp" / "stats_runs.csv")["reference"]) == {"eight"}
    for args, words in (([f["four"], f["eight"], "--reference", "nine"], "--reference: 'nine' is none of the runs"),
                        ([f["four"], "--out", tmp / "x"], "--out: only when comparing runs"),
                        ([f["four"], tmp / "missing"], "trials table not found")):
        rc, out, err = run_cli("stats", *args)
        assert rc == 2 and err.count("\n") == 1 and words in err, err


def test_stats_one_run_adds_success_tests_and_stays_replaceable(two_runs, run_cli, tmp_path):
    _, f = two_runs
    rc, out, err = run_cli("stats", f["four"], "--json")
    assert rc == 0, err
    result = json.loads(out)
    assert result["success_file"].endswith("stats_success.csv")
    assert {r["test"] for r in result["success"]} == {"chi2", "fisher"}
    from soadwa_cli.outputs.contents import folder_state

    assert folder_state(f["four"]).foreign == []  # a later run may still replace the folder


def test_stats_of_a_sweep_compares_its_points(tmp_path, run_cli):
    path = tmp_path / "c.yaml"
    path.write_text(CONFIG.format(name="sw", seed=3, conn=4))
    sweep = api.run_sweep(path, ["global_planner.connectivity=4,8"], out=tmp_path / "sw", workers=1, figures=False)
    rc, out, err = run_cli("stats", sweep.out_dir, "--json")
    assert rc == 0, err
    result = json.loads(out)
    assert result["mode"] == "sweep" and result["runs"] == [p["name"] for p in sweep.points]
    assert {r["design"] for r in result["pairwise"]} == {"paired"}  # shared seeds
    assert (sweep.out_dir / "stats_points.csv").is_file() and (sweep.out_dir / "stats_points_success.csv").is_file()
    from soadwa_cli.outputs.contents import folder_state

    assert folder_state(sweep.out_dir).foreign == []
    rc, out, err = run_cli("stats", sweep.out_dir, sweep.out_dir / sweep.points[0]["name"])
    assert rc == 2 and "give a sweep folder alone" in err


def test_stats_of_runs_with_nothing_in_common_is_refused(two_runs, run_cli, tmp_path):
    """Two runs that share no (scenario, algorithm) cell: one line naming the runs' algorithms, exit 2,
    and no folder written (not empty tables)."""
    _, f = two_runs
    other = tmp_path / "other"
    other.mkdir()
    trials = pd.read_csv(f["eight"] / "trials.csv")
    trials["algorithm"] = trials["algorithm"].map({"astar": "dwa", "improved_astar": "soa_dwa"})
    trials.to_csv(other / "trials.csv", index=False)
    rc, out, err = run_cli("stats", f["four"], other, "--out", tmp_path / "cmp")
    assert rc == 2 and err.count("\n") == 1, err
    assert "nothing to compare" in err and "astar" in err
    assert not (tmp_path / "cmp").exists()
    # one shared cell is enough
    trials.loc[trials["algorithm"] == "dwa", "algorithm"] = "astar"
    trials.to_csv(other / "trials.csv", index=False)
    rc, out, err = run_cli("stats", f["four"], other)
    assert rc == 0, err


def test_three_runs_are_compared_when_one_other_shares_a_cell_with_the_reference(tmp_path):
    """`soadwa stats A B C` where B shares the cell (s, soa) with the reference A and C shares none:
    compared, B against A (C has no pairwise row), whichever of B and C comes second; refused as
    nothing to compare only when no other run shares a cell with A."""
    runs = {"A": frame({"soa": (40, 0.9), "dwa": (45, 0.6)}, rng_seed=1), "B": frame({"soa": (41, 0.8)}, rng_seed=2),
            "C": frame({"fusion": (44, 0.7)}, rng_seed=3, scenario="t"),
            "D": frame({"soa": (42, 0.8)}, rng_seed=4, scenario="t")}
    for label, trials in runs.items():
        (tmp_path / label).mkdir()
        trials.to_csv(tmp_path / label / "trials.csv", index=False)
    for order in (["A", "B", "C"], ["A", "C", "B"]):
        result = api.compare_runs([tmp_path / label for label in order])
        assert result["runs"] == order and result["reference"] == "A"
        pairwise = result["pairwise"]
        assert set(zip(pairwise["scenario"], pairwise["algorithm"], pairwise["run"])) == {("s", "soa", "B")}
        fisher = result["success"][result["success"]["test"] == "fisher"]
        assert fisher[["algorithm", "reference", "other"]].values.tolist() == [["soa", "A", "B"]]
    with pytest.raises(InputError, match="nothing to compare"):
        api.compare_runs([tmp_path / "A", tmp_path / "C", tmp_path / "D"])


def test_chi_square_on_two_groups_has_no_continuity_correction():
    """17/20 against 10/20, worked by hand: E = 13.5 and 6.5 successes / failures per group, so
    X2 = 2 (3.5^2 / 13.5 + 3.5^2 / 6.5) = 5.5840, p = 0.01812 (1 dof). Yates' correction would
    give X2 = 4.1880, p = 0.04072: a test that applied it fails here."""
    rows = [{"scenario": "s", "map": "m", "algorithm": alg, "trial": i, "seed": i, "success": i < wins,
             "outcome": "x"} for alg, wins in (("a", 17), ("b", 10)) for i in range(20)]
    chi = success_table(pd.DataFrame(rows), reference="a")
    chi = chi[chi["test"] == "chi2"].iloc[0]
    assert chi["statistic"] == pytest.approx(2 * (3.5 ** 2 / 13.5 + 3.5 ** 2 / 6.5), rel=1e-12)
    assert chi["statistic"] == pytest.approx(5.5840, abs=1e-4) and chi["p"] == pytest.approx(0.01812, abs=1e-5)
    assert chi["dof"] == 1


def test_success_tests_give_each_rate_its_wilson_interval():
    from soadwa_cli.analysis.compare import _success_rows
    from soadwa_cli.analysis.stat_tests import wilson_interval

    rows = _success_rows({"scenario": "s"}, [("a", 20, 17), ("b", 20, 10)], "a")
    fisher = [r for r in rows if r["test"] == "fisher"][0]
    assert (fisher["rate_ref_ci_low"], fisher["rate_ref_ci_high"]) == wilson_interval(17, 20)
    assert (fisher["rate_other_ci_low"], fisher["rate_other_ci_high"]) == wilson_interval(10, 20)
    assert round(fisher["rate_other_ci_low"], 4) == 0.2993 and round(fisher["rate_other_ci_high"], 4) == 0.7007
