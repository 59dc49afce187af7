"""The report's "Where and why we differ": every large difference of this run from the article,
grouped by its known cause.

The causes are data (``soadwa_cli/data/known_differences.csv``, whose texts sum up docs/guide.md,
"Where we differ from the article"): each names the tables, metrics and algorithms (shell
patterns, ``;``-separated, ``*`` for any) and the claims it explains; a cell takes the first cause
that matches it. The numbers are the run's: a cell is *large* when ours differs from the article's
value by at least :data:`LARGE_DIFF_PCT` % of it, or, against a near-zero article value
(:mod:`~soadwa_cli.analysis.metric_units`), by at least that metric's floor. For the turning of a
closed-loop run, the section adds how much the run's own planned global paths turn (from the
trials' stored paths), which no driving can lower.
"""

from __future__ import annotations

from fnmatch import fnmatch
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from soadwa_cli.analysis.metric_units import NEAR_ZERO_FLOOR, near_zero, signed_with_unit, with_unit
from soadwa_cli.analysis.paper import name_stand_ins, stand_in_label
from soadwa_cli.analysis.report_format import claim_change

LARGE_DIFF_PCT = 20.0
GUIDE = 'docs/guide.md, "Where we differ from the article"'
METRIC_NAMES = {"path_length_m": "path length", "planning_time_s": "planning time",
                "total_turning_angle_deg": "total turning", "turning_points": "turning points",
                "nonsmooth_turning_points": "non-smooth turning points", "path_points": "path points"}


@lru_cache(maxsize=1)
def known_causes() -> pd.DataFrame:
    with resources.files("soadwa_cli.data").joinpath("known_differences.csv").open("r", encoding="utf-8") as fh:
        return pd.read_csv(fh, keep_default_na=False)


def _matches(patterns: str, value: str) -> bool:
    return any(fnmatch(str(value), p.strip()) for p in str(patterns).split(";") if p.strip())


def cause_of(table, metric: str, algorithm: str) -> str | None:
    """The id of the first known cause that covers (table, metric, algorithm), else None."""
    for c in known_causes().itertuples(index=False):
        if _matches(c.tables, table) and _matches(c.metrics, metric) and _matches(c.algorithms, algorithm):
            return c.cause
    return None


def claim_cause(claim: str) -> str | None:
    """The id of the known cause that names `claim`, else None."""
    for c in known_causes().itertuples(index=False):
        if claim in [x.strip() for x in str(c.claims).split(";")]:
            return c.cause
    return None


def cell_difference(row) -> str:
    """One comparison cell's difference: "-98.2 %", or against a near-zero article value the
    absolute difference in the metric's unit ("+1.0 points; article near zero")."""
    if np.isnan(row.our_mean):
        return "n/a"
    if near_zero(row.our_metric, row.paper_mean):
        return f"{signed_with_unit(row.our_mean - row.paper_mean, row.our_metric)} (article near zero)"
    return f"{row.diff_pct:+.1f} %"


def is_large(row) -> bool:
    if np.isnan(row.our_mean):
        return False
    if near_zero(row.our_metric, row.paper_mean):
        return abs(row.our_mean - row.paper_mean) >= NEAR_ZERO_FLOOR.get(row.our_metric, 0.0) > 0
    return bool(np.isfinite(row.diff_pct) and abs(row.diff_pct) >= LARGE_DIFF_PCT)


def why_link(row) -> str:
    """The cause of a large cell as a link into the report's section ('' for the others)."""
    if not is_large(row):
        return ""
    cause = cause_of(row.table, row.our_metric, row.our_algorithm)
    return f"[{cause}](#{cause})" if cause else "unexplained"


