"""The library API behind the CLI: each function does one user-level job and returns data."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from soadwa_cli.errors import InputError, short
from soadwa_cli.experiments.resources import resolve_path

# The rest of the library is imported by the functions that need it, so that the light commands
# (configs, algorithms, maps info) load neither pandas, scipy, matplotlib nor numba.
if TYPE_CHECKING:
    from concurrent.futures import Executor

    from soadwa_cli.experiments.config import ExperimentConfig
    from soadwa_cli.experiments.runner import ExperimentRun
    from soadwa_cli.metrics import MetricThresholds

ABLATIONS = {"astar": "table3_ablation_astar", "dwa": "table4_ablation_dwa"}


def default_out_dir(cfg: ExperimentConfig) -> Path:
    return Path("results") / cfg.name


def run_config(config: str | Path | ExperimentConfig, trials: int | None = None, seed: int | None = None,
               workers: int | None = None, out: str | Path | None = None, executor: Executor | None = None,
               progress: Callable[[int, int], None] | None = None, command: str = "run", *, force: bool = False,
               resume: bool = False, notify: Callable[[str], None] | None = None,
               argv: list[str] | None = None, sets: Sequence[str] = ()) -> tuple[ExperimentRun, Path]:
    """Load (if needed), run and write one experiment; returns the run and its results folder.

    The target folder is checked and locked before any trial runs (see :mod:`soadwa_cli.outputs`):
    one holding finished results is refused unless `force` (which also replaces a results folder
    holding files soadwa did not write, keeping them) or `resume` of an interrupted run to it.
    Finished trials go to a checkpoint in the staging folder as they complete; with `resume`, an
    interrupted run to the same folder continues from there (the config, trials and seed must be
    the same). An interrupt raises :class:`~soadwa_cli.errors.Interrupted`. `notify` receives
    one-line notes (a discarded checkpoint, a fresh start on --resume); `argv` is the command
    line recorded in the manifest (default: ``sys.argv``). `sets` are ``KEY=VALUE`` changes of
    the config (``--set``), validated like its keys and recorded in the manifest.
    """
    from soadwa_cli.experiments.config import ExperimentConfig, load_config

    if isinstance(config, ExperimentConfig) and sets:
        raise InputError("--set: needs a config file or name, not a loaded config")
    cfg = config if isinstance(config, ExperimentConfig) else load_config(config, overrides=sets)
    cfg = cfg.with_overrides(trials=trials, base_seed=seed)
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    out_dir = Path(out) if out is not None else default_out_dir(cfg)
    say = notify or (lambda message: None)
    from soadwa_cli.experiments.config import skipped_note

    if skipped_note(cfg):  # unavailable_models: skip left scenarios out
        say(skipped_note(cfg))
    # imported once the config is known to be good: a bad one is refused without loading the
    # statistics and reporting stack (about a second)
    from soadwa_cli.analysis.runs import run_into
    from soadwa_cli.outputs import ResultsFolder

    with ResultsFolder(out_dir, force=force, resume=resume, notify=say) as rf:
        if resume and not rf.resumed:
            say(f"note: no interrupted run to resume in {out_dir}; starting from the beginning")
        run = run_into(rf, cfg, command, executor=executor, workers=workers, progress=progress, argv=argv)
        rf.commit()
    return run, out_dir


def parse_cell(text: str, option: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option}: expected X,Y (two whole numbers), got {short(text)}") from None
    return (x, y)


def parse_point(text: str, option: str) -> tuple[float, float]:
    """X,Y as two finite numbers (metres, for ``--frame map``)."""
    import math

    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option}: expected X,Y (two numbers, metres), got {short(text)}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{option}: expected X,Y (two finite numbers, metres), got {short(text)}")
    return (x, y)


def parse_endpoint(text: str, option: str, frame: str = "cells") -> tuple:
    """--start / --goal: cells X,Y, or with ``frame="map"`` metres X,Y in the map's frame."""
    from soadwa_cli.experiments.config import FRAMES
    from soadwa_cli.experiments.single import check_option

    check_option(frame, "--frame", FRAMES)
    return parse_point(text, option) if frame == "map" else parse_cell(text, option)


