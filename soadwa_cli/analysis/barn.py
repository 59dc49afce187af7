"""BARN's own outputs: its aggregation and ours, paired tests, a figure and a report section.

Reads the per-trial BARN columns of ``trials.csv`` (written by :mod:`soadwa_cli.benchmarks.barn`
for BARN scenarios): ``barn_world``, ``barn_run``, ``barn_path_length_m`` (L, the world's A* path
length in m), ``barn_time_s`` (T, BARN's clock), ``barn_success``, ``barn_collision``,
``barn_timeout`` and the scores

* ``barn_score``     = 1[success] OT / clip(T, 2 OT, 8 OT), OT = L / 2 (the challenge's ``run.py``
  since 2024-02-04; upper bound 8 OT, lower bound 2 OT),
* ``barn_score_4ot`` = 1[success] OT / clip(T, 4 OT, 8 OT) (its 2022-2023 version).

Both score columns are checked against these formulas recomputed from L and T; a trial whose
column differs is counted in the summary's ``note`` (and so in the report), since a column that
is not the formula its name says would put our number in the wrong column beside the published
ones. A third score, ``1[success] OT / T`` (no clip), is derived here from L and T: it is the metric of
the README's first published DWA numbers (commit 9eb0fa1, 2022-03-28), so that row too has a
like-for-like number of ours.

*Conditions.* Rows without a ``barn_world`` are not BARN rows and are left out. A config that
makes one scenario per world forms one condition of all its BARN rows (``all BARN scenarios``);
otherwise each scenario is its own condition (say, the static worlds and the same worlds with
pedestrians). The rule: if every BARN scenario holds exactly one world, one condition; else one
per scenario.

*Aggregations* (:func:`barn_summary`, per condition and algorithm):

* BARN's (``report_test.py``): every quantity is averaged over the runs of a world, then over the
  worlds: success, collision and timeout rates, the scores; its time is the mean over the worlds
  with at least one success of the mean time of their successful runs.
* ours: rates over all trials (pooled) with Wilson 95 % score intervals
  (:func:`soadwa_cli.analysis.stat_tests.wilson_interval`; they treat trials as independent, so they
  are too narrow when worlds differ much); scores as mean +- std (ddof = 1) over trials, and the
  std over worlds of the per-world means (the spread BARN's aggregation averages over), and a
  95 % Student-t interval of BARN's score over worlds (``score_barn_low``, ``score_barn_high``:
  the worlds as the sample, which the Wilson intervals of the rates are not); the mean BARN time
  of the successful trials.

The two aggregations agree on a balanced design (the same number of runs in every world) for the
rates and scores; they differ when worlds have different numbers of runs.

*Paired tests* (:func:`barn_pairs`, reference against each other algorithm, per condition): trials
are matched on (scenario, world, run, seed); every matched pair enters, failures with score 0.

* scores (``barn_score``, ``barn_score_4ot``): the paired t-test and the Wilcoxon signed-rank test
  (zero differences dropped) with d_z = mean(d) / sd(d), d = reference - other
  (:func:`soadwa_cli.analysis.stat_tests.paired_tests`);
* success (``barn_success``): McNemar's exact test on the discordant pairs: b = reference succeeds
  and the other fails, c = the reverse; under H0 b ~ Binomial(b + c, 1/2), two-sided
  p = min(1, 2 P[X <= min(b, c)]) (McNemar 1947; the exact form, as in Fagerland et al. 2013).
  With no discordant pair it is undefined (NaN, with a note).

The runs of one world are repeated measures of it, not independent samples, so the same score
tests are also run on the per-world means of the matched trials (``unit`` = "world", one pair
per world): these respect the benchmark's design (worlds are what is sampled), the trial rows
(``unit`` = "trial") have more pairs but take runs as independent and so overstate the evidence
when worlds differ much.

Holm's step-down adjustment runs per test (paired t, Wilcoxon, McNemar) over every row of the
returned table (:func:`soadwa_cli.analysis.stat_tests.holm_adjust`). ``significant`` is fixed in
advance: the Holm-adjusted Wilcoxon p for the scores (the scores are bounded and heaped at 0, so
the rank test is the primary one), the Holm-adjusted McNemar p for success, each below alpha.

*Published numbers*: ``soadwa_cli/data/barn_published.csv`` (the challenge README's Gazebo DWA
baseline, with source commit and clip variant); :func:`barn_markdown` sets our algorithms beside
them as a cross-check, never as a claim.

*Figure* (:func:`barn_figure`): per-world mean score (2 OT clip) against L, one marker set per
algorithm and a binned mean line. Bins fixed in advance: equal-count bins of the worlds' L,
``min(8, max(1, n_worlds // 5))`` of them, the line through (median L, mean score) per bin.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats as sps

from soadwa_cli.analysis.stat_tests import holm_adjust, paired_tests, wilson_interval
from soadwa_cli.analysis.stats import REFERENCE_PREFERENCE
from soadwa_cli.errors import InputError

__all__ = [
    "BARN_COLUMNS",
    "SCORE_COLUMNS",
    "SUMMARY_COLUMNS",
    "PAIRS_COLUMNS",
    "FIGURE_NAME",
    "is_barn",
    "barn_rows",
    "barn_summary",
    "barn_pairs",
    "mcnemar_exact",
    "published_baselines",
    "barn_markdown",
    "barn_figure",
    "thin",
    "world_interval",
    "write_barn_outputs",
]

BARN_COLUMNS: tuple[str, ...] = (
    "barn_world", "barn_run", "barn_path_length_m", "barn_time_s",
    "barn_success", "barn_collision", "barn_timeout", "barn_score", "barn_score_4ot",
)
BOOL_COLUMNS = ("barn_success", "barn_collision", "barn_timeout")
#: score column -> its clip variant (the key used in barn_published.csv)
SCORE_COLUMNS = {"barn_score": "2ot", "barn_score_4ot": "4ot", "barn_score_noclip": "none"}
CLIP_TEXT = {"2ot": "clip(T, 2 OT, 8 OT)", "4ot": "clip(T, 4 OT, 8 OT)", "none": "no clip, OT / T"}
FIGURE_NAME = "barn_score_vs_difficulty.png"
ALL_CONDITION = "all BARN scenarios"
MAX_POINTS = 300  # markers per algorithm and panel in the figure
_MARKERS = ("o", "^", "s", "D", "v", "P")  # a shape per algorithm: colours alone are close (soa_dwa, soa_dwa_plus)

SUMMARY_COLUMNS: list[str] = [
    "condition", "algorithm", "n_worlds", "n_trials", "n_success", "n_collision", "n_timeout", "n_other",
    "success_rate", "success_low", "success_high",
    "collision_rate", "collision_low", "collision_high",
    "timeout_rate", "timeout_low", "timeout_high",
    "success_rate_barn", "collision_rate_barn", "timeout_rate_barn",
    "score_barn", "score_barn_low", "score_barn_high", "score_mean", "score_std", "score_world_std",
    "score_4ot_barn", "score_4ot_barn_low", "score_4ot_barn_high", "score_4ot_mean", "score_4ot_std",
    "score_4ot_world_std",
    "score_noclip_barn", "score_noclip_mean", "score_noclip_std",
    "time_success_barn_s", "time_success_mean_s", "time_success_std_s",
    "path_length_mean_m", "note",
]

PAIRS_COLUMNS: list[str] = [
    "condition", "reference", "algorithm", "metric", "unit", "n_pairs",
    "mean_ref", "mean_other", "mean_diff",
    "paired_t", "p_paired", "wilcoxon_W", "p_wilcoxon", "d_z",
    "n_both", "n_ref_only", "n_other_only", "n_neither", "p_mcnemar",
    "p_paired_holm", "p_wilcoxon_holm", "p_mcnemar_holm", "significant", "note",
]

_NAN = float("nan")
_TRUE = {"true", "1", "1.0", "yes", "y", "t"}
_FALSE = {"false", "0", "0.0", "no", "n", "f"}


# --------------------------------------------------------------------------- input


def is_barn(trials: pd.DataFrame) -> bool:
    """True when `trials` has BARN rows (a ``barn_world`` column with at least one value)."""
    return "barn_world" in trials.columns and bool(pd.to_numeric(trials["barn_world"], errors="coerce").notna().any())


def _bools(column: pd.Series, name: str) -> pd.Series:
    if column.dtype == bool:
        return column

    def one(value):
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, (int, float, np.integer, np.floating)) and value in (0, 1):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in _TRUE | _FALSE:
            return value.strip().lower() in _TRUE
        raise InputError(f"column {name!r} holds a non-boolean value: {value!r}")

    return column.map(one).astype(bool)


def barn_rows(trials: pd.DataFrame) -> pd.DataFrame:
    """The BARN rows of a trials frame, typed, with ``condition`` and ``barn_score_noclip`` added
    (and ``_barn_score_expected``, ``_barn_score_4ot_expected``: the scores recomputed from L and T,
    which :func:`barn_summary` checks the columns against, noting any trial that differs).

    A missing BARN column or a non-boolean flag raises :class:`InputError`.
    """
    if not isinstance(trials, pd.DataFrame):
        raise InputError("the trials table must be a pandas DataFrame")
    missing = [c for c in ("scenario", "algorithm", *BARN_COLUMNS) if c not in trials.columns]
    if missing:
        raise InputError("trials table lacks BARN column(s): " + ", ".join(missing))
    world = pd.to_numeric(trials["barn_world"], errors="coerce")
    frame = trials[world.notna()].copy()
    for name in ("barn_world", "barn_run"):
        values = pd.to_numeric(frame[name], errors="coerce")
        if values.isna().any():
            raise InputError(f"column {name!r} holds a non-integer value in a BARN row")
        frame[name] = values.astype("int64")
    for name in BOOL_COLUMNS:
        frame[name] = _bools(frame[name], name)
    for name in ("barn_path_length_m", "barn_time_s", "barn_score", "barn_score_4ot"):
        frame[name] = pd.to_numeric(frame[name], errors="coerce").astype(float)
    ot = frame["barn_path_length_m"] / 2.0
    t = frame["barn_time_s"]
    # NaN for a success without a positive time (no score), 0 for a failure
    frame["barn_score_noclip"] = np.where(frame["barn_success"], ot / t.where(t > 0), 0.0)
    for col, low in (("barn_score", 2.0), ("barn_score_4ot", 4.0)):  # the formulas, to check the columns
        frame[f"_{col}_expected"] = np.where(frame["barn_success"], ot / np.clip(t, low * ot, 8.0 * ot), 0.0)
    worlds_per_scenario = frame.groupby("scenario", sort=False)["barn_world"].nunique()
    one_world_each = bool(len(worlds_per_scenario)) and bool((worlds_per_scenario == 1).all())
    frame["condition"] = ALL_CONDITION if one_world_each else frame["scenario"].astype(str)
    return frame


def _conditions(frame: pd.DataFrame):
    return list(frame.groupby("condition", sort=False)) if len(frame) else []


# --------------------------------------------------------------------------- summary


def _mean(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else _NAN


def _std(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.std(ddof=1)) if x.size >= 2 else _NAN


def world_interval(world_means, confidence: float = 0.95) -> tuple[float, float]:
    """Student-t interval of the mean over worlds: m +- t_{n-1} s / sqrt(n), s the std (ddof = 1)
    of the n per-world means; (NaN, NaN) for fewer than 2 worlds."""
    x = np.asarray(world_means, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return _NAN, _NAN
    half = float(sps.t.ppf(0.5 + confidence / 2, x.size - 1)) * x.std(ddof=1) / np.sqrt(x.size)
    return float(x.mean() - half), float(x.mean() + half)


def _summary_row(g: pd.DataFrame) -> dict:
    n = len(g)
    succ, coll, tout = (g[c].to_numpy(bool) for c in BOOL_COLUMNS)
    other = ~(succ | coll | tout)
    row: dict = {"n_worlds": int(g["barn_world"].nunique()), "n_trials": n, "n_success": int(succ.sum()),
                 "n_collision": int(coll.sum()), "n_timeout": int(tout.sum()), "n_other": int(other.sum())}
    for key, flags in (("success", succ), ("collision", coll), ("timeout", tout)):
        k = int(flags.sum())
        low, high = wilson_interval(k, n)
        row.update({f"{key}_rate": k / n if n else _NAN, f"{key}_low": low, f"{key}_high": high})
    per_world = g.groupby("barn_world", sort=True)
    for key, col in (("success", "barn_success"), ("collision", "barn_collision"), ("timeout", "barn_timeout")):
        row[f"{key}_rate_barn"] = _mean(per_world[col].mean())
    for key, col in (("score", "barn_score"), ("score_4ot", "barn_score_4ot"), ("score_noclip", "barn_score_noclip")):
        world_means = per_world[col].mean()
        row[f"{key}_barn"] = _mean(world_means)
        row[f"{key}_mean"] = _mean(g[col])
        row[f"{key}_std"] = _std(g[col])
        if key != "score_noclip":
            row[f"{key}_world_std"] = _std(world_means)
            row[f"{key}_barn_low"], row[f"{key}_barn_high"] = world_interval(world_means)
    ok = g[g["barn_success"]]
    row["time_success_barn_s"] = _mean(ok.groupby("barn_world")["barn_time_s"].mean()) if len(ok) else _NAN
    row["time_success_mean_s"] = _mean(ok["barn_time_s"])
    row["time_success_std_s"] = _std(ok["barn_time_s"])
    row["path_length_mean_m"] = _mean(per_world["barn_path_length_m"].first())
    notes = []
    if row["n_other"]:
        notes.append(f"{row['n_other']} trial(s) neither success, collision nor timeout")
    both = int((succ & (coll | tout)).sum() + (coll & tout).sum())
    if both:
        notes.append(f"{both} trial(s) with more than one of success, collision, timeout")
    runs = per_world.size()
    if runs.nunique() > 1:
        notes.append(f"unbalanced: {runs.min()} to {runs.max()} runs per world (the aggregations differ)")
    for col, variant in (("barn_score", "2ot"), ("barn_score_4ot", "4ot")):
        if g[col].isna().any():
            notes.append(f"{int(g[col].isna().sum())} missing {col} left out")
        # a column that is not the formula it is labelled with would mislabel the published comparison
        off = int((~np.isclose(g[col], g[f"_{col}_expected"], rtol=1e-6, atol=1e-9) & g[col].notna()).sum())
        if off:
            notes.append(f"{col} of {off} trial(s) is not 1[success] OT / {CLIP_TEXT[variant]} of their L and T")
    row["note"] = "; ".join(notes)
    return row


def barn_summary(trials: pd.DataFrame) -> pd.DataFrame:
    """Per condition and algorithm: counts, rates (pooled, with Wilson 95 % intervals, and BARN's
    per-world-then-over-worlds), the three scores by BARN's aggregation and ours, and the BARN time
    of successful trials. Columns: :data:`SUMMARY_COLUMNS`."""
    frame = barn_rows(trials)
    rows = []
    for condition, cg in _conditions(frame):
        for algorithm, g in cg.groupby("algorithm", sort=False):
            rows.append({"condition": condition, "algorithm": algorithm, **_summary_row(g)})
    return pd.DataFrame(rows, columns=SUMMARY_COLUMNS)


# --------------------------------------------------------------------------- paired tests


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p of b and c discordant pairs: min(1, 2 P[X <= min(b, c)]),
    X ~ Binomial(b + c, 1/2). NaN when b + c = 0 (no discordant pair: the test is undefined)."""
    b, c = int(b), int(c)
    if b < 0 or c < 0:
        raise ValueError("discordant counts must be non-negative")
    if b + c == 0:
        return _NAN
    return float(min(1.0, 2.0 * sps.binom.cdf(min(b, c), b + c, 0.5)))


