"""End to end: `soadwa reproduce --quick` writes every table, stats file, figure and the report."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest

from docs_tools import docs_tools

from soadwa_cli.analysis import paper
from soadwa_cli.analysis.reproduce import reproduce
from soadwa_cli.analysis.reproduction import EXPERIMENTS, PLOT_LATER

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "reproduction"
    return reproduce(out, quick=True, workers=2)


def test_every_experiment_folder_is_complete(reproduction):
    for _, name in EXPERIMENTS:
        folder = reproduction.out_dir / name
        for f in ("trials.csv", "summary.csv", "summary.md", "manifest.json", "stats_anova.csv",
                  "stats_pairwise.csv", "trajectories.npz"):
            assert (folder / f).is_file(), (name, f)
        trials = pd.read_csv(folder / "trials.csv")
        assert set(trials["trial"]) == {0, 1, 2}
        manifest = json.loads((folder / "manifest.json").read_text())
        assert manifest["trials"] == 3 and manifest["trial_seeds"]
        figures = sorted((folder / "figures").glob("*.png"))
        if name in PLOT_LATER:  # its density figures only; the report says how to draw the rest
            assert figures and all(f.name.startswith("crowd_density_") for f in figures), name
        else:
            assert any(f.name.startswith("box_") for f in figures), name
            assert any(f.name.startswith("traj_") for f in figures), name
        for fig in figures:
            assert fig.read_bytes()[:8] == PNG
        assert (reproduction.out_dir / f"{name}.md").is_file()
    assert not list(reproduction.out_dir.parent.glob(".*partial*"))


def test_the_docs_table3_figures_equal_this_run(reproduction):
    """Table 3's planners are deterministic (every trial plans the same path), so this quick run
    gives the full run's rows: every figure of the docs tagged reproduction.table3.* (the rows and
    the pruning reading's criterion, docs/measured/reproduction.json) is checked against it."""
    dn, ex = docs_tools()
    fresh = ex.table3_values(reproduction.out_dir)
    tags = [t for doc in dn.DOCS for t in dn.tags(doc) if t.key.startswith("reproduction.table3.")]
    assert len(tags) >= 20
    for tag in tags:
        assert dn.as_written(fresh[tag.key.removeprefix("reproduction.")], tag.text) == tag.text, tag


def test_comparison_covers_every_article_cell(reproduction):
    cmp_ = pd.read_csv(reproduction.out_dir / "comparison.csv")
    cells = paper.paper_tables()
    article = cmp_[cmp_["method"] == "article"]
    assert len(article) == len(cells)
    assert article[["table", "scenario", "algorithm", "metric"]].astype(str).values.tolist() == \
        cells[["table", "scenario", "algorithm", "metric"]].astype(str).values.tolist()
    # every cell found its counterpart in our runs (a scenario, an algorithm and a metric we ran)
    assert (article["our_success_rate"].notna()).all(), article[article["our_success_rate"].isna()]
    # soadwa's rows: only for algorithms with a *_plus twin, named as such
    plus = cmp_[cmp_["method"] == "soadwa"]
    assert len(plus) and plus["our_algorithm"].str.endswith("_plus").all()
    assert set(plus["our_algorithm"]) == {"improved_astar_plus", "astar_pruned_plus", "soa_dwa_plus"}
    # a cell checked by hand: Table 3, scenario1, traditional A* length. A 4-connected path from
    # (0, 0) to (29, 29) is 58 m; the article reports 57.2 m, so the difference is +1.3986 %.
    cell = article[(article["table"] == 3) & (article["scenario"] == "scenario1")
                   & (article["algorithm"] == "baseline_astar") & (article["metric"] == "path_length_m")].iloc[0]
    assert cell["our_mean"] == pytest.approx(58.0) and cell["paper_mean"] == pytest.approx(57.2)
    assert cell["diff_pct"] == pytest.approx(100 * 0.8 / 57.2)
    assert cell["our_success_rate"] == 1.0 and cell["our_n"] == 3


