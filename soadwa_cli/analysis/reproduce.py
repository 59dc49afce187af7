"""`soadwa reproduce`: every table of the article, its statistics and its claims, from our runs.

For each experiment (Tables 1, 3, 4, 5, 6, Figure 15 and two experiments beyond the article: local
minima, and crowds against density, :func:`crowd_section`) this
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

import math
import sys
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from soadwa_cli.analysis.claims import TIMING_TIE_PCT, compare_tables, evaluate_claims, method_views
from soadwa_cli.analysis.crowd_tables import CROWD_METRICS, MODEL_LABELS, crowd_density_table, crowd_design
from soadwa_cli.experiments.config import load_config
from soadwa_cli import __version__
from soadwa_cli.experiments.runner import make_executor, stop_executor
from soadwa_cli.fileio import atomic_write_csv, atomic_write_text
from soadwa_cli.sim.episode import MOVING_SPEED
from soadwa_cli.analysis.reporting import git_commit, package_sha256, package_versions
from soadwa_cli.analysis.summary import EPISODE_OUTCOMES, format_mean_std, format_rate, outcome_counts
from soadwa_cli.analysis.stats import read_and_compute, write_stats_tables

EXPERIMENTS = [("Table 1", "table1_random_astar"), ("Table 3", "table3_ablation_astar"),
               ("Table 4", "table4_ablation_dwa"), ("Table 5", "table5_soa_dwa"),
               ("Figure 15", "figure15_comparison"), ("Table 6", "table6_lab"),
               ("Beyond the article: local minima", "rooms_local_minima"),
               ("Beyond the article: crowds", "crowd_density")]
QUICK_TRIALS = 3
CROWD_EXPERIMENT = "crowd_density"
# `reproduce --quick` runs these scenarios of an experiment only (the others are recorded as left
# out; the kept ones keep their seeds, so their trials are the full run's). The crowd experiment's
# subset, fixed for speed (about 20 s): map s1, the sparsest and the densest crowd, linear and
# social force with the robot seen: models that need no optional package, so that --quick gives
# the same trials with or without pyrvo.
QUICK_SCENARIOS = {CROWD_EXPERIMENT: ("s1_linear_2", "s1_linear_16", "s1_sf_seen_2", "s1_sf_seen_16")}
QUICK_REASON = "reproduce --quick"


@dataclass
class Reproduction:
    out_dir: Path
    folders: dict[str, Path]
    comparison: pd.DataFrame
    claims: pd.DataFrame
    wall_time_s: float
    sets: tuple[str, ...] = ()  # the --set changes applied to every experiment's config
    trials: dict[str, pd.DataFrame] | None = None  # each experiment's trials (None: read from its folder)
    configs: dict[str, dict] | None = None  # each experiment's config as run (as_dict; None: from its manifest)


def experiment_config(name: str, sets: tuple[str, ...] = (), trials: int | None = None, quick: bool = False):
    """The config an experiment of the reproduction runs: the bundled one with `sets` and
    `trials`; with `quick`, only its :data:`QUICK_SCENARIOS` (those the config still has)."""
    from soadwa_cli.experiments.config import keep_scenarios, validate_scenario

    if not (quick and name in QUICK_SCENARIOS):
        return load_config(name, overrides=sets).with_overrides(trials=trials)
    cfg = load_config(name, validate_maps=False, overrides=sets).with_overrides(trials=trials)
    have = {sc.name for sc in cfg.scenarios}
    keep = [n for n in QUICK_SCENARIOS[name] if n in have]
    if keep:
        cfg = keep_scenarios(cfg, keep, QUICK_REASON)
    for i, sc in enumerate(cfg.scenarios):  # only the scenarios that run are validated (as load_config would)
        validate_scenario(cfg, sc, f"scenarios[{cfg.written_index(i)}]")
    return cfg


def _config_dict(rep: "Reproduction", name: str) -> dict:
    """An experiment's config as it ran: from the reproduction, else its folder's manifest."""
    import json

    if rep.configs is not None and name in rep.configs:
        return rep.configs[name]
    try:
        return json.loads((rep.folders[name] / "manifest.json").read_text()).get("config", {})
    except (KeyError, OSError, ValueError):
        return {}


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


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and np.isnan(value))


def _rate(value) -> str:
    return "n/a" if value is None or (isinstance(value, float) and np.isnan(value)) else f"{value:.0%}"


def _success(rate, n_trials) -> str:
    """A success rate as successes/trials with its Wilson 95 % interval ("23/30 (59-88 %)")."""
    if _missing(rate) or not n_trials:
        return "n/a"
    return format_rate(int(round(float(rate) * int(n_trials))), int(n_trials))


def _counted(text, rate) -> str:
    """A claim's success as its count with the interval, else (older claims tables) its rate."""
    return text if isinstance(text, str) and text else _rate(rate)


#: Table 3's rows of the other reading of SPEC 3.2's two passes (experiments/algorithms.yaml)
READING_ONE = {"astar_pruned": "astar_pruned_two_pass", "improved_astar": "improved_astar_two_pass"}