def endpoints_json(origin, resolution: float, start, goal) -> dict:
    """``start_cell``, ``start_m``, ``goal_cell``, ``goal_m``: each end as its cell and as that
    cell's centre in metres in the map's frame (`origin`: cell (0, 0)'s centre; as
    GridMap.cell_to_world)."""
    out = {}
    for label, cell in (("start", start), ("goal", goal)):
        x, y = float(origin[0]) + cell[0] * resolution, float(origin[1]) + cell[1] * resolution
        out[f"{label}_cell"] = [int(cell[0]), int(cell[1])]
        out[f"{label}_m"] = [round(x, 6), round(y, 6)]
    return out


def check_number(value: float, option: str, low: float, high: float, low_open: bool = False) -> float:
    """A finite number in [low, high] (or (low, high] with `low_open`), else InputError."""
    import math

    ok = isinstance(value, (int, float)) and math.isfinite(value) and value <= high and (
        value > low if low_open else value >= low)
    if not ok:
        span = f"{'(' if low_open else '['}{low:g}, {high:g}]"
        raise InputError(f"{option}: must be a finite number in {span}, got {short(value)}")
    return float(value)


def plan_once(map_file: str, start: tuple[float, float], goal: tuple[float, float],
              algorithm: str = "improved_astar", connectivity: int | None = None, robot_radius: float | None = None,
              resolution: float | None = None, thresholds: MetricThresholds | None = None, *,
              config: str | Path | None = None, sets: Sequence[str] = (), pruning: str | None = None,
              smoothing: str | None = None, profile: str | None = None, unknown_as: str | None = None,
              threshold: float | None = None, plot: str | Path | None = None, frame: str = "cells") -> dict:
    """Plan one global path and return it with its metrics (the `soadwa plan` JSON).

    `start` and `goal` are cells, or with ``frame="map"`` metres in the map's frame (the cell each
    point falls in is used; a point off the map is an InputError). The JSON gives both frames:
    ``start`` / ``goal`` (cells, as ``start_cell`` / ``goal_cell``), ``start_m`` / ``goal_m``
    (those cells' centres), ``path`` in metres and ``path_cells`` in cell units.

    The settings come from the defaults, then the sections of `config` (a config file), then the
    `sets` (``KEY=VALUE``), then the named arguments (see :mod:`soadwa_cli.experiments.single`).
    With `plot`, the map, the path, its key points and control points are drawn into that PNG.
    A goal the planner cannot reach is a result (``status`` other than "found"), not an error;
    start or goal outside the map, inside an obstacle, or equal, are errors (InputError).
    """
    import numpy as np

    from soadwa_cli.experiments.config import algorithm_settings, check_endpoints
    from soadwa_cli.experiments.registry import get_algorithm
    from soadwa_cli.experiments.single import single_run_config
    from soadwa_cli.global_planning import plan_global
    from soadwa_cli.memory import check_map_memory
    from soadwa_cli.metrics import measure_path

    spec = _single_options(algorithm, "plan", resolution, robot_radius, connectivity, pruning, smoothing, profile,
                           unknown_as, threshold, plot)
    if spec.closed_loop:
        raise InputError(f"--algorithm: {algorithm!r} is a closed-loop algorithm; use 'soadwa simulate --map' for it")
    path = _map_path(map_file)
    cfg = single_run_config(path, start, goal, algorithm, config=config, sets=sets, name="plan",
                            resolution=resolution, unknown_as=unknown_as, threshold=threshold,
                            robot_radius=robot_radius, connectivity=connectivity, pruning=pruning,
                            smoothing=smoothing, profile=profile, frame=frame)
    sc = cfg.scenarios[0]
    grid = _load_single_map(path, sc)
    gp, _ = algorithm_settings(cfg, get_algorithm(algorithm))
    check_map_memory(grid.width, grid.height, where="--map", source=str(path), resolution=grid.resolution,
                     pruning=spec.global_method != "astar")
    check_endpoints(grid, sc.start, sc.goal, cfg.robot.radius_m, str(path), "plan", require_reachable=False)
    thresholds = cfg.metrics if thresholds is None else thresholds
    from soadwa_cli.warmup import PLANNING_GROUPS, load_kernels

    load_kernels(PLANNING_GROUPS)  # so that planning_time_s does not include loading them
    plan = plan_global(grid, sc.start, sc.goal, spec.global_method, gp.connectivity, cfg.robot.radius_m,
                       gp.safety_margin_m, gp.spline_step, prefer_straight=gp.tie_break == "straight",
                       pruning=gp.pruning, smoothing=gp.smoothing, min_turning_radius=cfg.metrics.min_turning_radius_m)
    cells_of = (plan.path - np.asarray(grid.origin)) / grid.resolution if len(plan.path) else plan.path
    out = {"status": plan.status, "algorithm": algorithm, "map": str(path), "frame": frame, "start": list(sc.start),
           "goal": list(sc.goal), **endpoints_json(grid.origin, grid.resolution, sc.start, sc.goal),
           "path": plan.path.round(6).tolist(), "path_cells": np.asarray(cells_of).round(6).tolist(),
           "key_points": plan.key_points.round(6).tolist(),
           "metrics": None, "expanded": plan.expanded, "planning_time_s": plan.time_s,
           "metric_thresholds": thresholds.as_dict(),
           "settings": {"robot_radius_m": cfg.robot.radius_m, "connectivity": gp.connectivity, "pruning": gp.pruning,
                        "smoothing": gp.smoothing, "profile": cfg.profile, "resolution_m": grid.resolution,
                        "origin": list(grid.origin), "config": None if config is None else str(cfg.source),
                        "sets": list(sets)}}
    if plan.found:
        from soadwa_cli.grids.geometry import polyline_clearance

        out["metrics"] = measure_path(plan.path, plan.output_points, thresholds).as_dict()
        # the exact distance from the path to the nearest occupied square or the map's edge (capped
        # at 3 m), and the robot disc's gap: the margin the plan really keeps
        clearance = polyline_clearance(grid, plan.path, reach=3.0)
        out["metrics"]["path_clearance_m"] = clearance
        out["metrics"]["min_gap_m"] = clearance - cfg.robot.radius_m
    if plot is not None:
        from soadwa_cli.analysis.plots import plan_figure

        out["plot"] = str(plan_figure(plot, grid, plan, algorithm, sc.start, sc.goal, out["metrics"],
                                      robot_radius=cfg.robot.radius_m))
    return out


