"""A run's summary tables: summary.csv's rows and summary.md's text, and the counts and formats
they share (outcome counts, rates with their Wilson interval, mean ± std).

summary.csv (:func:`summarise`) has one row per scenario x algorithm x metric: the article's and
soadwa's path metrics (:data:`SUMMARY_METRICS`) and the episode metrics (social and motion,
:data:`~soadwa_cli.metrics.EPISODE_METRIC_NAMES`) as mean +- std over successful trials; and, for
closed-loop algorithms, the outcome rates (:data:`RATE_METRICS`) over all trials, each with its
event ``count`` and Wilson 95 % interval (``ci_low``, ``ci_high``). Every row carries the success
rate with its Wilson 95 % interval (``success_ci_low``, ``success_ci_high``;
:func:`~soadwa_cli.analysis.stat_tests.wilson_interval`). summary.md shows the article's layout (only
:data:`SUMMARY_METRICS`, success as "23/30 (59-88 %)") and one table of the outcome rates.

The result files that hold them are written by :mod:`soadwa_cli.analysis.reporting`.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np
import pandas as pd

from soadwa_cli.analysis.stat_tests import wilson_interval
from soadwa_cli.metrics import EPISODE_METRIC_NAMES

# the metrics of the article-layout tables (summary.md, the sweeps' tables)
SUMMARY_METRICS = ["path_points", "turning_points", "nonsmooth_turning_points", "total_turning_angle_deg",
                   "path_length_m", "planning_time_s", "travel_time_s", "min_clearance_m",
                   "length_ratio"]  # path length / optimal length: only scenarios with a .scen problem set
CSV_METRICS = SUMMARY_METRICS + list(EPISODE_METRIC_NAMES)  # summary.csv: also the social and motion metrics
# Outcome rates over all trials of a closed-loop algorithm. A collision is robot-at-fault when the
# robot moved at contact (robot_moving_at_contact: commanded speed above episode.MOVING_SPEED);
# pedestrian: collision_with "pedestrian i"; static: every other collision (a static cell, the map edge).
RATE_METRICS = ("collision_rate", "robot_at_fault_collision_rate", "pedestrian_collision_rate",
                "static_collision_rate", "timeout_rate", "stuck_rate")
EPISODE_OUTCOMES = {"reached", "collision", "timeout", "stuck"}
GROUP = ["scenario", "scenario_kind", "map_label", "algorithm"]


def as_bool(values: pd.Series) -> pd.Series:
    """A column of flags as read back from a CSV (bools, 0/1, "True"/"False", empty) as bools;
    anything else (missing) is False."""
    if values.dtype == bool:
        return values
    words = {"true": True, "1": True, "1.0": True, "yes": True}
    return values.map(lambda v: bool(v) if isinstance(v, (bool, np.bool_)) else words.get(str(v).strip().lower(),
                                                                                          False))


def outcome_flags(trials: pd.DataFrame) -> pd.DataFrame:
    """Per trial, whether it had each outcome of :data:`RATE_METRICS` (bool columns, its index)."""
    outcome = trials["outcome"].astype(str)
    collision = outcome == "collision"
    # (an all-empty column reads back from CSV as float NaN)
    hit = (trials["collision_with"].astype(object).where(trials["collision_with"].notna(), "").astype(str)
           if "collision_with" in trials else pd.Series("", index=trials.index))
    moving = as_bool(trials["robot_moving_at_contact"]) if "robot_moving_at_contact" in trials else False
    pedestrian = collision & hit.str.startswith("pedestrian")
    return pd.DataFrame({"collision_rate": collision, "robot_at_fault_collision_rate": collision & moving,
                         "pedestrian_collision_rate": pedestrian, "static_collision_rate": collision & ~pedestrian,
                         "timeout_rate": outcome == "timeout", "stuck_rate": outcome == "stuck"}, index=trials.index)


def outcome_counts(trials: pd.DataFrame) -> dict[str, int]:
    """How many of `trials` had each outcome of :data:`RATE_METRICS` (one scenario x algorithm)."""
    return {key: int(flags.sum()) for key, flags in outcome_flags(trials).items()}


def grouped_outcome_counts(trials: pd.DataFrame, by: list[str]) -> dict[tuple, dict[str, int]]:
    """:func:`outcome_counts` of each group of ``trials.groupby(by, sort=False)`` (by its key), all
    counted at once: the same counts as group by group."""
    flags = outcome_flags(trials)
    sums = flags.groupby([trials[column] for column in by], sort=False).sum()
    return {key: dict(zip(flags.columns, (int(v) for v in row))) for key, row in zip(sums.index, sums.to_numpy())}


def format_rate(count: int, n: int) -> str:
    """A count with its Wilson 95 % interval: "23/30 (59-88 %)"."""
    lo, hi = wilson_interval(count, n)
    return f"{count}/{n}" if n == 0 else f"{count}/{n} ({100 * lo:.0f}-{100 * hi:.0f} %)"


def format_mean_std(mean: float, std: float, metric: str) -> str:
    if np.isnan(mean):
        return "n/a"
    digits = 3 if metric.endswith("_s") else (1 if "points" in metric or metric.endswith("_deg") else 2)
    digits = 4 if metric == "length_ratio" else digits
    std_text = "n/a" if np.isnan(std) else f"{std:.{digits}f}"
    return f"{mean:.{digits}f} ± {std_text}"


def _map_label(trials: pd.DataFrame) -> pd.Series:
    """One map label per scenario: the map name, or 'random (N maps)' when it varies per trial."""
    counts = trials.groupby("scenario")["map"].transform("nunique")
    return trials["map"].where(counts == 1, "random (" + counts.astype(str) + " maps)")


def summarise(trials: pd.DataFrame, metrics: Iterable[str] = CSV_METRICS, rates: bool = True) -> pd.DataFrame:
    """Per scenario x algorithm x metric: n (successful trials), mean, std (ddof=1), success rate
    and its Wilson 95 % interval; with `rates`, for a group that ran episodes, one row per
    :data:`RATE_METRICS` entry: n = every trial, mean = the rate, count, ci_low, ci_high."""
    t = trials.copy()
    t["map_label"] = _map_label(t)
    metrics = [m for m in metrics if m in t.columns]
    order = {name: i for i, name in enumerate(dict.fromkeys(t["algorithm"]))}
    scen_order = {name: i for i, name in enumerate(dict.fromkeys(t["scenario"]))}
    rows = []
    counted = grouped_outcome_counts(t, GROUP) if rates and "outcome" in t else {}
    for key, g in t.groupby(GROUP, sort=False):
        ok = g[as_bool(g["success"])]
        lo, hi = wilson_interval(len(ok), len(g))
        common = {**dict(zip(GROUP, key)), "n_trials": len(g), "n_failed": int(len(g) - len(ok)),
                  "success_rate": len(ok) / len(g), "success_ci_low": lo, "success_ci_high": hi}
        # the metrics as one float block: numpy's mean and std of each column's values (pandas'
        # own Series.mean / std, without bottleneck, are the same sums and quotients)
        block = np.column_stack([ok[m].astype(float).to_numpy() for m in metrics]) if metrics else None
        for c, m in enumerate(metrics):
            vals = block[:, c][~np.isnan(block[:, c])]
            mean = float(vals.mean()) if len(vals) else np.nan
            std = float(vals.std(ddof=1)) if len(vals) > 1 else np.nan
            rows.append({**common, "metric": m, "n": len(vals), "mean": mean, "std": std,
                         "mean_std": format_mean_std(mean, std, m)})
        if rates and g["outcome"].astype(str).isin(EPISODE_OUTCOMES).any():
            for m, count in counted[key].items():
                r_lo, r_hi = wilson_interval(count, len(g))
                rows.append({**common, "metric": m, "n": len(g), "mean": count / len(g), "std": np.nan,
                             "mean_std": format_rate(count, len(g)), "count": count, "ci_low": r_lo, "ci_high": r_hi})
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    columns = [*GROUP[:-1], "algorithm", "metric", "n", "n_trials", "n_failed", "success_rate", "success_ci_low",
               "success_ci_high", "mean", "std", "mean_std", "count", "ci_low", "ci_high"]
    out = out.reindex(columns=columns).rename(columns={"map_label": "map"})
    out["_s"] = out["scenario"].map(scen_order)
    out["_a"] = out["algorithm"].map(order)
    return out.sort_values(["_s", "_a"], kind="stable").drop(columns=["_s", "_a"]).reset_index(drop=True)


def summary_markdown(summary: pd.DataFrame, title: str, thresholds: dict | None = None,
                     metrics: Iterable[str] | None = None) -> str:
    """Markdown tables in the article's layout: one table per scenario, algorithms as rows."""
    lines = [f"# {title}", ""]
    if summary.empty:
        return "\n".join(lines + ["(no trials)", ""])
    metric_order = [m for m in (metrics or SUMMARY_METRICS) if m in set(summary["metric"])]
    for (scen, kind, mp), g in summary.groupby(["scenario", "scenario_kind", "map"], sort=False):
        lines += [f"## {scen} ({kind}, map: {mp})", ""]
        header = ["algorithm", "success"] + metric_order
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "---|" * len(header))
        for alg, ga in g.groupby("algorithm", sort=False):
            by_metric = ga.set_index("metric")
            first = ga.iloc[0]
            cells = [alg, format_rate(int(first["n_trials"] - first["n_failed"]), int(first["n_trials"]))]
            cells += [by_metric.loc[m, "mean_std"] if m in by_metric.index else "" for m in metric_order]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines.append("Means ± standard deviations (ddof = 1) over successful trials; failed trials are counted in "
                 "'success' (successes/trials and the Wilson 95 % interval) and left out of the means.")
    lines += outcome_markdown(summary)
    if thresholds:
        lines += ["", "Metric thresholds: " + ", ".join(f"{k} = {v}" for k, v in thresholds.items())]
    return "\n".join(lines) + "\n"


def outcome_markdown(summary: pd.DataFrame) -> list[str]:
    """The outcome-rate table of summary.md (closed-loop algorithms only; none: no lines)."""
    from soadwa_cli.sim.failure import MOVING_SPEED

    rates = summary[summary["metric"].isin(RATE_METRICS)]
    if rates.empty:
        return []
    names = ["collisions", "robot at fault", "with a pedestrian", "with a static obstacle", "timeouts", "stuck"]
    lines = ["", "## Outcomes", "", "Over all trials: count/trials (Wilson 95 % interval). A collision is the robot's "
             "fault when it moved at contact (commanded speed above "
             f"{MOVING_SPEED:g} m/s).", "",
             "| scenario | algorithm | " + " | ".join(names) + " |", "|" + "---|" * (len(names) + 2)]
    for (scen, alg), g in rates.groupby(["scenario", "algorithm"], sort=False):
        by = g.set_index("metric")["mean_std"]
        lines.append(f"| {scen} | {alg} | " + " | ".join(str(by.get(m, "")) for m in RATE_METRICS) + " |")
    return lines
