"""The world of a trial: the scenario's map, its unknown obstacles, the pedestrians and the fields
an episode starts from, all set up here (the runner asks, the episode receives).

Per-scenario cache. On a fixed map (a map file) everything but the trial's own draws (start
heading, pedestrian speeds and offsets) depends only on the scenario, so each process keeps, in a
small bounded LRU (:class:`ScenarioCache`, one per process: :data:`CACHE`):

* the map as read from its file, keyed by the file's path, size and modification time and the
  map settings (resolution, unknown_as, threshold);
* the unknown-obstacle mask, keyed by the map and the rectangles;
* the two distance fields (:class:`~soadwa_cli.sim.episode.WorldFields`), keyed by the map, the
  rectangles and the field subdivision (when each is one table; fields in tiles are not kept);
* the geodesic distance to the goal, keyed by the map and the goal cell (problem sets vary it);
* the global plans of the built-in planners, keyed by the map, start, goal, method and every
  planner setting (a planner plugin's plans are not kept: soadwa cannot know they are
  deterministic).

Keys are contents, never object identities, so repeated or resumed runs in one process get the
same values as a fresh process. Random maps are drawn anew for every trial and nothing of them is
cached. A cached value is shared by the trials: nothing may write into it (episodes copy the
planner's field before lowering it).

Planning time stays honest: a cached :class:`~soadwa_cli.global_planning.GlobalPlan` carries the
CPU time measured when it was computed (``GlobalPlan.time_s``), and every trial that uses it
reports that time as its global planning time, as if it had planned again (the planners are
deterministic: the plan itself would be the same).
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, Hashable

import numpy as np

from soadwa_cli.errors import InputError
from soadwa_cli.experiments.spec import ExperimentConfig, GlobalPlannerConfig, ScenarioConfig, map_file_path
from soadwa_cli.global_planning import GlobalPlan, plan_global
from soadwa_cli.grids.formats import CONFIG_NAMES, load_map
from soadwa_cli.grids.formats.barn import is_barn_path
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.random_maps import random_map
from soadwa_cli.robot import RobotState
from soadwa_cli.sim.crowd_replay import CrowdReplay
from soadwa_cli.sim.episode import WorldFields, geodesic_to_goal
from soadwa_cli.grids.geometry import point_clearance, polyline_clearance
from soadwa_cli.sim.world import CrowdSpec, Pedestrian, World


class ScenarioCache:
    """A least-recently-used cache with a bound on entries and on the bytes of numpy arrays held.

    Values are computed by the caller's function on a miss; a value larger than the whole byte
    budget is returned but not kept."""

    def __init__(self, max_entries: int = 256, max_bytes: int = 256 << 20):
        self.max_entries = max_entries
        self.max_bytes = max_bytes
        self._items: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()  # a worker may run trials in threads (Dask)
        self.hits = self.misses = 0

    def get(self, key: Hashable, compute: Callable[[], Any], keep: Callable[[Any], bool] | None = None) -> Any:
        """The value under `key`, computed by `compute` on a miss and then kept (unless `keep`
        says no for that value)."""
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                self.hits += 1
                return self._items[key][0]
            self.misses += 1
        value = compute()  # outside the lock: may take seconds, and may raise (nothing stored then)
        if keep is not None and not keep(value):
            return value
        size = _nbytes(value)
        with self._lock:
            if size > self.max_bytes or key in self._items:
                return self._items[key][0] if key in self._items else value
            self._items[key] = (value, size)
            self._bytes += size
            while len(self._items) > self.max_entries or self._bytes > self.max_bytes:
                _, (_, dropped) = self._items.popitem(last=False)
                self._bytes -= dropped
        return value

    def peek(self, key: Hashable) -> Any:
        """The value kept under `key`, or None (no effect on the order)."""
        with self._lock:
            item = self._items.get(key)
            return None if item is None else item[0]

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self._bytes = 0
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._items)


def _nbytes(value: Any) -> int:
    """The bytes of the numpy arrays a cached value holds (the rest is small)."""
    if isinstance(value, np.ndarray):
        return value.nbytes
    if isinstance(value, GridMap):
        return value.occupancy.nbytes * (1 if value.unmapped is None else 2)
    if isinstance(value, WorldFields):
        return value.truth.table.nbytes + value.known.table.nbytes  # dense fields only (see build_episode_setup)
    if isinstance(value, GlobalPlan):
        return value.path.nbytes + value.key_points.nbytes + value.control_points.nbytes
    return 0


CACHE = ScenarioCache()  # this process's (each worker process has its own)


# ----------------------------------------------------------------------------- maps

def _map_key(cfg: ExperimentConfig, sc: ScenarioConfig) -> tuple:
    """What a fixed map's content depends on: its file (path, size, modification time) and settings."""
    path = map_file_path(cfg, sc.map)
    try:
        stat = os.stat(path)
        stamp = (stat.st_size, stat.st_mtime_ns)
    except OSError:
        stamp = None  # load_scenario_map reports it
    return str(path), stamp, sc.map.resolution, sc.map.unknown_as, sc.map.threshold


