"""The `soadwa` command line: a thin layer over :mod:`soadwa_cli.api`.

Exit status: 0 success; 1 a valid request with a negative result (`plan`: any status but
"found"; `simulate`: any outcome but "reached"; the --json result is printed first), or a worker
process that died; 2 bad input (one line on stderr naming the file, key or cell; nothing
written; also a results folder that already holds finished results, without --force or --resume); 130 / 143 interrupted by SIGINT / SIGTERM (the finished trials are kept for
``--resume``).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from concurrent.futures import BrokenExecutor
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console

from soadwa_cli import __version__
from soadwa_cli.errors import InputError, Interrupted

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  context_settings={"help_option_names": ["-h", "--help"]},
                  help="Rerunnable experiments for the SOA-DWA path-planning article.")
configs_app = typer.Typer(no_args_is_help=False, invoke_without_command=True,
                          context_settings={"help_option_names": ["-h", "--help"]},
                          help="List, show and copy the bundled configs and maps.")
app.add_typer(configs_app, name="configs")
maps_app = typer.Typer(no_args_is_help=True, context_settings={"help_option_names": ["-h", "--help"]},
                       help="Convert map files and show what they hold.")
app.add_typer(maps_app, name="maps")

MAX_ERROR_CHARS = 400


def _api():
    """The library (imported when a command needs it, so that --version and -h stay fast)."""
    from soadwa_cli import api

    return api

# option help shared by run, ablate and reproduce
TRIALS_HELP = "Trials per scenario (overrides the config)."
WORKERS_HELP = "Worker processes (default: all cores); the results are the same for any number."
SEED_HELP = "Base seed (overrides the config)."
OUT_HELP = ("Results folder (default: results/<config name>). Must be missing or empty; one holding finished "
            "results is replaced only with --force.")
FORCE_HELP = ("Replace a results folder that holds finished results, even one with files soadwa did not write "
              "(those files are kept).")
RESUME_HELP = "Continue an interrupted run to the same folder from its checkpoint (same config, trials, seed)."
JSON_HELP = "Print a JSON summary on stdout (progress and notes stay on stderr)."
SET_HELP = ("Change one config key, as in the YAML (repeatable): --set dwa.weights.heading=2, "
            "--set robot.radius_m=0.22, --set 'scenarios[0].start=[1, 2]'. Validated like the file; recorded in "
            "the manifest.")
SET_SINGLE_HELP = SET_HELP.replace("recorded in the manifest.", "listed under 'settings' of --json.")
EXECUTOR_HELP = ("Where the trials run: local (a process pool of --workers) or dask (a Dask cluster; needs "
                 "pip install 'soadwa\\[cluster]').")
SCHEDULER_HELP = ("With --executor dask: the address of a running Dask scheduler (default: start a LocalCluster of "
                  "--workers processes).")


def _console(stderr: bool) -> Console:
    """A console for this moment's stdout/stderr: on a terminal as rich makes it; piped, with no
    wrapping, colour or highlighting."""
    probe = Console(stderr=stderr)
    if probe.is_terminal:
        return Console(stderr=stderr, highlight=False)
    return Console(stderr=stderr, highlight=False, soft_wrap=True, width=100_000, no_color=True)


def _note(message: str) -> None:
    _console(True).print(message, markup=False, soft_wrap=True)


def _compiled() -> None:
    """Compile the kernels first if this installation has not yet (one line says so, once)."""
    from soadwa_cli import warmup

    warmup.warm_up(_note)


def _print_json(obj) -> None:
    from soadwa_cli.fileio import strict_json

    sys.stdout.write(json.dumps(strict_json(obj), indent=2, allow_nan=False, default=str) + "\n")
    sys.stdout.flush()


class ProgressReport:
    """Progress on stderr: a rich bar on a terminal, else a plain line every 10 % or 30 s."""

    def __init__(self, every_s: float = 30.0):
        self.console = _console(True)
        self.every_s = every_s
        self.bar = None
        self.tasks: dict[str, int] = {}
        self.plain: dict[str, tuple[int, float]] = {}  # label -> (last decile printed, time of last line)
        self.t0 = time.monotonic()

    def __enter__(self) -> "ProgressReport":
        if self.console.is_terminal:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                                TimeElapsedColumn(), console=self.console, transient=False)
            self.bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)

    def update(self, label: str, done: int, total: int) -> None:
        if self.bar is not None:
            if label not in self.tasks:
                self.tasks[label] = self.bar.add_task(label, total=total)
            self.bar.update(self.tasks[label], completed=done, total=total)
            return
        now = time.monotonic()
        decile = 10 * done // total if total else 10
        last_decile, last_t = self.plain.get(label, (-1, now))
        if decile > last_decile or now - last_t >= self.every_s or (done == total and last_decile < 10):
            self.plain[label] = (decile, now)
            pct = 100 * done // total if total else 100
            self.console.print(f"{label}: {done}/{total} trials ({pct} %), {now - self.t0:.0f} s", markup=False)


# ----------------------------------------------------------------------------- run, ablate

def _summary_json(run, out_dir: Path, command: str) -> dict:
    from soadwa_cli.analysis.reporting import summarise

    summary = summarise(run.trials)
    cells = []
    for (scen, alg), g in summary.groupby(["scenario", "algorithm"], sort=False):
        first = g.iloc[0]
        cells.append({"scenario": scen, "algorithm": alg, "n_trials": int(first["n_trials"]),
                      "success_rate": float(first["success_rate"]),
                      "metrics": {r.metric: {"n": int(r.n), "mean": r.mean, "std": r.std}
                                  for r in g.itertuples(index=False)}})
    manifest = json.loads((out_dir / "manifest.json").read_text())
    resume = manifest.get("resume", {})
    return {"status": "ok", "command": command, "config": run.config.name, "out_dir": str(out_dir),
            "rows": len(run.trials), "trials": run.config.trials, "base_seed": run.config.base_seed,
            "scenarios": [s.name for s in run.config.scenarios], "algorithms": list(run.config.algorithms),
            "workers": run.workers, "executor": manifest.get("executor"), "wall_time_s": round(run.wall_time_s, 3),
            "resumed": bool(resume.get("resumed")), "trials_from_checkpoint": resume.get("trials_from_checkpoint", 0),
            "summary": cells}


def _with_executor(ctx, kind: str, workers, scheduler, run):
    """Open the executor of --executor/--scheduler for as long as the command runs (closed, with its
    Dask cluster, when the command ends however it ends); returns the workers and `run` with it."""
    import functools

    from soadwa_cli.experiments.executors import open_executor

    session = ctx.with_resource(open_executor(kind, workers, scheduler))
    return session.workers, functools.partial(run, executor=session.executor)


def _run_common(config, label: str, command: str, trials, workers, seed, out, force: bool, resume: bool,
                as_json: bool, sets: list[str] | None = None, executor: str = "local",
                scheduler: str | None = None) -> None:
    from soadwa_cli.experiments.executors import open_executor

    _compiled()
    with open_executor(executor, workers, scheduler) as session, ProgressReport() as report:
        run, out_dir = _api().run_config(config, trials=trials, workers=session.workers, seed=seed, out=out,
                                      command=command, force=force, resume=resume, notify=_note, argv=sys.argv,
                                      executor=session.executor,
                                      progress=lambda done, total: report.update(label, done, total),
                                      sets=tuple(sets or ()))
    _console(True).print(f"{run.config.name}: {len(run.trials)} rows in {run.wall_time_s:.2f} s "
                         f"({run.workers} worker(s)) -> {out_dir}", markup=False, highlight=False)
    if as_json:
        _print_json(_summary_json(run, out_dir, command))


@app.command()
def run(config: str = typer.Argument(..., help="A config file, or the name of a bundled config (see 'soadwa configs')."),
        trials: Optional[int] = typer.Option(None, help=TRIALS_HELP),
        workers: Optional[int] = typer.Option(None, help=WORKERS_HELP),
        seed: Optional[int] = typer.Option(None, help=SEED_HELP),
        out: Optional[Path] = typer.Option(None, help=OUT_HELP),
        force: bool = typer.Option(False, "--force", help=FORCE_HELP),
        resume: bool = typer.Option(False, "--resume", help=RESUME_HELP),
        as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
        sets: list[str] = typer.Option([], "--set", metavar="KEY=VALUE", help=SET_HELP),
        executor: str = typer.Option("local", "--executor", help=EXECUTOR_HELP),
        scheduler: Optional[str] = typer.Option(None, "--scheduler", help=SCHEDULER_HELP)):
    """Run every algorithm of a scenario config over Monte Carlo trials and write the tables."""
    _run_common(config, str(config), "run", trials, workers, seed, out, force, resume, as_json, sets, executor,
                scheduler)


@app.command()
def ablate(part: str = typer.Argument(..., help="Which ablation: astar (Table 3) or dwa (Table 4)."),
           trials: Optional[int] = typer.Option(None, help=TRIALS_HELP),
           workers: Optional[int] = typer.Option(None, help=WORKERS_HELP),
           seed: Optional[int] = typer.Option(None, help=SEED_HELP),
           out: Optional[Path] = typer.Option(None, help=OUT_HELP),
           force: bool = typer.Option(False, "--force", help=FORCE_HELP),
           resume: bool = typer.Option(False, "--resume", help=RESUME_HELP),
           as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
           sets: list[str] = typer.Option([], "--set", metavar="KEY=VALUE", help=SET_HELP),
           executor: str = typer.Option("local", "--executor", help=EXECUTOR_HELP),
           scheduler: Optional[str] = typer.Option(None, "--scheduler", help=SCHEDULER_HELP)):
    """Run an ablation study of the article (astar: Table 3, dwa: Table 4)."""
    ablations = _api().ABLATIONS
    if part not in ablations:
        raise InputError(f"ablate: unknown part {part[:40]!r} (choose from {', '.join(ablations)})")
    _run_common(ablations[part], f"ablate {part}", f"ablate {part}", trials, workers, seed, out, force, resume,
                as_json, sets, executor, scheduler)


@app.command()
def sweep(config: str = typer.Argument(..., help="A config file, or the name of a bundled config."),
          grid: Optional[list[str]] = typer.Option(None, "--grid", help="KEY=V1,V2,...: a config key and its values "
                                                                         "(YAML; split on top-level commas). Repeat "
                                                                         "for more keys: every combination runs."),
          set_: Optional[list[str]] = typer.Option(None, "--set", help="KEY=VALUE: change a key for every point."),
          trials: Optional[int] = typer.Option(None, help=TRIALS_HELP),
          workers: Optional[int] = typer.Option(None, help=WORKERS_HELP),
          seed: Optional[int] = typer.Option(None, help=SEED_HELP),
          vary_seeds: bool = typer.Option(False, "--vary-seeds", help="Give each point its own seeds (default: the "
                                                                      "same seeds at every point, for paired "
                                                                      "comparisons)."),
          out: Optional[Path] = typer.Option(None, help="Sweep folder (default: results/<config name>-sweep). Must be "
                                                        "missing or empty; a finished one is replaced only "
                                                        "with --force."),
          force: bool = typer.Option(False, "--force", help=FORCE_HELP),
          resume: bool = typer.Option(False, "--resume", help="Continue an interrupted sweep: skip the finished "
                                                              "points, resume the unfinished one."),
          figures: bool = typer.Option(True, "--figures/--no-figures", help="Draw each metric against each key."),
          as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
          executor: str = typer.Option("local", "--executor", help=EXECUTOR_HELP),
          scheduler: Optional[str] = typer.Option(None, "--scheduler", help=SCHEDULER_HELP)):
    """Run a config at every point of a parameter grid: one results folder per point, sweep.csv,
    sweep_summary.csv/.md and figures."""
    from soadwa_cli.experiments.executors import open_executor

    if trials is not None and trials < 1:
        raise InputError(f"--trials: must be at least 1, got {trials}")
    _compiled()
    with open_executor(executor, workers, scheduler) as session, ProgressReport() as report:
        result = _api().run_sweep(config, list(grid or []), list(set_ or []), out=out, trials=trials, seed=seed,
                                  workers=session.workers, executor=session.executor, vary_seeds=vary_seeds,
                                  progress=report.update, figures=figures, force=force, resume=resume, notify=_note,
                                  argv=sys.argv)
    _console(True).print(f"sweep of {len(result.points)} points, {len(result.table)} rows in {result.wall_time_s:.1f} s "
                         f"-> {result.out_dir}", markup=False, highlight=False)
    if as_json:
        _print_json({"status": "ok", "out_dir": str(result.out_dir), "wall_time_s": round(result.wall_time_s, 3),
                     "grid": [{"key": a.key, "values": list(a.values)} for a in result.axes],
                     "points": result.points, "rows": len(result.table), "resumed": result.resumed,
                     "points_skipped": result.points_skipped, "seeds": "varied" if vary_seeds else "shared",
                     "files": {"sweep": str(result.out_dir / "sweep.csv"),
                               "summary": str(result.out_dir / "sweep_summary.csv"),
                               "summary_md": str(result.out_dir / "sweep_summary.md"),
                               "figures": [str(p) for p in result.figures]}})


# ----------------------------------------------------------------------------- plan, simulate

MAP_HELP = ("Map file: .txt, .npy, MovingAI .map, ROS .yaml (+ its image), or a .png/.pgm image; or a bundled "
            "map name.")
CONFIG_SETTINGS_HELP = ("A config file or bundled config whose profile, robot, global_planner, dwa, simulation, "
                        "guidance and metrics sections apply.")
RESOLUTION_HELP = "Metres per cell (default: a ROS map's own, else 1)."
UNKNOWN_AS_HELP = "How a ROS map's unknown cells are planned: occupied (default) or free."
THRESHOLD_HELP = "Image maps: pixels darker than this brightness (0 black - 1 white) are occupied (default 0.5)."
PLOT_HELP = "Draw the map, the result and the outcome into this PNG file."
FRAME_HELP = ("How --start and --goal are read: cells (default: cell X,Y) or map (metres in the map's frame: the "
              "ROS origin of a ROS map, else the centre of cell (0, 0); the cell the point falls in is used).")


@app.command()
def plan(map: str = typer.Option(..., "--map", help=MAP_HELP),
         start: str = typer.Option(..., help="Start X,Y: a cell, or metres with --frame map."),
         goal: str = typer.Option(..., help="Goal X,Y: a cell, or metres with --frame map."),
         frame: str = typer.Option("cells", "--frame", help=FRAME_HELP),
         algorithm: str = typer.Option("improved_astar", help="astar, astar_pruned, improved_astar (or their _plus "
                                                              "variants)."),
         connectivity: Optional[int] = typer.Option(None, help="4 or 8 (default: the config's, else 4)."),
         robot_radius: Optional[float] = typer.Option(None, help="Robot radius in metres (default: the config's, "
                                                                 "else 0.3)."),
         resolution: Optional[float] = typer.Option(None, help=RESOLUTION_HELP),
         config: Optional[str] = typer.Option(None, "--config", help=CONFIG_SETTINGS_HELP),
         pruning: Optional[str] = typer.Option(None, help="turning_reconnect (the article profile's reading of its two passes), two_pass (the other reading) or shortest."),
         smoothing: Optional[str] = typer.Option(None, help="bspline (the article's) or curvature."),
         profile: Optional[str] = typer.Option(None, help="Method profile: article (default) or soadwa; it fills "
                                                          "in what the config leaves out."),
         sets: list[str] = typer.Option([], "--set", metavar="KEY=VALUE", help=SET_SINGLE_HELP),
         unknown_as: Optional[str] = typer.Option(None, "--unknown-as", help=UNKNOWN_AS_HELP),
         threshold: Optional[float] = typer.Option(None, help=THRESHOLD_HELP),
         plot: Optional[Path] = typer.Option(None, help=PLOT_HELP),
         as_json: bool = typer.Option(False, "--json", help="Print the result as JSON.")):
    """Plan one global path on a map and print its metrics (exit status 1 unless a path is found:
    no_path, curvature_unmet, ...)."""
    api = _api()
    _compiled()
    result = api.plan_once(map, api.parse_endpoint(start, "--start", frame), api.parse_endpoint(goal, "--goal", frame),
                           algorithm, connectivity, robot_radius, resolution, config=config, sets=tuple(sets),
                           pruning=pruning, smoothing=smoothing, profile=profile, unknown_as=unknown_as,
                           threshold=threshold, plot=plot, frame=frame)
    if as_json:
        _print_json(result)
    else:
        out = _console(False)
        out.print(f"status: {result['status']}  expanded: {result['expanded']}  "
                  f"time: {result['planning_time_s'] * 1000:.1f} ms", markup=False)
        for k, v in (result["metrics"] or {}).items():
            out.print(f"  {k}: {v:.3f}" if isinstance(v, float) else f"  {k}: {v}", markup=False)
    if "plot" in result:
        _console(True).print(f"wrote {result['plot']}", markup=False, highlight=False, soft_wrap=True)
    if result["status"] != "found":
        raise typer.Exit(1)


@app.command()
def simulate(config: Optional[str] = typer.Argument(None, help="A config file or bundled config name."),
             algorithm: str = typer.Option("soa_dwa", help="A closed-loop algorithm (dwa, soa_dwa, ...)."),
             trial: int = typer.Option(0, help="Trial index: its seed stream gives the perturbations."),
             scenario: Optional[str] = typer.Option(None, help="Scenario of the config (default: the first)."),
             map: Optional[str] = typer.Option(None, "--map", help="Instead of CONFIG: " + MAP_HELP),
             start: Optional[str] = typer.Option(None, help="With --map: start X,Y (a cell, or metres with --frame "
                                                            "map)."),
             goal: Optional[str] = typer.Option(None, help="With --map: goal X,Y (a cell, or metres with --frame "
                                                          "map)."),
             frame: str = typer.Option("cells", "--frame", help="With --map: " + FRAME_HELP),
             resolution: Optional[float] = typer.Option(None, help="With --map: " + RESOLUTION_HELP),
             settings: Optional[str] = typer.Option(None, "--config", help="With --map: " + CONFIG_SETTINGS_HELP),
             robot_radius: Optional[float] = typer.Option(None, help="Robot radius in metres (default: the "
                                                                     "config's, else 0.3)."),
             sets: list[str] = typer.Option([], "--set", metavar="KEY=VALUE", help=SET_SINGLE_HELP),
             unknown_as: Optional[str] = typer.Option(None, "--unknown-as", help="With --map: " + UNKNOWN_AS_HELP),
             threshold: Optional[float] = typer.Option(None, help="With --map: " + THRESHOLD_HELP),
             plot: Optional[Path] = typer.Option(None, help=PLOT_HELP),
             as_json: bool = typer.Option(False, "--json", help="Print the outcome and trajectory as JSON.")):
    """Run one closed-loop episode and print its outcome and metrics (exit status 1 unless the goal
    is reached)."""
    if (config is None) == (map is None):
        raise InputError("simulate: give either CONFIG or --map (with --start and --goal)")
    if settings is not None and map is None:
        raise InputError("--config: goes with --map (for a config's own scenario, give it as CONFIG)")
    api = _api()
    _compiled()
    result = api.simulate_once(config if map is None else settings, algorithm, trial, scenario, map,
                               api.parse_endpoint(start, "--start", frame) if start else None,
                               api.parse_endpoint(goal, "--goal", frame) if goal else None, resolution,
                               sets=tuple(sets), robot_radius=robot_radius, unknown_as=unknown_as,
                               threshold=threshold, plot=plot, frame=frame)
    if "plot" in result:
        _console(True).print(f"wrote {result['plot']}", markup=False, highlight=False, soft_wrap=True)
    if as_json:
        _print_json(result)
    else:
        out = _console(False)
        out.print(f"{result['algorithm']} on {result['scenario']}, trial {result['trial']}: "
                  f"{result['outcome']} {result['failure_reason'] or ''}".rstrip(), markup=False)
        for k, v in result["metrics"].items():
            if v is not None:
                out.print(f"  {k}: {v:.3f}" if isinstance(v, float) else f"  {k}: {v}", markup=False)
    if result["outcome"] != "reached":  # collision, stuck, timeout: a valid request, a negative outcome
        raise typer.Exit(1)


@app.command()
def bench(as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
          scale: bool = typer.Option(False, "--scale", help="The large-map targets (A* at 1000 x 1000 against "
                                     "pyastar2d, improved A*, episodes on 512 x 512 and 2000 x 2000 maps), each "
                                     "with its reference and pass/fail; several minutes.")):
    """Time the DWA step and a full SOA-DWA episode (median wall times on this machine)."""
    _compiled()
    if scale:
        from soadwa_cli.bench_scale import run_scale_bench

        results = run_scale_bench(progress=None if as_json else
                                  lambda case: _console(True).print(f"running {case} ...", markup=False))
        if as_json:
            _print_json(results)
            return
        out_console = _console(False)
        if results["install_hint"]:
            out_console.print(f"numba is not installed: the pure-Python A* was timed; {results['install_hint']}",
                              markup=False, highlight=False, soft_wrap=True)
        for row in results["targets"]:
            out_console.print(f"[{row['verdict']}] {row['target']}: {row['measured']} (limit {row['limit'] or '-'}; "
                              f"reference: {row['reference'] or '-'})", markup=False, highlight=False, soft_wrap=True)
        return
    from soadwa_cli.bench import run_bench

    figures = run_bench()
    if as_json:
        _print_json(figures)
        return
    out = _console(False)
    for key, label in (("dwa_step_default", f"default window ({figures['default_window']})"),
                       ("dwa_step_5x80", "5 x 80 window, 3.0 s horizon at 0.1 s")):
        out.print(f"DWA step, {label}: {figures[key + '_ms']:.3f} ms (numpy reference "
                  f"{figures[key + '_reference_ms']:.3f} ms, {figures[key + '_speedup']:.1f}x)")
    out.print(f"SOA-DWA episode on scenario2 with pedestrians: {figures['episode_s']:.3f} s "
              f"(numpy reference {figures['episode_reference_s']:.3f} s, {figures['episode_speedup']:.1f}x)")
    out.print(f"(median over {figures['steps_timed']} replayed steps with pedestrians in sensor range)")


# ----------------------------------------------------------------------------- stats, plot, reproduce

@app.command()
def stats(results: list[Path] = typer.Argument(..., help="A results folder or a trials.csv; or two or more of them "
                                                         "(compare runs); or one sweep folder (compare its points)."),
          reference: Optional[str] = typer.Option(None, help="One run: the reference algorithm, one of the table's "
                                                               "(default: soa_dwa, else improved_astar, else the "
                                                               "config's). Several runs: the reference run's label "
                                                               "(default: the first)."),
          alpha: float = typer.Option(0.05, help="Significance level for the 'significant' columns (0 < alpha < 1)."),
          out: Optional[Path] = typer.Option(None, help="Several runs: write stats_runs.csv and "
                                                        "stats_runs_success.csv into this folder."),
          as_json: bool = typer.Option(False, "--json", help="Print the tables as JSON on stdout.")):
    """ANOVA, Kruskal-Wallis, pairwise tests and success-rate tests; or the same algorithm across runs."""
    import pandas as pd

    from soadwa_cli.analysis.compare import compare_rich_tables, records
    from soadwa_cli.analysis.stats import stats_rich_table
    from soadwa_cli.analysis.sweeps import read_sweep

    if len(results) == 1 and not (results[0].is_dir() and read_sweep(results[0]) is not None):
        if out is not None:
            raise InputError("--out: only when comparing runs (two or more results folders)")
        anova_path, pairwise_path, ref = _api().stats_files(results[0], reference, alpha)
        success_path = anova_path.parent / "stats_success.csv"
        barn = _api().barn_files(results[0], reference, alpha)  # [] unless a BARN run
        anova, pairwise, success = (pd.read_csv(p) for p in (anova_path, pairwise_path, success_path))
        if as_json:
            _print_json({"status": "ok", "anova_file": str(anova_path), "pairwise_file": str(pairwise_path),
                         "success_file": str(success_path), "reference": ref, "alpha": alpha,
                         "anova": anova.astype(object).where(anova.notna(), None).to_dict(orient="records"),
                         "pairwise": pairwise.astype(object).where(pairwise.notna(), None).to_dict(orient="records"),
                         "success": records(success), "barn_files": [str(p) for p in barn]})
        else:
            _console(False).print(stats_rich_table(anova, pairwise))
        _console(True).print(f"wrote {anova_path}, {pairwise_path} and {success_path}", markup=False,
                             highlight=False)
        if barn:
            _console(True).print("wrote " + ", ".join(str(p) for p in barn), markup=False, highlight=False)
        return
    if out is not None and len(results) == 1:
        raise InputError("--out: a sweep's comparison is written into the sweep folder")
    result = _api().compare_runs(results, reference=reference, alpha=alpha, out=out)
    if as_json:
        _print_json({"status": "ok", "mode": result["mode"], "runs": result["runs"], "reference": result["reference"],
                     "alpha": alpha, "files": result["files"], "pairwise": records(result["pairwise"]),
                     "success": records(result["success"])})
    else:
        console = _console(False)
        for table in compare_rich_tables(result):
            console.print(table)
    if result["files"]:
        _console(True).print("wrote " + " and ".join(result["files"].values()), markup=False, highlight=False)


@app.command()
def reproduce(ctx: typer.Context, trials: Optional[int] = typer.Option(None, help="Trials per scenario (default: the configs' 30)."),
              workers: Optional[int] = typer.Option(None, help=WORKERS_HELP),
              quick: bool = typer.Option(False, "--quick", help="A small run for CI (3 trials per scenario)."),
              out: Path = typer.Option(Path("results/reproduction"), help="Output folder (missing or empty; a "
                                                                         "finished reproduction is replaced only "
                                                                         "with --force)."),
              force: bool = typer.Option(False, "--force", help=FORCE_HELP),
              resume: bool = typer.Option(False, "--resume", help="Continue an interrupted reproduction: skip the "
                                                                  "finished experiments, resume the unfinished one."),
              as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
              sets: list[str] = typer.Option([], "--set", metavar="KEY=VALUE",
                                             help=SET_HELP + " Applies to every experiment's config."),
              executor: str = typer.Option("local", "--executor", help=EXECUTOR_HELP),
              scheduler: Optional[str] = typer.Option(None, "--scheduler", help=SCHEDULER_HELP)):
    """Rerun every table of the article, its statistics and claims, and write a report."""
    from soadwa_cli.analysis.reproduce import reproduce as run_reproduction

    if trials is not None and trials < 1:
        raise InputError(f"--trials: must be at least 1, got {trials}")
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be at least 1, got {workers}")
    workers, run_reproduction = _with_executor(ctx, executor, workers, scheduler, run_reproduction)
    _compiled()
    with ProgressReport() as report:
        rep = run_reproduction(out, trials=trials, quick=quick, workers=workers, progress=report.update,
                               force=force, resume=resume, notify=_note, argv=sys.argv, sets=tuple(sets))
    summary = reproduction_json(rep)
    a, b = summary["claims"], summary["soadwa_claims"]
    _console(True).print(f"reproduction written to {rep.out_dir} in {rep.wall_time_s:.1f} s: {len(rep.comparison)} "
                         f"table cells compared; claims with the article's method: {a['hold']} hold, "
                         f"{a['do_not_hold']} do not, {a['undecided']} undecided; with soadwa's method "
                         f"({b['total']} claims): {b['hold']} hold, {b['do_not_hold']} do not, "
                         f"{b['undecided']} undecided (see report.md)", markup=False)
    if as_json:
        _print_json(reproduction_json(rep))


def reproduction_json(rep) -> dict:
    """The `soadwa reproduce --json` summary of a Reproduction: the claim tallies with the article's
    method and with soadwa's (`soadwa_claims`, over the claims soadwa's rows bear on)."""
    def verdict(value):
        return None if value is None or (isinstance(value, float) and value != value) else bool(value)

    verdicts = [{"claim": str(c.claim), "direction_holds": verdict(c.direction_holds),
                 "significant": verdict(c.significant), "weak": verdict(c.weak),
                 "soadwa_direction_holds": verdict(c.soadwa_direction_holds),
                 "soadwa_significant": verdict(c.soadwa_significant)} for c in rep.claims.itertuples(index=False)]

    def tally(key: str, rows: list) -> dict:
        held = sum(1 for v in rows if v[key] is True)
        not_held = sum(1 for v in rows if v[key] is False)
        return {"total": len(rows), "hold": held, "do_not_hold": not_held, "undecided": len(rows) - held - not_held}

    bears = [v for v, c in zip(verdicts, rep.claims.itertuples(index=False)) if isinstance(c.soadwa_our_algorithm, str)]
    return {"status": "ok", "out_dir": str(rep.out_dir), "wall_time_s": round(rep.wall_time_s, 3),
            "experiments": {name: str(folder) for name, folder in rep.folders.items()},
            "comparison_cells": len(rep.comparison),
            "claims": tally("direction_holds", verdicts),
            "soadwa_claims": tally("soadwa_direction_holds", bears),
            "claim_verdicts": verdicts}


@app.command()
def plot(results: Path = typer.Argument(..., help="A results folder (with trials.csv) written by run or ablate."),
         out: Optional[Path] = typer.Option(None, help="Folder for the PNGs (default: RESULTS/figures)."),
         trials: int = typer.Option(1, help="Trajectory figures for the first N kept trials of each scenario.")):
    """Draw trajectory figures and per-scenario box plots (PNG) from a results folder."""
    from soadwa_cli.analysis.plots import plot_results

    paths = plot_results(results, out_dir=out, trials=trials)
    where = out if out is not None else results / "figures"
    _console(False).print(f"{len(paths)} figure(s) written to {where}", markup=False, highlight=False,
                          soft_wrap=True)


# ----------------------------------------------------------------------------- algorithms

def _algorithm_line(spec: dict) -> list[str]:
    """Two lines of `soadwa algorithms`: the algorithm's slots, then its description."""
    glob = spec["global_method"] or (f"plugin {spec['global_planner_plugin']}" if spec["global_planner_plugin"]
                                    else "none")
    if spec["guidance"] is None:
        local = "none (global only)"
    elif spec["local_planner_plugin"]:
        local = f"plugin {spec['local_planner_plugin']}"
    else:
        local = "DWA: " + ", ".join(spec["terms"])
    parts = [f"global {glob}", f"guidance {spec['guidance'] or 'none'}", f"local {local}"]
    if spec["profile"]:
        parts.append(f"profile {spec['profile']}")
    for key in ("global_planner", "dwa", "global_planner_options", "local_planner_options"):
        if spec[key]:
            parts.append(f"{key} {json.dumps(spec[key], sort_keys=True)}")
    head = f"  {spec['name']:<22} " + "; ".join(parts)
    desc = spec["description"] + (f" (base: {spec['base']})" if spec.get("base") and
                                  spec["base"] not in spec["description"] else "")
    return [head] + ([f"  {'':<22} {desc}"] if desc else [])


