"""The tests and effect sizes behind the statistics tables, one sample (or pair of samples) at a time.

Wilson's interval of a proportion, McNemar's exact test of paired proportions, Holm's step-down
adjustment, Hedges' g and d_z, and the unpaired (Welch, Mann-Whitney) and paired (paired t,
Wilcoxon signed-rank) tests with the notes that say why a test could not run. :mod:`soadwa_cli.analysis.stats` builds its tables from these
(the formulas are in its docstring), as do :mod:`~soadwa_cli.analysis.compare` and BARN's paired
tests; scipy's warnings for degenerate input are suppressed and give NaN.
"""

from __future__ import annotations

import functools
import inspect
import warnings
from typing import Iterable, Sequence

import numpy as np
from scipy import stats as sps

__all__ = [
    "wilson_interval",
    "holm_adjust",
    "hedges_g",
    "cohens_dz",
    "unpaired_tests",
    "paired_tests",
    "wilcoxon",
    "signed_rank_exact",
    "mcnemar_exact",
]

_NAN = float("nan")


@functools.lru_cache(maxsize=16)
def _normal_quantile(q: float) -> float:
    """The standard normal quantile (scipy's), once per level: summaries ask for thousands of intervals."""
    return float(sps.norm.ppf(q))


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
    z = _normal_quantile(0.5 + confidence / 2)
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


def _plain_samples(args) -> bool:
    """Every argument a 1-D float64 array of at least 2 finite values."""
    return all(isinstance(a, np.ndarray) and a.ndim == 1 and a.dtype == np.float64 and a.size >= 2
               and bool(np.isfinite(a).all()) for a in args)


def _quiet(fn, *args, **kwargs) -> tuple[float, float]:
    """Call a scipy test with warnings silenced; (statistic, p) as floats, NaN if not finite.

    On plain samples (:func:`_plain_samples`) the test's own function is called, without scipy's
    axis / nan_policy decorator and any around it (``inspect.unwrap``: wilcoxon has two): that
    decorator only broadcasts, checks for NaN and too small samples, and inspects the signature,
    which was 40 % of the statistics' time; the results are the same floats (checked on all 6053
    tests of a reproduction, and wilcoxon's 1521)."""
    if _plain_samples(args):
        fn = inspect.unwrap(fn)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        res = fn(*args, **kwargs)
    stat, p = float(res[0]), float(res[1])
    if not (np.isfinite(stat) and np.isfinite(p)):
        return _NAN, _NAN
    return stat, p


# scipy's wilcoxon (method "auto") runs an exact permutation test of the 2^n sign flips for n <= 13
# pairs with ties or zero differences, one Python call per flip (about 0.3-0.7 s a test);
# :func:`signed_rank_exact` gives the same null distribution and p from one matrix product.
_PERMUTATION_MAX_N = 13


def _signed_ranks(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The average ranks of |d| over the non-zero differences (Wilcoxon's zero method) and the
    mask of those differences."""
    nonzero = d != 0
    return sps.rankdata(np.abs(d[nonzero]), method="average"), nonzero


def signed_rank_exact(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Wilcoxon's signed-rank test of the pairs (x, y), two-sided, by the exact null distribution
    of R+ = sum of the ranks of |d| over the positive d = x - y (zeros dropped, ties averaged)
    under every one of the 2^m sign flips of the m non-zero differences: p = min(1, 2 min(P(R+ <=
    r+), P(R+ >= r+))), comparisons within 100 float64 eps of r+, as scipy's permutation test makes
    them (the flips of zero differences only repeat each value 2^zeros times). Returns
    (min(R+, R-), p), as scipy.stats.wilcoxon."""
    d = np.asarray(x, dtype=float) - np.asarray(y, dtype=float)
    return _signed_rank_exact(d, *_signed_ranks(d))


def _signed_rank_exact(d: np.ndarray, ranks: np.ndarray, nonzero: np.ndarray) -> tuple[float, float]:
    """:func:`signed_rank_exact` of the differences d with their :func:`_signed_ranks`."""
    m = ranks.size
    if m == 0:
        return _NAN, _NAN
    positive = d[nonzero] > 0
    r_plus, r_minus = float(ranks[positive].sum()), float(ranks[~positive].sum())
    flips = (np.arange(2 ** m)[:, None] >> np.arange(m)[None, :]) & 1  # each row: which ranks count as positive
    null = flips @ ranks
    gamma = abs(np.finfo(float).eps * 100 * r_plus)
    less = np.count_nonzero(null <= r_plus + gamma) / null.size
    greater = np.count_nonzero(null >= r_plus - gamma) / null.size
    return min(r_plus, r_minus), float(np.clip(2 * min(less, greater), 0.0, 1.0))


def wilcoxon(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """scipy.stats.wilcoxon(x, y) (two-sided, method "auto"): (statistic, p), NaN if not finite;
    its exact permutation case (n <= 13 pairs with ties or zeros) by :func:`signed_rank_exact`."""
    d = np.asarray(x, dtype=float) - np.asarray(y, dtype=float)
    if 0 < d.size <= _PERMUTATION_MAX_N and np.all(np.isfinite(d)):
        ranks, nonzero = _signed_ranks(d)
        if ranks.size and (not np.all(nonzero) or np.unique(ranks).size < ranks.size):
            return _signed_rank_exact(d, ranks, nonzero)
    return _quiet(sps.wilcoxon, x, y)


def _constant(x: np.ndarray) -> bool:
    return x.size > 0 and bool(np.all(x == x[0]))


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
        w, p_w = wilcoxon(x, y)
    else:
        t, p_t = _quiet(sps.ttest_rel, x, y)
        w, p_w = wilcoxon(x, y)
        dz = cohens_dz(d)
    n_zero = int(np.sum(d == 0))
    if 0 < n_zero < d.size:
        notes.append(f"{n_zero} zero paired difference(s) dropped by Wilcoxon")
    return t, p_t, w, p_w, dz


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p of b and c discordant pairs: min(1, 2 P[X <= min(b, c)]),
    X ~ Binomial(b + c, 1/2) (McNemar 1947; the exact form, as in Fagerland et al. 2013). NaN
    when b + c = 0 (no discordant pair: the test is undefined)."""
    b, c = int(b), int(c)
    if b < 0 or c < 0:
        raise ValueError("discordant counts must be non-negative")
    if b + c == 0:
        return _NAN
    return float(min(1.0, 2.0 * sps.binom.cdf(min(b, c), b + c, 0.5)))
