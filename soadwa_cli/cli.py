"""The `soadwa` command line: a thin layer over :mod:`soadwa_cli.api`.

Bad input (InputError) prints one line on stderr and exits with status 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from soadwa_cli import api
from soadwa_cli.errors import InputError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Rerunnable experiments for the SOA-DWA path-planning article.")
console = Console(stderr=True)
out_console = Console()


def _progress():
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=console, transient=False, disable=not console.is_terminal)


def _run_with_progress(config, label: str, **kwargs):
    with _progress() as bar:
        task = bar.add_task(label, total=None)
        run, out_dir = api.run_config(config, progress=lambda done, total: bar.update(task, completed=done,
                                                                                        total=total), **kwargs)
    console.print(f"[green]{run.config.name}[/green]: {len(run.trials)} rows in {run.wall_time_s:.2f} s "
                  f"({run.workers} worker(s)) -> {out_dir}")
    return run, out_dir


@app.command()
def run(config: str = typer.Argument(..., help="A config file, or the name of a bundled config under configs/."),
        trials: Optional[int] = typer.Option(None, help="Trials per scenario (overrides the config)."),
        workers: Optional[int] = typer.Option(None, help="Worker processes (default: all cores)."),
        seed: Optional[int] = typer.Option(None, help="Base seed (overrides the config)."),
        out: Optional[Path] = typer.Option(None, help="Results folder (default: results/<config name>).")):
    """Run every algorithm of a scenario config over Monte Carlo trials and write the tables."""
    _run_with_progress(config, str(config), trials=trials, workers=workers, seed=seed, out=out, command="run")


@app.command()
def ablate(part: str = typer.Argument(..., help="Which ablation: astar (Table 3) or dwa (Table 4)."),
           trials: Optional[int] = typer.Option(None), workers: Optional[int] = typer.Option(None),
           seed: Optional[int] = typer.Option(None), out: Optional[Path] = typer.Option(None)):
    """Run an ablation study of the article (astar: Table 3, dwa: Table 4)."""
    if part not in api.ABLATIONS:
        raise InputError(f"ablate: unknown part {part!r} (choose from {', '.join(api.ABLATIONS)})")
    _run_with_progress(api.ABLATIONS[part], f"ablate {part}", trials=trials, workers=workers, seed=seed, out=out,
                       command=f"ablate {part}")


@app.command()
def plan(map: str = typer.Option(..., "--map", help="Map file (.txt, .npy, MovingAI .map) or bundled map name."),
         start: str = typer.Option(..., help="Start cell X,Y."), goal: str = typer.Option(..., help="Goal cell X,Y."),
         algorithm: str = typer.Option("improved_astar", help="astar, astar_pruned or improved_astar."),
         connectivity: int = typer.Option(4, help="4 or 8."),
         robot_radius: float = typer.Option(0.3, help="Robot radius in metres."),
         resolution: float = typer.Option(1.0, help="Metres per cell."),
         as_json: bool = typer.Option(False, "--json", help="Print the result as JSON.")):
    """Plan one global path on a map and print its metrics."""
    if algorithm not in ("astar", "astar_pruned", "improved_astar"):
        raise InputError(f"--algorithm: expected astar, astar_pruned or improved_astar, got {algorithm!r}")
    if connectivity not in (4, 8):
        raise InputError(f"--connectivity: expected 4 or 8, got {connectivity}")
    result = api.plan_once(map, api.parse_cell(start, "--start"), api.parse_cell(goal, "--goal"), algorithm,
                           connectivity, robot_radius, resolution)
    if as_json:
        out_console.print_json(json.dumps(result))
        return
    out_console.print(f"status: {result['status']}  expanded: {result['expanded']}  "
                      f"time: {result['planning_time_s'] * 1000:.1f} ms")
    for k, v in (result["metrics"] or {}).items():
        out_console.print(f"  {k}: {v:.3f}" if isinstance(v, float) else f"  {k}: {v}")


@app.command()
def simulate(config: Optional[str] = typer.Argument(None, help="A config file or bundled config name."),
             algorithm: str = typer.Option("soa_dwa", help="A closed-loop algorithm (dwa, soa_dwa, ...)."),
             trial: int = typer.Option(0, help="Trial index: its seed stream gives the perturbations."),
             scenario: Optional[str] = typer.Option(None, help="Scenario of the config (default: the first)."),
             map: Optional[str] = typer.Option(None, "--map", help="Instead of a config: a map file."),
             start: Optional[str] = typer.Option(None, help="With --map: start cell X,Y."),
             goal: Optional[str] = typer.Option(None, help="With --map: goal cell X,Y."),
             resolution: float = typer.Option(1.0, help="With --map: metres per cell."),
             as_json: bool = typer.Option(False, "--json", help="Print the outcome and trajectory as JSON.")):
    """Run one closed-loop episode and print its outcome and metrics."""
    if (config is None) == (map is None):
        raise InputError("simulate: give either CONFIG or --map (with --start and --goal)")
    result = api.simulate_once(config, algorithm, trial, scenario, map,
                               api.parse_cell(start, "--start") if start else None,
                               api.parse_cell(goal, "--goal") if goal else None, resolution)
    if as_json:
        out_console.print_json(json.dumps(result))
        return
    out_console.print(f"{result['algorithm']} on {result['scenario']}, trial {result['trial']}: "
                      f"{result['outcome']} {result['failure_reason'] or ''}".rstrip())
    for k, v in result["metrics"].items():
        if v is not None:
            out_console.print(f"  {k}: {v:.3f}" if isinstance(v, float) else f"  {k}: {v}")


@app.command()
def bench(as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
          scale: bool = typer.Option(False, "--scale", help="The large-map targets (A* at 1000 x 1000 against "
                                     "pyastar2d, improved A*, episodes on 512 x 512 and 2000 x 2000 maps), each "
                                     "with its reference and pass/fail; several minutes.")):
    """Time the DWA step and a full SOA-DWA episode (median wall times on this machine)."""
    if scale:
        from soadwa_cli.bench_scale import run_scale_bench

        results = run_scale_bench(progress=None if as_json else lambda case: console.print(f"running {case} ..."))
        if as_json:
            out_console.print_json(json.dumps(results))
            return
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
        out_console.print_json(json.dumps(figures))
        return
    out_console.print(f"DWA step, default window ({figures['default_window']}): {figures['dwa_step_default_ms']:.3f} ms")
    out_console.print(f"DWA step, 5 x 80 window, 3.0 s horizon at 0.1 s: {figures['dwa_step_5x80_ms']:.3f} ms")
    out_console.print(f"SOA-DWA episode on scenario2 with pedestrians: {figures['episode_s']:.3f} s")
    out_console.print(f"(median over {figures['steps_timed']} replayed steps with pedestrians in sensor range)")


@app.command()
def stats(results: Path = typer.Argument(..., help="A results folder or a trials.csv."),
          reference: Optional[str] = typer.Option(None, help="Reference algorithm (default: soa_dwa, else "
                                                               "improved_astar, else the config's)."),
          alpha: float = typer.Option(0.05, help="Significance level for the 'significant' columns.")):
    """ANOVA, Kruskal-Wallis and pairwise tests (Welch, paired t, Mann-Whitney, Wilcoxon; Holm)."""
    import pandas as pd

    from soadwa_cli.analysis.stats import stats_rich_table, write_stats

    if reference is None:
        reference = api.configured_reference(results)
    anova_path, pairwise_path = write_stats(results, reference=reference, alpha=alpha)
    out_console.print(stats_rich_table(pd.read_csv(anova_path), pd.read_csv(pairwise_path)))
    console.print(f"wrote {anova_path} and {pairwise_path}")


@app.command()
def reproduce(trials: Optional[int] = typer.Option(None, help="Trials per scenario (default: the configs' 30)."),
              workers: Optional[int] = typer.Option(None, help="Worker processes (default: all cores)."),
              quick: bool = typer.Option(False, "--quick", help="A small run for CI (3 trials per scenario)."),
              out: Path = typer.Option(Path("results/reproduction"), help="Output folder.")):
    """Rerun every table of the article, its statistics and claims, and write a report."""
    from soadwa_cli.analysis.reproduce import reproduce as run_reproduction

    if trials is not None and trials < 1:
        raise InputError(f"--trials: must be at least 1, got {trials}")
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be at least 1, got {workers}")
    with _progress() as bar:
        tasks = {}

        def progress(label, done, total):
            if label not in tasks:
                tasks[label] = bar.add_task(label, total=total)
            bar.update(tasks[label], completed=done, total=total)

        rep = run_reproduction(out, trials=trials, quick=quick, workers=workers, progress=progress)
    held = int((rep.claims["direction_holds"] == True).sum())  # noqa: E712
    not_held = int((rep.claims["direction_holds"] == False).sum())  # noqa: E712
    console.print(f"reproduction written to {rep.out_dir} in {rep.wall_time_s:.1f} s: {len(rep.comparison)} table "
                  f"cells compared; claims: {held} hold, {not_held} do not, "
                  f"{len(rep.claims) - held - not_held} undecided (see report.md)")


@app.command()
def plot(results: Path = typer.Argument(..., help="A results folder (with trials.csv) written by run or ablate."),
         out: Optional[Path] = typer.Option(None, help="Folder for the PNGs (default: RESULTS/figures)."),
         trials: int = typer.Option(1, help="Trajectory figures for the first N kept trials of each scenario.")):
    """Draw trajectory figures and per-scenario box plots (PNG) from a results folder."""
    from soadwa_cli.analysis.plots import plot_results

    paths = plot_results(results, out_dir=out, trials=trials)
    where = out if out is not None else results / "figures"
    out_console.print(f"{len(paths)} figure(s) written to {where}", markup=False, highlight=False, soft_wrap=True)


def main() -> None:
    try:
        app(standalone_mode=False)
    except InputError as exc:
        console.print(f"error: {exc}", markup=False, highlight=False, soft_wrap=True)
        sys.exit(2)
    except (typer.Exit, SystemExit) as exc:
        code = getattr(exc, "exit_code", getattr(exc, "code", 0))
        sys.exit(code or 0)
    except KeyboardInterrupt:
        console.print("interrupted: no results were written for the unfinished run", markup=False)
        sys.exit(130)
    except Exception as exc:
        # Usage errors (missing option, bad number) come from the click that typer bundles.
        if hasattr(exc, "show") and hasattr(exc, "exit_code"):
            exc.show()
            sys.exit(2)
        raise
