"""How report.md writes numbers: "n/a" for a missing value, a rate in percent, a success rate as
successes/trials with its Wilson 95 % interval, a verdict as yes / **no** / n/a."""

from __future__ import annotations

import numpy as np

from soadwa_cli.analysis.metric_units import signed_with_unit
from soadwa_cli.analysis.paper import METRIC_NAMES
from soadwa_cli.analysis.summary import format_rate


def _fmt(v, digits=2) -> str:
    return "n/a" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{v:.{digits}f}"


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


def claim_change(c, prefix: str = "") -> str:
    """A claim's change (a row of claims.csv; `prefix` "soadwa_" for soadwa's method): in percent, or,
    where every baseline is near zero, the absolute difference in the metric's unit, the near-zero
    baselines named; a percentage over some of the pairs names the near-zero ones left out."""
    pct = getattr(c, f"{prefix}our_change_pct", None)
    diff = getattr(c, f"{prefix}our_difference", None)
    near = getattr(c, f"{prefix}near_zero_baselines", None)
    metric = getattr(c, "our_metric", None) or METRIC_NAMES.get(c.metric, c.metric)
    near = _near_text(near) if isinstance(near, str) and near else ""
    if _missing(pct) and near and not _missing(diff):
        return f"{signed_with_unit(diff, metric)} (absolute: {near})"
    text = "n/a" if _missing(pct) else f"{pct:+.1f} %"
    return f"{text} (left out: {near})" if near and not _missing(pct) else text


def _near_text(near: str) -> str:
    """"s1: dwa 0 points; s2: dwa 0 points" -> "near-zero baseline dwa 0 points in s1, s2"."""
    by: dict[str, list[str]] = {}
    for part in near.split("; "):
        scen, _, what = part.partition(": ")
        by.setdefault(what, []).append(scen)
    return "; ".join(f"near-zero baseline {what} in {', '.join(scens)}" for what, scens in by.items())
