"""`soadwa reproduce`: every table of the article, its statistics and its claims, from our runs.

For each experiment (Tables 1, 3, 4, 5, 6 and Figure 15) this runs the bundled config into its own
results folder, writes its statistics, draws its figures, and then compares:

* ``comparison.csv``: every cell of the article's tables beside our value (mean, std, n, success
  rate) and the difference in percent, ``100 (ours - paper) / paper``;
* ``claims.csv``: every claim of the article with its change in percent, ours, whether the
  direction holds and whether the difference is significant in our statistics (Holm-adjusted
  Welch p < alpha for every pair the claim covers);
* ``report.md``: one page with the tables, the claims that hold and those that do not, the
  parameters and the figures.

Our change of a claim is the mean over the (scenario, baseline) pairs it covers of
``100 (ours - baseline) / baseline``; for "smoothness" it is the improvement in total turning
angle, ``100 (baseline - ours) / baseline``. A claim of -100 % (nothing left) holds when our mean
is exactly 0 in every scenario it covers.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import Executor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from soadwa_cli.analysis import paper
from soadwa_cli.experiments.config import load_config
from soadwa_cli import __version__
from soadwa_cli.experiments.runner import make_executor, stop_executor
from soadwa_cli.fileio import atomic_write_csv, atomic_write_text
from soadwa_cli.analysis.reporting import format_mean_std, git_commit, package_sha256, package_versions, summarise
from soadwa_cli.analysis.stats import write_stats

EXPERIMENTS = [("Table 1", "table1_random_astar"), ("Table 3", "table3_ablation_astar"),
               ("Table 4", "table4_ablation_dwa"), ("Table 5", "table5_soa_dwa"),
               ("Figure 15", "figure15_comparison"), ("Table 6", "table6_lab")]
QUICK_TRIALS = 3
CLAIM_METRICS = ["path_length_m", "turning_points", "nonsmooth_turning_points", "total_turning_angle_deg"]


@dataclass
class Reproduction:
    out_dir: Path
    folders: dict[str, Path]
    comparison: pd.DataFrame
    claims: pd.DataFrame
    wall_time_s: float


def _summary_lookup(trials: pd.DataFrame) -> pd.DataFrame:
    """(scenario, algorithm, metric) -> n, mean, std, success rate: the run's own summary."""
    return summarise(trials).set_index(["scenario", "algorithm", "metric"])


def compare_tables(trials_by_config: dict[str, pd.DataFrame]) -> pd.DataFrame:
    lookups = {name: _summary_lookup(t) for name, t in trials_by_config.items()}
    rows = []
    for cell in paper.paper_tables().itertuples(index=False):
        ours = paper.locate(cell.table, cell.scenario_type, cell.scenario, cell.algorithm, cell.metric)
        lut = lookups.get(ours.config)
        key = (ours.scenario, ours.algorithm, ours.metric)
        hit = lut.loc[key] if lut is not None and key in lut.index else None
        mean = float(hit["mean"]) if hit is not None else np.nan
        rows.append({"table": cell.table, "scenario_type": cell.scenario_type, "scenario": cell.scenario,
                     "algorithm": cell.algorithm, "metric": cell.metric, "paper_mean": cell.mean,
                     "paper_std": cell.std, "our_config": ours.config, "our_scenario": ours.scenario,
                     "our_algorithm": ours.algorithm, "our_metric": ours.metric,
                     "our_n": int(hit["n"]) if hit is not None else 0, "our_mean": mean,
                     "our_std": float(hit["std"]) if hit is not None else np.nan,
                     "our_success_rate": float(hit["success_rate"]) if hit is not None else np.nan,
                     "diff_pct": 100 * (mean - cell.mean) / cell.mean if cell.mean not in (0, 0.0) else np.nan})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- claims

