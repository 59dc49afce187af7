"""Planner plugins: outside global and local planners that run through the same protocol.

A plugin is a Python object that soadwa loads by reference, from an algorithm of a config::

    algorithms:
      - soa_dwa
      - {name: theta_star, global_planner_plugin: "mypkg.theta:ThetaStar"}          # global only
      - {name: pursuit, base: soa_dwa, local_planner_plugin: pure_pursuit,           # an entry point
         local_planner_options: {lookahead_m: 1.5}}

A reference is ``module:attribute`` (an importable module), ``path/to/file.py:attribute`` (a
file, relative to the config's folder), the name of one of soadwa's own planners (nav2's
``dwb``, ``mppi``, ``rpp``, ``navfn``, ``theta_star``:
:data:`~soadwa_cli.experiments.builtin_plugins.BUILTIN_PLUGINS`), or the name of an entry point
of the group :data:`ENTRY_POINT_GROUP` (``soadwa.planners``) that an installed package declares.
The attribute is called with the algorithm's ``*_planner_options`` as keyword arguments, once for
every global plan and once for every episode, so a plugin may keep state without it leaking
between trials; it must return an object with a ``plan`` method (a class is the usual
attribute; an object that is not callable and has ``plan`` is used as it is, without options).
An option the attribute's signature has no keyword for is refused when the config is loaded. A
local planner whose attribute takes a ``seed`` keyword gets, every episode, a seed made from the
trial's seed and the algorithm's name (:func:`~soadwa_cli.experiments.builtin_plugins.plugin_seed`),
so a seeded planner's trial is reproducible.

Global planner (:class:`GlobalPlanner`): ``plan(grid, start, goal, robot)`` gets the known map
(:class:`~soadwa_cli.grids.grid.GridMap`), the start and goal cells (x, y) and the robot
(:class:`~soadwa_cli.robot.RobotConfig`) and returns a :class:`GlobalPlanResult`: a status
(``"found"``, or a short word of the plugin's for why not, such as ``"no_path"``), a path in
metres from the start cell's centre to the goal cell's centre, and optionally key points (the
local goals of ``guidance: key_points``; default: the path), and a work count ``expanded``. Any
object with these attributes will do: a plugin need not import :class:`GlobalPlanResult`. Its
CPU time is the global planning time. Alone (no guidance) its path is the algorithm's result and
is measured like a built-in global planner's; with ``guidance: key_points`` the DWA (or a local
plugin) follows it.

Local planner (:class:`LocalPlanner`): ``plan(observation)`` gets a :class:`LocalObservation`
every control period (``dwa.dt``) and returns ``(v, omega)``. It sees what the built-in DWA
sees and nothing more: the pose and velocity, the planner's distance field and known map (the
given map plus the cells the sensor has revealed), the pedestrians in sensor range, the local
goal and the previous waypoint from the algorithm's guidance, the final goal and the global
path. Its CPU time (``time.thread_time`` of the calling thread) is the local planning time.

What soadwa enforces:

* **Limits.** The command is clipped to the robot's velocity window of that step, Vs ∩ Vd
  (the speed and yaw-rate limits, and what the accelerations allow from the current velocity:
  the window the DWA samples from). A plugin cannot drive faster or turn harder than the robot.
* **The same episode.** The simulator, its exact collision checks, the sensor, the stuck rule,
  the metrics, the statistics and the report are the built-ins'; only the planner differs.
* **A path in an obstacle** (a segment that touches an occupied cell or leaves the map) is a
  failed plan with status ``path_in_obstacle``: a result, like ``no_path``.
* **Errors are bugs, not results.** A plugin that cannot be imported, is not callable, lacks
  ``plan`` or has the wrong kind of ``plan`` is refused when the config is loaded (one line,
  exit status 2, nothing run). One that raises, or returns the wrong shape (a path that is not
  an (N, 2) array of finite numbers from start to goal, a status that is not a string, a
  command that is not two finite numbers) stops the run with one line that names the plugin,
  the algorithm, the scenario and the trial (exit status 2): such a trial is not counted as a
  planner failure in the statistics. The run's checkpoint is discarded, since trials run with
  the faulty plugin should not be resumed.
* **Provenance.** The manifest records each plugin's target and a SHA-256 of its source files,
  which is also part of the checkpoint's fingerprint: ``--resume`` after the plugin changed is
  refused.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import json
import sys
import time
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Literal, Mapping, Protocol, runtime_checkable

import numpy as np

from soadwa_cli.errors import InputError, short
from soadwa_cli.experiments.builtin_plugins import (PluginOptionError, accepts_seed, builtin_target, check_options,
                                                    plugin_seed)
from soadwa_cli.grids.grid import Cell, GridMap
from soadwa_cli.robot import RobotConfig

ENTRY_POINT_GROUP = "soadwa.planners"
Kind = Literal["global", "local"]
MAX_PLUGIN_FILES = 2000  # source files hashed for the provenance of one plugin package


class PluginError(InputError):
    """A plugin that cannot be loaded or that broke its protocol (the CLI exits with status 2)."""


def _cut(text: str, limit: int = 160) -> str:
    """An exception's message on one line, at most `limit` characters."""
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[:limit - 3] + "..."


