"""The plumbing of the field's planners (issue 24): nav2's DWB, MPPI, RPP, NavFn and Theta* as
built-in planner plugins. Their seeds (from the trial's seed and the algorithm's name, the same
in any process), the registry's entries and the pyproject's entry points, the `{global:, local:}`
shorthand, the options checked against the constructor when the config is loaded, the parameter
tables of `soadwa algorithms`, the benchmark configs and the optional Table 5 / 6 row sets, and
the rows of `soadwa bench`. A config that does not use them loads without their modules; the
tests that need a module skip while it is not there."""

from __future__ import annotations

import importlib.util
import inspect
import json
import os
import subprocess
import sys
import textwrap
import tomllib
import types
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soadwa_cli.errors import InputError
from soadwa_cli.experiments import builtin_plugins
from soadwa_cli.experiments.builtin_plugins import BUILTIN_PLUGINS, accepts_seed, plugin_parameters, plugin_seed
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.plugins import PluginError, PluginRef, plan_with_plugin, resolve_target
from soadwa_cli.experiments.registry import ALGORITHMS, parse_algorithm_list
from soadwa_cli.experiments.runner import TIMING_COLUMNS, TrialKey, run_trial
from soadwa_cli.yaml_loader import read_yaml_file

ROOT = Path(__file__).resolve().parents[1]
FIELD_CONTROLLERS = ("dwb", "mppi", "rpp")
MODULES = {name: target.rpartition(":")[0] for name, target in BUILTIN_PLUGINS.items()}


def _missing(module: str) -> bool:
    return importlib.util.find_spec(module) is None


def needs(*names: str):
    """Skip while one of the built-in planners `names` has no module (its helper's work not merged)."""
    gone = [MODULES[n] for n in names if _missing(MODULES[n])]
    return pytest.mark.skipif(bool(gone), reason=f"not there yet: {', '.join(gone)}")


# ----------------------------------------------------------------------------- tiny plugins


class SeededPlanner:
    """A local planner plugin that steers at its local goal with noise from its seed, so the seed
    shows in the trajectory."""

    def __init__(self, *, speed: float = 0.4, seed: int = 0):
        self.speed = speed
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def plan(self, observation):
        dx, dy = observation.local_goal - observation.pose[:2]
        turn = (np.arctan2(dy, dx) - observation.pose[2] + np.pi) % (2 * np.pi) - np.pi
        return self.speed, float(np.clip(2.0 * turn + self.rng.normal(0.0, 0.3), -1.0, 1.0))


class Unseeded:
    """A plugin without a seed keyword: it gets none."""

    def __init__(self, speed: float = 0.4):
        self.speed = speed

    def plan(self, observation):
        return self.speed, 0.0


class Tunable:
    """A plugin with a parameter table in its module (written to a file by the tests)."""

    def __init__(self, *, lookahead_dist: float = 0.6, use_velocity_scaled_lookahead_dist: bool = False,
                 seed: int = 0):
        self.lookahead_dist = lookahead_dist

    def plan(self, observation):
        return 0.2, 0.0


PARAMETER_TABLE = textwrap.dedent("""\
    NAV2_PARAMETERS = (  # (name, default, unit, where nav2 sets it)
        ("lookahead_dist", 0.6, "m", "nav2_regulated_pure_pursuit_controller docs"),
        ("use_velocity_scaled_lookahead_dist", False, "", "the same docs"),
    )
    """)


def write_plugins(folder: Path) -> Path:
    """The tiny plugins above in `folder`/tiny.py (a file plugin: worker processes import it too)."""
    source = "import numpy as np\n\n" + PARAMETER_TABLE + "\n" + "\n\n".join(
        textwrap.dedent(inspect.getsource(c)) for c in (SeededPlanner, Unseeded, Tunable))
    path = folder / "tiny.py"
    path.write_text(source)
    return path