def test_every_claim_is_evaluated(reproduction):
    claims = pd.read_csv(reproduction.out_dir / "claims.csv")
    ids = list(claims["claim"])
    assert [c for c in ids if c != "c31-planning"] == list(paper.paper_claims()["claim"])
    assert ids[ids.index("c31") + 1] == "c31-planning"
    # one claim checked by hand from the trials: c10, SOA-DWA vs A* total turning in scenario2
    t5 = pd.read_csv(reproduction.out_dir / "table5_soa_dwa" / "trials.csv")
    sel = t5[(t5["scenario"] == "s2_static_known") & t5["success"]]
    m = sel.groupby("algorithm")["total_turning_angle_deg"].mean()
    c10 = claims.set_index("claim").loc["c10"]
    assert c10["our_change_pct"] == pytest.approx(100 * (m["soa_dwa"] - m["astar"]) / m["astar"])
    assert c10["soadwa_our_change_pct"] == pytest.approx(100 * (m["soa_dwa_plus"] - m["astar"]) / m["astar"])
    assert bool(c10["direction_holds"]) == (m["soa_dwa"] < m["astar"])
    for col in ("algorithm_success_rate", "baseline_success_rate", "weak", "soadwa_direction_holds"):
        assert col in claims.columns


def test_claims_that_hold_by_construction(reproduction):
    t3 = pd.read_csv(reproduction.out_dir / "table3_ablation_astar" / "trials.csv")
    wide = t3.pivot_table(index=["scenario", "trial"], columns="algorithm", values="path_length_m")
    assert (wide["astar_pruned"] <= wide["astar"] + 1e-9).all()  # pruning never lengthens the A* path
    assert (wide["astar_pruned_plus"] <= wide["astar_pruned"] + 1e-9).all()  # shortest <= two passes
    points = t3.pivot_table(index=["scenario", "trial"], columns="algorithm", values="path_points")
    assert (points["astar_pruned"] < points["astar"]).all()
    # soadwa's method leaves no non-smooth turning point on the fixed maps, in plans and in drives
    improved = t3[t3["algorithm"] == "improved_astar_plus"]
    assert improved["success"].all() and (improved["nonsmooth_turning_points"] == 0).all()
    t5 = pd.read_csv(reproduction.out_dir / "table5_soa_dwa" / "trials.csv")
    # ... in every drive that follows its first plan (a replan or a spin may turn the robot round:
    # the curvature limit then gives way, as it does when no moving candidate is left)
    driven = t5[(t5["algorithm"] == "soa_dwa_plus") & t5["success"] & (t5["replans"] == 0) & (t5["recoveries"] == 0)]
    assert len(driven) and (driven["nonsmooth_turning_points"] == 0).all()
    for _, name in EXPERIMENTS[2:]:
        t = pd.read_csv(reproduction.out_dir / name / "trials.csv")
        ok = t[t["success"] & t["min_clearance_m"].notna()]
        assert (ok["min_clearance_m"] >= 0).all(), name  # no successful episode touched anything


def test_report_names_tables_claims_and_figures(reproduction):
    text = (reproduction.out_dir / "report.md").read_text()
    for label, _ in EXPERIMENTS:
        assert f"## {label}" in text
    assert "## Claims" in text and "## Parameters" in text
    assert "![" in text and ".png)" in text
    for link in [line.split("](")[1].rstrip(")") for line in text.splitlines() if line.startswith("![")]:
        assert (reproduction.out_dir / link).is_file(), link


