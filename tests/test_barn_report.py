"""BARN's outputs (soadwa_cli.analysis.barn_tables, barn_report, barn_figure and barn): its aggregation
and ours, the paired tests, the published baselines, the report section, the figure, and the hook
in `soadwa run` / `soadwa stats`.

Built on hand-made trials frames with the BARN columns of trials.csv."""

from __future__ import annotations

import json
import re
import textwrap
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from soadwa_cli.analysis import barn, barn_figure, barn_report, barn_tables
from soadwa_cli.analysis.stat_tests import holm_adjust
from soadwa_cli.errors import InputError


def _score(success: bool, length: float, time: float, low: float) -> float:
    ot = length / 2.0
    return float(success) * ot / float(np.clip(time, low * ot, 8 * ot))


def trial(algorithm: str, world: int, run: int, success: bool, time: float, *, length: float = 10.0,
          collision: bool = False, scenario: str = "barn_test", seed: int | None = None, score=None) -> dict:
    """One trials.csv row of a BARN scenario; the scores from BARN's formula unless given."""
    timeout = not success and not collision
    return {"scenario": scenario, "scenario_kind": "barn", "map": f"barn_{world}", "algorithm": algorithm,
            "trial": world * 100 + run, "seed": 1000 * world + run if seed is None else seed,
            "success": success, "outcome": "reached" if success else ("collision" if collision else "timeout"),
            "barn_world": world, "barn_run": run, "barn_path_length_m": length, "barn_time_s": time,
            "barn_success": success, "barn_collision": collision, "barn_timeout": timeout,
            "barn_score": _score(success, length, time, 2) if score is None else score,
            "barn_score_4ot": _score(success, length, time, 4) if score is None else score}


# ----------------------------------------------------------------------------- summary


def unbalanced() -> pd.DataFrame:
    """World 0: one successful run (score 0.4); world 6: three failed runs (score 0)."""
    rows = [trial("dwa", 0, 0, True, 10.0, length=8.0, score=0.4)]
    rows += [trial("dwa", 6, r, False, 100.0) for r in range(3)]
    return pd.DataFrame(rows)


def test_barn_aggregation_is_per_world_then_over_worlds_and_differs_from_ours():
    s = barn_tables.barn_summary(unbalanced()).iloc[0]
    assert (s.n_worlds, s.n_trials, s.n_success, s.n_timeout) == (2, 4, 1, 3)
    # BARN: mean(0.4, 0) over worlds; ours: mean(0.4, 0, 0, 0) over trials
    assert s.score_barn == pytest.approx(0.2)
    assert s.score_mean == pytest.approx(0.1)
    assert s.score_std == pytest.approx(0.2)  # sd of (0.4, 0, 0, 0), ddof = 1
    assert s.score_world_std == pytest.approx(np.sqrt(0.08))  # sd of (0.4, 0)
    half = 12.7062 * np.sqrt(0.08) / np.sqrt(2)  # t_{0.975, 1 df} = 12.706
    assert (s.score_barn_low, s.score_barn_high) == pytest.approx((0.2 - half, 0.2 + half), rel=1e-4)
    assert s.success_rate_barn == pytest.approx(0.5) and s.success_rate == pytest.approx(0.25)
    assert s.timeout_rate_barn == pytest.approx(0.5) and s.timeout_rate == pytest.approx(0.75)
    assert "unbalanced" in s.note


def test_wilson_intervals_in_the_summary():
    s = barn_tables.barn_summary(unbalanced()).iloc[0]
    # Wilson 95 % of 1/4 (z = 1.95996): centre (p + z^2/2n) / (1 + z^2/n), as tabulated: 0.0456 to 0.6994
    assert (s.success_low, s.success_high) == pytest.approx((0.04559, 0.69936), abs=5e-5)
    assert (s.timeout_low, s.timeout_high) == pytest.approx((1 - 0.69936, 1 - 0.04559), abs=5e-5)
    assert (s.collision_rate, s.collision_low) == (0.0, 0.0)
    assert s.collision_high == pytest.approx(0.48990, abs=5e-5)  # 0/4: z^2 / (n + z^2)


