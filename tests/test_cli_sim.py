"""Tests of `soadwa simulate` and `soadwa bench`, run in the test process through the conftest helpers.

The error cases are run once per module (with `run_cli_many`, the many-commands form of
`run_cli`) and each test then checks one of them.
"""

from __future__ import annotations

import json
import math

import pytest

from soadwa_cli.metrics import METRIC_NAMES

ERROR_CASES = {
    "unknown_algorithm": (["simulate", "table5_soa_dwa", "--algorithm", "nope"], ["unknown algorithm", "'nope'"]),
    "global_only_algorithm": (["simulate", "table5_soa_dwa", "--algorithm", "astar"],
                              ["--algorithm", "'astar'", "global planner"]),
    "unknown_scenario": (["simulate", "table5_soa_dwa", "--scenario", "s9_nowhere"], ["--scenario", "'s9_nowhere'"]),
    "map_without_start": (["simulate", "--map", "scenario1", "--goal", "29,29"], ["--map", "--start"]),
    "config_and_map": (["simulate", "table5_soa_dwa", "--map", "scenario1", "--start", "0,0", "--goal", "29,29"],
                       ["CONFIG", "--map"]),
    "neither_config_nor_map": (["simulate"], ["CONFIG", "--map"]),
    "missing_map_file": (["simulate", "--map", "no_such_map.txt", "--start", "0,0", "--goal", "1,1"],
                         ["no_such_map.txt", "not found"]),
    "negative_trial": (["simulate", "table5_soa_dwa", "--trial", "-1"], ["--trial"]),
    "bad_start_cell": (["simulate", "--map", "scenario1", "--start", "0;0", "--goal", "29,29"], ["--start", "0;0"]),
}


@pytest.fixture(scope="module")
def error_runs(run_cli_many, tmp_path_factory):
    jobs = {}
    for name, (args, _) in ERROR_CASES.items():
        folder = tmp_path_factory.mktemp(name)
        jobs[name] = (args, folder)
    results = run_cli_many(jobs)
    return {name: (*results[name], jobs[name][1]) for name in jobs}


@pytest.mark.parametrize("case", list(ERROR_CASES))
def test_bad_input_exits_2_with_one_line(error_runs, case):
    rc, out, err, folder = error_runs[case]
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for needle in ERROR_CASES[case][1]:
        assert needle in lines[0], (needle, lines[0])
    assert out == ""
    assert not (folder / "results").exists()


def _check_simulate_json(data: dict) -> None:
    assert {"algorithm", "scenario", "trial", "seed", "outcome", "success", "failure_reason", "metrics",
            "trajectory", "times"} <= set(data)
    m = data["metrics"]
    assert {"travel_time_s", "min_clearance_m", "steps", *METRIC_NAMES} <= set(m)
    from soadwa_cli.metrics import EPISODE_METRIC_NAMES  # the social and motion metrics too (null: undefined)

    assert set(EPISODE_METRIC_NAMES) <= set(m) and isinstance(m["jerk_rms"], float)
    traj = data["trajectory"]
    assert isinstance(traj, list) and len(traj) == m["steps"] + 1
    assert all(isinstance(p, list) and len(p) == 3 and all(isinstance(v, (int, float)) for v in p) for p in traj)
    assert len(data["times"]) == len(traj)
    assert m["travel_time_s"] == pytest.approx(data["times"][-1], abs=1e-3)
    assert m["travel_time_s"] == pytest.approx(m["steps"] * 0.1, abs=1e-9)
    assert m["path_points"] == len(traj)


def test_simulate_config_scenario_trial_json(run_cli):
    rc, out, err = run_cli("simulate", "table5_soa_dwa", "--scenario", "s2_dynamic_unknown", "--trial", "1", "--json")
    assert rc == 0, err
    data = json.loads(out)
    _check_simulate_json(data)
    assert data["algorithm"] == "soa_dwa" and data["scenario"] == "s2_dynamic_unknown" and data["trial"] == 1
    assert data["outcome"] == "reached" and data["success"] is True
    assert data["metrics"]["min_clearance_m"] >= 0
    # the trajectory starts at the start cell (0, 0) and ends within the goal tolerance of (29, 29)
    start, miss = traj_start_end(data)
    assert start == (0.0, 0.0) and miss <= 0.3 + 1e-3
    assert data["waypoints"] and data["global_path"]