# ----------------------------------------------------------------------------- the protocols


@dataclass(frozen=True)
class GlobalPlanResult:
    """What a global planner plugin returns.

    ``status`` is ``"found"`` or a short word saying why not (``"no_path"``, ``"timeout"``, ...);
    ``path`` is (N, 2) metres, from the start cell's centre to the goal cell's centre (within one
    cell), N >= 2; ``key_points`` (K, 2), K >= 2, are the local goals for ``guidance:
    key_points`` (default: the path); ``expanded`` is an optional work count (``astar_expanded``).
    """

    status: str
    path: Any = field(default_factory=lambda: np.empty((0, 2)))
    key_points: Any = None
    expanded: int = 0

    @property
    def found(self) -> bool:
        return self.status == "found"


@runtime_checkable
class GlobalPlanner(Protocol):
    """A global planner plugin: the known map, start and goal cells and the robot in, a result out."""

    def plan(self, grid: GridMap, start: Cell, goal: Cell, robot: RobotConfig) -> GlobalPlanResult:
        ...


@dataclass
class LocalObservation:
    """What a local planner plugin sees at one control step (the same as the built-in DWA).

    * ``time_s``: simulated time; ``dt``: the control period (``dwa.dt``);
    * ``pose``: (3,) x, y (m), theta (rad); ``velocity``: (2,) v (m/s), omega (rad/s), the last
      command after clipping;
    * ``robot``: the :class:`~soadwa_cli.robot.RobotConfig` (radius and limits);
    * ``static_clearance(x, y)``: the planner's distance field, metres from the points (arrays)
      to the nearest known or revealed obstacle or the map border (0 inside one; capped at 5 m);
    * ``grid``: the known map's geometry (resolution, origin, size; its ``occupancy`` is the map
      as given); ``known_occupancy``: bool [y, x], the given map plus the cells the sensor has
      revealed so far (worked out from the distance field on first access in a step);
    * ``pedestrian_pos`` (P, 2), ``pedestrian_vel`` (P, 2), ``pedestrian_radius`` (P,): the
      pedestrians in sensor range now;
    * ``local_goal`` (2,) and ``previous_waypoint`` (2,): the guidance's current local goal and the
      waypoint before it (the segment of the path terms); ``goal`` (2,): the final goal;
    * ``global_path``: (N, 2) metres, or None (``guidance: goal``).
    """

    time_s: float
    dt: float
    pose: np.ndarray
    velocity: np.ndarray
    robot: RobotConfig
    static_clearance: Callable[[np.ndarray, np.ndarray], np.ndarray]
    grid: GridMap
    pedestrian_pos: np.ndarray
    pedestrian_vel: np.ndarray
    pedestrian_radius: np.ndarray
    local_goal: np.ndarray
    previous_waypoint: np.ndarray
    goal: np.ndarray
    global_path: np.ndarray | None

    @cached_property
    def known_occupancy(self) -> np.ndarray:
        g = self.grid
        xs = g.origin[0] + np.arange(g.width) * g.resolution
        ys = g.origin[1] + np.arange(g.height) * g.resolution
        cx, cy = np.meshgrid(xs.astype(np.float32), ys.astype(np.float32))
        # an occupied cell's centre has clearance 0; a free one at least half a cell
        return np.asarray(self.static_clearance(cx, cy)) < g.resolution / 4


