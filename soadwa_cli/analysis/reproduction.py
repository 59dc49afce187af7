"""What a reproduction runs and what it returns: its experiments in the report's order
(:data:`EXPERIMENTS`), the subset ``--quick`` keeps, and the :class:`Reproduction` record that
:func:`soadwa_cli.analysis.reproduce.reproduce` returns and the report is written from."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

EXPERIMENTS = [("Table 1", "table1_random_astar"), ("Table 3", "table3_ablation_astar"),
               ("Table 4", "table4_ablation_dwa"), ("Table 5", "table5_soa_dwa"),
               ("Figure 15", "figure15_comparison"), ("Table 6", "table6_lab"),
               ("Beyond the article: local minima", "rooms_local_minima"),
               ("Beyond the article: crowds", "crowd_density")]
# `reproduce --field-planners` runs these too, after the others: the scenarios of Tables 5 and 6 with
# the field's planners (nav2's) beside SOA-DWA, each its own experiment with its own summary and
# paired tests against soa_dwa, never part of the article's tables, comparison or claims.
FIELD_EXPERIMENTS = [("Beyond the article: Table 5 with the field's planners", "table5_field"),
                     ("Beyond the article: Table 6 with the field's planners", "table6_field")]
QUICK_TRIALS = 3
CROWD_EXPERIMENT = "crowd_density"
# nav2's controllers in crowd_density.yaml: the default reproduction's crowd experiment leaves them
# out (the main job stays the article's algorithms beyond the article: with them it would take
# several times as long); `--field-planners` keeps them, `soadwa run crowd_density` runs them all
FIELD_PLANNER_ALGORITHMS = ("dwb", "mppi", "rpp")
# The experiments whose per-scenario figures (a trajectory figure and a box plot per scenario) the
# reproduction leaves to `soadwa plot`: the crowd experiment's 40 scenarios would add 80 figures that
# report.md does not show, a quarter of the whole job's CPU time. Its folder holds what
# `soadwa run crowd_density` writes (the density table and figures, which the report shows); the
# report gives the command that draws the rest.
PLOT_LATER = (CROWD_EXPERIMENT,)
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
    # where each experiment's files are now (the staging folder while the report is written; None: `folders`)
    sources: dict[str, Path] | None = None
    # the wall time split at the end of the last trial: start to that end, and that end to the end
    # (statistics, figures not yet drawn, comparison, claims, report, manifest)
    trials_wall_s: float | None = None
    after_trials_s: float | None = None
    # each experiment's report parts made when it finished (report.report_parts; None: made by the report)
    report_parts: dict[str, dict] | None = None
    # the experiments run, (label, config name), in order (None: EXPERIMENTS; --field-planners adds
    # FIELD_EXPERIMENTS)
    experiments: list[tuple[str, str]] | None = None
