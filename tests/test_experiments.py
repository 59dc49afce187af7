"""Tests for the experiment runner and the result files: reproducibility across worker counts,
the trials.csv columns, the summary statistics and the manifest."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soadwa_cli import api
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.runner import TIMING_COLUMNS, run_experiment
from soadwa_cli.metrics import MetricThresholds

REQUIRED_COLUMNS = ["scenario", "map", "algorithm", "trial", "seed", "success", "outcome", "path_points",
                    "turning_points", "nonsmooth_turning_points", "total_turning_angle_deg", "path_length_m",
                    "planning_time_s"]
ALGORITHMS = ["astar", "astar_pruned", "improved_astar"]


@pytest.fixture(scope="module")
def module_tmp(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("experiments")


@pytest.fixture(scope="module")
def config_path(module_tmp: Path, small_config_text: str) -> Path:
    path = module_tmp / "small.yaml"
    path.write_text(small_config_text)
    return path


@pytest.fixture(scope="module")
def runs(config_path: Path, module_tmp: Path) -> dict:
    """The small config run through the API with 1 and with 2 workers."""
    out = {}
    for workers in (1, 2):
        run, folder = api.run_config(config_path, workers=workers, out=module_tmp / f"res_w{workers}")
        out[workers] = (run, folder)
    return out


def _csv_without_timing(path: Path) -> bytes:
    """trials.csv with the timing columns removed, as bytes (the values as written, not re-parsed)."""
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    keep = [i for i, name in enumerate(header) if name not in TIMING_COLUMNS]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows:
        writer.writerow([row[i] for i in keep])
    return buf.getvalue().encode()


def test_run_experiment_same_frames_for_1_and_2_workers(config_path: Path):
    cfg = load_config(config_path)
    one = run_experiment(cfg, workers=1)
    two = run_experiment(cfg, workers=2)
    assert one.workers == 1 and two.workers == 2
    a = one.trials.drop(columns=TIMING_COLUMNS)
    b = two.trials.drop(columns=TIMING_COLUMNS)
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 2 * 4 * 3
    # rows in (scenario, trial, algorithm) order
    assert list(a["scenario"].iloc[::12]) == ["random_small", "fixed_scenario1"]
    assert list(a["algorithm"].iloc[:3]) == ALGORITHMS
    assert list(a["trial"].iloc[:12:3]) == [0, 1, 2, 3]
    assert (one.trials["planning_time_s"] > 0).all()


def test_trials_content(runs):
    run, _ = runs[1]
    t = run.trials
    assert t["success"].all(), t[~t["success"]]
    assert set(t["outcome"]) == {"found"}
    # the random scenario draws a new map each trial; the fixed one always the same map
    rnd = t[t["scenario"] == "random_small"]
    fixed = t[t["scenario"] == "fixed_scenario1"]
    assert (fixed["map"] == "scenario1").all()
    assert rnd["seed"].nunique() == 4 and fixed["seed"].nunique() == 4
    # every algorithm of a trial sees the same world (same seed and map)
    assert (t.groupby(["scenario", "trial"])["seed"].nunique() == 1).all()
    # the deterministic planners give the same path on the fixed map every trial
    for alg in ALGORITHMS:
        vals = fixed[fixed["algorithm"] == alg][["path_points", "turning_points", "path_length_m"]]
        assert (vals.nunique() == 1).all()
    # the seeds follow the documented scheme, written out by hand here (not through the runner's
    # own seed function): SeedSequence(base_seed).spawn(n_scenarios)[s].spawn(trials)[i], first word
    cfg = run.config
    for s in range(2):
        for i in range(4):
            chain = np.random.SeedSequence(7).spawn(2)[s].spawn(4)[i]
            expected = int(chain.generate_state(1, dtype=np.uint32)[0])
            got = t[(t["scenario"] == cfg.scenarios[s].name) & (t["trial"] == i)]["seed"].iloc[0]
            assert got == expected
    # and the random map of trial i is the one its stream draws first
    from soadwa_cli.grids.random_maps import random_map

    rng = np.random.default_rng(np.random.SeedSequence(7).spawn(2)[0].spawn(4)[2])
    grid = random_map(12, 12, 20, (0, 0), (11, 11), rng, clearance=0.3)
    astar_len = rnd[(rnd["trial"] == 2) & (rnd["algorithm"] == "astar")]["path_length_m"].iloc[0]
    from soadwa_cli.global_planning import plan_global

    assert plan_global(grid, (0, 0), (11, 11), "astar", 4, 0.3).astar_cost_m == pytest.approx(astar_len)


def test_result_files(runs):
    _, folder = runs[1]
    for name in ("trials.csv", "summary.csv", "summary.md", "manifest.json"):
        assert (folder / name).is_file(), name
    trials = pd.read_csv(folder / "trials.csv")
    for col in REQUIRED_COLUMNS:
        assert col in trials.columns, col
    assert len(trials) == 24
    md = (folder / "summary.md").read_text()
    assert "random_small" in md and "fixed_scenario1" in md and "±" in md


def test_trials_csv_identical_across_workers(runs):
    one = _csv_without_timing(runs[1][1] / "trials.csv")
    two = _csv_without_timing(runs[2][1] / "trials.csv")
    assert one == two
    # the timing column is there in the file itself
    assert "planning_time_s" in (runs[1][1] / "trials.csv").read_text().splitlines()[0].split(",")


def test_summary_std_ddof1(runs):
    run, folder = runs[1]
    summary = pd.read_csv(folder / "summary.csv")
    trials = run.trials
    checked = 0
    for (scen, alg), g in trials.groupby(["scenario", "algorithm"]):
        for metric in ("path_length_m", "turning_points", "total_turning_angle_deg", "path_points"):
            vals = g.loc[g["success"], metric].astype(float).to_numpy()
            row = summary[(summary["scenario"] == scen) & (summary["algorithm"] == alg)
                          & (summary["metric"] == metric)]
            assert len(row) == 1
            assert row["n"].iloc[0] == len(vals)
            assert row["mean"].iloc[0] == pytest.approx(vals.mean())
            assert row["std"].iloc[0] == pytest.approx(np.std(vals, ddof=1), abs=1e-12)
            checked += 1
    assert checked == 2 * 3 * 4
    # the random scenario varies, so ddof matters there
    rnd = summary[(summary["scenario"] == "random_small") & (summary["metric"] == "path_length_m")
                  & (summary["algorithm"] == "improved_astar")]
    assert rnd["std"].iloc[0] > 0
    for (scen, alg), g in trials.groupby(["scenario", "algorithm"]):  # (the failing case: test_claims.py)
        rate = summary[(summary["scenario"] == scen) & (summary["algorithm"] == alg)]["success_rate"]
        assert (rate == g["success"].mean()).all()


def test_manifest(runs):
    run, folder = runs[2]
    m = json.loads((folder / "manifest.json").read_text())
    assert m["config"]["name"] == "small_test"
    assert m["config"]["trials"] == 4 and m["config"]["algorithms"] == ALGORITHMS
    assert [s["name"] for s in m["config"]["scenarios"]] == ["random_small", "fixed_scenario1"]
    assert m["base_seed"] == 7 and m["trials"] == 4
    assert set(m["trial_seeds"]) == {"random_small", "fixed_scenario1"}
    assert all(len(v) == 4 for v in m["trial_seeds"].values())
    assert m["trial_seeds"]["random_small"] == [int(s) for s in
                                                run.trials[run.trials["scenario"] == "random_small"]
                                                .groupby("trial")["seed"].first()]
    assert "seeding" in m
    for pkg in ("python", "numpy", "scipy", "pandas"):
        assert pkg in m["versions"], pkg
    assert m["metric_thresholds"] == MetricThresholds().as_dict()
    assert m["workers"] == 2
    assert m["config_file"].endswith("small.yaml")


def test_no_leftover_partial_folders(runs, module_tmp: Path):
    leftovers = [p.name for p in module_tmp.iterdir() if p.name.endswith(".partial") or ".old-" in p.name]
    assert leftovers == []
    assert sorted(p.name for p in module_tmp.iterdir() if p.is_dir()) == ["res_w1", "res_w2"]


def test_rerun_replaces_results(config_path: Path, tmp_path: Path):
    """A results folder is replaced by the next run to it only with force (never by accident);
    one holding a file soadwa did not write is refused, and with force replaced while that file
    is kept."""
    from soadwa_cli.errors import InputError

    out = tmp_path / "again"
    api.run_config(config_path, workers=1, trials=1, out=out)
    with pytest.raises(InputError, match="already holds finished results"):
        api.run_config(config_path, workers=1, trials=2, out=out)
    assert len(pd.read_csv(out / "trials.csv")) == 1 * 2 * 3  # untouched
    run, folder = api.run_config(config_path, workers=1, trials=2, out=out, force=True)
    assert folder == out and len(pd.read_csv(out / "trials.csv")) == 2 * 2 * 3
    (out / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="notes.txt"):
        api.run_config(config_path, workers=1, trials=1, out=out)
    assert len(pd.read_csv(out / "trials.csv")) == 2 * 2 * 3  # untouched
    api.run_config(config_path, workers=1, trials=1, out=out, force=True)
    assert (out / "notes.txt").read_text() == "mine"
    assert len(pd.read_csv(out / "trials.csv")) == 1 * 2 * 3
    assert [p.name for p in tmp_path.iterdir()] == ["again"]


def test_overrides(config_path: Path, tmp_path: Path):
    run, _ = api.run_config(config_path, workers=1, trials=2, seed=99, out=tmp_path / "o")
    assert run.config.trials == 2 and run.config.base_seed == 99
    assert len(run.trials) == 2 * 2 * 3


def test_an_interrupted_write_leaves_no_results_folder(tmp_path, monkeypatch):
    """An interrupt half-way through writing (here: while summarising) leaves no target folder,
    only the hidden staging folder with the checkpoint (for --resume); an existing folder that is
    not soadwa's is refused before anything runs and left as it was."""
    from soadwa_cli import api
    from soadwa_cli.analysis import reporting
    from soadwa_cli.errors import InputError

    target = tmp_path / "res"

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(reporting, "summarise", boom)
    with pytest.raises(KeyboardInterrupt):
        api.run_config("table3_ablation_astar", trials=1, workers=1, out=target)
    assert not target.exists()
    assert [p.name for p in tmp_path.iterdir()] == [".res.partial"]
    assert (tmp_path / ".res.partial" / ".soadwa" / "checkpoint.jsonl").is_file()
    monkeypatch.undo()
    api.run_config("table3_ablation_astar", trials=1, workers=1, out=target, resume=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]

    other = tmp_path / "other"
    other.mkdir()
    (other / "trials.csv").write_text("old, complete\n")
    with pytest.raises(InputError, match="not a soadwa results folder"):
        api.run_config("table3_ablation_astar", trials=1, workers=1, out=other)
    assert (other / "trials.csv").read_text() == "old, complete\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other", "res"]


