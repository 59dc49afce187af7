"""Significance tests and effect sizes over the per-trial table (``trials.csv``).

A *group* is one ``(scenario, map)`` pair. Within a group every algorithm sees the same
perturbation for a given trial index, so trials are paired by ``(trial, seed)``. Only
successful trials (``success`` is True) enter any statistic; failed trials are counted in
``n_failed_*`` columns. Missing metric values (NaN) of successful trials are left out and
mentioned in ``note``.

Tests per group and metric (:func:`anova_table`), across all algorithms with data:

* One-way ANOVA (``scipy.stats.f_oneway``):
  ``F = [SS_between / (k - 1)] / [SS_within / (N - k)]`` with
  ``SS_between = sum_i n_i (mean_i - mean)^2`` and ``SS_within = sum_i sum_j (x_ij - mean_i)^2``;
  ``p`` from the F(k - 1, N - k) distribution.
* Kruskal-Wallis H (``scipy.stats.kruskal``):
  ``H = [12 / (N (N + 1))] sum_i R_i^2 / n_i - 3 (N + 1)``, divided by the tie correction
  ``1 - sum(t^3 - t) / (N^3 - N)``; ``p`` from chi-square with k - 1 degrees of freedom.
* ``significant`` is ``anova_p < alpha`` (raw, unadjusted).

Tests per group, metric and pair "reference vs other" (:func:`pairwise_table`); every
difference is taken as *reference minus other*:

* Welch's t-test (``scipy.stats.ttest_ind(ref, other, equal_var=False)``):
  ``t = (m1 - m2) / sqrt(s1^2/n1 + s2^2/n2)``, Welch-Satterthwaite degrees of freedom.
* Paired t-test (``scipy.stats.ttest_rel``) on trials where both succeeded, matched on
  ``(trial, seed)``: ``t = mean(d) / (sd(d) / sqrt(n))``, ``d = ref - other``, n - 1 df.
* Mann-Whitney U, two-sided (``scipy.stats.mannwhitneyu``); ``U`` is the statistic of the
  reference sample.
* Wilcoxon signed-rank, two-sided (``scipy.stats.wilcoxon``) on the same paired
  differences; zero differences are dropped (``zero_method="wilcox"``).
* Hedges' g: ``g = J (m1 - m2) / s_p`` with
  ``s_p = sqrt(((n1 - 1) s1^2 + (n2 - 1) s2^2) / (n1 + n2 - 2))`` (``s`` with ddof=1) and
  ``J = 1 - 3 / (4 (n1 + n2) - 9)``.
* d_z (paired effect size): ``d_z = mean(d) / sd(d)`` with ddof=1.
* Holm step-down adjustment (:func:`holm_adjust`) per test, the family being all rows of
  the returned table: sort the m finite p-values ascending, ``p_(i) * (m - i + 1)``, running
  maximum, capped at 1. NaN p-values are not in the family and stay NaN.
* ``significant`` is ``p_welch_holm < alpha``.

Degenerate data (n < 2 on a side, zero variance in both samples, identical samples, no
paired trials, a metric that is all NaN) never raises and never yields a silent 0: the
affected statistics are NaN and ``note`` says why. scipy's warnings for such input are
suppressed.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pandas as pd
from scipy import stats as sps

from soadwa_cli.errors import InputError
from soadwa_cli.fileio import atomic_write_csv
from soadwa_cli.metrics import EPISODE_METRIC_NAMES

__all__ = [
    "DEFAULT_METRICS",
    "EPISODE_METRICS",
    "REQUIRED_COLUMNS",
    "ANOVA_COLUMNS",
    "PAIRWISE_COLUMNS",
    "REFERENCE_PREFERENCE",
    "select_metrics",
    "holm_adjust",
    "hedges_g",
    "cohens_dz",
    "anova_table",
    "pairwise_table",
    "restrict_pairwise",
    "compute_stats",
    "read_and_compute",
    "write_stats_tables",
    "write_stats",
    "stats_rich_table",
]

DEFAULT_METRICS: tuple[str, ...] = (
    "path_points",
    "turning_points",
    "nonsmooth_turning_points",
    "total_turning_angle_deg",
    "path_length_m",
    "planning_time_s",
)

#: The social and motion metrics of closed-loop episodes (metrics.py), tested by default where the
#: table has a value for them (NaN throughout, e.g. no pedestrians or no episodes: left out).
EPISODE_METRICS: tuple[str, ...] = EPISODE_METRIC_NAMES

REQUIRED_COLUMNS: tuple[str, ...] = ("scenario", "map", "algorithm", "trial", "seed", "success", "outcome")

#: Default reference: the first of these present in a group, else the algorithm seen last.
REFERENCE_PREFERENCE: tuple[str, ...] = ("soa_dwa", "improved_astar")

ANOVA_COLUMNS: list[str] = [
    "scenario",
    "map",
    "metric",
    "k",
    "n_total",
    "n_failed_excluded",
    "anova_F",
    "anova_p",
    "kruskal_H",
    "kruskal_p",
    "significant",
    "note",
]

PAIRWISE_COLUMNS: list[str] = [
    "scenario",
    "map",
    "metric",
    "reference",
    "algorithm",
    "n_ref",
    "n_other",
    "n_paired",
    "n_failed_ref",
    "n_failed_other",
    "mean_ref",
    "mean_other",
    "std_ref",
    "std_other",
    "welch_t",
    "p_welch",
    "paired_t",
    "p_paired",
    "mannwhitney_U",
    "p_mannwhitney",
    "wilcoxon_W",
    "p_wilcoxon",
    "hedges_g",
    "d_z",
    "p_welch_holm",
    "p_paired_holm",
    "p_mannwhitney_holm",
    "p_wilcoxon_holm",
    "significant",
    "note",
]

_HOLM_PAIRS = (
    ("p_welch", "p_welch_holm"),
    ("p_paired", "p_paired_holm"),
    ("p_mannwhitney", "p_mannwhitney_holm"),
    ("p_wilcoxon", "p_wilcoxon_holm"),
)

_NAN = float("nan")
_TRUE_WORDS = {"true", "1", "yes", "y", "t"}
_FALSE_WORDS = {"false", "0", "no", "n", "f"}


# --------------------------------------------------------------------------- input


def select_metrics(trials: pd.DataFrame, extra: Iterable[str] | None = None) -> list[str]:
    """The metrics to test: those of :data:`DEFAULT_METRICS` present in ``trials``, then those of
    :data:`EPISODE_METRICS` with at least one value there, then ``extra``.

    An extra metric that is not a column of ``trials`` raises :class:`InputError`.
    """
    chosen = [m for m in DEFAULT_METRICS if m in trials.columns]
    chosen += [m for m in EPISODE_METRICS
               if m in trials.columns and pd.to_numeric(trials[m], errors="coerce").notna().any()]
    for name in extra or ():
        if name not in trials.columns:
            raise InputError(f"metric column {name!r} not found in the trials table")
        if name not in chosen:
            chosen.append(name)
    return chosen


def _resolve_metrics(trials: pd.DataFrame, metrics: Sequence[str] | None) -> list[str]:
    if metrics is None:
        return select_metrics(trials)
    if isinstance(metrics, str):
        metrics = [metrics]
    out: list[str] = []
    for name in metrics:
        if name not in trials.columns:
            raise InputError(f"metric column {name!r} not found in the trials table")
        if name in REQUIRED_COLUMNS:
            raise InputError(f"{name!r} is an identifying column, not a metric")
        if name not in out:
            out.append(name)
    return out


def _check_columns(trials: pd.DataFrame, source: str | None = None) -> None:
    if not isinstance(trials, pd.DataFrame):
        raise InputError("the trials table must be a pandas DataFrame", source=source)
    missing = [c for c in REQUIRED_COLUMNS if c not in trials.columns]
    if missing:
        raise InputError(
            "trials table lacks required column(s): " + ", ".join(missing), source=source
        )


def _parse_success(column: pd.Series, source: str | None = None) -> pd.Series:
    """``success`` as a clean bool Series (accepts bools, 0/1 and True/False strings)."""
    if column.dtype == bool:
        return column.astype(bool)

    def one(value):
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, (int, np.integer)) and value in (0, 1):
            return bool(value)
        if isinstance(value, (float, np.floating)) and value in (0.0, 1.0):
            return bool(value)
        if isinstance(value, str):
            word = value.strip().lower()
            if word in _TRUE_WORDS:
                return True
            if word in _FALSE_WORDS:
                return False
        raise InputError(f"column 'success' holds a non-boolean value: {value!r}", source=source)

    return column.map(one).astype(bool)


def _prepare(
    trials: pd.DataFrame, metrics: Sequence[str] | None, source: str | None = None
) -> tuple[pd.DataFrame, list[str]]:
    _check_columns(trials, source)
    metric_list = _resolve_metrics(trials, metrics)
    frame = trials.copy()
    frame["success"] = _parse_success(frame["success"], source)
    for name in metric_list:
        frame[name] = pd.to_numeric(frame[name], errors="coerce").astype(float)
    return frame, metric_list


def _groups(frame: pd.DataFrame):
    """``((scenario, map), sub-frame)`` in order of first appearance."""
    if frame.empty:
        return []
    return list(frame.groupby(["scenario", "map"], sort=False, dropna=False))


def _algorithms(group: pd.DataFrame) -> list:
    return list(pd.unique(group["algorithm"]))


def _default_reference(algorithms: Sequence) -> object | None:
    for name in REFERENCE_PREFERENCE:
        if name in algorithms:
            return name
    return algorithms[-1] if len(algorithms) else None


def _check_alpha(alpha: float) -> float:
    alpha = float(alpha)
    if not 0.0 < alpha < 1.0:
        raise InputError(f"alpha must lie strictly between 0 and 1, got {alpha}")
    return alpha


# --------------------------------------------------------------------------- helpers


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (Wilson 1927; Newcombe 1998, method 3).

    With p = successes / n and z the two-sided normal quantile of `confidence`:
    centre = (p + z^2 / 2n) / (1 + z^2 / n), half-width = z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n).
    (NaN, NaN) when n = 0.
    """
    n = int(n)
    k = int(successes)
    if n <= 0:
        return _NAN, _NAN
    if not 0 <= k <= n:
        raise ValueError(f"successes must lie in 0..{n}, got {k}")
    z = float(sps.norm.ppf(0.5 + confidence / 2))
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # the exact ends at k = 0 and k = n (rounding could leave them a hair off 0 or 1)
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return float(low), float(high)