def read_scenario_map(cfg: ExperimentConfig, sc: ScenarioConfig) -> GridMap:
    """The fixed map of a scenario (file maps only), read from its file (not cached)."""
    path = map_file_path(cfg, sc.map)
    if not (path.is_file() or is_barn_path(path)):
        raise InputError(f"map file '{sc.map.file}' not found (scenario '{sc.name}', key 'map.file')",
                         source=cfg.source)
    try:
        return load_map(path, resolution=sc.map.resolution, unknown_as=sc.map.unknown_as,
                        threshold=sc.map.threshold, names=CONFIG_NAMES)
    except InputError as exc:  # name the config key that points at the bad file, too
        raise InputError(f"{exc} (scenario '{sc.name}', key 'map.file' of {cfg.source})") from None
    except MemoryError:
        raise InputError(f"not enough memory to read the map (scenario '{sc.name}', key 'map.file' of "
                         f"{cfg.source})", source=str(path)) from None


def load_scenario_map(cfg: ExperimentConfig, sc: ScenarioConfig) -> GridMap:
    """The fixed map of a scenario (file maps only), from this process's cache."""
    return CACHE.get(("map", _map_key(cfg, sc)), lambda: read_scenario_map(cfg, sc))


def scenario_map(cfg: ExperimentConfig, sc: ScenarioConfig, rng: np.random.Generator) -> GridMap:
    """The map of a trial: a random map drawn from `rng`, or the scenario's fixed map (cached)."""
    if sc.map.random is not None:
        r = sc.map.random
        return random_map(r.width, r.height, r.obstacles, sc.start, sc.goal, rng, clearance=cfg.robot.radius_m,
                          resolution=sc.map.cell_size, name=f"random_{r.width}x{r.height}_{r.obstacles}")
    return load_scenario_map(cfg, sc)


def unknown_mask(grid: GridMap, sc: ScenarioConfig, source: str, where: str) -> np.ndarray:
    """bool [y, x] of the scenario's unknown obstacle cells (rectangles, inclusive)."""
    mask = np.zeros_like(grid.occupancy)
    for i, (x0, y0, x1, y1) in enumerate(sc.unknown_obstacles):
        if not (grid.in_bounds((x0, y0)) and grid.in_bounds((x1, y1))) or x1 < x0 or y1 < y0:
            raise InputError(f"{where}.unknown_obstacles[{i}]: rectangle {[x0, y0, x1, y1]} is not a rectangle "
                             f"inside the {grid.width} x {grid.height} map", source=source)
        mask[y0:y1 + 1, x0:x1 + 1] = True
    return mask & ~grid.occupancy


def _fixed_key(cfg: ExperimentConfig, sc: ScenarioConfig, grid: GridMap) -> tuple | None:
    """The cache key of the fixed map `grid` of `sc`, or None when `grid` is not that cached map
    (a random map, or a map the caller made itself: then nothing is cached)."""
    if sc.map.random is not None:
        return None
    key = _map_key(cfg, sc)
    return key if CACHE.peek(("map", key)) is grid else None


def plan_with(grid: GridMap, start, goal, method: str, gp: GlobalPlannerConfig, robot_radius: float,
              min_turning_radius: float) -> GlobalPlan:
    """:func:`~soadwa_cli.global_planning.plan_global` of `method` with every setting of `gp` (the
    one place a config's global_planner section becomes the planner's arguments)."""
    return plan_global(grid, start, goal, method, gp.connectivity, robot_radius, gp.safety_margin_m, gp.spline_step,
                       prefer_straight=gp.tie_break == "straight", pruning=gp.pruning, smoothing=gp.smoothing,
                       min_turning_radius=min_turning_radius, cost_weight=gp.cost_weight,
                       inflation_radius=gp.inflation_radius_m, cost_scaling_factor=gp.cost_scaling_factor,
                       plan_margin=gp.plan_margin_m, heuristic=gp.heuristic, spline_step_per=gp.spline_step_per)


