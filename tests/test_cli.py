"""Tests of the `soadwa` command line, run in the test process (conftest's `run_cli`): bad input
gives exit status 2 and one line on stderr naming the file and the key or the cell, with no
traceback and no results folder; `plan --json` and `run` work end to end.

The error cases are run once per module (each in its own folder) and each test then checks one
of them.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from soadwa_cli.experiments import resources
from soadwa_cli.grids.formats import load_map
from soadwa_cli.metrics import METRIC_NAMES

BASE = textwrap.dedent("""\
    name: cli_case
    trials: 1
    algorithms: [astar]
    scenarios:
      - name: only
        map: {file: MAPFILE}
        start: [0, 0]
        goal: [3, 2]
    """)
# 4 x 3 map; top line is y = 2. (1, 1) is an obstacle.
OPEN_MAP = "....\n.#..\n....\n"
# a full wall at y = 1: (3, 2) cannot be reached from (0, 0)
WALL_MAP = "....\n####\n....\n"


def _case(folder: Path, config_text: str | None, map_text: str | None = OPEN_MAP,
          config_name: str = "case.yaml") -> None:
    folder.mkdir(parents=True)
    if map_text is not None:
        (folder / "tiny.txt").write_text(map_text)
    if config_text is not None:
        (folder / config_name).write_text(config_text)


# name -> (config text, map text, what the one stderr line must mention: the file, the key or the cell)
CONFIG_CASES = {
    "malformed_yaml": ("name: x\nscenarios: [unclosed\n  - {name: a\n", OPEN_MAP,
                       ["case.yaml", "malformed YAML", "line"]),
    "unknown_top_key": (BASE.replace("MAPFILE", "tiny.txt") + "trialz: 3\n", OPEN_MAP, ["case.yaml", "'trialz'"]),
    "unknown_nested_key": (BASE.replace("MAPFILE", "tiny.txt") + "robot: {radius: 0.3}\n", OPEN_MAP,
                           ["case.yaml", "'robot.radius'"]),
    "unknown_deep_key": (BASE.replace("MAPFILE", "tiny.txt").replace("{file: tiny.txt}",
                                                                     "{file: tiny.txt, colour: red}"),
                         OPEN_MAP, ["case.yaml", "'scenarios[0].map.colour'"]),
    "wrong_type": (BASE.replace("MAPFILE", "tiny.txt").replace("trials: 1", "trials: many"), OPEN_MAP,
                   ["case.yaml", "'trials'", "many"]),
    "wrong_type_nested": (BASE.replace("MAPFILE", "tiny.txt") + "robot: {radius_m: wide}\n", OPEN_MAP,
                          ["case.yaml", "'robot.radius_m'"]),
    "missing_map_file": (BASE.replace("MAPFILE", "no_such_map.txt"), OPEN_MAP,
                         ["case.yaml", "no_such_map.txt", "map.file"]),
    "start_in_obstacle": (BASE.replace("MAPFILE", "tiny.txt").replace("start: [0, 0]", "start: [1, 1]"), OPEN_MAP,
                          ["case.yaml", "scenarios[0].start", "(1, 1)", "obstacle"]),
    "goal_outside_map": (BASE.replace("MAPFILE", "tiny.txt").replace("goal: [3, 2]", "goal: [4, 2]"), OPEN_MAP,
                         ["case.yaml", "scenarios[0].goal", "(4, 2)"]),
    "unreachable_goal": (BASE.replace("MAPFILE", "tiny.txt"), WALL_MAP,
                         ["case.yaml", "scenarios[0]", "(3, 2)", "unreachable"]),
    # an error inside the map file names the map file
    "bad_map_character": (BASE.replace("MAPFILE", "tiny.txt"), "....\n.x..\n....\n", ["tiny.txt", "row 2", "'x'"]),
}
PLAN_CASES = {
    "plan_goal_in_obstacle": (["--map", "tiny.txt", "--start", "0,0", "--goal", "1,1"], OPEN_MAP,
                              ["tiny.txt", "goal", "(1, 1)", "obstacle"]),
    "plan_bad_cell_text": (["--map", "tiny.txt", "--start", "0;0", "--goal", "3,2"], OPEN_MAP, ["--start", "0;0"]),
    "plan_missing_map": (["--map", "nothing_here.txt", "--start", "0,0", "--goal", "3,2"], None,
                         ["nothing_here.txt", "not found"]),
}


@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory, run_cli_many, small_config_text) -> dict:
    """Every CLI run of this module, one after another, each in its own folder:
    name -> (folder, (rc, stdout, stderr))."""
    root = tmp_path_factory.mktemp("cli")
    (root / "small.yaml").write_text(small_config_text)
    jobs: dict[str, tuple[list, Path]] = {}
    for name, (config_text, map_text, _) in CONFIG_CASES.items():
        _case(root / name, config_text, map_text)
        config_arg = root / name / "case.yaml" if name == "unknown_top_key" else "case.yaml"  # absolute, relative
        jobs[name] = (["run", config_arg, "--workers", "1", "--out", root / name / "res"], root / name)
    _case(root / "workers_zero", BASE.replace("MAPFILE", "tiny.txt"))
    jobs["workers_zero"] = (["run", "case.yaml", "--workers", "0", "--out", root / "workers_zero" / "res"],
                            root / "workers_zero")
    for name, (args, map_text, _) in PLAN_CASES.items():
        _case(root / name, None, map_text)
        jobs[name] = (["plan", *args], root / name)
    # a valid request with a negative result: no path (exit 1)
    for name in ("plan_no_path", "plan_no_path_json"):
        _case(root / name, None, WALL_MAP)
    jobs["plan_no_path"] = (["plan", "--map", "tiny.txt", "--start", "0,0", "--goal", "3,2"], root / "plan_no_path")
    jobs["plan_no_path_json"] = (["plan", "--map", "tiny.txt", "--start", "0,0", "--goal", "3,2", "--json"],
                                 root / "plan_no_path_json")
    # runs that work
    grid = load_map(resources.bundled_dir("maps") / "scenario1.txt")
    oy, ox = (int(v) for v in np.argwhere(grid.occupancy)[0])
    for name in ("plan_json", "plan_text", "plan_in_obstacle", "run_small"):
        (root / name).mkdir()
    jobs["plan_json"] = (["plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29", "--json"],
                         root / "plan_json")
    jobs["plan_text"] = (["plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29", "--algorithm", "astar"],
                         root / "plan_text")
    jobs["plan_in_obstacle"] = (["plan", "--map", "scenario1", "--start", f"{ox},{oy}", "--goal", "29,29"],
                                root / "plan_in_obstacle")
    jobs["run_small"] = (["run", "../small.yaml", "--workers", "2", "--out", "res"], root / "run_small")
    # bad command lines (one line, exit status 2)
    for name in ("missing_option", "bad_resolution", "trials_zero", "seed_negative"):
        (root / name).mkdir()
    jobs["missing_option"] = (["plan", "--start", "0,0", "--goal", "29,29"], root / "missing_option")
    jobs["bad_resolution"] = (["plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29",
                               "--resolution", "0"], root / "bad_resolution")
    jobs["trials_zero"] = (["run", "../small.yaml", "--trials", "0", "--workers", "1", "--out", "res"],
                           root / "trials_zero")
    jobs["seed_negative"] = (["run", "../small.yaml", "--trials", "1", "--seed", "-1", "--workers", "1",
                              "--out", "res"], root / "seed_negative")
    results = run_cli_many(jobs)
    out = {name: (cwd, results[name]) for name, (_, cwd) in jobs.items()}
    out["_obstacle"] = (ox, oy)
    return out


def _check_one_line_error(folder: Path, result, must_mention: list[str]) -> str:
    rc, stdout, stderr = result
    assert rc == 2, (rc, stdout, stderr)
    assert "Traceback" not in stderr and "Traceback" not in stdout
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    line = lines[0]
    for text in must_mention:
        assert text in line, (text, line)
    assert not (folder / "res").exists()
    assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == []  # no staging folders
    return line


@pytest.mark.parametrize("name", sorted(CONFIG_CASES))
def test_bad_config_exits_2_with_one_line(cli_runs, name):
    folder, result = cli_runs[name]
    _check_one_line_error(folder, result, CONFIG_CASES[name][2])


def test_error_names_the_config_path_as_given(cli_runs):
    folder, (_, _, stderr) = cli_runs["unknown_top_key"]
    assert str(folder / "case.yaml") in stderr  # run with an absolute path
    folder, (_, _, stderr) = cli_runs["wrong_type"]
    assert "error: case.yaml:" in stderr  # run with a relative path


def test_missing_config_file(run_cli, tmp_path, results_dir):
    result = run_cli("run", "not_there.yaml", "--out", results_dir, cwd=tmp_path)
    _check_one_line_error(tmp_path, result, ["not_there.yaml", "not found"])


def test_workers_zero(cli_runs):
    folder, result = cli_runs["workers_zero"]
    _check_one_line_error(folder, result, ["--workers"])


@pytest.mark.parametrize("name", sorted(PLAN_CASES))
def test_plan_bad_input_exits_2(cli_runs, name):
    folder, result = cli_runs[name]
    _check_one_line_error(folder, result, PLAN_CASES[name][2])


def test_plan_start_inside_obstacle_exits_2(cli_runs):
    folder, result = cli_runs["plan_in_obstacle"]
    ox, oy = cli_runs["_obstacle"]
    _check_one_line_error(folder, result, ["scenario1", "start", f"({ox}, {oy})", "obstacle"])


# ----------------------------------------------------------------------------- things that work

def test_plan_json(cli_runs):
    _, (rc, stdout, stderr) = cli_runs["plan_json"]
    assert rc == 0, stderr
    data = json.loads(stdout)
    for key in ("status", "path", "key_points", "metrics", "expanded", "planning_time_s"):
        assert key in data, key
    assert data["status"] == "found"
    assert set(data["metrics"]) == set(METRIC_NAMES) | {"path_clearance_m", "min_gap_m"}  # plan adds its clearance
    path = np.array(data["path"])
    assert path.ndim == 2 and path.shape[1] == 2
    assert np.allclose(path[0], [0, 0]) and np.allclose(path[-1], [29, 29])
    assert np.allclose(data["key_points"][0], [0, 0]) and np.allclose(data["key_points"][-1], [29, 29])
    assert data["metrics"]["nonsmooth_turning_points"] == 0
    assert data["expanded"] > 0 and data["planning_time_s"] > 0


def test_plan_without_a_path_exits_1(cli_runs):
    """An unreachable goal is a result, not bad input: status no_path, exit status 1."""
    _, (rc, stdout, stderr) = cli_runs["plan_no_path"]
    assert rc == 1, (stdout, stderr)
    assert "status: no_path" in stdout and "Traceback" not in stderr
    _, (rc, stdout, stderr) = cli_runs["plan_no_path_json"]
    assert rc == 1, (stdout, stderr)
    data = json.loads(stdout)
    assert data["status"] == "no_path" and data["path"] == [] and data["metrics"] is None


def test_plan_text(cli_runs):
    _, (rc, stdout, stderr) = cli_runs["plan_text"]
    assert rc == 0, stderr
    assert "status: found" in stdout
    assert "path_length_m: 58.000" in stdout


def test_run_writes_results(cli_runs):
    folder, (rc, stdout, stderr) = cli_runs["run_small"]
    assert rc == 0, stderr
    assert "Traceback" not in stderr
    res = folder / "res"
    for name in ("trials.csv", "summary.csv", "summary.md", "manifest.json"):
        assert (res / name).is_file(), name
    manifest = json.loads((res / "manifest.json").read_text())
    assert manifest["workers"] == 2 and manifest["command"] == "run"
    assert len((res / "trials.csv").read_text().strip().splitlines()) == 1 + 2 * 4 * 3
    assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == []


# ----------------------------------------------------------------------------- bad command lines

def test_usage_error_exits_2_without_traceback(cli_runs):
    _, (rc, stdout, stderr) = cli_runs["missing_option"]
    assert rc == 2, stderr
    assert "Traceback" not in stderr
    assert "map" in stderr


def test_plan_bad_resolution_exits_2(cli_runs):
    cwd, result = cli_runs["bad_resolution"]
    _check_one_line_error(cwd, result, ["resolution"])


def test_run_trials_zero_exits_2(cli_runs):
    cwd, result = cli_runs["trials_zero"]
    _check_one_line_error(cwd, result, ["trials"])


def test_run_negative_seed_exits_2(cli_runs):
    cwd, result = cli_runs["seed_negative"]
    _check_one_line_error(cwd, result, ["seed"])


# ----------------------------------------------------------------------------- exit status of each plan status

# a one-cell corridor turning 90 degrees every two cells: no curve of radius 2 m fits in it
ZIGZAG_MAP = ("###########\n#######...#\n#######.###\n#####...###\n#####.#####\n###...#####\n###.#######\n"
              "#...#######\n###########\n")
PLAN_STATUS_CASES = {
    "found": (OPEN_MAP, ["--start", "0,0", "--goal", "3,2"], (0, 0), (3, 2)),
    "no_path": (WALL_MAP, ["--start", "0,0", "--goal", "3,2"], (0, 0), (3, 2)),
    "curvature_unmet": (ZIGZAG_MAP, ["--start", "1,1", "--goal", "9,7", "--smoothing", "curvature", "--pruning",
                                     "shortest", "--robot-radius", "0.2", "--set", "metrics.min_turning_radius_m=2"],
                        (1, 1), (9, 7)),
}


@pytest.mark.parametrize("status", list(PLAN_STATUS_CASES))
def test_plan_exit_status_of_each_status(tmp_path, status):
    """0 only for a path found; no_path and curvature_unmet are valid requests with a negative
    result: exit 1, the JSON (with its status, start and goal) printed first."""
    from cli_in_process import main_in_process

    map_text, args, start, goal = PLAN_STATUS_CASES[status]
    (tmp_path / "m.txt").write_text(map_text)
    rc, out, err = main_in_process(["plan", "--map", str(tmp_path / "m.txt"), *args, "--json"])
    data = json.loads(out)
    assert data["status"] == status
    assert rc == (0 if status == "found" else 1), err
    assert data["start"] == list(start) and data["goal"] == list(goal)
    assert (data["metrics"] is None) is (status != "found")
    rc_text, out_text, _ = main_in_process(["plan", "--map", str(tmp_path / "m.txt"), *args])
    assert rc_text == rc and f"status: {status}" in out_text


def test_python_m_soadwa_cli_runs_a_config_on_two_workers(run_cli_subprocess, small_config, tmp_path):
    """The module entry point in a fresh interpreter, with a real pool of workers (the tests above
    run the CLI in the test process)."""
    rc, out, err = run_cli_subprocess("run", small_config, "--workers", "2", "--out", tmp_path / "res", "--json")
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["workers"] == 2 and (tmp_path / "res" / "trials.csv").is_file()
