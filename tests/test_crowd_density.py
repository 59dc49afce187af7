"""The crowd experiment `crowd_density` (issue 15 item 5): its generated config, its scenario list,
`unavailable_models: skip | refuse` without pyrvo, and a tiny run that writes its report section
and its density figure. Bounded: one trial of four small scenarios, in-process."""

from __future__ import annotations

import importlib.util
import json
import resource
from pathlib import Path

import pandas as pd
import pytest

from soadwa_cli.errors import InputError
from soadwa_cli.experiments.config import keep_scenarios, load_config, skipped_note
from soadwa_cli.yaml_loader import read_yaml_file
from soadwa_cli.sim import crowds

ROOT = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"
VARIANTS = ["linear", "sf_seen", "sf_unseen", "orca_seen", "orca_unseen"]


@pytest.fixture(autouse=True)
def bounded_memory():
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (min(6 << 30, hard) if hard > 0 else 6 << 30, hard))
    yield
    resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@pytest.fixture
def no_pyrvo(monkeypatch):
    monkeypatch.setattr(crowds, "orca_available", lambda: False)


@pytest.fixture
def with_pyrvo(monkeypatch):
    """Validation only needs orca to be importable in principle; no trial of it runs here."""
    monkeypatch.setattr(crowds, "orca_available", lambda: True)