def planned_turning(folders: dict[str, Path]) -> dict[tuple[str, str, str], tuple[float, int]]:
    """(config, scenario, algorithm) -> (mean total turning of the stored global paths in deg, how
    many), from each experiment's trajectories.npz."""
    from soadwa_cli.analysis.trajectories import load_artifacts
    from soadwa_cli.metrics import MetricThresholds, total_turning_angle_deg

    out: dict[tuple[str, str, str], list[float]] = {}
    for name, folder in folders.items():
        path = Path(folder) / "trajectories.npz"
        if not path.is_file():
            continue
        try:
            arts = load_artifacts(path)
        except (OSError, ValueError):
            continue
        for (scenario, _), algs in arts.items():
            for alg, arrays in algs.items():
                p = arrays.get("path")
                if alg.startswith("_") or p is None or len(p) < 3:
                    continue
                out.setdefault((name, scenario, alg), []).append(
                    total_turning_angle_deg(np.asarray(p, float)[:, :2], MetricThresholds()))
    return {k: (float(np.mean(v)), len(v)) for k, v in out.items()}


def _cell(r, planned: dict) -> str:
    text = (f"{r.our_scenario} {stand_in_label(r.our_algorithm)}: ours {with_unit(r.our_mean, r.our_metric)} "
            f"vs the article's {with_unit(r.paper_mean, r.our_metric)}, {cell_difference(r)}")
    plan = planned.get((r.our_config, r.our_scenario, r.our_algorithm))
    if plan and r.our_metric == "total_turning_angle_deg" and abs(plan[0] - r.our_mean) > 0.5:  # driven, not planned
        text += f"; its planned global path alone turns {plan[0]:.0f} deg (mean of {plan[1]} stored)"
    return text


def differences_section(comparison: pd.DataFrame, claims: pd.DataFrame | None = None,
                        planned: dict | None = None) -> list[str]:
    """The section: per known cause its text, this run's large cells (article method and
    soadwa's) and the claims it explains, with this run's numbers."""
    planned = planned or {}
    cmp_ = comparison.sort_values("method", kind="stable")  # the article's method first
    rows = [r for r in cmp_.itertuples(index=False) if is_large(r)]
    n_cells = sum(1 for r in cmp_.itertuples(index=False) if not np.isnan(r.our_mean))
    lines = ["## Where and why we differ", "",
             f"A cell of the article's tables differs *largely* when ours is off the article's value by "
             f"{LARGE_DIFF_PCT:.0f} % of it or more (against a near-zero article value: by the metric's floor or "
             f"more); {len(rows)} of this run's {n_cells} cells do. Each is listed under its cause, from a "
             f"small registry of known causes keyed by table, metric and algorithm "
             f"(`soadwa_cli/data/known_differences.csv`, summing up {GUIDE}); every number is this run's. "
             "The tables below mark each large cell with its cause in their column *why*.", ""]
    by_cause: dict[str, list] = {}
    for r in rows:
        by_cause.setdefault(cause_of(r.table, r.our_metric, r.our_algorithm) or "unexplained", []).append(r)
    claim_rows = claims if claims is not None else pd.DataFrame(columns=["claim"])
    for c in known_causes().itertuples(index=False):
        cells = by_cause.get(c.cause, [])
        explained = [x for x in claim_rows.itertuples(index=False) if claim_cause(x.claim) == c.cause]
        if not cells and not explained:
            continue
        lines += [f"### {c.cause}", "", f"**{c.title[0].upper() + c.title[1:]}.** {c.text} (See {GUIDE}.)", ""]
        groups: dict[tuple, list] = {}
        for r in cells:
            groups.setdefault((r.table, r.our_metric), []).append(r)
        for (table, metric), grp in groups.items():
            lines.append(f"- Table {table}, {METRIC_NAMES.get(metric, metric)} ({len(grp)} cell{'s' * (len(grp) > 1)}): "
                         + "; ".join(_cell(r, planned) for r in grp) + ".")
        for x in explained:
            paper = ("the article's direction only" if pd.isna(x.paper_change_pct)
                     else f"the article's {x.paper_change_pct:+.1f} %")
            lines.append(f"- Claim {x.claim} ({name_stand_ins(str(x.statement))}): ours {claim_change(x)} against "
                         f"{paper}.")
        lines.append("")
    if by_cause.get("unexplained"):
        lines += ["### unexplained", "", "No known cause covers these cells:", ""]
        lines += [f"- Table {r.table}: {_cell(r, planned)}." for r in by_cause["unexplained"]] + [""]
    return lines
