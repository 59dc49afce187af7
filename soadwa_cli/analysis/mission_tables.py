"""The tables of a run with drawn missions (``missions:`` scenarios, :mod:`soadwa_cli.experiments.missions`):
``missions_summary.csv``, ``missions_pairs.csv`` and a section of ``summary.md``.

summary.csv already has every rate with its Wilson interval and every metric's mean; what it and
``soadwa stats`` lack for missions is the pairing: every algorithm of a trial drives the same
mission, so the comparisons are paired (``stats_success.csv``'s Fisher test and
``stats_pairwise.csv``'s Welch test treat the samples as independent, and the latter does not test
travel time or clearance by default). These tables put the numbers a mission comparison is read by
side by side and test them paired.

*Conditions.* Rows with a ``mission_distance_m`` value are mission rows; each scenario (one map) is a
condition, and with two or more mission scenarios their rows pooled are one more
(:data:`ALL_CONDITION`; its pairs are matched within each scenario).

*Summary* (:func:`mission_summary`, per condition and algorithm; long format, one row per measure):

* rates over all trials (``kind`` "rate": ``count`` of ``n`` trials, ``value`` the share, Wilson 95 %
  interval ``ci_low`` .. ``ci_high``, :func:`~soadwa_cli.analysis.stat_tests.wilson_interval`):
  ``success`` for every algorithm; ``collision``, ``stuck`` and ``timeout`` (the outcome's share)
  for algorithms that drive episodes;
* metrics over the successful trials (``kind`` "metric": ``n`` successful trials with a value,
  ``value`` the mean, ``std`` with ddof = 1): :data:`MISSION_METRICS` that the table has (so
  ``recoveries`` and ``replans`` once trials.csv has them).

*Pairs* (:func:`mission_pairs`, the reference against each other algorithm, per condition), trials
matched on (scenario, trial, seed):

* a rate: McNemar's exact test on the discordant pairs (b = the event for the reference only,
  c = for the other only; :func:`~soadwa_cli.analysis.stat_tests.mcnemar_exact`), NaN without a
  discordant pair;
* a metric: the paired t-test and the Wilcoxon signed-rank test (zero differences dropped) and d_z
  on the trials where both succeeded (:func:`~soadwa_cli.analysis.stat_tests.paired_tests`),
  differences reference minus other; left out when one of the two has no value of it at all (a
  global planner's travel time).

Holm's adjustment runs per test (McNemar, paired t, Wilcoxon) over every row of the table;
``significant`` (fixed in advance) is the Holm-adjusted McNemar p for a rate and the Holm-adjusted
Wilcoxon p for a metric (travel times are skewed: the rank test is the primary one), below alpha.
The reference is the config's ``reference_algorithm``, else ``soa_dwa``, else ``improved_astar``,
else the last algorithm.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from soadwa_cli.analysis.stat_tests import holm_adjust, mcnemar_exact, paired_tests, wilson_interval
from soadwa_cli.analysis.stats import REFERENCE_PREFERENCE
from soadwa_cli.analysis.summary import EPISODE_OUTCOMES, as_bool

MISSION_COLUMN = "mission_distance_m"
RATES = ("success", "collision", "stuck", "timeout")
MISSION_METRICS = ("travel_time_s", "min_clearance_m", "path_length_m", "recoveries", "replans")
ALL_CONDITION = "all mission scenarios"
SUMMARY_COLUMNS = ["condition", "algorithm", "measure", "kind", "n", "count", "value", "std", "ci_low", "ci_high"]
PAIRS_COLUMNS = ["condition", "reference", "algorithm", "measure", "kind", "n_pairs",
                 "n_both", "n_ref_only", "n_other_only", "n_neither", "p_mcnemar",
                 "mean_ref", "mean_other", "mean_diff", "paired_t", "p_paired", "wilcoxon_W", "p_wilcoxon", "d_z",
                 "p_mcnemar_holm", "p_paired_holm", "p_wilcoxon_holm", "significant", "note"]
KEY = ["scenario", "trial", "seed"]
_NAN = float("nan")


def has_missions(trials: pd.DataFrame) -> bool:
    """Whether `trials` has mission rows."""
    return MISSION_COLUMN in trials.columns and bool(trials[MISSION_COLUMN].notna().any())


def _conditions(trials: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    frame = trials[trials[MISSION_COLUMN].notna()].copy()
    frame["success"] = as_bool(frame["success"])
    out = [(str(s), g) for s, g in frame.groupby("scenario", sort=False)]
    if len(out) > 1:
        out.append((ALL_CONDITION, frame))
    return out


def _metrics(trials: pd.DataFrame) -> list[str]:
    return [m for m in MISSION_METRICS if m in trials.columns]


def _events(g: pd.DataFrame) -> dict[str, np.ndarray]:
    """Each rate's event per trial of one algorithm (episode rates only where it drives episodes)."""
    outcome = g["outcome"].astype(str)
    events = {"success": g["success"].to_numpy(bool)}
    if outcome.isin(EPISODE_OUTCOMES).any():
        for rate in RATES[1:]:
            events[rate] = (outcome == rate).to_numpy(bool)
    return events