SCENARIOS = textwrap.dedent("""\
    scenarios:
      - {name: s1_known, kind: static_known, map: {file: scenario1}, start: [0, 0], goal: [29, 29]}
      - {name: s1_dynamic, kind: dynamic_unknown, map: {file: scenario1}, start: [0, 0], goal: [29, 29],
         unknown_obstacles: [[10, 12, 11, 13]],
         pedestrians: [{a: [14.0, 20.0], b: [22.0, 20.0], speed: 0.6}]}
    """)


def config(folder: Path, algorithms: str, name: str = "cfg", trials: int = 1) -> Path:
    write_plugins(folder)
    path = folder / f"{name}.yaml"
    path.write_text(f"name: {name}\ntrials: {trials}\nbase_seed: 17\n" + SCENARIOS + "algorithms:\n"
                    + textwrap.indent(textwrap.dedent(algorithms), "  "))
    return path


# ----------------------------------------------------------------------------- seeds


def test_plugin_seed_is_a_pure_function_of_the_trial_seed_and_the_name():
    a = plugin_seed(123456, "mppi")
    assert a == plugin_seed(123456, "mppi") and 0 <= a < 2 ** 32
    assert len({a, plugin_seed(123457, "mppi"), plugin_seed(123456, "mppi_2000")}) == 3
    # the same in fresh interpreters with other string hashes (no Python hash() in it)
    code = "from soadwa_cli.experiments.builtin_plugins import plugin_seed; print(plugin_seed(123456, 'mppi'))"
    for hash_seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed,
               "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
        assert out.returncode == 0 and int(out.stdout) == a, out.stderr


def test_the_adapter_passes_the_seed_to_a_factory_that_takes_one(tmp_path):
    from soadwa_cli.experiments.plugins import PluginLocalPlanner
    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.local_planning.dwa import DWAConfig
    from soadwa_cli.robot import RobotConfig

    tiny = write_plugins(tmp_path)
    grid, goal = GridMap(np.zeros((10, 10), bool)), np.array([9.0, 9.0])

    def adapter(attribute: str, algorithm: str, trial_seed):
        ref = PluginRef.make(f"{tiny}:{attribute}", {}, "local", algorithm)
        return PluginLocalPlanner(ref, RobotConfig(), DWAConfig(), grid, goal, None, "test", trial_seed)

    seeded = adapter("SeededPlanner", "mine", 99)
    assert seeded.plugin.seed == seeded.seed == plugin_seed(99, "mine")
    assert adapter("SeededPlanner", "other", 99).plugin.seed == plugin_seed(99, "other") != seeded.seed
    assert adapter("SeededPlanner", "mine", None).plugin.seed == 0  # no trial seed: the factory's default
    assert adapter("Unseeded", "mine", 99).plugin.speed == 0.4  # no seed keyword: none passed
    assert accepts_seed(SeededPlanner) and not accepts_seed(Unseeded) and not accepts_seed(SeededPlanner(seed=1))


def test_a_config_cannot_set_the_seed(tmp_path):
    path = config(tmp_path, '- {name: mine, base: dwa, local_planner_plugin: "tiny.py:SeededPlanner", '
                            'local_planner_options: {seed: 3}}\n')
    with pytest.raises(InputError) as info:
        load_config(path, validate_maps=False)
    message = str(info.value)
    assert "key 'algorithms[0].local_planner_options.seed'" in message and "algorithm 'mine'" in message
    assert "trial's seed" in message and "\n" not in message


