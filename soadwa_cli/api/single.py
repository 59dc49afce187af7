"""Single runs: one global plan on a map (``soadwa plan``) and one closed-loop episode
(``soadwa simulate``), each returned as the data of its JSON."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from soadwa_cli.api.inputs import check_number, check_single_endpoints, map_path
from soadwa_cli.errors import InputError, short

# The rest of the library is imported by the functions that need it, so that the light commands
# (configs, algorithms, maps info) load neither pandas, scipy, matplotlib nor numba.
if TYPE_CHECKING:
    from soadwa_cli.experiments.config import ExperimentConfig
    from soadwa_cli.metrics import MetricThresholds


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
    ``notes`` lists what the user should know (an image map read at the assumed 1 m per cell).
    A goal the planner cannot reach is a result (``status`` other than "found"), not an error;
    start or goal outside the map, inside an obstacle, where the robot does not fit, or equal, are
    errors (InputError, as in :func:`simulate_once`; see :func:`~soadwa_cli.api.inputs.check_single_endpoints`).
    """
    import numpy as np

    from soadwa_cli.experiments.config import algorithm_settings
    from soadwa_cli.experiments.registry import get_algorithm
    from soadwa_cli.experiments.single import single_run_config
    from soadwa_cli.sim.scenario import plan_with
    from soadwa_cli.memory import check_map_memory
    from soadwa_cli.metrics import measure_path

    spec = _single_options(algorithm, "plan", resolution, robot_radius, connectivity, pruning, smoothing, profile,
                           unknown_as, threshold, plot)
    if spec.closed_loop:
        raise InputError(f"--algorithm: {algorithm!r} is a closed-loop algorithm; use 'soadwa simulate --map' for it")
    path = map_path(map_file)
    cfg = single_run_config(path, start, goal, algorithm, config=config, sets=sets, name="plan",
                            resolution=resolution, unknown_as=unknown_as, threshold=threshold,
                            robot_radius=robot_radius, connectivity=connectivity, pruning=pruning,
                            smoothing=smoothing, profile=profile, frame=frame)
    sc = cfg.scenarios[0]
    grid = _load_single_map(path, sc)
    notes = _single_map_notes(path, sc)
    gp, _ = algorithm_settings(cfg, get_algorithm(algorithm))
    check_map_memory(grid.width, grid.height, where="--map", source=str(path), resolution=grid.resolution,
                     pruning=spec.global_method != "astar")
    # a start or goal the robot does not fit is refused as simulate refuses it (a goal it cannot reach is
    # the plan's result, no_path)
    check_single_endpoints(grid, sc.start, sc.goal, (start, goal), frame, cfg.robot.radius_m, str(path),
                           require_reachable=False)
    thresholds = cfg.metrics if thresholds is None else thresholds
    from soadwa_cli.warmup import PLANNING_GROUPS, load_kernels

    load_kernels(PLANNING_GROUPS)  # so that planning_time_s does not include loading them
    plan = plan_with(grid, sc.start, sc.goal, spec.global_method, gp, cfg.robot.radius_m,
                     cfg.metrics.min_turning_radius_m)
    cells_of = (plan.path - np.asarray(grid.origin)) / grid.resolution if len(plan.path) else plan.path
    out = {"status": plan.status, "algorithm": algorithm, "map": str(path), "frame": frame, "start": list(sc.start),
           "goal": list(sc.goal), **endpoints_json(grid.origin, grid.resolution, sc.start, sc.goal),
           "path": plan.path.round(6).tolist(), "path_cells": np.asarray(cells_of).round(6).tolist(),
           "key_points": plan.key_points.round(6).tolist(),
           "metrics": None, "expanded": plan.expanded, "planning_time_s": plan.time_s,
           "metric_thresholds": thresholds.as_dict(), "warnings": [],
           "settings": {"robot_radius_m": cfg.robot.radius_m, "connectivity": gp.connectivity, "pruning": gp.pruning,
                        "smoothing": gp.smoothing, "cost_weight": gp.cost_weight, "heuristic": gp.heuristic,
                        "profile": cfg.profile,
                        "resolution_m": grid.resolution,
                        "origin": list(grid.origin), "config": None if config is None else str(cfg.source),
                        "sets": list(sets)}, "notes": notes}
    if plan.found:
        from soadwa_cli.grids.geometry import polyline_clearance

        out["metrics"] = measure_path(plan.path, plan.output_points, thresholds).as_dict()
        # the exact distance from the path to the nearest occupied square or the map's edge (capped
        # at 3 m), and the robot disc's gap: the margin the plan really keeps
        clearance = polyline_clearance(grid, plan.path, reach=3.0)
        out["metrics"]["path_clearance_m"] = clearance
        out["metrics"]["min_gap_m"] = clearance - cfg.robot.radius_m
        out["warnings"] = _gap_warnings(grid, plan.path, cfg.robot.radius_m, clearance)
    elif plan.status == "no_path" and gp.plan_margin_m > 0:
        from soadwa_cli.global_planning.gaps import closed_by_margin
        from soadwa_cli.grids.grid import reachable

        if reachable(grid, sc.start, sc.goal, cfg.robot.radius_m):
            out["warnings"] = [f"warning: no_path: {closed_by_margin(cfg.robot.radius_m, gp.plan_margin_m)}"]
    if plot is not None:
        from soadwa_cli.analysis.trajectory_plots import plan_figure

        out["plot"] = str(plan_figure(plot, grid, plan, algorithm, sc.start, sc.goal, out["metrics"],
                                      robot_radius=cfg.robot.radius_m))
    return out