def traj_start_end(data):
    """(start x, y) and the distance of the last pose from the goal cell (29, 29); 1e-3 of rounding slack."""
    (x0, y0, _), (x1, y1, _) = data["trajectory"][0], data["trajectory"][-1]
    return (x0, y0), math.hypot(x1 - 29.0, y1 - 29.0)


def test_simulate_on_a_map_reaches(run_cli):
    rc, out, err = run_cli("simulate", "--map", "scenario1", "--start", "0,0", "--goal", "29,29", "--json")
    assert rc == 0, err
    data = json.loads(out)
    _check_simulate_json(data)
    assert data["outcome"] == "reached" and data["success"] is True
    assert data["scenario"] == "scenario1"
    assert traj_start_end(data)[1] <= 0.3 + 1e-3


def test_simulate_plain_text_output(run_cli):
    rc, out, err = run_cli("simulate", "--map", "scenario1", "--start", "0,0", "--goal", "29,29")
    assert rc == 0, err
    assert out.splitlines()[0].startswith("soa_dwa_plus on scenario1, trial 0: reached")  # --map's default
    assert "travel_time_s" in out and "min_clearance_m" in out


def test_bench_json(run_cli):
    rc, out, err = run_cli("bench", "--json")
    assert rc == 0, err
    data = json.loads(out)
    assert isinstance(data, dict)
    for key in ("dwa_step_default_ms", "dwa_step_5x80_ms", "episode_s", "episode_reference_s", "episode_speedup"):
        assert key in data
        assert isinstance(data[key], (int, float)) and not isinstance(data[key], bool)
        assert data[key] > 0 and math.isfinite(data[key])  # no timing thresholds: only that they were measured


def test_bench_scale_prints_json_and_targets(monkeypatch, capsys):
    """`bench --scale` (the real cases take minutes: a stand-in result here) prints its JSON, or
    one line per target with the hint to install numba."""
    from soadwa_cli import bench_scale, cli

    fake = {"install_hint": "pip install 'soadwa[fast]'",
            "targets": [{"verdict": "pass", "target": "A* 1000", "measured": "70 ms", "limit": "10x",
                         "reference": "pyastar2d 10 ms"}]}
    monkeypatch.setattr(bench_scale, "run_scale_bench", lambda progress=None, **kw: fake)
    with pytest.raises(SystemExit) as info:
        cli.main(["bench", "--scale", "--json"])
    assert info.value.code == 0
    assert json.loads(capsys.readouterr().out) == fake
    with pytest.raises(SystemExit) as info:
        cli.main(["bench", "--scale"])
    out = capsys.readouterr().out
    assert info.value.code == 0
    assert "[pass] A* 1000: 70 ms (limit 10x; reference: pyastar2d 10 ms)" in out
    assert "numba is not installed" in out


def test_an_internal_error_is_one_line_and_exit_3(monkeypatch, capsys):
    from soadwa_cli import bench_scale, cli

    def broken(progress=None, **kw):
        raise NameError("name 'nowhere' is not defined")

    monkeypatch.setattr(bench_scale, "run_scale_bench", broken)
    monkeypatch.delenv("SOADWA_DEBUG", raising=False)
    with pytest.raises(SystemExit) as info:
        cli.main(["bench", "--scale", "--json"])
    err = capsys.readouterr().err
    assert info.value.code == 3
    assert err.startswith("internal error: NameError: name 'nowhere' is not defined (a bug in soadwa")
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    monkeypatch.setenv("SOADWA_DEBUG", "1")
    with pytest.raises(NameError):
        cli.main(["bench", "--scale", "--json"])


# ----------------------------------------------------------------------------- exit status of each outcome

PEDESTRIAN = "scenarios[0].pedestrians=[{a: [11, 1], b: [0, 1], speed: 3.0, mode: once, sync: false, radius: 0.5}]"
OUTCOME_CASES = {
    # an open 12 x 3 map, from (0, 1) to (11, 1): 14 s of driving
    "reached": [],
    "timeout": ["--set", "simulation.max_time_s=1"],
    # less than 5 m in any 1 s is no progress
    # (the default soa_dwa_plus judges a stall by navigation.stall_time_s, and has no recovery left here)
    "stuck": ["--set", "simulation.stuck_time_s=1", "--set", "simulation.stuck_progress_m=5",
              "--set", "navigation.stall_time_s=1", "--set", "navigation.max_recoveries=0"],
    # a pedestrian running at the robot along its row, faster than it can turn away
    "collision": ["--set", PEDESTRIAN, "--set", "scenarios[0].kind=dynamic_unknown"],
}