def test_seeded_rows_are_reproducible_and_leave_the_other_algorithms_alone(tmp_path):
    """Adding algorithms (seeded plugins among them, in any order) changes no other algorithm's row;
    a seeded plugin's row is the same run again, and another name draws another stream."""
    alone = load_config(config(tmp_path, "- dwa\n- soa_dwa\n", "alone"))
    mixed = load_config(config(tmp_path, """\
        - {name: seeded, base: dwa, local_planner_plugin: "tiny.py:SeededPlanner"}
        - dwa
        - {name: seeded_too, base: dwa, local_planner_plugin: "tiny.py:SeededPlanner"}
        - soa_dwa
        """, "mixed"))

    def rows(cfg, key):
        return {r["algorithm"]: {k: v for k, v in r.items() if k not in TIMING_COLUMNS}
                for r in run_trial(cfg, key).rows}

    for key in (TrialKey(0, 0), TrialKey(1, 0)):
        a, b = rows(alone, key), rows(mixed, key)
        for name in ("dwa", "soa_dwa"):
            pd.testing.assert_frame_equal(pd.DataFrame([a[name]]), pd.DataFrame([b[name]]))
        again = rows(mixed, key)
        pd.testing.assert_frame_equal(pd.DataFrame([b["seeded"]]), pd.DataFrame([again["seeded"]]))
        assert b["seeded"]["seed"] == b["seeded_too"]["seed"] == a["dwa"]["seed"]  # the trial's seed column
        assert b["seeded"]["path_length_m"] != b["seeded_too"]["path_length_m"]  # their own streams


def test_seeded_trials_are_the_same_with_two_worker_processes(tmp_path):
    from soadwa_cli.experiments.runner import run_experiment

    cfg = load_config(config(tmp_path, '- {name: seeded, base: dwa, local_planner_plugin: "tiny.py:SeededPlanner"}\n',
                             "workers", trials=2))
    one, two = (run_experiment(cfg, workers=w).trials.drop(columns=TIMING_COLUMNS) for w in (1, 2))
    pd.testing.assert_frame_equal(one, two)


# ----------------------------------------------------------------------------- registry, entry points


def test_the_built_in_plugins_are_the_pyprojects_entry_points():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["entry-points"]["soadwa.planners"] == dict(BUILTIN_PLUGINS)
    assert dict(BUILTIN_PLUGINS) == {
        "dwb": "soadwa_cli.local_planning.dwb:DWBController", "mppi": "soadwa_cli.local_planning.mppi:MPPIController",
        "rpp": "soadwa_cli.local_planning.rpp:RPPController", "navfn": "soadwa_cli.global_planning.navfn:NavFnPlanner",
        "theta_star": "soadwa_cli.global_planning.theta_star:ThetaStarPlanner"}
    for name, target in BUILTIN_PLUGINS.items():
        assert resolve_target(name) == target


def test_the_registry_entries():
    for name in FIELD_CONTROLLERS:
        spec = ALGORITHMS[name]
        assert (spec.global_planner_plugin, spec.guidance, spec.local_planner_plugin) == ("navfn", "key_points", name)
        assert spec.closed_loop and not spec.terms and spec.global_method is None
    for name in ("navfn", "theta_star"):
        spec = ALGORITHMS[name]
        assert spec.global_planner_plugin == name and not spec.closed_loop and spec.local_planner_plugin is None


def test_configs_without_them_load_whatever_their_modules(tmp_path, monkeypatch):
    """The registry resolves nothing until a config uses a plugin: with every built-in target
    pointing nowhere, the article's configs and `soadwa algorithms` still work."""
    monkeypatch.setattr(builtin_plugins, "BUILTIN_PLUGINS", {n: "no_such_module_xyz:Planner" for n in BUILTIN_PLUGINS})
    for name in ("table5_soa_dwa", "table6_lab", "table1_random_astar"):
        assert "mppi" not in load_config(name, validate_maps=False).algorithms
    from soadwa_cli.api.catalog import algorithm_listing

    listing = algorithm_listing()
    assert {"dwb", "mppi", "rpp", "navfn", "theta_star"} <= {a["name"] for a in listing["algorithms"]}
    with pytest.raises(InputError, match=r"key 'algorithms\[1\]\.global_planner_plugin'.*cannot import"):
        load_config(config(tmp_path, "- dwa\n- mppi\n"), validate_maps=False)


