"""Validation everywhere, exit codes and machine-readable output.

* NaN and +-inf in every float key of the config schema (generated from the dataclasses) are
  refused, naming the key; so are values beyond the bounds;
* YAML: ``1e-6`` is a number, duplicate keys and the 461-byte alias bomb are refused (the bomb in
  bounded time and memory), error lines quote at most a short prefix of a bad value;
* start == goal, maps beyond the memory limit, ``stats --reference`` not in the table;
* exit codes 0 / 1 / 2, ``--json`` of run, ablate, stats and plan, ``--version``, ``-h``,
  ``soadwa configs``, plain progress lines when stderr is not a terminal.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import textwrap
import tracemalloc
import typing

import pytest

from tests.limits import HANG_GUARD_S
import yaml

from soadwa_cli import api
from soadwa_cli.errors import InputError
from soadwa_cli.experiments.config import ExperimentConfig, load_config
from cli_in_process import main_in_process as _main

BASE = {
    "name": "nan_case", "trials": 1, "algorithms": ["soa_dwa"],
    "scenarios": [{"name": "s", "kind": "dynamic_unknown", "map": {"file": "scenario1"}, "start": [0, 0],
                   "goal": [29, 29], "pedestrians": [{"a": [6.0, 1.0], "b": [2.0, 5.0]}]}],
}


def float_keys(cls=ExperimentConfig, prefix: str = "") -> list[tuple[str, bool]]:
    """(dotted key, is a tuple of floats) of every float field under dataclass `cls`; lists of
    dataclasses are entered at index 0."""
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if not f.init or f.name in ("source", "base_dir"):
            continue
        tp = hints[f.name]
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if typing.get_origin(tp) in (typing.Union, getattr(__import__("types"), "UnionType")) and len(args) == 1:
            tp = args[0]
        key = f"{prefix}{f.name}"
        origin = typing.get_origin(tp)
        if tp is float:
            out.append((key, False))
        elif origin is tuple and float in typing.get_args(tp):
            out.append((key, True))
        elif dataclasses.is_dataclass(tp):
            out += float_keys(tp, key + ".")
        elif origin is list and dataclasses.is_dataclass(typing.get_args(tp)[0]):
            out += float_keys(typing.get_args(tp)[0], key + "[0].")
    return out


def _set(data: dict, key: str, value) -> dict:
    data = json.loads(json.dumps(data))
    parts = [p for chunk in key.split(".") for p in chunk.replace("]", "").split("[")]
    node = data
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        index = int(part) if part.isdigit() else part
        if isinstance(node, list):
            node = node[index]
        else:
            node = node.setdefault(index, [] if nxt.isdigit() else {})
    node[parts[-1]] = value
    return data


FLOAT_KEYS = float_keys()


def test_the_schema_walk_finds_the_float_keys():
    keys = {k for k, _ in FLOAT_KEYS}
    for key in ("robot.radius_m", "dwa.dt", "dwa.horizon_s", "dwa.weights.heading", "simulation.goal_tolerance_m",
                "global_planner.spline_step", "scenarios[0].map.resolution", "scenarios[0].pedestrians[0].a",
                "scenarios[0].start_heading_deg", "metrics.min_turn_angle_deg", "guidance.sync_speed"):
        assert key in keys, key
    assert len(keys) >= 40


@pytest.mark.parametrize("key, is_tuple", FLOAT_KEYS, ids=[k for k, _ in FLOAT_KEYS])
def test_nan_and_inf_are_refused_in_every_float_key(tmp_path, key, is_tuple):
    for bad in (math.nan, math.inf, -math.inf):
        value = [bad, 1.0] if is_tuple else bad
        path = tmp_path / "c.yaml"
        data = _set(BASE, key, value)
        if ".barn." in key:  # a BARN section needs its worlds, and sets the scenario's map, start and goal
            data = _set(data, key.rsplit(".", 1)[0] + ".worlds", [0])
            for name in ("map", "start", "goal"):
                data["scenarios"][0].pop(name, None)
        if ".missions." in key:  # a missions scenario draws its own start and goal
            for name in ("start", "goal"):
                data["scenarios"][0].pop(name, None)
        path.write_text(yaml.safe_dump(data))
        with pytest.raises(InputError) as info:
            load_config(path)
        message = str(info.value)
        assert f"key '{key}" in message and "finite" in message, message
        assert len(message) < 300


def test_the_base_config_of_the_nan_cases_is_valid(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(BASE))
    load_config(path)


@pytest.mark.parametrize("key, value, mention", [
    ("robot.radius_m", 1e6, "<= 10"), ("trials", 10 ** 12, "<= 100000"), ("dwa.weights.heading", 1e300, "<="),
    ("scenarios[0].map.resolution", 1e9, "<= 100"), ("simulation.max_time_s", -5.0, ">="),
    ("base_seed", 2 ** 70, "<="), ("robot.max_speed", 10 ** 400, "too large"),
])
def test_values_beyond_the_bounds_are_refused(tmp_path, key, value, mention):
    path = tmp_path / "c.yaml"
    text = yaml.safe_dump(_set(BASE, key, 0)).replace(f"{key.split('.')[-1]}: 0\n",
                                                      f"{key.split('.')[-1]}: {value}\n")
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_config(path)
    assert f"key '{key}'" in str(info.value) and mention in str(info.value), str(info.value)


def test_yaml_numbers_duplicates_and_long_values(tmp_path):
    path = tmp_path / "c.yaml"
    text = yaml.safe_dump(BASE)
    path.write_text(text + "global_planner: {safety_margin_m: 1e-6, spline_step: 2E-2}\n")
    cfg = load_config(path)
    assert cfg.global_planner.safety_margin_m == 1e-6 and cfg.global_planner.spline_step == 0.02
    path.write_text(text + "trials: 2\n")
    with pytest.raises(InputError, match="duplicate key 'trials'"):
        load_config(path)
    path.write_text(text.replace("trials: 1", "trials: " + "x" * 10_000))
    with pytest.raises(InputError) as info:
        load_config(path)
    assert "key 'trials'" in str(info.value) and len(str(info.value)) < 200


ALIAS_BOMB = textwrap.dedent("""\
    a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
    b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
    c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
    d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
    e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
    f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
    g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
    h: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]
    name: bomb
    algorithms: [astar]
    scenarios: []
    trials: [*h,*h,*h,*h,*h,*h,*h,*h,*h]
    """)


def test_the_alias_bomb_fails_fast_in_bounded_memory(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(ALIAS_BOMB)
    assert len(ALIAS_BOMB.encode()) < 520
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match="aliases expand to more than") as info:
            load_config(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 1024 ** 2, peak  # refused before expanding: bounded memory, so bounded time
    assert len(str(info.value)) < 200


def test_recursive_and_deep_yaml_is_refused(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("name: &x [*x]\n")
    with pytest.raises(InputError, match="recursive alias"):
        load_config(path)
    path.write_text("name: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(InputError, match="nested deeper"):
        load_config(path)


def test_start_equal_to_goal_is_refused_with_one_line(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(_set(BASE, "scenarios[0].goal", [0, 0])))
    with pytest.raises(InputError, match=r"start and goal are the same cell \(0, 0\)"):
        load_config(path)
    with pytest.raises(InputError, match="same cell"):
        api.plan_once("scenario1", (3, 0), (3, 0))
    with pytest.raises(InputError, match="same cell"):
        api.simulate_once(map_file="scenario1", start=(0, 0), goal=(0, 0))


def test_maps_beyond_the_memory_limit_are_refused(tmp_path, monkeypatch):
    import numpy as np

    np.save(tmp_path / "big.npy", np.zeros((600, 600), np.uint8))
    monkeypatch.setenv("SOADWA_MAX_MEMORY_GB", "0.1")
    with pytest.raises(InputError, match=r"a 600 x 600 map needs about 0.2 GB, more than the limit of 102 MB"):
        api.plan_once(str(tmp_path / "big.npy"), (0, 0), (599, 599))
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"name": "r", "algorithms": ["astar"], "scenarios": [
        {"name": "r", "map": {"random": {"width": 5000, "height": 5000, "obstacles": 10}}, "start": [0, 0],
         "goal": [9, 9]}]}))
    with pytest.raises(InputError, match="scenarios\\[0\\].map: a 5000 x 5000 map needs about"):
        load_config(path)
    # one 30 x 30 trial's process fits (about 0.2 GB with every kernel loaded), two at once do not
    monkeypatch.setenv("SOADWA_MAX_MEMORY_GB", "0.3")
    with pytest.raises(InputError, match="for 2 workers at once, more than the limit of 0.3 GB"):
        api.run_config("table3_ablation_astar", trials=1, workers=2, out=tmp_path / "res")
    assert not (tmp_path / "res").exists() and not list(tmp_path.glob(".res*"))
    monkeypatch.setenv("SOADWA_MAX_MEMORY_GB", "lots")
    with pytest.raises(InputError, match="SOADWA_MAX_MEMORY_GB"):
        api.plan_once("scenario1", (0, 0), (29, 29))


def test_cli_numbers_must_be_finite():
    for kwargs, option in (({"robot_radius": math.nan}, "--robot-radius"), ({"resolution": math.inf}, "--resolution"),
                           ({"resolution": -1.0}, "--resolution")):
        with pytest.raises(InputError, match=option):
            api.plan_once("scenario1", (0, 0), (29, 29), **kwargs)


# ----------------------------------------------------------------------------- the console script

TINY = textwrap.dedent("""\
    name: tiny
    trials: 2
    algorithms: [astar, improved_astar]
    scenarios:
      - name: s1
        map: {file: scenario1}
        start: [0, 0]
        goal: [29, 29]
    """)


def _cli(exe, *args, cwd, env):
    return subprocess.run([str(exe), *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=HANG_GUARD_S)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, soadwa_exe, cli_env):
    """`soadwa run tiny.yaml --json` through the console script (stderr is a pipe)."""
    root = tmp_path_factory.mktemp("json")
    (root / "tiny.yaml").write_text(TINY)
    proc = _cli(soadwa_exe, "run", "tiny.yaml", "--workers", "1", "--out", "res", "--json", cwd=root, env=cli_env)
    return root, proc


LONG = "a_folder_name_long_enough_that_an_80_column_console_would_wrap_the_line_" * 2


def test_run_json_shape_and_plain_progress(tiny_run):
    root, proc = tiny_run
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["status"] == "ok" and data["config"] == "tiny" and data["out_dir"] == "res"
    assert data["rows"] == 4 and data["trials"] == 2 and data["algorithms"] == ["astar", "improved_astar"]
    assert data["resumed"] is False and data["workers"] == 1
    cell = data["summary"][0]
    assert {"scenario", "algorithm", "n_trials", "success_rate", "metrics"} <= set(cell)
    assert {"n", "mean", "std"} == set(cell["metrics"]["path_length_m"])
    lines = proc.stderr.splitlines()
    assert "tiny.yaml: 2/2 trials (100 %)" in proc.stderr  # plain progress lines, not a bar
    assert all("\x1b" not in line for line in lines)


def test_piped_output_is_not_wrapped(tiny_run, monkeypatch):
    root, _ = tiny_run
    monkeypatch.chdir(root)
    rc, out, err = _main(["plot", "res", "--trials", "0", "--out", LONG])
    assert rc == 0, err
    assert out.splitlines() == [f"1 figure(s) written to {LONG}"]  # one line of 160 characters


def test_stats_json_and_reference_check(tiny_run, soadwa_exe, cli_env):
    root, _ = tiny_run
    proc = _cli(soadwa_exe, "stats", "res", "--reference", "improved_astar", "--json", cwd=root, env=cli_env)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["reference"] == "improved_astar" and data["alpha"] == 0.05
    assert data["anova"] and data["pairwise"] and {"metric", "reference", "algorithm"} <= set(data["pairwise"][0])
    rc, _, err = _main(["stats", str(root / "res"), "--reference", "nosuch"])
    assert rc == 2 and err.strip().splitlines() == [
        f"error: --reference: 'nosuch' is not an algorithm of {root}/res/trials.csv (algorithms: astar, "
        "improved_astar)"]


def test_exit_codes_and_plan_json(tmp_path, soadwa_exe, cli_env):
    (tmp_path / "wall.txt").write_text("....\n####\n....\n")
    proc = _cli(soadwa_exe, "plan", "--map", "wall.txt", "--start", "0,0", "--goal", "3,2", "--json", cwd=tmp_path,
                env=cli_env)
    assert proc.returncode == 1 and json.loads(proc.stdout)["status"] == "no_path"
    proc = _cli(soadwa_exe, "plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29", "--robot-radius",
                "nan", cwd=tmp_path, env=cli_env)
    assert proc.returncode == 2 and "--robot-radius" in proc.stderr and "Traceback" not in proc.stderr


def test_version_help_and_configs(tmp_path, soadwa_exe, cli_env, monkeypatch):
    from soadwa_cli import __version__

    proc = _cli(soadwa_exe, "--version", cwd=tmp_path, env=cli_env)
    assert proc.returncode == 0 and proc.stdout.strip() == f"soadwa {__version__}"
    proc = _cli(soadwa_exe, "run", "-h", cwd=tmp_path, env=cli_env)
    assert proc.returncode == 0 and "Usage" in proc.stdout and "--resume" in proc.stdout
    proc = _cli(soadwa_exe, "configs", cwd=tmp_path, env=cli_env)
    assert proc.returncode == 0
    for name in ("table1_random_astar", "table5_soa_dwa", "scenario1", "lab"):
        assert name in proc.stdout
    monkeypatch.chdir(tmp_path)
    rc, out, _ = _main(["configs", "show", "table3_ablation_astar"])
    assert rc == 0 and yaml.safe_load(out)["name"] == "table3_ablation_astar"
    rc, _, _ = _main(["configs", "copy", "table3_ablation_astar", "mine.yaml"])
    assert rc == 0 and (tmp_path / "mine.yaml").read_text().startswith("# Table 3")
    (tmp_path / "mine.yaml").write_text("my edits")
    rc, _, err = _main(["configs", "copy", "table3_ablation_astar", "mine.yaml"])
    assert rc == 2 and "already exists" in err
    assert (tmp_path / "mine.yaml").read_text() == "my edits"
    rc, _, _ = _main(["configs", "copy", "table3_ablation_astar", "mine.yaml", "--force"])
    assert rc == 0 and (tmp_path / "mine.yaml").read_text().startswith("# Table 3")
    load_config(tmp_path / "mine.yaml")  # the copy works where it is (bundled maps by name)
    (tmp_path / "sub").mkdir()
    rc, _, _ = _main(["configs", "copy", "scenario1", "sub"])
    assert rc == 0 and (tmp_path / "sub" / "scenario1.txt").is_file()
    rc, _, err = _main(["configs", "show", "nosuch"])
    assert rc == 2 and "no bundled config or map named 'nosuch'" in err




@pytest.mark.parametrize("command", ["run", "ablate", "plan", "simulate", "stats", "plot", "reproduce", "bench",
                                     "configs", "configs show", "configs copy", "maps convert", "maps info"])
def test_every_option_has_help(command):
    """-h works everywhere, and every option of every command has a help text."""
    rc, out, _ = _main([*command.split(), "-h"])
    assert rc == 0 and "Usage" in out
    from soadwa_cli import cli
    import typer.main

    group = typer.main.get_command(cli.app)
    cmd = group
    for part in command.split():
        cmd = cmd.commands[part]
    for param in cmd.params:
        assert getattr(param, "help", None), (command, param.name)