@runtime_checkable
class LocalPlanner(Protocol):
    """A local planner plugin: an observation in, a command (v, omega) out."""

    def plan(self, observation: LocalObservation) -> tuple[float, float]:
        ...


# ----------------------------------------------------------------------------- references


@dataclass(frozen=True)
class PluginRef:
    """A resolved plugin reference with its options (hashable: a cache key of the runner)."""

    target: str  # "module:attribute" or "/absolute/file.py:attribute"
    options_json: str = "{}"
    kind: Kind = "global"
    algorithm: str = field(default="", compare=False)

    @classmethod
    def make(cls, target: str, options: Mapping[str, Any], kind: Kind, algorithm: str = "") -> "PluginRef":
        target = builtin_target(target) or target  # a built-in's name, as the registry writes it
        return cls(target, json.dumps(_plain(options), sort_keys=True), kind, algorithm)

    @property
    def options(self) -> dict:
        return json.loads(self.options_json)

    def label(self) -> str:
        who = f" of algorithm {self.algorithm!r}" if self.algorithm else ""
        return f"{self.kind} planner plugin {self.target!r}{who}"

    def create(self, seed: int | None = None):
        """A fresh planner object (import, check the options, call with them and with `seed` if it
        takes a ``seed`` keyword, check its kind)."""
        obj = load_target(self.target, self.label())
        check_options(obj, self.options, self.label())
        planner = instantiate(obj, self.options, self.label(), seed)
        check_kind(planner, self.kind, self.label())
        return planner


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def installed_plugins() -> dict[str, str]:
    """The plugins a reference can name: the entry points of the group ``soadwa.planners``, name
    -> ``module:attribute``, with soadwa's own planners in place of any other of their names."""
    from importlib.metadata import entry_points

    from soadwa_cli.experiments.builtin_plugins import BUILTIN_PLUGINS

    out: dict[str, str] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        out.setdefault(ep.name, ep.value)
    out.update(BUILTIN_PLUGINS)
    return dict(sorted(out.items()))


def _is_file_target(module: str) -> bool:
    return module.endswith(".py") or "/" in module or "\\" in module


def resolve_target(ref: str, base_dir: str | Path = ".") -> str:
    """A reference as written -> the target soadwa imports (raises PluginError naming it)."""
    ref = ref.strip()
    if ":" not in ref and builtin_target(ref) is not None:
        ref = builtin_target(ref)
    if ":" not in ref:
        plugins = installed_plugins()
        if ref not in plugins:
            have = ", ".join(plugins) or "none installed"
            raise PluginError(f"no plugin named {short(ref)} in the entry-point group {ENTRY_POINT_GROUP} ({have}); "
                              "give an entry-point name or module:attribute")
        ref = plugins[ref]
    module, _, attribute = ref.rpartition(":")
    if not module or not attribute:
        raise PluginError(f"plugin {short(ref)}: expected module:attribute")
    if _is_file_target(module):
        path = Path(module)
        if not path.is_absolute():
            path = Path(base_dir) / path
        if not path.is_file():
            raise PluginError(f"plugin {short(ref)}: no such file {path}")
        module = str(path.resolve())
    return f"{module}:{attribute}"


def _import(module: str):
    if _is_file_target(module):
        name = "soadwa_plugin_" + hashlib.sha1(module.encode()).hexdigest()[:16]
        if name in sys.modules:
            return sys.modules[name]
        spec = importlib.util.spec_from_file_location(name, module)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot load {module}")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            sys.modules.pop(name, None)
            raise
        return mod
    return importlib.import_module(module)