def _gap_warnings(grid, path, radius: float, clearance: float) -> list[str]:
    """The warning of a path through a gap that leaves the robot less than GAP_MARGIN_M to both
    sides even in its middle (else none): the gap's place, its width, and the robot radius that
    passes it comfortably. `clearance`: the path's (exact, from the metrics); nothing is looked for
    when the whole path keeps the margin."""
    from soadwa_cli.global_planning.gaps import GAP_MARGIN_M, narrowest_gap

    if clearance - radius >= GAP_MARGIN_M:
        return []
    gap = narrowest_gap(grid, path, radius)
    if gap is None:
        return []
    x, y = gap.point
    return [f"warning: the path passes a gap about {gap.width_m:.2f} m wide at ({x:.2f}, {y:.2f}) m, where a robot "
            f"of radius {radius:g} m keeps {1000 * (gap.clearance_m - radius):.0f} mm to spare; a robot of radius up "
            f"to {gap.radius_advice():.2f} m passes its middle with more than {1000 * GAP_MARGIN_M:.0f} mm to both sides "
            "(--robot-radius), or plan another way"]


def _load_single_map(path: Path, sc):
    """The map of a single run's scenario, its errors naming only the map file."""
    from soadwa_cli.grids.formats import load_map

    try:
        return load_map(path, resolution=sc.map.resolution, unknown_as=sc.map.unknown_as, threshold=sc.map.threshold)
    except MemoryError:
        raise InputError("not enough memory to read the map", source=str(path)) from None


def _single_map_notes(path: Path, sc) -> list[str]:
    """The notes of a single run's map (an image read at the assumed 1 m per cell)."""
    from soadwa_cli.grids.formats import assumed_resolution_note

    note = assumed_resolution_note(path, sc.map.resolution)
    return [note] if note else []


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


CONFIG_ALGORITHM = "soa_dwa"  # simulate CONFIG: the article's method, in the article's scenarios
# simulate --map: the algorithm that did best on nav2's own maps (docs/guide.md, "Navigation on
# real maps"): SOA-DWA+ with replanning and recoveries
MAP_ALGORITHM = "soa_dwa_plus"


def simulate_once(config: str | Path | ExperimentConfig | None = None, algorithm: str | None = None,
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
    stuck, timeout), as ``status`` is the plan's in :func:`plan_once`; ``notes`` as in :func:`plan_once`.
    `algorithm` defaults to :data:`MAP_ALGORITHM` with `map_file`, else :data:`CONFIG_ALGORITHM`.
    """
    from soadwa_cli.experiments.config import ExperimentConfig, load_config, map_notes, validate_scenario
    from soadwa_cli.experiments.runner import TrialKey, run_trial

    if algorithm is None:
        algorithm = CONFIG_ALGORITHM if map_file is None else MAP_ALGORITHM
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
        path = map_path(map_file)
        cfg = single_run_config(path, start, goal, algorithm, config=config, sets=sets, name="simulate",
                                resolution=resolution, unknown_as=unknown_as, threshold=threshold,
                                robot_radius=robot_radius, frame=frame)
        cfg = replace(cfg, trials=trial + 1)
        sc = cfg.scenarios[0]
        grid = _load_single_map(path, sc)  # the map's own errors first, naming the map file alone
        notes = _single_map_notes(path, sc)
        check_single_endpoints(grid, sc.start, sc.goal, (start, goal), frame, cfg.robot.radius_m, str(path),
                               require_reachable=True)
        validate_scenario(replace(cfg, source=str(path)), sc, "map")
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
        notes = list(map_notes(cfg, [cfg.scenarios[index]]))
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
        "replans": int(row.get("replans") or 0), "recoveries": int(row.get("recoveries") or 0),
        "recovery_freed": row.get("recovery_freed") or "",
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
        "notes": notes,
    }
    if plot is not None:
        from soadwa_cli.analysis.trajectory_plots import episode_figure

        out["plot"] = str(episode_figure(plot, result.artifacts, row, algorithm,
                                         f"{algorithm} on {out['scenario']}, trial {trial}",
                                         robot_radius=cfg.robot.radius_m))
    return out
