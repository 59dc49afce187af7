"""Algorithms as configuration: inline definitions in a config's `algorithms:` list (a base and
overrides), their validation, the run's rows and manifest, and `soadwa algorithms`."""

from __future__ import annotations

import json
import pickle
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from soadwa_cli import api
from soadwa_cli.errors import InputError
from soadwa_cli.experiments.config import algorithm_settings, load_config
from soadwa_cli.experiments.registry import ALGORITHMS, get_algorithm

HEAD = textwrap.dedent("""\
    name: variants
    trials: 2
    base_seed: 11
    dwa: {weights: {velocity: 2}}
    scenarios:
      - {name: s1, kind: static_known, map: {file: scenario1}, start: [0, 0], goal: [29, 29]}
    """)


def write(tmp_path: Path, algorithms: str, name: str = "cfg.yaml") -> Path:
    path = tmp_path / name
    path.write_text(HEAD + "algorithms:\n" + textwrap.indent(textwrap.dedent(algorithms), "  "))
    return path


def error_of(path: Path) -> str:
    with pytest.raises(InputError) as info:
        load_config(path)
    return str(info.value)


def test_variant_overrides_weights_and_keeps_the_rest(tmp_path):
    cfg = load_config(write(tmp_path, """\
        - soa_dwa
        - {name: soa_dwa_heading1, base: soa_dwa, dwa: {weights: {heading: 1}}}
        - {name: short_horizon, base: soa_dwa, weights: {heading: 1}, dwa: {horizon_s: 1.0}}
        """))
    assert cfg.algorithms == ["soa_dwa", "soa_dwa_heading1", "short_horizon"]
    base, variant = cfg.algorithm("soa_dwa"), cfg.algorithm("soa_dwa_heading1")
    assert variant.terms == base.terms and variant.global_method == base.global_method
    assert variant.guidance == base.guidance and variant.base == "soa_dwa"
    _, dwa_base = algorithm_settings(cfg, base)
    _, dwa = algorithm_settings(cfg, variant)
    assert dwa.weights.heading == 1 and dwa_base.weights.heading == 2
    assert dwa.weights.velocity == 2 == dwa_base.weights.velocity  # the config's section still applies
    _, short = algorithm_settings(cfg, cfg.algorithm("short_horizon"))
    assert short.horizon_s == 1.0 and short.weights.heading == 1 and short.weights.velocity == 2
    assert get_algorithm("soa_dwa_heading1", cfg) is variant


def test_variant_of_a_variant_and_slots(tmp_path):
    cfg = load_config(write(tmp_path, """\
        - {name: a8, base: improved_astar, global_planner: {connectivity: 8}}
        - {name: a8_plus, base: a8, profile: soadwa, global_planner: {safety_margin_m: 0.1}}
        - {name: goal_only, base: soa_dwa, global_method: null, guidance: goal, terms: [heading, velocity]}
        - {name: pruned_guide, base: soa_dwa, global_method: astar_pruned}
        """))
    gp, _ = algorithm_settings(cfg, cfg.algorithm("a8_plus"))
    assert gp.connectivity == 8 and gp.safety_margin_m == 0.1 and gp.pruning == "shortest"
    goal_only = cfg.algorithm("goal_only")
    assert goal_only.global_method is None and goal_only.terms == ("heading", "velocity")
    assert cfg.algorithm("pruned_guide").terms == get_algorithm("soa_dwa").terms


@pytest.mark.parametrize("items, expected", [
    ("- {name: x, base: soa_dwa, colour: red}", "unknown key 'algorithms[0].colour'"),
    ("- {base: soa_dwa}", "key 'algorithms[0].name'"),
    ("- {name: soa_dwa, base: soa_dwa}", "'soa_dwa' is a built-in algorithm"),
    ("- {name: 'bad name', base: soa_dwa}", "is not a valid algorithm name"),
    ("- {name: x, base: nosuch}", "key 'algorithms[0].base': unknown algorithm 'nosuch'"),
    ("- {name: x, base: soa_dwa}\n- {name: x, base: dwa}", "key 'algorithms[1].name': algorithm 'x' is listed twice"),
    ("- soa_dwa\n- soa_dwa", "key 'algorithms[1]': algorithm 'soa_dwa' is listed twice"),
    ("- nosuch", "key 'algorithms[0]': unknown algorithm 'nosuch'"),
    ("- 42", "key 'algorithms[0]': expected an algorithm name or a mapping"),
    ("- {name: x, base: soa_dwa, terms: [heading, wobble]}", "unknown evaluation term 'wobble'"),
    ("- {name: x, base: soa_dwa, terms: []}", "needs at least one evaluation term"),
    ("- {name: x, base: soa_dwa, guidance: sideways}", "key 'algorithms[0].guidance': expected one of"),
    ("- {name: x, base: soa_dwa, weights: {heading: -1}}", "key 'algorithms[0].dwa.weights.heading': must be >= 0"),
    ("- {name: x, base: soa_dwa, weights: {speed: 1}}", "unknown key 'algorithms[0].dwa.weights.speed'"),
    ("- {name: x, base: soa_dwa, dwa: {horizon_s: .inf}}", "key 'algorithms[0].dwa.horizon_s'"),
    ("- {name: x, base: improved_astar, global_planner: {connectivity: 6}}",
     "key 'algorithms[0].global_planner.connectivity': expected one of 4, 8"),
    ("- {name: x, base: soa_dwa, weights: {heading: 1}, dwa: {weights: {heading: 2}}}", "give the weights once"),
    ("- {name: x, base: soa_dwa, dwa: 3}", "key 'algorithms[0].dwa': expected a mapping"),
    ("- {name: x, guidance: key_points, terms: [heading]}", "needs a global_method"),
    ("- {name: x, base: improved_astar, global_planner_options: {a: 1}}", "needs a global_planner_plugin"),
])
def test_invalid_definitions_name_the_file_and_key(tmp_path, items, expected):
    path = write(tmp_path, items + "\n")
    message = error_of(path)
    assert expected in message and str(path) in message