def _claim_scope(claim, trials_by_config) -> tuple[str, list[str], list[str]]:
    """(config, our scenarios, our baselines) that a claim covers."""
    source = claim.source
    if source in ("table1", "table4", "table5", "figure15"):
        config = paper.TABLE_CONFIGS[int(source[5:]) if source.startswith("table") else "figure15"]
    else:  # abstract / section 5.2: Table 5's scenarios
        config = paper.TABLE_CONFIGS[5]
    trials = trials_by_config.get(config)
    if trials is None:
        return config, [], []
    kinds = trials.drop_duplicates("scenario").set_index("scenario")["scenario_kind"]
    if claim.scenario != "all":
        table = int(source[5:]) if source.startswith("table") else source
        scenarios = [paper.our_scenario(table, claim.scenario_type, claim.scenario)]
    elif claim.scenario_type == "all":
        scenarios = list(kinds.index)
    elif claim.scenario_type == "static":
        scenarios = [s for s, k in kinds.items() if k in ("static_known", "static_unknown")]
    else:
        scenarios = [s for s, k in kinds.items() if k == claim.scenario_type]
    base = paper.ALGORITHM_NAMES.get(claim.baseline, claim.baseline)
    baselines = ["astar", "dwa"] if claim.baseline == "traditional" else ([base] if base else [])
    return config, scenarios, baselines


def _pair_significant(pairwise: pd.DataFrame, scenario: str, metric: str, a: str, b: str) -> float:
    if pairwise is None or pairwise.empty:
        return np.nan
    sel = pairwise[(pairwise["scenario"] == scenario) & (pairwise["metric"] == metric) &
                   (((pairwise["reference"] == a) & (pairwise["algorithm"] == b)) |
                    ((pairwise["reference"] == b) & (pairwise["algorithm"] == a)))]
    return float(sel["p_welch_holm"].iloc[0]) if len(sel) else np.nan


def evaluate_claims(trials_by_config: dict[str, pd.DataFrame], pairwise_by_config: dict[str, pd.DataFrame],
                    anova_by_config: dict[str, pd.DataFrame], alpha: float = 0.05) -> pd.DataFrame:
    rows = []
    for claim in paper.paper_claims().itertuples(index=False):
        config, scenarios, baselines = _claim_scope(claim, trials_by_config)
        row = {"claim": claim.claim, "source": claim.source, "statement": claim.statement,
               "algorithm": claim.algorithm, "baseline": claim.baseline, "metric": claim.metric,
               "our_config": config, "our_scenarios": " ".join(scenarios),
               "paper_change_pct": claim.paper_change_pct, "our_change_pct": np.nan,
               "direction_holds": None, "significant": None, "n_pairs": 0, "note": ""}
        if claim.claim == "c33" or claim.metric == "all":
            row.update(_significance_claim(config, scenarios, pairwise_by_config.get(config),
                                           anova_by_config.get(config), alpha))
            rows.append(row)
            continue
        trials = trials_by_config.get(config)
        if trials is None:
            row["note"] = f"{config} was not run"
            rows.append(row)
            continue
        metric = paper.METRIC_NAMES.get(claim.metric, claim.metric)
        alg = paper.ALGORITHM_NAMES.get(claim.algorithm, claim.algorithm)
        lut = _summary_lookup(trials)
        changes, pvals, zeros, missing = [], [], [], []
        for scen in scenarios:
            for base in baselines:
                a, b = (scen, alg, metric), (scen, base, metric)
                if b not in lut.index and claim.baseline == "traditional":
                    continue  # that traditional algorithm does not run there (A* in unknown scenarios)
                if a not in lut.index or b not in lut.index:
                    missing.append(f"{base if a in lut.index else alg} not run in {scen}")
                    continue
                if lut.loc[a, "n"] == 0 or lut.loc[b, "n"] == 0:
                    missing.append(f"{base if lut.loc[a, 'n'] else alg} in {scen}")
                    continue
                ma, mb = float(lut.loc[a, "mean"]), float(lut.loc[b, "mean"])
                zeros.append(ma == 0.0)
                if mb != 0:
                    change = 100 * (mb - ma) / mb if claim.metric == "smoothness" else 100 * (ma - mb) / mb
                    changes.append(change)
                pvals.append(_pair_significant(pairwise_by_config.get(config), scen, metric, alg, base))
        row["n_pairs"] = len(zeros)
        if missing:
            row["note"] = "no successful trials for " + ", ".join(missing)
        if zeros:
            row["our_change_pct"] = float(np.mean(changes)) if changes else np.nan
            expected = np.sign(claim.paper_change_pct) if not np.isnan(claim.paper_change_pct) else -1.0
            if claim.paper_change_pct == -100:
                row["direction_holds"] = bool(all(zeros))
            elif changes:
                row["direction_holds"] = bool(np.sign(row["our_change_pct"]) == expected)
            finite = [p for p in pvals if not np.isnan(p)]
            row["significant"] = bool(len(finite) == len(pvals) and all(p < alpha for p in finite))
        rows.append(row)
    return pd.DataFrame(rows)