def global_plan(cfg: ExperimentConfig, sc: ScenarioConfig, grid: GridMap, method: str,
                gp: GlobalPlannerConfig) -> GlobalPlan:
    """The global plan of `method` with settings `gp` from the trial's start to its goal; cached on
    fixed maps, with the CPU time measured when it was planned (see the module docstring)."""
    def plan() -> GlobalPlan:
        return plan_with(grid, sc.start, sc.goal, method, gp, cfg.robot.radius_m, cfg.metrics.min_turning_radius_m)

    key = _fixed_key(cfg, sc, grid)
    if key is None:
        return plan()
    return CACHE.get(("plan", key, tuple(sc.start), tuple(sc.goal), method, gp, cfg.robot.radius_m,
                      cfg.metrics.min_turning_radius_m), plan)


def fit_cell_near(grid: GridMap, point: tuple[float, float], radius: float) -> tuple[int, int]:
    """The cell a replan starts from: the cell under `point`, or when the robot does not fit there
    (its centre closer than `radius` to an occupied square, as ``GridMap.inflated``; a robot may
    stand that close after a near miss), the fit cell nearest to `point` within radius + 2 cells;
    the cell under `point` when there is none (the planner then reports ``start_blocked``)."""
    cx, cy = grid.world_to_cell(point)
    k = int(np.ceil(radius / grid.resolution)) + 2
    xs, ys = np.meshgrid(np.arange(cx - k, cx + k + 1), np.arange(cy - k, cy + k + 1))
    inside = (xs >= 0) & (xs < grid.width) & (ys >= 0) & (ys < grid.height)
    cells = np.column_stack([xs[inside], ys[inside]])
    if not len(cells):
        return cx, cy
    centres = grid.cells_to_world(cells)
    fits = (point_clearance(grid, centres, radius + grid.resolution) >= radius) & ~grid.occupancy[
        cells[:, 1], cells[:, 0]]
    if grid.in_bounds((cx, cy)) and fits[np.flatnonzero((cells[:, 0] == cx) & (cells[:, 1] == cy))].all():
        return cx, cy
    if not fits.any():
        return cx, cy
    d = np.hypot(*(centres - np.asarray(point, float)).T)
    d[~fits] = np.inf
    best = int(np.argmin(d))
    return int(cells[best, 0]), int(cells[best, 1])


def replanner_for(cfg: ExperimentConfig, sc: ScenarioConfig, grid: GridMap, method, gp: GlobalPlannerConfig,
                  where: str = ""):
    """The replanner of an episode (:class:`~soadwa_cli.sim.navigation.Navigator`): plans `method`
    (a built-in method's name, with settings `gp`, or a global planner plugin's
    :class:`~soadwa_cli.experiments.plugins.PluginRef`), as the trial's first plan, from the robot's
    cell (:func:`fit_cell_near`) to the scenario's goal on `grid` with the occupancy as sensed.
    Never cached: the sensed map is the episode's own."""
    def replan(occupancy: np.ndarray, position: tuple[float, float]) -> GlobalPlan:
        sensed = grid.with_occupancy(occupancy)
        start = fit_cell_near(sensed, position, cfg.robot.radius_m)
        if not isinstance(method, str):
            from soadwa_cli.experiments.plugins import plan_with_plugin

            return plan_with_plugin(method, sensed, start, sc.goal, cfg.robot, where)
        return plan_with(sensed, start, sc.goal, method, gp, cfg.robot.radius_m, cfg.metrics.min_turning_radius_m)

    return replan


# ----------------------------------------------------------------------------- the episode's world

@dataclass
class EpisodeSetup:
    """The world of one trial as every closed-loop algorithm meets it."""

    world: World
    start: RobotState
    goal: np.ndarray
    geodesic: np.ndarray
    fields: WorldFields
    crowd_replay: CrowdReplay | None = None  # an unseeing crowd's steps, shared by the trial's episodes

    def world_artifact(self) -> dict:
        """The unknown cells, and each walker's way as segments (x0, y0, x1, y1, radius)."""
        ys, xs = np.nonzero(self.world.unknown)
        segments = [[*p0, *p1, p.radius] for p in self.world.pedestrians
                    for p0, p1 in zip(p.points[:-1], p.points[1:])]
        return {"unknown_cells": np.column_stack([xs, ys]).astype(float),
                "pedestrian_segments": np.array(segments, dtype=float).reshape(-1, 5)}


