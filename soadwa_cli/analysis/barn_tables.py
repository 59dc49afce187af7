"""BARN's tables: its aggregation and ours, the paired tests, and the published numbers.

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
baseline, with source commit and clip variant); :func:`~soadwa_cli.analysis.barn_report.barn_markdown`
sets our algorithms beside them as a cross-check, never as a claim.

The files of a BARN run are written by :mod:`soadwa_cli.analysis.barn`, its figure drawn by
:mod:`soadwa_cli.analysis.barn_figure` (its bins are fixed there) and its report section by
:mod:`soadwa_cli.analysis.barn_report`.
"""

from __future__ import annotations

from importlib import resources
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats as sps

from soadwa_cli.analysis.stat_tests import holm_adjust, mcnemar_exact, paired_tests, wilson_interval
from soadwa_cli.analysis.stats import REFERENCE_PREFERENCE
from soadwa_cli.errors import InputError

__all__ = [
    "BARN_COLUMNS",
    "FAILED_COLUMNS",
    "SCORE_COLUMNS",
    "SUMMARY_COLUMNS",
    "PAIRS_COLUMNS",
    "is_barn",
    "barn_rows",
    "barn_summary",
    "barn_failed_worlds",
    "barn_pairs",
    "mcnemar_exact",
    "published_baselines",
    "world_interval",
]

BARN_COLUMNS: tuple[str, ...] = (
    "barn_world", "barn_run", "barn_path_length_m", "barn_time_s",
    "barn_success", "barn_collision", "barn_timeout", "barn_score", "barn_score_4ot",
)
BOOL_COLUMNS = ("barn_success", "barn_collision", "barn_timeout")
#: score column -> its clip variant (the key used in barn_published.csv)
SCORE_COLUMNS = {"barn_score": "2ot", "barn_score_4ot": "4ot", "barn_score_noclip": "none"}
CLIP_TEXT = {"2ot": "clip(T, 2 OT, 8 OT)", "4ot": "clip(T, 4 OT, 8 OT)", "none": "no clip, OT / T"}
ALL_CONDITION = "all BARN scenarios"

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
    "path_length_mean_m", "runs_per_world_min", "runs_per_world_max",
    "n_below_2ot", "n_above_8ot", "time_ot_min", "time_ot_max", "note",
]
FAILED_COLUMNS: list[str] = ["condition", "algorithm", "scenario", "barn_world", "runs", "runs_failed", "outcomes"]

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
    runs = per_world.size()
    row["runs_per_world_min"], row["runs_per_world_max"] = int(runs.min()), int(runs.max())
    # where the 2 OT clip acts: successful runs faster than 2 OT or slower than 8 OT (else the
    # 2 OT clip score is the unclipped OT / T)
    t_ot = (ok["barn_time_s"] / (ok["barn_path_length_m"] / 2.0)).to_numpy(float)
    row["n_below_2ot"], row["n_above_8ot"] = int((t_ot < 2.0).sum()), int((t_ot > 8.0).sum())
    row["time_ot_min"] = float(np.nanmin(t_ot)) if np.isfinite(t_ot).any() else _NAN
    row["time_ot_max"] = float(np.nanmax(t_ot)) if np.isfinite(t_ot).any() else _NAN
    notes = []
    if row["n_other"]:
        notes.append(f"{row['n_other']} trial(s) neither success, collision nor timeout")
    both = int((succ & (coll | tout)).sum() + (coll & tout).sum())
    if both:
        notes.append(f"{both} trial(s) with more than one of success, collision, timeout")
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


def barn_failed_worlds(trials: pd.DataFrame) -> pd.DataFrame:
    """Per condition, algorithm and world with a failed run (``barn_success`` false): its scenario,
    runs, failed runs and their outcomes ("collision 3, timeout 1": trials.csv's ``outcome``, else
    BARN's flags), in the trials' order of algorithms and worlds. Columns: :data:`FAILED_COLUMNS`."""
    frame = barn_rows(trials)
    rows = []
    for condition, cg in _conditions(frame):
        for (algorithm, world), g in cg.groupby(["algorithm", "barn_world"], sort=False):
            failed = g[~g["barn_success"]]
            if failed.empty:
                continue
            if "outcome" in failed:
                outcome = failed["outcome"].astype(str)
            else:
                outcome = pd.Series(np.where(failed["barn_collision"], "collision",
                                             np.where(failed["barn_timeout"], "timeout", "other")), index=failed.index)
            counts = outcome.value_counts(sort=False)
            rows.append({"condition": condition, "algorithm": algorithm, "scenario": str(g["scenario"].iloc[0]),
                         "barn_world": int(world), "runs": len(g), "runs_failed": len(failed),
                         "outcomes": ", ".join(f"{k} {v}" for k, v in counts.items())})
    return pd.DataFrame(rows, columns=FAILED_COLUMNS)


# --------------------------------------------------------------------------- paired tests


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