def test_a_variant_with_another_global_planner():
    _, specs = parse_algorithm_list([{"name": "ts_mppi", "base": "mppi", "global_planner_plugin": "theta_star"},
                                     {"name": "mppi_big", "base": "mppi", "local_planner_options": {"batch_size": 2000}}],
                                    "algorithms", "c.yaml")
    ts, big = specs
    assert (ts.global_planner_plugin, ts.guidance, ts.local_planner_plugin) == ("theta_star", "key_points", "mppi")
    assert big.local_planner_options == {"batch_size": 2000} and big.global_planner_plugin == "navfn"


def test_the_global_local_shorthand():
    names, specs = parse_algorithm_list([
        {"global": "navfn", "local": "mppi"},
        {"global": "theta_star", "local": "dwb", "name": "theta_dwb", "local_planner_options": {"sim_time": 2.0}},
        {"global": "improved_astar", "local": "rpp"},
        {"global": "theta_star", "local": "dwa"},
    ], "algorithms", "c.yaml")
    assert names == ["navfn+mppi", "theta_dwb", "improved_astar+rpp", "theta_star+dwa"]
    pair, theta_dwb, astar_rpp, theta_dwa = specs
    assert (pair.global_planner_plugin, pair.guidance, pair.local_planner_plugin, pair.base) == (
        "navfn", "key_points", "mppi", "mppi")
    assert theta_dwb.global_planner_plugin == "theta_star" and dict(theta_dwb.local_planner_options) == {
        "max_vel_x": 10.0, "max_speed_xy": 10.0, "max_vel_theta": 10.0, "sim_time": 2.0}  # the base's, then the variant's
    assert (astar_rpp.global_method, astar_rpp.global_planner_plugin, astar_rpp.local_planner_plugin) == (
        "improved_astar", None, "rpp")
    assert (theta_dwa.global_planner_plugin, theta_dwa.guidance, theta_dwa.terms) == (
        "theta_star", "key_points", ALGORITHMS["dwa"].terms)


@pytest.mark.parametrize("item, words", [
    ({"global": "navfn"}, "key 'algorithms[0].local': the {global: ..., local: ...} shorthand needs both"),
    ({"local": "mppi"}, "key 'algorithms[0].global': the {global: ..., local: ...} shorthand needs both"),
    ({"global": "navfn", "local": "mppi", "colour": 1}, "unknown key 'algorithms[0].colour'"),
    ({"global": "mppi", "local": "navfn"}, "key 'algorithms[0].global': 'mppi' is not a global-only algorithm"),
    ({"global": "navfn", "local": "astar"}, "key 'algorithms[0].local': 'astar' is not a closed-loop algorithm"),
    ({"global": "nosuch", "local": "mppi"}, "key 'algorithms[0].global': unknown algorithm 'nosuch'"),
    ({"global": "improved_astar", "local": "mppi", "global_planner_options": {"x": 1}},
     "key 'algorithms[0].global_planner_options': 'improved_astar' is a built-in method"),
    ({"global": "improved_astar_plus", "local": "mppi"}, "key 'algorithms[0].global': 'improved_astar_plus' runs "
                                                          "profile 'soadwa'"),
])
def test_the_shorthand_errors_name_the_key(item, words):
    with pytest.raises(InputError) as info:
        parse_algorithm_list([item], "algorithms", "c.yaml")
    assert words in str(info.value) and "\n" not in str(info.value)


def test_a_global_plugin_may_return_any_object_with_the_fields():
    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.robot import RobotConfig

    class Plain:
        def plan(self, grid, start, goal, robot):
            return types.SimpleNamespace(status="found", path=np.array([[0.0, 0.0], [0.0, 4.0], [4.0, 4.0]]),
                                         key_points=None, expanded=np.int64(5))

    sys.modules["plain_result_plugin_for_test"] = types.SimpleNamespace(P=Plain)
    try:
        plan = plan_with_plugin(PluginRef.make("plain_result_plugin_for_test:P", {}, "global", "alg"),
                                GridMap(np.zeros((5, 5), bool)), (0, 0), (4, 4), RobotConfig(), "here")
    finally:
        del sys.modules["plain_result_plugin_for_test"]
    assert plan.found and plan.expanded == 5 and np.array_equal(plan.key_points, plan.path)