def build_episode_setup(cfg: ExperimentConfig, sc: ScenarioConfig, grid: GridMap, rng: np.random.Generator,
                        plan_for) -> EpisodeSetup:
    """The trial's world on `grid`: its draws from `rng` (start heading, then each configured
    pedestrian's speed and walk offset, then a BARN world's start offset and sensor noise, in this
    order), the unknown cells, the distance fields and the geodesic distance to the goal (the last
    three from the cache on the scenario's fixed map).

    A BARN world (``sc.barn``) starts at BARN's start point and aims at BARN's goal point (Gazebo
    metres, benchmarks/barn.py) rather than at cell centres; its planners are planned between the
    cells that hold those points.

    The random walkers (``pedestrians.random``) and the pedestrian model's own noise come from
    generators derived from the trial's seed (:func:`crowd_seeds`), never from `rng`: a config
    without them draws exactly what it drew before they existed."""
    pert = sc.perturbation
    crowd = sc.crowd_config
    goal = np.array(grid.cell_to_world(sc.goal))
    start_xy = np.array(grid.cell_to_world(sc.start))
    if sc.barn is not None:
        from soadwa_cli.benchmarks.barn import GOAL, START

        goal, start_xy = np.array(GOAL), np.array(START)
    base_heading = (np.radians(sc.start_heading_deg) if sc.start_heading_deg is not None
                    else float(np.arctan2(*(goal - start_xy)[::-1])))
    heading = base_heading + np.radians(rng.uniform(-pert.heading_deg, pert.heading_deg))
    peds = []
    reference = None
    for pc in sc.pedestrians:
        speed = pc.speed * (1 + rng.uniform(-pert.pedestrian_speed_frac, pert.pedestrian_speed_frac))
        jitter = rng.uniform(-pert.pedestrian_offset_s, pert.pedestrian_offset_s)
        offset = pc.offset_s + jitter
        if pc.sync:
            if reference is None:
                reference = plan_for("improved_astar")
            offset += _sync_offset(pc, speed, reference.path, cfg.guidance.sync_speed)
        points = pc.points
        peds.append(Pedestrian(points[0], points[-1], speed, pc.radius, pc.at_end or pc.mode, offset,
                               route=points if pc.waypoints is not None else ()))
    key = _fixed_key(cfg, sc, grid)
    rects = tuple(tuple(r) for r in sc.unknown_obstacles)

    def cached(what: tuple, compute, keep=None):
        return compute() if key is None else CACHE.get((*what[:1], key, *what[1:]), compute, keep)

    unknown = cached(("unknown", rects), lambda: unknown_mask(grid, sc, cfg.source, sc.name))
    walkers_seed, model_seed = crowd_seeds(rng)
    if crowd.random is not None and crowd.random.count:
        truth = grid.with_occupancy(grid.occupancy | unknown)
        where = f"scenarios[{cfg.scenarios.index(sc)}]" if sc in cfg.scenarios else sc.name
        peds += random_walkers(truth, crowd.random, start_xy, crowd.at_end, np.random.default_rng(walkers_seed),
                               f"{where}.pedestrians.random", cfg.source)
    spec = CrowdSpec(crowd.model, crowd.sees_robot, crowd.params, model_seed)
    world = World(grid, unknown, tuple(peds), spec)
    geodesic = cached(("geodesic", tuple(sc.goal)), lambda: geodesic_to_goal(grid, sc.goal))
    # Fields in tiles (large maps) are not kept: their tiles are built as episodes reach them, and
    # a cached one would hold every tile any trial has touched.
    fields = cached(("fields", rects, cfg.simulation.field_subdivision), lambda: WorldFields.build(world, cfg.simulation),
                    keep=lambda f: not (f.truth.tiled or f.known.tiled))
    if sc.barn is not None:
        start_xy, fields = _barn_noise(sc.barn, start_xy, fields, rng)
    return EpisodeSetup(world, RobotState(float(start_xy[0]), float(start_xy[1]), float(heading)), goal, geodesic,
                        fields, CrowdReplay(world))