def pruning_readings(cmp_rows: pd.DataFrame, trials: pd.DataFrame | None) -> list[str]:
    """Table 3 under both readings of SPEC 3.2's pruning beside the article: reading 2 (the article
    profile's ``turning_reconnect``, the comparison's rows) and reading 1 (``two_pass``: the
    forward line-of-sight pass, whose backward pass changes nothing), computed from the trials of
    the ``*_two_pass`` rows. Empty when the run has no such rows."""
    if trials is None or not set(READING_ONE.values()) & set(trials["algorithm"]):
        return []
    ok = trials[trials["success"].astype(str).str.lower().isin(("true", "1"))]
    means = ok.groupby(["scenario", "algorithm"]).mean(numeric_only=True)
    rows = cmp_rows[(cmp_rows["method"] == "article") & cmp_rows["our_algorithm"].isin(list(READING_ONE))]
    if rows.empty:
        return []
    out = ["Both readings of the pruning's two passes (SPEC 3.2) beside the article: reading 2 (pass 1 keeps "
           "the corners, pass 2 reconnects back from the goal; `turning_reconnect`, the article profile's, chosen "
           "by the criterion fixed in advance) and reading 1 (`two_pass`: a forward line-of-sight pass, whose "
           "backward pass changes nothing; the `*_two_pass` rows).", "",
           "| scenario | algorithm | metric | paper | reading 2 | reading 1 |", "|---|---|---|---|---|---|"]
    for r in rows.sort_values(["our_scenario", "our_algorithm", "metric"], kind="stable").itertuples(index=False):
        key = (r.our_scenario, READING_ONE[r.our_algorithm])
        one = means.loc[key, r.our_metric] if key in means.index and r.our_metric in means.columns else np.nan
        out.append(f"| {r.our_scenario} | {r.our_algorithm} | {r.our_metric} | {r.paper_mean:g} | "
                   f"{_fmt(r.our_mean, 2)} | {_fmt(one, 2)} |")
    return out + [""]