# ----------------------------------------------------------------------------- options and parameters


def test_an_unknown_option_is_one_line_naming_it_and_the_algorithm(tmp_path, run_cli):
    path = config(tmp_path, '- dwa\n- {name: mine, base: dwa, local_planner_plugin: "tiny.py:Tunable", '
                            'local_planner_options: {lookahead_distance: 1.0}}\n')
    rc, out, err = run_cli("algorithms", "--config", path)
    assert rc == 2 and out == "" and err.count("\n") == 1, err
    assert "key 'algorithms[1].local_planner_options.lookahead_distance'" in err and "algorithm 'mine'" in err
    assert "unknown option 'lookahead_distance' (its options: lookahead_dist, use_velocity_scaled_lookahead_dist)" in err


def test_parameter_tables_are_read_without_importing(tmp_path, run_cli):
    tiny = write_plugins(tmp_path)
    rows = plugin_parameters(f"{tiny}:Tunable")
    assert rows == [{"name": "lookahead_dist", "default": 0.6, "unit": "m",
                     "source": "nav2_regulated_pure_pursuit_controller docs"},
                    {"name": "use_velocity_scaled_lookahead_dist", "default": False, "unit": "", "source": "the same docs"}]
    assert not any(getattr(m, "__file__", None) == str(tiny.resolve()) for m in list(sys.modules.values()))  # read, not imported
    (tmp_path / "computed.py").write_text("NAV2_PARAMETERS = tuple([('a', 1, '', 'x')])\n")
    (tmp_path / "none.py").write_text("X = 1\n")
    assert plugin_parameters(f"{tmp_path / 'computed.py'}:P") is None  # not a literal: no table
    assert plugin_parameters(f"{tmp_path / 'none.py'}:P") is None
    assert plugin_parameters("no_such_module_xyz.sub:P") is None
    path = config(tmp_path, '- dwa\n- {name: mine, base: dwa, local_planner_plugin: "tiny.py:Tunable", '
                            'local_planner_options: {lookahead_dist: 0.9}}\n')
    rc, out, err = run_cli("algorithms", "--config", path, "--json")
    assert rc == 0, err
    listing = {a["name"]: a for a in json.loads(out)["algorithms"]}
    assert listing["dwa"]["parameters"] == {}
    assert listing["mine"]["parameters"]["local"][0] == {**rows[0], "value": 0.9}
    assert "value" not in listing["mine"]["parameters"]["local"][1]
    rc, out, err = run_cli("algorithms", "--config", path)
    assert rc == 0, err
    assert "lookahead_dist = 0.6 m (this config: 0.9)  [nav2_regulated_pure_pursuit_controller docs]" in out
    assert "use_velocity_scaled_lookahead_dist = false  [the same docs]" in out


def test_the_built_in_listing_has_a_table_for_each_module_that_is_there(run_cli):
    rc, out, err = run_cli("algorithms", "--json")
    assert rc == 0, err
    listing = {a["name"]: a for a in json.loads(out)["algorithms"]}
    for name in FIELD_CONTROLLERS:
        tables = listing[name]["parameters"]
        assert ("local" in tables) == (not _missing(MODULES[name]))
        assert ("global" in tables) == (not _missing(MODULES["navfn"]))
    for name in ("navfn", "theta_star"):
        assert ("global" in listing[name]["parameters"]) == (not _missing(MODULES[name]))


# ----------------------------------------------------------------------------- benchmarks and tables


@pytest.mark.parametrize("name", ["barn_test", "barn_all", "crowd_density"])
def test_the_benchmarks_run_the_field_controllers(name):
    data = read_yaml_file(ROOT / "configs" / f"{name}.yaml")  # as written (loading needs the modules)
    assert data["algorithms"] == ["dwa", "soa_dwa", "soa_dwa_plus", *FIELD_CONTROLLERS]
    assert data["reference_algorithm"] == "soa_dwa"