def _significance_claim(config, scenarios, pairwise, anova, alpha) -> dict:
    """c33: ANOVA across algorithms and t-tests of SOA-DWA against each other algorithm, four metrics."""
    if pairwise is None or anova is None:
        return {"note": f"no statistics for {config}"}
    a = anova[anova["metric"].isin(CLAIM_METRICS) & anova["scenario"].isin(scenarios)]
    p = pairwise[pairwise["metric"].isin(CLAIM_METRICS) & pairwise["scenario"].isin(scenarios)
                 & (pairwise["reference"] == "soa_dwa")]
    n_a, n_p = int((a["anova_p"] < alpha).sum()), int((p["p_welch_holm"] < alpha).sum())
    return {"significant": bool(len(a) and len(p) and n_a == len(a) and n_p == len(p)),
            "n_pairs": len(p),
            "note": f"ANOVA p < {alpha} in {n_a} of {len(a)} (scenario, metric) cells; Welch (Holm) p < {alpha} "
                    f"in {n_p} of {len(p)} SOA-DWA pairs"}


# ----------------------------------------------------------------------------- report

def _fmt(v, digits=2) -> str:
    return "n/a" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{v:.{digits}f}"


def report_markdown(rep: Reproduction, trials_arg: int, quick: bool, figures: dict[str, list[Path]]) -> str:
    cmp_, claims = rep.comparison, rep.claims
    lines = ["# SOA-DWA reproduction report", "",
             f"Made by `soadwa reproduce{' --quick' if quick else ''}` with {trials_arg} trials per scenario "
             f"in {rep.wall_time_s:.0f} s; git commit {git_commit() or 'unknown'}; "
             f"versions: " + ", ".join(f"{k} {v}" for k, v in package_versions().items() if k != 'platform') + ".",
             "Each experiment's folder holds its trials, summary, statistics, manifest (config and seeds) and figures.",
             ""]
    held = claims["direction_holds"] == True  # noqa: E712  (None means not decidable)
    notheld = claims["direction_holds"] == False  # noqa: E712
    lines += ["## Claims", "",
              f"Of {len(claims)} claims: direction holds for {int(held.sum())}, does not hold for "
              f"{int(notheld.sum())}, cannot be decided for {int((~held & ~notheld).sum())} "
              "(no data or a significance-only claim); "
              f"significant in our statistics: {int((claims['significant'] == True).sum())}.", "",  # noqa: E712
              "| claim | statement | paper % | ours % | holds | significant | note |", "|---|---|---|---|---|---|---|"]
    for c in claims.itertuples(index=False):
        holds = {True: "yes", False: "**no**"}.get(c.direction_holds, "n/a")
        sig = {True: "yes", False: "no"}.get(c.significant, "n/a")
        lines.append(f"| {c.claim} | {c.statement} | {_fmt(c.paper_change_pct, 1)} | {_fmt(c.our_change_pct, 1)} | "
                     f"{holds} | {sig} | {c.note} |")
    lines += [""]
    for label, name in EXPERIMENTS:
        folder = rep.folders.get(name)
        if folder is None:
            continue
        table = {"Table 1": 1, "Table 3": 3, "Table 4": 4, "Table 5": 5, "Table 6": 6}.get(label)
        lines += [f"## {label}: {name}", ""]
        sub = cmp_[cmp_["our_config"] == name]
        if len(sub):
            lines += ["Ours (mean ± std over successful trials, success rate) beside the article's value.", "",
                      "| scenario | algorithm | metric | ours | success | paper | diff % |", "|---|---|---|---|---|---|---|"]
            for r in sub.itertuples(index=False):
                ours = format_mean_std(r.our_mean, r.our_std, r.our_metric)
                paper_v = f"{r.paper_mean:g}" + ("" if np.isnan(r.paper_std) else f" ± {r.paper_std:g}")
                lines.append(f"| {r.our_scenario} | {r.our_algorithm} | {r.our_metric} | {ours} | "
                             f"{_fmt(r.our_success_rate, 2)} | {paper_v} | {_fmt(r.diff_pct, 1)} |")
            lines.append("")
        elif table is None:
            lines += ["The article gives this comparison as percentages only (see the claims above); "
                      f"our full table is in `{name}/summary.md`.", ""]
        for fig in figures.get(name, [])[:4]:
            rel = fig.relative_to(rep.out_dir)
            lines.append(f"![{fig.stem}]({rel.as_posix()})")
        lines.append("")
    cfg = load_config(EXPERIMENTS[3][1])
    lines += ["## Parameters", "",
              f"- robot: {asdict(cfg.robot)}", f"- DWA: {asdict(cfg.dwa)}", f"- simulation: {asdict(cfg.simulation)}",
              f"- global planner: {asdict(cfg.global_planner)}", f"- metric thresholds: {cfg.metrics.as_dict()}",
              "- statistics: successful trials only; Welch t-test p-values Holm-adjusted per table; alpha 0.05", ""]
    return "\n".join(lines) + "\n"


