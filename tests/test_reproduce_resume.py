"""`reproduce --resume`: an interrupted reproduction skips its finished experiments and resumes
the unfinished one from its checkpoint. Two cheap experiments (global planners only, 2 trials),
no figures and a stand-in report keep it fast; the real reproduction is tested in
test_reproduce.py."""

from __future__ import annotations

import json
import signal

import pandas as pd
import pytest

from soadwa_cli.analysis import reproduce as rp
from soadwa_cli.errors import Interrupted, InputError


@pytest.fixture
def small_reproduction(monkeypatch):
    monkeypatch.setattr(rp, "EXPERIMENTS", [("Table 1", "table1_random_astar"), ("Table 3", "table3_ablation_astar")])
    monkeypatch.setattr(rp, "report_markdown", lambda rep, trials, quick, figs: f"report of {sorted(rep.folders)}\n")
    from soadwa_cli.analysis import runs

    calls = []
    original = runs.run_into

    def counting(rf, cfg, *args, **kwargs):
        calls.append(cfg.name)
        return original(rf, cfg, *args, **kwargs)

    monkeypatch.setattr(runs, "run_into", counting)
    return calls


def test_an_interrupted_reproduction_resumes_where_it_stopped(tmp_path, small_reproduction):
    out = tmp_path / "rep"
    seen = []

    def stop_in_table3(label, done, total):
        seen.append((label, done))
        if label == "Table 3" and done >= 2:
            raise Interrupted(signal.SIGINT)

    with pytest.raises(Interrupted) as info:
        rp.reproduce(out, trials=2, workers=1, figures=False, progress=stop_in_table3)
    assert info.value.total == 2 * 2 + 2 * 2 and info.value.done == 4 + 2
    assert not out.exists() and (tmp_path / ".rep.partial" / "table1_random_astar" / "manifest.json").is_file()
    t1_manifest = (tmp_path / ".rep.partial" / "table1_random_astar" / "manifest.json").read_bytes()

    with pytest.raises(InputError, match="other settings"):
        rp.reproduce(out, trials=3, workers=1, figures=False, resume=True)

    small_reproduction.clear()
    rep = rp.reproduce(out, trials=2, workers=1, figures=False, resume=True)
    assert small_reproduction == ["table3_ablation_astar"]  # Table 1 was not run again
    assert (out / "table1_random_astar" / "manifest.json").read_bytes() == t1_manifest
    t3 = json.loads((out / "table3_ablation_astar" / "manifest.json").read_text())
    assert t3["resume"]["resumed"] and t3["resume"]["trials_from_checkpoint"] == 2
    n_algorithms = len(rp.load_config("table3_ablation_astar").algorithms)
    assert len(pd.read_csv(out / "table3_ablation_astar" / "trials.csv")) == 2 * 2 * n_algorithms
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["resume"] == {"resumed": True, "experiments_skipped": 1}
    assert (out / "report.md").read_text().startswith("report of")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]
    assert set(rep.folders) == {"table1_random_astar", "table3_ablation_astar"}


# ----------------------------------------------------------------------------- run --resume

TINY = """\
name: tiny
trials: 4
algorithms: [astar]
scenarios:
  - name: s1
    map: {file: scenario1}
    start: [0, 0]
    goal: [29, 29]
"""


@pytest.fixture
def trials_run(monkeypatch) -> list:
    """The trials actually run in this process, in order (runner.run_trial wrapped; with one worker
    the trials run here)."""
    from soadwa_cli.experiments import runner

    calls = []
    original = runner.run_trial

    def counting(cfg, key, *args, **kwargs):
        calls.append((key.scenario_index, key.trial))
        return original(cfg, key, *args, **kwargs)

    monkeypatch.setattr(runner, "run_trial", counting)
    return calls


def _interrupted_run(tmp_path, after: int = 2):
    """A run of 4 trials to tmp_path/res interrupted once `after` trials are finished."""
    from soadwa_cli import api

    config = tmp_path / "tiny.yaml"
    config.write_text(TINY)

    def stop(done, total):
        if done >= after:
            raise Interrupted(signal.SIGINT)

    with pytest.raises(Interrupted):
        api.run_config(config, workers=1, out=tmp_path / "res", progress=stop)
    return config


def test_a_resume_reruns_no_finished_trial(tmp_path, trials_run):
    from cli_in_process import main_in_process

    config = _interrupted_run(tmp_path)
    first = list(trials_run)
    assert first == [(0, 0), (0, 1)]
    trials_run.clear()
    rc, out, err = main_in_process(["run", str(config), "--workers", "1", "--out", str(tmp_path / "res"),
                                    "--resume", "--json"])
    assert rc == 0, err
    assert trials_run == [(0, 2), (0, 3)]  # the two unfinished ones, each once
    summary = json.loads(out)
    assert summary["resumed"] is True and summary["trials_from_checkpoint"] == 2
    trials = pd.read_csv(tmp_path / "res" / "trials.csv")
    assert sorted(trials["trial"]) == [0, 1, 2, 3]


def test_a_resume_with_a_changed_config_key_is_refused(tmp_path, trials_run):
    from cli_in_process import main_in_process

    config = _interrupted_run(tmp_path)
    stage = tmp_path / ".res.partial"
    checkpoint = {p.name: p.read_bytes() for p in (stage / ".soadwa").rglob("*") if p.is_file() and
                  p.name != "owner.json"}
    trials_run.clear()
    rc, out, err = main_in_process(["run", str(config), "--workers", "1", "--out", str(tmp_path / "res"),
                                    "--resume", "--set", "robot.radius_m=0.2"])
    assert rc == 2 and out == "", err
    line = err.strip().splitlines()[-1]
    assert "different config" in line and "robot.radius_m=0.2" in line, line
    assert trials_run == []
    assert {p.name: p.read_bytes() for p in (stage / ".soadwa").rglob("*") if p.is_file() and
            p.name != "owner.json"} == checkpoint  # kept as it was, for the right --resume
    assert not (tmp_path / "res").exists()


def test_an_interrupted_run_over_finished_results_still_resumes(tmp_path, trials_run):
    """A run with --force over a finished folder, interrupted: without --resume it is refused (the
    checkpoint kept); with --resume it continues and replaces the old results."""
    from cli_in_process import main_in_process
    from soadwa_cli import api

    config = tmp_path / "tiny.yaml"
    config.write_text(TINY)
    out = tmp_path / "res"
    api.run_config(config, workers=1, seed=1, out=out)

    def stop(done, total):
        if done >= 3:
            raise Interrupted(signal.SIGINT)

    with pytest.raises(Interrupted):
        api.run_config(config, workers=1, seed=2, out=out, force=True, progress=stop)
    assert json.loads((out / "manifest.json").read_text())["base_seed"] == 1
    trials_run.clear()
    args = ["run", str(config), "--workers", "1", "--seed", "2", "--out", str(out)]
    rc, _, err = main_in_process(args)
    assert rc == 2 and "already holds finished results" in err and "--resume" in err, err
    assert trials_run == [] and (tmp_path / ".res.partial").is_dir()
    rc, _, err = main_in_process(args + ["--resume"])
    assert rc == 0, err
    assert trials_run == [(0, 3)]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["base_seed"] == 2 and manifest["resume"]["trials_from_checkpoint"] == 3
