"""How report.md writes numbers: "n/a" for a missing value, a rate in percent, a success rate as
successes/trials with its Wilson 95 % interval, a verdict as yes / **no** / n/a."""

from __future__ import annotations

import numpy as np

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
