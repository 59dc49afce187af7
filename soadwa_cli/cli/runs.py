"""The commands that run experiments into a results folder: run, ablate, sweep, reproduce and sensitivity."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

from soadwa_cli.cli.console import ProgressReport, make_console, note, print_json
from soadwa_cli.cli.library import ensure_compiled, load_api
from soadwa_cli.cli.options import (EXECUTOR_HELP, FORCE_HELP, JSON_HELP, OUT_HELP, RESUME_HELP, SCHEDULER_HELP,
                                    SEED_HELP, SET_HELP, TRIALS_HELP, WORKERS_HELP)
from soadwa_cli.errors import InputError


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

    ensure_compiled()
    with open_executor(executor, workers, scheduler) as session, ProgressReport() as report:
        run, out_dir = load_api().run_config(config, trials=trials, workers=session.workers, seed=seed, out=out,
                                          command=command, force=force, resume=resume, notify=note, argv=sys.argv,
                                          executor=session.executor,
                                          progress=lambda done, total: report.update(label, done, total),
                                          sets=tuple(sets or ()))
    make_console(True).print(f"{run.config.name}: {len(run.trials)} rows in {run.wall_time_s:.2f} s "
                             f"({run.workers} worker(s)) -> {out_dir}", markup=False, highlight=False)
    if as_json:
        print_json(_summary_json(run, out_dir, command))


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
    ablations = load_api().ABLATIONS
    if part not in ablations:
        raise InputError(f"ablate: unknown part {part[:40]!r} (choose from {', '.join(ablations)})")
    _run_common(ablations[part], f"ablate {part}", f"ablate {part}", trials, workers, seed, out, force, resume,
                as_json, sets, executor, scheduler)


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
    ensure_compiled()
    with open_executor(executor, workers, scheduler) as session, ProgressReport() as report:
        result = load_api().run_sweep(config, list(grid or []), list(set_ or []), out=out, trials=trials, seed=seed,
                                      workers=session.workers, executor=session.executor, vary_seeds=vary_seeds,
                                      progress=report.update, figures=figures, force=force, resume=resume, notify=note,
                                      argv=sys.argv)
    make_console(True).print(f"sweep of {len(result.points)} points, {len(result.table)} rows in "
                             f"{result.wall_time_s:.1f} s -> {result.out_dir}", markup=False, highlight=False)
    if as_json:
        print_json({"status": "ok", "out_dir": str(result.out_dir), "wall_time_s": round(result.wall_time_s, 3),
                    "grid": [{"key": a.key, "values": list(a.values)} for a in result.axes],
                    "points": result.points, "rows": len(result.table), "resumed": result.resumed,
                    "points_skipped": result.points_skipped, "seeds": "varied" if vary_seeds else "shared",
                    "files": {"sweep": str(result.out_dir / "sweep.csv"),
                              "summary": str(result.out_dir / "sweep_summary.csv"),
                              "summary_md": str(result.out_dir / "sweep_summary.md"),
                              "figures": [str(p) for p in result.figures]}})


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
              scheduler: Optional[str] = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
              readings: bool = typer.Option(False, "--readings",
                                            help="Then every claim under every defensible reading of what the "
                                                 "article leaves open (as `soadwa sensitivity`, reusing the "
                                                 "reproduction's trials): sensitivity/ and a section of report.md."),
              field_planners: bool = typer.Option(False, "--field-planners",
                                                  help="Also run the scenarios of Tables 5 and 6 with nav2's planners "
                                                       "(NavFn, Theta*, DWB, MPPI, RPP) beside SOA-DWA (configs "
                                                       "table5_field, table6_field), as experiments of their own "
                                                       "with their summaries and paired tests against soa_dwa; the "
                                                       "article's tables, rows and verdicts are unchanged.")):
    """Rerun every table of the article, its statistics and claims, and write a report."""
    from soadwa_cli.analysis.reproduce import reproduce as run_reproduction

    if trials is not None and trials < 1:
        raise InputError(f"--trials: must be at least 1, got {trials}")
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be at least 1, got {workers}")
    workers, run_reproduction = _with_executor(ctx, executor, workers, scheduler, run_reproduction)
    ensure_compiled()
    with ProgressReport() as report:
        rep = run_reproduction(out, trials=trials, quick=quick, workers=workers, progress=report.update,
                               force=force, resume=resume, notify=note, argv=sys.argv, sets=tuple(sets),
                               field_planners=field_planners)
    summary = reproduction_json(rep)
    a, b = summary["claims"], summary["soadwa_claims"]
    split = (f" (trials {rep.trials_wall_s:.1f} s, then {rep.after_trials_s:.1f} s)"
             if rep.after_trials_s is not None else "")
    make_console(True).print(f"reproduction written to {rep.out_dir} in {rep.wall_time_s:.1f} s{split}: {len(rep.comparison)} "
                             f"table cells compared; claims with the article's method: {a['hold']} hold, "
                             f"{a['do_not_hold']} do not, {a['undecided']} undecided; with soadwa's method "
                             f"({b['total']} claims): {b['hold']} hold, {b['do_not_hold']} do not, "
                             f"{b['undecided']} undecided (see report.md)", markup=False)
    sens = None
    if readings:
        from soadwa_cli.analysis.reproduce_readings import add_readings

        with ProgressReport() as report:
            sens = add_readings(rep, trials=trials, quick=quick, workers=workers,
                                executor=run_reproduction.keywords.get("executor"), sets=tuple(sets),
                                progress=report.update, notify=note, argv=sys.argv)
        classes = sens.classes["class"].value_counts().to_dict()
        make_console(True).print(f"readings written to {rep.out_dir / 'sensitivity'} in {sens.wall_time_s:.1f} s: "
                                 f"{len(sens.specifications)} specifications; "
                                 + ", ".join(f"{v} {k}" for k, v in classes.items()), markup=False)
    if as_json:
        summary = reproduction_json(rep)
        if sens is not None:
            summary["readings"] = {"classes": sens.classes["class"].value_counts().to_dict(),
                                   "wall_time_s": round(sens.wall_time_s, 3), "claims": sens.classes.to_dict("records")}
        print_json(summary)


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
    def seconds(value):
        return None if value is None else round(value, 3)

    return {"status": "ok", "out_dir": str(rep.out_dir), "wall_time_s": round(rep.wall_time_s, 3),
            "trials_wall_s": seconds(rep.trials_wall_s), "after_trials_s": seconds(rep.after_trials_s),
            "experiments": {name: str(folder) for name, folder in rep.folders.items()},
            "comparison_cells": len(rep.comparison),
            "claims": tally("direction_holds", verdicts),
            "soadwa_claims": tally("soadwa_direction_holds", bears),
            "claim_verdicts": verdicts}


def sensitivity(ctx: typer.Context,
                trials: Optional[int] = typer.Option(None, help="Trials per scenario (default: the configs' 30)."),
                workers: Optional[int] = typer.Option(None, help=WORKERS_HELP),
                out: Path = typer.Option(Path("results/sensitivity"), help=OUT_HELP),
                details: Optional[str] = typer.Option(None, "--details", metavar="A,B,...",
                                                      help="Only these details of the registry (default: all; "
                                                           "see readings.csv of a run)."),
                factorial: bool = typer.Option(True, "--factorial/--no-factorial",
                                               help="Also every combination of the readings of the details that "
                                                    "change the most verdicts."),
                force: bool = typer.Option(False, "--force", help=FORCE_HELP),
                as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
                sets: list[str] = typer.Option([], "--set", metavar="KEY=VALUE",
                                               help=SET_HELP + " Applies to every specification."),
                executor: str = typer.Option("local", "--executor", help=EXECUTOR_HELP),
                scheduler: Optional[str] = typer.Option(None, "--scheduler", help=SCHEDULER_HELP)):
    """Every claim of the article under every defensible reading of the details it leaves open."""
    from soadwa_cli.analysis.sensitivity import sensitivity as run_sensitivity

    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be at least 1, got {workers}")
    chosen = [d.strip() for d in details.split(",") if d.strip()] if details else None
    workers, run_sensitivity = _with_executor(ctx, executor, workers, scheduler, run_sensitivity)
    ensure_compiled()
    with ProgressReport() as report:
        res = run_sensitivity(out, trials=trials, workers=workers, details=chosen, factorial=factorial,
                              sets=tuple(sets), force=force, progress=report.update, notify=note, argv=sys.argv)
    classes = res.classes["class"].value_counts().to_dict()
    c = res.counts
    make_console(True).print(f"sensitivity written to {out} in {res.wall_time_s:.1f} s: {len(res.specifications)} "
                             f"specifications, {c.trials_run} trials run, {c.trials_reused} reused; "
                             + ", ".join(f"{v} {k}" for k, v in classes.items()) + " (see sensitivity.md)",
                             markup=False)
    if as_json:
        print_json({"status": "ok", "out_dir": str(out), "wall_time_s": round(res.wall_time_s, 3),
                    "specifications": len(res.specifications), "trials_run": c.trials_run,
                    "trials_reused": c.trials_reused, "classes": classes, "factorial_details": res.factorial,
                    "claims": res.classes.to_dict("records")})