@pytest.mark.parametrize("field, article", [("table5_field", "table5_soa_dwa"), ("table6_field", "table6_lab")])
def test_the_optional_table_rows_meet_the_articles_worlds(field, article):
    """The same scenarios in the same order, seed, trials and profile as the article's config, so
    trial i of every scenario meets the same world (its seed depends on these alone), and
    soa_dwa's rows are the article run's; the article's config is untouched."""
    ours, theirs = (read_yaml_file(ROOT / "configs" / f"{n}.yaml") for n in (field, article))
    for key in ("scenarios", "base_seed", "trials", "profile", "reference_algorithm"):
        assert ours[key] == theirs[key], key
    assert ours["reference_algorithm"] == "soa_dwa" and "soa_dwa" in ours["algorithms"]
    assert set(FIELD_CONTROLLERS) <= set(ours["algorithms"])
    assert not set(FIELD_CONTROLLERS) & set(theirs["algorithms"])
    if field == "table5_field":
        assert {"navfn", "theta_star"} <= set(ours["algorithms"])


def test_the_default_reproduction_runs_the_articles_experiments_only(run_cli):
    from soadwa_cli.analysis.reproduce import reproduce
    from soadwa_cli.analysis.reproduction import EXPERIMENTS, FIELD_EXPERIMENTS

    assert inspect.signature(reproduce).parameters["field_planners"].default is False
    assert [n for _, n in FIELD_EXPERIMENTS] == ["table5_field", "table6_field"]
    assert not {n for _, n in FIELD_EXPERIMENTS} & {n for _, n in EXPERIMENTS}
    rc, out, err = run_cli("reproduce", "--help")
    assert rc == 0 and "--field-planners" in out


def test_bench_rows_of_the_field_planners(tmp_path, monkeypatch):
    from soadwa_cli.bench import FIELD_BENCH_MODULES, field_planner_rows
    from soadwa_cli.cli.timing import field_planner_lines

    assert FIELD_BENCH_MODULES == ("soadwa_cli.local_planning.mppi_bench", "soadwa_cli.local_planning.dwb_bench",
                                   "soadwa_cli.local_planning.rpp_bench", "soadwa_cli.global_planning.planners_bench")
    package = tmp_path / "fakebench_xyz"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "good_bench.py").write_text(
        "def bench_rows(repeats=20):\n"
        "    return [dict(name='fake step', reference_s=2e-3, compiled_s=1e-4, ratio=20.0, note='batch 2')]\n")
    (package / "bad_bench.py").write_text("def bench_rows(repeats=20):\n    return [dict(name='x')]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    rows, skipped = field_planner_rows(("fakebench_xyz.good_bench", "fakebench_xyz.missing_bench",
                                        "no_such_package_xyz.mppi_bench"))
    assert rows == [{"name": "fake step", "reference_s": 2e-3, "compiled_s": 1e-4, "ratio": 20.0, "note": "batch 2",
                     "module": "fakebench_xyz.good_bench"}]
    assert skipped == ["fakebench_xyz.missing_bench: not installed, no rows",
                       "no_such_package_xyz.mppi_bench: not installed, no rows"]
    with pytest.raises(ValueError, match="a row without reference_s, compiled_s, ratio, note"):
        field_planner_rows(("fakebench_xyz.bad_bench",))
    lines = field_planner_lines({"field_planners": rows, "field_planners_skipped": skipped})
    assert lines[1] == "  fake step: 100.0 µs (numpy reference 2.000 ms, 20.0x); batch 2"
    assert lines[2] == "  skipped: fakebench_xyz.missing_bench: not installed, no rows"
    assert field_planner_lines({}) == []


# ----------------------------------------------------------------------------- with the modules there


@needs("dwb", "mppi", "rpp", "navfn")
def test_the_bundled_benchmarks_load_with_the_field_controllers():
    for name in ("barn_test", "crowd_density"):
        cfg = load_config(name, validate_maps=False)
        assert set(FIELD_CONTROLLERS) <= set(cfg.algorithms)
        for controller in FIELD_CONTROLLERS:
            assert cfg.algorithm(controller).local_planner_plugin == BUILTIN_PLUGINS[controller]


