"""The BARN benchmark: the bundled worlds (reconstruction, layout, paths), BARN's clock, goal
radius and score, the barn: scenario section, the noise of a trial, and a short barn_test run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soadwa_cli import api
from soadwa_cli.api.inputs import map_path
from soadwa_cli.benchmarks import barn
from soadwa_cli.errors import InputError
from soadwa_cli.experiments.config import load_config
from soadwa_cli.grids.formats import load_map, map_format
from soadwa_cli.grids.formats.barn import archive, barn_field, barn_grid, barn_path_cells, barn_path_length
from tests.limits import capped_address_space
from tests.cli_in_process import main_in_process

WALL_CYLINDERS = 2 * barn.START_AREA_ROWS + barn.FIELD_COLS - 2  # side walls and the back wall between them


@pytest.fixture(autouse=True, scope="module")
def _memory_cap():
    with capped_address_space(8 << 30):
        yield


def written(field: np.ndarray) -> np.ndarray:
    """The world writer's rule: an obstacle cell is written unless all 8 neighbours inside the
    field are obstacles (a cell on the field's edge always is). Independent of the tool's code."""
    rows, cols = field.shape
    out = field.copy()
    for r in range(1, rows - 1):
        for c in range(1, cols - 1):
            if field[r, c] and field[r - 1:r + 2, c - 1:c + 2].all():
                out[r, c] = False
    return out


# ----------------------------------------------------------------------------- the worlds

def test_the_archive_holds_300_worlds_and_its_source():
    a = archive()
    assert a["fields"].shape == (300, 30, 30)
    assert str(a["source_commit"]) == "bf5a226f6088ec96bf0d2dbee3253a8ea6119b83"
    folder = Path(barn.__file__).resolve().parents[2] / "maps" / "barn"
    assert "MIT License" in (folder / "LICENSE").read_text() and "bf5a226f" in (folder / "SOURCE").read_text()
    assert (folder / "barn_worlds.npz").stat().st_size < 200_000


def test_cylinder_counts_of_a_few_worlds():
    # counted in the world files (unit_cylinder models): world 0 has 209, world 20 the fewest, 250 the most
    counts = archive()["cylinders"]
    assert (counts[[0, 20, 250]] == [209, 181, 365]).all()
    assert counts.min() == 181 and counts.max() == 365


def test_the_restored_fields_write_back_to_exactly_the_world_files_cylinders():
    a = archive()
    for n in range(barn.N_WORLDS):
        assert written(a["fields"][n]).sum() + WALL_CYLINDERS == a["cylinders"][n], n


def test_omitted_interiors_are_restored():
    a = archive()
    assert a["filled"].sum() == 3193 and (a["filled"] > 0).sum() == 236
    # world 250, field row 17 (Gazebo y 7.725): cylinders at columns 15, 16, 20, 21 only; rows 16
    # and 18 are obstacles across, so 17..19 were interior cells the writer left out
    f = barn_field(250)
    assert f[17, 15:22].all() and f[16, 15:23].all()
    assert not written(f)[17, 17:20].any()
    # world 98: three enclosed components A (6 cells, rows 22..24), B (3, rows 19..20) and C (4,
    # columns 5..6); A + B and A + C would each leave a written cylinder with no free neighbour, so
    # the largest consistent fill is B + C and A stays a free pocket
    f98 = barn_field(98)
    assert f98[20, 1] and f98[20, 2] and f98[19, 1] and f98[21, 5] and f98[21, 6] and f98[22, 5] and f98[23, 5]
    pocket = [(22, 2), (22, 3), (23, 1), (23, 2), (23, 3), (24, 2)]
    assert not any(f98[r, c] for r, c in pocket)
    both = f98.copy()
    for r, c in pocket:
        both[r, c] = True
    assert written(both).sum() + WALL_CYLINDERS != archive()["cylinders"][98]


def test_hand_checked_cells_of_world_0_in_gazebo_coordinates():
    grid = barn_grid(0)
    assert (grid.width, grid.height, grid.resolution) == (50, 97, 0.15)
    assert grid.origin == pytest.approx((-5.925, 0.075))
    # cylinders of world_0.world (pose x, y): unit_cylinder_0, a back-wall one, two in the field
    for x, y in [(-0.075, 0.075), (-0.825, 0.075), (-4.425, 5.775), (-4.275, 5.325), (-0.225, 8.475)]:
        cell = grid.world_to_cell((x, y))
        assert grid.occupancy[cell[1], cell[0]], (x, y)
        assert grid.cell_to_world(cell) == pytest.approx((x, y))
    f = barn_field(0)  # field row 23 (lattice row 57): "X.......XX...............XXXXX"
    assert f[23].nonzero()[0].tolist() == [0, 8, 9, 25, 26, 27, 28, 29]
    occ = grid.occupancy
    assert occ[0, 10:40].all() and not occ[0, 9] and not occ[0, 40]  # the back wall
    assert occ[1:34, 10].all() and occ[1:34, 39].all() and not occ[1:34, 11:39].any()  # the start area
    assert not occ[64:, :].any() and not occ[:, :10].any() and not occ[:, 40:].any()  # open space
    assert grid.is_free(barn.START_CELL) and grid.is_free(barn.GOAL_CELL)
    assert grid.cell_to_world(barn.START_CELL) == pytest.approx((-2.175, 3.075))


def test_every_astar_path_cell_is_free_for_the_jackal_and_up_to_0_375_m():
    cells = 0
    for n in range(barn.N_WORLDS):
        grid = barn_grid(n)
        x, y = barn.field_cell_to_map(*barn_path_cells(n).T)
        cells += len(x)
        assert not grid.occupancy[y, x].any(), n
        assert not grid.inflated(barn.CIRCUMSCRIBED_RADIUS_M)[y, x].any(), n
        assert not grid.inflated(0.375)[y, x].any(), n
    assert cells == 10185
    assert barn_grid(0).inflated(0.376)[tuple(barn.field_cell_to_map(*barn_path_cells(0).T)[::-1])].any()


def test_path_length_as_run_py_computes_it():
    # run.py: path cells (x, y) -> (0.15 x - 4.575, 0.15 y + 5.075), start (-2.25, 3) before, goal (-2.25, 13) after
    p = np.array([[15, 0], [15, 29]])
    assert barn.path_length_m(p) == pytest.approx(np.hypot(0.075, 2.075) + 29 * 0.15 + np.hypot(0.075, 3.575))
    for n in (0, 6, 299):
        assert barn_path_length(n) == pytest.approx(barn.path_length_m(barn_path_cells(n)))
    lengths = archive()["path_length_m"]
    assert lengths.min() > 10.0 and lengths.max() < 14.0
    assert barn_path_length(0) == pytest.approx(13.5923, abs=1e-4)


def test_bundled_names_resolve_everywhere(tmp_path):
    path = map_path("barn_12")
    assert map_format(path) == "barn" and load_map(path).occupancy.tolist() == barn_grid(12).occupancy.tolist()
    assert api.bundled_file("barn/barn_12") == path
    code, out, err = main_in_process(["maps", "info", "barn_12"])
    assert code == 0 and "50 x 97 cells of 0.15 m" in out
    code, out, err = main_in_process(["configs"])
    lines = [ln for ln in out.splitlines() if "barn_" in ln and "BARN worlds" in ln]
    assert code == 0 and len(lines) == 1 and "barn_0 .. barn_299" in lines[0]
    assert not any(ln.split()[0] in ("barn_1", "barn_12", "barn_299") for ln in out.splitlines() if ln.strip())
    code, out, err = main_in_process(["maps", "convert", "barn_12", str(tmp_path / "b.yaml")])
    assert code == 0 and load_map(tmp_path / "b.yaml").occupancy.tolist() == barn_grid(12).occupancy.tolist()
    assert load_map(tmp_path / "b.yaml").origin == pytest.approx(barn.ORIGIN)
    code, out, err = main_in_process(["maps", "info", "barn_300"])
    assert code == 2 and "barn_0 .. barn_299" in err and len(err.strip().splitlines()) == 1
    code, out, err = main_in_process(["configs", "show", "barn_3"])
    assert code == 0 and len(out.splitlines()) == 97 and out.splitlines()[-1].count("#") == 30
    with pytest.raises(InputError, match="own resolution"):
        load_map(path, resolution=1.0)
    code, out, err = main_in_process(["configs", "copy", "barn_3", str(tmp_path)])
    assert code == 2 and "maps convert" in err
    code, out, err = main_in_process(["plan", "--map", "barn_12", "--frame", "map", "--start=-2.25,3",
                                      "--goal=-2.25,13", "--robot-radius", "0.268", "--json"])
    assert code == 0 and json.loads(out)["status"] == "found"


# ----------------------------------------------------------------------------- clock, goal radius and score

def test_score_with_both_clips():
    L = 12.0  # OT = 6: T is clipped to [12, 48] (8 OT) or [12, 24] (4 OT)
    # today's clip(T, 2 OT, 8 OT) and 2022-2023's clip(T, 4 OT, 8 OT), OT = 6 s
    assert barn.score(True, 10.0, L) == pytest.approx(0.5) and barn.score(True, 10.0, L, 4.0) == pytest.approx(0.25)
    assert barn.score(True, 30.0, L) == pytest.approx(0.2) and barn.score(True, 30.0, L, 4.0) == pytest.approx(0.2)
    assert barn.score(True, 60.0, L) == pytest.approx(0.125) and barn.score(True, 60.0, L, 4.0) == pytest.approx(0.125)
    assert barn.score(False, 20.0, L) == 0.0
    row = barn.trial_columns(3, 7, L, "reached", *_drive(0.5, 15.0))
    assert row["barn_world"] == 3 and row["barn_run"] == 7 and row["barn_success"]
    assert row["barn_score"] == pytest.approx(6.0 / row["barn_time_s"])
    assert row["barn_score_4ot"] == pytest.approx(6.0 / max(row["barn_time_s"], 24.0))  # T below 4 OT
    assert list(row) == barn.COLUMNS


def _drive(wait_s: float, end_s: float, start=(barn.START[0], barn.START[1]), speed=0.5, dt=0.1):
    """Poses (x, y, theta) and times: standing at `start` for wait_s, then driving +y at `speed`."""
    t = np.arange(0.0, end_s + dt / 2, dt)
    y = start[1] + speed * np.maximum(t - wait_s, 0.0)
    return np.column_stack([np.full_like(t, start[0]), y, np.full_like(t, np.pi / 2)]), t


def test_the_clock_starts_once_the_robot_is_0_1_m_from_the_nominal_start():
    poses, t = _drive(2.0, 20.0)  # 0.05 m per step: 0.1 m at t = 2.2 s
    assert barn.barn_clock(poses, t) == pytest.approx(2.2)
    assert barn.judge("reached", poses, t)[:2] == (pytest.approx(17.8), True)
    # a start 0.08 m behind the start (noise): the clock counts from the nominal start, as run.py
    # does, so it starts when the robot is 0.1 m past it (y >= 3.1 at t >= 1.36 s), not 0.1 m from
    # where it stood
    poses, t = _drive(1.0, 20.0, start=(barn.START[0], barn.START[1] - 0.08))
    assert barn.barn_clock(poses, t) == pytest.approx(1.4)


def test_outcomes_map_to_barn_success_collision_and_timeout():
    poses, t = _drive(0.0, 50.0)
    assert barn.judge("collision", poses, t) == (pytest.approx(49.8), False, True, False)
    for outcome in ("stuck", "timeout"):
        assert barn.judge(outcome, poses, t) == (100.0, False, False, True)
    late, lt = _drive(5.0, 106.0)  # reached at 100.8 s on BARN's clock: BARN stopped it at 100 s
    assert barn.judge("reached", late, lt) == (100.0, False, False, True)
    assert barn.judge("collision", late, lt)[3]
    still, st = _drive(200.0, 30.0)  # never moved 0.1 m: run.py would wait for ever
    assert barn.judge("stuck", still, st) == (100.0, False, False, True)
    assert barn.judge("no_path", None, None) == (100.0, False, False, True)


def _episode(poses: np.ndarray, times: np.ndarray, max_time_s: float, tolerance_m: float):
    """(outcome, poses, times) an episode keeps of a drive (sim/episode.py): up to the first pose
    within tolerance_m of the goal if that comes by max_time_s after the start ('reached'), else up
    to max_time_s ('timeout')."""
    d = np.hypot(poses[:, 0] - barn.GOAL[0], poses[:, 1] - barn.GOAL[1])
    at = np.nonzero(d <= tolerance_m)[0]
    if len(at) and times[at[0]] <= max_time_s + 1e-9:
        return "reached", poses[:at[0] + 1], times[:at[0] + 1]
    kept = times <= max_time_s + 1e-9
    return "timeout", poses[kept], times[kept]


@pytest.mark.parametrize("name", ["barn_test", "barn_all"])
def test_the_episode_limit_leaves_barn_its_100_s_on_barns_clock(name):
    """BARN's limit is 100 s on its clock, which starts once the robot is 0.1 m from the start;
    an episode's (simulation.max_time_s) counts from the episode's start, so the bundled configs
    give 110 s: BARN's 100 s after up to 10 s before its clock starts. A robot that waits 5 s and
    then creeps at 1/11 m/s (the clock starts at 6.1 s) is within 1 m of the goal at 104.0 s, 97.9 s
    on BARN's clock: the episode ends there, reached, and BARN's judgement is a success with
    T = 97.9 s, above 8 OT of world 0 (L = 13.59 m), so its score is 1/8 with either clip. With
    max_time_s 100 the episode would have stopped it at 100 s: a timeout, score 0."""
    cfg = load_config(name, validate_maps=False)
    outcome, poses, times = _episode(*_drive(5.0, 110.0, speed=1 / 11), cfg.simulation.max_time_s,
                                     cfg.simulation.goal_tolerance_m)
    row = barn.trial_columns(0, 0, barn_path_length(0), outcome, poses, times)
    assert (row["barn_score"], row["barn_score_4ot"]) == (pytest.approx(0.125), pytest.approx(0.125))
    assert row["barn_success"] and not row["barn_timeout"] and row["barn_time_s"] == pytest.approx(97.9)
    assert outcome == "reached" and times[-1] == pytest.approx(104.0)
    assert barn.barn_clock(poses, times) == pytest.approx(6.1)
    assert cfg.simulation.max_time_s == barn.TIME_LIMIT_S + 10.0 == 110.0


# ----------------------------------------------------------------------------- configuration

def test_barn_configs_expand_to_one_scenario_per_world():
    cfg = load_config("barn_test", validate_maps=False)
    assert [s.barn.world for s in cfg.scenarios] == list(range(0, 300, 6)) and cfg.trials == 10
    sc = cfg.scenarios[2]
    assert sc.name == "barn_12" and sc.map.file == "barn_12" and sc.kind == "static_known"
    assert sc.start == barn.START_CELL and sc.goal == barn.GOAL_CELL and sc.start_heading_deg == 90.0
    assert (sc.barn.start_noise_m, sc.barn.sensor_noise_m, sc.perturbation.heading_deg) == (0.05, 0.01, 2.0)
    assert cfg.simulation.goal_tolerance_m == 1.0 and cfg.robot.max_speed == 0.5 and cfg.robot.radius_m == 0.268
    assert (cfg.robot.max_yaw_rate, cfg.robot.max_accel, cfg.robot.max_yaw_accel) == (1.57, 10.0, 20.0)
    assert cfg.algorithms == ["dwa", "soa_dwa", "soa_dwa_plus", "dwb", "mppi", "rpp"]
    assert len(load_config("barn_all", validate_maps=False).scenarios) == 300
    sub = load_config("barn_test", validate_maps=False, overrides=["scenarios[0].barn.worlds=[5, 7]"])
    assert [s.name for s in sub.scenarios] == ["barn_5", "barn_7"]


def _barn_config(tmp_path: Path, barn_section: str, extra: str = "") -> Path:
    path = tmp_path / "b.yaml"
    path.write_text(f"algorithms: [dwa]\n{extra}scenarios:\n  - name: w\n    barn: {barn_section}\n")
    return path


@pytest.mark.parametrize("section, extra, expected", [
    ("{worlds: some}", "", "key 'scenarios[0].barn.worlds': expected test, all"),
    ("{worlds: [0, 300]}", "", "key 'scenarios[0].barn.worlds[1]': expected a world number 0..299"),
    ("{worlds: [4, 4]}", "", "world 4 is listed twice"),
    ("{runs: 3}", "", "missing key 'scenarios[0].barn.worlds'"),
    ("{worlds: test, run: 3}", "", "unknown key 'scenarios[0].barn.run'"),
    ("{worlds: test, runs: 3}", "trials: 4\n", "3 runs, but 'trials' is 4"),
    ("{worlds: test, runs: 0}", "", "key 'scenarios[0].barn.runs': expected a whole number >= 1"),
    ("{worlds: test, sensor_noise_m: 0.5}", "", "sensor_noise_m': must be <= 0.05"),
])
def test_bad_barn_sections_name_the_key(tmp_path, section, extra, expected):
    with pytest.raises(InputError, match=None) as info:
        load_config(_barn_config(tmp_path, section, extra), validate_maps=False)
    assert expected in str(info.value) and "\n" not in str(info.value)


def test_a_barn_scenario_sets_its_own_map(tmp_path):
    path = tmp_path / "b.yaml"
    path.write_text("algorithms: [dwa]\nscenarios:\n  - name: w\n    map: {file: scenario1}\n    barn: {worlds: [1]}\n")
    with pytest.raises(InputError, match="scenarios\\[0\\].map': a BARN scenario sets its map"):
        load_config(path)
    code, out, err = main_in_process(["run", str(_barn_config(tmp_path, "{worlds: [1], runs: 2}", "trials: 3\n")),
                                      "--out", str(tmp_path / "o")])
    assert code == 2 and "2 runs, but 'trials' is 3" in err


def test_a_trials_noise_is_seeded_small_and_leaves_the_cached_fields_alone():
    from soadwa_cli.sim.scenario import CACHE, build_episode_setup, scenario_map

    cfg = load_config("barn_test", validate_maps=False, overrides=["scenarios[0].barn.worlds=[6]"])
    sc = cfg.scenarios[0]
    grid = scenario_map(cfg, sc, np.random.default_rng(0))
    setups = [build_episode_setup(cfg, sc, grid, np.random.default_rng(s), None) for s in (1, 2, 1)]
    starts = np.array([[s.start.x, s.start.y, s.start.theta] for s in setups])
    assert np.hypot(*(starts[:, :2] - barn.START).T).max() <= 0.05 + 1e-12
    assert np.abs(np.degrees(starts[:, 2]) - 90.0).max() <= 2.0 + 1e-9
    assert not np.allclose(starts[0], starts[1]) and np.array_equal(starts[0], starts[2])
    assert setups[0].goal.tolist() == list(barn.GOAL)
    cached = [v for k, (v, _) in CACHE._items.items() if k[0] == "fields"]
    clean = next(f for f in cached if f.known.grid is grid)
    a, b = setups[0].fields.known.table, setups[1].fields.known.table
    free = clean.known.table > 0.2
    diff = (a - clean.known.table)[free]
    assert 0.008 < diff.std() < 0.012 and abs(diff.mean()) < 1e-3
    assert not np.array_equal(a, b) and np.array_equal(a, setups[2].fields.known.table)
    assert (a[clean.known.table == 0] == 0).all() and setups[0].fields.truth is clean.truth


# ----------------------------------------------------------------------------- a short barn_test run

def test_a_short_barn_test_run(tmp_path):
    # the article's DWA and SOA-DWA rows (nav2's controllers on BARN: test_field_planners_integration.py)
    code, out, err = main_in_process(["run", "barn_test", "--set", "scenarios[0].barn.worlds=[0, 6, 12]",
                                      "--set", "algorithms=[dwa, soa_dwa, soa_dwa_plus]",
                                      "--trials", "1", "--workers", "1", "--out", str(tmp_path / "r")])
    assert code == 0, err
    trials = pd.read_csv(tmp_path / "r" / "trials.csv")
    assert set(barn.COLUMNS) <= set(trials.columns) and len(trials) == 9
    assert sorted(trials["barn_world"].unique()) == [0, 6, 12] and (trials["barn_run"] == 0).all()
    assert set(trials["algorithm"]) == {"dwa", "soa_dwa", "soa_dwa_plus"}
    assert (trials["barn_path_length_m"] == [barn_path_length(w) for w in trials["barn_world"]]).all()
    one = trials["barn_success"].astype(int) + trials["barn_collision"].astype(int) + trials["barn_timeout"].astype(int)
    assert (one == 1).all()
    ok = trials[trials["barn_success"]]
    assert len(ok) >= 1 and (ok["outcome"] == "reached").all()
    assert (ok["barn_time_s"] < ok["travel_time_s"]).all() and (ok["barn_time_s"] > ok["travel_time_s"] - 2).all()
    ot = ok["barn_path_length_m"] / 2
    assert ok["barn_score"].to_numpy() == pytest.approx((ot / ok["barn_time_s"].clip(2 * ot, 8 * ot)).to_numpy())
    assert (trials.loc[~trials["barn_success"], "barn_score"] == 0).all()
    # the goal radius: a success ends at the first pose within 1 m of BARN's goal
    z = np.load(tmp_path / "r" / "trajectories.npz")
    for _, row in ok.iterrows():
        poses = z[f"{row['scenario']}/0/{row['algorithm']}/trajectory"]
        d = np.hypot(poses[:, 0] - barn.GOAL[0], poses[:, 1] - barn.GOAL[1])
        assert d[-1] <= 1.0 < d[-2]
        assert np.hypot(*(poses[0, :2] - barn.START)) <= 0.05 + 1e-9
    other = pd.read_csv(api.run_config("table3_ablation_astar", trials=1, workers=1, out=tmp_path / "t3")[1] / "trials.csv")
    assert not any(c.startswith("barn_") for c in other.columns)


def test_same_barn_trials_with_any_number_of_workers(tmp_path):
    from soadwa_cli.experiments.runner import TIMING_COLUMNS

    sets = ["scenarios[0].barn.worlds=[18, 24]", "algorithms=[dwa]", "reference_algorithm=dwa"]
    one = pd.read_csv(api.run_config("barn_test", trials=2, workers=1, out=tmp_path / "one", sets=sets)[1]
                      / "trials.csv")
    two = pd.read_csv(api.run_config("barn_test", trials=2, workers=2, out=tmp_path / "two", sets=sets)[1]
                      / "trials.csv")
    pd.testing.assert_frame_equal(one.drop(columns=TIMING_COLUMNS), two.drop(columns=TIMING_COLUMNS))
    assert one.loc[0, "barn_time_s"] != one.loc[1, "barn_time_s"] or one.loc[0, "path_length_m"] != \
        one.loc[1, "path_length_m"]  # two runs of world 18 differ


def test_a_planner_plugin_runs_on_barn_unchanged(tmp_path):
    """Issue 16: a user's local planner (here the example pure-pursuit plugin, loaded by file path)
    runs on BARN worlds with no change to it or to the package, and gets BARN's columns."""
    plugin = Path(__file__).parent / "plugin_example" / "src" / "soadwa_example_plugins" / "pure_pursuit.py"
    config = tmp_path / "barn_mine.yaml"
    config.write_text(
        "name: barn_mine\nbase_seed: 7\ntrials: 1\nreference_algorithm: soa_dwa\n"
        "robot: {radius_m: 0.268, max_speed: 0.5, max_yaw_rate: 1.57, max_accel: 10.0, max_yaw_accel: 20.0}\n"
        "simulation: {goal_tolerance_m: 1.0, max_time_s: 110.0}\n"
        "algorithms:\n  - soa_dwa\n"
        f"  - {{name: pursuit, base: soa_dwa, local_planner_plugin: \"{plugin}:PurePursuit\",\n"
        "     local_planner_options: {speed: 0.5}}\n"
        "scenarios:\n  - {name: barn, kind: static_known, barn: {worlds: [0, 6], runs: 1}}\n")
    code, out, err = main_in_process(["run", str(config), "--workers", "1", "--out", str(tmp_path / "r")])
    assert code == 0, err
    trials = pd.read_csv(tmp_path / "r" / "trials.csv")
    mine = trials[trials["algorithm"] == "pursuit"]
    assert len(mine) == 2 and set(mine["barn_world"]) == {0, 6}
    assert mine[list(barn.COLUMNS)].notna().all().all()
    assert (tmp_path / "r" / "barn_summary.csv").is_file() and "pursuit" in (tmp_path / "r" / "barn.md").read_text()
