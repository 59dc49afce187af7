"""`soadwa reproduce`: every table of the article, its statistics and its claims, from our runs.

For each experiment (Tables 1, 3, 4, 5, 6, Figure 15 and two experiments beyond the article: local
minima, and crowds against density, :func:`~soadwa_cli.analysis.crowd_report.crowd_section`)
this runs the bundled config into its own results folder, writes its statistics, draws its
figures, and then compares (see :mod:`soadwa_cli.analysis.claims` for the rules):

* ``comparison.csv``: every cell of the article's tables beside our value (mean, std, n, success
  rate) and the difference in percent, ``100 (ours - paper) / paper``, for the article's method
  and, where a run has them, for soadwa's ``*_plus`` rows;
* ``claims.csv``: every claim of the article with its change in percent, ours, whether the
  direction holds, whether it is significant, the success rates it rests on, and the same with
  soadwa's method (``soadwa_*`` columns);
* ``report.md``: one page with the tables, the claims and the reasons of those that fail, every
  figure, and the parameters.

The report's text is written by :mod:`soadwa_cli.analysis.report`; this module runs the experiments.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from pathlib import Path
from typing import Callable

import pandas as pd

from soadwa_cli import __version__
from soadwa_cli.analysis.claims import compare_tables, evaluate_claims, method_views
from soadwa_cli.analysis.paper import TABLE_CONFIGS
from soadwa_cli.analysis.report import report_markdown, report_parts
from soadwa_cli.analysis.reporting import git_commit, package_sha256, package_versions
from soadwa_cli.analysis.reproduction import (CROWD_EXPERIMENT, EXPERIMENTS, FIELD_EXPERIMENTS,
                                              FIELD_PLANNER_ALGORITHMS, QUICK_REASON, QUICK_SCENARIOS,
                                              PLOT_LATER, QUICK_TRIALS, Reproduction)
from soadwa_cli.analysis.stats import read_and_compute, write_stats_tables
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.runner import make_executor, stop_executor
from soadwa_cli.fileio import atomic_write_csv, atomic_write_text


def experiment_config(name: str, sets: tuple[str, ...] = (), trials: int | None = None, quick: bool = False,
                      field_planners: bool = False):
    """The config an experiment of the reproduction runs: the bundled one with `sets` and
    `trials`; with `quick`, only its :data:`QUICK_SCENARIOS` (those the config still has); the
    crowd experiment without nav2's controllers (:data:`FIELD_PLANNER_ALGORITHMS`) unless
    `field_planners`."""
    cfg = _experiment_config(name, sets, trials, quick)
    if name == CROWD_EXPERIMENT and not field_planners:
        from soadwa_cli.experiments.config import without_algorithms

        cfg = without_algorithms(cfg, FIELD_PLANNER_ALGORITHMS)
    return cfg


def _experiment_config(name: str, sets: tuple[str, ...], trials: int | None, quick: bool):
    from dataclasses import replace

    from soadwa_cli.experiments.config import keep_scenarios, map_notes, validate_scenario

    if not (quick and name in QUICK_SCENARIOS):
        return load_config(name, overrides=sets).with_overrides(trials=trials)
    cfg = load_config(name, validate_maps=False, overrides=sets).with_overrides(trials=trials)
    have = {sc.name for sc in cfg.scenarios}
    keep = [n for n in QUICK_SCENARIOS[name] if n in have]
    if keep:
        cfg = keep_scenarios(cfg, keep, QUICK_REASON)
    for i, sc in enumerate(cfg.scenarios):  # only the scenarios that run are validated (as load_config would)
        validate_scenario(cfg, sc, f"scenarios[{cfg.written_index(i)}]")
    return replace(cfg, notes=map_notes(cfg))


# the experiments that the comparison and the claims read (their method views are made)
CLAIMED = frozenset(TABLE_CONFIGS.values())


def experiment_statistics(folder: Path, reference: str | None, alpha: float, memo=None, views: bool = True) -> dict:
    """Write an experiment's stats_anova.csv and stats_pairwise.csv (as ``soadwa stats`` does) and
    return the views its claims read (:func:`~soadwa_cli.analysis.claims.method_views`; with
    `views` False, none), which take those statistics for the article view instead of computing
    them again. `memo` holds test rows computed while the trials ran
    (:mod:`~soadwa_cli.analysis.scenario_jobs`)."""
    return _statistics(folder, reference, alpha, memo, views)[1]


def _statistics(folder: Path, reference: str | None, alpha: float, memo, views: bool) -> tuple[pd.DataFrame, dict]:
    """:func:`experiment_statistics` and the trials it read."""
    trials, anova, pairwise = read_and_compute(folder, reference=reference, alpha=alpha, memo=memo)
    write_stats_tables(folder, anova, pairwise)
    return trials, (method_views(trials, reference, alpha, stats=(anova, pairwise), memo=memo) if views else {})


def reproduce(out: str | Path = "results/reproduction", trials: int | None = None, quick: bool = False,
              workers: int | None = None, executor: Executor | None = None, alpha: float = 0.05,
              progress: Callable[[str, int, int], None] | None = None, figures: bool = True, *,
              force: bool = False, resume: bool = False, notify: Callable[[str], None] | None = None,
              argv: list[str] | None = None, sets: tuple[str, ...] | list[str] = (),
              field_planners: bool = False) -> Reproduction:
    """Run every experiment into one results folder `out` (staged, locked and placed like a run's,
    see :mod:`soadwa_cli.outputs`). Each experiment is checkpointed in the staging folder as it
    runs and recorded when its statistics and figures are done; with `resume`, an interrupted
    reproduction skips the finished experiments and continues the unfinished one from its
    checkpoint. An interrupt raises :class:`~soadwa_cli.errors.Interrupted` counting the trials
    of all experiments. `sets` (``KEY=VALUE``, as ``--set``) change every experiment's config
    and are recorded in each manifest and the reproduction's. With `field_planners`, the
    :data:`~soadwa_cli.analysis.reproduction.FIELD_EXPERIMENTS` run after the others (the scenarios
    of Tables 5 and 6 with nav2's planners beside SOA-DWA), each with its summary, statistics and a
    section of the report; the article's tables, comparison and claims are the same without them."""
    import json

    from concurrent.futures import ProcessPoolExecutor

    from soadwa_cli.analysis.differences import planned_turning
    from soadwa_cli.analysis.reporting import ResultHelp, command_line, write_manifest
    from soadwa_cli.analysis.runs import folder_state, run_into, total_trials
    from soadwa_cli.analysis.scenario_jobs import ScenarioJobs, experiment_figures, report_parts_job
    from soadwa_cli.errors import Interrupted
    from soadwa_cli.experiments.checkpoint import count_finished, fingerprint
    from soadwa_cli.experiments.executors import describe_executor
    from soadwa_cli.fileio import atomic_write_json
    from soadwa_cli.outputs import INTERNAL, MANIFEST, ResultsFolder

    n_trials = trials if trials is not None else (QUICK_TRIALS if quick else None)
    t0 = time.perf_counter()
    out = Path(out)
    say = notify or (lambda message: None)
    sets = tuple(sets)
    experiments = EXPERIMENTS + (FIELD_EXPERIMENTS if field_planners else [])
    configs = [(label, name, experiment_config(name, sets, n_trials, quick, field_planners))
               for label, name in experiments]
    from soadwa_cli.experiments.config import skipped_note

    for _, _, cfg in configs:
        if skipped_note(cfg):  # unavailable_models: skip left scenarios out (orca without pyrvo)
            say(skipped_note(cfg))
        for line in cfg.notes:  # an image map read at the assumed 1 m per cell
            say(line)
    total = sum(total_trials(cfg) for _, _, cfg in configs)
    prints = {name: fingerprint(cfg, cfg.keep_trajectories) for _, name, cfg in configs}
    own_print = json.dumps({"experiments": prints, "alpha": alpha, "figures": figures}, sort_keys=True)
    folders, references = {}, {}
    done_trials, skipped, running = 0, 0, None
    trials_end = [t0]  # when the last trial so far ended: the split of the wall time

    def report_progress(label: str, done: int, tot: int) -> None:
        if done >= tot:
            trials_end[0] = time.perf_counter()
        if progress:
            progress(label, done, tot)
    with ResultsFolder(out, force=force, resume=resume, notify=say) as rf:
        stage = rf.stage
        state, state_path = folder_state(rf, "reproduce.json", own_print, {"finished": {}}, "reproduction",
                                         "with other settings (trials, quick or the configs differ)", resume, say)
        own = executor is None
        pool = make_executor(workers) if own else executor
        # An experiment's statistics and the views its claims read are made on one thread of this
        # process, and its figures by a worker, while the workers run the next experiment's trials
        # (they would idle otherwise); an experiment counts as finished, for --resume, once they
        # are written. With a process pool of our own, its workers also make them scenario by
        # scenario while its own trials run (scenario_jobs), and they are then mostly taken from
        # there.
        early = own and isinstance(pool, ProcessPoolExecutor)
        finisher = ThreadPoolExecutor(max_workers=1, thread_name_prefix="soadwa-figures")
        pending: dict = {}
        claim_views: dict = {}  # name -> future of claims.method_views of its trials
        frames: dict = {}  # name -> its trials.csv, read once (on the finisher thread)
        parts_jobs: dict = {}  # name -> the future of its report parts, made by a worker from trials.csv's text
        parts: dict = {}  # name -> its report parts (report.report_parts), as finish() got them

        def trials_written(label: str, name: str, cfg) -> Callable[[str], None]:
            """write_results' call once an experiment's trials.csv is written: its report parts to a worker."""
            def submit(text: str) -> None:
                try:
                    parts_jobs[name] = pool.submit(report_parts_job, text, label, name, cfg.as_dict())
                except Exception:  # then made on the finisher thread
                    pass
            return submit

        def views_only(name: str, cfg) -> dict:
            """The claims' views of an experiment finished before a --resume (its files are written)."""
            frames[name] = pd.read_csv(stage / name / "trials.csv")
            return method_views(frames[name], cfg.reference_algorithm, alpha) if name in CLAIMED else {}

        def finish(label: str, name: str, cfg, views: Future, jobs: ScenarioJobs | None) -> list | Future:
            """Statistics, then figures, so that an experiment is finished or not. The views are
            handed over as soon as they exist (the claims need not wait for figures). Returns the
            figures drawn, or the future of their drawing by a worker of our own pool: drawn there
            between trials, not on this process's cores beside the workers, and several
            experiments' at once once the trials are done (a cluster's workers may not see this
            folder: then here). What its scenario `jobs` made is taken where it is the same. Its
            report parts are made last, while its figures are drawn."""
            folder = stage / name
            try:
                memo, drawn = jobs.collect() if jobs is not None else (None, None)
                frames[name], made = _statistics(folder, cfg.reference_algorithm, alpha, memo, name in CLAIMED)
                views.set_result(made)
            except BaseException as exc:
                views.set_exception(exc)
                raise
            per_scenario = name not in PLOT_LATER
            drawing = [] if not figures else (pool.submit(experiment_figures, folder, drawn, per_scenario) if own
                                              else experiment_figures(folder, per_scenario=per_scenario))
            try:  # made by a worker since trials.csv was written, else here
                job = parts_jobs.pop(name, None)
                made = job.result() if job is not None else report_parts(label, name, frames[name], None, cfg.as_dict())
                if name in CLAIMED:
                    made["planned"] = planned_turning({name: folder})
                parts[name] = made
            except Exception:  # only saves the report work: it makes them again, and says what failed
                pass
            return drawing

        claimed_here = [name for _, name, _ in configs if name in CLAIMED]
        verdicts: list[Future] = []  # the comparison and the claims, once the experiments they read are done

        def compare_and_claim() -> tuple[pd.DataFrame, pd.DataFrame]:
            """comparison.csv and claims.csv: on the finisher thread, after the views of the experiments
            they read (made there before it), while the experiments beyond the article run."""
            views = {name: claim_views[name].result() for name in claimed_here}
            trials = {name: frames[name] for name in claimed_here}
            return compare_tables(trials, views), evaluate_claims(trials, alpha, references, views)

        def drawn_or_none(future: Future, wait: bool, skip_failed: bool) -> list | None:
            """An experiment's figures once its finishing job and their drawing are done (waited
            for, with `wait`); None while not, or, with `skip_failed`, if either failed or was
            cancelled. Otherwise a failure raises."""
            def ready(job: Future) -> bool:
                if job.cancelled() or not (wait or job.done()):
                    return False
                return not (skip_failed and job.exception() is not None)

            if not ready(future):
                return None
            drawn = future.result()
            if isinstance(drawn, Future):
                if not ready(drawn):
                    return None
                drawn = drawn.result()
            return drawn

        def record(wait: bool, skip_failed: bool = False) -> None:
            """Mark the experiments whose figures are drawn as finished (all of them with `wait`); a
            drawing that raised raises here, unless `skip_failed` (after an interrupt)."""
            for done_name, future in list(pending.items()):
                drawn = drawn_or_none(future, wait, skip_failed)
                if drawn is None:
                    continue
                folder = stage / done_name
                state["finished"][done_name] = {"figures": [p.relative_to(folder).as_posix() for p in drawn]}
                atomic_write_json(state_path, state)
                del pending[done_name]

        try:
            for label, name, cfg in configs:
                folder = stage / name
                n = total_trials(cfg)
                running = name
                references[name] = cfg.reference_algorithm
                if name not in state["finished"] or not (folder / MANIFEST).is_file():
                    if not (folder / MANIFEST).is_file():
                        cb = lambda done, tot, _l=label: report_progress(_l, done, tot)
                        jobs = ScenarioJobs(cfg, pool, rf.internal / "scenario_jobs" / name, alpha, figures,
                                            name in CLAIMED, per_scenario=name not in PLOT_LATER) if early else None
                        with ResultsFolder(folder, resume=True, lock=False, label=f"{label} folder") as sub:
                            assist = ResultHelp(pool, jobs.density_drawn, trials_written(label, name, cfg)) \
                                if early else None
                            run_into(sub, cfg, f"reproduce ({label})", executor=pool, workers=workers,
                                     progress=cb, argv=argv, on_trial=jobs.on_trial if jobs else None, assist=assist)
                            sub.commit()
                    else:
                        jobs = None
                    claim_views[name] = Future()
                    pending[name] = finisher.submit(finish, label, name, cfg, claim_views[name], jobs)
                else:
                    claim_views[name] = finisher.submit(views_only, name, cfg)
                    skipped += 1
                    report_progress(label, n, n)
                if not verdicts and all(other in claim_views for other in claimed_here):
                    verdicts.append(finisher.submit(compare_and_claim))
                folders[name] = out / name
                done_trials += n
                running = None
                record(wait=False)
            # The comparison and the claims read the statistics made on the finisher thread, and were
            # made there too, as soon as the experiments they read were done.
            for job in claim_views.values():
                job.result()
            trials_by = {name: frames[name] for name in claim_views}  # each read when its views were made
            comparison, claims = verdicts[0].result()
            record(wait=True)
        except Interrupted as exc:
            if own:
                stop_executor(pool, now=True)
            finisher.shutdown(wait=True, cancel_futures=True)
            record(wait=False, skip_failed=True)  # figures drawn before the interrupt count as finished
            if running is None:  # between experiments, or waiting for the last figures
                current = 0
            elif (stage / running / MANIFEST).is_file():  # its trials are done and not yet counted
                current = next(total_trials(c) for _, other, c in configs if other == running)
            else:
                current = count_finished(stage / f".{running}.partial" / INTERNAL)
            raise Interrupted(exc.signum, done_trials + current, total, str(stage)) from None
        except BaseException:
            if own:
                stop_executor(pool, now=True)
            finisher.shutdown(wait=True, cancel_futures=True)
            raise
        finisher.shutdown(wait=True)
        if own:
            pool.shutdown(wait=True)
        figs = {name: [out / name / rel for rel in state["finished"][name]["figures"]] for _, name in experiments}
        atomic_write_csv(stage / "comparison.csv", comparison)
        atomic_write_csv(stage / "claims.csv", claims)
        for label, name in experiments:
            src = stage / name / "summary.md"
            atomic_write_text(stage / f"{name}.md", src.read_text())
        rep = Reproduction(out, folders, comparison, claims, time.perf_counter() - t0, sets, trials_by,
                           {name: cfg.as_dict() for _, name, cfg in configs},
                           {name: stage / name for name in folders}, report_parts=dict(parts),
                           experiments=list(experiments))
        used = n_trials if n_trials is not None else configs[0][2].trials
        atomic_write_text(stage / "report.md", report_markdown(rep, used, quick, figs))
        argv = list(sys.argv if argv is None else argv)
        commit, package = git_commit(), package_sha256()
        now = time.perf_counter()
        write_manifest(stage, {"tool": "soadwa", "kind": "reproduction", "version": __version__,
                               "command": "reproduce", "command_line": command_line(argv), "argv": argv,
                               "trials": used, "quick": quick, "alpha": alpha, "figures": figures, "sets": list(sets),
                               "experiments": [{"label": label, "name": name} for label, name in experiments],
                               "field_planners": field_planners,
                               "resume": {"resumed": rf.resumed, "experiments_skipped": skipped},
                               "executor": describe_executor(executor, workers),
                               "wall_time_s": round(now - t0, 3), "trials_wall_s": round(trials_end[0] - t0, 3),
                               "after_trials_s": round(now - trials_end[0], 3),
                               "git_commit": commit, "package_sha256": package,
                               "versions": package_versions()})
        rf.commit()
    end = time.perf_counter()
    rep.wall_time_s, rep.trials_wall_s, rep.after_trials_s = end - t0, trials_end[0] - t0, end - trials_end[0]
    return rep