def reproduce(out: str | Path = "results/reproduction", trials: int | None = None, quick: bool = False,
              workers: int | None = None, executor: Executor | None = None, alpha: float = 0.05,
              progress: Callable[[str, int, int], None] | None = None, figures: bool = True, *,
              force: bool = False, resume: bool = False, notify: Callable[[str], None] | None = None,
              argv: list[str] | None = None) -> Reproduction:
    """Run every experiment into one results folder `out` (staged, locked and placed like a run's,
    see :mod:`soadwa_cli.outputs`). Each experiment is checkpointed in the staging folder as it
    runs and recorded when its statistics and figures are done; with `resume`, an interrupted
    reproduction skips the finished experiments and continues the unfinished one from its
    checkpoint. An interrupt raises :class:`~soadwa_cli.errors.Interrupted` counting the trials
    of all experiments."""
    import json

    from soadwa_cli.analysis.plots import plot_results
    from soadwa_cli.analysis.reporting import command_line, write_manifest
    from soadwa_cli.analysis.runs import run_into, total_trials
    from soadwa_cli.errors import InputError, Interrupted
    from soadwa_cli.experiments.checkpoint import count_finished, fingerprint
    from soadwa_cli.fileio import atomic_write_json
    from soadwa_cli.outputs import INTERNAL, MANIFEST, ResultsFolder

    n_trials = trials if trials is not None else (QUICK_TRIALS if quick else None)
    t0 = time.perf_counter()
    out = Path(out)
    say = notify or (lambda message: None)
    configs = [(label, name, load_config(name).with_overrides(trials=n_trials)) for label, name in EXPERIMENTS]
    total = sum(total_trials(cfg) for _, _, cfg in configs)
    prints = {name: fingerprint(cfg, cfg.keep_trajectories) for _, name, cfg in configs}
    own_print = json.dumps({"experiments": prints, "alpha": alpha, "figures": figures}, sort_keys=True)
    folders, trials_by, pairwise_by, anova_by, figs = {}, {}, {}, {}, {}
    done_trials, skipped, name = 0, 0, EXPERIMENTS[0][1]
    with ResultsFolder(out, force=force, resume=resume, notify=say) as rf:
        stage = rf.stage
        state_path = rf.internal / "reproduce.json"
        state = {"fingerprint": own_print, "finished": {}}
        if state_path.is_file():
            try:
                state = json.loads(state_path.read_text())
            except ValueError:
                state = {"fingerprint": None}
            if state.get("fingerprint") != own_print:
                raise InputError(f"--resume: the checkpoint in {stage} was made with other settings (trials, quick "
                                 "or the configs differ); run without --resume to start over")
        elif resume and not rf.resumed:
            say(f"note: no interrupted reproduction to resume in {out}; starting from the beginning")
        atomic_write_json(state_path, state)
        own = executor is None
        pool = make_executor(workers) if own else executor
        try:
            for label, name, cfg in configs:
                folder = stage / name
                n = total_trials(cfg)
                if name not in state["finished"] or not (folder / MANIFEST).is_file():
                    if not (folder / MANIFEST).is_file():
                        cb = (lambda done, tot, _l=label: progress(_l, done, tot)) if progress else None
                        with ResultsFolder(folder, resume=True, lock=False, label=f"{label} folder") as sub:
                            run_into(sub, cfg, f"reproduce ({label})", executor=pool, workers=workers,
                                     progress=cb, argv=argv)
                            sub.commit()
                    write_stats(folder, reference=cfg.reference_algorithm, alpha=alpha)
                    made = [p.relative_to(folder).as_posix() for p in plot_results(folder)] if figures else []
                    state["finished"][name] = {"figures": made}
                    atomic_write_json(state_path, state)
                else:
                    skipped += 1
                    if progress:
                        progress(label, n, n)
                figs[name] = [out / name / rel for rel in state["finished"][name]["figures"]]
                folders[name] = out / name
                trials_by[name] = pd.read_csv(folder / "trials.csv")
                anova_by[name] = pd.read_csv(folder / "stats_anova.csv")
                pairwise_by[name] = pd.read_csv(folder / "stats_pairwise.csv")
                done_trials += n
        except Interrupted as exc:
            if own:
                stop_executor(pool, now=True)
            if (stage / name / MANIFEST).is_file():  # its trials are done; its statistics or figures are not
                current = next(total_trials(c) for _, other, c in configs if other == name)
            else:
                current = count_finished(stage / f".{name}.partial" / INTERNAL)
            raise Interrupted(exc.signum, done_trials + current, total, str(stage)) from None
        except BaseException:
            if own:
                stop_executor(pool, now=True)
            raise
        if own:
            pool.shutdown(wait=True)
        comparison = compare_tables(trials_by)
        claims = evaluate_claims(trials_by, pairwise_by, anova_by, alpha)
        atomic_write_csv(stage / "comparison.csv", comparison)
        atomic_write_csv(stage / "claims.csv", claims)
        for label, name in EXPERIMENTS:
            src = stage / name / "summary.md"
            atomic_write_text(stage / f"{name}.md", src.read_text())
        rep = Reproduction(out, folders, comparison, claims, time.perf_counter() - t0)
        used = n_trials if n_trials is not None else load_config(EXPERIMENTS[0][1]).trials
        atomic_write_text(stage / "report.md", report_markdown(rep, used, quick, figs))
        argv = list(sys.argv if argv is None else argv)
        write_manifest(stage, {"tool": "soadwa", "kind": "reproduction", "version": __version__,
                               "command": "reproduce", "command_line": command_line(argv), "argv": argv,
                               "trials": used, "quick": quick, "alpha": alpha, "figures": figures,
                               "experiments": [{"label": label, "name": name} for label, name in EXPERIMENTS],
                               "resume": {"resumed": rf.resumed, "experiments_skipped": skipped},
                               "wall_time_s": round(time.perf_counter() - t0, 3),
                               "git_commit": git_commit(), "package_sha256": package_sha256(),
                               "versions": package_versions()})
        rf.commit()
    rep.wall_time_s = time.perf_counter() - t0
    return rep