def test_barn_time_is_the_mean_over_worlds_of_the_successful_runs():
    rows = [trial("dwa", 0, 0, True, 10.0), trial("dwa", 0, 1, True, 20.0), trial("dwa", 0, 2, False, 100.0),
            trial("dwa", 6, 0, True, 40.0), trial("dwa", 12, 0, False, 100.0)]
    s = barn_tables.barn_summary(pd.DataFrame(rows)).iloc[0]
    assert s.time_success_barn_s == pytest.approx((15.0 + 40.0) / 2)  # world 12 has no success: left out
    assert s.time_success_mean_s == pytest.approx(70.0 / 3)
    # the unclipped score of the first README version: OT / T for a success (L = 10 m, OT = 5 s)
    assert s.score_noclip_mean == pytest.approx((0.5 + 0.25 + 0 + 0.125 + 0) / 5)


def test_the_scores_are_read_not_recomputed_and_both_clips_are_kept():
    rows = [trial("dwa", 0, 0, True, 12.0, length=10.0)]  # OT = 5: 2 OT clip 5/12, 4 OT clip 5/20
    s = barn_tables.barn_summary(pd.DataFrame(rows)).iloc[0]
    assert s.score_barn == pytest.approx(5 / 12) and s.score_4ot_barn == pytest.approx(0.25)


def test_a_score_column_that_is_not_its_formula_is_noted():
    rows = [trial("dwa", 0, r, True, 12.0 + 8 * r, length=10.0) for r in range(3)]  # T = 12, 20, 28
    assert barn_tables.barn_summary(pd.DataFrame(rows)).iloc[0].note == ""
    wrong = pd.DataFrame(rows)
    ot = 5.0  # clip(T, 2 OT, 4 OT) instead of clip(T, 4 OT, 8 OT): agrees at T = 4 OT = 20 only
    wrong["barn_score_4ot"] = ot / np.clip(wrong["barn_time_s"], 2 * ot, 4 * ot)
    note = barn_tables.barn_summary(wrong).iloc[0].note
    assert note == "barn_score_4ot of 2 trial(s) is not 1[success] OT / clip(T, 4 OT, 8 OT) of their L and T"
    assert note in barn_report.barn_markdown(barn_tables.barn_summary(wrong), barn_tables.barn_pairs(wrong))


def test_conditions_one_scenario_per_world_or_per_scenario():
    per_world = pd.DataFrame([trial("dwa", w, r, True, 20.0, scenario=f"barn_{w}") for w in (0, 6) for r in (0, 1)])
    assert list(barn_tables.barn_summary(per_world)["condition"]) == [barn_tables.ALL_CONDITION]
    two = pd.DataFrame([trial("dwa", w, 0, True, 20.0, scenario=s) for s in ("static", "crowd") for w in (0, 6)])
    assert list(barn_tables.barn_summary(two)["condition"]) == ["static", "crowd"]
    mixed = pd.concat([per_world, pd.DataFrame([{"scenario": "other", "algorithm": "dwa", "barn_world": np.nan}])])
    assert barn_tables.barn_summary(mixed)["n_trials"].tolist() == [4]  # rows without a world are not BARN rows


def test_flags_read_from_csv_text_and_bad_input_is_named(tmp_path):
    frame = unbalanced()
    path = tmp_path / "trials.csv"
    frame.to_csv(path, index=False)
    back = pd.read_csv(path)
    back["barn_success"] = back["barn_success"].map({True: "True", False: "False"})
    pd.testing.assert_frame_equal(barn_tables.barn_summary(back), barn_tables.barn_summary(frame))
    with pytest.raises(InputError, match="barn_score_4ot"):
        barn_tables.barn_summary(frame.drop(columns=["barn_score_4ot"]))
    bad = frame.astype({"barn_collision": object})
    bad.loc[1, "barn_collision"] = "maybe"
    with pytest.raises(InputError, match="'barn_collision' holds a non-boolean value: 'maybe'"):
        barn_tables.barn_summary(bad)


# ----------------------------------------------------------------------------- paired tests