def _load_single_map(path: Path, sc):
    """The map of a single run's scenario, its errors naming only the map file."""
    from soadwa_cli.grids.formats import load_map

    try:
        return load_map(path, resolution=sc.map.resolution, unknown_as=sc.map.unknown_as, threshold=sc.map.threshold)
    except MemoryError:
        raise InputError("not enough memory to read the map", source=str(path)) from None


def _map_path(map_file: str | Path) -> Path:
    from soadwa_cli.grids.formats import MAP_SUFFIXES

    from soadwa_cli.grids.formats.barn import is_barn_path

    path = resolve_path(map_file, "maps", MAP_SUFFIXES)
    if not (path.is_file() or is_barn_path(path)):
        raise InputError("is a folder, not a map file" if path.is_dir() else "map file not found", source=str(path))
    return path


def _single_options(algorithm: str, command: str, resolution, robot_radius, connectivity, pruning, smoothing,
                    profile, unknown_as, threshold, plot, cfg: ExperimentConfig | None = None):
    """Check the named options of plan / simulate; returns the algorithm's entry (one of `cfg`'s
    own definitions, or a built-in)."""
    from soadwa_cli.experiments.registry import ALGORITHMS, get_algorithm
    from soadwa_cli.experiments.single import check_option

    try:
        spec = get_algorithm(algorithm, cfg)
    except InputError as exc:
        own = [n for n in (cfg.algorithms if cfg is not None else []) if n not in ALGORITHMS]
        raise InputError(f"--algorithm: {exc}" + (f"; defined in the config: {', '.join(own)}" if own else "")) from None
    if resolution is not None:
        check_number(resolution, "--resolution", 0.0, 100.0, low_open=True)
    if robot_radius is not None:
        check_number(robot_radius, "--robot-radius", 0.0, 10.0)
    if threshold is not None:
        check_number(threshold, "--threshold", 0.0, 1.0)
    check_option(connectivity, "--connectivity", (4, 8))
    check_option(pruning, "--pruning", ("two_pass", "turning_reconnect", "shortest"))
    check_option(smoothing, "--smoothing", ("bspline", "curvature"))
    check_option(profile, "--profile", ("article", "soadwa"))
    check_option(unknown_as, "--unknown-as", ("occupied", "free"))
    if plot is not None and Path(plot).suffix.lower() != ".png":
        raise InputError(f"--plot: expected a .png file name, got {short(str(plot))}")
    return spec


