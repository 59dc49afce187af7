"""Planner plugins: the example package (Theta* and pure pursuit, tests/plugin_example) through
entry points, module:attribute and file references; their rows in trials.csv; the limits; and
one clear line, exit status 2 and nothing written for every broken plugin."""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soadwa_cli import api
from soadwa_cli.errors import InputError
from soadwa_cli.experiments.checkpoint import fingerprint
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.plugins import (GlobalPlanResult, LocalObservation, PluginError, PluginRef,
                                            installed_plugins, plan_with_plugin)
from soadwa_cli.experiments.runner import TIMING_COLUMNS
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.robot import RobotConfig

pytestmark = pytest.mark.usefixtures("example_plugins")

SCENARIOS = textwrap.dedent("""\
    scenarios:
      - {name: s1_known, kind: static_known, map: {file: scenario1}, start: [0, 0], goal: [29, 29]}
      - {name: s1_dynamic, kind: dynamic_unknown, map: {file: scenario1}, start: [0, 0], goal: [29, 29],
         unknown_obstacles: [[10, 12, 11, 13]],
         pedestrians: [{a: [14.0, 20.0], b: [22.0, 20.0], speed: 0.6}]}
    """)

PLUGIN_CONFIG = "name: plugins\ntrials: 2\nbase_seed: 5\n" + SCENARIOS + textwrap.dedent("""\
    algorithms:
      - improved_astar
      - {name: example_theta, global_planner_plugin: example_theta_star}
      - soa_dwa
      - {name: theta_dwa, base: soa_dwa, global_planner_plugin: "soadwa_example_plugins.theta_star:ThetaStar"}
      - {name: pursuit, base: soa_dwa, local_planner_plugin: pure_pursuit, local_planner_options: {lookahead_m: 0.8}}
    """)


def config_with(tmp_path: Path, algorithms: str, name: str = "cfg.yaml", trials: int = 1) -> Path:
    path = tmp_path / name
    path.write_text(f"name: {Path(name).stem}\ntrials: {trials}\n" + SCENARIOS + "algorithms:\n"
                    + textwrap.indent(textwrap.dedent(algorithms), "  "))
    return path


@pytest.fixture(scope="module")
def plugin_runs(tmp_path_factory, example_plugins):
    """The plugin config run with 1 and 2 workers."""
    tmp = tmp_path_factory.mktemp("plugins")
    path = tmp / "plugins.yaml"
    path.write_text(PLUGIN_CONFIG)
    return {w: api.run_config(path, workers=w, out=tmp / f"res{w}") for w in (1, 2)}


def test_entry_points_are_found():
    plugins = installed_plugins()
    assert plugins["example_theta_star"] == "soadwa_example_plugins.theta_star:ThetaStar"
    assert plugins["pure_pursuit"] == "soadwa_example_plugins.pure_pursuit:PurePursuit"


def test_plugin_rows_in_trials_csv(plugin_runs):
    run, folder = plugin_runs[1]
    t = pd.read_csv(folder / "trials.csv")
    known = t[t["scenario"] == "s1_known"]
    assert set(known["algorithm"]) == {"improved_astar", "example_theta", "soa_dwa", "theta_dwa", "pursuit"}
    assert set(t[t["scenario"] == "s1_dynamic"]["algorithm"]) == {"soa_dwa", "theta_dwa", "pursuit"}
    theta = known[known["algorithm"] == "example_theta"]
    assert (theta["outcome"] == "found").all() and theta["success"].all()
    assert (theta["global_planning_time_s"] > 0).all() and (theta["local_planning_time_s"] == 0).all()
    # any-angle paths are shorter than the 4-connected A* the improved A* starts from
    imp = known[known["algorithm"] == "improved_astar"]["path_length_m"].iloc[0]
    assert theta["path_length_m"].iloc[0] < imp
    for alg in ("theta_dwa", "pursuit"):
        rows = t[t["algorithm"] == alg]
        assert set(rows["outcome"]) <= {"reached", "collision", "timeout", "stuck"}
        assert (rows["local_planning_time_s"] > 0).all() and (rows["steps"] > 0).all()
    assert (t[t["algorithm"] == "pursuit"]["dwa_candidates_scored"] == 0).all()
    assert known[known["algorithm"] == "pursuit"]["success"].all()
    # the plugin's rows are summarised like the built-ins'
    summary = pd.read_csv(folder / "summary.csv")
    assert {"example_theta", "pursuit"} <= set(summary["algorithm"])