def _barn_noise(spec, start_xy: np.ndarray, fields: WorldFields, rng: np.random.Generator
                ) -> tuple[np.ndarray, WorldFields]:
    """A BARN trial's start noise and sensor noise (see config.BarnSpec), drawn from `rng`.

    Start: uniform in the disc of radius start_noise_m (r = R sqrt(u), phi = 2 pi u'), as run.py's
    reset accepts any pose within 0.1 m of the start. Sensor: the planner's distance field plus
    N(0, sensor_noise_m^2) per sub-cell, floored at 0, for the whole trial (a static range error;
    the true field that judges collisions is untouched). The cached fields are never written."""
    radius, phi = spec.start_noise_m * np.sqrt(rng.uniform()), 2 * np.pi * rng.uniform()
    start_xy = start_xy + radius * np.array([np.cos(phi), np.sin(phi)])
    if spec.sensor_noise_m > 0:
        if fields.known.tiled:  # never on a BARN map (4850 cells): its field is one table
            raise ValueError("sensor noise needs a dense distance field")
        known = fields.known.copy()
        noisy = known.table + rng.normal(0.0, spec.sensor_noise_m, known.table.shape)
        np.maximum(noisy, 0.0, out=known.table, where=known.table > 0)  # obstacle sub-cells stay at 0
        fields = WorldFields(fields.truth, known)
    return start_xy, fields


CROWD_STREAM = 0x63726F77  # "crow": the spawn-key word of the pedestrians' own generators


def crowd_seeds(rng: np.random.Generator) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """Two seed sequences derived from the trial's (the one `rng` was made from), without drawing
    from `rng`: one for the random walkers, one for the pedestrian model's noise. The trial's
    SeedSequence(entropy, spawn_key) gets the extra spawn-key word :data:`CROWD_STREAM`, which no
    child the runner spawns carries, and is then split in two."""
    seq = getattr(rng.bit_generator, "seed_seq", None)
    if not isinstance(seq, np.random.SeedSequence):
        raise ValueError("the trial generator must be made from a SeedSequence (np.random.default_rng(seed))")
    derived = np.random.SeedSequence(seq.entropy, spawn_key=tuple(seq.spawn_key) + (CROWD_STREAM,),
                                     pool_size=seq.pool_size)
    walkers, model = derived.spawn(2)
    return walkers, model


RANDOM_WALKER_DRAWS = 1000  # draws of a pair of points per walker before giving up
CLEARANCE_PIECE_M = 2.0  # the walk is checked in pieces this long (each a bounded window of the map)