def simulate_once(config: str | Path | ExperimentConfig | None = None, algorithm: str = "soa_dwa",
                  trial: int = 0, scenario: str | None = None, map_file: str | None = None,
                  start: tuple[int, int] | None = None, goal: tuple[int, int] | None = None,
                  resolution: float | None = None, *, sets: Sequence[str] = (), robot_radius: float | None = None,
                  unknown_as: str | None = None, threshold: float | None = None,
                  plot: str | Path | None = None, frame: str = "cells") -> dict:
    """Run one closed-loop episode and return its row and trajectory (the `soadwa simulate` JSON).

    Without `map_file`: trial `trial` of `scenario` (default: the first) of run config `config`
    meets exactly the world it meets in `soadwa run` (`sets` change the config as in ``run``;
    `algorithm` may be one the config defines). With `map_file`, `start` and `goal`: a static
    known scenario on that map, with the settings of the defaults, then `config`'s sections (if
    given), then `sets`, then `robot_radius` (see :mod:`soadwa_cli.experiments.single`). With
    `plot`, the episode is drawn into that PNG. With ``frame="map"`` (only with `map_file`),
    `start` and `goal` are metres in the map's frame, as in :func:`plan_once`; ``start_cell``,
    ``start_m``, ``goal_cell`` and ``goal_m`` give both frames. ``status`` is the outcome (reached, collision,
    stuck, timeout), as ``status`` is the plan's in :func:`plan_once`.
    """
    from soadwa_cli.experiments.config import ExperimentConfig, load_config, validate_scenario
    from soadwa_cli.experiments.runner import TrialKey, run_trial

    loaded = None
    if map_file is None:
        if frame != "cells":
            raise InputError("--frame: goes with --map (a config's scenarios set 'frame: map' themselves)")
        if resolution is not None or unknown_as is not None or threshold is not None:
            raise InputError("--resolution, --unknown-as and --threshold go with --map (a config's scenarios set "
                             "them under 'map')")
        extra = list(sets) + ([f"robot.radius_m={robot_radius!r}"] if robot_radius is not None else [])
        if isinstance(config, ExperimentConfig):
            if extra:
                raise InputError("simulate_once: sets need a config file, not a loaded config")
            loaded = config
        elif config is not None:
            loaded = load_config(config, overrides=extra)
    spec = _single_options(algorithm, "simulate", resolution, robot_radius, None, None, None, None, unknown_as,
                           threshold, plot, loaded)
    if not spec.closed_loop:
        raise InputError(f"--algorithm: {algorithm!r} is a global planner; use 'soadwa plan' for it")
    if not 0 <= trial < 100_000:
        raise InputError(f"--trial: must be a whole number in [0, 99999], got {trial}")
    if map_file is not None:
        from soadwa_cli.experiments.single import single_run_config

        if start is None or goal is None:
            raise InputError("--map needs --start and --goal")
        if isinstance(config, ExperimentConfig):
            raise InputError("simulate_once: with map_file, config must be a config file (for its settings)")
        path = _map_path(map_file)
        cfg = single_run_config(path, start, goal, algorithm, config=config, sets=sets, name="simulate",
                                resolution=resolution, unknown_as=unknown_as, threshold=threshold,
                                robot_radius=robot_radius, frame=frame)
        cfg = replace(cfg, trials=trial + 1)
        _load_single_map(path, cfg.scenarios[0])  # the map's own errors first, naming the map file alone
        validate_scenario(replace(cfg, source=str(path)), cfg.scenarios[0], "map")
        index = 0
    else:
        if loaded is None:
            raise InputError("simulate: give either CONFIG or --map (with --start and --goal)")
        cfg = loaded
        names = [s.name for s in cfg.scenarios]
        gone = {rec["name"]: rec for rec in cfg.skipped_scenarios if rec.get("install")}
        if scenario in gone and scenario not in names:  # left out by unavailable_models: skip
            rec = gone[scenario]
            raise InputError(f"--scenario: {scenario!r} needs model {rec['model']}, and {rec['package']} is not "
                             f"installed: {rec['install']}")
        if scenario is not None and scenario not in names:
            raise InputError(f"--scenario: {scenario!r} is not in the config (scenarios: {', '.join(names)})")
        index = names.index(scenario) if scenario else 0
        # only this algorithm runs; the world of a trial does not depend on which algorithms run
        cfg = replace(cfg, algorithms=[algorithm],
                      scenarios=[replace(s, algorithms=None) for s in cfg.scenarios])
        if trial >= cfg.trials:
            cfg = replace(cfg, trials=trial + 1)
    result = run_trial(cfg, TrialKey(index, trial), keep_artifacts=True)
    row = next(r for r in result.rows if r["algorithm"] == algorithm)
    art = result.artifacts.get(algorithm, {})
    world = result.artifacts["_world"]
    traj = art.get("trajectory")
    from soadwa_cli.metrics import EPISODE_METRIC_NAMES

    out = {
        "algorithm": algorithm, "scenario": cfg.scenarios[index].name, "trial": trial, "seed": row["seed"],
        "status": row["outcome"], "outcome": row["outcome"], "success": bool(row["success"]), "failure_reason": row.get("failure_reason", ""),
        "frame": frame, "start": [row["start_x"], row["start_y"]], "goal": [row["goal_x"], row["goal_y"]],
        **endpoints_json(world["origin"], float(world["resolution"][0]), (row["start_x"], row["start_y"]),
                         (row["goal_x"], row["goal_y"])),
        "metrics": {k: row.get(k) for k in ("path_points", "turning_points", "nonsmooth_turning_points",
                                            "total_turning_angle_deg", "path_length_m", "planning_time_s",
                                            "global_planning_time_s", "local_planning_time_s", "travel_time_s",
                                            "min_clearance_m", "steps", *EPISODE_METRIC_NAMES)},
        "trajectory": [] if traj is None else [[round(float(v), 4) for v in p] for p in traj],
        "times": [] if traj is None else [round(float(t), 3) for t in art["times"]],
        "global_path": [] if "path" not in art else art["path"].round(4).tolist(),
        "waypoints": [] if "waypoints" not in art else art["waypoints"].round(4).tolist(),
        "metric_thresholds": cfg.metrics.as_dict(),
        "settings": {"robot_radius_m": cfg.robot.radius_m, "profile": cfg.profile, "sets": list(cfg.sets)},
    }
    if plot is not None:
        from soadwa_cli.analysis.plots import episode_figure

        out["plot"] = str(episode_figure(plot, result.artifacts, row, algorithm,
                                         f"{algorithm} on {out['scenario']}, trial {trial}",
                                         robot_radius=cfg.robot.radius_m))
    return out