CROWD_COLUMNS_CONFIG = """\
name: crowd_columns
trials: 1
algorithms: [astar, dwa]
scenarios:
  - name: empty
    map: {file: scenario1}
  - name: listed
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
  - name: linear_seen
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians: {model: linear, sees_robot: true, walkers: [{a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}]}
  - name: crowd
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: false
      walkers: [{a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}]
      random: {count: 2}
"""


def test_closed_loop_rows_carry_the_scenarios_crowd(tmp_path):
    """pedestrian_model, pedestrians (configured + random walkers) and pedestrians_see_robot come
    from the scenario's config: "none", 0, empty without pedestrians; linear walkers never see the
    robot; global-planner rows have none of them (dynamic scenarios run closed-loop algorithms only)."""
    from soadwa_cli.experiments.runner import CROWD_COLUMNS, TrialKey, crowd_fields, run_trial

    (tmp_path / "c.yaml").write_text(CROWD_COLUMNS_CONFIG)
    cfg = load_config(tmp_path / "c.yaml")
    assert [tuple(crowd_fields(sc).values()) for sc in cfg.scenarios] == [
        ("none", 0, ""), ("linear", 1, False), ("linear", 1, False), ("social_force", 3, False)]
    rows = {r["algorithm"]: r for r in run_trial(cfg, TrialKey(3, 0)).rows}
    assert {c: rows["dwa"][c] for c in CROWD_COLUMNS} == {"pedestrian_model": "social_force", "pedestrians": 3,
                                                          "pedestrians_see_robot": False}
    static = {r["algorithm"]: r for r in run_trial(cfg, TrialKey(0, 0)).rows}
    assert [static["dwa"][c] for c in CROWD_COLUMNS] == ["none", 0, ""]
    assert not set(CROWD_COLUMNS) & set(static["astar"])