def _tool():
    spec = importlib.util.spec_from_file_location("author_crowd_density", ROOT / "tools" / "author_crowd_density.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_committed_config_is_the_generators_output():
    tool = _tool()
    text = (ROOT / "configs" / "crowd_density.yaml").read_text()
    assert tool.render() == text
    assert tool.render() == tool.render()  # deterministic
    assert text.startswith("# Beyond the article") and "tools/author_crowd_density.py" in text.splitlines()[1]
    assert tool.main(["--check"]) == 0


def test_the_forty_scenarios_their_counts_and_the_synced_walkers_first(with_pyrvo):
    cfg = load_config("crowd_density", validate_maps=False)  # (validation draws random walkers: seconds)
    library = read_yaml_file(ROOT / "configs" / "scenarios.yaml")
    names = [sc.name for sc in cfg.scenarios]
    assert names == [f"{m}_{v}_{n}" for m in ("s1", "s2") for v in VARIANTS for n in (2, 4, 8, 16)]
    assert cfg.algorithms == ["dwa", "soa_dwa", "soa_dwa_plus", "dwb", "mppi", "rpp"]
    assert cfg.reference_algorithm == "soa_dwa"
    assert cfg.profile == "article" and cfg.trials >= 10 and cfg.unavailable_models == "skip"
    assert not cfg.skipped_scenarios
    for sc in cfg.scenarios:
        prefix, *variant, density = sc.name.split("_")
        base = library[f"{prefix}_dynamic_unknown"]
        own = base["pedestrians"]
        crowd = sc.crowd_config
        random = crowd.random.count if crowd.random is not None else 0
        assert len(sc.pedestrians) + random == int(density), sc.name
        assert len(sc.pedestrians) == min(int(density), len(own))  # the scenario's own walkers, then random ones
        for ped, given in zip(sc.pedestrians, own):  # in their order, as the library writes them
            assert (list(ped.a), list(ped.b), ped.speed, ped.sync) == (given["a"], given["b"], given["speed"], True)
            assert ped.end == {"once": "stop"}.get(given.get("mode"), "turn_back")
        assert sc.kind == base["kind"] == "dynamic_unknown" and sc.map.file == base["map"]["file"]
        assert (sc.start, sc.goal) == ((0, 0), (29, 29))  # the library's defaults, as for the article's scenarios
        model, sees = {"linear": ("linear", True), "sf_seen": ("social_force", True),
                       "sf_unseen": ("social_force", False), "orca_seen": ("orca", True),
                       "orca_unseen": ("orca", False)}["_".join(variant)]
        assert (crowd.model, crowd.sees_robot, crowd.at_end) == (model, sees, "turn_back")
    s1 = {sc.name: sc for sc in cfg.scenarios}
    assert len(s1["s1_linear_2"].pedestrians) == 2 and s1["s1_linear_2"].crowd_config.random is None
    assert len(s1["s1_orca_seen_16"].pedestrians) == 3 and s1["s1_orca_seen_16"].crowd_config.random.count == 13
    assert len(s1["s2_sf_unseen_4"].pedestrians) == 2 and s1["s2_sf_unseen_4"].crowd_config.random.count == 2


def test_without_pyrvo_skip_leaves_the_orca_scenarios_out_with_their_seeds(no_pyrvo):
    cfg = load_config("crowd_density", validate_maps=False)
    assert [sc.name for sc in cfg.scenarios] == [f"{m}_{v}_{n}" for m in ("s1", "s2") for v in VARIANTS[:3]
                                                 for n in (2, 4, 8, 16)]
    gone = cfg.skipped_scenarios
    assert [r["name"] for r in gone] == [f"{m}_{v}_{n}" for m in ("s1", "s2") for v in VARIANTS[3:]
                                         for n in (2, 4, 8, 16)]
    assert [r["index"] for r in gone] == [*range(12, 20), *range(32, 40)]
    assert {(r["model"], r["package"], r["install"]) for r in gone} == {("orca", "pyrvo", "pip install 'soadwa[crowds]'")}
    # every kept scenario keeps its place as written, so its seeds are the full config's
    assert [cfg.written_index(i) for i in range(len(cfg.scenarios))] == [*range(12), *range(20, 32)]
    note = skipped_note(cfg)
    assert note is not None and "\n" not in note and "pip install 'soadwa[crowds]'" in note and "16" in note
    # the key is validated; refuse gives today's one-line refusal naming the first orca scenario
    with pytest.raises(InputError) as info:
        load_config("crowd_density", validate_maps=False, overrides=["unavailable_models=refuse"])
    msg = str(info.value)
    assert "\n" not in msg and "scenarios[12].pedestrians.model" in msg and "model orca needs pyrvo" in msg
    with pytest.raises(InputError, match="unavailable_models': expected one of refuse, skip"):
        load_config("crowd_density", validate_maps=False, overrides=["unavailable_models=maybe"])
    with pytest.raises(InputError, match="unknown key 'skipped_scenarios'"):
        load_config("crowd_density", validate_maps=False, overrides=["skipped_scenarios=[]"])
    from soadwa_cli import api

    with pytest.raises(InputError, match="'s1_orca_seen_2' needs model orca, and pyrvo is not installed: pip install"):
        api.simulate_once(cfg, scenario="s1_orca_seen_2")


def test_refuse_is_the_default(tmp_path, no_pyrvo):
    text = ("name: t\nalgorithms: [dwa]\ntrials: 1\nscenarios:\n  - name: o\n    kind: dynamic_unknown\n"
            "    map: {file: scenario1}\n    pedestrians: {model: orca, walkers: [{a: [6.0, 1.0], b: [2.0, 5.0]}]}\n")
    (tmp_path / "t.yaml").write_text(text)
    with pytest.raises(InputError, match=r"scenarios\[0\].pedestrians.model': model orca needs pyrvo"):
        load_config(tmp_path / "t.yaml")
    (tmp_path / "t.yaml").write_text(text.replace("trials: 1\n", "trials: 1\nunavailable_models: skip\n"))
    with pytest.raises(InputError, match="every scenario needs a missing package"):
        load_config(tmp_path / "t.yaml")


def test_a_kept_scenario_has_the_same_trial_with_and_without_pyrvo(monkeypatch):
    from dataclasses import replace

    from soadwa_cli.experiments.runner import TrialKey, run_trial

    monkeypatch.setattr(crowds, "orca_available", lambda: True)
    full = keep_scenarios(load_config("crowd_density", validate_maps=False), ["s2_linear_2"], "test")  # 39 left out
    monkeypatch.setattr(crowds, "orca_available", lambda: False)
    skipped = load_config("crowd_density", validate_maps=False)
    i = [sc.name for sc in skipped.scenarios].index("s2_linear_2")
    assert i == 12 and skipped.written_index(i) == full.written_index(0) == 20
    # one algorithm keeps it short; the seeds do not depend on the algorithms
    full, skipped = (replace(c, algorithms=["dwa"]).with_overrides(trials=1) for c in (full, skipped))
    a, b = run_trial(full, TrialKey(0, 0)).rows, run_trial(skipped, TrialKey(i, 0)).rows
    keep = ["algorithm", "seed", "outcome", "steps", "travel_time_s", "min_pedestrian_distance_m"]
    assert [{k: r[k] for k in keep} for r in a] == [{k: r[k] for k in keep} for r in b]


def test_a_tiny_run_writes_the_section_and_the_density_figure(tmp_path, no_pyrvo):
    """One map, densities 2 and 4, linear and social force (and one orca scenario, left out
    without pyrvo), one trial, through the CLI; then the figures and the report section."""
    from cli_in_process import main_in_process

    from soadwa_cli.analysis.plots import plot_results
    from soadwa_cli.analysis.crowd_tables import crowd_density_table, crowd_design, trials_design
    from soadwa_cli.analysis.crowd_report import crowd_section

    data_text = (ROOT / "configs" / "crowd_density.yaml").read_text()
    head, body = data_text.split("scenarios:\n", 1)
    wanted = ["s1_linear_2", "s1_linear_4", "s1_sf_seen_2", "s1_sf_unseen_4", "s1_orca_seen_2"]
    blocks = ["  - name: " + b for b in body.split("  - name: ")[1:]]
    kept = [b for b in blocks if b.split("\n", 1)[0].split(": ")[1] in wanted]
    assert len(kept) == len(wanted)
    config = tmp_path / "tiny.yaml"
    config.write_text(head + "scenarios:\n" + "".join(kept))
    out = tmp_path / "run"
    code, stdout, stderr = main_in_process(["run", str(config), "--trials", "1", "--workers", "1", "--out", str(out),
                                            "--set", "keep_trajectories=1",
                                            "--set", "algorithms=[dwa, soa_dwa, soa_dwa_plus]"])
    assert code == 0, stderr
    notes = [line for line in stderr.splitlines() if line.startswith("note:")]
    assert len(notes) == 1 and "pip install 'soadwa[crowds]'" in notes[0] and "1 scenario(s) of model orca" in notes[0]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["pedestrian_models"]["ran"] == ["linear", "social_force"]
    assert [r["name"] for r in manifest["pedestrian_models"]["left_out"]] == ["s1_orca_seen_2"]
    assert [r["name"] for r in manifest["config"]["skipped_scenarios"]] == ["s1_orca_seen_2"]
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 4 * 3 and set(trials["scenario"]) == set(wanted[:4])
    by_scenario = trials.groupby("scenario", sort=False)[["pedestrian_model", "pedestrians",
                                                          "pedestrians_see_robot"]].first()
    assert by_scenario.reset_index().values.tolist() == [
        ["s1_linear_2", "linear", 2, False], ["s1_linear_4", "linear", 4, False],
        ["s1_sf_seen_2", "social_force", 2, True], ["s1_sf_unseen_4", "social_force", 4, False]]

    # the run wrote the density table, its figure and its section of summary.md itself
    assert {"crowd_density.csv", "figures/crowd_density_scenario1.png"} <= set(manifest["files"])
    assert (out / "figures" / "crowd_density_scenario1.png").read_bytes()[:8] == PNG
    assert not [p for p in (out / "figures").iterdir() if not p.name.startswith("crowd_density")]  # no other figure
    written = pd.read_csv(out / "crowd_density.csv")
    assert len(written) == 4 * 3 and set(written["variant"]) == {"linear", "social force, robot seen",
                                                                 "social force, robot unseen"}
    summary_md = (out / "summary.md").read_text()
    assert "## Crowd density" in summary_md and "### Map scenario1" in summary_md
    assert "![crowd_density_scenario1](figures/crowd_density_scenario1.png)" in summary_md
    assert "| social force, robot unseen | 4 | soa_dwa_plus | " in summary_md
    (out / "crowd_density.csv").unlink()
    code, stdout, stderr = main_in_process(["stats", str(out), "--json"])
    assert code == 0, stderr
    assert json.loads(stdout)["crowd_files"] == [str(out / "crowd_density.csv"),
                                                 str(out / "figures" / "crowd_density_scenario1.png")]
    pd.testing.assert_frame_equal(pd.read_csv(out / "crowd_density.csv"), written)

    figures = plot_results(out, trials=0)  # box plots and the density figure (trajectories: test_reproduce)
    crowd = [f for f in figures if f.name.startswith("crowd_density")]
    assert [f.name for f in crowd] == ["crowd_density_scenario1.png"] and crowd[0].read_bytes()[:8] == PNG
    assert len([f for f in figures if f.name.startswith("box_")]) == 4

    design = crowd_design(manifest["config"]["scenarios"])  # an older trials.csv's design: from the config
    assert trials_design(trials)[["scenario", "map", "variant", "density"]].equals(
        design[["scenario", "map", "variant", "density"]])
    assert design[["scenario", "variant", "density"]].values.tolist() == [
        ["s1_linear_2", "linear", 2], ["s1_linear_4", "linear", 4], ["s1_sf_seen_2", "social force, robot seen", 2],
        ["s1_sf_unseen_4", "social force, robot unseen", 4]]
    table = crowd_density_table(trials, design)
    assert len(table) == 4 * 3 and (table["n"] == 1).all()
    for r in table.to_dict("records"):  # counted from the trials
        row = trials[(trials["scenario"] == design.set_index(["variant", "density"]).loc[
            (r["variant"], r["density"]), "scenario"]) & (trials["algorithm"] == r["algorithm"])].iloc[0]
        assert r["successes"] == int(bool(row["success"])) and r["collisions"] == int(row["outcome"] == "collision")
        if row["success"]:
            assert r["min_pedestrian_distance_m_mean"] == pytest.approx(row["min_pedestrian_distance_m"])
            assert r["close_time_s_mean"] == pytest.approx(row["intimate_time_s"] + row["personal_time_s"])
    text = "\n".join(crowd_section(trials, manifest["config"], figures, tmp_path))
    assert "**not an article table**" in text and "### Map scenario1" in text
    assert "Pedestrian models run: linear, social_force; trials per scenario: 1." in text
    assert "Model orca did **not** run: pyrvo is not installed (`pip install 'soadwa[crowds]'`)" in text
    assert "| social force, robot unseen | 4 | soa_dwa_plus | " in text
    assert "![crowd_density_scenario1](run/figures/crowd_density_scenario1.png)" in text
    rows = [line for line in text.splitlines() if line.startswith("| linear | 2 |")]
    assert len(rows) == 3 and all(line.count("|") == 11 for line in rows)
    header = next(line for line in text.splitlines() if line.startswith("| model, visibility"))
    assert header.count("|") == 11 and text.split(header + "\n")[1].startswith("|---" * 10 + "|\n")


def test_no_density_figure_for_other_runs(tmp_path):
    from soadwa_cli.analysis.crowd_outputs import write_crowd_outputs
    from soadwa_cli.analysis.crowd_tables import crowd_design, is_density_design, trials_design

    list_form = [{"name": "a", "map": {"file": "scenario1"}, "pedestrians": [{}], "crowd": None}]
    assert crowd_design(list_form).empty and not is_density_design(crowd_design(list_form))
    one_each = [{"name": n, "map": {"file": m}, "pedestrians": [{}, {}], "crowd": {"model": "linear", "random": None}}
                for n, m in (("a", "scenario1"), ("b", "scenario2"))]
    assert not is_density_design(crowd_design(one_each))  # one density per map and model
    # from trials.csv's columns: one scenario per density of a model and map (the article's
    # dynamic scenarios) is not the crowd experiment's kind, and nothing is written for it
    rows = pd.DataFrame([{"scenario": n, "map": m, "algorithm": "dwa", "success": True, "outcome": "reached",
                          "pedestrian_model": "linear", "pedestrians": k, "pedestrians_see_robot": False}
                         for n, m, k in (("a", "scenario1", 2), ("b", "scenario2", 4))]
                        + [{"scenario": "c", "map": "scenario1", "algorithm": "dwa", "success": True,
                            "outcome": "reached", "pedestrian_model": "none", "pedestrians": 0,
                            "pedestrians_see_robot": None}])
    assert list(trials_design(rows)["scenario"]) == ["a", "b"] and not is_density_design(trials_design(rows))
    assert write_crowd_outputs(rows, tmp_path, {}) == [] and list(tmp_path.iterdir()) == []
    rows.loc[1, "map"] = "scenario1"  # now one map at densities 2 and 4
    assert is_density_design(trials_design(rows))