def configured_reference(results: str | Path) -> str | None:
    """The reference algorithm named in a results folder's manifest, if any."""
    import json

    folder = Path(results)
    folder = folder.parent if folder.suffix == ".csv" else folder
    manifest = folder / "manifest.json"
    if not manifest.is_file():
        return None
    try:
        return json.loads(manifest.read_text()).get("config", {}).get("reference_algorithm")
    except (OSError, ValueError):
        return None


def stats_files(results: str | Path, reference: str | None = None, alpha: float = 0.05) -> tuple[Path, Path, str | None]:
    """Write the statistics of a results folder (or trials.csv): stats_anova.csv, stats_pairwise.csv
    and stats_success.csv (success rates: chi-square and Fisher); returns the first two paths and
    the reference used. A given reference must be an algorithm of the table."""
    import pandas as pd

    from soadwa_cli.analysis.stats import write_stats

    check_number(alpha, "--alpha", 0.0, 1.0, low_open=True)
    if alpha >= 1.0:
        raise InputError(f"--alpha: must be below 1, got {alpha}")
    folder = Path(results)
    table = folder if folder.suffix == ".csv" else folder / "trials.csv"
    algorithms: list[str] = []
    if table.is_file():
        try:
            algorithms = [str(a) for a in pd.unique(pd.read_csv(table, usecols=["algorithm"])["algorithm"])]
        except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError):
            algorithms = []  # write_stats reports the unreadable table
    if reference is not None and algorithms and reference not in algorithms:
        raise InputError(f"--reference: {short(reference)} is not an algorithm of {table} "
                         f"(algorithms: {', '.join(algorithms)})")
    if reference is None:
        configured = configured_reference(results)
        reference = configured if configured in algorithms else None
    anova_path, pairwise_path = write_stats(results, reference=reference, alpha=alpha)
    from soadwa_cli.analysis.compare import write_success_stats

    write_success_stats(results, reference=reference, alpha=alpha)  # stats_success.csv beside them
    return anova_path, pairwise_path, reference


