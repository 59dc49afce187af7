"""Missions: a scenario's start and goal drawn anew for every trial from its seed (``missions:``),
and the ``maps:`` form that makes one scenario per map.

A scenario with ``missions: {min_distance_m: 10.0, margin_m: 0.1}`` on a map file has no fixed
start and goal: trial i's are drawn by this rule, fixed before any run:

1. *Where the robot fits.* The fit cells are the cells whose centre lies at least
   ``robot.radius_m + margin_m`` from every occupied cell's square and from the map's edge (the
   complement of ``truth.inflated(radius + margin)``, :meth:`~soadwa_cli.grids.grid.GridMap.inflated`,
   on the true map: the map with the scenario's unknown obstacles), less the cells a map file
   leaves unknown (a ROS map's unknown cells, whichever way they are planned). They are numbered
   in row order (y, then x: the flat index of ``occupancy[y, x]``).
2. *Regions.* The fit cells are split into 4-connected regions (as A* plans, on a grid inflated
   by the radius alone, so a region of fit cells is joined for every planner too).
3. *The draw.* From the trial's mission generator (below), :data:`MISSION_DRAWS` pairs (a, b) of
   fit-cell numbers are drawn at once, each uniform over the fit cells (``integers(n, size=(D, 2))``);
   the mission is the first pair with a != b, a and b in one region, and the straight distance
   between their centres at least ``min_distance_m``. a is the start, b the goal.
4. *No pair.* If none of the pairs qualifies, the scenario is refused with one line naming the
   scenario and ``missions.min_distance_m``, with the largest distance between two fit cells of
   one region (0 when there is no such pair at all). Every trial of a run is drawn before the run
   (:func:`check_missions`), so a run is refused before anything runs, never in a worker.

The mission generator is ``default_rng`` of the trial's seed sequence
(``SeedSequence(base_seed).spawn(n_scenarios)[s].spawn(trials)[i]``, see
:mod:`soadwa_cli.experiments.runner`) with the extra spawn-key word :data:`MISSION_STREAM`, which
no child the runner spawns carries: the trial's own generator and the pedestrians' streams draw
exactly what they drew before, and the mission of trial i depends on (config, s, i) alone, not on
the number of workers. Every algorithm of a trial runs the same mission (trials stay paired).
The start heading is, as for any scenario, towards the goal unless ``start_heading_deg`` is given,
then perturbed by the trial's draw.

``maps: [a.yaml, b.txt, {file: c.pgm, resolution: 0.05}]`` in a scenario (instead of ``map``)
makes one scenario per entry (:func:`expand_maps`), each with that ``map`` and every other key of
the scenario, named after its map file's stem (``NAME_stem`` when the scenario has a ``name``).
Map paths are found as ``map.file`` is: relative to the config's folder, else the current folder,
else among the bundled maps.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import replace
from pathlib import PurePath

import numpy as np

from soadwa_cli.errors import InputError, short
from soadwa_cli.grids.grid import GridMap

MISSION_STREAM = 0x6D697373  # "miss": the spawn-key word of the mission generator
MISSION_DRAWS = 1000  # pairs drawn per trial before the scenario is refused
MISSION_SET_KEYS = ("start", "goal", "scen", "barn")  # what a mission scenario draws or cannot have
_FIT_CACHE: OrderedDict = OrderedDict()
_FIT_CACHE_ENTRIES = 8


# ----------------------------------------------------------------------------- the draw

def mission_sequence(seq: np.random.SeedSequence) -> np.random.SeedSequence:
    """The mission generator's seed sequence, derived from the trial's `seq` (see the module
    docstring) without drawing from it."""
    return np.random.SeedSequence(seq.entropy, spawn_key=tuple(seq.spawn_key) + (MISSION_STREAM,),
                                  pool_size=seq.pool_size)


def trial_sequence(base_seed: int, scenario_index: int, trial: int) -> np.random.SeedSequence:
    """Trial `trial` of scenario `scenario_index` (its written place): the runner's
    ``SeedSequence(base_seed).spawn(n)[s].spawn(trials)[i]``, which is this sequence whatever n and
    trials are (a child's spawn key is its parent's plus its index)."""
    return np.random.SeedSequence(base_seed, spawn_key=(int(scenario_index), int(trial)))


def truth_map(grid: GridMap, sc) -> GridMap:
    """`grid` with the scenario's unknown obstacles (cell rectangles, inclusive; checked by
    validation) added: the map the robot really meets."""
    if not sc.unknown_obstacles:
        return grid
    occ = grid.occupancy.copy()
    for x0, y0, x1, y1 in sc.unknown_obstacles:
        occ[y0:y1 + 1, x0:x1 + 1] = True
    return grid.with_occupancy(occ)


def fit_regions(truth: GridMap, clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """(flat indices of the fit cells in row order, their region labels) for `clearance` (radius
    plus margin), kept for the last few maps (keyed by the map's contents, not its identity)."""
    occ = np.ascontiguousarray(truth.occupancy)
    digest = hashlib.blake2b(occ.tobytes(), digest_size=16)
    if truth.unmapped is not None:
        digest.update(np.ascontiguousarray(truth.unmapped).tobytes())
    key = (digest.hexdigest(), occ.shape, truth.resolution, float(clearance))
    if key in _FIT_CACHE:
        _FIT_CACHE.move_to_end(key)
        return _FIT_CACHE[key]
    from scipy import ndimage

    fit = ~truth.inflated(clearance)
    if truth.unmapped is not None:
        fit &= ~truth.unmapped
    labels, _ = ndimage.label(fit)  # 4-connected (the default structure), as A* plans
    cells = np.flatnonzero(fit)
    value = (cells, labels.ravel()[cells])
    for array in value:
        array.setflags(write=False)
    _FIT_CACHE[key] = value
    while len(_FIT_CACHE) > _FIT_CACHE_ENTRIES:
        _FIT_CACHE.popitem(last=False)
    return value


def draw_mission(truth: GridMap, spec, radius: float, seq: np.random.SeedSequence
                 ) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """(start cell, goal cell) of the trial whose seed sequence is `seq`, by the rule of the
    module docstring; None when none of the :data:`MISSION_DRAWS` pairs qualifies."""
    cells, labels = fit_regions(truth, radius + spec.margin_m)
    if len(cells) < 2:
        return None
    rng = np.random.default_rng(mission_sequence(seq))
    pairs = rng.integers(len(cells), size=(MISSION_DRAWS, 2))
    a, b = cells[pairs[:, 0]], cells[pairs[:, 1]]
    w = truth.width
    dist = truth.resolution * np.hypot(a % w - b % w, a // w - b // w)
    ok = (a != b) & (labels[pairs[:, 0]] == labels[pairs[:, 1]]) & (dist >= spec.min_distance_m)
    if not ok.any():
        return None
    k = int(np.argmax(ok))
    return (int(a[k] % w), int(a[k] // w)), (int(b[k] % w), int(b[k] // w))


def farthest_fit_pair_m(truth: GridMap, clearance: float) -> float:
    """The largest straight distance between the centres of two fit cells of one region (0 if no
    region has two cells). Exact: the farthest pair of a set of cells is among each row's first
    and last cell of the region (the vertices of its convex hull are)."""
    cells, labels = fit_regions(truth, clearance)
    best = 0.0
    w = truth.width
    for label in np.unique(labels):
        own = cells[labels == label]
        if len(own) < 2:
            continue
        rows = own // w
        starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
        ends = np.r_[starts[1:] - 1, len(own) - 1]
        ext = np.unique(np.r_[own[starts], own[ends]])
        pts = np.column_stack([ext % w, ext // w]).astype(float)
        for i in range(0, len(pts), 512):  # in blocks: a few MB at a time
            d = np.hypot(*(pts[i:i + 512, None, :] - pts[None, :, :]).transpose(2, 0, 1))
            best = max(best, float(d.max()))
    return best * truth.resolution


def mission_or_refuse(cfg, sc, grid: GridMap, seq: np.random.SeedSequence, trial: int,
                      where: str | None = None) -> tuple[tuple[int, int], tuple[int, int]]:
    """The mission of trial `trial` (seed sequence `seq`) of scenario `sc` on its map `grid`, else
    InputError in one line naming the scenario and the key."""
    truth = truth_map(grid, sc)
    drawn = draw_mission(truth, sc.missions, cfg.robot.radius_m, seq)
    if drawn is not None:
        return drawn
    clearance = cfg.robot.radius_m + sc.missions.margin_m
    cells, _ = fit_regions(truth, clearance)
    far = farthest_fit_pair_m(truth, clearance)
    why = (f"no two cells where the robot fits lie in one connected region at least {sc.missions.min_distance_m:g} m "
           f"apart (the farthest such pair is {far:.2f} m apart)" if far < sc.missions.min_distance_m else
           f"none of {MISSION_DRAWS} drawn pairs for trial {trial} qualified (such pairs are rare: the farthest "
           f"is {far:.2f} m apart)")
    key = f"{where}.missions.min_distance_m" if where else "missions.min_distance_m"
    raise InputError(f"scenario '{sc.name}', key '{key}': {why}; {len(cells)} cells fit the robot "
                     f"(radius {cfg.robot.radius_m:g} m + margin {sc.missions.margin_m:g} m) on map "
                     f"{short(sc.map.file, 60)}: lower min_distance_m or margin_m", source=cfg.source)


def check_missions(cfg, sc, grid: GridMap, scenario_index: int, trials: int | None = None,
                   where: str | None = None) -> None:
    """Draw the mission of every trial that runs (`trials`, default the config's) and refuse the
    scenario if one has none (see :func:`mission_or_refuse`)."""
    for trial in range(cfg.trials if trials is None else trials):
        mission_or_refuse(cfg, sc, grid, trial_sequence(cfg.base_seed, scenario_index, trial), trial, where)


def trial_mission(cfg, sc, grid: GridMap, trial: int, seq: np.random.SeedSequence):
    """(`sc` with trial `trial`'s mission as start and goal, its row fields): the ends in metres
    (map frame, cell centres) and their straight distance."""
    start, goal = mission_or_refuse(cfg, sc, grid, seq, trial)
    (sx, sy), (gx, gy) = grid.cell_to_world(start), grid.cell_to_world(goal)
    fields = {"start_x_m": sx, "start_y_m": sy, "goal_x_m": gx, "goal_y_m": gy,
              "mission_distance_m": float(np.hypot(gx - sx, gy - sy))}
    return replace(sc, start=start, goal=goal), fields


# ----------------------------------------------------------------------------- config forms

def check_mission_keys(data: dict, source: str) -> None:
    """A scenario with ``missions`` sets no start, goal, problem set or BARN world."""
    items = data.get("scenarios")
    for i, item in enumerate(items if isinstance(items, list) else []):
        if not isinstance(item, dict) or item.get("missions") is None:
            continue
        for key in MISSION_SET_KEYS:
            if key in item:
                raise InputError(f"key 'scenarios[{i}].{key}': a scenario with missions draws its start and goal "
                                 "every trial (remove the key)", source=source)


def expand_maps(data: dict, source: str) -> dict:
    """Replace each scenario with ``maps: [...]`` by one scenario per map (see the module
    docstring). An entry is a map file (a string) or a ``map`` mapping ({file, resolution,
    unknown_as, threshold})."""
    items = data.get("scenarios")
    if not isinstance(items, list) or not any(isinstance(s, dict) and "maps" in s for s in items):
        check_mission_keys(data, source)
        return data
    out = []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or "maps" not in item:
            out.append(item)
            continue
        where = f"scenarios[{i}]"
        maps = item["maps"]
        if "map" in item:
            raise InputError(f"key '{where}.maps': give either 'map' or 'maps', not both", source=source)
        if not isinstance(maps, list) or not maps:
            raise InputError(f"key '{where}.maps': expected a list of map files, got {short(maps)}", source=source)
        rest = {k: v for k, v in item.items() if k not in ("maps", "name")}
        seen: dict[str, int] = {}
        for j, entry in enumerate(maps):
            spec = {"file": entry} if isinstance(entry, str) else entry
            if not isinstance(spec, dict) or not isinstance(spec.get("file"), str) or not spec["file"].strip():
                raise InputError(f"key '{where}.maps[{j}]': expected a map file or a mapping with 'file', got "
                                 f"{short(entry)}", source=source)
            stem = PurePath(spec["file"].replace("\\", "/")).stem or f"map{j}"
            name = f"{item['name']}_{stem}" if item.get("name") else stem
            if name in seen:
                raise InputError(f"key '{where}.maps[{j}]': maps[{seen[name]}] gives the same scenario name "
                                 f"{name!r} (scenarios are named after their map files: rename one)", source=source)
            seen[name] = j
            out.append({"name": name, **rest, "map": dict(spec)})
    data = {**data, "scenarios": out}
    check_mission_keys(data, source)
    return data