@pytest.fixture(scope="module")
def open_map(tmp_path_factory):
    import numpy as np

    from soadwa_cli.grids.formats import save_map
    from soadwa_cli.grids.grid import GridMap

    path = tmp_path_factory.mktemp("open") / "open.txt"
    save_map(GridMap(np.zeros((3, 12), bool)), path)
    return path


@pytest.mark.parametrize("outcome", list(OUTCOME_CASES))
def test_simulate_exit_status_of_each_outcome(open_map, outcome):
    """0 only when the goal is reached; 1 for collision / stuck / timeout, with the JSON printed first."""
    from cli_in_process import main_in_process

    args = ["simulate", "--map", str(open_map), "--start", "0,1", "--goal", "11,1", *OUTCOME_CASES[outcome]]
    rc, out, err = main_in_process(args + ["--json"])
    data = json.loads(out)
    assert data["outcome"] == outcome and data["status"] == outcome, (data["outcome"], data["failure_reason"])
    assert data["success"] is (outcome == "reached")
    assert rc == (0 if outcome == "reached" else 1), err
    rc_text, out_text, _ = main_in_process(args)
    assert rc_text == rc
    assert out_text.splitlines()[0].startswith(f"soa_dwa_plus on open, trial 0: {outcome}")  # --map's default


# ----------------------------------------------------------------------------- an image map without a resolution

def image_map(folder, name: str = "room.png"):
    """A free 40 x 40 image (no ROS YAML beside it unless the test writes one)."""
    import numpy as np
    from PIL import Image

    Image.fromarray(np.full((40, 40), 255, np.uint8), "L").save(folder / name)
    return folder / name


ROS_YAML = "image: room.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
ENDS = ("--start", "10,20", "--goal", "30,20")
IMAGE_NOTE = "note: room.png: no resolution given; 1 m per cell assumed (give --resolution M)"


def test_plan_and_simulate_refuse_an_image_beside_its_ros_yaml(tmp_path, run_cli):
    image_map(tmp_path, "room.pgm")
    (tmp_path / "room.yaml").write_text(ROS_YAML)
    line = ("error: room.pgm: room.yaml lies beside it (a ROS map: its resolution and origin); give --map room.yaml, "
            "or --resolution M to read the image alone")
    for args in (["plan", "--map", "room.pgm", *ENDS, "--json"], ["simulate", "--map", "room.pgm", *ENDS, "--json"],
                 ["plan", "--map", "room.pgm", *ENDS, "--plot", "p.png"]):
        rc, out, err = run_cli(*args)
        assert (rc, out, err.strip().splitlines()[-1:]) == (2, "", [line]), args
        assert not [e for e in err.strip().splitlines() if e.startswith(("error", "note", "wrote"))][:-1], err
    assert not (tmp_path / "p.png").exists()
    rc, out, err = run_cli("plan", "--map", "room.yaml", *ENDS, "--json")  # the ROS map: 0.05 m cells
    assert rc == 0 and json.loads(out)["metrics"]["path_length_m"] == pytest.approx(20 * 0.05)
    assert json.loads(out)["notes"] == [] and "note:" not in err


def test_plan_and_simulate_note_the_assumed_resolution_of_an_image(tmp_path, run_cli):
    image_map(tmp_path)
    rc, out, err = run_cli("plan", "--map", "room.png", *ENDS, "--json")
    assert rc == 0, err
    data = json.loads(out)
    assert data["notes"] == [IMAGE_NOTE] and err.count("note:") == 1 and IMAGE_NOTE in err.splitlines()
    assert data["metrics"]["path_length_m"] == pytest.approx(20.0) and data["settings"]["resolution_m"] == 1.0
    rc, out, err = run_cli("plan", "--map", "room.png", *ENDS)
    assert rc == 0 and err.count(IMAGE_NOTE) == 1 and "path_length_m: 20.000" in out
    rc, out, err = run_cli("plan", "--map", "room.png", *ENDS, "--resolution", "0.05", "--json")
    assert rc == 0 and json.loads(out)["notes"] == [] and "note:" not in err
    assert json.loads(out)["metrics"]["path_length_m"] == pytest.approx(20 * 0.05)
    rc, out, err = run_cli("simulate", "--map", "room.png", "--start", "10,20", "--goal", "17,20", "--json")
    assert rc == 0, err
    assert json.loads(out)["notes"] == [IMAGE_NOTE] and err.count("note:") == 1
    rc, out, err = run_cli("simulate", "--map", "room.png", *ENDS, "--resolution", "0.05",
                           "--json")
    assert rc == 0 and json.loads(out)["notes"] == [] and "note:" not in err
    rc, out, err = run_cli("plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29", "--json")
    assert rc == 0 and json.loads(out)["notes"] == [] and err == ""  # a text map: 1 m without a note