def barn_files(results: str | Path, reference: str | None = None, alpha: float = 0.05) -> list[Path]:
    """For a BARN run (trials.csv has ``barn_world``): (re)write barn_summary.csv, barn_pairs.csv,
    barn.md and the figure next to trials.csv with this reference and alpha; their paths (none for
    another run). Called after :func:`stats_files`, which checked the table and the reference."""
    import pandas as pd

    from soadwa_cli.analysis.barn import FIGURE_NAME, is_barn, write_barn_outputs

    folder = Path(results)
    table = folder if folder.suffix == ".csv" else folder / "trials.csv"
    trials = pd.read_csv(table)
    if not is_barn(trials):
        return []
    if reference is None:
        reference = configured_reference(results)
    try:
        write_barn_outputs(trials, table.parent, reference=reference, alpha=alpha)
    except InputError as exc:
        raise InputError(str(exc), source=str(table)) from None
    return [table.parent / name for name in ("barn_summary.csv", "barn_pairs.csv", "barn.md", FIGURE_NAME)]


def compare_runs(results: list[str | Path], reference: str | None = None, alpha: float = 0.05,
                 out: str | Path | None = None) -> dict:
    """Compare the same algorithms across two or more results folders, or across the points of one
    sweep folder (``soadwa stats A B ...``); see :func:`soadwa_cli.analysis.compare.compare_runs`."""
    from soadwa_cli.analysis.compare import compare_runs as compare

    check_number(alpha, "--alpha", 0.0, 1.0, low_open=True)
    if alpha >= 1.0:
        raise InputError(f"--alpha: must be below 1, got {alpha}")
    return compare(results, reference=reference, alpha=alpha, out=out)


# ----------------------------------------------------------------------------- sweeps

def run_sweep(config: str | Path, grids: list[str], sets: list[str] = (), out: str | Path | None = None,
              trials: int | None = None, seed: int | None = None, workers: int | None = None,
              executor: Executor | None = None, vary_seeds: bool = False, progress=None, figures: bool = True, *,
              force: bool = False, resume: bool = False, notify: Callable[[str], None] | None = None,
              argv: list[str] | None = None):
    """Run a parameter sweep (``soadwa sweep``): one results folder per point of the grid under one
    sweep folder; see :func:`soadwa_cli.analysis.sweeps.run_sweep`. Returns its Sweep."""
    from soadwa_cli.analysis import sweeps

    return sweeps.run_sweep(config, grids, sets, out, trials, seed, workers, executor, vary_seeds, progress, figures,
                            force=force, resume=resume, notify=notify, argv=argv)