def test_plugin_runs_are_the_same_for_any_worker_count(plugin_runs):
    a = plugin_runs[1][0].trials.drop(columns=TIMING_COLUMNS)
    b = plugin_runs[2][0].trials.drop(columns=TIMING_COLUMNS)
    pd.testing.assert_frame_equal(a, b)


def test_manifest_records_plugins(plugin_runs):
    _, folder = plugin_runs[1]
    manifest = json.loads((folder / "manifest.json").read_text())
    plugins = manifest["plugins"]
    assert set(plugins) == {"soadwa_example_plugins.theta_star:ThetaStar",
                            "soadwa_example_plugins.pure_pursuit:PurePursuit"}
    assert all(len(p["sha256"]) == 64 and p["version"] == "0.1.0" for p in plugins.values())
    specs = {s["name"]: s for s in manifest["config"]["algorithm_specs"]}
    assert specs["example_theta"]["global_planner_plugin"] == "soadwa_example_plugins.theta_star:ThetaStar"
    assert specs["pursuit"]["local_planner_options"] == {"lookahead_m": 0.8}
    assert manifest["executor"]["kind"] == "local"


def test_stats_and_plots_take_plugin_rows(plugin_runs):
    from soadwa_cli.analysis.plots import plot_results

    _, folder = plugin_runs[1]
    anova, pairwise, ref = api.stats_files(folder)
    p = pd.read_csv(pairwise)
    assert ref is None and {"theta_dwa", "pursuit"} <= set(p["algorithm"])
    assert plot_results(folder)


def test_file_plugin_relative_to_the_config(tmp_path):
    (tmp_path / "planners").mkdir()
    (tmp_path / "planners" / "straight.py").write_text(textwrap.dedent("""\
        class FullThrottle:
            def __init__(self, v=100.0, omega=100.0):
                self.cmd = (v, omega)

            def plan(self, obs):
                return self.cmd
        """))
    path = config_with(tmp_path, """\
        - {name: throttle, base: dwa, local_planner_plugin: "planners/straight.py:FullThrottle"}
        """)
    cfg = load_config(path)
    target = cfg.algorithm("throttle").local_planner_plugin
    assert target == f"{(tmp_path / 'planners' / 'straight.py').resolve()}:FullThrottle"
    result = api.simulate_once(cfg, "throttle", scenario="s1_known")
    traj = np.array(result["trajectory"])
    step = np.hypot(*np.diff(traj[:, :2], axis=0).T)
    robot, dt = cfg.robot, cfg.dwa.dt
    assert step.max() <= robot.max_speed * dt + 1e-3  # clipped to Vs
    assert np.all(np.diff(step) <= robot.max_accel * dt * dt + 1e-3)  # and to Vd: no jump in speed
    turn = np.abs(np.diff(traj[:, 2]))
    assert turn.max() <= robot.max_yaw_rate * dt + 1e-3
    # the plugin's source is part of the checkpoint fingerprint
    before = fingerprint(cfg, 0)
    (tmp_path / "planners" / "straight.py").write_text(
        (tmp_path / "planners" / "straight.py").read_text() + "\n# changed\n")
    assert fingerprint(cfg, 0) != before