@app.command()
def algorithms(config: Optional[str] = typer.Option(None, "--config", help="List this config's algorithms "
                                                                           "(built-in and its own) instead."),
               as_json: bool = typer.Option(False, "--json", help="Print the list as JSON.")):
    """List the built-in algorithms (or a config's) with their fields, and the installed planner plugins."""
    listing = _api().algorithm_listing(config)
    if as_json:
        _print_json({"status": "ok", **listing})
        return
    out = _console(False)
    where = f"algorithms of {listing['config_file']}" if config is not None else "built-in algorithms"
    out.print(f"{where}:", markup=False)
    for spec in listing["algorithms"]:
        for line in _algorithm_line(spec):
            out.print(line, markup=False)
    plugins = listing["plugins"]
    out.print(f"planner plugins installed (entry-point group {listing['entry_point_group']}): "
              + ("none" if not plugins else ""), markup=False)
    for name, target in plugins.items():
        out.print(f"  {name:<22} {target}", markup=False)


# ----------------------------------------------------------------------------- configs

@configs_app.callback()
def configs_list(ctx: typer.Context):
    """List the bundled configs and maps (names usable anywhere a config or map is asked for)."""
    if ctx.invoked_subcommand is not None:
        return
    out = _console(False)
    listing = _api().bundled_listing()
    out.print("configs (soadwa configs show NAME; soadwa configs copy NAME DEST):", markup=False)
    for item in listing["configs"]:
        out.print(f"  {item['name']:<24} {item['description']}", markup=False)
    out.print("maps:", markup=False)
    for item in listing["maps"]:
        out.print(f"  {item['name']:<24} {item['description']}", markup=False)