def mission_summary(trials: pd.DataFrame) -> pd.DataFrame:
    """Per condition and algorithm: the rates with Wilson intervals and the metrics' mean and std
    over successful trials (see the module docstring). Columns: :data:`SUMMARY_COLUMNS`."""
    rows = []
    metrics = _metrics(trials)
    for condition, cg in _conditions(trials):
        for algorithm, g in cg.groupby("algorithm", sort=False):
            base = {"condition": condition, "algorithm": algorithm}
            for rate, hit in _events(g).items():
                low, high = wilson_interval(int(hit.sum()), len(hit))
                rows.append({**base, "measure": rate, "kind": "rate", "n": len(hit), "count": int(hit.sum()),
                             "value": float(hit.mean()) if len(hit) else _NAN, "ci_low": low, "ci_high": high})
            ok = g[g["success"]]
            for metric in metrics:
                vals = pd.to_numeric(ok[metric], errors="coerce").dropna().to_numpy(float)
                rows.append({**base, "measure": metric, "kind": "metric", "n": int(vals.size),
                             "value": float(vals.mean()) if vals.size else _NAN,
                             "std": float(vals.std(ddof=1)) if vals.size > 1 else _NAN})
    table = pd.DataFrame(rows, columns=SUMMARY_COLUMNS)
    table["count"] = table["count"].astype("Int64")
    return table


def _reference(algorithms: Sequence, given: str | None) -> str | None:
    if given is not None:
        return given if given in algorithms else None
    for name in REFERENCE_PREFERENCE:
        if name in algorithms:
            return name
    return algorithms[-1] if len(algorithms) else None


def mission_pairs(trials: pd.DataFrame, reference: str | None = None, alpha: float = 0.05) -> pd.DataFrame:
    """The reference against each other algorithm, per condition, on trials matched on (scenario,
    trial, seed): McNemar's exact test for the rates, the paired t and Wilcoxon tests for the
    metrics on the trials both succeeded in; Holm per test over the table (see the module
    docstring). Columns: :data:`PAIRS_COLUMNS`."""
    rows = []
    metrics = _metrics(trials)
    for condition, cg in _conditions(trials):
        algorithms = list(pd.unique(cg["algorithm"]))
        ref = _reference(algorithms, reference)
        if ref is None:
            continue
        ref_rows = cg[cg["algorithm"] == ref].drop_duplicates(subset=KEY)
        for alg in algorithms:
            if alg == ref:
                continue
            other = cg[cg["algorithm"] == alg].drop_duplicates(subset=KEY)
            paired = ref_rows.merge(other, on=KEY, suffixes=("_ref", "_other")).sort_values(KEY, kind="mergesort")
            base = {"condition": condition, "reference": ref, "algorithm": alg, "n_pairs": len(paired)}
            unmatched = len(ref_rows) + len(other) - 2 * len(paired)
            extra = [f"{unmatched} trial(s) without a partner left out"] if unmatched else []
            ev_ref, ev_other = (_events(paired[[f"success{s}", f"outcome{s}"]].set_axis(["success", "outcome"], axis=1))
                                for s in ("_ref", "_other"))
            for rate in RATES:
                if rate not in ev_ref or rate not in ev_other:
                    continue
                a, b = ev_ref[rate], ev_other[rate]
                counts = {"n_both": int((a & b).sum()), "n_ref_only": int((a & ~b).sum()),
                          "n_other_only": int((~a & b).sum()), "n_neither": int((~a & ~b).sum())}
                p = mcnemar_exact(counts["n_ref_only"], counts["n_other_only"])
                notes = extra + (["no discordant pairs; McNemar undefined"] if len(a) and np.isnan(p) else [])
                rows.append({**base, "measure": rate, "kind": "rate", **counts, "p_mcnemar": p,
                             "mean_ref": float(a.mean()) if len(a) else _NAN,
                             "mean_other": float(b.mean()) if len(b) else _NAN,
                             "mean_diff": float((a.astype(float) - b).mean()) if len(a) else _NAN,
                             "note": "; ".join(notes)})
            both = paired[as_bool(paired["success_ref"]) & as_bool(paired["success_other"])]
            for metric in metrics:
                if not all(pd.to_numeric(g[metric], errors="coerce").notna().any() for g in (ref_rows, other)):
                    continue  # an algorithm without the metric at all (a global planner's travel time)
                values = both[[f"{metric}_ref", f"{metric}_other"]].apply(pd.to_numeric, errors="coerce").dropna()
                x, y = values.iloc[:, 0].to_numpy(float), values.iloc[:, 1].to_numpy(float)
                notes = list(extra)
                t = p_t = w = p_w = dz = _NAN
                if x.size < 2:
                    notes.append("fewer than 2 trials where both succeeded")
                else:
                    t, p_t, w, p_w, dz = paired_tests(x, y, notes)
                rows.append({**base, "measure": metric, "kind": "metric", "n_pairs": int(x.size),
                             "mean_ref": float(x.mean()) if x.size else _NAN,
                             "mean_other": float(y.mean()) if y.size else _NAN,
                             "mean_diff": float((x - y).mean()) if x.size else _NAN, "paired_t": t, "p_paired": p_t,
                             "wilcoxon_W": w, "p_wilcoxon": p_w, "d_z": dz, "note": "; ".join(notes)})
    table = pd.DataFrame(rows, columns=PAIRS_COLUMNS)
    for raw in ("p_mcnemar", "p_paired", "p_wilcoxon"):
        table[raw] = table[raw].astype(float)
        table[f"{raw}_holm"] = holm_adjust(table[raw].to_numpy(float)) if len(table) else []
    primary = np.where(table["kind"] == "rate", table["p_mcnemar_holm"], table["p_wilcoxon_holm"]).astype(float)
    table["significant"] = np.isfinite(primary) & (primary < float(alpha))
    for col in ("n_both", "n_ref_only", "n_other_only", "n_neither"):
        table[col] = table[col].astype("Int64")
    table["n_pairs"] = table["n_pairs"].astype("int64")
    table["note"] = table["note"].fillna("").astype(object)
    return table.reset_index(drop=True)