def test_the_crowd_experiment_has_its_section_figure_and_quick_subset(reproduction):
    from soadwa_cli.analysis.reproduction import QUICK_REASON, QUICK_SCENARIOS

    folder = reproduction.out_dir / "crowd_density"
    trials = pd.read_csv(folder / "trials.csv")
    quick = QUICK_SCENARIOS["crowd_density"]
    assert list(dict.fromkeys(trials["scenario"])) == list(quick)
    # nav2's controllers only with --field-planners (the main job stays the article's algorithms)
    assert set(trials["algorithm"]) == {"dwa", "soa_dwa", "soa_dwa_plus"}
    manifest = json.loads((folder / "manifest.json").read_text())
    left_out = manifest["config"]["skipped_scenarios"]
    assert len(left_out) == 40 - len(quick) and {r["reason"] for r in left_out} == {QUICK_REASON}
    assert manifest["pedestrian_models"] == {"ran": ["linear", "social_force"], "left_out": []}
    # the kept scenarios have the full config's seeds (their places as written)
    from soadwa_cli.experiments.config import load_config
    from soadwa_cli.experiments.runner import trial_seed, trial_seed_sequence

    names = [sc.name for sc in load_config("crowd_density", validate_maps=False).scenarios]
    for name in quick:
        seeds = manifest["trial_seeds"][name]
        assert seeds == [trial_seed(trial_seed_sequence(2025, 40, names.index(name), 3, i)) for i in range(3)]
    assert (folder / "figures" / "crowd_density_scenario1.png").read_bytes()[:8] == PNG
    text = (reproduction.out_dir / "report.md").read_text()
    assert "With --quick, `crowd_density` runs 4 of its scenarios" in text.split("## Two methods")[0]
    section = text.split("## Beyond the article: crowds: crowd_density")[1].split("\n## ")[0]
    assert "**not an article table**" in section and "### Map scenario1" in section
    assert "![crowd_density_scenario1](crowd_density/figures/crowd_density_scenario1.png)" in section
    for variant in ("linear", "social force, robot seen"):
        for density in (2, 16):
            assert sum(line.startswith(f"| {variant} | {density} | ") for line in section.splitlines()) == 3


def test_cli_reproduce_quick_rejects_bad_trials(run_cli):
    rc, _, err = run_cli("reproduce", "--trials", "0")
    assert rc == 2 and "trials" in err and "Traceback" not in err


def test_reproduction_has_a_manifest_and_its_json_summary(reproduction):
    from soadwa_cli.cli.runs import reproduction_json
    from soadwa_cli.outputs.contents import owned_files

    manifest = json.loads((reproduction.out_dir / "manifest.json").read_text())
    assert manifest["tool"] == "soadwa" and manifest["kind"] == "reproduction" and manifest["quick"] is True
    assert set(manifest["files"]) == owned_files(reproduction.out_dir)
    assert "report.md" in manifest["files"] and "table5_soa_dwa/trials.csv" in manifest["files"]
    data = json.loads(json.dumps(reproduction_json(reproduction)))
    assert data["status"] == "ok" and set(data["experiments"]) == {name for _, name in EXPERIMENTS}
    assert data["claims"]["total"] == len(paper.paper_claims()) + 1 == len(data["claim_verdicts"])  # c31 twice
    assert 0 < data["soadwa_claims"]["total"] < data["claims"]["total"]
    assert sum(data["claims"][k] for k in ("hold", "do_not_hold", "undecided")) == data["claims"]["total"]
    assert all(v["direction_holds"] in (True, False, None) for v in data["claim_verdicts"])
    # the wall time split at the end of the last trial (issue 23: the part after it is <= 5 s warm)
    for record in (manifest, data):
        for key in ("trials_wall_s", "after_trials_s"):
            assert isinstance(record[key], float) and record[key] >= 0, (key, record[key])
        assert record["trials_wall_s"] + record["after_trials_s"] == pytest.approx(record["wall_time_s"], abs=2e-3)
    assert reproduction.trials_wall_s > 0 and reproduction.after_trials_s >= 0