def test_algorithms_must_be_a_list(tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_text(HEAD + "algorithms: soa_dwa\n")
    assert "key 'algorithms': expected a list" in error_of(path)
    path.write_text(HEAD)
    assert "missing key 'algorithms'" in error_of(path)
    path.write_text(HEAD + "algorithms: []\n")
    assert "needs at least one algorithm" in error_of(path)


def test_scenario_subset_and_reference_may_name_variants(tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_text(HEAD.replace("goal: [29, 29]}", "goal: [29, 29], algorithms: [mine]}")
                    + "reference_algorithm: mine\nalgorithms:\n  - dwa\n  - {name: mine, base: soa_dwa}\n")
    cfg = load_config(path)
    assert cfg.scenario_algorithms(cfg.scenarios[0]) == ["mine"] and cfg.reference_algorithm == "mine"


def test_specs_pickle_and_the_manifest_records_them(tmp_path):
    cfg = load_config(write(tmp_path, "- {name: h1, base: soa_dwa, weights: {heading: 1}}\n"))
    twin = pickle.loads(pickle.dumps(cfg))
    assert twin == cfg and dict(twin.algorithm("h1").dwa) == {"weights": {"heading": 1}}
    json.dumps(cfg.as_dict())
    assert cfg.as_dict()["algorithm_specs"][0]["dwa"] == {"weights": {"heading": 1}}


def test_run_rows_of_a_variant_differ_only_by_its_settings(tmp_path):
    path = write(tmp_path, """\
        - soa_dwa
        - {name: same_as_soa_dwa, base: soa_dwa}
        - {name: soa_dwa_heading1, base: soa_dwa, weights: {heading: 1}}
        """)
    run, folder = api.run_config(path, workers=1, out=tmp_path / "res")
    t = pd.read_csv(folder / "trials.csv")
    assert list(t["algorithm"].unique()) == ["soa_dwa", "same_as_soa_dwa", "soa_dwa_heading1"]
    a, b, c = (t[t["algorithm"] == n].reset_index(drop=True) for n in t["algorithm"].unique())
    for col in ("path_length_m", "travel_time_s", "steps", "outcome"):
        assert list(a[col]) == list(b[col])  # a variant with no change is the same algorithm
    assert list(a["travel_time_s"]) != list(c["travel_time_s"])
    manifest = json.loads((folder / "manifest.json").read_text())
    names = [s["name"] for s in manifest["config"]["algorithm_specs"]]
    assert names == ["soa_dwa", "same_as_soa_dwa", "soa_dwa_heading1"]
    assert manifest["config"]["algorithm_specs"][2]["base"] == "soa_dwa"


def test_simulate_a_variant(tmp_path):
    path = write(tmp_path, "- {name: h1, base: soa_dwa, weights: {heading: 1}}\n")
    result = api.simulate_once(path, "h1", trial=0)
    assert result["algorithm"] == "h1" and result["outcome"] == "reached"
    with pytest.raises(InputError, match="--algorithm: unknown algorithm 'h2'.*defined in the config: h1"):
        api.simulate_once(path, "h2")


def test_algorithms_command(run_cli, tmp_path):
    rc, out, err = run_cli("algorithms", "--json")
    assert rc == 0, err
    listing = json.loads(out)
    assert [a["name"] for a in listing["algorithms"]] == list(ALGORITHMS)
    soa = next(a for a in listing["algorithms"] if a["name"] == "soa_dwa")
    assert soa["terms"] == list(get_algorithm("soa_dwa").terms) and soa["defined_in"] == "built-in"
    path = write(tmp_path, "- dwa\n- {name: h1, base: soa_dwa, weights: {heading: 1}}\n")
    rc, out, err = run_cli("algorithms", "--config", path, "--json")
    assert rc == 0, err
    rows = {a["name"]: a for a in json.loads(out)["algorithms"]}
    assert list(rows) == ["dwa", "h1"] and rows["h1"]["defined_in"] == str(path)
    assert rows["h1"]["effective"]["dwa"]["weights"] == {"heading": 1.0, "velocity": 2.0, "clearance": 1.0,
                                                         "path_distance": 1.0, "path_heading": 1.0, "dynamic": 1.0}
    rc, out, err = run_cli("algorithms", "--config", path)
    assert rc == 0 and "h1" in out and "variant of soa_dwa" in out and '"heading": 1' in out
    bad = write(tmp_path, "- {name: soa_dwa, base: dwa}\n", "bad.yaml")
    rc, out, err = run_cli("algorithms", "--config", bad)
    assert rc == 2 and out == "" and err.count("\n") == 1 and "algorithms[0].name" in err
