"""Statistics across runs and for success rates (``soadwa stats`` with several folders or a sweep).

**Success rates** (:func:`success_table` within one run, between algorithms;
:func:`runs_success_table` across runs, for one algorithm). Each trial is a success or a
failure, so a group is a 2 x 2 or k x 2 table of counts:

* Pearson's chi-square test of independence across all k >= 2 groups of a cell
  (``scipy.stats.chi2_contingency(table, correction=False)``): ``X2 = sum (O - E)^2 / E`` with
  ``E = row total x column total / N``, (k - 1) degrees of freedom. Undefined (NaN, with a
  note) when every trial of the cell succeeded, or every one failed;
* Fisher's exact test between the reference and each other group
  (``scipy.stats.fisher_exact``, two-sided), with the sample odds ratio
  ``(s_ref f_other) / (f_ref s_other)``;
* Holm's adjustment per test over the whole table (chi-square rows and Fisher rows are two
  families); ``significant`` is ``p_holm < alpha``.

**Metrics across runs** (:func:`runs_pairwise_table`): the same algorithm in the same scenario,
the reference run against each other run, on successful trials only:

* when the two runs share trials (the same ``(trial, seed)`` pairs: the same config seeds, as in a
  sweep with shared seeds), the design is ``paired``: the paired t-test
  (``scipy.stats.ttest_rel``) and the Wilcoxon signed-rank test (``scipy.stats.wilcoxon``, zero
  differences dropped) on the trials where both succeeded, matched on ``(trial, seed)``, and
  the effect size d_z; trials only one run has are left out (and counted in the note);
* otherwise the design is ``unpaired``: Welch's t-test (``scipy.stats.ttest_ind(...,
  equal_var=False)``) and the Mann-Whitney U test, and Hedges' g;
* every difference is *reference minus other*; Holm's adjustment per test column over the whole
  table; ``significant`` is ``p_mean_holm < alpha``. Degenerate cells are NaN with a ``note``,
  as in :mod:`soadwa_cli.analysis.stats`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats as sps

from soadwa_cli.analysis.stat_tests import holm_adjust, paired_tests, unpaired_tests, wilson_interval
from soadwa_cli.analysis.stats import (_check_alpha, _check_columns, _default_reference, _join, _mean,
                                       _parse_success, _resolve_metrics, _std)
from soadwa_cli.errors import InputError, short

SUCCESS_STAT_COLUMNS = ["test", "reference", "other", "k", "n_ref", "successes_ref", "n_other", "successes_other",
                        "rate_ref", "rate_ref_ci_low", "rate_ref_ci_high", "rate_other", "rate_other_ci_low",
                        "rate_other_ci_high", "statistic", "dof", "odds_ratio", "p", "p_holm", "significant",
                        "note"]
RUNS_COLUMNS = ["scenario", "algorithm", "metric", "reference", "run", "design", "n_ref", "n_other", "n_paired",
                "n_failed_ref", "n_failed_other", "mean_ref", "mean_other", "std_ref", "std_other", "mean_test",
                "mean_stat", "p_mean", "rank_test", "rank_stat", "p_rank", "effect_name", "effect", "p_mean_holm",
                "p_rank_holm", "significant", "note"]
_NAN = float("nan")
#: the metrics compared across runs by default (those of a run's own tests, travel time and clearance)
RUN_METRICS = ("path_points", "turning_points", "nonsmooth_turning_points", "total_turning_angle_deg", "path_length_m",
               "planning_time_s", "travel_time_s", "min_clearance_m")


# ----------------------------------------------------------------------------- success rates


def _success_rows(ident: dict, groups: list[tuple[str, int, int]], reference: str) -> list[dict]:
    """The chi-square row and the Fisher rows of one cell; groups are (label, trials, successes)."""
    rows = []
    k = len(groups)
    base = {"n_ref": None, "successes_ref": None, "n_other": None, "successes_other": None, "rate_ref": _NAN,
            "rate_ref_ci_low": _NAN, "rate_ref_ci_high": _NAN, "rate_other": _NAN, "rate_other_ci_low": _NAN,
            "rate_other_ci_high": _NAN, "odds_ratio": _NAN}
    note = ""
    chi2 = dof = p = _NAN
    table = np.array([[s, n - s] for _, n, s in groups], dtype=float)
    if k < 2:
        note = "fewer than 2 groups"
    elif table[:, 0].sum() == 0:
        note = "every trial failed: no test"
    elif table[:, 1].sum() == 0:
        note = "every trial succeeded: no test"
    else:
        res = sps.chi2_contingency(table, correction=False)
        chi2, p, dof = float(res[0]), float(res[1]), float(res[2])
    rows.append({**ident, "test": "chi2", "reference": "", "other": "all", "k": k, **base,
                 "statistic": chi2, "dof": dof, "p": p, "note": note})
    ref = next((g for g in groups if g[0] == reference), None)
    if ref is None:
        return rows
    for label, n, s in groups:
        if label == reference:
            continue
        cell = [[ref[2], ref[1] - ref[2]], [s, n - s]]
        odds, pf = sps.fisher_exact(cell, alternative="two-sided")
        notes = []
        if ref[1] - ref[2] == 0 and n - s == 0:
            notes.append("no failures in either group")
        elif ref[2] == 0 and s == 0:
            notes.append("no successes in either group")
        rows.append({**ident, "test": "fisher", "reference": reference, "other": label, "k": 2,
                     "n_ref": ref[1], "successes_ref": ref[2], "n_other": n, "successes_other": s,
                     "rate_ref": ref[2] / ref[1] if ref[1] else _NAN, "rate_other": s / n if n else _NAN,
                     **dict(zip(("rate_ref_ci_low", "rate_ref_ci_high"), wilson_interval(ref[2], ref[1]))),
                     **dict(zip(("rate_other_ci_low", "rate_other_ci_high"), wilson_interval(s, n))),
                     "statistic": _NAN, "dof": _NAN, "odds_ratio": float(odds), "p": float(pf),
                     "note": _join(notes)})
    return rows


def _finish_success(rows: list[dict], ident_cols: list[str], alpha: float) -> pd.DataFrame:
    table = pd.DataFrame(rows, columns=ident_cols + SUCCESS_STAT_COLUMNS)
    table["p_holm"] = np.nan
    for test in ("chi2", "fisher"):
        mask = (table["test"] == test).to_numpy()
        if mask.any():
            table.loc[mask, "p_holm"] = holm_adjust(table.loc[mask, "p"].to_numpy(dtype=float))
    p = table["p_holm"].to_numpy(dtype=float)
    table["significant"] = np.isfinite(p) & (p < alpha)
    for col in ("n_ref", "successes_ref", "n_other", "successes_other"):
        table[col] = table[col].astype("Int64")
    table["note"] = table["note"].fillna("").astype(object)
    return table.reset_index(drop=True)


def _counts(frame: pd.DataFrame) -> tuple[int, int]:
    return int(len(frame)), int(frame["success"].sum())


def success_table(trials: pd.DataFrame, reference: str | None = None, alpha: float = 0.05) -> pd.DataFrame:
    """Success rates of the algorithms of one run, per (scenario, map): a chi-square test across
    all algorithms and Fisher's exact test of the reference (default as in
    :func:`~soadwa_cli.analysis.stats.pairwise_table`) against each other one."""
    alpha = _check_alpha(alpha)
    _check_columns(trials)
    frame = trials.copy()
    frame["success"] = _parse_success(frame["success"])
    rows = []
    for (scenario, map_name), group in frame.groupby(["scenario", "map"], sort=False, dropna=False):
        algorithms = list(pd.unique(group["algorithm"]))
        ref = _default_reference(algorithms) if reference is None else reference
        if ref not in algorithms:
            continue
        counts = [(str(a), *_counts(group[group["algorithm"] == a])) for a in algorithms]
        rows += _success_rows({"scenario": scenario, "map": map_name}, counts, str(ref))
    return _finish_success(rows, ["scenario", "map"], alpha)


def runs_success_table(runs: dict[str, pd.DataFrame], reference: str | None = None,
                       alpha: float = 0.05) -> pd.DataFrame:
    """Success rates of the same algorithm across runs, per (scenario, algorithm): a chi-square
    test across all runs that have it, Fisher's exact test of the reference run (default: the
    first) against each other."""
    alpha = _check_alpha(alpha)
    labels = list(runs)
    reference = labels[0] if reference is None else reference
    frames = {label: _prepared(frame) for label, frame in runs.items()}
    rows = []
    for scenario, algorithm in _cells(frames):
        groups = []
        for label in labels:
            f = frames[label]
            g = f[(f["scenario"] == scenario) & (f["algorithm"] == algorithm)]
            if len(g):
                groups.append((label, *_counts(g)))
        rows += _success_rows({"scenario": scenario, "algorithm": algorithm}, groups, reference)
    return _finish_success(rows, ["scenario", "algorithm"], alpha)


# ----------------------------------------------------------------------------- metrics across runs


def _prepared(frame: pd.DataFrame) -> pd.DataFrame:
    _check_columns(frame)
    out = frame.copy()
    out["success"] = _parse_success(out["success"])
    out["scenario"] = out["scenario"].astype(str)
    out["algorithm"] = out["algorithm"].astype(str)
    return out


def _cells(frames: dict[str, pd.DataFrame]) -> list[tuple[str, str]]:
    """(scenario, algorithm) pairs in order of first appearance over all runs."""
    seen: dict[tuple[str, str], None] = {}
    for f in frames.values():
        for key in zip(f["scenario"], f["algorithm"]):
            seen.setdefault(key, None)
    return list(seen)


def _pair_runs(ref: pd.DataFrame, other: pd.DataFrame, metric: str) -> dict:
    notes: list[str] = []
    ok_ref = ref[ref["success"]].dropna(subset=[metric])
    ok_other = other[other["success"]].dropna(subset=[metric])
    a, b = ok_ref[metric].to_numpy(float), ok_other[metric].to_numpy(float)
    keys_ref = set(zip(ref["trial"], ref["seed"]))
    keys_other = set(zip(other["trial"], other["seed"]))
    common = keys_ref & keys_other
    row = {"n_ref": int(a.size), "n_other": int(b.size), "n_failed_ref": int((~ref["success"]).sum()),
           "n_failed_other": int((~other["success"]).sum()), "mean_ref": _mean(a), "mean_other": _mean(b),
           "std_ref": _std(a), "std_other": _std(b), "n_paired": 0}
    for label, side, n in (("reference", a, a.size), ("other", b, b.size)):
        if n < 2:
            notes.append(f"n < 2 for the {label} run")
    stat_m = p_m = stat_r = p_r = effect = _NAN
    if common:
        design, mean_test, rank_test, effect_name = "paired", "paired_t", "wilcoxon", "d_z"
        unmatched = len(keys_ref ^ keys_other)
        if unmatched:
            notes.append(f"{unmatched} trial(s) only one run has left out")
        pa = ok_ref[["trial", "seed", metric]].drop_duplicates(["trial", "seed"])
        pb = ok_other[["trial", "seed", metric]].drop_duplicates(["trial", "seed"])
        both = pa.merge(pb, on=["trial", "seed"], suffixes=("_ref", "_other")).sort_values(["trial", "seed"])
        x, y = both[f"{metric}_ref"].to_numpy(float), both[f"{metric}_other"].to_numpy(float)
        row["n_paired"] = int(x.size)
        if x.size < 2:
            notes.append("fewer than 2 paired trials (trials where both succeeded)")
        else:
            stat_m, p_m, stat_r, p_r, effect = paired_tests(x, y, notes)
    else:
        design, mean_test, rank_test, effect_name = "unpaired", "welch", "mannwhitney", "hedges_g"
        if a.size >= 2 and b.size >= 2:
            stat_m, p_m, stat_r, p_r, effect = unpaired_tests(a, b, notes, groups="runs")
    row.update(design=design, mean_test=mean_test, mean_stat=stat_m, p_mean=p_m, rank_test=rank_test,
               rank_stat=stat_r, p_rank=p_r, effect_name=effect_name, effect=effect, note=_join(notes))
    return row


def runs_pairwise_table(runs: dict[str, pd.DataFrame], metrics: Sequence[str] | None = None,
                        reference: str | None = None, alpha: float = 0.05) -> pd.DataFrame:
    """The same algorithm in the same scenario, the reference run (default: the first) against each
    other run, per metric (see the module docstring). Columns: :data:`RUNS_COLUMNS`."""
    alpha = _check_alpha(alpha)
    labels = list(runs)
    if len(labels) < 2:
        raise InputError("comparing runs needs at least two")
    reference = labels[0] if reference is None else reference
    if reference not in runs:
        raise InputError(f"--reference: {short(reference)} is none of the runs ({', '.join(labels)})")
    frames = {label: _prepared(frame) for label, frame in runs.items()}
    if metrics is None:
        metrics = [m for m in RUN_METRICS if any(m in f.columns for f in frames.values())]
    metric_list = _resolve_metrics(frames[reference].assign(**{m: np.nan for m in metrics
                                                               if m not in frames[reference].columns}), metrics)
    for label, f in frames.items():
        for m in metric_list:
            if m in f.columns:
                f[m] = pd.to_numeric(f[m], errors="coerce").astype(float)
            else:
                f[m] = np.nan
    rows = []
    ref_frame = frames[reference]
    for scenario, algorithm in _cells(frames):
        ref = ref_frame[(ref_frame["scenario"] == scenario) & (ref_frame["algorithm"] == algorithm)]
        if not len(ref):
            continue
        for label in labels:
            if label == reference:
                continue
            f = frames[label]
            other = f[(f["scenario"] == scenario) & (f["algorithm"] == algorithm)]
            if not len(other):
                continue
            for metric in metric_list:
                rows.append({"scenario": scenario, "algorithm": algorithm, "metric": metric, "reference": reference,
                             "run": label, **_pair_runs(ref, other, metric)})
    table = pd.DataFrame(rows, columns=RUNS_COLUMNS)
    for raw in ("p_mean", "p_rank"):
        table[f"{raw}_holm"] = holm_adjust(table[raw].to_numpy(dtype=float)) if len(table) else []
    p = table["p_mean_holm"].to_numpy(dtype=float)
    table["significant"] = np.isfinite(p) & (p < alpha)
    for col in ("n_ref", "n_other", "n_paired", "n_failed_ref", "n_failed_other"):
        table[col] = table[col].astype("int64")
    table["note"] = table["note"].astype(object)
    return table.reset_index(drop=True)


# ----------------------------------------------------------------------------- reading the runs


def _read_trials(path: Path) -> pd.DataFrame:
    if not path.is_file():
        raise InputError("trials table not found", source=str(path))
    try:
        frame = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise InputError("trials table is empty", source=str(path)) from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError) as exc:
        raise InputError(f"cannot read trials table: {exc}", source=str(path)) from None
    _check_columns(frame, str(path))
    return frame


def load_runs(paths: Sequence[str | Path]) -> tuple[str, dict[str, pd.DataFrame]]:
    """("sweep", its points' trials by point name) for one sweep folder, or ("runs", the trials of
    each results folder or trials.csv by label: the folder's name, or the path where names repeat)."""
    from soadwa_cli.analysis.sweeps import read_sweep

    paths = [Path(p) for p in paths]
    sweeps = [p for p in paths if p.is_dir() and read_sweep(p) is not None]
    if sweeps:
        if len(paths) > 1:
            raise InputError(f"{sweeps[0]}: is a sweep folder; give a sweep folder alone (its points are compared), "
                             "or results folders")
        manifest = read_sweep(sweeps[0])
        points = [p.get("folder") for p in manifest.get("points", []) if isinstance(p, dict)]
        return "sweep", {str(name): _read_trials(sweeps[0] / str(name) / "trials.csv") for name in points}
    tables = [p if p.suffix == ".csv" else p / "trials.csv" for p in paths]
    names = [t.parent.name for t in tables]
    labels = [n if names.count(n) == 1 else str(p) for n, p in zip(names, paths)]
    if len(set(labels)) != len(labels):
        raise InputError(f"{labels[0]}: a results folder is given twice")
    return "runs", {label: _read_trials(t) for label, t in zip(labels, tables)}


def write_success_stats(results: str | Path, reference: str | None = None, alpha: float = 0.05) -> Path:
    """Write ``stats_success.csv`` (:func:`success_table`) next to a run's trials.csv."""
    from soadwa_cli.fileio import atomic_write_csv

    path = Path(results)
    table = path if path.suffix == ".csv" else path / "trials.csv"
    out = table.parent / "stats_success.csv"
    atomic_write_csv(out, success_table(_read_trials(table), reference, alpha))
    return out


def _check_common_cells(runs: dict[str, pd.DataFrame], reference: str, paths) -> None:
    """Refuse a comparison in which no run shares a (scenario, algorithm) cell with the reference
    run: every table would be empty."""
    def cells(frame: pd.DataFrame) -> set[tuple[str, str]]:
        return set(zip(frame["scenario"].astype(str), frame["algorithm"].astype(str)))

    ref_cells = cells(runs[reference])
    if any(ref_cells & cells(frame) for label, frame in runs.items() if label != reference):
        return
    names = sorted({a for _, a in ref_cells})
    raise InputError(f"{paths[0]}: no scenario and algorithm of the reference run {short(reference)} "
                     f"({', '.join(names[:4])}{', ...' if len(names) > 4 else ''}) is in any other run: "
                     "nothing to compare")


def compare_runs(paths: Sequence[str | Path], reference: str | None = None, alpha: float = 0.05,
                 metrics: Sequence[str] | None = None, out: str | Path | None = None) -> dict:
    """Compare the same algorithms across results folders (or the points of one sweep folder).

    Returns ``{"mode", "runs", "reference", "alpha", "pairwise", "success", "files"}``. The tables
    are written into the sweep folder (``stats_points.csv``, ``stats_points_success.csv``) for a
    sweep, into `out` (a folder placed by the rules of :mod:`soadwa_cli.outputs`:
    ``stats_runs.csv``, ``stats_runs_success.csv``, ``manifest.json``) when given, else nowhere.
    """
    from soadwa_cli.fileio import atomic_write_csv

    alpha = _check_alpha(alpha)
    mode, runs = load_runs(paths)
    if len(runs) < 2:
        raise InputError(f"{paths[0]}: comparing runs needs at least two (results folders, or a sweep of two or "
                         "more points)")
    labels = list(runs)
    if reference is not None and reference not in runs:
        raise InputError(f"--reference: {short(reference)} is none of the {'points' if mode == 'sweep' else 'runs'} "
                         f"({', '.join(labels)})")
    _check_common_cells(runs, reference or labels[0], paths if mode != "sweep" else [paths[0]] * len(labels))
    pairwise = runs_pairwise_table(runs, metrics, reference, alpha)
    success = runs_success_table(runs, reference, alpha)
    files: dict[str, str] = {}
    if mode == "sweep":
        folder = Path(paths[0])
        for name, table in (("stats_points.csv", pairwise), ("stats_points_success.csv", success)):
            atomic_write_csv(folder / name, table)
            files[name] = str(folder / name)
    elif out is not None:
        from soadwa_cli import __version__
        from soadwa_cli.analysis.reporting import write_manifest
        from soadwa_cli.outputs import ResultsFolder

        with ResultsFolder(out, keep_finished=False) as rf:  # a comparison is rewritten, not a run
            atomic_write_csv(rf.stage / "stats_runs.csv", pairwise)
            atomic_write_csv(rf.stage / "stats_runs_success.csv", success)
            write_manifest(rf.stage, {"tool": "soadwa", "kind": "comparison", "version": __version__,
                                      "runs": {label: str(p) for label, p in zip(labels, paths)},
                                      "reference": reference or labels[0], "alpha": alpha})
            rf.commit()
        files = {name: str(Path(out) / name) for name in ("stats_runs.csv", "stats_runs_success.csv")}
    return {"mode": mode, "runs": labels, "reference": reference or labels[0], "alpha": alpha,
            "pairwise": pairwise, "success": success, "files": files}


def records(table: pd.DataFrame) -> list[dict]:
    """A table as JSON-ready rows (NaN as None)."""
    return json.loads(table.to_json(orient="records"))


def compare_rich_tables(result: dict) -> list:
    """Two :class:`rich.table.Table`: per (scenario, algorithm, metric) the Holm-adjusted p of the
    mean test and the effect size against the reference, per run; and the success rates with the
    chi-square p and Fisher's p against the reference."""
    from rich.table import Table
    from rich.text import Text

    def fmt_p(p):
        return "–" if p is None or not np.isfinite(p) else (f"{p:.1e}" if p < 1e-3 else f"{p:.3f}")

    ref = result["reference"]
    others = [r for r in result["runs"] if r != ref]
    pw = result["pairwise"]
    metrics = Table(title=f"Across runs, against {ref}: p (Holm; paired t where the trials match, else Welch) "
                          "and effect (d_z or Hedges' g)", title_justify="left")
    for col in ("scenario / algorithm", "metric", "design"):
        metrics.add_column(col)
    for run in others:
        metrics.add_column(f"{run}", justify="right")
    for (scen, alg, metric), g in pw.groupby(["scenario", "algorithm", "metric"], sort=False):
        cells = [Text(f"{scen} / {alg}"), Text(str(metric)), Text(", ".join(dict.fromkeys(g["design"])))]
        by = {r.run: r for r in g.itertuples(index=False)}
        for run in others:
            r = by.get(run)
            if r is None:
                cells.append(Text(""))
                continue
            eff = "–" if not np.isfinite(r.effect) else f"{r.effect:+.2f}"
            cells.append(Text(f"{fmt_p(r.p_mean_holm)} ({eff})", style="bold" if r.significant else ""))
        metrics.add_row(*cells)
    sc = result["success"]
    rates = Table(title=f"Success rates: chi-square across all, Fisher's exact against {ref} (Holm)",
                  title_justify="left")
    for col in ("scenario / algorithm", ref, *others, "chi-square p"):
        rates.add_column(col, justify="left" if col == "scenario / algorithm" else "right")
    for (scen, alg), g in sc.groupby([sc.columns[0], sc.columns[1]], sort=False):
        chi = g[g["test"] == "chi2"].iloc[0]
        fisher = {r.other: r for r in g[g["test"] == "fisher"].itertuples(index=False)}
        first = next(iter(fisher.values()), None)
        cells = [Text(f"{scen} / {alg}"),
                 Text("" if first is None else f"{first.successes_ref}/{first.n_ref}")]
        for run in others:
            r = fisher.get(run)
            cells.append(Text("" if r is None else f"{r.successes_other}/{r.n_other} (p {fmt_p(r.p_holm)})",
                              style="bold" if r is not None and r.significant else ""))
        cells.append(Text(fmt_p(chi["p_holm"])))
        rates.add_row(*cells)
    return [metrics, rates]