def holm_adjust(pvalues: Iterable[float]) -> np.ndarray:
    """Holm step-down adjusted p-values, same order as the input.

    NaN entries are left out of the family (m = number of finite p-values) and stay NaN.
    The result is monotone in the order of the raw p-values and capped at 1.
    """
    p = np.asarray(list(pvalues) if not isinstance(pvalues, np.ndarray) else pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    finite = np.flatnonzero(np.isfinite(p))
    m = finite.size
    if m == 0:
        return out
    if np.any((p[finite] < 0) | (p[finite] > 1)):
        raise ValueError("p-values must lie in [0, 1]")
    order = finite[np.argsort(p[finite], kind="mergesort")]
    scaled = (m - np.arange(m)) * p[order]
    out[order] = np.minimum(np.maximum.accumulate(scaled), 1.0)
    return out


def hedges_g(ref: Sequence[float], other: Sequence[float]) -> float:
    """Hedges' g of ``ref - other`` (pooled SD with ddof=1, small-sample factor J). NaN if undefined."""
    a = np.asarray(ref, dtype=float)
    b = np.asarray(other, dtype=float)
    n1, n2 = a.size, b.size
    if n1 < 2 or n2 < 2:
        return _NAN
    pooled = np.sqrt(((n1 - 1) * a.var(ddof=1) + (n2 - 1) * b.var(ddof=1)) / (n1 + n2 - 2))
    if not np.isfinite(pooled) or pooled == 0:
        return _NAN
    j = 1.0 - 3.0 / (4.0 * (n1 + n2) - 9.0)
    return float(j * (a.mean() - b.mean()) / pooled)


def cohens_dz(diff: Sequence[float]) -> float:
    """Paired effect size d_z = mean(d) / sd(d, ddof=1). NaN if n < 2 or sd is 0."""
    d = np.asarray(diff, dtype=float)
    if d.size < 2:
        return _NAN
    sd = d.std(ddof=1)
    if not np.isfinite(sd) or sd == 0:
        return _NAN
    return float(d.mean() / sd)


def _quiet(fn, *args, **kwargs) -> tuple[float, float]:
    """Call a scipy test with warnings silenced; (statistic, p) as floats, NaN if not finite."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        res = fn(*args, **kwargs)
    stat, p = float(res[0]), float(res[1])
    if not (np.isfinite(stat) and np.isfinite(p)):
        return _NAN, _NAN
    return stat, p


def _constant(x: np.ndarray) -> bool:
    return x.size > 0 and bool(np.all(x == x[0]))


def _mean(x: np.ndarray) -> float:
    return float(x.mean()) if x.size else _NAN


def _std(x: np.ndarray) -> float:
    return float(x.std(ddof=1)) if x.size >= 2 else _NAN


class _Side:
    """One algorithm's data in one group for one metric."""

    def __init__(self, group: pd.DataFrame, algorithm, metric: str):
        rows = group[group["algorithm"] == algorithm]
        ok = rows[rows["success"]]
        self.algorithm = algorithm
        self.metric = metric
        self.n_failed = int((~rows["success"]).sum())
        self.n_success = int(len(ok))
        kept = ok[["trial", "seed", metric]].dropna(subset=[metric])
        self.values = kept[metric].to_numpy(dtype=float)
        self.n = int(self.values.size)
        self.duplicates = bool(kept.duplicated(subset=["trial", "seed"]).any())
        self.keyed = kept.drop_duplicates(subset=["trial", "seed"], keep="first")

    def notes(self) -> list[str]:
        name = self.algorithm
        out: list[str] = []
        if self.n_success == 0:
            out.append(f"no successful trials for {name}")
        elif self.n == 0:
            out.append(f"metric all NaN for {name}")
        elif self.n < self.n_success:
            out.append(f"{self.n_success - self.n} missing value(s) for {name} left out")
        if self.n < 2:
            out.append(f"n < 2 for {name}")
        return out


def _join(notes: list[str]) -> str:
    seen: list[str] = []
    for n in notes:
        if n not in seen:
            seen.append(n)
    return "; ".join(seen)


# --------------------------------------------------------------------------- ANOVA


def _anova_row(group: pd.DataFrame, metric: str) -> dict:
    sides = [_Side(group, alg, metric) for alg in _algorithms(group)]
    notes: list[str] = []
    for side in sides:
        notes.extend(side.notes())
    data = [s.values for s in sides if s.n >= 1]
    k = len(data)
    n_total = int(sum(x.size for x in data))
    F = p = H = pk = _NAN
    if n_total == 0:
        notes.append("no data for this metric (all values NaN or all trials failed)")
    elif k < 2:
        notes.append("fewer than 2 algorithms with data")
    elif _constant(np.concatenate(data)):
        notes.append("identical samples (all values equal)")
    else:
        if n_total - k < 1:
            notes.append("ANOVA needs more trials than algorithms")
        elif all(_constant(x) for x in data):
            notes.append("zero variance within every algorithm; ANOVA undefined")
        else:
            F, p = _quiet(sps.f_oneway, *data)
            if np.isnan(p):
                notes.append("ANOVA gave no finite result")
        H, pk = _quiet(sps.kruskal, *data)
        if np.isnan(pk):
            notes.append("Kruskal-Wallis gave no finite result")
    return {
        "k": k,
        "n_total": n_total,
        "n_failed_excluded": int((~group["success"]).sum()),
        "anova_F": F,
        "anova_p": p,
        "kruskal_H": H,
        "kruskal_p": pk,
        "note": _join(notes),
    }


def anova_table(
    trials: pd.DataFrame, metrics: Sequence[str] | None = None, *, alpha: float = 0.05
) -> pd.DataFrame:
    """One-way ANOVA and Kruskal-Wallis across algorithms, per (scenario, map) and metric.

    Successful trials only. Columns: :data:`ANOVA_COLUMNS`.
    """
    alpha = _check_alpha(alpha)
    frame, metric_list = _prepare(trials, metrics)
    rows = []
    for (scenario, map_name), group in _groups(frame):
        for metric in metric_list:
            row = {"scenario": scenario, "map": map_name, "metric": metric}
            row.update(_anova_row(group, metric))
            row["significant"] = bool(np.isfinite(row["anova_p"]) and row["anova_p"] < alpha)
            rows.append(row)
    return _finish(pd.DataFrame(rows, columns=ANOVA_COLUMNS), ["k", "n_total", "n_failed_excluded"])


# --------------------------------------------------------------------------- pairwise


def unpaired_tests(a: np.ndarray, b: np.ndarray, notes: list[str], groups: str = "groups") -> tuple:
    """Welch's t, Mann-Whitney U (two-sided) and Hedges' g of two samples of at least 2 each:
    (t, p_t, U, p_U, g), NaN where a test cannot run; the reason joins `notes`."""
    t = p_t = u = p_u = g = _NAN
    if _constant(a) and _constant(b):
        if a[0] == b[0]:
            notes.append("identical samples")
        else:
            notes.append(f"zero variance in both {groups}")
            u, p_u = _quiet(sps.mannwhitneyu, a, b, alternative="two-sided")
    else:
        t, p_t = _quiet(sps.ttest_ind, a, b, equal_var=False)
        u, p_u = _quiet(sps.mannwhitneyu, a, b, alternative="two-sided")
        g = hedges_g(a, b)
    return t, p_t, u, p_u, g


def paired_tests(x: np.ndarray, y: np.ndarray, notes: list[str]) -> tuple:
    """The paired t, Wilcoxon signed-rank and d_z of at least 2 pairs (x[i], y[i]):
    (t, p_t, W, p_W, d_z), NaN where a test cannot run; the reason joins `notes`."""
    t = p_t = w = p_w = dz = _NAN
    d = x - y
    if np.all(d == 0):
        notes.append("paired differences all zero")
    elif _constant(d):
        notes.append("zero variance of paired differences")
        w, p_w = _quiet(sps.wilcoxon, x, y)
    else:
        t, p_t = _quiet(sps.ttest_rel, x, y)
        w, p_w = _quiet(sps.wilcoxon, x, y)
        dz = cohens_dz(d)
    n_zero = int(np.sum(d == 0))
    if 0 < n_zero < d.size:
        notes.append(f"{n_zero} zero paired difference(s) dropped by Wilcoxon")
    return t, p_t, w, p_w, dz


def _pair_row(ref: _Side, other: _Side) -> dict:
    a, b = ref.values, other.values
    notes = ref.notes() + other.notes()
    row = {
        "n_ref": ref.n,
        "n_other": other.n,
        "n_failed_ref": ref.n_failed,
        "n_failed_other": other.n_failed,
        "mean_ref": _mean(a),
        "mean_other": _mean(b),
        "std_ref": _std(a),
        "std_other": _std(b),
    }
    welch_t = p_welch = mwu = p_mwu = g = _NAN
    if ref.n >= 2 and other.n >= 2:
        welch_t, p_welch, mwu, p_mwu, g = unpaired_tests(a, b, notes)
        if np.isnan(p_welch) and not (_constant(a) and _constant(b)):
            notes.append("Welch test gave no finite result")
    row.update(welch_t=welch_t, p_welch=p_welch, mannwhitney_U=mwu, p_mannwhitney=p_mwu, hedges_g=g)

    for side in (ref, other):
        if side.duplicates:
            notes.append(f"duplicate (trial, seed) rows for {side.algorithm}; first kept for pairing")
    metric = ref.metric
    paired = ref.keyed.merge(other.keyed, on=["trial", "seed"], suffixes=("_ref", "_other"))
    paired = paired.sort_values(["trial", "seed"], kind="mergesort")
    pa = paired[f"{metric}_ref"].to_numpy(dtype=float)
    pb = paired[f"{metric}_other"].to_numpy(dtype=float)
    n_paired = int(pa.size)
    row["n_paired"] = n_paired
    paired_t = p_paired = w = p_w = dz = _NAN
    if n_paired == 0:
        notes.append("no paired trials (no trial where both succeeded)")
    elif n_paired < 2:
        notes.append("fewer than 2 paired trials")
    else:
        paired_t, p_paired, w, p_w, dz = paired_tests(pa, pb, notes)
    row.update(paired_t=paired_t, p_paired=p_paired, wilcoxon_W=w, p_wilcoxon=p_w, d_z=dz)
    row["note"] = _join(notes)
    return row


def pairwise_table(
    trials: pd.DataFrame,
    metrics: Sequence[str] | None = None,
    reference: str | None = None,
    alpha: float = 0.05,
) -> pd.DataFrame:
    """Reference-vs-other tests per (scenario, map), metric and algorithm pair.

    ``reference`` defaults, per group, to "soa_dwa", else "improved_astar", else the
    algorithm that first appears last in the frame. A given reference missing from a group
    skips that group. Holm adjustment runs over all rows of the returned table, per test.
    Columns: :data:`PAIRWISE_COLUMNS`.
    """
    alpha = _check_alpha(alpha)
    frame, metric_list = _prepare(trials, metrics)
    rows = []
    for (scenario, map_name), group in _groups(frame):
        algorithms = _algorithms(group)
        ref_name = _default_reference(algorithms) if reference is None else reference
        if ref_name not in algorithms:
            continue
        others = [alg for alg in algorithms if alg != ref_name]
        for metric in metric_list:
            ref_side = _Side(group, ref_name, metric)
            for alg in others:
                row = {
                    "scenario": scenario,
                    "map": map_name,
                    "metric": metric,
                    "reference": ref_name,
                    "algorithm": alg,
                }
                row.update(_pair_row(ref_side, _Side(group, alg, metric)))
                rows.append(row)
    table = pd.DataFrame(rows, columns=PAIRWISE_COLUMNS)
    for raw, adjusted in _HOLM_PAIRS:
        table[adjusted] = holm_adjust(table[raw].to_numpy(dtype=float)) if len(table) else []
    p_holm = table["p_welch_holm"].to_numpy(dtype=float)
    table["significant"] = np.isfinite(p_holm) & (p_holm < alpha)
    return _finish(table, ["n_ref", "n_other", "n_paired", "n_failed_ref", "n_failed_other"])


def restrict_pairwise(pairwise: pd.DataFrame, algorithms: Iterable, alpha: float = 0.05) -> pd.DataFrame:
    """The :func:`pairwise_table` of the same trials with only `algorithms` kept, from the table of
    all of them: a pair's tests depend on its two samples alone, so the rows whose reference and
    other algorithm are both kept are the same; Holm's adjustment is redone over them (the family
    is the returned table). Valid when the reference of every group is the same in both (a given
    reference, not the per-group default)."""
    alpha = _check_alpha(alpha)
    keep = set(algorithms)
    table = pairwise[pairwise["reference"].isin(keep) & pairwise["algorithm"].isin(keep)].copy()
    for raw, adjusted in _HOLM_PAIRS:
        table[adjusted] = holm_adjust(table[raw].to_numpy(dtype=float)) if len(table) else []
    p_holm = table["p_welch_holm"].to_numpy(dtype=float)
    table["significant"] = np.isfinite(p_holm) & (p_holm < alpha)
    return _finish(table, ["n_ref", "n_other", "n_paired", "n_failed_ref", "n_failed_other"])


def _finish(table: pd.DataFrame, int_columns: list[str]) -> pd.DataFrame:
    for col in int_columns:
        table[col] = table[col].astype("int64")
    table["significant"] = table["significant"].astype(bool)
    table["note"] = table["note"].astype(object)
    for col in table.columns:
        if col not in int_columns and col not in ("scenario", "map", "metric", "reference",
                                                  "algorithm", "significant", "note"):
            table[col] = table[col].astype(float)
    return table.reset_index(drop=True)


# --------------------------------------------------------------------------- entry points


def compute_stats(
    trials: pd.DataFrame,
    metrics: Sequence[str] | None = None,
    reference: str | None = None,
    alpha: float = 0.05,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(anova_table(...), pairwise_table(...))`` for one trials frame."""
    anova = anova_table(trials, metrics, alpha=alpha)
    pairwise = pairwise_table(trials, metrics, reference=reference, alpha=alpha)
    return anova, pairwise


def _trials_path(results: str | Path) -> Path:
    path = Path(results)
    return path / "trials.csv" if path.is_dir() else path


def read_and_compute(
    results: str | Path,
    reference: str | None = None,
    alpha: float = 0.05,
    *,
    metrics: Sequence[str] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Read ``trials.csv`` (``results`` is its folder or the file) and compute its statistics:
    ``(trials, anova, pairwise)``, the tables :func:`write_stats` writes.

    A missing or unreadable file or a missing required column raises :class:`InputError`.
    """
    path = _trials_path(results)
    source = str(path)
    if not path.is_file():
        raise InputError("trials table not found", source=source)
    try:
        trials = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise InputError("trials table is empty", source=source) from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError) as exc:
        raise InputError(f"cannot read trials table: {exc}", source=source) from None
    _check_columns(trials, source)
    try:
        anova, pairwise = compute_stats(trials, metrics, reference=reference, alpha=alpha)
    except InputError as exc:
        if exc.source is None:
            raise InputError(str(exc), source=source) from None
        raise
    return trials, anova, pairwise


def write_stats_tables(results: str | Path, anova: pd.DataFrame, pairwise: pd.DataFrame) -> tuple[Path, Path]:
    """Write ``stats_anova.csv`` and ``stats_pairwise.csv`` next to ``trials.csv``; both paths."""
    folder = _trials_path(results).parent
    anova_path = folder / "stats_anova.csv"
    pairwise_path = folder / "stats_pairwise.csv"
    atomic_write_csv(anova_path, anova)
    atomic_write_csv(pairwise_path, pairwise)
    return anova_path, pairwise_path


def write_stats(
    results: str | Path,
    reference: str | None = None,
    alpha: float = 0.05,
    *,
    metrics: Sequence[str] | None = None,
) -> tuple[Path, Path]:
    """Read ``trials.csv`` (``results`` is its folder or the file) and write
    ``stats_anova.csv`` and ``stats_pairwise.csv`` next to it. Returns both paths.

    A missing or unreadable file or a missing required column raises :class:`InputError`.
    """
    _, anova, pairwise = read_and_compute(results, reference, alpha, metrics=metrics)
    return write_stats_tables(results, anova, pairwise)


# --------------------------------------------------------------------------- terminal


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
