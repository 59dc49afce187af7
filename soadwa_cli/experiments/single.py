"""The config of one plan or one episode on any map (``soadwa plan``, ``soadwa simulate --map``).

A single run gets its settings the way a run does, so that they are validated exactly alike:
:func:`single_run_config` builds a config mapping with one scenario (the map, start and goal)
and one algorithm, and types it with :func:`~soadwa_cli.experiments.config.config_from_mapping`.
From the least to the most specific:

1. the defaults (the article profile);
2. the ``profile``, ``robot``, ``global_planner``, ``dwa``, ``simulation``, ``guidance`` and
   ``metrics`` sections of a config file (``--config``; its other keys are checked but unused);
3. the ``--set KEY=VALUE`` changes, in order, on that mapping (``scenarios[0]`` is the single
   scenario, so ``--set scenarios[0].pedestrians=[...]`` works too);
4. the named options: ``--robot-radius``, ``--connectivity``, ``--pruning``, ``--smoothing``,
   ``--profile``, ``--resolution``, ``--unknown-as``, ``--threshold``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import replace
from pathlib import Path
from typing import Sequence

from soadwa_cli.errors import InputError, short

SECTIONS = ("profile", "robot", "global_planner", "dwa", "simulation", "guidance", "metrics")
SETS_SOURCE = "--set"


def settings_mapping(config: str | Path | None) -> tuple[dict, Path]:
    """(the settings sections of config file `config`, the path that names it in messages); an
    empty mapping named ``--set`` without a config."""
    from soadwa_cli.experiments.config import ExperimentConfig, read_yaml, resolve_config_path

    if config is None:
        return {}, Path(SETS_SOURCE)
    path = resolve_config_path(config)
    data = read_yaml(path)
    allowed = {f.name for f in dataclasses.fields(ExperimentConfig) if f.init} - {"source", "base_dir", "sets", "notes"}
    unknown = [k for k in data if k not in allowed]
    if unknown:
        raise InputError(f"unknown key {short(str(unknown[0]))} (allowed: {', '.join(sorted(allowed))})",
                         source=str(path))
    return {k: v for k, v in data.items() if k in SECTIONS}, path


def _section(data: dict, name: str) -> dict:
    value = data.get(name)
    return dict(value) if isinstance(value, dict) else {}


def single_run_config(map_file: str | Path, start: tuple[float, float], goal: tuple[float, float], algorithm: str,
                      *, config: str | Path | None = None, sets: Sequence[str] = (), name: str = "plan",
                      resolution: float | None = None, unknown_as: str | None = None,
                      threshold: float | None = None, robot_radius: float | None = None,
                      connectivity: int | None = None, pruning: str | None = None, smoothing: str | None = None,
                      profile: str | None = None, frame: str = "cells"):
    """The ExperimentConfig of one run of `algorithm` from `start` to `goal` on `map_file` (see
    the module docstring); its maps are not validated yet (the caller does, as it needs). With
    ``frame="map"``, `start` and `goal` are metres in the map's frame (the scenario key
    ``frame: map``); the config's scenario holds the cells they fall in."""
    from soadwa_cli.experiments.config import FRAMES, config_from_mapping
    from soadwa_cli.experiments.overrides import apply_sets

    check_option(frame, "--frame", FRAMES)
    data, source = settings_mapping(config)
    map_path = Path(map_file)
    scenario = {"name": map_path.stem or "map", "kind": "static_known", "map": {"file": str(map_path.resolve())}}
    if frame == "map":
        scenario.update(frame="map", start=[float(start[0]), float(start[1])], goal=[float(goal[0]), float(goal[1])])
    else:
        scenario.update(start=[int(start[0]), int(start[1])], goal=[int(goal[0]), int(goal[1])])
    data.update({"name": name, "trials": 1, "algorithms": [algorithm], "scenarios": [scenario]})
    if sets:
        data = apply_sets(data, sets)
    named = {("robot", "radius_m"): robot_radius, ("global_planner", "connectivity"): connectivity,
             ("global_planner", "pruning"): pruning, ("global_planner", "smoothing"): smoothing}
    for (section, key), value in named.items():
        if value is not None:
            data[section] = {**_section(data, section), key: value}
    if profile is not None:
        data["profile"] = profile
    scenarios = data.get("scenarios")
    if isinstance(scenarios, list) and scenarios and isinstance(scenarios[0], dict):
        first = dict(scenarios[0])
        spec = dict(first.get("map") or {}) if isinstance(first.get("map"), dict) else {}
        for key, value in (("resolution", resolution), ("unknown_as", unknown_as), ("threshold", threshold)):
            if value is not None:
                spec[key] = value
        first["map"] = spec
        if first.get("frame") == "map" and frame == "map":  # the options' points: messages name them
            from soadwa_cli.experiments.config import map_frame_cells

            del first["frame"]
            first.update(map_frame_cells(first, "scenarios[0]", source, {"start": "--start", "goal": "--goal"},
                                          source=str(map_path)))
        data["scenarios"] = [first, *scenarios[1:]]
    cfg = config_from_mapping(data, source, validate_maps=False)
    return replace(cfg, sets=tuple(sets))


def check_option(value, option: str, choices: Sequence) -> None:
    """A named option's value among `choices` (None: not given)."""
    if value is not None and value not in choices:
        raise InputError(f"{option}: expected one of {', '.join(map(str, choices))}, got {short(value)}")
