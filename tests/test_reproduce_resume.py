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