@configs_app.command("show")
def configs_show(name: str = typer.Argument(..., help="A bundled config or map name (see 'soadwa configs').")):
    """Print a bundled config (or map) as it is, to start a new config from."""
    sys.stdout.write(_api().bundled_text(name))
    sys.stdout.flush()


@configs_app.command("copy")
def configs_copy(name: str = typer.Argument(..., help="A bundled config or map name."),
                 dest: Path = typer.Argument(..., help="A file to create, or an existing folder to copy into."),
                 force: bool = typer.Option(False, "--force", help="Overwrite DEST if it exists.")):
    """Copy a bundled config (or map) to DEST; an existing file is kept unless --force."""
    written = _api().copy_bundled(name, dest, force=force)
    _console(True).print(f"copied {name} to {written}", markup=False, highlight=False)


# ----------------------------------------------------------------------------- maps

@maps_app.command("convert")
def maps_convert(src: str = typer.Argument(..., help="A map file in any readable format (see 'soadwa plan -h')."),
                 dest: Path = typer.Argument(..., help="The map to write: .yaml (ROS: with a .pgm beside it), .txt, "
                                                       ".npy or .map (MovingAI)."),
                 force: bool = typer.Option(False, "--force", help="Replace DEST (and its .pgm) if they exist."),
                 resolution: Optional[float] = typer.Option(None, help=RESOLUTION_HELP),
                 unknown_as: str = typer.Option("occupied", "--unknown-as",
                                                help="How unknown cells are written to formats without them."),
                 threshold: Optional[float] = typer.Option(None, help=THRESHOLD_HELP)):
    """Write a map in another format (by DEST's suffix), atomically; never over a file without --force."""
    written, notes = _api().convert_map(src, dest, force=force, resolution=resolution, unknown_as=unknown_as,
                                        threshold=threshold)
    for note in notes:
        _note(note)
    _console(True).print("wrote " + ", ".join(str(p) for p in written), markup=False, highlight=False,
                         soft_wrap=True)