def load_target(target: str, label: str):
    """Import `target` ("module:attribute", dotted attributes allowed) and return the attribute."""
    module, _, attribute = target.rpartition(":")
    try:
        obj = _import(module)
    except (Exception, SystemExit) as exc:
        raise PluginError(f"{label}: cannot import {short(module, 80)} ({type(exc).__name__}: "
                          f"{_cut(exc, 120)})") from None
    for part in attribute.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise PluginError(f"{label}: {short(module, 80)} has no attribute {part!r}") from None
    return obj


def instantiate(obj, options: Mapping[str, Any], label: str, seed: int | None = None):
    """The planner object: ``obj(**options)`` for a class or factory (with ``seed=seed`` too when
    `seed` is given and it takes a ``seed`` keyword), `obj` itself for a ready object."""
    if callable(obj) and not hasattr(obj, "plan") or inspect.isclass(obj):
        kwargs = dict(options)
        if seed is not None and accepts_seed(obj):
            kwargs["seed"] = int(seed)
        try:
            planner = obj(**kwargs)
        except Exception as exc:
            raise PluginError(f"{label}: creating it with options {short(dict(options), 80)} raised "
                              f"{type(exc).__name__}: {_cut(exc, 120)}") from None
    elif hasattr(obj, "plan"):
        if options:
            raise PluginError(f"{label}: is an object, not a class or factory, so it takes no options")
        planner = obj
    else:
        raise PluginError(f"{label}: is {short(obj, 60)}, not a class, a factory or an object with a plan method")
    if not callable(getattr(planner, "plan", None)):
        raise PluginError(f"{label}: the object it made ({type(planner).__name__}) has no plan method")
    return planner


_KIND_ARGS = {"global": ("grid", "start", "goal", "robot"), "local": ("observation",)}


def check_kind(planner, kind: Kind, label: str) -> None:
    """Refuse a planner whose plan() cannot take the arguments of its kind."""
    try:
        sig = inspect.signature(planner.plan)
    except (TypeError, ValueError):
        return  # a builtin or C function: it will be tried
    args = _KIND_ARGS[kind]
    try:
        sig.bind(*args)
    except TypeError:
        other = "local" if kind == "global" else "global"
        hint = ""
        try:
            sig.bind(*_KIND_ARGS[other])
            hint = f"; it looks like a {other} planner"
        except TypeError:
            pass
        raise PluginError(f"{label}: plan{sig} cannot take ({', '.join(args)}){hint}") from None


def resolve_config_plugins(cfg):
    """`cfg` with the plugin references of its algorithms resolved (entry points to their
    targets, files to absolute paths) and each plugin loaded once to check it (PluginError,
    naming the file and ``algorithms[i].<key>``, when it cannot be)."""
    specs = []
    for i, name in enumerate(cfg.algorithms):
        spec = cfg.algorithm(name)
        changes = {}
        for kind in ("global", "local"):
            key = f"{kind}_planner_plugin"
            ref = getattr(spec, key)
            if ref is None:
                continue
            where = f"key 'algorithms[{i}].{key}'"
            try:
                target = resolve_target(ref, cfg.base_dir)
                PluginRef.make(target, getattr(spec, f"{kind}_planner_options"), kind, name).create()
            except PluginOptionError as exc:
                raise PluginError(f"key 'algorithms[{i}].{kind}_planner_options.{exc.key[:40]}': {exc}",
                                  source=cfg.source) from None
            except InputError as exc:
                raise PluginError(f"{where}: {exc}", source=cfg.source) from None
            changes[key] = target
        specs.append(replace(spec, **changes) if changes else spec)
    return replace(cfg, algorithm_specs=tuple(specs))