# ----------------------------------------------------------------------------- Markdown

def _rate_text(row) -> str:
    if pd.isna(row["ci_low"]):
        return f"{row['count']}/{row['n']}"
    return f"{row['count']}/{row['n']} ({100 * row['ci_low']:.0f}-{100 * row['ci_high']:.0f} %)"


def _metric_text(row) -> str:
    if np.isnan(row["value"]):
        return "n/a"
    std = "n/a" if np.isnan(row["std"]) else f"{row['std']:.2f}"
    return f"{row['value']:.2f} ± {std}"


def _p_text(p: float) -> str:
    return "n/a" if not np.isfinite(p) else (f"{p:.3f}" if p >= 0.001 else f"{p:.1e}")


def missions_markdown(summary: pd.DataFrame, pairs: pd.DataFrame, alpha: float = 0.05) -> str:
    """The "Missions" section of summary.md: per condition, the rates and metrics per algorithm,
    then the paired tests of the reference against each other algorithm."""
    lines = ["## Missions", "",
             "Every algorithm of a trial drives the same mission. Rates over all trials: count/trials (Wilson 95 % "
             "interval); metrics: mean ± std over successful trials. Paired tests against the reference: McNemar's "
             "exact test for a rate, Wilcoxon signed-rank (and paired t) on the trials where both succeeded for a "
             f"metric; p Holm-adjusted per test over the table; * marks p < {alpha:g}.", ""]
    present = set(summary["measure"])
    measures = [m for m in (*RATES, *MISSION_METRICS) if m in present]
    for condition, g in summary.groupby("condition", sort=False):
        lines += [f"### {condition}", "", "| algorithm | " + " | ".join(measures) + " |",
                  "|" + "---|" * (len(measures) + 1)]
        for alg, ga in g.groupby("algorithm", sort=False):
            by = {r["measure"]: (_rate_text(r) if r["kind"] == "rate" else _metric_text(r)) for _, r in ga.iterrows()}
            lines.append(f"| {alg} | " + " | ".join(by.get(m, "") for m in measures) + " |")
        pg = pairs[pairs["condition"] == condition]
        if len(pg):
            lines += ["", "| reference vs | measure | pairs | reference | other | p (Holm) |", "|---|---|---|---|---|---|"]
            for _, r in pg.iterrows():
                p = r["p_mcnemar_holm"] if r["kind"] == "rate" else r["p_wilcoxon_holm"]
                star = " *" if r["significant"] else ""
                fmt = "{:.2f}" if r["kind"] == "metric" else "{:.0%}"
                ref_v = "n/a" if pd.isna(r["mean_ref"]) else fmt.format(r["mean_ref"])
                oth_v = "n/a" if pd.isna(r["mean_other"]) else fmt.format(r["mean_other"])
                lines.append(f"| {r['reference']} vs {r['algorithm']} | {r['measure']} | {r['n_pairs']} | {ref_v} | "
                             f"{oth_v} | {_p_text(p)}{star} |")
        lines.append("")
    return "\n".join(lines)


def write_mission_outputs(trials: pd.DataFrame, folder, reference: str | None = None, alpha: float = 0.05) -> str:
    """Write ``missions_summary.csv`` and ``missions_pairs.csv`` into `folder`; returns the
    Markdown section (for summary.md)."""
    from pathlib import Path

    from soadwa_cli.fileio import atomic_write_csv

    folder = Path(folder)
    summary = mission_summary(trials)
    pairs = mission_pairs(trials, reference=reference, alpha=alpha)
    atomic_write_csv(folder / "missions_summary.csv", summary)
    atomic_write_csv(folder / "missions_pairs.csv", pairs)
    return missions_markdown(summary, pairs, alpha)
