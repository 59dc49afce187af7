"""The library API behind the CLI: each function does one user-level job and returns data."""

from __future__ import annotations

from concurrent.futures import Executor
from pathlib import Path
from typing import Callable

from soadwa_cli.experiments.config import ExperimentConfig, check_endpoints, load_config
from soadwa_cli.errors import InputError, short
from soadwa_cli.experiments.runner import ExperimentRun
from soadwa_cli.global_planning import plan_global
from soadwa_cli.grids.formats import load_map
from soadwa_cli.metrics import MetricThresholds, measure_path
from soadwa_cli.analysis.runs import run_into
from soadwa_cli.experiments.resources import resolve_path
from soadwa_cli.outputs import ResultsFolder

ABLATIONS = {"astar": "table3_ablation_astar", "dwa": "table4_ablation_dwa"}


def default_out_dir(cfg: ExperimentConfig) -> Path:
    return Path("results") / cfg.name


def run_config(config: str | Path | ExperimentConfig, trials: int | None = None, seed: int | None = None,
               workers: int | None = None, out: str | Path | None = None, executor: Executor | None = None,
               progress: Callable[[int, int], None] | None = None, command: str = "run", *, force: bool = False,
               resume: bool = False, notify: Callable[[str], None] | None = None,
               argv: list[str] | None = None) -> tuple[ExperimentRun, Path]:
    """Load (if needed), run and write one experiment; returns the run and its results folder.

    The target folder is checked and locked before any trial runs (see :mod:`soadwa_cli.outputs`;
    `force` replaces a results folder that holds files soadwa did not write, keeping them).
    Finished trials go to a checkpoint in the staging folder as they complete; with `resume`, an
    interrupted run to the same folder continues from there (the config, trials and seed must be
    the same). An interrupt raises :class:`~soadwa_cli.errors.Interrupted`. `notify` receives
    one-line notes (a discarded checkpoint, a fresh start on --resume); `argv` is the command
    line recorded in the manifest (default: ``sys.argv``).
    """
    cfg = config if isinstance(config, ExperimentConfig) else load_config(config)
    cfg = cfg.with_overrides(trials=trials, base_seed=seed)
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    out_dir = Path(out) if out is not None else default_out_dir(cfg)
    say = notify or (lambda message: None)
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


def check_number(value: float, option: str, low: float, high: float, low_open: bool = False) -> float:
    """A finite number in [low, high] (or (low, high] with `low_open`), else InputError."""
    import math

    ok = isinstance(value, (int, float)) and math.isfinite(value) and value <= high and (
        value > low if low_open else value >= low)
    if not ok:
        span = f"{'(' if low_open else '['}{low:g}, {high:g}]"
        raise InputError(f"{option}: must be a finite number in {span}, got {short(value)}")
    return float(value)


