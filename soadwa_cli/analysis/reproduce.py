"""`soadwa reproduce`: every table of the article, its statistics and its claims, from our runs.

For each experiment (Tables 1, 3, 4, 5, 6, Figure 15 and one experiment beyond the article) this
runs the bundled config into its own results folder, writes its statistics, draws its figures, and
then compares (see :mod:`soadwa_cli.analysis.claims` for the rules):

* ``comparison.csv``: every cell of the article's tables beside our value (mean, std, n, success
  rate) and the difference in percent, ``100 (ours - paper) / paper``, for the article's method
  and, where a run has them, for soadwa's ``*_plus`` rows;
* ``claims.csv``: every claim of the article with its change in percent, ours, whether the
  direction holds, whether it is significant, the success rates it rests on, and the same with
  soadwa's method (``soadwa_*`` columns);
* ``report.md``: one page with the tables, the claims and the reasons of those that fail, every
  figure, and the parameters.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from soadwa_cli.analysis.claims import TIMING_TIE_PCT, compare_tables, evaluate_claims, method_views
from soadwa_cli.experiments.config import load_config
from soadwa_cli import __version__
from soadwa_cli.experiments.runner import make_executor, stop_executor
from soadwa_cli.fileio import atomic_write_csv, atomic_write_text
from soadwa_cli.analysis.reporting import format_mean_std, git_commit, package_sha256, package_versions
from soadwa_cli.analysis.stats import read_and_compute, write_stats_tables

EXPERIMENTS = [("Table 1", "table1_random_astar"), ("Table 3", "table3_ablation_astar"),
               ("Table 4", "table4_ablation_dwa"), ("Table 5", "table5_soa_dwa"),
               ("Figure 15", "figure15_comparison"), ("Table 6", "table6_lab"),
               ("Beyond the article: local minima", "rooms_local_minima")]
QUICK_TRIALS = 3


@dataclass
class Reproduction:
    out_dir: Path
    folders: dict[str, Path]
    comparison: pd.DataFrame
    claims: pd.DataFrame
    wall_time_s: float
    sets: tuple[str, ...] = ()  # the --set changes applied to every experiment's config


# ----------------------------------------------------------------------------- report

def _fmt(v, digits=2) -> str:
    return "n/a" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{v:.{digits}f}"


def _tally(claims: pd.DataFrame, prefix: str = "") -> tuple[int, int, int]:
    holds = claims[f"{prefix}direction_holds"]
    held = int((holds == True).sum())  # noqa: E712  (None: not decidable)
    notheld = int((holds == False).sum())  # noqa: E712
    return held, notheld, len(claims) - held - notheld


def _verdict(value) -> str:
    return {True: "yes", False: "**no**"}.get(value, "n/a")


def _rate(value) -> str:
    return "n/a" if value is None or (isinstance(value, float) and np.isnan(value)) else f"{value:.0%}"


def report_markdown(rep: Reproduction, trials_arg: int, quick: bool, figures: dict[str, list[Path]]) -> str:
    cmp_, claims, sets = rep.comparison, rep.claims, rep.sets
    lines = ["# SOA-DWA reproduction report", "",
             f"Made by `soadwa reproduce{' --quick' if quick else ''}` with {trials_arg} trials per scenario "
             f"in {rep.wall_time_s:.0f} s; git commit {git_commit() or 'unknown'}; "
             f"versions: " + ", ".join(f"{k} {v}" for k, v in package_versions().items() if k != 'platform') + ".",
             "Each experiment's folder holds its trials, summary, statistics, manifest (config and seeds) and figures.",
             *([f"Every config was changed by --set {', '.join(f'`{x}`' for x in sets)}."] if sets else []),
             "",
             "## Two methods", "",
             "Every table runs the article's own procedure (profile `article`: the two passes of pruning, the "
             "plain clamped cubic B-spline, Va with both parts, no curvature limit). The rows named `*_plus` run "
             "soadwa's improved method beside it (profile `soadwa`: shortest-subsequence pruning, the "
             "curvature-aware B-spline and, for SOA-DWA, the curvature-limited window). Each claim gets two "
             "verdicts: with the article's method (the reproduction) and with soadwa's method (what our "
             "improvements change). Planning times are CPU seconds of the planner calls.", ""]
    a_held, a_not, a_undecided = _tally(claims)
    s_rows = claims[claims["soadwa_our_algorithm"].map(lambda v: isinstance(v, str))]
    s_held, s_not, s_undecided = _tally(s_rows, "soadwa_")
    lines += ["## Claims", "",
              f"With the article's method, of {len(claims)} claim readings the direction holds for {a_held}, does not "
              f"hold for {a_not} and cannot be decided for {a_undecided} (no data, a significance-only claim, or a "
              f"planning-time tie: a CPU-time change under {TIMING_TIE_PCT:.0f} %, within what load alone does). "
              f"With soadwa's method, of the {len(s_rows)} claims it bears on: holds {s_held}, does not hold "
              f"{s_not}, undecided {s_undecided}. c31 is read twice: on travel time (the time to reach the goal) "
              "and on planning time (`c31-planning`). A claim is *weak* when the algorithm or a baseline succeeds "
              "in under half of the trials of a scenario it rests on.", "",
              "| claim | statement | paper % | ours % | holds | significant | success (alg / base) | weak | "
              "soadwa % | holds | significant | note |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in claims.itertuples(index=False):
        sig = {True: "yes", False: "no"}.get(c.significant, "n/a")
        s_sig = {True: "yes", False: "no"}.get(c.soadwa_significant, "n/a")
        lines.append(f"| {c.claim} | {c.statement} | {_fmt(c.paper_change_pct, 1)} | {_fmt(c.our_change_pct, 1)} | "
                     f"{_verdict(c.direction_holds)} | {sig} | {_rate(c.algorithm_success_rate)} / "
                     f"{_rate(c.baseline_success_rate)} | {'weak' if c.weak else ''} | "
                     f"{_fmt(c.soadwa_our_change_pct, 1)} | {_verdict(c.soadwa_direction_holds)} | {s_sig} | {c.note} |")
    lines += ["", "### Claims that do not hold or cannot be decided (article method)", ""]
    for c in claims.itertuples(index=False):
        if c.direction_holds is not True and c.metric != "all":
            measured = "; ".join(part for part in (c.note, c.evidence) if isinstance(part, str) and part)
            plus = ""
            if isinstance(c.soadwa_our_algorithm, str):
                plus = (f" With soadwa's method ({c.soadwa_our_algorithm}): "
                        f"{ {True: 'holds', False: 'does not hold'}.get(c.soadwa_direction_holds, 'undecided') }, "
                        f"{_fmt(c.soadwa_our_change_pct, 1)} %.")
            lines.append(f"- **{c.claim}** ({c.statement}): ours {_fmt(c.our_change_pct, 1)} % against the "
                         f"article's {_fmt(c.paper_change_pct, 1)} %. Measured: {measured or 'no data'}.{plus}")
    lines.append("")
    for label, name in EXPERIMENTS:
        folder = rep.folders.get(name)
        if folder is None:
            continue
        table = {"Table 1": 1, "Table 3": 3, "Table 4": 4, "Table 5": 5, "Table 6": 6}.get(label)
        lines += [f"## {label}: {name}", ""]
        sub = cmp_[cmp_["our_config"] == name]
        if len(sub):
            lines += ["Ours (mean ± std over successful trials, and the success rate) beside the article's value; "
                      "`*_plus` rows are soadwa's method.", "",
                      "| scenario | algorithm | metric | ours | success | paper | diff % |", "|---|---|---|---|---|---|---|"]
            for r in sub.sort_values(["our_scenario", "metric"], kind="stable").itertuples(index=False):
                ours = format_mean_std(r.our_mean, r.our_std, r.our_metric)
                paper_v = f"{r.paper_mean:g}" + ("" if np.isnan(r.paper_std) else f" ± {r.paper_std:g}")
                lines.append(f"| {r.our_scenario} | {r.our_algorithm} | {r.our_metric} | {ours} | "
                             f"{_rate(r.our_success_rate)} | {paper_v} | {_fmt(r.diff_pct, 1)} |")
            lines.append("")
        elif table is None:
            lines += ["The article gives no table for this experiment (Figure 15 gives percentages only; see the "
                      f"claims above); our full table is in `{name}/summary.md`.", ""]
        figs = figures.get(name, [])
        for kind, title in (("traj_", "Trajectories"), ("box_", "Box plots")):
            chosen = [f for f in figs if f.name.startswith(kind)]
            if chosen:
                lines += [f"{title}:", ""]
                lines += [f"![{f.stem}]({f.relative_to(rep.out_dir).as_posix()})" for f in chosen]
                lines.append("")
    cfg = load_config(EXPERIMENTS[3][1], overrides=sets)
    lines += ["## Parameters", "",
              f"- robot: {asdict(cfg.robot)}", f"- DWA: {asdict(cfg.dwa)}", f"- simulation: {asdict(cfg.simulation)}",
              f"- global planner: {asdict(cfg.global_planner)}", f"- metric thresholds: {cfg.metrics.as_dict()}",
              "- statistics: successful trials only; Welch t-test p-values Holm-adjusted per table (over the "
              "article's algorithms, or over soadwa's method in its place, for the claims); alpha 0.05", ""]
    return "\n".join(lines) + "\n"


def experiment_statistics(folder: Path, reference: str | None, alpha: float) -> dict:
    """Write an experiment's stats_anova.csv and stats_pairwise.csv (as ``soadwa stats`` does) and
    return the views its claims read (:func:`~soadwa_cli.analysis.claims.method_views`), which
    take those statistics for the article view instead of computing them again."""
    trials, anova, pairwise = read_and_compute(folder, reference=reference, alpha=alpha)
    write_stats_tables(folder, anova, pairwise)
    return method_views(trials, reference, alpha, stats=(anova, pairwise))


def reproduce(out: str | Path = "results/reproduction", trials: int | None = None, quick: bool = False,
              workers: int | None = None, executor: Executor | None = None, alpha: float = 0.05,
              progress: Callable[[str, int, int], None] | None = None, figures: bool = True, *,
              force: bool = False, resume: bool = False, notify: Callable[[str], None] | None = None,
              argv: list[str] | None = None, sets: tuple[str, ...] | list[str] = ()) -> Reproduction:
    """Run every experiment into one results folder `out` (staged, locked and placed like a run's,
    see :mod:`soadwa_cli.outputs`). Each experiment is checkpointed in the staging folder as it
    runs and recorded when its statistics and figures are done; with `resume`, an interrupted
    reproduction skips the finished experiments and continues the unfinished one from its
    checkpoint. An interrupt raises :class:`~soadwa_cli.errors.Interrupted` counting the trials
    of all experiments. `sets` (``KEY=VALUE``, as ``--set``) change every experiment's config
    and are recorded in each manifest and the reproduction's."""
    import json

    from soadwa_cli.analysis.plots import plot_results
    from soadwa_cli.analysis.reporting import command_line, write_manifest
    from soadwa_cli.analysis.runs import folder_state, run_into, total_trials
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
    configs = [(label, name, load_config(name, overrides=sets).with_overrides(trials=n_trials))
               for label, name in EXPERIMENTS]
    total = sum(total_trials(cfg) for _, _, cfg in configs)
    prints = {name: fingerprint(cfg, cfg.keep_trajectories) for _, name, cfg in configs}
    own_print = json.dumps({"experiments": prints, "alpha": alpha, "figures": figures}, sort_keys=True)
    folders, trials_by, references = {}, {}, {}
    done_trials, skipped, running = 0, 0, None
    with ResultsFolder(out, force=force, resume=resume, notify=say) as rf:
        stage = rf.stage
        state, state_path = folder_state(rf, "reproduce.json", own_print, {"finished": {}}, "reproduction",
                                         "with other settings (trials, quick or the configs differ)", resume, say)
        own = executor is None
        pool = make_executor(workers) if own else executor
        # An experiment's statistics and the views its claims read are made on one thread of this
        # process, and its figures by a worker, while the workers run the next experiment's trials
        # (they would idle otherwise); an experiment counts as finished, for --resume, once they
        # are written.
        finisher = ThreadPoolExecutor(max_workers=1, thread_name_prefix="soadwa-figures")
        pending: dict = {}
        claim_views: dict = {}  # name -> future of claims.method_views of its trials

        def views_only(folder: Path, reference) -> dict:
            """The claims' views of an experiment finished before a --resume (its files are written)."""
            return method_views(pd.read_csv(folder / "trials.csv"), reference, alpha)

        def finish(folder: Path, reference, views: Future) -> list[str]:
            """Statistics, then figures: one job, so that an experiment is finished or not. The
            views are handed over as soon as they exist (the claims need not wait for figures)."""
            try:
                views.set_result(experiment_statistics(folder, reference, alpha))
            except BaseException as exc:
                views.set_exception(exc)
                raise
            if not figures:
                return []
            # Drawn by a worker of our own pool between trials, not on this process's cores beside
            # the two workers (a cluster's workers may not see this folder: then here).
            drawn = pool.submit(plot_results, folder).result() if own else plot_results(folder)
            return [p.relative_to(folder).as_posix() for p in drawn]

        def record(wait: bool, skip_failed: bool = False) -> None:
            """Mark the experiments whose figures are drawn as finished (all of them with `wait`); a
            drawing that raised raises here, unless `skip_failed` (after an interrupt)."""
            for done_name, future in list(pending.items()):
                if future.cancelled() or not (wait or future.done()):
                    continue
                if skip_failed and future.exception() is not None:
                    continue
                state["finished"][done_name] = {"figures": future.result()}
                atomic_write_json(state_path, state)
                del pending[done_name]

        try:
            for label, name, cfg in configs:
                folder = stage / name
                n = total_trials(cfg)
                running = name
                if name not in state["finished"] or not (folder / MANIFEST).is_file():
                    if not (folder / MANIFEST).is_file():
                        cb = (lambda done, tot, _l=label: progress(_l, done, tot)) if progress else None
                        with ResultsFolder(folder, resume=True, lock=False, label=f"{label} folder") as sub:
                            run_into(sub, cfg, f"reproduce ({label})", executor=pool, workers=workers,
                                     progress=cb, argv=argv)
                            sub.commit()
                    claim_views[name] = Future()
                    pending[name] = finisher.submit(finish, folder, cfg.reference_algorithm, claim_views[name])
                else:
                    claim_views[name] = finisher.submit(views_only, folder, cfg.reference_algorithm)
                    skipped += 1
                    if progress:
                        progress(label, n, n)
                folders[name] = out / name
                trials_by[name] = pd.read_csv(folder / "trials.csv")
                references[name] = cfg.reference_algorithm
                done_trials += n
                running = None
                record(wait=False)
            # The comparison and the claims read the statistics made on the finisher thread, and
            # are made here while it draws the last experiment's figures.
            views = {name: job.result() for name, job in claim_views.items()}
            comparison = compare_tables(trials_by, views)
            claims = evaluate_claims(trials_by, alpha, references, views)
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
        figs = {name: [out / name / rel for rel in state["finished"][name]["figures"]] for _, name in EXPERIMENTS}
        atomic_write_csv(stage / "comparison.csv", comparison)
        atomic_write_csv(stage / "claims.csv", claims)
        for label, name in EXPERIMENTS:
            src = stage / name / "summary.md"
            atomic_write_text(stage / f"{name}.md", src.read_text())
        rep = Reproduction(out, folders, comparison, claims, time.perf_counter() - t0, sets)
        used = n_trials if n_trials is not None else configs[0][2].trials
        atomic_write_text(stage / "report.md", report_markdown(rep, used, quick, figs))
        argv = list(sys.argv if argv is None else argv)
        write_manifest(stage, {"tool": "soadwa", "kind": "reproduction", "version": __version__,
                               "command": "reproduce", "command_line": command_line(argv), "argv": argv,
                               "trials": used, "quick": quick, "alpha": alpha, "figures": figures, "sets": list(sets),
                               "experiments": [{"label": label, "name": name} for label, name in EXPERIMENTS],
                               "resume": {"resumed": rf.resumed, "experiments_skipped": skipped},
                               "executor": describe_executor(executor, workers),
                               "wall_time_s": round(time.perf_counter() - t0, 3),
                               "git_commit": git_commit(), "package_sha256": package_sha256(),
                               "versions": package_versions()})
        rf.commit()
    rep.wall_time_s = time.perf_counter() - t0
    return rep
