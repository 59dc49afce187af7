"""Scenario configuration: YAML in, validated frozen dataclasses out (see docs/guide.md, "Configuration";
the dataclasses themselves: :mod:`soadwa_cli.experiments.spec`).

Validation happens once, here: unknown keys, wrong types, out-of-range values, missing map files,
start or goal cells outside the map or inside an obstacle, and goals the robot cannot reach all
raise :class:`~soadwa_cli.errors.InputError` naming the file and the key or the cell.
"""

from __future__ import annotations

import unicodedata
from dataclasses import replace
from pathlib import Path
from typing import Literal, Sequence

from soadwa_cli.experiments import schema
from soadwa_cli.errors import InputError, short
from soadwa_cli.yaml_loader import read_yaml_file
from soadwa_cli.local_planning.dwa import DWAConfig  # noqa: F401 (imported from here too)
from soadwa_cli.grids.grid import GridMap, reachable
from soadwa_cli.experiments.settings import algorithm_settings, apply_profile, navigation_settings  # noqa: F401
from soadwa_cli.experiments.resources import resolve_path
from soadwa_cli.experiments.missions import expand_maps
from soadwa_cli.experiments.spec import (  # noqa: F401 (the config's types, imported from here too)
    END_CHOICES, BarnSpec, CrowdConfig, ExperimentConfig, GlobalPlannerConfig, GuidanceConfig, MapSpec,
    PedestrianConfig, PerturbationConfig, RandomMapSpec, RandomWalkersConfig, ScenarioConfig, ScenarioKind, ScenSpec,
    map_file_path)

CROWD_KEYS = ("model", "sees_robot", "at_end", "walkers", "random", "params")
UNAVAILABLE_CHOICES = ("refuse", "skip")
# the optional packages of the pedestrian models that need one: model -> (package, install line)
MODEL_PACKAGES = {"orca": ("pyrvo", "pip install 'soadwa[crowds]'")}


def model_available(model: str) -> bool:
    """Whether pedestrian model `model` can run here (orca needs pyrvo, the others nothing)."""
    from soadwa_cli.sim.crowds import orca_available

    return orca_available() if model == "orca" else True


def expand_pedestrian_models(data: dict, path: Path, skipped: list | None = None) -> dict:
    """Type the mapping form of each scenario's ``pedestrians`` (model, sees_robot, at_end,
    walkers, random, params): its walkers stay in ``pedestrians`` (a list; a walker without
    ``at_end`` or ``mode`` gets the mapping's ``at_end``), the rest becomes the scenario's typed
    ``crowd`` (:class:`CrowdConfig`). Every key is checked here, named as the user wrote it.

    A scenario whose model needs a missing optional package (orca: pyrvo) is refused in one line,
    unless the top-level ``unavailable_models`` is ``skip``: then it is checked all the same and
    left out, and one record per scenario left out ({index, name, model, package, install}, the
    index its place among the scenarios as written) is appended to `skipped`."""
    from soadwa_cli.sim.crowds import ORCA_MISSING, PARAMS

    items = data.get("scenarios")
    if not isinstance(items, list):
        return data
    unavailable = schema.convert(Literal["refuse", "skip"], data.get("unavailable_models", "refuse"),
                                 "unavailable_models", str(path))
    out = []
    source = str(path)
    for i, item in enumerate(items):
        where = f"scenarios[{i}]"
        if isinstance(item, dict) and "crowd" in item and not isinstance(item["crowd"], CrowdConfig):
            raise InputError(f"unknown key '{where}.crowd' (the pedestrian model goes under 'pedestrians')",
                             source=source)
        if not isinstance(item, dict) or not isinstance(item.get("pedestrians"), dict):
            out.append(item)
            continue
        item = dict(item)
        ped = item["pedestrians"]
        key = f"{where}.pedestrians"
        unknown = [k for k in ped if k not in CROWD_KEYS]
        if unknown:
            name = str(unknown[0]) if len(str(unknown[0])) <= 40 else short(str(unknown[0]))
            raise InputError(f"unknown key '{key}.{name}' (allowed: {', '.join(CROWD_KEYS)})",
                             source=source)
        model = schema.convert(Literal["linear", "social_force", "orca"], ped.get("model", "linear"), f"{key}.model", source)
        missing = not model_available(model)
        if missing and unavailable == "refuse":
            raise InputError(f"key '{key}.model': {ORCA_MISSING} (or set unavailable_models: skip to leave such "
                             "scenarios out)", source=source)
        sees = schema.convert(bool, ped.get("sees_robot", True), f"{key}.sees_robot", source)
        at_end = schema.convert(Literal["turn_back", "respawn", "stop"], ped.get("at_end", "turn_back"),
                                f"{key}.at_end", source)
        walkers = ped.get("walkers", [])
        if not isinstance(walkers, list):
            raise InputError(f"key '{key}.walkers': expected a list, got {short(walkers)}", source=source)
        walkers = [dict(w, at_end=at_end) if isinstance(w, dict) and "at_end" not in w and "mode" not in w else w
                   for w in walkers]
        schema.convert(list[PedestrianConfig], walkers, f"{key}.walkers", source)  # checked with the user's keys
        random = (None if ped.get("random") is None else
                  schema.build(RandomWalkersConfig, ped["random"], f"{key}.random", source))
        if model == "linear":
            if ped.get("params"):
                raise InputError(f"key '{key}.params': model linear has no parameters", source=source)
            params = None
        else:
            params = schema.build(PARAMS[model], ped.get("params"), f"{key}.params", source)
        item["pedestrians"] = walkers
        item["crowd"] = CrowdConfig(model, sees, at_end, random, params)
        if missing:  # unavailable_models: skip (checked above like any other scenario)
            package, install = MODEL_PACKAGES[model]
            if skipped is not None:
                skipped.append({"index": i, "name": str(item.get("name", where)), "reason": MISSING_PACKAGE,
                                "model": model, "package": package, "install": install})
            continue
        out.append(item)
    return {**data, "scenarios": out}


