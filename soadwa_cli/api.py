"""The library API behind the CLI: each function does one user-level job and returns data."""

from __future__ import annotations

from concurrent.futures import Executor
from pathlib import Path
from typing import Callable

from soadwa_cli.experiments.config import ExperimentConfig, check_endpoints, load_config
from soadwa_cli.errors import InputError
from soadwa_cli.experiments.runner import ExperimentRun, run_experiment
from soadwa_cli.global_planning import plan_global
from soadwa_cli.grids.formats import load_map
from soadwa_cli.metrics import MetricThresholds, measure_path
from soadwa_cli.analysis.reporting import write_run
from soadwa_cli.experiments.resources import resolve_path

ABLATIONS = {"astar": "table3_ablation_astar", "dwa": "table4_ablation_dwa"}


def default_out_dir(cfg: ExperimentConfig) -> Path:
    return Path("results") / cfg.name


def run_config(config: str | Path | ExperimentConfig, trials: int | None = None, seed: int | None = None,
               workers: int | None = None, out: str | Path | None = None, executor: Executor | None = None,
               progress: Callable[[int, int], None] | None = None, command: str = "run") -> tuple[ExperimentRun, Path]:
    """Load (if needed), run and write one experiment; returns the run and its results folder."""
    cfg = config if isinstance(config, ExperimentConfig) else load_config(config)
    cfg = cfg.with_overrides(trials=trials, base_seed=seed)
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    run = run_experiment(cfg, executor=executor, workers=workers, progress=progress)
    out_dir = Path(out) if out is not None else default_out_dir(cfg)
    write_run(run, out_dir, command)
    return run, out_dir


def parse_cell(text: str, option: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option}: expected X,Y (two whole numbers), got {text!r}") from None
    return (x, y)


def plan_once(map_file: str, start: tuple[int, int], goal: tuple[int, int], algorithm: str = "improved_astar",
              connectivity: int = 4, robot_radius: float = 0.3, resolution: float = 1.0,
              thresholds: MetricThresholds = MetricThresholds()) -> dict:
    """Plan one global path and return it with its metrics (the `soadwa plan` JSON)."""
    if not resolution > 0:
        raise InputError(f"--resolution: must be a positive number of metres per cell, got {resolution}")
    if robot_radius < 0:
        raise InputError(f"--robot-radius: must not be negative, got {robot_radius}")
    path = resolve_path(map_file, "maps", (".txt", ".npy", ".map"))
    grid = load_map(path, resolution=resolution)
    check_endpoints(grid, start, goal, robot_radius, str(path), "plan")
    plan = plan_global(grid, start, goal, algorithm, connectivity, robot_radius)
    out = {"status": plan.status, "algorithm": algorithm, "map": str(path), "start": list(start), "goal": list(goal),
           "path": plan.path.round(6).tolist(), "key_points": plan.key_points.round(6).tolist(),
           "metrics": None, "expanded": plan.expanded, "planning_time_s": plan.time_s,
           "metric_thresholds": thresholds.as_dict()}
    if plan.found:
        out["metrics"] = measure_path(plan.path, plan.output_points, thresholds).as_dict()
    return out


def simulate_once(config: str | Path | ExperimentConfig | None = None, algorithm: str = "soa_dwa",
                  trial: int = 0, scenario: str | None = None, map_file: str | None = None,
                  start: tuple[int, int] | None = None, goal: tuple[int, int] | None = None,
                  resolution: float = 1.0) -> dict:
    """Run one closed-loop episode and return its row and trajectory (the `soadwa simulate` JSON).

    With a config, trial `trial` of `scenario` (default: the first) meets exactly the world it
    meets in `soadwa run`. With `map_file`, `start` and `goal` instead, a static known scenario
    on that map with the default robot and DWA settings.
    """
    from dataclasses import replace

    from soadwa_cli.experiments.registry import get_algorithm
    from soadwa_cli.experiments.config import MapSpec, ScenarioConfig, validate_scenario
    from soadwa_cli.experiments.runner import TrialKey, run_trial

    try:
        spec = get_algorithm(algorithm)
    except InputError as exc:
        raise InputError(f"--algorithm: {exc}") from None
    if not spec.closed_loop:
        raise InputError(f"--algorithm: {algorithm!r} is a global planner; use 'soadwa plan' for it")
    if trial < 0:
        raise InputError(f"--trial: must not be negative, got {trial}")
    if map_file is not None:
        if start is None or goal is None:
            raise InputError("--map needs --start and --goal")
        if not resolution > 0:
            raise InputError(f"--resolution: must be positive, got {resolution}")
        path = resolve_path(map_file, "maps", (".txt", ".npy", ".map"))
        if not path.is_file():
            raise InputError("map file not found", source=str(path))
        sc = ScenarioConfig(name=path.stem, map=MapSpec(file=str(path.resolve()), resolution=resolution),
                            start=start, goal=goal)
        cfg = ExperimentConfig(scenarios=[sc], algorithms=[algorithm], name="simulate", trials=trial + 1,
                               source=str(path), base_dir=str(path.parent.resolve()))
        validate_scenario(cfg, sc, "map")
        index = 0
    else:
        cfg = config if isinstance(config, ExperimentConfig) else load_config(config)
        names = [s.name for s in cfg.scenarios]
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
    traj = art.get("trajectory")
    return {
        "algorithm": algorithm, "scenario": cfg.scenarios[index].name, "trial": trial, "seed": row["seed"],
        "outcome": row["outcome"], "success": bool(row["success"]), "failure_reason": row.get("failure_reason", ""),
        "metrics": {k: row.get(k) for k in ("path_points", "turning_points", "nonsmooth_turning_points",
                                            "total_turning_angle_deg", "path_length_m", "planning_time_s",
                                            "global_planning_time_s", "local_planning_time_s", "travel_time_s",
                                            "min_clearance_m", "steps")},
        "trajectory": [] if traj is None else [[round(float(v), 4) for v in p] for p in traj],
        "times": [] if traj is None else [round(float(t), 3) for t in art["times"]],
        "global_path": [] if "path" not in art else art["path"].round(4).tolist(),
        "waypoints": [] if "waypoints" not in art else art["waypoints"].round(4).tolist(),
        "metric_thresholds": cfg.metrics.as_dict(),
    }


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