def _key(frame: pd.DataFrame) -> list[str]:
    return ["scenario", "barn_world", "barn_run"] + (["seed"] if "seed" in frame.columns else [])


def _default_reference(algorithms: Sequence) -> object | None:
    for name in REFERENCE_PREFERENCE:
        if name in algorithms:
            return name
    return algorithms[-1] if len(algorithms) else None


def _score_pair_row(pa: np.ndarray, pb: np.ndarray) -> dict:
    notes: list[str] = []
    row = {"mean_ref": _mean(pa), "mean_other": _mean(pb), "mean_diff": _mean(pa - pb) if pa.size else _NAN}
    t = p_t = w = p_w = dz = _NAN
    if pa.size < 2:
        notes.append("fewer than 2 pairs")
    else:
        t, p_t, w, p_w, dz = paired_tests(pa, pb, notes)
    row.update(paired_t=t, p_paired=p_t, wilcoxon_W=w, p_wilcoxon=p_w, d_z=dz)
    return row | {"note": "; ".join(notes)}


def _success_pair_row(sa: np.ndarray, sb: np.ndarray) -> dict:
    both, ref_only = int((sa & sb).sum()), int((sa & ~sb).sum())
    other_only, neither = int((~sa & sb).sum()), int((~sa & ~sb).sum())
    p = mcnemar_exact(ref_only, other_only)
    note = "no discordant pairs; McNemar undefined" if sa.size and np.isnan(p) else ""
    return {"mean_ref": _mean(sa), "mean_other": _mean(sb), "mean_diff": _mean(sa.astype(float) - sb),
            "n_both": both, "n_ref_only": ref_only, "n_other_only": other_only, "n_neither": neither,
            "p_mcnemar": p, "note": note}