def test_mcnemar_exact_by_hand():
    # b = 6, c = 1: 2 P[X <= 1], X ~ Bin(7, 1/2) = 2 (1 + 7) / 128
    assert barn_tables.mcnemar_exact(6, 1) == pytest.approx(16 / 128)
    assert barn_tables.mcnemar_exact(1, 6) == pytest.approx(16 / 128)
    assert barn_tables.mcnemar_exact(0, 5) == pytest.approx(2 / 32)
    assert barn_tables.mcnemar_exact(3, 3) == 1.0
    assert np.isnan(barn_tables.mcnemar_exact(0, 0))


def paired_case() -> pd.DataFrame:
    """10 (world, run) pairs: both succeed 2, only soa_dwa 6, only dwa 1, neither 1."""
    outcomes = [(True, True)] * 2 + [(True, False)] * 6 + [(False, True)] + [(False, False)]
    rows = []
    for i, (ref_ok, other_ok) in enumerate(outcomes):
        world, run = 6 * (i // 2), i % 2
        rows.append(trial("soa_dwa", world, run, ref_ok, 10.0 + i if ref_ok else 100.0))
        rows.append(trial("dwa", world, run, other_ok, 14.0 + 2 * i if other_ok else 100.0))
    return pd.DataFrame(rows)


def test_paired_tests_on_a_hand_made_case():
    trials = paired_case()
    pairs = barn_tables.barn_pairs(trials)
    assert list(zip(pairs["metric"], pairs["unit"])) == [
        ("barn_score", "trial"), ("barn_score_4ot", "trial"), ("barn_success", "trial"),
        ("barn_score", "world"), ("barn_score_4ot", "world")]
    assert set(pairs["reference"]) == {"soa_dwa"} and set(pairs["algorithm"]) == {"dwa"}
    by = pairs.set_index(["metric", "unit"])
    succ = by.loc[("barn_success", "trial")]
    assert (succ.n_both, succ.n_ref_only, succ.n_other_only, succ.n_neither) == (2, 6, 1, 1)
    assert succ.p_mcnemar == pytest.approx(0.125) and succ.n_pairs == 10
    assert succ.mean_ref == pytest.approx(0.8) and succ.mean_other == pytest.approx(0.3)
    score = by.loc[("barn_score", "trial")]
    ref = trials[trials.algorithm == "soa_dwa"]["barn_score"].to_numpy()
    other = trials[trials.algorithm == "dwa"]["barn_score"].to_numpy()
    d = ref - other
    t = d.mean() / (d.std(ddof=1) / np.sqrt(d.size))
    assert score.paired_t == pytest.approx(t)
    assert score.p_paired == pytest.approx(2 * sps.t.sf(abs(t), d.size - 1))
    assert score.d_z == pytest.approx(d.mean() / d.std(ddof=1))
    assert score.mean_diff == pytest.approx(d.mean()) and score.n_pairs == 10
    assert score.p_wilcoxon == pytest.approx(sps.wilcoxon(ref, other).pvalue)
    # by world: the mean of each world's two runs, paired over the 5 worlds
    world = by.loc[("barn_score", "world")]
    dw = d.reshape(5, 2).mean(axis=1)
    assert world.n_pairs == 5 and world.mean_diff == pytest.approx(dw.mean())
    assert world.paired_t == pytest.approx(dw.mean() / (dw.std(ddof=1) / np.sqrt(5)))
    # Holm per test over the whole table
    for raw in ("p_paired", "p_wilcoxon", "p_mcnemar"):
        np.testing.assert_allclose(pairs[f"{raw}_holm"], holm_adjust(pairs[raw].to_numpy(float)), equal_nan=True)


def test_pairs_match_on_world_run_and_seed_not_on_row_order():
    trials = paired_case()
    shuffled = trials.sample(frac=1.0, random_state=3).reset_index(drop=True)
    pd.testing.assert_frame_equal(barn_tables.barn_pairs(shuffled), barn_tables.barn_pairs(trials))
    # a trial of the other algorithm without a partner is left out and said so
    extra = pd.concat([trials, pd.DataFrame([trial("dwa", 300, 0, True, 20.0)])], ignore_index=True)
    row = barn_tables.barn_pairs(extra).iloc[2]
    assert row.n_pairs == 10 and "1 trial(s) without a partner left out" in row.note
    assert barn_tables.barn_pairs(extra).iloc[3].n_pairs == 5  # the unpaired world is not a world pair


def test_undefined_tests_have_notes_and_no_false_significance():
    same = pd.DataFrame([trial(a, 6 * i, 0, ok, 20.0) for i, ok in enumerate([True, False, True])
                         for a in ("soa_dwa", "dwa")])
    pairs = barn_tables.barn_pairs(same).set_index(["metric", "unit"])
    score = pairs.loc[("barn_score", "trial")]
    assert np.isnan(score.p_paired) and "all zero" in score.note
    assert np.isnan(pairs.loc[("barn_success", "trial"), "p_mcnemar"])
    assert "no discordant pairs" in pairs.loc[("barn_success", "trial"), "note"]
    assert not pairs["significant"].any()
    one = barn_tables.barn_pairs(same[same.trial == 0])
    assert "fewer than 2 pairs" in one.iloc[0].note and "fewer than 2 worlds" in one.iloc[3].note


def test_reference_choice_and_significance_rule():
    rows = []
    for w in range(40):
        rows.append(trial("soa_dwa", w, 0, True, 12.0))
        rows.append(trial("dwa", w, 0, w % 8 == 0, 30.0 if w % 8 == 0 else 100.0))
        rows.append(trial("soa_dwa_plus", w, 0, True, 12.0 + 0.01 * (w % 3)))
    trials = pd.DataFrame(rows)
    pairs = barn_tables.barn_pairs(trials, reference="dwa")
    assert set(pairs["reference"]) == {"dwa"} and list(pd.unique(pairs["algorithm"])) == ["soa_dwa", "soa_dwa_plus"]
    by = pairs.set_index(["algorithm", "metric", "unit"])
    assert by.loc[("soa_dwa", "barn_success", "trial"), "significant"]  # 35 / 0 discordant pairs
    assert by.loc[("soa_dwa", "barn_score", "trial"), "significant"]
    assert by.loc[("soa_dwa", "barn_score", "world"), "significant"]  # one run per world: the same test
    assert (pairs["mean_diff"] < 0).all()  # reference - other, and dwa is worse
    assert barn_tables.barn_pairs(trials, reference="missing").empty
    with pytest.raises(InputError, match="alpha"):
        barn_tables.barn_pairs(trials, alpha=1.5)


def test_score_significance_is_wilcoxons_not_the_paired_t_tests(tmp_path):
    """20 worlds, one run each: soa_dwa fails world 0 (score 0 against dwa's 1/6) and is slightly
    faster in the other 19 (T 28.05-28.95 s against 30 s, L = 10 m: +0.006 to +0.012). The mean
    difference is about 0 (paired t: p = 0.999), but 19 of 20 signed ranks are positive (Wilcoxon:
    W = 20, p = 0.0007): barn_pairs.csv calls all four score rows (both clips, per trial and per
    world) significant, by the Holm-adjusted Wilcoxon p, and the success row not (McNemar: 0 / 1)."""
    rows = [trial("dwa", w, 0, True, 30.0) for w in range(20)]
    rows += [trial("soa_dwa", 0, 0, False, 100.0)] + [trial("soa_dwa", w, 0, True, 29.0 - 0.05 * w)
                                                      for w in range(1, 20)]
    trials = pd.DataFrame(rows)
    barn.write_barn_outputs(trials, tmp_path, figure=False)
    pairs = pd.read_csv(tmp_path / "barn_pairs.csv")
    scores = pairs[pairs["metric"] != "barn_success"]
    assert sorted(zip(scores["metric"], scores["unit"])) == [
        ("barn_score", "trial"), ("barn_score", "world"), ("barn_score_4ot", "trial"), ("barn_score_4ot", "world")]
    ref = trials[trials.algorithm == "soa_dwa"].sort_values("barn_world")
    other = trials[trials.algorithm == "dwa"].sort_values("barn_world")
    for metric in ("barn_score", "barn_score_4ot"):
        p_w = sps.wilcoxon(ref[metric].to_numpy(), other[metric].to_numpy()).pvalue
        p_t = sps.ttest_rel(ref[metric].to_numpy(), other[metric].to_numpy()).pvalue
        assert p_w < 0.001 and p_t > 0.99
        chosen = scores[scores["metric"] == metric]
        assert chosen["p_wilcoxon"].to_numpy() == pytest.approx([p_w, p_w])
        assert chosen["p_paired"].to_numpy() == pytest.approx([p_t, p_t])
    assert scores["significant"].tolist() == [True] * 4
    assert not pairs.loc[pairs["metric"] == "barn_success", "significant"].item()


# ----------------------------------------------------------------------------- published numbers, markdown


def test_published_baselines_are_data_with_source_and_clip_variant():
    pub = barn_tables.published_baselines()
    assert set(pub["clip_variant"]) <= set(barn_tables.CLIP_TEXT)
    for r in pub.itertuples(index=False):
        assert re.fullmatch(r"[0-9a-f]{40}", r.source_commit) and r.source_commit in r.source_url
        assert f"{r.score:.4f}" in r.source_quote and f"{r.success:.4f}" in r.source_quote
    current = pub.set_index("clip_variant").loc["4ot"]
    assert (current.success, current.collision, current.timeout, current.score) == (0.88, 0.048, 0.072, 0.1693)
    earlier = pub.set_index("clip_variant").loc["none"]
    assert (earlier.success, earlier.collision, earlier.timeout) == (0.85, 0.056, 0.094)


def _table_cell(markdown: str, row_start: str, column: str) -> str:
    lines = markdown.splitlines()
    header = next(line for line in lines if line.startswith("| source |"))
    names = [c.strip() for c in header.strip("|").split("|")]
    row = next(line for line in lines if line.startswith(row_start))
    cells = [c.strip() for c in row.strip("|").split("|")]
    return cells[names.index(column)]


def test_markdown_names_the_clip_variant_of_each_published_number():
    trials = pd.concat([paired_case(), pd.DataFrame([trial("soa_dwa_plus", 6 * (i // 2), i % 2, True, 15.0)
                                                     for i in range(10)])], ignore_index=True)
    summary, pairs = barn_tables.barn_summary(trials), barn_tables.barn_pairs(trials)
    text = barn_report.barn_markdown(summary, pairs)
    pub = barn_tables.published_baselines()
    column = {"2ot": "score, 2 OT clip", "4ot": "score, 4 OT clip", "none": "score, no clip"}
    for r in pub.itertuples(index=False):
        start = f"| Gazebo, [README {r.source_date}]"
        assert _table_cell(text, start, column[r.clip_variant]) == f"{r.score:.4f}"
        for other in set(column) - {r.clip_variant}:
            assert _table_cell(text, start, column[other]) == "–"
        assert f"score {r.score:.4f} with {barn_tables.CLIP_TEXT[r.clip_variant]}" in text
        assert r.source_url in text
    for alg in ("dwa", "soa_dwa", "soa_dwa_plus"):
        row = summary.set_index("algorithm").loc[alg]
        assert _table_cell(text, f"| soadwa (barn_test) | {alg} |", "score, 2 OT clip") == f"{row.score_barn:.4f}"
        assert _table_cell(text, f"| soadwa (barn_test) | {alg} |", "score, 4 OT clip") == f"{row.score_4ot_barn:.4f}"
    for words in ("kinematic unicycle", "disc robot", "our own sensing", "Gazebo", "cross-check",
                  "not as a claim", "McNemar", barn_figure.FIGURE_NAME):
        assert words in text
    assert "| barn_test | soa_dwa | dwa | success | trial | 10 |" in text and "6 / 1 | 0.125" in text
    assert "| barn_test | soa_dwa | dwa | score, 2 OT clip | world | 5 |" in text


# ----------------------------------------------------------------------------- figure


def test_the_figure_is_written_and_thinned(tmp_path):
    path = barn_figure.barn_figure(tmp_path / "f.png", paired_case())
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    frame = pd.DataFrame({"L": np.arange(700.0)})
    thinned = barn_figure.thin(frame)
    assert len(thinned) == 300 and thinned["L"].iloc[0] == 0 and thinned["L"].iloc[-1] == 699
    assert barn_figure.thin(frame.iloc[:50]) is not None and len(barn_figure.thin(frame.iloc[:50])) == 50


def test_write_barn_outputs_writes_every_file(tmp_path):
    text = barn.write_barn_outputs(paired_case(), tmp_path, reference="dwa")
    for name in ("barn_summary.csv", "barn_pairs.csv", "barn.md", barn_figure.FIGURE_NAME):
        assert (tmp_path / name).is_file(), name
    assert (tmp_path / "barn.md").read_text() == text
    assert list(pd.read_csv(tmp_path / "barn_summary.csv").columns) == barn_tables.SUMMARY_COLUMNS
    assert set(pd.read_csv(tmp_path / "barn_pairs.csv")["reference"]) == {"dwa"}
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary file left


# ----------------------------------------------------------------------------- the hook in run and stats

TINY = textwrap.dedent("""\
    name: tiny_barn
    trials: 4
    algorithms: [astar, improved_astar]
    reference_algorithm: improved_astar
    scenarios:
      - name: s1
        map: {file: scenario1}
        start: [0, 0]
        goal: [29, 29]
    """)


def test_a_run_with_barn_columns_writes_the_barn_outputs_and_stats_rewrites_them(tmp_path, monkeypatch):
    from cli_in_process import main_in_process

    from soadwa_cli import api
    from soadwa_cli.analysis import runs

    real = runs.run_experiment

    def with_barn_columns(cfg, **kwargs):  # what a BARN scenario's rows hold, on a fast global-planner run
        run = real(cfg, **kwargs)
        t = run.trials.copy()
        ok = t["success"].astype(bool) & ~((t["algorithm"] == "astar") & (t["trial"] == 1))
        t["barn_world"], t["barn_run"] = 6 * (t["trial"] // 2), t["trial"] % 2
        t["barn_path_length_m"], t["barn_time_s"] = 10.0, np.where(ok, 12.0 + t["trial"], 100.0)
        t["barn_success"], t["barn_collision"], t["barn_timeout"] = ok, False, ~ok
        t["barn_score"] = np.where(ok, 5.0 / np.clip(t["barn_time_s"], 10, 40), 0.0)
        t["barn_score_4ot"] = np.where(ok, 5.0 / np.clip(t["barn_time_s"], 20, 40), 0.0)
        return replace(run, trials=t)

    monkeypatch.setattr(runs, "run_experiment", with_barn_columns)
    config = tmp_path / "tiny.yaml"
    config.write_text(TINY)
    _, out = api.run_config(config, out=tmp_path / "res", workers=1)
    names = ("barn_summary.csv", "barn_pairs.csv", "barn.md", barn_figure.FIGURE_NAME)
    listed = json.loads((out / "manifest.json").read_text())["files"]
    for name in names:
        assert (out / name).is_file() and name in listed, name
    assert "## BARN" in (out / "summary.md").read_text()
    assert set(pd.read_csv(out / "barn_pairs.csv")["reference"]) == {"improved_astar"}  # the config's reference
    summary = pd.read_csv(out / "barn_summary.csv").set_index("algorithm")
    assert summary.loc["astar", "n_success"] == 3 and summary.loc["improved_astar", "n_success"] == 4

    code, stdout, stderr = main_in_process(["stats", str(out), "--reference", "astar", "--json"])
    assert code == 0, stderr
    assert sorted(json.loads(stdout)["barn_files"]) == sorted(str(out / n) for n in names)
    assert set(pd.read_csv(out / "barn_pairs.csv")["reference"]) == {"astar"}
    assert (out / "stats_pairwise.csv").is_file()
    code, _, stderr = main_in_process(["run", str(config), "--out", str(out), "--force", "--workers", "1"])
    assert code == 0, stderr  # the files stats rewrote are soadwa's: --force replaces the folder


def test_a_run_without_barn_columns_writes_no_barn_file(tmp_path):
    from soadwa_cli import api

    config = tmp_path / "tiny.yaml"
    config.write_text(TINY.replace("trials: 4", "trials: 1"))
    _, out = api.run_config(config, out=tmp_path / "res", workers=1)
    assert not any(p.name.startswith("barn") for p in out.iterdir())
    assert api.barn_files(out) == []


# ----------------------------------------------------------------------------- coverage, failures, clips


def test_barn_md_states_its_worlds_and_runs_against_the_baselines():
    one_world = pd.DataFrame([trial("dwa", 0, r, True, 12.0) for r in range(5)])
    text = barn_report.barn_markdown(barn_tables.barn_summary(one_world), barn_tables.barn_pairs(one_world))
    assert "**Coverage** (all BARN scenarios): 1 world × 5 runs each (5 trials per algorithm)" in text
    assert "the published Gazebo baseline: 50 worlds × 10 runs" in text
    assert "**Not comparable in size**: 1 of BARN's worlds against 50" in text
    assert "| soadwa | dwa | 1 × 5 (5 trials) |" in text


def test_barn_md_lists_the_worlds_that_failed_with_their_outcomes():
    rows = [trial("dwa", 0, r, True, 12.0) for r in range(3)]
    rows += [trial("dwa", 6, 0, False, 100.0, collision=True), trial("dwa", 6, 1, False, 100.0),
             trial("dwa", 6, 2, True, 12.0)]
    failed = barn_tables.barn_failed_worlds(pd.DataFrame(rows))
    assert failed[["barn_world", "runs", "runs_failed", "outcomes"]].values.tolist() == [
        [6, 3, 2, "collision 1, timeout 1"]]
    text = barn_report.barn_markdown(barn_tables.barn_summary(pd.DataFrame(rows)), pd.DataFrame(), failed=failed)
    assert "| barn_test | dwa | 6 | 2 of 3 | collision 1, timeout 1 | none |" in text
    linked = barn_report.barn_markdown(barn_tables.barn_summary(pd.DataFrame(rows)), pd.DataFrame(), failed=failed,
                                       links={"barn_test": "figures/traj_barn_test_trial600.png"})
    assert "| 2 of 3 | collision 1, timeout 1 | [barn_test](figures/traj_barn_test_trial600.png) |" in linked
    ok = barn_tables.barn_failed_worlds(pd.DataFrame(rows[:3]))
    assert "No run failed." in barn_report.barn_markdown(barn_tables.barn_summary(pd.DataFrame(rows[:3])),
                                                         pd.DataFrame(), failed=ok)


def test_the_failed_worlds_link_a_trajectory_figure_when_one_was_drawn(tmp_path):
    rows = [trial("dwa", 0, 0, True, 12.0), trial("dwa", 0, 1, False, 100.0)]
    trials = pd.DataFrame(rows)
    assert "| none |" in barn.write_barn_outputs(trials, tmp_path, figure=False)  # no figures folder yet
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "traj_barn_test_trial0.png").write_bytes(b"")
    (tmp_path / "figures" / "traj_barn_test_trial1.png").write_bytes(b"")  # the failed run's: preferred
    text = barn.write_barn_outputs(trials, tmp_path, figure=False)
    assert "[barn_test](figures/traj_barn_test_trial1.png)" in text


def test_the_clip_columns_are_explained_from_the_data():
    inside = pd.DataFrame([trial("dwa", 0, r, True, 12.0 + r) for r in range(2)])  # OT = 5: T / OT 2.4, 2.6
    s = barn_tables.barn_summary(inside).iloc[0]
    assert (s.n_below_2ot, s.n_above_8ot) == (0, 0) and s.score_barn == pytest.approx(s.score_noclip_barn)
    text = barn_report.barn_markdown(barn_tables.barn_summary(inside), pd.DataFrame())
    assert ("coincide in every row: no successful run took less than 2 OT or more than 8 OT "
            "(T / OT of the successful runs from 2.40 to 2.60)") in text
    fast = pd.DataFrame([trial("dwa", 0, 0, True, 8.0), trial("dwa", 0, 1, True, 45.0)])  # 1.6 OT, 9 OT
    s = barn_tables.barn_summary(fast).iloc[0]
    assert (s.n_below_2ot, s.n_above_8ot) == (1, 1) and s.score_barn != pytest.approx(s.score_noclip_barn)
    text = barn_report.barn_markdown(barn_tables.barn_summary(fast), pd.DataFrame())
    assert "The clip acted in 2 successful run(s): 1 faster than 2 OT" in text and "coincide" not in text
    none = pd.DataFrame([trial("dwa", 0, 0, False, 100.0)])
    assert "no run succeeded" in barn_report.barn_markdown(barn_tables.barn_summary(none), pd.DataFrame())