def _source_files(module) -> tuple[str, list[Path]]:
    """(what was hashed, the source files of a plugin's top-level package or its module file). One
    of soadwa's own planners is soadwa's code, like the DWA: its module and the files beside it
    named after it (``mppi.py``, ``mppi_kernel.py``, ...), not the whole package, so that a change
    elsewhere in soadwa does not refuse a ``--resume``."""
    file = getattr(module, "__file__", None)
    if module.__name__.startswith("soadwa_cli.") and file:
        path = Path(file)
        return str(path), sorted(path.parent.glob(f"{path.stem}*.py"))
    top = sys.modules.get(module.__name__.split(".")[0], module) if not module.__name__.startswith(
        "soadwa_plugin_") else module
    paths = list(getattr(top, "__path__", []) or [])
    if paths:
        files = sorted(p for root in paths for p in Path(root).rglob("*.py"))[:MAX_PLUGIN_FILES]
        return str(paths[0]), files
    return str(file), ([Path(file)] if file else [])


def plugin_provenance(cfg) -> dict[str, dict]:
    """For every plugin target of `cfg`: its source files' SHA-256 and version, if it has one."""
    out: dict[str, dict] = {}
    for name in cfg.algorithms:
        spec = cfg.algorithm(name)
        for target in (spec.global_planner_plugin, spec.local_planner_plugin):
            target = target if target is None else builtin_target(target) or target
            if target is None or target in out:
                continue
            module, _, _ = target.rpartition(":")
            try:
                mod = _import(module)
            except (Exception, SystemExit):
                out[target] = {"sha256": None}
                continue
            where, files = _source_files(mod)
            digest = hashlib.sha256()
            for path in files:
                digest.update(path.name.encode())
                try:
                    digest.update(path.read_bytes())
                except OSError:
                    digest.update(b"<unreadable>")
            top = sys.modules.get(mod.__name__.split(".")[0], mod)
            out[target] = {"source": where, "files": len(files), "sha256": digest.hexdigest(),
                           "version": getattr(top, "__version__", None)}
    return out


# ----------------------------------------------------------------------------- running them


