"""The statistics tables of a run in the terminal: a compact :class:`rich.table.Table` of
``soadwa stats`` (ANOVA p, and the Holm-adjusted Welch p with Hedges' g per other algorithm)."""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["stats_rich_table"]

_NAN = float("nan")


def _fmt_p(p: float) -> str:
    if p is None or not np.isfinite(p):
        return "–"
    return f"{p:.1e}" if p < 1e-3 else f"{p:.3f}"


def _fmt_g(g: float) -> str:
    return "–" if g is None or not np.isfinite(g) else f"{g:+.2f}"


def stats_rich_table(anova: pd.DataFrame, pairwise: pd.DataFrame, *, title: str | None = None):
    """A compact :class:`rich.table.Table`: group, metric, ANOVA p and, per other algorithm,
    the Holm-adjusted Welch p with Hedges' g in brackets (bold when significant).

    Returns the table; printing is left to the caller.
    """
    from rich.table import Table
    from rich.text import Text

    refs = list(pd.unique(pairwise["reference"])) if len(pairwise) else []
    others = list(pd.unique(pairwise["algorithm"])) if len(pairwise) else []
    if title is None:
        title = "Statistics: ANOVA p; Welch p (Holm) and Hedges' g"
        if len(refs) == 1:
            title += f" vs {refs[0]}"
    table = Table(title=title, title_justify="left")
    table.add_column("group")
    table.add_column("metric")
    table.add_column("ANOVA p", justify="right")
    show_ref = len(refs) > 1
    if show_ref:
        table.add_column("reference")
    for alg in others:
        table.add_column(f"{alg} p (g)", justify="right")

    keys: list[tuple] = []
    for frame in (anova, pairwise):
        for rec in frame[["scenario", "map", "metric"]].itertuples(index=False, name=None):
            if rec not in keys:
                keys.append(rec)
    anova_p = {
        (r.scenario, r.map, r.metric): r.anova_p
        for r in anova[["scenario", "map", "metric", "anova_p"]].itertuples(index=False)
    }
    pair_rows = {
        (r.scenario, r.map, r.metric, r.algorithm): r
        for r in pairwise.itertuples(index=False)
    }
    for scenario, map_name, metric in keys:
        cells: list = [
            Text(f"{scenario}/{map_name}"),
            Text(str(metric)),
            Text(_fmt_p(anova_p.get((scenario, map_name, metric), _NAN))),
        ]
        if show_ref:
            ref = next(
                (r.reference for k, r in pair_rows.items() if k[:3] == (scenario, map_name, metric)),
                "",
            )
            cells.append(Text(str(ref)))
        for alg in others:
            r = pair_rows.get((scenario, map_name, metric, alg))
            if r is None:
                cells.append(Text(""))
                continue
            cells.append(
                Text(
                    f"{_fmt_p(r.p_welch_holm)} ({_fmt_g(r.hedges_g)})",
                    style="bold" if bool(r.significant) else "",
                )
            )
        table.add_row(*cells)
    return table