# ----------------------------------------------------------------------------- algorithms

def algorithm_listing(config: str | Path | ExperimentConfig | None = None) -> dict:
    """The built-in algorithms, or with `config` that config's algorithms (built-in and its own,
    with the global-planner and DWA settings each runs with), and the installed planner plugins
    (the entry points of the group ``soadwa.planners``). The `soadwa algorithms` data."""
    from soadwa_cli.experiments.plugins import ENTRY_POINT_GROUP, installed_plugins
    from soadwa_cli.experiments.registry import ALGORITHMS
    from soadwa_cli.experiments.schema import to_dict

    out: dict = {"entry_point_group": ENTRY_POINT_GROUP, "plugins": installed_plugins()}
    if config is None:
        out["algorithms"] = [{**spec.as_dict(), "defined_in": "built-in"} for spec in ALGORITHMS.values()]
        return out
    from soadwa_cli.experiments.config import ExperimentConfig, algorithm_settings, load_config

    cfg = config if isinstance(config, ExperimentConfig) else load_config(config, validate_maps=False)
    rows = []
    for name in cfg.algorithms:
        spec = cfg.algorithm(name)
        gp, dwa = algorithm_settings(cfg, spec)
        rows.append({**spec.as_dict(), "defined_in": "built-in" if name in ALGORITHMS else cfg.source,
                     "effective": {"global_planner": to_dict(gp), "dwa": to_dict(dwa)}})
    out.update(config=cfg.name, config_file=cfg.source, algorithms=rows)
    return out


# ----------------------------------------------------------------------------- bundled configs and maps

def bundled_listing() -> dict[str, list[dict]]:
    """The bundled configs (name, description) and maps (name, size)."""
    from soadwa_cli.experiments.resources import bundled_dir
    from soadwa_cli.experiments.yaml_loader import read_yaml_file
    from soadwa_cli.grids.formats import load_map

    configs = []
    for path in sorted(bundled_dir("configs").glob("*.y*ml")):
        description = ""
        try:
            data = read_yaml_file(path)  # not config.read_yaml: the config module loads the simulator
            if isinstance(data, dict):
                description = str(data.get("description", "")) if "algorithms" in data else "the scenario library"
        except InputError:
            pass
        configs.append({"name": path.stem, "file": str(path), "description": description})
    maps = []
    base = bundled_dir("maps")
    for path in sorted(p for p in base.rglob("*") if p.is_file()):  # also maps/movingai/...
        if path.suffix not in BUNDLED_MAP_SUFFIXES:
            continue
        try:
            if path.suffix == ".scen":
                from soadwa_cli.experiments.problem_sets import read_scen

                description = f"MovingAI problem set: {len(read_scen(path))} problems"
            else:
                grid = load_map(path)
                description = (f"{grid.width} x {grid.height} cells, {grid.obstacle_count} occupied "
                               f"({100 * grid.coverage:.1f} %)")
        except InputError as exc:
            description = f"unreadable: {exc}"
        name = path.relative_to(base).as_posix()
        maps.append({"name": name if path.suffix == ".scen" else name[:-len(path.suffix)], "file": str(path),
                     "description": description})
    from soadwa_cli.grids.formats.barn import listing_entry

    try:
        maps.append(listing_entry())  # the 300 BARN worlds, one line
    except InputError as exc:
        maps.append({"name": "barn_N", "file": "", "description": f"unreadable: {exc}"})
    return {"configs": configs, "maps": maps}


BUNDLED_MAP_SUFFIXES = (".txt", ".npy", ".map", ".scen")