@needs("dwb", "mppi", "rpp", "navfn", "theta_star")
@pytest.mark.parametrize("name", sorted(BUILTIN_PLUGINS))
def test_each_modules_table_is_its_constructors_options(name):
    from soadwa_cli.experiments.plugins import load_target

    target = BUILTIN_PLUGINS[name]
    rows = plugin_parameters(name)
    assert rows, f"{target}: no literal NAV2_PARAMETERS"
    sig = inspect.signature(load_target(target, name))
    # seed comes from the trial, compiled is soadwa's switch between the kernel and the reference
    options = {n: p.default for n, p in sig.parameters.items() if n not in ("seed", "compiled")}
    assert sorted(r["name"] for r in rows) == sorted(options)
    for row in rows:
        default = options[row["name"]]
        assert row["default"] == (list(default) if isinstance(default, tuple) else default), row["name"]
    if name in FIELD_CONTROLLERS:  # seeded from the trial (the interface of issue 24)
        assert accepts_seed(load_target(target, name))


@needs("mppi", "navfn")
def test_an_unknown_nav2_option_is_refused_at_load(tmp_path):
    path = config(tmp_path, "- {name: mppi_big, base: mppi, local_planner_options: {batch_sizee: 2000}}\n")
    with pytest.raises(PluginError) as info:
        load_config(path, validate_maps=False)
    assert "key 'algorithms[0].local_planner_options.batch_sizee'" in str(info.value)
    assert "algorithm 'mppi_big'" in str(info.value) and "\n" not in str(info.value)
    ok = config(tmp_path, "- {name: mppi_big, base: mppi, local_planner_options: {batch_size: 2000}}\n", "ok")
    assert load_config(ok, validate_maps=False).algorithm("mppi_big").local_planner_options == {"batch_size": 2000}


@needs("dwb", "mppi", "rpp", "navfn", "theta_star")
def test_the_field_planners_run_one_barn_world_and_a_pair(tmp_path):
    """barn_test on world 0, one run: a row for each controller with BARN's columns; and the
    shorthand pair {global: theta_star, local: mppi} and the global-only planners on scenario1."""
    from soadwa_cli import api
    from soadwa_cli.benchmarks import barn

    sets = ["scenarios[0].barn.worlds=[0]", "algorithms=[dwa, dwb, mppi, rpp]", "reference_algorithm=dwa"]
    run, _ = api.run_config("barn_test", trials=1, workers=1, out=tmp_path / "barn", sets=sets)
    t = run.trials
    assert list(t["algorithm"]) == ["dwa", "dwb", "mppi", "rpp"]
    assert t[list(barn.COLUMNS)].notna().all().all()
    assert set(t["outcome"]) <= {"reached", "collision", "timeout", "stuck"}
    assert (t.loc[t["algorithm"] != "dwa", "local_planning_time_s"] > 0).all()
    cfg = load_config(config(tmp_path, "- navfn\n- theta_star\n- {global: theta_star, local: mppi}\n", "pair"))
    rows = {r["algorithm"]: r for r in run_trial(cfg, TrialKey(0, 0)).rows}
    assert rows["navfn"]["success"] and rows["theta_star"]["success"]
    assert rows["theta_star+mppi"]["outcome"] in {"reached", "collision", "timeout", "stuck"}
    # a built-in the config does not list, by name (soadwa simulate CONFIG --algorithm rpp)
    single = api.simulate_once(tmp_path / "pair.yaml", algorithm="rpp", scenario="s1_known")
    assert single["status"] in {"reached", "collision", "timeout", "stuck"} and single["global_path"]