def image_config(folder, extra: str = "") -> None:
    (folder / "c.yaml").write_text("name: img\ntrials: 1\nalgorithms: [astar]\nscenarios:\n"
                                   "  - name: room\n    kind: static_known\n    start: [10, 20]\n    goal: [30, 20]\n"
                                   f"    map: {{file: room.png{extra}}}\n")


def test_a_run_on_an_image_map_notes_the_assumed_resolution_in_its_manifest(tmp_path, run_cli):
    image_map(tmp_path)
    image_config(tmp_path)
    note = "note: room.png: no resolution given; 1 m per cell assumed (give map.resolution: M)"
    rc, out, err = run_cli("run", "c.yaml", "--workers", "1", "--out", "res")
    assert rc == 0, err
    assert err.count("note:") == 1 and note in err.splitlines()
    manifest = json.loads((tmp_path / "res" / "manifest.json").read_text())
    assert manifest["notes"] == [note]
    rc, out, err = run_cli("simulate", "c.yaml", "--algorithm", "dwa", "--json")
    assert json.loads(out)["notes"] == [note] and err.count("note:") == 1
    image_config(tmp_path, ", resolution: 0.05")
    rc, out, err = run_cli("run", "c.yaml", "--workers", "1", "--out", "res2")
    assert rc == 0 and "note:" not in err
    assert json.loads((tmp_path / "res2" / "manifest.json").read_text())["notes"] == []


def test_a_config_refuses_an_image_beside_its_ros_yaml(tmp_path, run_cli):
    image_map(tmp_path)
    (tmp_path / "room.yaml").write_text(ROS_YAML.replace("room.pgm", "room.png"))
    image_config(tmp_path)
    for args in (["run", "c.yaml", "--workers", "1", "--out", "res"], ["simulate", "c.yaml", "--algorithm", "dwa"]):
        rc, out, err = run_cli(*args)
        lines = err.strip().splitlines()
        assert rc == 2 and out == "" and len(lines) == 1, (args, err)
        assert lines[0].startswith(f"error: {tmp_path / 'room.png'}: room.yaml lies beside it (a ROS map: its "
                                   "resolution and origin); give map.file: room.yaml, or map.resolution: M to read "
                                   "the image alone (scenario 'room', key 'map.file' of "), lines
    assert not (tmp_path / "res").exists()


def test_bench_scale_astar_rows():
    """The A* rows of `bench --scale` from a stand-in case result: each with its expansions; the
    article's (euclidean) without a limit, naming both expansion counts; soadwa's held to 5x and 6x."""
    from soadwa_cli import bench_scale

    def row(label, ms, expanded, ratio):
        return {"label": label, "median_ms": ms, "median_expanded": expanded, "ratio": ratio}

    case = {"backend": "numba", "same_answers": True, "pyastar2d_median_ms": 8.0, "reference_python_ms": 1700.0,
            "reference_python_manhattan_ms": 230.0,
            "rows": {"euclidean": row("article's A* (euclidean)", 56.0, 772501, 7.0),
                     "manhattan": row("soadwa's A* (manhattan)", 6.0, 61420, 0.75),
                     "cost": row("soadwa's A* with the inflation cost (weight 2)", 56.0, 651387, 7.0)}}
    rows = bench_scale.targets({"astar_1000": case})
    assert [r["verdict"] for r in rows] == ["n/a", "pass", "FAIL"]
    assert "772,501" in rows[0]["limit"] and "61,420" in rows[0]["limit"] and "772,501 cells" in rows[0]["measured"]
    assert rows[1]["limit"] == "<= 5x" and rows[2]["limit"] == "<= 6x"
    assert "651,387 cells expanded" in rows[2]["measured"]
    assert bench_scale.targets({"astar_1000": {"error": "timed out"}})[0]["verdict"] == "FAIL"
