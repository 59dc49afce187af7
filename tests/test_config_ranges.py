"""Range checks of the config schema are on: out-of-range values are refused with the dotted key,
and method profiles fill in only the keys a config leaves out."""

from __future__ import annotations

import textwrap

import pytest

from soadwa_cli.errors import InputError
from soadwa_cli.experiments.config import algorithm_settings, load_config
from soadwa_cli.experiments.registry import ALGORITHMS, get_algorithm

BASE = textwrap.dedent("""\
    name: ranges
    trials: 2
    algorithms: [astar, soa_dwa]
    scenarios: [s1_static_known]
    """)


def write(tmp_path, extra: str):
    path = tmp_path / "c.yaml"
    path.write_text(BASE + textwrap.dedent(extra))
    return path


@pytest.mark.parametrize("extra, key", [
    ("trials: 0\n", "trials"),
    ("dwa:\n  dt: 5\n", "dwa.dt"),
    ("dwa:\n  horizon_s: 0.0\n", "dwa.horizon_s"),
    ("robot:\n  max_speed: 0\n", "robot.max_speed"),
    ("dwa:\n  v_samples: 0\n", "dwa.v_samples"),
    ("global_planner:\n  spline_step: 0.9\n", "global_planner.spline_step"),
    ("simulation:\n  field_subdivision: 1\n", "simulation.field_subdivision"),
    ("dwa:\n  min_turning_radius_m: -1\n", "dwa.min_turning_radius_m"),
])
def test_out_of_range_values_are_refused_with_their_key(tmp_path, extra, key):
    text = BASE.replace("trials: 2\n", "") if extra.startswith("trials") else BASE
    path = tmp_path / "c.yaml"
    path.write_text(text + extra)
    with pytest.raises(InputError) as info:
        load_config(path)
    assert key in str(info.value) and str(path) in str(info.value)


def test_the_article_profile_is_the_default(tmp_path):
    cfg = load_config(write(tmp_path, ""))
    assert cfg.profile == "article"
    assert (cfg.global_planner.pruning, cfg.global_planner.smoothing) == ("turning_reconnect", "bspline")
    assert cfg.dwa.min_turning_radius_m is None


def test_the_soadwa_profile_sets_its_keys_and_a_config_can_override_one(tmp_path):
    cfg = load_config(write(tmp_path, "profile: soadwa\n"))
    assert (cfg.global_planner.pruning, cfg.global_planner.smoothing) == ("shortest", "curvature")
    assert cfg.dwa.min_turning_radius_m == 0.5
    cfg = load_config(write(tmp_path, "profile: soadwa\nglobal_planner:\n  pruning: two_pass\n"))
    assert (cfg.global_planner.pruning, cfg.global_planner.smoothing) == ("two_pass", "curvature")
    with pytest.raises(InputError, match="profile"):
        load_config(write(tmp_path, "profile: fancy\n"))


def test_plus_algorithms_run_soadwa_settings_inside_an_article_config(tmp_path):
    cfg = load_config(write(tmp_path, "dwa:\n  weights:\n    heading: 1.5\n"))
    gp, dwa = algorithm_settings(cfg, get_algorithm("soa_dwa_plus"))
    assert (gp.pruning, gp.smoothing, dwa.min_turning_radius_m) == ("shortest", "curvature", 0.5)
    assert dwa.weights.heading == 1.5  # the config's own keys still apply
    gp, dwa = algorithm_settings(cfg, get_algorithm("soa_dwa"))
    assert (gp.pruning, gp.smoothing, dwa.min_turning_radius_m) == ("turning_reconnect", "bspline", None)


def test_table3_runs_both_readings_of_the_two_passes():
    """The article profile prunes by turning_reconnect; the *_two_pass rows of Table 3 by the other
    reading, whatever the profile; both sit in the bundled Table 3 config."""
    cfg = load_config("table3_ablation_astar")
    assert {"astar_pruned", "improved_astar", "astar_pruned_two_pass", "improved_astar_two_pass"} <= set(cfg.algorithms)
    for name, pruning in (("astar_pruned", "turning_reconnect"), ("improved_astar", "turning_reconnect"),
                          ("astar_pruned_two_pass", "two_pass"), ("improved_astar_two_pass", "two_pass")):
        gp, _ = algorithm_settings(cfg, get_algorithm(name))
        assert (gp.pruning, gp.smoothing) == (pruning, "bspline"), name
        assert get_algorithm(name).global_method == get_algorithm(name.replace("_two_pass", "")).global_method


def test_every_builtin_algorithm_is_valid_data():
    names = list(ALGORITHMS)
    assert {"astar", "improved_astar", "dwa", "soa_dwa", "fusion_keynode", "fusion_bspline",
            "improved_astar_plus", "soa_dwa_plus"} <= set(names)
    for name in names:
        spec = get_algorithm(name)
        assert spec.name == name and spec.description
        assert spec.closed_loop == (spec.guidance is not None)
    assert get_algorithm("soa_dwa").terms == get_algorithm("soa_dwa_plus").terms
    with pytest.raises(InputError, match="unknown algorithm"):
        get_algorithm("nosuch")