def plan_once(map_file: str, start: tuple[int, int], goal: tuple[int, int], algorithm: str = "improved_astar",
              connectivity: int = 4, robot_radius: float = 0.3, resolution: float = 1.0,
              thresholds: MetricThresholds = MetricThresholds()) -> dict:
    """Plan one global path and return it with its metrics (the `soadwa plan` JSON).

    A goal the planner cannot reach is a result (``status`` other than "found"), not an error;
    start or goal outside the map, inside an obstacle, or equal, are errors (InputError).
    """
    from soadwa_cli.memory import check_map_memory

    check_number(resolution, "--resolution", 0.0, 100.0, low_open=True)
    check_number(robot_radius, "--robot-radius", 0.0, 10.0)
    path = resolve_path(map_file, "maps", (".txt", ".npy", ".map"))
    try:
        grid = load_map(path, resolution=resolution)
    except MemoryError:
        raise InputError("not enough memory to read the map", source=str(path)) from None
    check_map_memory(grid.width, grid.height, where="--map", source=str(path))
    check_endpoints(grid, start, goal, robot_radius, str(path), "plan", require_reachable=False)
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

    loaded = None
    if map_file is None and config is not None:
        loaded = config if isinstance(config, ExperimentConfig) else load_config(config)
    try:
        spec = get_algorithm(algorithm, loaded)
    except InputError as exc:
        from soadwa_cli.experiments.registry import ALGORITHMS

        own = [n for n in (loaded.algorithms if loaded is not None else []) if n not in ALGORITHMS]
        raise InputError(f"--algorithm: {exc}" + (f"; defined in the config: {', '.join(own)}" if own else "")) from None
    if not spec.closed_loop:
        raise InputError(f"--algorithm: {algorithm!r} is a global planner; use 'soadwa plan' for it")
    if not 0 <= trial < 100_000:
        raise InputError(f"--trial: must be a whole number in [0, 99999], got {trial}")
    if map_file is not None:
        if start is None or goal is None:
            raise InputError("--map needs --start and --goal")
        check_number(resolution, "--resolution", 0.0, 100.0, low_open=True)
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
        cfg = loaded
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
    from soadwa_cli.experiments.config import algorithm_settings
    from soadwa_cli.experiments.plugins import ENTRY_POINT_GROUP, installed_plugins
    from soadwa_cli.experiments.registry import ALGORITHMS
    from soadwa_cli.experiments.schema import to_dict

    out: dict = {"entry_point_group": ENTRY_POINT_GROUP, "plugins": installed_plugins()}
    if config is None:
        out["algorithms"] = [{**spec.as_dict(), "defined_in": "built-in"} for spec in ALGORITHMS.values()]
        return out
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

    configs = []
    for path in sorted(bundled_dir("configs").glob("*.y*ml")):
        description = ""
        try:
            from soadwa_cli.experiments.config import read_yaml

            data = read_yaml(path)
            description = str(data.get("description", "")) if "algorithms" in data else "the scenario library"
        except InputError:
            pass
        configs.append({"name": path.stem, "file": str(path), "description": description})
    maps = []
    for path in sorted(bundled_dir("maps").iterdir()):
        if path.suffix not in (".txt", ".npy", ".map"):
            continue
        try:
            grid = load_map(path)
            description = (f"{grid.width} x {grid.height} cells, {grid.obstacle_count} occupied "
                           f"({100 * grid.coverage:.1f} %)")
        except InputError as exc:
            description = f"unreadable: {exc}"
        maps.append({"name": path.stem, "file": str(path), "description": description})
    return {"configs": configs, "maps": maps}


def bundled_file(name: str) -> Path:
    """The bundled config or map called `name` (with or without its suffix)."""
    from soadwa_cli.experiments.resources import bundled_dir

    for kind, suffixes in (("configs", (".yaml", ".yml")), ("maps", (".txt", ".npy", ".map"))):
        folder = bundled_dir(kind)
        for candidate in [name] + [name + s for s in suffixes]:
            path = folder / candidate
            if "/" not in name and "\\" not in name and path.suffix in suffixes and path.is_file():
                return path
    known = sorted({p.stem for kind in ("configs", "maps") for p in bundled_dir(kind).iterdir()
                    if p.suffix in (".yaml", ".yml", ".txt", ".npy", ".map")})
    raise InputError(f"no bundled config or map named {short(name)} (bundled: {', '.join(known)})")


def bundled_text(name: str) -> str:
    path = bundled_file(name)
    if path.suffix == ".npy":
        from soadwa_cli.grids.formats import format_text_map

        return format_text_map(load_map(path).occupancy)
    return path.read_text(encoding="utf-8")


def copy_bundled(name: str, dest: str | Path, force: bool = False) -> Path:
    """Copy a bundled config or map to `dest` (a file, or an existing folder); never overwrites an
    existing file unless `force`. Returns the file written."""
    from soadwa_cli.fileio import atomic_write_bytes

    src = bundled_file(name)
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
