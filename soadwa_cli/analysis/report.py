"""``report.md`` of a reproduction, section by section: how it was made, the two methods, a glossary
(:mod:`~soadwa_cli.analysis.glossary`), the claims (:mod:`~soadwa_cli.analysis.claims_report`), where
and why we differ from the article (:mod:`~soadwa_cli.analysis.differences`), each experiment in the order of :data:`EXPERIMENTS`
(:mod:`~soadwa_cli.analysis.article_tables`, the crowds :mod:`~soadwa_cli.analysis.crowd_report`),
the collisions (:mod:`~soadwa_cli.analysis.collisions`), why trials fail
(:mod:`~soadwa_cli.analysis.failure_report`) and the parameters."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import pandas as pd

from soadwa_cli.analysis.article_tables import table_section
from soadwa_cli.analysis.claims_report import claims_section
from soadwa_cli.analysis.collisions import collision_rows, collision_section
from soadwa_cli.analysis.crowd_report import crowd_section, crowd_tables
from soadwa_cli.analysis.differences import differences_section, planned_turning
from soadwa_cli.analysis.failure_report import failure_rows, why_trials_fail
from soadwa_cli.analysis.glossary import glossary_section
from soadwa_cli.analysis.paper import TABLE_CONFIGS
from soadwa_cli.analysis.reporting import git_commit, package_versions
from soadwa_cli.analysis.reproduction import (CROWD_EXPERIMENT, EXPERIMENTS, FIELD_EXPERIMENTS, QUICK_SCENARIOS,
                                              Reproduction)
from soadwa_cli.experiments.config import load_config


FIELD_NAMES = frozenset(name for _, name in FIELD_EXPERIMENTS)


def _config_dict(rep: "Reproduction", name: str) -> dict:
    """An experiment's config as it ran: from the reproduction, else its folder's manifest."""
    import json

    if rep.configs is not None and name in rep.configs:
        return rep.configs[name]
    try:
        return json.loads((rep.folders[name] / "manifest.json").read_text()).get("config", {})
    except (KeyError, OSError, ValueError):
        return {}


def report_parts(label: str, name: str, trials: pd.DataFrame, folder: Path | None, config: dict) -> dict:
    """What the report reads of one experiment that takes time to make, made once the experiment's
    files are written (a reproduction makes it while the next experiment runs; the report makes
    what it is not given): its rows of "Why trials fail" and of "Collisions", for the experiments
    of the article's tables the planned turning of the global paths stored in `folder` (not
    without it), and for the crowd experiment its design and density table."""
    parts = {"failures": failure_rows(label, name, trials), "collisions": collision_rows(label, name, trials)}
    if name in TABLE_CONFIGS.values() and folder is not None:
        parts["planned"] = planned_turning({name: folder})
    if name == CROWD_EXPERIMENT:
        parts["crowd"] = crowd_tables(trials, config)
    return parts


def report_markdown(rep: Reproduction, trials_arg: int, quick: bool, figures: dict[str, list[Path]]) -> str:
    cmp_, claims, sets = rep.comparison, rep.claims, rep.sets
    parts = rep.report_parts or {}
    planned: dict = {}  # the differences read it for the cells of the article's tables only
    for name, folder in (rep.sources or rep.folders).items():
        if name in TABLE_CONFIGS.values():
            planned.update(parts[name]["planned"] if "planned" in parts.get(name, {}) else planned_turning({name: folder}))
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
             "improvements change). Planning times are CPU seconds of the planner calls. Words the report "
             "uses are in the glossary.", ""]
    lines += glossary_section()
    lines += claims_section(claims)
    lines += differences_section(cmp_, claims, planned)
    trials_by = rep.trials if rep.trials is not None else {
        name: pd.read_csv(folder / "trials.csv") for name, folder in rep.folders.items()
        if (folder / "trials.csv").is_file()}
    for label, name in rep.experiments or EXPERIMENTS:
        folder = rep.folders.get(name)
        if folder is None:
            continue
        lines += [f"## {label}: {name}", ""]
        if name == CROWD_EXPERIMENT:
            lines += crowd_section(trials_by.get(name), _config_dict(rep, name), figures.get(name, []), rep.out_dir,
                                   parts.get(name, {}).get("crowd"))
            continue
        if name in FIELD_NAMES:
            lines += [f"The field's planners (nav2's) beside `soa_dwa` on the same worlds: every trial of `{name}` meets "
                      "the world of the same trial of the article's experiment, so its `soa_dwa` rows are that "
                      "experiment's. These rows are not the article's and take no part in its tables or claims; "
                      f"the paired tests against `soa_dwa` are in `{name}/stats_pairwise.csv`.", ""]
        lines += table_section(label, name, cmp_, trials_by.get(name), figures.get(name, []), rep.out_dir)
    lines += collision_section(trials_by, {name: p["collisions"] for name, p in parts.items() if "collisions" in p})
    lines += why_trials_fail(trials_by, {name: p["failures"] for name, p in parts.items() if "failures" in p})
    cfg = load_config(EXPERIMENTS[3][1], overrides=sets)
    lines += ["## Parameters", "",
              f"- robot: {asdict(cfg.robot)}", f"- DWA: {asdict(cfg.dwa)}", f"- simulation: {asdict(cfg.simulation)}",
              f"- global planner: {asdict(cfg.global_planner)}", f"- metric thresholds: {cfg.metrics.as_dict()}",
              "- statistics: successful trials only; Welch t-test p-values Holm-adjusted per table (over the "
              "article's algorithms, or over soadwa's method in its place, for the claims); alpha 0.05", ""]
    return "\n".join(lines) + "\n"