def random_walkers(truth: GridMap, spec, start_xy: np.ndarray, at_end: str, rng: np.random.Generator,
                   where: str, source: str) -> list[Pedestrian]:
    """``spec.count`` walkers between random points, by criteria fixed in advance: for each walker,
    draw two cells uniformly among the free cells of the true map (their centres are a and b) and
    keep the pair when a is at least ``min_start_distance_m`` from the robot's start, the walk is at
    least ``min_length_m`` long (and not zero), and the segment a-b keeps the walker's radius of
    clearance from every true obstacle square and the map's edge (exact, see
    grids/geometry.py); then draw its speed uniformly in ``speed``. Walk offset 0, no sync, the
    mapping's ``at_end``. After :data:`RANDOM_WALKER_DRAWS` rejected pairs the scenario is refused."""
    free = np.flatnonzero(~truth.occupancy.ravel())
    if not len(free):
        raise InputError(f"key '{where}': the map has no free cell for random walkers", source=source)
    walk = _WalkCheck(truth, spec.radius)
    width, ox, oy, res = truth.width, float(truth.origin[0]), float(truth.origin[1]), float(truth.resolution)
    sx, sy = float(start_xy[0]), float(start_xy[1])
    out = []
    for n in range(spec.count):
        for _ in range(RANDOM_WALKER_DRAWS):
            ia, ib = rng.integers(len(free), size=2)
            fa, fb = int(free[ia]), int(free[ib])
            ax, ay = ox + (fa % width) * res, oy + (fa // width) * res  # truth.cell_to_world
            bx, by = ox + (fb % width) * res, oy + (fb // width) * res
            length = float(np.hypot(bx - ax, by - ay))
            if np.hypot(ax - sx, ay - sy) < spec.min_start_distance_m or length < max(spec.min_length_m, 1e-9):
                continue
            if not walk.clear(ax, ay, bx, by):
                continue
            speed = float(rng.uniform(spec.speed[0], spec.speed[1]))
            out.append(Pedestrian((ax, ay), (bx, by), speed, spec.radius, at_end, 0.0))
            break
        else:
            raise InputError(f"key '{where}': no walk found for random walker {n} in {RANDOM_WALKER_DRAWS} draws "
                             f"(lower count, min_start_distance_m, min_length_m or radius)", source=source)
    return out


def _walk_clearance(truth: GridMap, a: np.ndarray, b: np.ndarray, radius: float) -> float:
    """The segment a-b's clearance from the true obstacles and the map edge, up to radius + a cell:
    the :func:`~soadwa_cli.grids.geometry.polyline_clearance` of its pieces (each
    :data:`CLEARANCE_PIECE_M` long at most), compiled unless ``SOADWA_REFERENCE=1``, the same float."""
    length = float(np.hypot(*(b - a)))
    pieces = max(1, int(np.ceil(length / CLEARANCE_PIECE_M)))
    ends = a + np.linspace(0.0, 1.0, pieces + 1)[:, None] * (b - a)
    return polyline_clearance(truth, ends, radius + truth.resolution)


class _WalkCheck:
    """:func:`_walk_clearance` for the many draws of :func:`random_walkers` on one map: the same
    pieces and the same float, with the map's arrays for the kernel and each piece count's
    ``np.linspace`` made once."""

    def __init__(self, truth: GridMap, radius: float):
        from soadwa_cli.accel import numba_available

        self.truth, self.reach, self.radius = truth, float(radius + truth.resolution), float(radius)
        self.compiled = numba_available()
        self.raw = (np.ascontiguousarray(truth.occupancy).ravel(), truth.width, truth.height, float(truth.resolution),
                    float(truth.origin[0]), float(truth.origin[1]), np.array(truth.bounds, dtype=float))
        self.fractions: dict[int, np.ndarray] = {}

    def _fractions(self, ax: float, ay: float, bx: float, by: float) -> np.ndarray:
        """The pieces' ends as fractions of the walk (pieces + 1,): ``np.linspace``'s, made once."""
        length = float(np.hypot(bx - ax, by - ay))
        pieces = max(1, int(np.ceil(length / CLEARANCE_PIECE_M)))
        if pieces not in self.fractions:
            self.fractions[pieces] = np.linspace(0.0, 1.0, pieces + 1)
        return self.fractions[pieces]

    def clearance(self, a: np.ndarray, b: np.ndarray) -> float:
        ends = a + self._fractions(float(a[0]), float(a[1]), float(b[0]), float(b[1]))[:, None] * (b - a)
        if not self.compiled:
            return polyline_clearance(self.truth, ends, self.reach)
        from soadwa_cli.grids import geometry_kernel

        return float(geometry_kernel.segments_clearance(*self.raw, np.ascontiguousarray(ends[:-1]),
                                                        np.ascontiguousarray(ends[1:]), float(self.reach)).min())

    def clear(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """``clearance(a, b) >= radius``, the walk's test: compiled, each piece searched only until a
        square closer than the radius is found (most drawn walks cross a wall: their search stops
        there), the same decision."""
        if not self.compiled:
            return self.clearance(np.array((ax, ay)), np.array((bx, by))) >= self.radius
        from soadwa_cli.grids import geometry_kernel

        return bool(geometry_kernel.walk_clear(*self.raw, ax, ay, bx, by, self._fractions(ax, ay, bx, by), self.reach,
                                               self.radius))


def _sync_offset(pc, speed: float, path: np.ndarray, sync_speed: float) -> float:
    """Walk offset that puts the pedestrian at the middle of its way (by length) when the robot
    passes nearby."""
    if pc.waypoints is None:  # a segment: its midpoint
        mid = (np.asarray(pc.a) + np.asarray(pc.b)) / 2
        half = np.hypot(*(np.asarray(pc.b) - np.asarray(pc.a))) / 2
    else:
        pts = np.asarray(pc.points, dtype=float)
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        half = arc[-1] / 2
        mid = np.array([np.interp(half, arc, pts[:, 0]), np.interp(half, arc, pts[:, 1])])
    if len(path) < 2 or speed <= 0:
        return 0.0
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    meet = arc[int(np.argmin(np.hypot(*(path - mid).T)))] / sync_speed
    return half / speed - meet
