"""Fuzz: random mutations of the bundled configs, run through the CLI entry point in-process.

Mutations: deleted keys, wrong types, NaN / inf, huge and negative numbers, bad names, odd
Unicode, unknown keys, and text-level damage (a duplicated line, a cut-off file). Every run must
end with exit status 0, or 2 and exactly one line on stderr; never a traceback, never a
half-written results folder, never a staging folder or lock file left behind.

The runs that pass validation really run (``--trials 1 --workers 1``): they start from the two
configs with global planners only, which run in a fraction of a second. The closed-loop configs
are mutated too, but run with ``simulation.max_time_s`` at its minimum so an episode is short.
"""

from __future__ import annotations

import json
import math

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from soadwa_cli.experiments.resources import bundled_dir
from cli_in_process import main_in_process as _main

RUNNABLE = ["table1_random_astar", "table3_ablation_astar"]
CLOSED_LOOP = ["table4_ablation_dwa", "table6_lab"]

ODD = [None, True, False, "abc", "", [], {}, [1, 2, 3], {"x": 1}, math.nan, math.inf, -math.inf, 1e300, -1e300,
       10 ** 30, -(10 ** 30), 2 ** 63, -1, 0, -1e9, 1e-6, 0.5, 3, 31, 1e6, "名前", "🤖", "\u202e", "e\u0301",
       "\x00", "\ud800", "../x", "a/b", "..", ".", "x" * 300, " ", "\n", "1e-6", "nan", [math.nan, 1.0],
       [0, 0], [29, 29], [-1, 5], [10 ** 9, 0], ["a", "b"]]
BAD_NAMES = ["../../x", "a/b", "..", ".", "", ".hidden", "x" * 300, "名前", "🤖 robot", "\u202etxt", "con",
             "a\\b", "\x07bell"]


def _load(name: str) -> dict:
    return yaml.safe_load((bundled_dir("configs") / f"{name}.yaml").read_text())


BASES = {name: _load(name) for name in RUNNABLE + CLOSED_LOOP}
for name in CLOSED_LOOP:
    BASES[name].setdefault("simulation", {})["max_time_s"] = 1.0


def _paths(node, prefix=()):
    """Every path (tuple of keys and indices) in a YAML tree."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, prefix + (i,))
    return out


def _parent(tree, path):
    node = tree
    for key in path[:-1]:
        node = node[key]
    return node


@st.composite
def mutated(draw):
    name = draw(st.sampled_from(sorted(BASES)))
    tree = json.loads(json.dumps(BASES[name]))
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(tree)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        try:
            parent = _parent(tree, path)
        except (KeyError, IndexError, TypeError):
            continue
        op = draw(st.sampled_from(["delete", "replace", "replace", "replace", "name", "unknown"]))
        key = path[-1]
        if op == "delete":
            del parent[key]
        elif op == "replace":
            parent[key] = draw(st.sampled_from(ODD))
        elif op == "name":
            tree["name"] = draw(st.sampled_from(BAD_NAMES))
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "trialz", "名前", "x" * 100]))] = 1
    text = yaml.safe_dump(tree, allow_unicode=True, sort_keys=False)
    damage = draw(st.sampled_from(["none", "none", "none", "duplicate", "cut"]))
    lines = text.splitlines(keepends=True)
    if damage == "duplicate" and lines:
        line = draw(st.sampled_from(lines))
        text += line if line.strip() and not line.startswith(" ") else ""
    elif damage == "cut" and len(text) > 2:
        text = text[: draw(st.integers(1, len(text) - 1))]
    return name, text




@pytest.fixture
def fuzz_dir(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("SOADWA_MAX_MEMORY_GB", "1")
    root = tmp_path_factory.mktemp("fuzz")
    monkeypatch.chdir(root)
    return root


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=mutated())
def test_mutated_configs_exit_0_or_2_with_one_line(fuzz_dir, case):
    name, text = case
    folder = fuzz_dir / f"case{len(list(fuzz_dir.iterdir()))}"
    folder.mkdir()
    (folder / "c.yaml").write_text(text, encoding="utf-8", errors="surrogateescape")
    rc, stdout, stderr = _main(["run", str(folder / "c.yaml"), "--trials", "1", "--workers", "1", "--out",
                                str(folder / "res")])
    event(f"{name}: exit {rc}")
    assert "Traceback" not in stderr
    assert rc in (0, 2), (rc, stderr)
    res = folder / "res"
    if rc == 2:
        lines = [line for line in stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), stderr
        assert len(lines[0]) <= 400
        assert not res.exists()
    else:
        manifest = json.loads((res / "manifest.json").read_text())
        assert manifest["tool"] == "soadwa"
        for rel in manifest["files"]:
            assert (res / rel).is_file(), rel
        assert sorted(p.name for p in res.iterdir()) == sorted(manifest["files"])
    assert sorted(p.name for p in folder.iterdir()) == sorted(["c.yaml"] + (["res"] if rc == 0 else []))