@maps_app.command("info")
def maps_info(path: str = typer.Argument(..., help="A map file in any readable format, or a bundled map name."),
              resolution: Optional[float] = typer.Option(None, help=RESOLUTION_HELP),
              unknown_as: str = typer.Option("occupied", "--unknown-as", help=UNKNOWN_AS_HELP),
              threshold: Optional[float] = typer.Option(None, help=THRESHOLD_HELP),
              as_json: bool = typer.Option(False, "--json", help="Print one JSON object.")):
    """Show a map's size, resolution, origin, bounds and its occupied, free and unknown cells."""
    info = _api().map_info(path, resolution=resolution, unknown_as=unknown_as, threshold=threshold)
    if as_json:
        _print_json(info)
        return
    out = _console(False)
    b = info["bounds_m"]
    for line in (f"file: {info['file']} ({info['format']})",
                 f"size: {info['width']} x {info['height']} cells of {info['resolution_m']:g} m",
                 f"origin: cell (0, 0) centred at ({info['origin'][0]:g}, {info['origin'][1]:g}) m; ROS origin "
                 f"(lower-left corner) [{info['ros_origin'][0]:g}, {info['ros_origin'][1]:g}, 0]",
                 f"bounds: x {b['xmin']:g} .. {b['xmax']:g} m, y {b['ymin']:g} .. {b['ymax']:g} m",
                 f"occupied: {info['occupied_cells']} cells ({info['occupied_pct']:.1f} %)",
                 f"unknown: {info['unknown_cells']} cells ({info['unknown_pct']:.1f} %), planned as {unknown_as}",
                 f"free: {info['free_cells']} cells ({info['free_pct']:.1f} %)"):
        out.print(line, markup=False, highlight=False)