def barn_pairs(trials: pd.DataFrame, reference: str | None = None, alpha: float = 0.05) -> pd.DataFrame:
    """Paired tests of `reference` against each other algorithm, per condition, on trials matched
    on (scenario, world, run, seed): paired t and Wilcoxon on ``barn_score`` and
    ``barn_score_4ot``, McNemar's exact test on ``barn_success`` (``unit`` "trial"); then the
    paired t and Wilcoxon on the per-world means of the same matched trials (``unit`` "world",
    ``n_pairs`` counts worlds); Holm per test over the table.

    `reference` defaults to the first of ``soa_dwa``, ``improved_astar`` present, else the last
    algorithm; a given reference missing from a condition skips it. Columns: :data:`PAIRS_COLUMNS`.
    """
    alpha = float(alpha)
    if not 0.0 < alpha < 1.0:
        raise InputError(f"alpha must lie strictly between 0 and 1, got {alpha}")
    frame = barn_rows(trials)
    rows = []
    for condition, cg in _conditions(frame):
        algorithms = list(pd.unique(cg["algorithm"]))
        ref = _default_reference(algorithms) if reference is None else reference
        if ref not in algorithms:
            continue
        key = _key(cg)
        values = ["barn_score", "barn_score_4ot", "barn_success"]
        ref_rows = cg[cg["algorithm"] == ref]
        ref_dup = bool(ref_rows.duplicated(subset=key).any())
        ref_rows = ref_rows.drop_duplicates(subset=key, keep="first")[key + values]
        for alg in algorithms:
            if alg == ref:
                continue
            other = cg[cg["algorithm"] == alg]
            dup = ref_dup or bool(other.duplicated(subset=key).any())
            other = other.drop_duplicates(subset=key, keep="first")[key + values]
            paired = ref_rows.merge(other, on=key, suffixes=("_ref", "_other")).sort_values(key, kind="mergesort")
            unmatched = len(ref_rows) + len(other) - 2 * len(paired)
            extra = []
            if dup:
                extra.append("duplicate (scenario, world, run, seed) rows; first kept")
            if unmatched:
                extra.append(f"{unmatched} trial(s) without a partner left out")
            if paired.empty:
                extra.append("no paired trials")
            base = {"condition": condition, "reference": ref, "algorithm": alg, "unit": "trial",
                    "n_pairs": int(len(paired))}
            for metric in ("barn_score", "barn_score_4ot"):
                both = paired[[f"{metric}_ref", f"{metric}_other"]].dropna()
                row = _score_pair_row(both.iloc[:, 0].to_numpy(float), both.iloc[:, 1].to_numpy(float))
                notes = extra + ([f"{len(paired) - len(both)} pair(s) with a missing score left out"]
                                 if len(both) < len(paired) else []) + ([row["note"]] if row["note"] else [])
                rows.append({**base, "metric": metric, "n_pairs": int(len(both)), **row, "note": "; ".join(notes)})
            row = _success_pair_row(paired["barn_success_ref"].to_numpy(bool),
                                    paired["barn_success_other"].to_numpy(bool))
            notes = extra + ([row["note"]] if row["note"] else [])
            rows.append({**base, "metric": "barn_success", **row, "note": "; ".join(notes)})
            # the same pairs as per-world means: worlds are the benchmark's sampling unit
            for metric in ("barn_score", "barn_score_4ot"):
                both = paired[["scenario", "barn_world", f"{metric}_ref", f"{metric}_other"]].dropna()
                worlds = both.groupby(["scenario", "barn_world"], sort=True)[[f"{metric}_ref", f"{metric}_other"]].mean()
                row = _score_pair_row(worlds.iloc[:, 0].to_numpy(float), worlds.iloc[:, 1].to_numpy(float))
                note = "; ".join(extra + ([row["note"].replace("pairs", "worlds")] if row["note"] else []))
                rows.append({**base, "metric": metric, "unit": "world", "n_pairs": int(len(worlds)), **row,
                             "note": note})
    table = pd.DataFrame(rows, columns=PAIRS_COLUMNS)
    for raw in ("p_paired", "p_wilcoxon", "p_mcnemar"):
        table[raw] = table[raw].astype(float)
        table[f"{raw}_holm"] = holm_adjust(table[raw].to_numpy(float)) if len(table) else []
    primary = np.where(table["metric"] == "barn_success", table["p_mcnemar_holm"], table["p_wilcoxon_holm"])
    primary = np.asarray(primary, dtype=float)
    table["significant"] = np.isfinite(primary) & (primary < alpha)
    for col in ("n_pairs",):
        table[col] = table[col].astype("int64")
    for col in ("n_both", "n_ref_only", "n_other_only", "n_neither"):
        table[col] = table[col].astype("Int64")
    table["note"] = table["note"].fillna("").astype(object)
    return table.reset_index(drop=True)