def test_what_was_made_while_the_trials_ran_is_what_the_trials_give(reproduction, tmp_path):
    """With its own process pool, reproduce makes each experiment's statistics and figures scenario
    by scenario while the trials run (scenario_jobs) and takes them where they are the same: the
    written statistics and figures are those computed and drawn afresh from trials.csv."""
    from soadwa_cli.analysis.plots import plot_results
    from soadwa_cli.analysis.stats import read_and_compute

    for label, name in EXPERIMENTS:
        folder = reproduction.out_dir / name
        reference = json.loads((folder / "manifest.json").read_text())["config"].get("reference_algorithm")
        _, anova, pairwise = read_and_compute(folder, reference=reference)
        assert anova.to_csv(index=False, lineterminator="\n") == (folder / "stats_anova.csv").read_text(), name
        assert pairwise.to_csv(index=False, lineterminator="\n") == (folder / "stats_pairwise.csv").read_text(), name
    for name in ("table5_soa_dwa", "crowd_density"):  # per-scenario figures; the crowd's density figures only
        folder = reproduction.out_dir / name
        fresh = plot_results(folder, out_dir=tmp_path / name)
        if name in PLOT_LATER:
            fresh = [p for p in fresh if p.name.startswith("crowd_density_")]
        assert fresh and sorted(p.name for p in fresh) == sorted(p.name for p in (folder / "figures").glob("*.png"))
        for p in fresh:
            assert p.read_bytes() == (folder / "figures" / p.name).read_bytes(), (name, p.name)


def test_the_report_says_how_to_draw_the_figures_left_to_plot(reproduction):
    text = (reproduction.out_dir / "report.md").read_text()
    for name in PLOT_LATER:
        assert f"`soadwa plot {reproduction.out_dir.as_posix()}/{name}`" in text


def test_a_density_figure_drawn_ahead_is_taken_where_its_rows_are_the_same(reproduction, tmp_path, monkeypatch):
    """reproduce draws a crowd map's density figure once the map's scenarios are done (scenario_jobs);
    the run's files then take it where the map's rows of the density table have the same digest."""
    from soadwa_cli.analysis import plots
    from soadwa_cli.analysis.crowd_tables import crowd_density_table, design_of
    from soadwa_cli.analysis.scenario_jobs import density_job

    folder = reproduction.out_dir / "crowd_density"
    text = (folder / "trials.csv").read_text()
    drawn = density_job(text, str(tmp_path / "ahead"))
    assert [Path(p).name for p in drawn.values()] == ["crowd_density_scenario1.png"]
    assert Path(next(iter(drawn.values()))).read_bytes() == (folder / "figures" / "crowd_density_scenario1.png").read_bytes()
    trials = pd.read_csv(folder / "trials.csv")
    table = crowd_density_table(trials, design_of(trials, []))
    monkeypatch.setattr(plots, "crowd_density_figure", lambda *a, **k: pytest.fail("drawn again"))
    paths = plots.density_figures(table, tmp_path / "out", drawn=drawn)
    assert [p.name for p in paths] == ["crowd_density_scenario1.png"] and paths[0].is_file()
    changed = table.copy()
    changed.loc[0, "success_rate"] = 0.5
    with pytest.raises(pytest.fail.Exception, match="drawn again"):
        plots.density_figures(changed, tmp_path / "out2", drawn=density_job(text, str(tmp_path / "again")))


def test_the_report_parts_made_as_experiments_finish_are_those_the_report_makes(reproduction):
    """Each experiment's slow report parts (why trials fail, collisions, planned turning, the crowd
    tables) are made as it finishes; the report made from scratch is the same, but for its time."""
    from dataclasses import replace

    from soadwa_cli.analysis.report import report_markdown

    assert set(reproduction.report_parts) == {name for _, name in EXPERIMENTS}
    figures = {name: sorted((reproduction.out_dir / name / "figures").glob("*.png")) for _, name in EXPERIMENTS}
    again = report_markdown(replace(reproduction, sources=None, report_parts=None), 3, True, figures)
    written = (reproduction.out_dir / "report.md").read_text()
    assert written.startswith("# SOA-DWA reproduction report\n\nMade by `soadwa reproduce --quick`")
    assert again.split("\n", 3)[3] == written.split("\n", 3)[3]