def test_a_plugins_yaw_rate_is_clipped_by_the_yaw_acceleration_window(tmp_path):
    """A plugin asking for a yaw rate inside the speed limits (|omega| <= max_yaw_rate) but beyond
    omega_now +- max_yaw_accel dt gets the window's edge (Vd), not its request nor the speed
    limit; in an episode its heading ramps up by max_yaw_accel dt^2 a step until the request."""
    from soadwa_cli.experiments.plugins import PluginLocalPlanner
    from soadwa_cli.local_planning.dwa import DWAConfig, Obstacles
    from soadwa_cli.robot import RobotState

    (tmp_path / "turner.py").write_text(textwrap.dedent("""\
        class Turner:
            def __init__(self, v=0.5, omega=1.5):
                self.cmd = (v, omega)

            def plan(self, obs):
                return self.cmd
        """))
    robot, dwa = RobotConfig(), DWAConfig()  # max_yaw_rate 2, max_yaw_accel 4, dt 0.1: +-0.4 a step
    grid = GridMap(np.zeros((10, 10), bool))
    obstacles = Obstacles(DistanceField(grid, grid.occupancy), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    for omega_now, asked, edge in ((0.0, 1.5, 0.4), (0.3, -1.9, -0.1), (-1.0, 1.2, -0.6), (1.8, 1.9, 1.9)):
        ref = PluginRef.make(f"{tmp_path / 'turner.py'}:Turner", {"omega": asked}, "local")
        planner = PluginLocalPlanner(ref, robot, dwa, grid, np.array([9.0, 9.0]), None, "test")
        assert abs(asked) <= robot.max_yaw_rate  # the speed limits alone would let it through
        d = planner.plan(RobotState(5.0, 5.0, 0.0, 0.5, omega_now), obstacles, np.array([9.0, 9.0]),
                         np.array([5.0, 5.0]))
        assert d.omega == pytest.approx(edge, abs=1e-12)
        assert abs(d.omega - omega_now) <= robot.max_yaw_accel * dwa.dt + 1e-12
        assert d.v == pytest.approx(0.5)
    # in an episode, from rest: heading steps of 0.04, 0.08, 0.12 rad, then the request's 0.15
    path = config_with(tmp_path, """\
        - {name: turner, base: dwa, local_planner_plugin: "turner.py:Turner"}
        """)
    cfg = load_config(path)
    traj = np.array(api.simulate_once(cfg, "turner", scenario="s1_known")["trajectory"])
    turn = np.diff(traj[:6, 2])
    step = robot.max_yaw_accel * cfg.dwa.dt * cfg.dwa.dt
    assert np.allclose(turn, [step, 2 * step, 3 * step, 1.5 * cfg.dwa.dt, 1.5 * cfg.dwa.dt], atol=2e-4), turn


def test_path_through_an_obstacle_is_a_failed_plan(tmp_path):
    path = config_with(tmp_path, """\
        - {name: walls, global_planner_plugin: "soadwa_example_plugins.broken:ThroughWalls"}
        - {name: walls_dwa, base: soa_dwa, global_planner_plugin: "soadwa_example_plugins.broken:ThroughWalls"}
        """)
    run, folder = api.run_config(path, workers=1, out=tmp_path / "res")
    t = run.trials
    assert (t["outcome"] == "path_in_obstacle").all() and not t["success"].any()
    assert (t[t["algorithm"] == "walls_dwa"]["failure_reason"] == "global planner: path_in_obstacle").all()


def test_known_occupancy_is_the_map_plus_revealed_cells():
    occ = np.zeros((6, 8), bool)
    occ[2, 3] = occ[4, 6] = True
    grid = GridMap(occ, resolution=0.5, origin=(1.0, -2.0))
    field = DistanceField(grid, grid.occupancy, 10)

    def observe(f):
        z = np.zeros(2)
        return LocalObservation(0.0, 0.1, np.zeros(3), z, RobotConfig(), f, grid, np.zeros((0, 2)),
                                np.zeros((0, 2)), np.zeros(0), z, z, z, None)

    assert np.array_equal(observe(field).known_occupancy, occ)
    field.add_cells(np.array([[0, 5], [7, 0]]))
    expected = occ.copy()
    expected[5, 0] = expected[0, 7] = True
    assert np.array_equal(observe(field).known_occupancy, expected)


def test_global_result_checks():
    grid = GridMap(np.zeros((5, 5), bool))
    robot = RobotConfig()

    class Fixed:
        def __init__(self, result):
            self.result = result

        def plan(self, grid, start, goal, robot):
            return self.result

    def run(result):
        import sys
        import types

        module = types.ModuleType("fixed_plugin_for_test")
        module.P = lambda: Fixed(result)
        sys.modules["fixed_plugin_for_test"] = module
        return plan_with_plugin(PluginRef.make("fixed_plugin_for_test:P", {}, "global", "alg"), grid, (0, 0),
                                (4, 4), robot, "scenario 's', trial 0")

    ok = run(GlobalPlanResult("found", [[0, 0], [0, 4], [4, 4]], expanded=7))
    assert ok.found and ok.expanded == 7 and ok.astar_cost_m == pytest.approx(8.0)
    assert np.array_equal(ok.key_points, ok.path)
    assert run(GlobalPlanResult("no_path")).status == "no_path"
    for bad, words in ((GlobalPlanResult("found", [[0, 0], [np.nan, 1], [4, 4]]), "NaN"),
                       (GlobalPlanResult("found", [[0, 0]]), "shape (1, 2)"),
                       (GlobalPlanResult("found", [[2, 2], [4, 4]]), "more than one cell from the start"),
                       (GlobalPlanResult("found", [[0, 0], [4, 4]], key_points=[[1, 2, 3]]), "key_points"),
                       (GlobalPlanResult(3, [[0, 0], [4, 4]]), "status"),
                       (GlobalPlanResult("found", "a path"), "not an (N, 2) array")):
        with pytest.raises(PluginError, match=re.escape(words)) as info:
            run(bad)
        assert "global planner plugin 'fixed_plugin_for_test:P' of algorithm 'alg'" in str(info.value)
        assert "scenario 's', trial 0" in str(info.value)


# ----------------------------------------------------------------------------- the CLI's one line


LOAD_ERRORS = {
    "no_module": ('{name: x, base: soa_dwa, local_planner_plugin: "no_such_module_xyz:Planner"}',
                  "cannot import 'no_such_module_xyz' (ModuleNotFoundError"),
    "entry_point_import": ('{name: x, global_planner_plugin: broken_import}',
                           "cannot import 'soadwa_example_plugins.import_fails' (ImportError: this plugin needs the package "
                           "'not_installed_anywhere')"),
    "no_entry_point": ('{name: x, global_planner_plugin: nosuch}',
                       "no plugin named 'nosuch' in the entry-point group soadwa.planners (broken_import, "
                       "dwb, example_theta_star, mppi, navfn, pure_pursuit, rpp, theta_star)"),
    "no_attribute": ('{name: x, global_planner_plugin: "soadwa_example_plugins.theta_star:Nope"}',
                     "'soadwa_example_plugins.theta_star' has no attribute 'Nope'"),
    "not_a_planner": ('{name: x, global_planner_plugin: "soadwa_example_plugins.broken:NOT_A_PLANNER"}',
                      "is 42, not a class, a factory or an object with a plan method"),
    "wrong_kind": ('{name: x, base: soa_dwa, local_planner_plugin: example_theta_star}',
                   "cannot take (observation); it looks like a global planner"),
    "missing_option": ('{name: x, base: soa_dwa, local_planner_plugin: "soadwa_example_plugins.broken:NeedsGain"}',
                       "creating it with options {} raised TypeError"),
    "bad_option": ('{name: x, base: soa_dwa, local_planner_plugin: pure_pursuit, '
                   'local_planner_options: {look: 1}}',
                   "key 'algorithms[1].local_planner_options.look': local planner plugin "
                   "'soadwa_example_plugins.pure_pursuit:PurePursuit' of algorithm 'x': unknown option 'look' (its "
                   "options: lookahead_m, speed, slow_clearance_m)"),
    "no_file": ('{name: x, global_planner_plugin: "nowhere/planner.py:P"}', "no such file"),
    "terms_with_plugin": ('{name: x, base: dwa, local_planner_plugin: pure_pursuit, terms: [heading]}',
                          "a local_planner_plugin takes none"),
    "global_plugin_guidance": ('{name: x, base: fusion_keynode, global_planner_plugin: example_theta_star}',
                               "the guidance is key_points"),
}

RUN_ERRORS = {
    "nan": ('{name: bad, base: soa_dwa, local_planner_plugin: "soadwa_example_plugins.broken:NanCommand"}',
            "local planner plugin 'soadwa_example_plugins.broken:NanCommand' of algorithm 'bad': plan() must return "
            "(v, omega), two finite numbers; got (nan, 0.0) (scenario 's1_known', trial 0, t = 0.0 s)"),
    "three": ('{name: bad, base: soa_dwa, local_planner_plugin: "soadwa_example_plugins.broken:ThreeNumbers"}',
              "two finite numbers; got (0.5, 0.0, 1.0)"),
    "raises": ('{name: bad, base: soa_dwa, local_planner_plugin: "soadwa_example_plugins.broken:Raises"}',
               "plan() raised RuntimeError: the planner lost its way (scenario 's1_known', trial 0, t = 0.0 s)"),
    "shape": ('{name: bad, global_planner_plugin: "soadwa_example_plugins.broken:WrongShapePath"}',
              "global planner plugin 'soadwa_example_plugins.broken:WrongShapePath' of algorithm 'bad': the path has "
              "shape (4, 3), expected (N, 2) with N >= 2 (scenario 's1_known', trial 0)"),
    "no_status": ('{name: bad, global_planner_plugin: "soadwa_example_plugins.broken:NoStatus"}',
                  "plan() must return a result with a status"),
}


@pytest.fixture(scope="module")
def error_runs(tmp_path_factory, run_cli_many, example_plugins):
    tmp = tmp_path_factory.mktemp("plugin_errors")
    jobs = {}
    for name, (item, _) in {**LOAD_ERRORS, **RUN_ERRORS}.items():
        path = config_with(tmp, f"- dwa\n- {item}\n", f"{name}.yaml", trials=2)
        jobs[name] = (["run", path, "--out", tmp / f"out_{name}", "--workers", "2" if name == "raises" else "1"], tmp)
    return tmp, run_cli_many(jobs)


@pytest.mark.parametrize("name", sorted({**LOAD_ERRORS, **RUN_ERRORS}))
def test_broken_plugin_gives_one_line_and_exit_2(error_runs, name):
    tmp, results = error_runs
    rc, out, err = results[name]
    expected = {**LOAD_ERRORS, **RUN_ERRORS}[name][1]
    assert rc == 2, err
    lines = err.splitlines()
    errors = [line for line in lines if line.startswith("error: ")]
    assert len(errors) == 1 and lines[-1] == errors[0], err  # (a run's progress lines may come before it)
    if name in LOAD_ERRORS:
        assert len(lines) == 1, err
    if name == "raises":  # two workers: whichever failing trial comes back first is reported
        expected = re.escape(expected).replace("trial\\ 0", "trial\\ [01]")
        assert re.search(expected, err), err
    else:
        assert expected in err, err
    assert "Traceback" not in err and out == ""
    if name in LOAD_ERRORS:
        assert "key 'algorithms[1]" in err and str(tmp / f"{name}.yaml") in err
    # nothing written: no results folder, no staging folder, no lock
    leftovers = [p.name for p in tmp.iterdir() if f"out_{name}" in p.name]
    assert leftovers == []


def test_load_errors_through_the_api(tmp_path):
    path = config_with(tmp_path, "- " + LOAD_ERRORS["no_module"][0] + "\n")
    with pytest.raises(InputError, match=r"key 'algorithms\[0\]\.local_planner_plugin': local planner plugin "
                                         r"'no_such_module_xyz:Planner' of algorithm 'x': cannot import"):
        load_config(path)