def test_the_field_planners_have_their_own_colour_and_marker():
    from soadwa_cli.analysis.plot_style import ALG_MARKER, ALG_STYLE

    closed = ["dwa", "soa_dwa", "soa_dwa_plus", "fusion_keynode", "fusion_bspline", *FIELD_CONTROLLERS]
    assert len({ALG_MARKER[a] for a in closed}) == len(closed)
    assert len({ALG_STYLE[a][0] for a in closed}) == len(closed)
    planners = ["astar", "improved_astar", "navfn", "theta_star"]
    assert len({ALG_STYLE[a][0] for a in planners}) == len({ALG_MARKER[a] for a in planners}) == len(planners)


def test_a_built_in_planners_provenance_is_its_own_files():
    """soadwa's own planner is hashed as its module and the files named after it beside it (its
    kernel), not the whole package: a change elsewhere in soadwa leaves --resume possible."""
    import importlib

    from soadwa_cli.experiments.plugins import _source_files

    where, files = _source_files(importlib.import_module("soadwa_cli.local_planning.dwa"))
    assert where.endswith("dwa.py") and [f.name for f in files] == ["dwa.py", "dwa_kernel.py"]
    example = types.ModuleType("some_plugin_package_xyz.planner")
    example.__file__ = str(ROOT / "tests" / "plugin_example" / "src" / "soadwa_example_plugins" / "theta_star.py")
    assert _source_files(example)[1] == [Path(example.__file__)]  # a plugin outside a package: its file


def test_a_replan_of_a_plugin_controller_becomes_its_global_path():
    """nav2's controllers follow the whole path: after a replan (the behaviour tree's, every second
    on the map as sensed) the local planner plugin gets the new path; a failed replan keeps the old."""
    from types import SimpleNamespace

    from soadwa_cli.experiments.runner import path_following

    planner = SimpleNamespace(global_path=np.zeros((2, 2)))
    new = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 3.0]])
    plans = iter([SimpleNamespace(found=True, path=new), SimpleNamespace(found=False, path=np.empty((0, 2)))])
    replan = path_following(lambda occupancy, position: next(plans), planner)
    assert replan(None, (0.0, 0.0)).found and np.array_equal(planner.global_path, new)
    assert not replan(None, (0.0, 0.0)).found and np.array_equal(planner.global_path, new)


def test_nav2_controllers_replan_and_recover_as_nav2s_default_tree():
    from soadwa_cli.experiments.registry import get_algorithm

    for name in ("dwb", "mppi", "rpp"):
        nav = dict(get_algorithm(name).navigation)
        assert nav == {"replan": True, "recoveries": ["spin", "wait", "back_up"]}, name


def test_a_plugin_planner_replans_from_the_robots_cell_on_the_map_as_sensed(monkeypatch):
    from types import SimpleNamespace

    from soadwa_cli.experiments import plugins
    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.robot import RobotConfig
    from soadwa_cli.sim import scenario

    seen = []
    monkeypatch.setattr(plugins, "plan_with_plugin", lambda ref, grid, start, goal, robot, where: seen.append(
        (ref, grid.occupancy.copy(), start, goal, where)) or "plan")
    cfg = SimpleNamespace(robot=RobotConfig())
    grid = GridMap(np.zeros((6, 6), bool), 1.0)
    sensed = np.zeros((6, 6), bool)
    sensed[2, 3] = True
    ref = PluginRef.make("navfn", {}, "global", "x")
    replan = scenario.replanner_for(cfg, SimpleNamespace(goal=(5, 5)), grid, ref, None, "here")
    assert replan(sensed, (1.1, 0.9)) == "plan"
    got_ref, occupancy, start, goal, where = seen[0]
    assert got_ref == ref and occupancy[2, 3] and start == (1, 1) and goal == (5, 5) and where == "here"


def test_a_config_with_nav2s_planners_loads_their_kernels_first():
    from soadwa_cli.experiments.runner import kernel_groups

    assert "nav2" in kernel_groups(load_config("barn_test", validate_maps=False))
    assert "nav2" not in kernel_groups(load_config("table5_soa_dwa", validate_maps=False))