def test_report_explains_why_trials_fail(reproduction):
    text = (reproduction.out_dir / "report.md").read_text()
    assert "## Why trials fail" in text
    section = text.split("## Why trials fail")[1].split("## Parameters")[0]
    for _, name in EXPERIMENTS:
        t = pd.read_csv(reproduction.out_dir / name / "trials.csv")
        for (scenario, algorithm), failed in t[~t["success"]].groupby(["scenario", "algorithm"]):
            n = int(((t["scenario"] == scenario) & (t["algorithm"] == algorithm)).sum())
            assert f"| {scenario} / {algorithm} | {len(failed)} of {n} failed: " in section, (name, scenario)
    rooms = text.split("## Beyond the article: local minima")[1].split("\n## ")[0]
    assert "Figure 15 gives percentages only" not in rooms
    failing = text.split("### Claims that do not hold")[1].split("\n## ")[0]
    assert "against the article's n/a %" not in failing
    if "- **c31-planning**" in failing:  # the article gives c31 no percentage
        assert "the article gives the direction only, no percentage" in failing.split("- **c31-planning**")[1]


def test_why_trials_fail_counts_causes_and_gives_the_evidence():
    from soadwa_cli.analysis.failure_report import FAILURE_EXPLANATIONS, why_trials_fail

    rows = [dict(scenario="lab", algorithm="soa_dwa", trial=i, success=True, outcome="reached") for i in range(3)]
    rows += [dict(scenario="lab", algorithm="soa_dwa", trial=3 + i, success=False, outcome="stuck",
                  failure_x=30.1, failure_y=18.0, local_goal_x=42.0, local_goal_y=18.0, mean_speed_mps=0.3 + i / 100,
                  dominant_term="goal-directed")
             for i in range(2)]
    rows += [dict(scenario="lab", algorithm="soa_dwa", trial=5, success=False, outcome="collision",
                  collision_with="pedestrian 1", robot_moving_at_contact=False, braking_at_contact=True,
                  robot_speed_at_contact_mps=0.0, pedestrian_walking_for_s=2.5, pedestrian_began="turned round",
                  pedestrian_bearing_deg=170.0)]
    lines = why_trials_fail({"table6_lab": pd.DataFrame(rows)})
    text = "\n".join(lines)
    assert ("| Table 6 | lab / soa_dwa | 3 of 6 failed: 2 stuck, dominant term goal-directed, 1 collision with a "
            "pedestrian, robot stopped | ") in text
    assert "hit pedestrian 1 x1; moving at contact 0 of 1 (speed 0.00 m/s), braking 1" in text
    assert "the pedestrian had turned round 2.5 s before x1, at bearing +170 deg" in text
    assert ("stopped at (30, 18) x2; local goal (42, 18) x2, 11.9 m away; mean speed over the stuck window 0.30 to "
            "0.31 m/s") in text
    assert FAILURE_EXPLANATIONS[("table6_lab", "soa_dwa")].text in text
    assert why_trials_fail({"table6_lab": pd.DataFrame(rows[:3])}) == lines[:4]  # nothing failed: no list


def test_readings_add_the_sensitivity_folder_and_section_reusing_the_reproduction(reproduction):
    """reproduce --readings (run last in this module: it adds to the module's reproduction)."""
    import json

    from soadwa_cli.analysis.reproduce_readings import SECTION_MARK, add_readings

    res = add_readings(reproduction, quick=True, workers=2, details=["dwa_heading_target"], factorial=False)
    assert res.counts.trials_reused_from_run > 0  # the default's trials are the reproduction's
    out = reproduction.out_dir
    for name in ("sensitivity.csv", "sensitivity_classes.csv", "sensitivity.md", "manifest.json"):
        assert (out / "sensitivity" / name).is_file()
    report = (out / "report.md").read_text()
    assert report.count(SECTION_MARK) == 1 and "## Every claim under every reading" in report
    assert "SPEC" not in report
    for link in re.findall(r"\]\((sensitivity/[^)]+)\)", report):
        assert (out / link).is_file(), link
    listed = json.loads((out / "manifest.json").read_text())["files"]
    assert "sensitivity/sensitivity.csv" in listed
    # again (a detail with no alternative: nothing to run, the reproduction's trials are all it needs)
    again = add_readings(reproduction, quick=True, workers=2, details=["spline_knots"], factorial=False)
    assert again.counts.trials_run == 0
    assert (out / "report.md").read_text().count(SECTION_MARK) == 1  # replaced, not added twice