# --------------------------------------------------------------------------- published numbers


def published_baselines() -> pd.DataFrame:
    """The challenge's published Gazebo DWA baselines (``soadwa_cli/data/barn_published.csv``)."""
    with resources.files("soadwa_cli.data").joinpath("barn_published.csv").open("r", encoding="utf-8") as fh:
        table = pd.read_csv(fh, dtype={"source_commit": str})
    bad = sorted(set(table["clip_variant"]) - set(CLIP_TEXT))
    if bad:  # a packaging error, not user input
        raise ValueError(f"barn_published.csv: unknown clip_variant {bad}")
    return table


# --------------------------------------------------------------------------- markdown


def _f(value, digits: int = 4) -> str:
    return "–" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def _p(value) -> str:
    if value is None or not np.isfinite(value):
        return "–"
    return f"{value:.1e}" if value < 1e-3 else f"{value:.3f}"


def _rate_ci(rate, low, high) -> str:
    return "–" if not np.isfinite(rate) else f"{rate:.3f} [{low:.3f}, {high:.3f}]"


SIMULATOR_DIFFERENCES = (
    "These are not the same experiment. BARN's baseline is ROS move_base's DWA driving a simulated "
    "Clearpath Jackal in Gazebo: rigid-body physics with wheel slip and contact, the Jackal's rectangular "
    "footprint, a simulated 2D laser and move_base's costmaps, and a collision is Gazebo's contact. soadwa "
    "drives a kinematic unicycle (no dynamics beyond the velocity and acceleration limits, no slip), a disc "
    "robot, on the world's 0.15 m occupancy grid, with our own sensing of the map and our own collision test "
    "(disc against occupied cells). The numbers are set side by side as a cross-check of scale (is DWA in "
    "soadwa roughly as hard pressed as in Gazebo), not as a claim that any algorithm here beats or matches "
    "the published baseline."
)