def _points(value, what: str, label: str, where: str, min_rows: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise PluginError(f"{label}: {what} is {short(value, 60)}, not an (N, 2) array of numbers ({where})") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < min_rows:
        raise PluginError(f"{label}: {what} has shape {arr.shape}, expected (N, 2) with N >= {min_rows} ({where})")
    if not np.isfinite(arr).all():
        raise PluginError(f"{label}: {what} holds NaN or infinite values ({where})")
    return arr


def plan_with_plugin(ref: PluginRef, grid: GridMap, start: Cell, goal: Cell, robot: RobotConfig, where: str):
    """Run a global planner plugin once; its result as a :class:`GlobalPlan` (PluginError on a
    broken protocol)."""
    from soadwa_cli.global_planning import GlobalPlan
    from soadwa_cli.grids.geometry import segments_clearance

    label = ref.label()
    planner = ref.create()
    t0 = time.thread_time()
    try:
        result = planner.plan(grid, tuple(start), tuple(goal), robot)
    except Exception as exc:
        raise PluginError(f"{label}: plan() raised {type(exc).__name__}: {_cut(exc)} ({where})") from None
    elapsed = time.thread_time() - t0
    status = getattr(result, "status", None)
    if not isinstance(status, str) or not status or len(status) > 60 or not status.isprintable():
        raise PluginError(f"{label}: plan() must return a result with a status (a short string) and a path, "
                          f"got {short(result, 60)} ({where})")
    empty = np.empty((0, 2))
    expanded = getattr(result, "expanded", 0)
    expanded = int(expanded) if isinstance(expanded, (int, np.integer)) and not isinstance(expanded, bool) else 0
    method = f"plugin:{ref.target}"
    if status != "found":
        return GlobalPlan(method, status, empty, 0, (), empty, empty, expanded, elapsed, float("inf"))
    path = _points(getattr(result, "path", None), "the path", label, where, 2)
    for name, cell, point in (("start", start, path[0]), ("goal", goal, path[-1])):
        centre = np.asarray(grid.cell_to_world(cell))
        if np.hypot(*(point - centre)) > grid.resolution + 1e-9:
            raise PluginError(f"{label}: the path {'starts' if name == 'start' else 'ends'} at "
                              f"({point[0]:.3f}, {point[1]:.3f}), more than one cell from the {name} cell's centre "
                              f"({centre[0]:.3f}, {centre[1]:.3f}) ({where})")
    raw_keys = getattr(result, "key_points", None)
    keys = path if raw_keys is None else _points(raw_keys, "key_points", label, where, 2)
    gaps = segments_clearance(grid, path[:-1], path[1:], reach=grid.resolution)
    if len(gaps) and float(gaps.min()) <= 1e-9:
        return GlobalPlan(method, "path_in_obstacle", path, len(path), (), keys, empty, expanded, elapsed,
                          float("inf"))
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    return GlobalPlan(method, "found", path, len(path), (), keys, empty, expanded, elapsed, length)


class PluginLocalPlanner:
    """Looks like a :class:`~soadwa_cli.local_planning.dwa.DWAPlanner` to the episode: builds the
    observation, calls the plugin, checks and clips its command."""

    def __init__(self, ref: PluginRef, robot: RobotConfig, config, grid: GridMap, goal: np.ndarray,
                 global_path: np.ndarray | None, where: str, trial_seed: int | None = None):
        self.ref = ref
        self.robot = robot
        self.config = config  # the DWAConfig: its dt is the control period
        self.grid = grid
        self.goal = np.asarray(goal, float)
        self.global_path = None if global_path is None else np.asarray(global_path, float)
        self.where = where
        # the plugin's own stream: from the trial's seed and the algorithm's name (builtin_plugins)
        self.seed = None if trial_seed is None else plugin_seed(trial_seed, ref.algorithm)
        self.plugin = ref.create(self.seed)
        self.steps = 0

    def plan(self, state, obstacles, local_goal, segment_start):
        from soadwa_cli.local_planning.dwa import Decision, window

        dt = self.config.dt
        obs = LocalObservation(
            time_s=self.steps * dt, dt=dt, pose=np.array([state.x, state.y, state.theta]),
            velocity=np.array([state.v, state.omega]), robot=self.robot,
            static_clearance=obstacles.static_clearance, grid=self.grid,
            pedestrian_pos=obstacles.pedestrian_pos, pedestrian_vel=obstacles.pedestrian_vel,
            pedestrian_radius=obstacles.pedestrian_radius, local_goal=np.asarray(local_goal, float),
            previous_waypoint=np.asarray(segment_start, float), goal=self.goal, global_path=self.global_path)
        at = f"{self.where}, t = {self.steps * dt:.1f} s"
        self.steps += 1
        try:
            out = self.plugin.plan(obs)
        except Exception as exc:
            raise PluginError(f"{self.ref.label()}: plan() raised {type(exc).__name__}: {_cut(exc)} "
                              f"({at})") from None
        try:
            cmd = np.asarray(out, dtype=float)
        except (TypeError, ValueError):
            cmd = None
        if cmd is None or cmd.shape != (2,) or not np.isfinite(cmd).all():
            raise PluginError(f"{self.ref.label()}: plan() must return (v, omega), two finite numbers; got "
                              f"{short(out, 60)} ({at})")
        v_lo, v_hi, w_lo, w_hi = window(self.robot, state.v, state.omega, dt)
        v = min(max(float(cmd[0]), v_lo), v_hi)
        omega = min(max(float(cmd[1]), w_lo), w_hi)
        return Decision(v, omega, False, 0)


def make_local_planner(cfg, spec, dwa, grid: GridMap, goal: np.ndarray, global_path, where: str,
                       trial_seed: int | None = None):
    """The local planner of `spec`: the built-in DWA, or its plugin behind the adapter (seeded from
    `trial_seed`, the trial's ``seed`` column, when the plugin takes a seed)."""
    from soadwa_cli.local_planning.dwa import DWAPlanner

    if spec.local_planner_plugin is None:
        return DWAPlanner(cfg.robot, dwa, spec.terms)
    ref = PluginRef.make(spec.local_planner_plugin, spec.local_planner_options, "local", spec.name)
    return PluginLocalPlanner(ref, cfg.robot, dwa, grid, goal, global_path, where, trial_seed)
