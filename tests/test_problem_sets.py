"""MovingAI problem sets (issue 9 item 2): reading .scen files, the selection, trials.csv's new
columns, the length ratio in the summary, and the bundled benchmark config, whose 8-connected A*
must match every optimal length of both bundled maps."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from soadwa_cli import api
from soadwa_cli.errors import InputError
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.problem_sets import read_scen, select_problems
from soadwa_cli.experiments.runner import TIMING_COLUMNS
from soadwa_cli.grids.formats import load_map, movingai_cell

# 6 x 4, MovingAI rows top to bottom: row 0 is our y = 3
TINY_MAP = "type octile\nheight 4\nwidth 6\nmap\n......\n.@@@..\n......\n@.....\n"
TINY_SCEN = ("version 1\n"
             "0\ttiny.map\t6\t4\t0\t0\t5\t0\t5.00000000\n"        # along the top row
             "1\ttiny.map\t6\t4\t0\t2\t5\t2\t5.00000000\n"
             "1\ttiny.map\t6\t4\t1\t3\t4\t0\t5.41421356\n"        # around the wall: no corner cutting
             "2\ttiny.map\t6\t4\t5\t3\t0\t1\t6.41421356\n"
             "\n"
             "a citation block that is not a problem\n")


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    (tmp_path / "tiny.map").write_text(TINY_MAP)
    (tmp_path / "tiny.scen").write_text(TINY_SCEN)
    return tmp_path


def tiny_config(folder: Path, trials: int = 4, scen: dict | None = None, resolution: float | None = None,
                algorithms=("astar",), connectivity: int = 8) -> Path:
    spec = {"file": "tiny.map"} if resolution is None else {"file": "tiny.map", "resolution": resolution}
    data = {"name": "tiny", "trials": trials, "algorithms": list(algorithms), "global_planner": {"connectivity":
            connectivity}, "robot": {"radius_m": 0.1 if resolution else 0.3},
            "scenarios": [{"name": "tiny", "map": spec, "scen": scen or {"file": "tiny.scen"}}]}
    path = folder / "tiny.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# ----------------------------------------------------------------------------- reading .scen

def test_read_scen_stops_at_the_blank_line_and_reads_crlf(tmp_path, tiny):
    problems = read_scen(tiny / "tiny.scen")
    assert [p.line for p in problems] == [2, 3, 4, 5]
    assert problems[2].bucket == 1 and problems[2].start == (1, 3) and problems[2].goal == (4, 0)
    assert problems[2].optimal == pytest.approx(5.41421356)
    crlf = tmp_path / "crlf.scen"
    crlf.write_bytes(TINY_SCEN.replace("\n", "\r\n").encode())
    assert read_scen(crlf) == problems
    spaces = tmp_path / "spaces.scen"
    spaces.write_text(TINY_SCEN.replace("\t", "   "))
    assert [p.goal for p in read_scen(spaces)] == [p.goal for p in problems]


def test_select_buckets_then_limit(tiny):
    problems = read_scen(tiny / "tiny.scen")
    assert [p.line for p in select_problems(problems, [1, 2], None)] == [3, 4, 5]
    assert [p.line for p in select_problems(problems, [1, 2], 2)] == [3, 4]
    assert [p.line for p in select_problems(problems, None, 1)] == [2]
    assert select_problems(problems, [7], None) == []


@pytest.mark.parametrize("text, expected", [
    ("", "the .scen file is empty"),
    ("version 2\n0\tm\t6\t4\t0\t0\t5\t0\t5\n", "line 1: expected 'version 1'"),
    ("0\tm\t6\t4\t0\t0\t5\t0\t5\n", "line 1: expected 'version 1'"),
    ("version 1\n", "no problems"),
    ("version 1\n0\tm\t6\t4\t0\t0\t5\t0\n", "line 2: expected 9 fields"),
    ("version 1\n0\tm\t6\t4\tx\t0\t5\t0\t5\n", "line 2: start x must be a whole number, got 'x'"),
    ("version 1\n0\tm\t6\t4\t-1\t0\t5\t0\t5\n", "line 2: start x must be in"),
    ("version 1\n0\tm\t6\t4\t0\t0\t5\t0\tnan\n", "line 2: the optimal length must be a finite number"),
    ("version 1\n0\tm\t6\t4\t0\t0\t5\t0\t5\n0\tm\t6\n", "line 3: expected 9 fields"),
])
def test_bad_scen_files(tmp_path, text, expected):
    path = tmp_path / "bad.scen"
    path.write_text(text)
    with pytest.raises(InputError, match=expected) as info:
        read_scen(path)
    assert str(path) in str(info.value)
    (tmp_path / "bin.scen").write_bytes(b"version 1\n\xff\n")
    with pytest.raises(InputError, match="not UTF-8"):
        read_scen(tmp_path / "bin.scen")


# ----------------------------------------------------------------------------- configs with a problem set

def test_problem_set_trials_rows_and_summary(tiny, tmp_path):
    cfg_path = tiny_config(tiny, resolution=0.5, algorithms=("astar", "improved_astar"))
    run, out = api.run_config(cfg_path, workers=1, out=tmp_path / "res")
    trials = pd.read_csv(out / "trials.csv")
    grid = load_map(tiny / "tiny.map")
    problems = read_scen(tiny / "tiny.scen")
    for i, p in enumerate(problems):
        rows = trials[trials["trial"] == i]
        start, goal = movingai_cell(grid, *p.start), movingai_cell(grid, *p.goal)
        assert (rows[["start_x", "start_y"]].to_numpy() == start).all(), i
        assert (rows[["goal_x", "goal_y"]].to_numpy() == goal).all(), i
        assert rows["optimal_length_m"].to_numpy() == pytest.approx(p.optimal * 0.5)
        assert (rows["scen_line"] == p.line).all()
    astar = trials[trials["algorithm"] == "astar"]
    assert astar["length_ratio"].to_numpy() == pytest.approx(1.0, abs=1e-6)
    assert (trials["length_ratio"] == trials["path_length_m"] / trials["optimal_length_m"]).all()
    summary = pd.read_csv(out / "summary.csv")
    ratio = summary[summary["metric"] == "length_ratio"].set_index("algorithm")
    assert ratio.loc["astar", "mean"] == pytest.approx(1.0, abs=1e-6) and ratio.loc["astar", "n"] == 4
    md = (out / "summary.md").read_text()
    assert "length_ratio" in md and "1.0000 ± 0.0000" in md
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["scenarios"][0]["scen"] == {"file": "tiny.scen", "buckets": None, "limit": None}


def test_every_scenario_has_start_and_goal_columns(tmp_path):
    run, out = api.run_config("table3_ablation_astar", trials=1, workers=1, out=tmp_path / "res")
    trials = pd.read_csv(out / "trials.csv")
    assert {"start_x", "start_y", "goal_x", "goal_y"} <= set(trials.columns)
    assert "optimal_length_m" not in trials.columns and "length_ratio" not in trials.columns
    assert (trials[["start_x", "start_y", "goal_x", "goal_y"]].to_numpy() == [0, 0, 29, 29]).all()
    assert "length_ratio" not in set(pd.read_csv(out / "summary.csv")["metric"])


def test_buckets_and_limit_pick_the_trials(tiny, tmp_path):
    cfg_path = tiny_config(tiny, trials=2, scen={"file": "tiny.scen", "buckets": [1, 2], "limit": 2})
    run, out = api.run_config(cfg_path, workers=1, out=tmp_path / "res")
    assert pd.read_csv(out / "trials.csv")["scen_line"].tolist() == [3, 4]


def test_more_trials_than_problems_is_refused(tiny, tmp_path):
    with pytest.raises(InputError, match=r"scenarios\[0\].scen: 5 trials, but the selection of tiny.scen has only 4 "
                                         r"problems"):
        load_config(tiny_config(tiny, trials=5))
    with pytest.raises(InputError, match="has only 2 problems"):
        load_config(tiny_config(tiny, trials=3, scen={"file": "tiny.scen", "limit": 2}))
    with pytest.raises(InputError, match="no problem of .* is selected"):
        load_config(tiny_config(tiny, trials=1, scen={"file": "tiny.scen", "buckets": [9]}))
    # --trials beyond the selection: refused before anything runs or is written
    with pytest.raises(InputError, match="6 trials, but the selection"):
        api.run_config(tiny_config(tiny, trials=4), trials=6, workers=1, out=tmp_path / "res")
    assert not (tmp_path / "res").exists() and not list(tmp_path.glob(".res*"))


@pytest.mark.parametrize("scen_line, expected", [
    ("0\ttiny.map\t6\t4\t1\t1\t5\t0\t5", r"problem at line 2 of .*tiny.scen: the start cell \(1, 2\) .* is inside an "
                                         "obstacle"),
    ("0\ttiny.map\t8\t4\t0\t0\t5\t0\t5", "is for a 8 x 4 map, but the map is 6 x 4"),
    ("0\ttiny.map\t6\t4\t0\t0\t6\t0\t5", r"goal \(6, 0\) is outside the map"),
    ("0\ttiny.map\t6\t4\t0\t0\t0\t0\t0", "start and goal are the same cell"),
    ("0\ttiny.map\t6\t4\t0\t0\t0\t3\t4", r"the goal cell \(0, 0\) is unreachable"),
])
def test_problems_are_validated(tiny, scen_line, expected):
    walled = "type octile\nheight 4\nwidth 6\nmap\n......\n.@@@..\n@@@@@@\n......\n"
    (tiny / "tiny.map").write_text(walled if "unreachable" in expected else TINY_MAP)
    (tiny / "tiny.scen").write_text(f"version 1\n{scen_line}\n")
    with pytest.raises(InputError, match=expected):
        load_config(tiny_config(tiny, trials=1))


def test_a_problem_set_needs_a_map_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(textwrap.dedent("""\
        algorithms: [astar]
        trials: 1
        scenarios:
          - name: r
            map: {random: {width: 10, height: 10, obstacles: 5}}
            scen: {file: x.scen}
        """))
    with pytest.raises(InputError, match=r"scenarios\[0\].scen: a problem set needs a fixed map file"):
        load_config(path)


def test_same_trials_with_any_number_of_workers(tiny, tmp_path):
    cfg_path = tiny_config(tiny, algorithms=("astar", "astar_pruned"))
    one = pd.read_csv(api.run_config(cfg_path, workers=1, out=tmp_path / "one")[1] / "trials.csv")
    two = pd.read_csv(api.run_config(cfg_path, workers=2, out=tmp_path / "two")[1] / "trials.csv")
    pd.testing.assert_frame_equal(one.drop(columns=TIMING_COLUMNS), two.drop(columns=TIMING_COLUMNS))


def test_simulate_a_problem_of_the_set(tiny):
    cfg = tiny_config(tiny, algorithms=("soa_dwa",), resolution=1.0)
    result = api.simulate_once(cfg, "soa_dwa", trial=1)
    assert result["start"] == [0, 1] and result["goal"] == [5, 1]
    with pytest.raises(InputError, match="trial 7, but the selection of tiny.scen has only 4 problems"):
        api.simulate_once(cfg, "soa_dwa", trial=7)


# ----------------------------------------------------------------------------- the bundled benchmark

def test_bundled_benchmark_config_matches_the_optimal_lengths(tmp_path):
    """A bounded run of the bundled config: A* matches every optimal length (ratio 1 within 1e-6)."""
    run, out = api.run_config("movingai_benchmark", trials=12, workers=2, out=tmp_path / "bench")
    trials = pd.read_csv(out / "trials.csv")
    assert set(trials["scenario"]) == {"arena", "random-32-32-20"}
    astar = trials[trials["algorithm"] == "astar"]
    assert len(astar) == 24 and astar["success"].all()
    assert np.abs(astar["length_ratio"] - 1.0).max() < 1e-6
    assert (astar["path_length_m"] - astar["optimal_length_m"]).abs().max() < 1e-6
    others = trials[trials["algorithm"] != "astar"]
    assert (others["length_ratio"] <= 1.0 + 1e-6).all()  # pruning and smoothing never lengthen A*'s path
    summary = pd.read_csv(out / "summary.csv")
    ratio = summary[(summary["metric"] == "length_ratio") & (summary["algorithm"] == "astar")]
    assert len(ratio) == 2 and np.abs(ratio["mean"] - 1.0).max() < 1e-6


@pytest.mark.parametrize("map_name, scen_name, count", [
    ("arena", "arena.map.scen", 130),
    ("random-32-32-20", "random-32-32-20-random-1.scen", 409),
])
def test_astar_matches_every_optimal_length_of_the_bundled_sets(tmp_path, map_name, scen_name, count):
    """Every problem of both bundled sets, through the runner (trial i = problem i)."""
    path = tmp_path / "all.yaml"
    path.write_text(yaml.safe_dump({
        "name": "all", "trials": count, "algorithms": ["astar"], "global_planner": {"connectivity": 8},
        "keep_trajectories": 0,
        "scenarios": [{"name": map_name, "map": {"file": f"movingai/{map_name}.map"},
                       "scen": {"file": f"movingai/{scen_name}"}}]}))
    run, _ = api.run_config(path, workers=2, out=tmp_path / "res")
    ratio = run.trials["length_ratio"].astype(float)
    assert len(ratio) == count and run.trials["success"].all()
    worst = float(np.abs(ratio - 1.0).max())
    assert worst < 1e-6, worst