def bundled_file(name: str) -> Path:
    """The bundled config or map called `name` (with or without its suffix)."""
    from soadwa_cli.experiments.resources import bundled_dir

    from soadwa_cli.grids.formats.barn import bundled_barn_path

    barn = bundled_barn_path(name)
    if barn is not None:  # barn_N: a virtual path into the BARN archive
        return barn
    inside = "\\" not in name and not Path(name).is_absolute() and ".." not in Path(name).parts
    for kind, suffixes in (("configs", (".yaml", ".yml")), ("maps", BUNDLED_MAP_SUFFIXES)):
        folder = bundled_dir(kind)
        for candidate in [name] + [name + s for s in suffixes]:
            path = folder / candidate
            if inside and ("/" not in name or kind == "maps") and path.suffix in suffixes and path.is_file():
                return path
    known = sorted({p.stem for p in bundled_dir("configs").iterdir() if p.suffix in (".yaml", ".yml")}
                   | {p.relative_to(bundled_dir("maps")).with_suffix("").as_posix()
                      for p in bundled_dir("maps").rglob("*") if p.suffix in (".txt", ".npy", ".map")})
    raise InputError(f"no bundled config or map named {short(name)} (bundled: {', '.join(known)})")


def bundled_text(name: str) -> str:
    path = bundled_file(name)
    if path.suffix in (".npy", ".barn"):
        from soadwa_cli.grids.formats import format_text_map, load_map

        return format_text_map(load_map(path).occupancy)
    return path.read_text(encoding="utf-8")


def copy_bundled(name: str, dest: str | Path, force: bool = False) -> Path:
    """Copy a bundled config or map to `dest` (a file, or an existing folder); never overwrites an
    existing file unless `force`. Returns the file written."""
    from soadwa_cli.fileio import atomic_write_bytes

    src = bundled_file(name)
    if src.suffix == ".barn":
        raise InputError(f"{name} is a BARN world built from maps/barn/barn_worlds.npz, not a file; write it with "
                         f"'soadwa maps convert {name} DEST.yaml' (a ROS map keeps its 0.15 m cells and origin)")
    dest = Path(dest)
    if dest.is_dir():
        dest = dest / src.name
    if dest.is_dir():
        raise InputError(f"{dest}: is a folder")
    if (dest.exists() or dest.is_symlink()) and not force:
        raise InputError(f"{dest}: already exists; use --force to overwrite it")
    if not dest.parent.is_dir():
        raise InputError(f"{dest}: the folder {dest.parent} does not exist")
    try:
        atomic_write_bytes(dest, src.read_bytes())
    except OSError as exc:
        raise InputError(f"{dest}: cannot write ({exc.strerror or exc})") from None
    return dest


# ----------------------------------------------------------------------------- map files

def convert_map(src: str | Path, dst: str | Path, force: bool = False, resolution: float | None = None,
                unknown_as: str = "occupied", threshold: float | None = None) -> tuple[list[Path], list[str]]:
    """`soadwa maps convert`: write map `src` as `dst` (ROS .yaml + .pgm, .txt, .npy or .map by
    its suffix), atomically and never over an existing file without `force`; returns the files
    written and notes on what the output format cannot keep."""
    from soadwa_cli.grids.formats.convert import convert_map as convert

    _map_file_options(resolution, unknown_as, threshold)
    return convert(_map_path(src), dst, force=force, resolution=resolution, unknown_as=unknown_as,
                   threshold=threshold)


def map_info(path: str | Path, resolution: float | None = None, unknown_as: str = "occupied",
             threshold: float | None = None) -> dict:
    """`soadwa maps info`: size, resolution, origin, bounds and occupied / free / unknown shares."""
    from soadwa_cli.grids.formats.convert import map_info as info

    _map_file_options(resolution, unknown_as, threshold)
    return info(_map_path(path), resolution=resolution, unknown_as=unknown_as, threshold=threshold)


def _map_file_options(resolution, unknown_as, threshold) -> None:
    from soadwa_cli.experiments.single import check_option

    if resolution is not None:
        check_number(resolution, "--resolution", 0.0, 100.0, low_open=True)
    if threshold is not None:
        check_number(threshold, "--threshold", 0.0, 1.0)
    check_option(unknown_as, "--unknown-as", ("occupied", "free"))