# ----------------------------------------------------------------------------- entry point

def _version(value: bool) -> None:
    if value:
        sys.stdout.write(f"soadwa {__version__}\n")
        raise typer.Exit(0)


@app.callback()
def _main_options(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                               help="Print the version and exit.")):
    """Rerunnable experiments for the SOA-DWA path-planning article."""


def _error_line(message: str) -> str:
    line = " ".join(str(message).split())
    return line if len(line) <= MAX_ERROR_CHARS else line[:MAX_ERROR_CHARS - 3] + "..."


def _interrupted_line(exc: Interrupted, argv: list[str]) -> str:
    from soadwa_cli.analysis.reporting import command_line

    if exc.total is None:
        return "interrupted"
    again = command_line(argv) + ("" if "--resume" in argv else " --resume")
    return f"interrupted: {exc.done} of {exc.total} trials done; resume with: {again}"


def _install_signal_handlers() -> dict:
    """SIGINT and SIGTERM raise Interrupted once; a second signal acts as the system's default."""
    previous = {}

    def handler(signum, frame):
        for sig in previous:
            signal.signal(sig, signal.SIG_DFL)
        raise Interrupted(signum)

    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:  # not the main thread: leave signals alone
        pass
    return previous


def main(argv: list[str] | None = None) -> None:
    """Run the CLI on `argv` (default: sys.argv[1:]) and exit with its status."""
    args = sys.argv[1:] if argv is None else list(argv)
    full = [sys.argv[0] if sys.argv else "soadwa", *args]
    previous = _install_signal_handlers()
    code = 0
    try:
        rv = app(args=args, prog_name="soadwa", standalone_mode=False)
        code = rv if isinstance(rv, int) else 0
    except InputError as exc:
        _console(True).print(f"error: {_error_line(exc)}", markup=False, highlight=False, soft_wrap=True)
        code = 2
    except Interrupted as exc:
        _console(True).print(_interrupted_line(exc, full), markup=False, highlight=False, soft_wrap=True)
        if "--json" in args and exc.total is not None:
            _print_json({"status": "interrupted", "done": exc.done, "total": exc.total, "checkpoint": exc.checkpoint})
        code = exc.exit_code
    except KeyboardInterrupt:
        _console(True).print("interrupted", markup=False)
        code = 130
    except (typer.Exit, SystemExit) as exc:
        code = getattr(exc, "exit_code", getattr(exc, "code", 0)) or 0
    except BrokenExecutor as exc:
        _console(True).print(f"error: a worker process died unexpectedly ({_error_line(exc)}); the finished trials "
                             "are kept: run the same command with --resume", markup=False, soft_wrap=True)
        code = 1
    except MemoryError:
        _console(True).print("error: out of memory; try a smaller map, fewer --workers, or see SOADWA_MAX_MEMORY_GB",
                             markup=False)
        code = 2
    except Exception as exc:
        # Usage errors (missing option, bad number) come from the click that typer bundles.
        if hasattr(exc, "show") and hasattr(exc, "exit_code"):
            exc.show()
            code = 2
        elif isinstance(exc, OSError):
            where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
            _console(True).print(f"error: {_error_line((exc.strerror or str(exc)) + where)}", markup=False)
            code = 2
        elif os.environ.get("SOADWA_DEBUG"):
            raise
        else:  # a bug of ours: one line, not a traceback (SOADWA_DEBUG=1 shows it)
            _console(True).print(f"internal error: {type(exc).__name__}: {_error_line(exc)} (a bug in soadwa "
                                 f"{__version__}; SOADWA_DEBUG=1 shows the traceback)", markup=False, soft_wrap=True)
            code = 3
    finally:
        for sig, old in previous.items():
            try:
                signal.signal(sig, old)
            except (ValueError, TypeError):
                pass
    sys.exit(code)
