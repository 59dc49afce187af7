"""Sweeps: --grid parsing (top-level commas, YAML values), the point names, a two-by-two sweep
(its folders, sweep.csv, sweep_summary, figures, manifest, shared and varied seeds), a resumed
sweep equal to an uninterrupted one, and the one-line refusals."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from soadwa_cli import api
from soadwa_cli.errors import InputError, Interrupted
from soadwa_cli.experiments.runner import TIMING_COLUMNS
from soadwa_cli.experiments.sweep import parse_grid, parse_grids, point_seed, split_top_level, sweep_points

CONFIG = textwrap.dedent("""\
    name: sweepy
    trials: 3
    base_seed: 9
    algorithms: [astar, improved_astar]
    scenarios:
      - {name: rand, kind: static_known, map: {random: {width: 14, height: 14, obstacles: 30}},
         start: [0, 0], goal: [13, 13]}
      - {name: fixed, kind: static_known, map: {file: scenario1}, start: [0, 0], goal: [29, 29]}
    """)
GRID = ["global_planner.connectivity=4,8", "robot.radius_m=0.3,0.45"]


@pytest.fixture(scope="module")
def config(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("sweep") / "sweepy.yaml"
    path.write_text(CONFIG)
    return path


@pytest.fixture(scope="module")
def sweep(config, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_out") / "sw"
    return api.run_sweep(config, GRID, out=out, workers=1)


def test_split_top_level():
    assert split_top_level("1,2, 3") == ["1", "2", "3"]
    assert split_top_level("[0,0],[1,1]") == ["[0,0]", "[1,1]"]
    assert split_top_level("{a: 1, b: 2},'x,y',\"u,v\",(1,2)") == ["{a: 1, b: 2}", "'x,y'", '"u,v"', "(1,2)"]


def test_parse_grid_values_are_yaml():
    axis = parse_grid("scenarios[0].start=[0,0],[1,1]")
    assert axis.key == "scenarios[0].start" and axis.values == ([0, 0], [1, 1]) and axis.path == ("scenarios", 0,
                                                                                                 "start")
    assert parse_grid("dwa.weights.heading=1,2.5,1e-3").values == (1, 2.5, 0.001)
    assert parse_grid("profile=article,soadwa").values == ("article", "soadwa")
    assert parse_grid("dwa.prefer_motion=true,false").values == (True, False)


@pytest.mark.parametrize("grids, sets, words", [
    (["dwa.weights.heading"], [], "--grid: expected KEY=V1,V2,..."),
    (["dwa.weights.heading=1,,2"], [], "an empty value"),
    (["dwa.weights.heading=1, 2,1"], [], "the value '1' is given twice"),
    (["dwa.weights.heading=1,[2"], [], "is not valid YAML"),
    (["a..b=1,2"], [], "is not a dotted config key"),
    (["trials=1,2", "trials=3"], [], "--grid trials: the key is swept twice"),
    (["dwa.weights.heading=1,2"], ["dwa.weights=3"], "--set dwa.weights: overlaps the swept key"),
    ([], [], "give at least one"),
    (["trials=" + ",".join(map(str, range(1, 101))), "base_seed=" + ",".join(map(str, range(101)))], [],
     "10100 points, more than the 10000"),
])
def test_bad_grids(grids, sets, words):
    with pytest.raises(InputError) as info:
        parse_grids(grids, sets)
    assert words in str(info.value)


def test_point_names_are_safe_unique_and_deterministic():
    axes = parse_grids(["dwa.weights.heading=1,2", "scenarios[0].start=[0,0],[1,1]", "name='a/b c',x"])
    names = [p.name for p in sweep_points(axes)]
    assert names == [p.name for p in sweep_points(axes)] and len(set(names)) == 8
    assert names[0] == "p00_heading=1_start=0,0_name=a-bc"
    assert all("/" not in n and " " not in n and not n.startswith(".") and len(n.encode()) <= 100 for n in names)
    same_last = [p.name for p in sweep_points(parse_grids(["dwa.weights.heading=1,2", "robot.heading=0,1"]))]
    assert same_last[1] == "p01_dwa.weights.heading=1_robot.heading=1"
    assert sweep_points(axes)[1].sets == ("dwa.weights.heading=1", "scenarios[0].start=[0,0]", "name=x")


def test_sweep_folders_and_tables(sweep):
    out = sweep.out_dir
    names = ["p00_connectivity=4_radius_m=0.3", "p01_connectivity=4_radius_m=0.45",
             "p02_connectivity=8_radius_m=0.3", "p03_connectivity=8_radius_m=0.45"]
    assert [p["name"] for p in sweep.points] == names
    for name in names:
        assert (out / name / "trials.csv").is_file() and (out / name / "manifest.json").is_file()
    table = pd.read_csv(out / "sweep.csv")
    assert list(table.columns[:4]) == ["point", "global_planner.connectivity", "robot.radius_m", "scenario"]
    assert len(table) == 4 * 2 * 3 * 2
    for name in names:  # each point's block is its trials.csv
        block = table[table["point"] == name].drop(columns=["point", "global_planner.connectivity",
                                                            "robot.radius_m"]).reset_index(drop=True)
        pd.testing.assert_frame_equal(block, pd.read_csv(out / name / "trials.csv"))
    p3 = json.loads((out / names[3] / "manifest.json").read_text())
    assert p3["config"]["global_planner"]["connectivity"] == 8 and p3["config"]["robot"]["radius_m"] == 0.45
    assert p3["config"]["sets"] == ["global_planner.connectivity=8", "robot.radius_m=0.45"]
    # the connectivity changes the paths: 8-connected A* is no longer than 4-connected
    fixed = table[(table["scenario"] == "fixed") & (table["algorithm"] == "astar")]
    by = fixed.groupby("global_planner.connectivity")["path_length_m"].mean()
    assert by[8] < by[4]
    summary = pd.read_csv(out / "sweep_summary.csv")
    assert {"point", "global_planner.connectivity", "robot.radius_m", "metric", "mean", "std",
            "success_rate"} <= set(summary.columns)
    assert len(summary[["point", "scenario", "algorithm"]].drop_duplicates()) == 16
    md = (out / "sweep_summary.md").read_text()
    assert "## fixed: astar" in md and "| p03_connectivity=8_radius_m=0.45 | 8 | 0.45 |" in md
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["sweep_connectivity_fixed.png", "sweep_connectivity_rand.png", "sweep_radius_m_fixed.png",
                       "sweep_radius_m_rand.png"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["kind"] == "sweep" and manifest["tool"] == "soadwa"
    assert manifest["seeds"].startswith("shared") and [p["name"] for p in manifest["points"]] == names
    assert {"sweep.csv", f"{names[0]}/trials.csv", "figures/sweep_radius_m_rand.png"} <= set(manifest["files"])


def test_seeds_are_shared_across_points(sweep):
    table = sweep.table
    seeds = {name: list(g.sort_values(["scenario", "trial", "algorithm"])["seed"])
             for name, g in table.groupby("point")}
    first = next(iter(seeds.values()))
    assert all(s == first for s in seeds.values())
    # the random maps are the same at every point (same seed, same map), so the rows are paired
    rand = table[(table["scenario"] == "rand") & (table["algorithm"] == "astar")]
    assert rand.groupby("trial")["map"].nunique().max() == 1


def test_vary_seeds(config, tmp_path):
    result = api.run_sweep(config, ["global_planner.connectivity=4,8"], out=tmp_path / "v", workers=1,
                           vary_seeds=True, trials=2, figures=False)
    bases = [p["base_seed"] for p in result.points]
    assert bases == [point_seed(9, 0), point_seed(9, 1)] and bases[0] != bases[1]
    seeds = result.table.groupby("point")["seed"].apply(set)
    assert seeds.iloc[0].isdisjoint(seeds.iloc[1])
    assert json.loads((tmp_path / "v" / "manifest.json").read_text())["seeds"] == "varied per point"
    with pytest.raises(InputError, match="--vary-seeds: the grid sweeps base_seed"):
        api.run_sweep(config, ["base_seed=1,2"], out=tmp_path / "w", vary_seeds=True)


def test_resumed_sweep_equals_an_uninterrupted_one(config, sweep, tmp_path):
    out = tmp_path / "resumed"

    def stop_in_the_third_point(label, done, total):
        if label.startswith("p02") and done >= 2:
            raise Interrupted(2)

    with pytest.raises(Interrupted) as info:
        api.run_sweep(config, GRID, out=out, workers=1, progress=stop_in_the_third_point, figures=False)
    assert info.value.total == 4 * 6 and info.value.done == 2 * 6 + 2 and not out.exists()
    with pytest.raises(InputError, match="made for another sweep"):
        api.run_sweep(config, GRID[:1], out=out, workers=1, resume=True)
    result = api.run_sweep(config, GRID, out=out, workers=1, resume=True)
    assert result.resumed and result.points_skipped == 2
    pd.testing.assert_frame_equal(result.table.drop(columns=TIMING_COLUMNS), sweep.table.drop(columns=TIMING_COLUMNS))
    p2 = json.loads((out / "p02_connectivity=8_radius_m=0.3" / "manifest.json").read_text())
    assert p2["resume"]["trials_from_checkpoint"] == 2
    assert json.loads((out / "manifest.json").read_text())["resume"] == {"resumed": True, "points_skipped": 2}


def test_sweep_cli(config, run_cli, tmp_path):
    rc, out, err = run_cli("sweep", config, "--grid", "global_planner.connectivity=4,8", "--trials", "1",
                           "--workers", "1", "--no-figures", "--out", tmp_path / "cli", "--json")
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["status"] == "ok" and summary["rows"] == 2 * 2 * 2 and len(summary["points"]) == 2
    assert summary["points"][1]["values"] == {"global_planner.connectivity": 8}
    assert not (tmp_path / "cli" / "figures").exists()
    # a second sweep to the same folder is refused (it holds finished results); a foreign file in it is named
    (tmp_path / "cli" / "notes.txt").write_text("mine")
    rc, out, err = run_cli("sweep", config, "--grid", "global_planner.connectivity=4,8", "--trials", "1",
                           "--out", tmp_path / "cli")
    assert rc == 2 and "holds files soadwa did not write (notes.txt)" in err
    # a bad value names the point, the file and the key; nothing is written
    rc, out, err = run_cli("sweep", config, "--grid", "robot.radius_m=0.3,-1", "--out", tmp_path / "bad")
    assert rc == 2 and err.count("\n") == 1 and out == ""
    assert "--grid point p01_radius_m=-1 (robot.radius_m=-1)" in err and "key 'robot.radius_m'" in err
    assert str(config) in err and not (tmp_path / "bad").exists()