def barn_markdown(summary: pd.DataFrame, pairs: pd.DataFrame, published: pd.DataFrame | None = None,
                  figure: str | None = FIGURE_NAME, alpha: float = 0.05, level: int = 2) -> str:
    """The report section: our algorithms beside the published Gazebo DWA baseline(s), every score
    with its clip variant; the simulator differences; our aggregation; the paired tests; the figure."""
    published = published_baselines() if published is None else published
    h = "#" * level
    lines = [f"{h} BARN", ""]
    if summary.empty:
        return "\n".join(lines + ["(no BARN trials)", ""])
    lines += [
        "Scores: 1[success] OT / clip(T, lo, 8 OT), OT = L / 2, L the world's A* path length. "
        "**2 OT clip** = clip(T, 2 OT, 8 OT) (the challenge's run.py since 2024-02-04; our `barn_score`), "
        "**4 OT clip** = clip(T, 4 OT, 8 OT) (its 2022-2023 version; `barn_score_4ot`), "
        "**no clip** = OT / T (its first version, 2022-03). Rates and scores in this table use BARN's "
        "aggregation (the mean over a world's runs, then over worlds); the time is BARN's (the mean over "
        "worlds of the mean time of their successful runs, except where the source says otherwise).", "",
        f"{h}# Beside the published Gazebo DWA baseline", "",
        "| source | algorithm | worlds × runs | success | collision | timeout | score, 2 OT clip | "
        "score, 4 OT clip | score, no clip | time (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary.itertuples(index=False):
        runs = f"{r.n_worlds} worlds, {r.n_trials} trials"
        source = "soadwa" if r.condition == ALL_CONDITION else f"soadwa ({r.condition})"
        lines.append(f"| {source} | {r.algorithm} | {runs} | {_f(r.success_rate_barn, 3)} | "
                     f"{_f(r.collision_rate_barn, 3)} | {_f(r.timeout_rate_barn, 3)} | {_f(r.score_barn)} | "
                     f"{_f(r.score_4ot_barn)} | {_f(r.score_noclip_barn)} | {_f(r.time_success_barn_s, 2)} |")
    for r in published.itertuples(index=False):
        cells = {v: "–" for v in ("2ot", "4ot", "none")}
        cells[r.clip_variant] = f"{r.score:.4f}"
        time = f"{r.time_s:.2f}" + ("" if r.time_aggregation.endswith("successful runs") else " (all runs)")
        lines.append(f"| Gazebo, [README {r.source_date}]({r.source_url}) | {r.algorithm} | {r.worlds} × "
                     f"{r.runs_per_world} | {r.success:.3f} | {r.collision:.3f} | {r.timeout:.3f} | "
                     f"{cells['2ot']} | {cells['4ot']} | {cells['none']} | {time} |")
    lines.append("")
    for r in published.itertuples(index=False):
        lines.append(f"- Gazebo, README {r.source_date} (commit {r.source_commit[:7]}): score {r.score:.4f} "
                     f"with {CLIP_TEXT[r.clip_variant]} ({r.clip_formula}); time: {r.time_aggregation}.")
    notes = [f"- {r.algorithm} ({r.condition}): {r.note}" for r in summary.itertuples(index=False) if r.note]
    if notes:
        lines += ["", "Notes on our rows:", ""] + notes
    lines += ["", SIMULATOR_DIFFERENCES, "",
              f"{h}# Our aggregation", "",
              "Rates over all trials with Wilson 95 % intervals (trials taken as independent); scores as "
              "mean ± std over trials (ddof = 1) and, in brackets, the std over worlds of the per-world means; "
              "BARN's score (per world, then over worlds) with its 95 % t-interval over worlds; "
              "time: mean ± std of BARN's clock over successful trials.", "",
              "| condition | algorithm | worlds | trials | success | collision | timeout | "
              "score, 2 OT clip | BARN score, 2 OT clip [95 %] | score, 4 OT clip | BARN score, 4 OT clip [95 %] "
              "| time (s) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary.itertuples(index=False):
        lines.append(
            f"| {r.condition} | {r.algorithm} | {r.n_worlds} | {r.n_trials} | "
            f"{_rate_ci(r.success_rate, r.success_low, r.success_high)} | "
            f"{_rate_ci(r.collision_rate, r.collision_low, r.collision_high)} | "
            f"{_rate_ci(r.timeout_rate, r.timeout_low, r.timeout_high)} | "
            f"{_f(r.score_mean)} ± {_f(r.score_std)} [{_f(r.score_world_std)}] | "
            f"{_f(r.score_barn)} [{_f(r.score_barn_low)}, {_f(r.score_barn_high)}] | "
            f"{_f(r.score_4ot_mean)} ± {_f(r.score_4ot_std)} [{_f(r.score_4ot_world_std)}] | "
            f"{_f(r.score_4ot_barn)} [{_f(r.score_4ot_barn_low)}, {_f(r.score_4ot_barn_high)}] | "
            f"{_f(r.time_success_mean_s, 2)} ± {_f(r.time_success_std_s, 2)} |")
    lines += ["", f"{h}# Paired tests", ""]
    if pairs.empty:
        lines += ["No pairs (one algorithm only, or the reference is missing).", ""]
    else:
        lines += [
            "Reference against each other algorithm on the same worlds, runs and seeds; differences are "
            "reference − other. Scores: paired t and Wilcoxon signed-rank, d_z; success: McNemar's exact "
            "test on the discordant pairs (b: only the reference succeeds, c: only the other). Holm-adjusted "
            f"per test over this table; `*`: significant at alpha = {alpha} (Wilcoxon for scores, McNemar "
            "for success, Holm-adjusted, chosen in advance).", "",
            "Rows by world test the per-world means (one pair per world, the benchmark's sampling unit); "
            "rows by trial take the runs of a world as independent and so overstate the evidence when "
            "worlds differ.", "",
            "| condition | reference | other | metric | by | pairs | mean ref | mean other | t p (Holm) | "
            "Wilcoxon p (Holm) | d_z | b / c | McNemar p (Holm) | note |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        names = {"barn_score": "score, 2 OT clip", "barn_score_4ot": "score, 4 OT clip", "barn_success": "success"}
        for r in pairs.itertuples(index=False):
            star = " *" if r.significant else ""
            if r.metric == "barn_success":
                tests = f"– | – | – | {r.n_ref_only} / {r.n_other_only} | {_p(r.p_mcnemar)} ({_p(r.p_mcnemar_holm)}){star}"
            else:
                tests = (f"{_p(r.p_paired)} ({_p(r.p_paired_holm)}) | {_p(r.p_wilcoxon)} ({_p(r.p_wilcoxon_holm)})"
                         f"{star} | {_f(r.d_z, 2)} | – | –")
            lines.append(f"| {r.condition} | {r.reference} | {r.algorithm} | {names.get(r.metric, r.metric)} | "
                         f"{r.unit} | {r.n_pairs} | {_f(r.mean_ref, 3)} | {_f(r.mean_other, 3)} | {tests} | {r.note or ''} |")
        lines.append("")
    if figure:
        lines += [f"{h}# Score against world difficulty", "",
                  f"![per-world mean score (2 OT clip) against the A* path length L]({figure})", "",
                  "Each marker is one world's mean score over its runs; the lines are binned means "
                  "(equal-count bins of L).", ""]
    return "\n".join(lines)


# --------------------------------------------------------------------------- figure


def _bins(lengths: np.ndarray) -> list[np.ndarray]:
    """Equal-count bins of the sorted world lengths: min(8, max(1, n // 5)) index groups."""
    order = np.argsort(lengths, kind="mergesort")
    n_bins = min(8, max(1, lengths.size // 5))
    return [b for b in np.array_split(order, n_bins) if b.size]


def thin(frame: pd.DataFrame, limit: int = MAX_POINTS) -> pd.DataFrame:
    """At most `limit` rows of `frame`, evenly spaced in its order (first and last kept)."""
    if len(frame) <= limit:
        return frame
    return frame.iloc[np.unique(np.linspace(0, len(frame) - 1, limit).round().astype(int))]


def barn_figure(path: str | Path, trials: pd.DataFrame) -> Path:
    """Per-world mean score (``barn_score``, 2 OT clip) against L, one panel per condition, one
    marker set per algorithm (at most :data:`MAX_POINTS`, evenly thinned by world order) and its
    binned mean line (over all worlds). Written to `path` (PNG)."""
    from soadwa_cli.analysis.plot_style import _FONT, _pyplot, _style, save_figure

    frame = barn_rows(trials)
    conditions = _conditions(frame)
    plt = _pyplot()
    n = max(1, len(conditions))
    with plt.rc_context(_FONT):
        fig, axes = plt.subplots(1, n, figsize=(6.4 * n, 4.4), squeeze=False, sharey=True)
        try:
            if not conditions:
                axes[0, 0].axis("off")
                axes[0, 0].text(0.5, 0.5, "no BARN trials", ha="center", va="center")
            for ax, (condition, cg) in zip(axes.ravel(), conditions):
                algorithms = list(pd.unique(cg["algorithm"]))
                thinned = False
                for i, alg in enumerate(algorithms):
                    worlds = (cg[cg["algorithm"] == alg].groupby("barn_world", sort=True)
                              .agg(L=("barn_path_length_m", "first"), score=("barn_score", "mean")))
                    worlds = worlds.dropna()
                    if worlds.empty:
                        continue
                    color, style = _style(alg, i)
                    shown = thin(worlds)
                    thinned = thinned or len(shown) < len(worlds)
                    marker = _MARKERS[i % len(_MARKERS)]
                    ax.plot(shown["L"], shown["score"], marker, ms=4, color=color, alpha=0.5, mec="none",
                            label=f"{alg} ({len(worlds)} worlds)")
                    lengths = worlds["L"].to_numpy(float)
                    scores = worlds["score"].to_numpy(float)
                    groups = _bins(lengths)
                    ax.plot([np.median(lengths[b]) for b in groups], [scores[b].mean() for b in groups],
                            style, color=color, lw=2.0, marker=marker, ms=5, mec="black", mew=0.5)
                ax.set_xlabel("world's A* path length L (m)")
                ax.set_title(str(condition) + ("\n(markers thinned to 300 per algorithm)" if thinned else ""))
                ax.grid(True, alpha=0.35)
                ax.legend(loc="best", framealpha=0.9)
            axes[0, 0].set_ylabel("per-world mean score, 2 OT clip")
            axes[0, 0].set_ylim(bottom=-0.01)
            fig.suptitle("BARN: score against world difficulty (lines: binned means)")
            path = save_figure(fig, path)
        finally:
            plt.close(fig)
    return path


# --------------------------------------------------------------------------- files


def write_barn_outputs(trials: pd.DataFrame, folder: str | Path, reference: str | None = None,
                       alpha: float = 0.05, figure: bool = True) -> str:
    """Write ``barn_summary.csv``, ``barn_pairs.csv``, the figure and ``barn.md`` into `folder`;
    returns the Markdown section (for the run's own report)."""
    from soadwa_cli.fileio import atomic_write_csv, atomic_write_text

    folder = Path(folder)
    summary = barn_summary(trials)
    algorithms = set(summary["algorithm"])
    pairs = barn_pairs(trials, reference=reference if reference in algorithms else None, alpha=alpha)
    atomic_write_csv(folder / "barn_summary.csv", summary)
    atomic_write_csv(folder / "barn_pairs.csv", pairs)
    if figure:
        _write_figure(folder / FIGURE_NAME, trials)
    text = barn_markdown(summary, pairs, figure=FIGURE_NAME if figure else None, alpha=alpha)
    atomic_write_text(folder / "barn.md", text)
    return text


def _write_figure(path: Path, trials: pd.DataFrame) -> None:
    """Draw to a temporary name in the same folder, then rename (no half-written PNG)."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        barn_figure(tmp, trials)
        from soadwa_cli.fileio import current_umask

        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