MISSING_PACKAGE = "missing package"  # the `reason` of a scenario left out by unavailable_models: skip


def missing_package_scenarios(cfg: "ExperimentConfig") -> list[dict]:
    """The records of the scenarios ``unavailable_models: skip`` left out."""
    return [rec for rec in cfg.skipped_scenarios if rec.get("reason") == MISSING_PACKAGE]


def skipped_note(cfg: "ExperimentConfig") -> str | None:
    """The one note of a run that left scenarios out (``unavailable_models: skip``), else None."""
    if not missing_package_scenarios(cfg):
        return None
    by_model: dict[str, list] = {}
    for rec in missing_package_scenarios(cfg):
        by_model.setdefault(rec["model"], []).append(rec)
    parts = [f"{len(recs)} scenario(s) of model {model} ({recs[0]['package']} is not installed: "
             f"{recs[0]['install']})" for model, recs in by_model.items()]
    total = len(cfg.scenarios) + len(cfg.skipped_scenarios)
    return (f"note: {cfg.name}: unavailable_models: skip left out {'; '.join(parts)}, running "
            f"{len(cfg.scenarios)} of {total} scenarios; the manifest lists them")


def without_algorithms(cfg: "ExperimentConfig", names: Sequence[str]) -> "ExperimentConfig":
    """`cfg` without the algorithms called `names` (in the config's list and in every scenario's
    own list): the others' trials are unchanged, since a trial's rows depend only on its
    scenario, seed and algorithm. The reference algorithm cannot be dropped (ValueError)."""
    drop = set(names)
    if cfg.reference_algorithm in drop:
        raise ValueError(f"cannot drop the reference algorithm {cfg.reference_algorithm!r} of {cfg.name}")
    scenarios = [sc if sc.algorithms is None else replace(sc, algorithms=[a for a in sc.algorithms if a not in drop])
                 for sc in cfg.scenarios]
    return replace(cfg, algorithms=[a for a in cfg.algorithms if a not in drop], scenarios=scenarios)


def keep_scenarios(cfg: "ExperimentConfig", names: Sequence[str], reason: str) -> "ExperimentConfig":
    """`cfg` with only the scenarios called `names` (a subset run, such as ``reproduce --quick``'s):
    the others are recorded in ``skipped_scenarios`` with `reason`, and every kept scenario keeps
    its written index, so its trials are exactly those of the full config. An unknown name is a
    programming error (ValueError)."""
    have = [sc.name for sc in cfg.scenarios]
    unknown = [n for n in names if n not in have]
    if unknown:
        raise ValueError(f"no scenario named {unknown[0]!r} in {cfg.name}")
    keep = set(names)
    dropped = [{"index": cfg.written_index(i), "name": sc.name, "reason": reason}
               for i, sc in enumerate(cfg.scenarios) if sc.name not in keep]
    records = sorted([*cfg.skipped_scenarios, *dropped], key=lambda rec: int(rec["index"]))
    return replace(cfg, scenarios=[sc for sc in cfg.scenarios if sc.name in keep], skipped_scenarios=tuple(records))