def report_markdown(rep: Reproduction, trials_arg: int, quick: bool, figures: dict[str, list[Path]]) -> str:
    cmp_, claims, sets = rep.comparison, rep.claims, rep.sets
    lines = ["# SOA-DWA reproduction report", "",
             f"Made by `soadwa reproduce{' --quick' if quick else ''}` with {trials_arg} trials per scenario "
             f"in {rep.wall_time_s:.0f} s; git commit {git_commit() or 'unknown'}; "
             f"versions: " + ", ".join(f"{k} {v}" for k, v in package_versions().items() if k != 'platform') + ".",
             "Each experiment's folder holds its trials, summary, statistics, manifest (config and seeds) and figures.",
             *([f"Every config was changed by --set {', '.join(f'`{x}`' for x in sets)}."] if sets else []),
             *([f"With --quick, `{CROWD_EXPERIMENT}` runs {len(QUICK_SCENARIOS[CROWD_EXPERIMENT])} of its scenarios "
                f"({', '.join(QUICK_SCENARIOS[CROWD_EXPERIMENT])}: map s1, 2 and 16 pedestrians, linear and social "
                "force with the robot seen), with the seeds of the full run."] if quick else []),
             "",
             "## Two methods", "",
             "Every table runs the article's own procedure (profile `article`: the two passes of pruning read as "
             "corners, then reconnection back from the goal (`turning_reconnect`), the "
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
              "in under half of the trials of a scenario it rests on; its success is that of its worst scenario "
              "(successes/trials, Wilson 95 % interval).", "",
              "| claim | statement | paper % | ours % | holds | significant | success (alg / base) | weak | "
              "soadwa % | holds | significant | note |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in claims.itertuples(index=False):
        success = (f"{_counted(getattr(c, 'algorithm_success', None), c.algorithm_success_rate)} / "
                   f"{_counted(getattr(c, 'baseline_success', None), c.baseline_success_rate)}")
        sig = {True: "yes", False: "no"}.get(c.significant, "n/a")
        s_sig = {True: "yes", False: "no"}.get(c.soadwa_significant, "n/a")
        lines.append(f"| {c.claim} | {c.statement} | {_fmt(c.paper_change_pct, 1)} | {_fmt(c.our_change_pct, 1)} | "
                     f"{_verdict(c.direction_holds)} | {sig} | {success} | {'weak' if c.weak else ''} | "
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
            paper_pct = ("the article gives the direction only, no percentage" if _missing(c.paper_change_pct)
                         else f"against the article's {_fmt(c.paper_change_pct, 1)} %")
            lines.append(f"- **{c.claim}** ({c.statement}): ours {_fmt(c.our_change_pct, 1)} %, {paper_pct}. "
                         f"Measured: {measured or 'no data'}.{plus}")
    lines.append("")
    trials_by = rep.trials if rep.trials is not None else {
        name: pd.read_csv(folder / "trials.csv") for name, folder in rep.folders.items()
        if (folder / "trials.csv").is_file()}
    for label, name in EXPERIMENTS:
        folder = rep.folders.get(name)
        if folder is None:
            continue
        table = {"Table 1": 1, "Table 3": 3, "Table 4": 4, "Table 5": 5, "Table 6": 6}.get(label)
        lines += [f"## {label}: {name}", ""]
        if name == CROWD_EXPERIMENT:
            lines += crowd_section(trials_by.get(name), _config_dict(rep, name), figures.get(name, []), rep.out_dir)
            continue
        sub = cmp_[cmp_["our_config"] == name]
        if len(sub):
            lines += ["Ours (mean ± std over successful trials, and successes/trials with the Wilson 95 % "
                      "interval) beside the article's value; `*_plus` rows are soadwa's method.", "",
                      "| scenario | algorithm | metric | ours | success | paper | diff % |", "|---|---|---|---|---|---|---|"]
            for r in sub.sort_values(["our_scenario", "metric"], kind="stable").itertuples(index=False):
                ours = format_mean_std(r.our_mean, r.our_std, r.our_metric)
                paper_v = f"{r.paper_mean:g}" + ("" if np.isnan(r.paper_std) else f" ± {r.paper_std:g}")
                lines.append(f"| {r.our_scenario} | {r.our_algorithm} | {r.our_metric} | {ours} | "
                             f"{_success(r.our_success_rate, r.our_n_trials)} | {paper_v} | {_fmt(r.diff_pct, 1)} |")
            lines.append("")
            if table == 3:
                lines += pruning_readings(sub, trials_by.get(name))
        elif table is None:
            why = ("Figure 15 gives percentages only; see the claims above" if label == "Figure 15"
                   else "it goes beyond the article")
            lines += [f"The article gives no table for this experiment ({why}); our full table is in "
                      f"`{name}/summary.md`.", ""]
        figs = figures.get(name, [])
        for kind, title in (("traj_", "Trajectories"), ("box_", "Box plots")):
            chosen = [f for f in figs if f.name.startswith(kind)]
            if chosen:
                lines += [f"{title}:", ""]
                lines += [f"![{f.stem}]({f.relative_to(rep.out_dir).as_posix()})" for f in chosen]
                lines.append("")
    lines += collision_section(trials_by)
    lines += why_trials_fail(trials_by)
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
    configs = [(label, name, experiment_config(name, sets, n_trials, quick)) for label, name in EXPERIMENTS]
    from soadwa_cli.experiments.config import skipped_note

    for _, _, cfg in configs:
        if skipped_note(cfg):  # unavailable_models: skip left scenarios out (orca without pyrvo)
            say(skipped_note(cfg))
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

        def finish(folder: Path, reference, views: Future) -> list | Future:
            """Statistics, then figures, so that an experiment is finished or not. The views are
            handed over as soon as they exist (the claims need not wait for figures). Returns the
            figures drawn, or the future of their drawing by a worker of our own pool: drawn there
            between trials, not on this process's cores beside the workers, and several
            experiments' at once once the trials are done (a cluster's workers may not see this
            folder: then here)."""
            try:
                views.set_result(experiment_statistics(folder, reference, alpha))
            except BaseException as exc:
                views.set_exception(exc)
                raise
            if not figures:
                return []
            return pool.submit(plot_results, folder) if own else plot_results(folder)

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
        rep = Reproduction(out, folders, comparison, claims, time.perf_counter() - t0, sets, trials_by,
                           {name: cfg.as_dict() for _, name, cfg in configs})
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


# ----------------------------------------------------------------------------- collisions

def collision_section(trials_by_config: dict[str, pd.DataFrame]) -> list[str]:
    """The report's "Collisions": over every closed-loop trial of the reproduction, how many ended
    in a collision, with what (a pedestrian, a static obstacle) and how many with the robot at
    fault (moving at contact); then per experiment, scenario and algorithm that had any. Every
    number is counted from the trials (:func:`~soadwa_cli.analysis.summary.outcome_counts`)."""
    rows, total = [], dict.fromkeys(("trials", "collision_rate", "pedestrian_collision_rate",
                                     "static_collision_rate", "robot_at_fault_collision_rate"), 0)
    for label, name in EXPERIMENTS:
        t = trials_by_config.get(name)
        if t is None or "outcome" not in t:
            continue
        episodes = t[t["outcome"].astype(str).isin(EPISODE_OUTCOMES)]
        for (scenario, algorithm), g in episodes.groupby(["scenario", "algorithm"], sort=False):
            n = int(((t["scenario"] == scenario) & (t["algorithm"] == algorithm)).sum())  # incl. no global path
            c = outcome_counts(g)
            total["trials"] += n
            for key in total:
                total[key] += c.get(key, 0)
            if c["collision_rate"]:
                rows.append(f"| {label} | {scenario} | {algorithm} | {format_rate(c['collision_rate'], n)} | "
                            f"{c['pedestrian_collision_rate']} | {c['static_collision_rate']} | "
                            f"{c['robot_at_fault_collision_rate']} |")
    if not total["trials"]:
        return []
    k, fault = total["collision_rate"], total["robot_at_fault_collision_rate"]
    stopped = f", in the other {k - fault} it had (nearly) stopped" if k > fault else ""
    what = (f": {total['pedestrian_collision_rate']} with a pedestrian and {total['static_collision_rate']} with a "
            f"static obstacle. In {fault} of the {k} the robot was at fault (moving at contact: its commanded "
            f"speed above {MOVING_SPEED:g} m/s){stopped}" if k else "")
    lines = ["## Collisions", "",
             f"Of {total['trials']} closed-loop trials, {format_rate(k, total['trials'])} ended in a collision{what}. "
             "Counted from the trials' `outcome`, `collision_with` and `robot_moving_at_contact`; each "
             "experiment's `summary.csv` has these rates per scenario and algorithm with Wilson 95 % intervals.", ""]
    if rows:
        lines += ["| experiment | scenario | algorithm | collisions (Wilson 95 %) | with a pedestrian | "
                  "with a static obstacle | robot at fault |", "|---|---|---|---|---|---|---|", *rows, ""]
    return lines


# ----------------------------------------------------------------------------- crowds against density


def _mean_std(row, metric: str) -> str:
    mean, std = row[f"{metric}_mean"], row[f"{metric}_std"]
    if _missing(mean):
        return "n/a"
    return f"{mean:.2f}" + ("" if _missing(std) else f" ± {std:.2f}")


def crowd_section(trials: pd.DataFrame | None, config: dict, figures: list[Path], out_dir: Path) -> list[str]:
    """The report's section of the crowd experiment: not an article table; which models ran and
    which were left out (with the install line); per map, success, collisions and robot-at-fault
    collisions (k/n, Wilson 95 %) and the social metrics (mean ± std over successful trials)
    against density, per model and visibility and algorithm; the density figures."""
    lines = ["This is **not an article table**: the article has no crowd experiment. It runs the article's two "
             "dynamic scenarios (s1, s2) with 2, 4, 8 and 16 pedestrians (the scenario's own synced walkers "
             "first, topped up with random walkers drawn per trial) under each pedestrian model, with the robot "
             "seen and unseen by the pedestrians, for `dwa`, `soa_dwa` and `soa_dwa_plus` (design: docs/guide.md, "
             "\"Crowd experiment\").", ""]
    design = crowd_design(config.get("scenarios", []))
    if trials is None or design.empty:
        return lines + ["No crowd trials in this reproduction.", ""]
    ran = set(design["model"])
    models = [m for m in MODEL_LABELS if m in ran] + sorted(ran - set(MODEL_LABELS))
    lines.append(f"Pedestrian models run: {', '.join(models)}; trials per scenario: {config.get('trials', 'n/a')}.")
    skipped = config.get("skipped_scenarios") or []
    missing = [r for r in skipped if r.get("reason") == "missing package"]
    for model in dict.fromkeys(r["model"] for r in missing):
        recs = [r for r in missing if r["model"] == model]
        lines.append(f"Model {model} did **not** run: {recs[0]['package']} is not installed "
                     f"(`{recs[0]['install']}`); its {len(recs)} scenarios were left out (`unavailable_models: skip`).")
    quick = [r for r in skipped if r.get("reason") == QUICK_REASON]
    if quick:
        lines.append(f"With --quick, {len(quick)} scenarios were left out; those shown ran with the full run's seeds.")
    lines += ["", "Success, collisions (any) and collisions with the robot at fault (moving at contact) are "
              "successes or collisions / trials with the Wilson 95 % interval; \"with a pedestrian\" counts the "
              "collisions with a pedestrian (the others were with a static obstacle). The social metrics are mean ± std "
              "over the successful trials (min time to collision over those in which a contact was ever "
              "predicted); `summary.csv` has every metric.", ""]
    table = crowd_density_table(trials, design)
    heads = " | ".join(label for _, label in CROWD_METRICS)
    for mp, g in table.groupby("map", sort=False):
        lines += [f"### Map {mp}", "",
                  f"| model, visibility | pedestrians | algorithm | success | collisions | with a pedestrian | "
                  f"robot at fault | {heads} |", "|---|---|---|---|---|---|---|" + "---|" * len(CROWD_METRICS)]
        for r in g.to_dict("records"):
            social = " | ".join(_mean_std(r, metric) for metric, _ in CROWD_METRICS)
            lines.append(f"| {r['variant']} | {r['density']} | {r['algorithm']} | {format_rate(r['successes'], r['n'])} "
                         f"| {format_rate(r['collisions'], r['n'])} | {r['pedestrian_collisions']} | "
                         f"{format_rate(r['robot_at_fault'], r['n'])} | "
                         f"{social} |")
        lines.append("")
    chosen = [f for f in figures if f.name.startswith("crowd_density")]
    if chosen:
        lines += ["Success and collision rate against density (Wilson 95 % intervals as error bars):", ""]
        lines += [f"![{f.stem}]({f.relative_to(out_dir).as_posix()})" for f in chosen]
        lines.append("")
    lines += [f"Trajectory and box-plot figures of every scenario are in `{CROWD_EXPERIMENT}/figures/`.", ""]
    return lines


# ----------------------------------------------------------------------------- why trials fail

AHEAD_DEG, BEHIND_DEG = 45.0, 135.0  # |bearing| up to AHEAD_DEG: ahead; from BEHIND_DEG: behind; between: a side
JUST_BEGAN_S = 1.0  # a pedestrian walking its current way for less than this had just set off / turned round


@dataclass(frozen=True)
class Explanation:
    """What we found behind the failures of one (experiment, algorithm), and the failures it was
    written for (:func:`failure_signature` of that run), so that a report can flag the text when
    this run's failures differ."""

    written_for: str
    text: str


# What we found behind the failures of a (config, algorithm), by replaying trials (`soadwa simulate
# --plot`) and reading their failure columns (episode.FAILURE_COLUMNS). Each entry is keyed to the
# failures it was written for; the numbers that back it are computed from the trials by
# failure_evidence(), and the mechanism of each trial by failure_mechanism(), never written here.
FAILURE_EXPLANATIONS: dict[tuple[str, str], Explanation] = {
    ("table4_ablation_dwa", "dwa_baseline"): Explanation(
        "s1_dynamic_unknown: 1 stuck",
        "Trial 22 replayed: giving way to pedestrian 2, which steps out of the gap at x = 22.5, at the key "
        "point (24, 23), the robot is pushed north up the gap west of the wall block at (25-26, 24-29), "
        "away from its local goal (28, 23) round the block's lower corner, and keeps moving there "
        "(clearance term dominant): a local minimum, the method's (no memory, no replanning)."),
    ("table4_ablation_dwa", "dwa_dynamic_term"): Explanation(
        "s1_dynamic_unknown: 3 stuck",
        "Trial 6 replayed: giving way to pedestrian 0, which crosses the first leg, the robot cuts the "
        "corner at the key point (9, 0) above it, heading east, and makes for the next one, (9, 10), behind "
        "the block at (10-15, 3-7): too fast to turn north at once, it slides along the block's lower face "
        "into the pocket before the wall stub at x = 13 and keeps moving there (velocity term dominant: "
        "the fastest arcs lead on east). A local minimum, the method's (no memory, no replanning)."),
    ("table4_ablation_dwa", "dwa_path_terms"): Explanation(
        "s2_dynamic_unknown: 2 collision",
        "Trial 21 replayed: pedestrian 1 walks once north across the path by the last key points, "
        "(22.54, 27.08) to (22.27, 29.06); the robot, without the dynamic term (the score that steers away "
        "from a pedestrian's direction; the collision check still uses its predicted walk), turns into "
        "the pedestrian's way round the corner, brakes, and the pedestrian walks into it from behind. "
        "The method's (this ablation row lacks that term; pedestrians do not avoid the robot)."),
    ("table5_soa_dwa", "dwa"): Explanation(
        "s1_static_unknown: 2 stuck",
        "Goal-only DWA (trial 24 replayed): on the way up the right side it is drawn into the pocket west "
        "of the wall block at (25-26, 24-29), the goal (29, 29) straight behind it, and keeps moving there "
        "(clearance term dominant): the local minimum that goal-only DWA meets, the method's."),
    ("figure15_comparison", "fusion_keynode"): Explanation(
        "s1_comparison: 1 collision + 18 stuck; s2_comparison: 9 collision",
        "s1 stuck (trial 0 replayed): the unknown box at cells (2-3, 1-2) on the first leg sends the robot "
        "round above it and into pedestrian 0's crossing; it comes down past its waypoint (9, 0) heading "
        "east, slides along the lower face of the block at (10-15, 3-7) into the pocket before the wall "
        "stub at x = 13, its next waypoint (9, 10) behind the block, and keeps moving there (clearance "
        "term dominant): a local minimum, the method's (the "
        "stand-in follows A* waypoints without the article's path terms). s1's collision: pedestrian 1 had "
        "just turned round. s2 (trial 3 replayed): as soa_dwa's s2 collisions below, the robot brakes to a "
        "stop in front of the unknown box at (11-12, 10-11) on pedestrian 0's line and the pedestrian "
        "walks into it: the method's, with non-reactive pedestrians."),
    ("figure15_comparison", "fusion_bspline"): Explanation(
        "s2_comparison: 2 collision",
        "Trial 13 replayed: the B-spline samples it tracks run through the unknown box at cells (11-12, "
        "10-11); the robot circles round the box, comes back west to the samples it missed, brakes to a "
        "stop on pedestrian 0's line at x = 9.9, and the pedestrian, back from its turn, walks into it. "
        "The method's (the stand-in tracks samples planned on the known map), with non-reactive "
        "pedestrians."),
    ("figure15_comparison", "soa_dwa"): Explanation(
        "s1_comparison: 1 collision + 4 stuck; s2_comparison: 10 collision",
        "s2's collisions (trial 0 replayed): the unknown box at cells (11-12, 10-11) lies on the key-point "
        "segment (10, 10) -> (14, 10), just past the line pedestrian 0 walks back and forth, (9.72, 7.96) "
        "- (9.22, 11.93). Round the key point (10, 10) the robot brakes to a stop in front of the box, on "
        "that line, and the pedestrian, back from its turn, walks into it from behind or its right. s1's "
        "collision (trial 28) is the same at the unknown box (17-18, 15-16), which lies on pedestrian 1's "
        "plaza diagonal. s1's stuck trials (trial 10): the unknown box at (2-3, 1-2) on the first leg "
        "sends the robot round above it and into pedestrian 0's crossing; it comes down past the key point "
        "(9, 0) heading east and into the pocket under the block at (10-15, 3-7), before the wall stub at "
        "x = 13, the next key point (9, 10) behind the block. All the method's: the DWA stops "
        "in front of an obstacle and cannot back away, the pedestrians do not avoid the robot, and nothing "
        "takes the robot out of a local minimum."),
    ("figure15_comparison", "soa_dwa_plus"): Explanation(
        "s2_comparison: 2 stuck",
        "Trials 0 and 1 (0 replayed): pedestrian 1 walks once north across the way to the last key point "
        "(23, 29), (22.54, 27.08) to (22.27, 29.06); braking for it at full deceleration (the standstill "
        "recovery's braking), the robot comes to rest at (23.3, 28.8), 0.35 m (radius and margin, exactly) "
        "from the corner (23.5, 28.5) of the block at cells (24-25, 27-28), in the 1 m passage between that "
        "block and the map's edge. Every arc from rest first closes on that corner, so even the article's "
        "window leaves only turns on the spot, and the heading terms keep it facing the local goal (29, 29): "
        "a standstill no window rule undoes, since the DWA cannot back away (the method's). Before the "
        "recovery also braked as the article does, this scenario's 2 failures were collisions with "
        "pedestrian 1 stopping at its walk's end beside the robot's way (trials 17 and 23)."),
    ("table6_lab", "soa_dwa"): Explanation(
        "lab: 4 collision + 7 stuck",
        "Stuck (trial 0 replayed): on the 32 m key-point segment (10, 18) -> (42, 18) the robot meets "
        "pedestrian 0, which walks the corridor towards it, near x = 25; giving way, it turns up through "
        "the door at x = 26 into the room above the corridor, drives east in it towards its local goal, "
        "the key point (42, 18) 12 m on, and halts against that room's lower wall at (30.1, 19.9), right "
        "above the unknown boxes (31-32, 18), facing the local goal through the wall and turning to and "
        "fro (goal-directed: the heading terms pull it straight at the local goal). A local minimum: the "
        "DWA has no memory and the article plans the global path once, the method's. Collisions (trial 14 "
        "replayed): pedestrian 1 crosses the last room once along y = 21.5; the robot, come up through "
        "the door at x = 42, brakes to a stop in its way and the pedestrian walks into it: the method's, "
        "with non-reactive pedestrians."),
    ("table6_lab", "soa_dwa_plus"): Explanation(
        "lab: 1 collision + 1 stuck",
        "Stuck (trial 29 replayed): after giving way to pedestrian 0 it creeps up to the unknown boxes at "
        "cells (31-32, 18) on the key-point segment (10, 16) -> (42, 18) (about 0.1 m/s for 10 s), then "
        "it turns on the spot to face up beside them (the standstill recovery's window), edges up and "
        "turns back down: 20 s without progress. A local minimum in front of an unknown obstacle on a long "
        "key-point segment, the method's (no replanning), which soadwa's recovery turns out of but does "
        "not drive round. Collision (trial 3 replayed): pedestrian 1, "
        "crossing the last room once, walks into the robot's side as it comes up through the door at "
        "x = 42, braking: the method's, with non-reactive pedestrians."),
    ("rooms_local_minima", "dwa"): Explanation(
        "s2r_static_known: 30 stuck; s2r_dynamic_unknown: 30 stuck",
        "Goal-only DWA: the final goal is its only local goal, and the robot is caught in the wall pockets "
        "that face it, which is what this experiment shows: the method's. At (5.5, 12.5) it keeps moving "
        "in the pocket (clearance term dominant); at (20.1, 20.1), in the corner of the upper wall at "
        "y = 21 and the wall at x = 21, it comes to rest facing the corner with only turns on the spot "
        "admissible (trial 15 replayed)."),
    ("rooms_local_minima", "soa_dwa"): Explanation(
        "s2r_dynamic_unknown: 3 stuck",
        "Trials 18 and 29 replayed: crossing the centre room the robot gives way to pedestrian 0, which "
        "walks the room's diagonal from (15.0, 19.8), and drifts north-east past its key point (17, 18); "
        "heading for the next one, (17, 26), behind the room's upper wall, it ends against that wall east "
        "of the door, at (18.5-20, 20), the pocket where goal-only DWA stops. There it comes to rest "
        "facing the wall with only turns on the spot admissible (trial 29) or keeps moving along it "
        "(trial 18). A local minimum: the method's (no memory, no replanning)."),
    ("rooms_local_minima", "soa_dwa_plus"): Explanation(
        "s2r_dynamic_unknown: 2 collision",
        "Both with pedestrian 0 (trial 17 replayed). Its walk is synchronised to a robot driving the path "
        "at guidance.sync_speed, so until then it stands at its segment start (15.0, 19.8), beside the "
        "path at the centre room's upper door; soadwa's robot passes there as it sets off, and it walks "
        "into the robot's left side within a second, the robot braking. The constant-velocity prediction "
        "sees a standing pedestrian until it moves. A scenario artefact (a waiting pedestrian beside the "
        "path) meeting the method's limit; not the sensing or the collision check."),
}


def failure_cause(row) -> str:
    """The cause of one failed trial, from its failure columns (older trials lack them)."""
    outcome = str(row.get("outcome"))
    if outcome == "collision":
        what = str(row.get("collision_with") or "")
        if what.startswith("pedestrian"):
            moving = row.get("robot_moving_at_contact")
            state = {True: "robot moving", False: "robot stopped"}.get(_bool(moving), "")
            return "collision with a pedestrian" + (f", {state}" if state else "")
        return "collision with a static obstacle" if what else "collision"
    if outcome in ("stuck", "timeout"):
        term = row.get("dominant_term")
        return f"{outcome}, dominant term {term}" if isinstance(term, str) and term else outcome
    return outcome


def _bool(value):
    if isinstance(value, str):
        return {"true": True, "false": False}.get(value.lower())
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return None
    return bool(value)


def _num(value) -> float | None:
    """A number from a trials cell (None when missing or not a number)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return None if np.isnan(v) else v


def _text(value) -> str:
    return value if isinstance(value, str) else ""


def bearing_side(bearing_deg) -> str:
    """Where a pedestrian was seen from the robot, from its bearing relative to the robot's heading
    (``explain_failure``: 0 ahead, +90 left, -90 right, +-180 behind): ``ahead`` for |b| <=
    :data:`AHEAD_DEG`, ``behind`` for |b| >= :data:`BEHIND_DEG`, else ``the left side`` /
    ``the right side``; "" when unknown."""
    b = _num(bearing_deg)
    if b is None:
        return ""
    if abs(b) <= AHEAD_DEG:
        return "ahead"
    if abs(b) >= BEHIND_DEG:
        return "behind"
    return "the left side" if b > 0 else "the right side"


def failure_mechanism(row) -> str:
    """How one trial failed, in one sentence, from its failure columns alone (the same rules for
    every experiment; the numbers stay in :func:`failure_evidence`, so that trials that failed the
    same way share the sentence). The rules, in order:

    * pedestrian collision, robot stopped (commanded speed <= ``episode.MOVING_SPEED``): the
      pedestrian walked into the stopped robot (linear pedestrians never avoid it); whether the
      robot had braked to that stop (``braking_at_contact``: no admissible velocity was left) and
      from where the pedestrian came (:func:`bearing_side` of ``pedestrian_bearing_deg``). A
      standing pedestrian met by a (nearly) stopped robot: the robot crept into it;
    * pedestrian collision, robot moving: the pedestrian had just set off or turned round
      (``pedestrian_began``, walking for under :data:`JUST_BEGAN_S`): the dynamic term's
      constant-velocity prediction saw it standing / walking the other way until then; or it had
      just stopped at the end of a walk done once (``stopped``, under :data:`JUST_BEGAN_S`): the
      prediction had it walking on; else it stood (speed 0) and the robot drove into it; else by
      the bearing: it walked into the robot's
      side, the robot ran into it ahead, or it caught the robot up from behind. "braking" is added
      when the contact step braked (no admissible velocity left: too late);
    * static collision: which obstacle (``collision_with``: the cell, known or unknown);
    * stuck / timeout: came to rest with only turns on the spot admissible (``moving_candidates``
      0: a standstill), nothing admissible at all (braking), kept moving without progress (mean
      speed above ``MOVING_SPEED``: a local minimum; the DWA has no memory and the global path is
      planned once; "then came to rest" when its speed over the last seconds, ``final_speed_mps``,
      is not above it), or stood with moving velocities admissible; then where: the local goal
      blocked (clearance below the robot radius: ``(blocked)`` in
      ``failure_detail``) or free, within 1 m or farther (the dominant term is in
      :func:`failure_cause`, the numbers in :func:`failure_evidence`);
    * anything else (no global path, ...): the outcome and its ``failure_reason``.
    """
    outcome = str(row.get("outcome"))
    if outcome == "collision":
        what = _text(row.get("collision_with"))
        moving = _bool(row.get("robot_moving_at_contact"))
        braking = _bool(row.get("braking_at_contact"))
        if what.startswith("pedestrian"):
            side = bearing_side(row.get("pedestrian_bearing_deg"))
            began = _text(row.get("pedestrian_began"))
            walked = _num(row.get("pedestrian_walking_for_s"))
            standing = began in ("standing", "stopped") or _num(row.get("pedestrian_speed_mps")) == 0.0
            where = {"ahead": "from ahead", "behind": "from behind", "": ""}.get(side, f"from its {side[4:-5]}")
            at = {"ahead": "ahead", "behind": "behind", "": ""}.get(side, f"on its {side[4:-5]}")
            if moving is False:
                if standing:
                    return ("the (nearly) stopped robot crept into a standing pedestrian"
                            + (f" {at}" if at else ""))
                stop = "had braked to a stop (no admissible velocity)" if braking else "stood (nearly) still"
                return (f"the robot {stop} and the pedestrian walked into it"
                        + (f" {where}" if where else ""))
            late = ", braking too late" if braking else ""
            if began in ("set off", "turned round") and walked is not None and walked < JUST_BEGAN_S:
                seen = "standing" if began == "set off" else "walking the other way"
                return (f"the pedestrian had just {began} (under {JUST_BEGAN_S:g} s before contact): the dynamic "
                        f"term's constant-velocity prediction had seen it {seen}; it met the moving robot"
                        + (f" {at}" if at else "") + late)
            if began == "stopped" and walked is not None and walked < JUST_BEGAN_S:
                return (f"the pedestrian had just stopped at the end of its walk (under {JUST_BEGAN_S:g} s before "
                        "contact): the dynamic term's constant-velocity prediction had it walking on; the moving "
                        "robot drove into it" + (f" {at}" if at else "") + late)
            if standing:
                return "the moving robot drove into a standing pedestrian" + (f" {at}" if at else "") + late
            if side in ("the left side", "the right side"):
                return f"the pedestrian walked into the moving robot's {side[4:]}{late}"
            if side == "ahead":
                return f"the moving robot ran into the pedestrian ahead of it{late}"
            if side == "behind":
                return f"the pedestrian caught the moving robot up from behind{late}"
            return f"the moving robot met the pedestrian{late}"
        motion = {True: "moving", False: "(nearly) stopped"}.get(moving, "")
        robot = f"the {motion} robot" if motion else "the robot"
        if what.startswith("static cell"):
            cell, _, kind = what[len("static "):].rpartition(", ")
            return f"{robot} hit the {kind or 'obstacle'} at {cell}"
        if what == "map edge":
            return f"{robot} hit the map edge"
        return f"{robot} collided ({what or 'with what is not recorded'})"
    if outcome in ("stuck", "timeout"):
        lead = "stuck: " if outcome == "stuck" else "timed out: "
        cands = _num(row.get("moving_candidates"))
        speed = _num(row.get("mean_speed_mps"))
        term = _text(row.get("dominant_term"))
        if cands == 0:
            how = "came to rest with only turns on the spot admissible (a standstill)"
        elif cands is None and term == "braking":
            how = "nothing was admissible, it braked and stood"
        elif speed is not None and speed > MOVING_SPEED:
            final = _num(row.get("final_speed_mps"))
            how = ("moved without progress, then came to rest with moving velocities admissible (a local minimum)"
                   if final is not None and final <= MOVING_SPEED else "kept moving without progress (a local minimum)")
        elif speed is not None:
            how = "stood (nearly) still with moving velocities admissible"
        else:
            how = "made no progress"
        gx, gy, fx, fy = (_num(row.get(c)) for c in ("local_goal_x", "local_goal_y", "failure_x", "failure_y"))
        if None not in (gx, gy, fx, fy):
            blocked = "(blocked)" in _text(row.get("failure_detail"))
            near = "within 1 m" if math.hypot(gx - fx, gy - fy) <= 1.0 else "farther than 1 m"
            how += f"; its local goal {'blocked' if blocked else 'free'}, {near}"
        return lead + how
    reason = _text(row.get("failure_reason"))
    return outcome + (f" ({reason})" if reason and reason != outcome else "")


def failure_signature(failed: pd.DataFrame) -> str:
    """The failures an explanation was written for, as a comparable text: per scenario (in order of
    appearance) the failed trials by outcome, e.g. ``s1: 1 collision + 4 stuck; s2: 10 collision``
    (empty: none failed)."""
    parts = []
    for scenario, g in failed.groupby("scenario", sort=False):
        counts = g["outcome"].astype(str).value_counts()
        parts.append(f"{scenario}: " + " + ".join(f"{counts[k]} {k}" for k in sorted(counts.index)))
    return "; ".join(parts)


def _span(values: pd.Series, fmt: str) -> str:
    """'lo to hi' of the values (one value when they are all equal)."""
    lo, hi = format(float(values.min()), fmt), format(float(values.max()), fmt)
    return lo if lo == hi else f"{lo} to {hi}"


def _began(col: pd.DataFrame) -> str:
    """How the hit pedestrians' current walks began, with how long before contact: ``had set off
    8.4 to 10.0 s before x4, was standing x2``."""
    walked = pd.to_numeric(col["pedestrian_walking_for_s"], errors="coerce")
    began = (col["pedestrian_began"] if "pedestrian_began" in col else pd.Series("", index=col.index))
    began = began.fillna("").astype(str).replace("", "n/a")
    parts = []
    for kind, idx in began.groupby(began, sort=False).groups.items():
        w = walked.loc[idx].dropna()
        if kind == "standing":
            parts.append(f"was standing x{len(idx)}")
        elif kind == "reactive":
            parts.append(f"was moved by a reactive model x{len(idx)}")
        elif kind == "n/a":
            parts.append(f"walk not recorded x{len(idx)}")
        else:
            parts.append(f"had {kind}" + (f" {_span(w, '.1f')} s before" if len(w) else "") + f" x{len(idx)}")
    return ", ".join(parts)


def failure_evidence(failed: pd.DataFrame) -> str:
    """The numbers behind an explanation: for collisions, what was hit, moving / braking at contact,
    how the pedestrian's current walk began and how long before, and its bearing; for stuck or
    timed-out trials, where the robot stood (to 0.5 m), its local goal, its mean speed, the
    dominant DWA term and how often only turns on the spot were left."""
    parts = []
    col = failed[failed["outcome"] == "collision"]
    if len(col) and "collision_with" in col:
        hit = col["collision_with"].fillna("").value_counts()
        parts.append("hit " + ", ".join(f"{k} x{v}" for k, v in hit.items()))
        moving = col["robot_moving_at_contact"].map(_bool)
        braking = col["braking_at_contact"].map(_bool)
        speed = pd.to_numeric(col["robot_speed_at_contact_mps"], errors="coerce")
        parts.append(f"moving at contact {int((moving == True).sum())} of {len(col)} "  # noqa: E712
                     f"(speed {_span(speed, '.2f')} m/s), braking {int((braking == True).sum())}")  # noqa: E712
        peds = col[col["collision_with"].fillna("").astype(str).str.startswith("pedestrian")]
        if len(peds) and "pedestrian_walking_for_s" in peds:
            bearing = pd.to_numeric(peds["pedestrian_bearing_deg"], errors="coerce").dropna()
            parts.append(f"the pedestrian {_began(peds)}"
                         + (f", at bearing {_span(bearing, '+.0f')} deg" if len(bearing) else ""))
    stuck = failed[failed["outcome"].isin(["stuck", "timeout"])]
    if len(stuck) and "failure_x" in stuck:
        where = [(stuck[c].astype(float) * 2).round() / 2 for c in ("failure_x", "failure_y")]
        places = pd.Series(list(zip(*where))).value_counts()
        parts.append("stopped at " + ", ".join(f"({x:g}, {y:g}) x{n}" for (x, y), n in places.head(3).items())
                     + (f" and {len(places) - 3} more places" if len(places) > 3 else ""))
        if "local_goal_x" in stuck:
            dist = np.hypot(stuck["local_goal_x"].astype(float) - stuck["failure_x"].astype(float),
                            stuck["local_goal_y"].astype(float) - stuck["failure_y"].astype(float))
            goals = pd.Series(list(zip(stuck["local_goal_x"], stuck["local_goal_y"]))).value_counts()
            clear = (f", clearance {_span(pd.to_numeric(stuck['local_goal_clearance_m'], errors='coerce'), '.2f')} m"
                     if "local_goal_clearance_m" in stuck
                     and pd.to_numeric(stuck["local_goal_clearance_m"], errors="coerce").notna().any() else "")
            parts.append("local goal " + ", ".join(f"({x:g}, {y:g}) x{n}" for (x, y), n in goals.head(3).items())
                         + f", {_span(dist, '.1f')} m away{clear}")
        speed = pd.to_numeric(stuck["mean_speed_mps"], errors="coerce")
        parts.append(f"mean speed over the stuck window {_span(speed, '.2f')} m/s")
        if "turned_deg" in stuck and pd.to_numeric(stuck["turned_deg"], errors="coerce").notna().any():
            parts.append(f"turned {_span(pd.to_numeric(stuck['turned_deg'], errors='coerce'), '.0f')} deg in it")
        terms = stuck["dominant_term"].fillna("").replace("", "n/a").value_counts()
        parts.append("dominant term " + ", ".join(f"{k} x{v}" for k, v in terms.items()))
        if "moving_candidates" in stuck:
            moving = pd.to_numeric(stuck["moving_candidates"], errors="coerce")
            if moving.notna().any():
                parts.append(f"only turns on the spot admissible at the last decision in {int((moving == 0).sum())} "
                             f"of {len(stuck)}")
    return "; ".join(parts)


def why_trials_fail(trials_by_config: dict[str, pd.DataFrame]) -> list[str]:
    """The report's "Why trials fail": per experiment, scenario and algorithm, the failed trials
    by cause (counts, from each trial's failure columns), how each failed
    (:func:`failure_mechanism`, counted), the evidence (:func:`failure_evidence`), and per
    algorithm what we found (:data:`FAILURE_EXPLANATIONS`), flagged when this run's failures
    (:func:`failure_signature`) are not those it was written for. Without an entry the
    mechanisms stand alone: every failing group gets its cause."""
    lines = ["## Why trials fail", "",
             "Every failed trial's row in `trials.csv` says what happened (`failure_reason`, `collision_with`, "
             "`robot_moving_at_contact`, `pedestrian_walking_for_s`, `dominant_term`, `failure_detail`, ...). "
             "The dominant term of a stuck robot is the DWA term that most favoured the chosen velocity over the "
             "admissible one heading most directly at the local goal, over the last decisions "
             "(`goal-directed`: they were the same). The mechanism of each trial follows from those columns by "
             "fixed rules (`failure_mechanism` in `soadwa_cli/analysis/reproduce.py`; \"How\"). Pedestrians that "
             "walk their lines (the linear model) never avoid the robot. A local minimum: the robot keeps moving "
             "without progress, and nothing takes it out, since the DWA has no memory and the global path is "
             "planned once. What we found by replaying trials follows per algorithm; a text written for other "
             "failures than this run's says so. Per experiment, scenario and algorithm:", ""]
    for label, name in EXPERIMENTS:
        t = trials_by_config.get(name)
        if t is None or "success" not in t:
            continue
        failed_all = t[~t["success"].astype(bool)]
        if not len(failed_all):
            continue
        lines += [f"### {label}: {name}", ""]
        for (scenario, algorithm), failed in failed_all.groupby(["scenario", "algorithm"], sort=False):
            n = int(((t["scenario"] == scenario) & (t["algorithm"] == algorithm)).sum())
            causes = failed.apply(failure_cause, axis=1).value_counts()
            how = failed.apply(failure_mechanism, axis=1).value_counts()
            lines.append(f"- {scenario} / {algorithm}: {len(failed)} of {n} failed: "
                         + ", ".join(f"{v} {k}" for k, v in causes.items())
                         + ". How: " + "; ".join(f"{m} (x{v})" for m, v in how.items())
                         + (f". Evidence: {ev}." if (ev := failure_evidence(failed)) else "."))
        for algorithm in dict.fromkeys(failed_all["algorithm"]):
            entry = FAILURE_EXPLANATIONS.get((name, algorithm))
            if entry is None:
                continue
            now = failure_signature(failed_all[failed_all["algorithm"] == algorithm])
            stale = ("" if now == entry.written_for else
                     f" (*written for {entry.written_for}; this run: {now}: it may no longer be true, "
                     "check it against the trials*)")
            lines.append(f"- **{algorithm}**{stale}: {entry.text}")
        lines.append("")
    return lines
