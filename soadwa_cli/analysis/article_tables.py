"""The report's section of each experiment but the crowds': our table beside the article's (mean ±
std and successes/trials of every cell of comparison.csv, the difference in percent), Table 3
under both readings of the pruning's two passes, and the experiment's figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from soadwa_cli.analysis.differences import cell_difference, why_link
from soadwa_cli.analysis.metric_units import unit
from soadwa_cli.analysis.paper import ARTICLE_SECTIONS, stand_in_label
from soadwa_cli.analysis.report_format import _fmt, _success
from soadwa_cli.analysis.summary import format_mean_std


def _u(text: str, metric: str) -> str:
    """`text` (a value or mean ± std) followed by `metric`'s unit."""
    u = unit(metric)
    return f"{text} {u}" if u and text != "n/a" else text

#: Table 3's rows of the other reading of the article's two passes of pruning (experiments/algorithms.yaml)
READING_ONE = {"astar_pruned": "astar_pruned_two_pass", "improved_astar": "improved_astar_two_pass"}


def pruning_readings(cmp_rows: pd.DataFrame, trials: pd.DataFrame | None) -> list[str]:
    """Table 3 under both readings of the article's pruning beside the article: reading 2 (the article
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
    out = [f"Both readings of the pruning's two passes (the article's {ARTICLE_SECTIONS['pruning']}) beside the article: reading 2 (pass 1 keeps "
           "the corners, pass 2 reconnects back from the goal; `turning_reconnect`, the article profile's, chosen "
           "by the criterion fixed in advance) and reading 1 (`two_pass`: a forward line-of-sight pass, whose "
           "backward pass changes nothing; the `*_two_pass` rows).", "",
           "| scenario | algorithm | metric | paper | reading 2 | reading 1 |", "|---|---|---|---|---|---|"]
    for r in rows.sort_values(["our_scenario", "our_algorithm", "metric"], kind="stable").itertuples(index=False):
        key = (r.our_scenario, READING_ONE[r.our_algorithm])
        one = means.loc[key, r.our_metric] if key in means.index and r.our_metric in means.columns else np.nan
        out.append(f"| {r.our_scenario} | {r.our_algorithm} | {r.our_metric} | {_u(f'{r.paper_mean:g}', r.our_metric)} | "
                   f"{_u(_fmt(r.our_mean, 2), r.our_metric)} | {_u(_fmt(one, 2), r.our_metric)} |")
    return out + [""]


def table_section(label: str, name: str, comparison: pd.DataFrame, trials: pd.DataFrame | None,
                  figures: list[Path], out_dir: Path) -> list[str]:
    """The section of experiment `name` (labelled `label`, "Table 3", ...) below its heading: its
    rows of the comparison beside the article's values (Table 3 also under both readings, from
    its `trials`), or why the article has no table, then its trajectory and box-plot `figures`
    (linked relative to the reproduction's folder `out_dir`)."""
    lines: list[str] = []
    table = {"Table 1": 1, "Table 3": 3, "Table 4": 4, "Table 5": 5, "Table 6": 6}.get(label)
    sub = comparison[comparison["our_config"] == name]
    if len(sub):
        lines += ["Ours (mean ± std over successful trials, and successes/trials with the Wilson 95 % "
                  "interval) beside the article's value; `*_plus` rows are soadwa's method. The difference is "
                  "in percent of the article's value, or in the metric's unit where that value is near zero; "
                  "*why* links a large difference to its cause (\"Where and why we differ\").", "",
                  "| scenario | algorithm | metric | ours | success | paper | difference | why |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in sub.sort_values(["our_scenario", "metric"], kind="stable").itertuples(index=False):
            ours = _u(format_mean_std(r.our_mean, r.our_std, r.our_metric), r.our_metric)
            paper_v = _u(f"{r.paper_mean:g}" + ("" if np.isnan(r.paper_std) else f" ± {r.paper_std:g}"), r.our_metric)
            lines.append(f"| {r.our_scenario} | {stand_in_label(r.our_algorithm)} | {r.our_metric} | {ours} | "
                         f"{_success(r.our_success_rate, r.our_n_trials)} | {paper_v} | {cell_difference(r)} | "
                         f"{why_link(r)} |")
        lines.append("")
        if table == 3:
            lines += pruning_readings(sub, trials)
    elif table is None:
        why = ("Figure 15 gives percentages only; see the claims above" if label == "Figure 15"
               else "it goes beyond the article")
        lines += [f"The article gives no table for this experiment ({why}); our full table is in "
                  f"`{name}/summary.md`.", ""]
    for kind, title in (("traj_", "Trajectories"), ("box_", "Box plots")):
        chosen = [f for f in figures if f.name.startswith(kind)]
        if chosen:
            lines += [f"{title}:", ""]
            lines += [f"![{f.stem}]({f.relative_to(out_dir).as_posix()})" for f in chosen]
            lines.append("")
    return lines