# ----------------------------------------------------------------------------- loading

def read_yaml(path: Path) -> dict:
    """A config file's top-level mapping (see :mod:`soadwa_cli.yaml_loader`)."""
    data = read_yaml_file(path)
    if not isinstance(data, dict):
        raise InputError("the config must be a YAML mapping at the top level", source=str(path))
    return data


MAX_NAME_BYTES = 120


def check_name(name: str, key: str, source: str | None, folder: bool = True) -> None:
    """A name that is safe as one folder or file name: no path separators, no `..`, no hidden
    name (a leading dot), no control or format characters, at most MAX_NAME_BYTES bytes."""
    if not name.strip():
        raise InputError(f"key '{key}': must not be empty", source=source)
    bad = next((c for c in name if unicodedata.category(c) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp")), None)
    if bad is not None:
        raise InputError(f"key '{key}': contains the character U+{ord(bad):04X}, which is not allowed in a name",
                         source=source)
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        raise InputError(f"key '{key}': longer than {MAX_NAME_BYTES} bytes, got {short(name)}", source=source)
    if folder:
        if "/" in name or "\\" in name:
            raise InputError(f"key '{key}': must not contain a path separator, got {short(name)}", source=source)
        if name.startswith("."):
            raise InputError(f"key '{key}': must not start with a dot (no '..' and no hidden folders), "
                             f"got {short(name)}", source=source)


def resolve_config_path(value: str | Path) -> Path:
    return resolve_path(value, "configs", (".yaml", ".yml"))


def load_config(path: str | Path, validate_maps: bool = True, overrides: Sequence[str] = ()) -> ExperimentConfig:
    """Read, validate and type a scenario config (a path, or a bundled config's name).

    `overrides` are ``KEY=VALUE`` changes (``--set``, see :mod:`soadwa_cli.experiments.overrides`),
    applied before validation: a change is checked exactly like the same key in the file.
    """
    path = resolve_config_path(path)
    data = read_yaml(path)
    return config_from_mapping(data, path, validate_maps, overrides)


def config_from_mapping(data: dict, path: Path, validate_maps: bool = True,
                        overrides: Sequence[str] = ()) -> ExperimentConfig:
    """:func:`load_config` of a config's mapping `data`; `path` names it in messages and is where
    relative files are looked up (its folder) and the default name comes from (its stem)."""
    from soadwa_cli.experiments.overrides import apply_sets
    from soadwa_cli.experiments.registry import parse_algorithm_list

    path = Path(path)
    data = _expand_scenario_names(data, path)
    if overrides:
        data = apply_sets(data, overrides)
    data = expand_maps(expand_barn(data, str(path)), str(path))  # one scenario per BARN world, per map of `maps`
    data = apply_profile(data, str(path))
    data = map_frame_endpoints(data, path)
    internal = ("source", "base_dir", "sets", "algorithm_specs", "skipped_scenarios", "notes")
    for key in internal:
        if key in data:
            raise InputError(f"unknown key '{key}'", source=str(path))
    skipped: list[dict] = []
    data = expand_pedestrian_models(data, path, skipped)
    if skipped and not data.get("scenarios"):
        raise InputError(f"key 'scenarios': every scenario needs a missing package ({skipped[0]['package']}: "
                         f"{skipped[0]['install']}); nothing left to run", source=str(path))
    if "algorithms" not in data:
        raise InputError("missing key 'algorithms'", source=str(path))
    names, specs = parse_algorithm_list(data["algorithms"], "algorithms", str(path))
    cfg = schema.build(ExperimentConfig, {**{k: v for k, v in data.items() if k not in internal},
                                          "algorithms": names}, "", str(path))
    cfg = replace(cfg, name=cfg.name or path.stem, source=str(path), base_dir=str(path.parent.resolve()),
                  sets=tuple(overrides), algorithm_specs=specs, skipped_scenarios=tuple(skipped))
    check_name(cfg.name, "name", str(path))
    if not cfg.scenarios:
        raise InputError("key 'scenarios': needs at least one scenario", source=str(path))
    names = [s.name for s in cfg.scenarios]
    for i, name in enumerate(names):
        check_name(name, f"scenarios[{cfg.written_index(i)}].name", str(path), folder=False)
    if len(set(names)) != len(names):
        raise InputError("key 'scenarios': scenario names must be unique", source=str(path))
    if any(spec.uses_plugins for spec in specs):
        from soadwa_cli.experiments.plugins import resolve_config_plugins

        cfg = resolve_config_plugins(cfg)
    for i, name in enumerate(cfg.algorithms):
        algorithm_settings(cfg, cfg.algorithm(name), where=f"algorithms[{i}]")
    if cfg.reference_algorithm is not None and cfg.reference_algorithm not in cfg.algorithms:
        raise InputError(f"key 'reference_algorithm': {cfg.reference_algorithm!r} is not among 'algorithms'",
                         source=str(path))
    if validate_maps:
        for i, sc in enumerate(cfg.scenarios):
            validate_scenario(cfg, sc, f"scenarios[{cfg.written_index(i)}]")
        cfg = replace(cfg, notes=map_notes(cfg))
    return cfg


def map_notes(cfg: ExperimentConfig, scenarios: Sequence[ScenarioConfig] | None = None) -> tuple[str, ...]:
    """The notes of the maps of `scenarios` (default: all of `cfg`'s), each once: the image maps
    read at the assumed 1 m per cell."""
    from soadwa_cli.grids.formats import CONFIG_NAMES, assumed_resolution_note, map_format

    notes: list[str] = []
    for sc in cfg.scenarios if scenarios is None else scenarios:
        if sc.map.file is None or sc.map.resolution is not None or map_format(sc.map.file) != "image":
            continue
        note = assumed_resolution_note(map_file_path(cfg, sc.map), sc.map.resolution, CONFIG_NAMES,
                                       shown=sc.map.file)
        if note and note not in notes:
            notes.append(note)
    return tuple(notes)


SCENARIO_LIBRARY = "scenarios.yaml"


FRAMES = ("cells", "map")


def map_frame_endpoints(data: dict, path: Path) -> dict:
    """Resolve each scenario's ``frame`` key: ``cells`` (the default) reads ``start`` and ``goal``
    as cells X, Y; ``map`` reads them as metres in the map's frame (the ROS origin of a ROS map,
    else the centre of cell (0, 0)), and they become the cells those points fall in
    (:meth:`GridMap.world_to_cell`, the cell whose square holds the point). A point off the map
    is refused. The typed scenario holds the cells, so a run is the same as one given in cells."""
    items = data.get("scenarios")
    if not isinstance(items, list) or not any(isinstance(s, dict) and "frame" in s for s in items):
        return data
    out = []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or "frame" not in item:
            out.append(item)
            continue
        item = dict(item)
        frame = item.pop("frame")
        where = f"scenarios[{i}]"
        if frame not in FRAMES:
            raise InputError(f"key '{where}.frame': expected one of {', '.join(FRAMES)}, got {short(frame)}",
                             source=str(path))
        if frame == "map":
            item.update(map_frame_cells(item, where, path))
        out.append(item)
    return {**data, "scenarios": out}


def map_frame_cells(item: dict, where: str, path: Path, keys: dict | None = None,
                     source: str | None = None) -> dict:
    """{"start": cell, "goal": cell} of a map-frame scenario's start and goal points (metres).
    `keys` name the two in messages (default: the config keys), `source` the file (default: `path`)."""
    import math
    from types import SimpleNamespace

    keys = keys or {label: f"key '{where}.{label}'" for label in ("start", "goal")}
    source = source or str(path)

    if "scen" in item:
        raise InputError(f"key '{where}.frame': a problem set's start and goal are cells; frame: map is for "
                         "'start' and 'goal'", source=str(path))
    spec = schema.build(MapSpec, item.get("map"), f"{where}.map", str(path))
    if spec.file is None:
        raise InputError(f"key '{where}.frame': frame: map needs a map file (a random map has no frame)",
                         source=str(path))
    points = {}
    for label in ("start", "goal"):
        value = item.get(label)
        ok = (isinstance(value, (list, tuple)) and len(value) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value))
        if not ok:
            raise InputError(f"{keys[label]}: with frame: map, expected [x, y] in metres, got {short(value)}",
                             source=source)
        points[label] = (float(value[0]), float(value[1]))
    # the scenario's map as a run reads it (the same cache); only its file and settings matter here
    owner = SimpleNamespace(base_dir=str(path.parent.resolve()), source=str(path))
    grid = load_scenario_map(owner, SimpleNamespace(name=item.get("name", where), map=spec))
    out = {}
    for label, point in points.items():
        cell = grid.world_to_cell(point)
        if not grid.in_bounds(cell):
            xmin, xmax, ymin, ymax = grid.bounds
            raise InputError(f"{keys[label]}: point ({point[0]:g}, {point[1]:g}) m is off the map (x "
                             f"{xmin:g} .. {xmax:g} m, y {ymin:g} .. {ymax:g} m in its frame)", source=source)
        out[label] = [int(cell[0]), int(cell[1])]
    return out


BARN_KEYS = ("worlds", "runs", "start_noise_m", "sensor_noise_m")
BARN_SET_KEYS = ("map", "start", "goal", "frame", "scen")  # what a BARN scenario's worlds set themselves


def expand_barn(data: dict, source: str) -> dict:
    """Replace each scenario with ``barn: {worlds: ..., runs: ...}`` by one scenario per world.

    Scenario ``NAME`` (default ``barn``) with worlds [0, 6] becomes ``NAME_0`` and ``NAME_6``,
    each with map ``barn_N``, BARN's start and goal cells (benchmarks/barn.py), its start heading
    (90 degrees, unless given) and ``barn: {world: N, start_noise_m, sensor_noise_m}``; every
    other key of the scenario is kept. ``runs`` is the config's ``trials`` (trial i of a world is
    its run i): given without ``trials`` it sets it, and the two must agree when both are given.
    An entry with ``barn: {world: N}`` is already expanded (a saved config) and is kept as it is."""
    from soadwa_cli.benchmarks import barn

    items = data.get("scenarios")
    if not isinstance(items, list) or not any(isinstance(s, dict) and isinstance(s.get("barn"), dict)
                                              and "world" not in s["barn"] for s in items):
        return data
    out, runs_seen = [], None
    for i, item in enumerate(items):
        spec = item.get("barn") if isinstance(item, dict) else None
        if not isinstance(spec, dict) or "world" in spec:
            out.append(item)
            continue
        where = f"scenarios[{i}]"
        for key in spec:
            if key not in BARN_KEYS:
                shown = str(key) if len(str(key)) <= 40 else short(str(key))
                raise InputError(f"unknown key '{where}.barn.{shown}' (allowed: {', '.join(BARN_KEYS)})",
                                 source=source)
        if "worlds" not in spec:
            raise InputError(f"missing key '{where}.barn.worlds' (test, all or a list of world numbers)",
                             source=source)
        for key in BARN_SET_KEYS:
            if key in item:
                raise InputError(f"key '{where}.{key}': a BARN scenario sets its map, start and goal itself "
                                 "(remove the key)", source=source)
        worlds = barn.world_list(spec["worlds"], source, f"{where}.barn.worlds")
        if "runs" in spec:
            runs = spec["runs"]
            if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
                raise InputError(f"key '{where}.barn.runs': expected a whole number >= 1, got {short(runs)}",
                                 source=source)
            if runs_seen is not None and runs != runs_seen:
                raise InputError(f"key '{where}.barn.runs': {runs} runs, but another BARN scenario has {runs_seen} "
                                 "(runs are the config's trials)", source=source)
            if "trials" in data and data["trials"] != runs:
                raise InputError(f"key '{where}.barn.runs': {runs} runs, but 'trials' is {short(data['trials'])} "
                                 "(runs are the config's trials: give one of the two)", source=source)
            runs_seen = runs
        noise = {k: spec[k] for k in ("start_noise_m", "sensor_noise_m") if k in spec}
        name = item.get("name", "barn")
        rest = {k: v for k, v in item.items() if k not in ("barn", "name")}
        for w in worlds:
            out.append({"name": f"{name}_{w}", **rest, "map": {"file": f"barn_{w}"},
                        "start": list(barn.START_CELL), "goal": list(barn.GOAL_CELL),
                        "start_heading_deg": rest.get("start_heading_deg", barn.START_YAW_DEG),
                        "barn": {"world": w, **noise}})
    data = {**data, "scenarios": out}
    if runs_seen is not None and "trials" not in data:
        data["trials"] = runs_seen
    return data


def _expand_scenario_names(data: dict, path: Path) -> dict:
    """Replace scenario names (strings) by their entries in the scenario library.

    The library is ``scenarios.yaml`` next to the config, else the bundled one.
    """
    items = data.get("scenarios")
    if not isinstance(items, list) or not any(isinstance(s, str) for s in items):
        return data
    local = path.parent / SCENARIO_LIBRARY
    lib_path = local if local.is_file() else resolve_config_path(SCENARIO_LIBRARY)
    library = read_yaml(lib_path)
    out = []
    for i, item in enumerate(items):
        if isinstance(item, str):
            if item not in library:
                raise InputError(f"key 'scenarios[{i}]': no scenario named {item!r} in {lib_path}", source=str(path))
            entry = library[item]
            if not isinstance(entry, dict):
                raise InputError(f"scenario {item!r} is not a mapping", source=str(lib_path))
            item = {"name": item, **entry}
        out.append(item)
    return {**data, "scenarios": out}


def load_scenario_map(cfg: ExperimentConfig, sc: ScenarioConfig) -> GridMap:
    """The fixed map of a scenario: :func:`soadwa_cli.sim.scenario.load_scenario_map` (kept here
    for the modules that import it from the config)."""
    from soadwa_cli.sim.scenario import load_scenario_map as load

    return load(cfg, sc)


def check_endpoints(grid: GridMap, start, goal, radius: float, source: str, where: str,
                    require_reachable: bool = True) -> None:
    """Start and goal inside the map, free, different, and (with `require_reachable`) joined for a
    robot of `radius`."""
    for label, cell in (("start", start), ("goal", goal)):
        if not grid.in_bounds(cell):
            raise InputError(f"{where}.{label}: cell {tuple(cell)} is outside the {grid.width} x {grid.height} map",
                             source=source)
        if not grid.is_free(cell):
            raise InputError(f"{where}.{label}: cell {tuple(cell)} is inside an obstacle", source=source)
    check_distinct(start, goal, source, where)
    if require_reachable and not reachable(grid, start, goal, radius):
        raise InputError(f"{where}: goal cell {tuple(goal)} is unreachable from start cell {tuple(start)} "
                         f"for a robot of radius {radius} m", source=source)


def check_distinct(start, goal, source: str | None, where: str) -> None:
    """start == goal is refused: there is nothing to plan (a choice; see docs/guide.md)."""
    if tuple(start) == tuple(goal):
        raise InputError(f"{where}: start and goal are the same cell {tuple(start)}; there is nothing to plan",
                         source=source)


def check_scenario_memory(cfg: "ExperimentConfig", sc: "ScenarioConfig", width: int, height: int, where: str,
                          workers: int = 1, resolution: float | None = None) -> None:
    """Refuse a map too large for the memory limit (see :mod:`soadwa_cli.memory`)."""
    from soadwa_cli.memory import check_map_memory

    closed = any(cfg.algorithm(a).closed_loop for a in cfg.scenario_algorithms(sc))
    check_map_memory(width, height, closed_loop=closed, field_subdivision=cfg.simulation.field_subdivision,
                     workers=workers, where=f"{where}.map", source=cfg.source,
                     resolution=sc.map.cell_size if resolution is None else resolution)


def check_run_memory(cfg: "ExperimentConfig", workers: int) -> None:
    """Refuse a run whose `workers` trials at once would exceed the memory limit."""
    workers = min(int(workers), len(cfg.scenarios) * cfg.trials)
    if workers <= 1:
        return  # one trial at a time: validation checked it
    for i, sc in enumerate(cfg.scenarios):
        if sc.map.random is not None:
            width, height, resolution = sc.map.random.width, sc.map.random.height, None
        else:
            grid = load_scenario_map(cfg, sc)
            width, height, resolution = grid.width, grid.height, grid.resolution
        check_scenario_memory(cfg, sc, width, height, f"scenarios[{i}]", workers=workers, resolution=resolution)


def unknown_mask(grid: GridMap, sc: ScenarioConfig, source: str, where: str):
    """:func:`soadwa_cli.sim.scenario.unknown_mask` (kept here for the modules that import it)."""
    from soadwa_cli.sim.scenario import unknown_mask as mask

    return mask(grid, sc, source, where)


def validate_scenario(cfg: ExperimentConfig, sc: ScenarioConfig, where: str) -> None:
    if sc.algorithms is not None:
        for i, name in enumerate(sc.algorithms):
            if name not in cfg.algorithms:
                raise InputError(f"{where}.algorithms[{i}]: {name!r} is not among the config's 'algorithms'",
                                 source=cfg.source)
    if sc.map.random is not None and (sc.unknown_obstacles or sc.has_pedestrians):
        raise InputError(f"{where}: unknown obstacles and pedestrians need a fixed map file", source=cfg.source)
    if sc.map.random is not None and (sc.scen is not None or sc.missions is not None):
        what = "scen: a problem set needs" if sc.scen is not None else "missions: drawn missions need"
        raise InputError(f"{where}.{what} a fixed map file", source=cfg.source)
    if sc.barn is not None and (sc.scen is not None or sc.map.file != f"barn_{sc.barn.world}"):
        raise InputError(f"{where}.barn: BARN world {sc.barn.world} runs on map barn_{sc.barn.world} without a problem "
                         "set (write barn: {worlds: [...]} and let soadwa set the map)", source=cfg.source)
    if sc.map.random is not None:
        r = sc.map.random
        for label, cell in (("start", sc.start), ("goal", sc.goal)):
            if not (0 <= cell[0] < r.width and 0 <= cell[1] < r.height):
                raise InputError(f"{where}.{label}: cell {tuple(cell)} is outside the {r.width} x {r.height} map",
                                 source=cfg.source)
        check_distinct(sc.start, sc.goal, cfg.source, where)
        if r.obstacles > r.width * r.height - 2:
            raise InputError(f"{where}.map.random.obstacles: {r.obstacles} leaves no room for start and goal",
                             source=cfg.source)
        check_scenario_memory(cfg, sc, r.width, r.height, where)
        return
    grid = load_scenario_map(cfg, sc)
    check_scenario_memory(cfg, sc, grid.width, grid.height, where, resolution=grid.resolution)
    if sc.missions is not None:  # each trial's start and goal are drawn from its seed (experiments/missions.py)
        from soadwa_cli.experiments.missions import check_missions

        unknown_mask(grid, sc, cfg.source, where)  # checks the rectangles
        check_missions(cfg, sc, grid, cfg.written_index(cfg.scenarios.index(sc)), where=where)
        return _check_pedestrians(grid, sc, cfg.source, where)
    if sc.scen is not None:  # the start and goal of each trial come from the problem set
        from soadwa_cli.experiments.problem_sets import validate_problem_set

        unknown = unknown_mask(grid, sc, cfg.source, where)
        validate_problem_set(cfg, sc, grid, grid.with_occupancy(grid.occupancy | unknown), where)
        _check_pedestrians(grid, sc, cfg.source, where)
        return
    check_endpoints(grid, sc.start, sc.goal, cfg.robot.radius_m, cfg.source, where)
    unknown = unknown_mask(grid, sc, cfg.source, where)
    for label, cell in (("start", sc.start), ("goal", sc.goal)):
        if unknown[cell[1], cell[0]]:
            raise InputError(f"{where}.unknown_obstacles: covers the {label} cell {tuple(cell)}", source=cfg.source)
    truth = grid.with_occupancy(grid.occupancy | unknown)
    if not reachable(truth, sc.start, sc.goal, cfg.robot.radius_m):
        raise InputError(f"{where}.unknown_obstacles: they cut the goal cell {tuple(sc.goal)} off from the start",
                         source=cfg.source)
    _check_pedestrians(grid, sc, cfg.source, where)
    random = sc.crowd_config.random
    if random is not None and random.count:  # settings no trial could meet are refused now, not in a worker
        import numpy as np

        from soadwa_cli.sim.scenario import random_walkers

        random_walkers(truth, random, np.array(grid.cell_to_world(sc.start)), sc.crowd_config.at_end,
                       np.random.default_rng(0), f"{where}.pedestrians.random", cfg.source)


def _check_pedestrians(grid: GridMap, sc: ScenarioConfig, source: str, where: str) -> None:
    xmin, xmax, ymin, ymax = grid.bounds
    walkers = ".walkers" if sc.crowd is not None else ""  # the mapping form names them so
    for i, ped in enumerate(sc.pedestrians):
        labels = ([("a", ped.a), ("b", ped.b)] if ped.waypoints is None else
                  [(f"waypoints[{j}]", p) for j, p in enumerate(ped.waypoints)])
        for label, p in labels:
            if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
                raise InputError(f"{where}.pedestrians{walkers}[{i}].{label}: point {list(p)} is outside the map",
                                 source=source)
