"""Drawn missions (issue 22 item 7): a scenario's start and goal drawn per trial from its seed, the
``maps:`` form, the mission tables, and the bundled ``nav_missions`` config."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from cli_in_process import main_in_process
from soadwa_cli import api
from soadwa_cli.analysis.mission_tables import mission_pairs, mission_summary
from soadwa_cli.errors import InputError
from soadwa_cli.experiments.config import load_config, load_scenario_map
from soadwa_cli.experiments.missions import MISSION_STREAM, mission_sequence, trial_sequence
from soadwa_cli.experiments.problem_sets import trial_problem
from soadwa_cli.experiments.runner import trial_seed_sequence
from soadwa_cli.grids.grid import reachable
from soadwa_cli.sim.scenario import CROWD_STREAM

# 22 x 9 at 1 m: a big hall with a pillar, and a closed cell (x 18..20, y 1..2) that no mission
# may join to the hall
HALL = textwrap.dedent("""\
    ######################
    #....................#
    #....................#
    #.......###..........#
    #.......###.....######
    #...............#....#
    #...............#....#
    #...............#....#
    ######################
    """)
SMALL = "#######\n#.....#\n#.....#\n#######\n"  # 5 x 2 free cells: no two 10 m apart


def write_config(folder: Path, scenario: dict, trials: int = 3, algorithms=("astar",), name: str = "m") -> Path:
    data = {"name": name, "trials": trials, "base_seed": 11, "algorithms": list(algorithms),
            "robot": {"radius_m": 0.3}, "keep_trajectories": 0, "scenarios": [scenario]}
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def hall(tmp_path: Path) -> Path:
    (tmp_path / "hall.txt").write_text(HALL)
    (tmp_path / "small.txt").write_text(SMALL)
    return tmp_path


def missions_of(cfg, trials: int, index: int = 0):
    sc = cfg.scenarios[index]
    grid = load_scenario_map(cfg, sc)
    out = []
    for i in range(trials):
        seq = trial_seed_sequence(cfg.base_seed, len(cfg.scenarios), index, max(cfg.trials, trials), i)
        drawn, fields = trial_problem(cfg, sc, grid, i, seq)
        out.append((drawn.start, drawn.goal, fields))
    return grid, out


def test_same_seed_same_missions_and_trials_differ(hall):
    cfg = load_config(write_config(hall, {"name": "h", "map": {"file": "hall.txt"}, "missions": {"min_distance_m": 8}}))
    _, first = missions_of(cfg, 6)
    _, again = missions_of(load_config(write_config(hall, {"name": "h", "map": {"file": "hall.txt"},
                                                           "missions": {"min_distance_m": 8}})), 6)
    assert first == again
    assert len({(s, g) for s, g, _ in first}) == 6  # every trial its own mission
    other = load_config(write_config(hall, {"name": "h", "map": {"file": "hall.txt"},
                                            "missions": {"min_distance_m": 8}})).with_overrides(base_seed=12)
    assert missions_of(other, 6)[1] != first
    # the trial's own stream and the runner's sequences: the mission stream is a new word
    assert trial_sequence(5, 2, 7).generate_state(4).tolist() == trial_seed_sequence(5, 4, 2, 9, 7).generate_state(4).tolist()
    seq = trial_sequence(5, 2, 7)
    assert mission_sequence(seq).spawn_key == (2, 7, MISSION_STREAM) and MISSION_STREAM != CROWD_STREAM


def test_missions_are_fit_far_apart_and_joined(hall):
    margin = 0.6  # with 1 m cells: a cell beside a wall or the edge does not fit (0.3 + 0.6 > 0.5)
    cfg = load_config(write_config(hall, {"name": "h", "map": {"file": "hall.txt"},
                                          "missions": {"min_distance_m": 9.5, "margin_m": margin}}, trials=25))
    grid, missions = missions_of(cfg, 25)
    blocked = grid.inflated(0.3 + margin)
    for start, goal, fields in missions:
        for cell in (start, goal):
            assert not blocked[cell[1], cell[0]]
            assert not (cell[0] >= 17 and cell[1] <= 3)  # never in the closed cell
        assert np.hypot(goal[0] - start[0], goal[1] - start[1]) >= 9.5
        assert reachable(grid, start, goal, 0.3 + margin)
        assert fields["mission_distance_m"] == pytest.approx(np.hypot(goal[0] - start[0], goal[1] - start[1]))
        assert (fields["start_x_m"], fields["goal_y_m"]) == (float(start[0]), float(goal[1]))


def test_a_map_without_such_a_pair_is_refused_in_one_line(hall):
    path = write_config(hall, {"name": "tight", "map": {"file": "small.txt"}, "missions": {"min_distance_m": 10}})
    out = hall / "res"
    code, stdout, stderr = main_in_process(["run", str(path), "--out", str(out), "--workers", "1"])
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "scenario 'tight'" in lines[0] and "missions.min_distance_m" in lines[0]
    assert "the farthest such pair is 4.12 m apart" in lines[0]
    assert not out.exists() and not list(hall.glob(".res*"))


def test_missions_keys_are_checked(hall):
    with pytest.raises(InputError, match=r"scenarios\[0\].start': a scenario with missions draws"):
        load_config(write_config(hall, {"name": "h", "map": {"file": "hall.txt"}, "start": [1, 1],
                                        "missions": {}}))
    with pytest.raises(InputError, match=r"scenarios\[0\].missions: drawn missions need a fixed map file"):
        load_config(write_config(hall, {"name": "h", "map": {"random": {"width": 10, "height": 10, "obstacles": 3}},
                                        "missions": {}}))
    with pytest.raises(InputError, match=r"unknown key 'scenarios\[0\].missions.far'"):
        load_config(write_config(hall, {"name": "h", "map": {"file": "hall.txt"}, "missions": {"far": 1}}))


def test_the_maps_form_makes_one_scenario_per_map(hall):
    (hall / "sub").mkdir()
    (hall / "sub" / "wing.txt").write_text(HALL)
    cfg = load_config(write_config(hall, {"kind": "static_known",
                                          "maps": ["hall.txt", {"file": "sub/wing.txt", "resolution": 2.0}],
                                          "missions": {"min_distance_m": 8}}, name="mm"))
    assert [s.name for s in cfg.scenarios] == ["hall", "wing"]
    assert [s.map.file for s in cfg.scenarios] == ["hall.txt", "sub/wing.txt"]
    assert cfg.scenarios[1].map.resolution == 2.0 and all(s.missions.min_distance_m == 8 for s in cfg.scenarios)
    # a ROS map (.yaml + .pgm) at 0.5 m a cell, beside a text map
    (hall / "ros").mkdir()
    api.convert_map(hall / "hall.txt", hall / "ros" / "floor.yaml", resolution=0.5)
    ros = load_config(write_config(hall, {"maps": ["hall.txt", "ros/floor.yaml"], "missions": {"min_distance_m": 2}},
                                   name="ros"))
    assert [s.name for s in ros.scenarios] == ["hall", "floor"]
    grid, missions = missions_of(ros, 3, index=1)
    assert grid.resolution == 0.5 and all(f["mission_distance_m"] >= 2 for _, _, f in missions)
    named = load_config(write_config(hall, {"name": "b", "maps": ["hall.txt"], "missions": {}}, name="nn"))
    assert [s.name for s in named.scenarios] == ["b_hall"]
    with pytest.raises(InputError, match=r"scenarios\[0\].maps\[1\]': maps\[0\] gives the same scenario name 'hall'"):
        load_config(write_config(hall, {"maps": ["hall.txt", "sub/hall.txt"], "missions": {}}, name="dup"))
    with pytest.raises(InputError, match="give either 'map' or 'maps'"):
        load_config(write_config(hall, {"maps": ["hall.txt"], "map": {"file": "hall.txt"}, "missions": {}}, name="both"))


def test_run_writes_the_mission_columns_and_tables(hall):
    path = write_config(hall, {"kind": "static_known", "maps": ["hall.txt"], "missions": {"min_distance_m": 8}},
                        trials=2, algorithms=("dwa", "astar"), name="run")
    run, out = api.run_config(path, workers=1, out=hall / "res")
    trials = pd.read_csv(out / "trials.csv")
    for column in ("start_x", "start_y", "goal_x", "goal_y", "start_x_m", "start_y_m", "goal_x_m", "goal_y_m",
                   "mission_distance_m"):
        assert trials[column].notna().all(), column
    assert len(trials) == 4 and (trials["mission_distance_m"] >= 8).all()
    for _, g in trials.groupby("trial"):  # paired: every algorithm of a trial drives the same mission
        assert g[["start_x", "start_y", "goal_x", "goal_y"]].drop_duplicates().shape[0] == 1
    summary = pd.read_csv(out / "missions_summary.csv")
    assert {"success", "collision", "stuck", "travel_time_s", "min_clearance_m"} <= set(summary["measure"])
    assert (out / "missions_pairs.csv").is_file() and "## Missions" in (out / "summary.md").read_text()


def test_mission_tables_pair_the_trials():
    rows = []
    outcomes = {"a": ["reached"] * 6, "b": ["reached", "stuck", "stuck", "collision", "reached", "stuck"]}
    for alg, outs in outcomes.items():
        for i, o in enumerate(outs):
            rows.append({"scenario": "s", "map": "m", "algorithm": alg, "trial": i, "seed": 100 + i,
                         "success": o == "reached", "outcome": o, "travel_time_s": 10.0 + i + (alg == "b"),
                         "min_clearance_m": 0.1, "mission_distance_m": 12.0, "recoveries": i % 2})
    trials = pd.DataFrame(rows)
    summary = mission_summary(trials).set_index(["algorithm", "measure"])
    assert summary.loc[("b", "stuck"), "count"] == 3 and summary.loc[("b", "success"), "value"] == pytest.approx(2 / 6)
    assert summary.loc[("b", "success"), "ci_low"] < 2 / 6 < summary.loc[("b", "success"), "ci_high"]
    assert ("a", "recoveries") in summary.index
    pairs = mission_pairs(trials, reference="a").set_index("measure")
    assert pairs.loc["success", "n_ref_only"] == 4 and pairs.loc["success", "n_other_only"] == 0
    assert pairs.loc["success", "p_mcnemar"] == pytest.approx(0.125)  # 2 * 0.5 ** 4
    assert pairs.loc["travel_time_s", "n_pairs"] == 2 and pairs.loc["travel_time_s", "mean_diff"] == pytest.approx(-1.0)
    assert "recoveries" in pairs.index


def test_the_bundled_config_validates_and_copies(tmp_path):
    cfg = load_config("nav_missions")
    assert cfg.algorithms[:3] == ["soa_dwa", "soa_dwa_plus", "dwa"]
    assert all(s.kind == "static_known" and s.missions.min_distance_m >= 10 for s in cfg.scenarios)
    assert [s.name for s in cfg.scenarios] == ["lab", "scenario2_rooms"]
    code, stdout, _ = main_in_process(["configs", "show", "nav_missions"])
    assert code == 0 and "missions:" in stdout and "maps:" in stdout
    # copied and pointed at a map beside the copy: the relative path is found there
    code, _, _ = main_in_process(["configs", "copy", "nav_missions", str(tmp_path / "my.yaml")])
    assert code == 0
    (tmp_path / "floor.txt").write_text(HALL)
    text = (tmp_path / "my.yaml").read_text().replace("maps: [lab, scenario2_rooms]", "maps: [floor.txt]")
    (tmp_path / "my.yaml").write_text(text.replace("min_distance_m: 10.0", "min_distance_m: 8.0"))
    mine = load_config(tmp_path / "my.yaml")
    assert [s.name for s in mine.scenarios] == ["floor"]
    assert load_scenario_map(mine, mine.scenarios[0]).width == 22
    mine = load_config("nav_missions", overrides=[f"scenarios[0].maps=[{tmp_path / 'floor.txt'}]",
                                                  "scenarios[0].missions.min_distance_m=8"])
    assert [s.name for s in mine.scenarios] == ["floor"]
