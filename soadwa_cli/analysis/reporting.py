"""Result files of a run: trials.csv, summary.csv, summary.md and manifest.json.

summary.csv (:func:`summarise`) has one row per scenario x algorithm x metric: the article's and
soadwa's path metrics (:data:`SUMMARY_METRICS`) and the episode metrics (social and motion,
:data:`~soadwa_cli.metrics.EPISODE_METRIC_NAMES`) as mean +- std over successful trials; and, for
closed-loop algorithms, the outcome rates (:data:`RATE_METRICS`) over all trials, each with its
event ``count`` and Wilson 95 % interval (``ci_low``, ``ci_high``). Every row carries the success
rate with its Wilson 95 % interval (``success_ci_low``, ``success_ci_high``;
:func:`~soadwa_cli.analysis.stat_tests.wilson_interval`). summary.md shows the article's layout (only
:data:`SUMMARY_METRICS`, success as "23/30 (59-88 %)") and one table of the outcome rates.

All files of a run are written into a hidden staging folder next to the target and the folder is
then renamed into place (:mod:`soadwa_cli.outputs`), so an interrupted run leaves either the
previous complete results or nothing under the final name, never a mix or a half-written file.
The manifest, written last, lists every file of the folder, which is how a later run knows what
it may replace.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shlex
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd

from soadwa_cli import __version__
from soadwa_cli.analysis.stat_tests import wilson_interval
from soadwa_cli.fileio import atomic_write_csv, atomic_write_json, atomic_write_text
from soadwa_cli.metrics import EPISODE_METRIC_NAMES
from soadwa_cli.outputs import MANIFEST, ResultsFolder, walk_files

# the metrics of the article-layout tables (summary.md, the sweeps' tables)
SUMMARY_METRICS = ["path_points", "turning_points", "nonsmooth_turning_points", "total_turning_angle_deg",
                   "path_length_m", "planning_time_s", "travel_time_s", "min_clearance_m",
                   "length_ratio"]  # path length / optimal length: only scenarios with a .scen problem set
CSV_METRICS = SUMMARY_METRICS + list(EPISODE_METRIC_NAMES)  # summary.csv: also the social and motion metrics
# Outcome rates over all trials of a closed-loop algorithm. A collision is robot-at-fault when the
# robot moved at contact (robot_moving_at_contact: commanded speed above episode.MOVING_SPEED);
# pedestrian: collision_with "pedestrian i"; static: every other collision (a static cell, the map edge).
RATE_METRICS = ("collision_rate", "robot_at_fault_collision_rate", "pedestrian_collision_rate",
                "static_collision_rate", "timeout_rate", "stuck_rate")
EPISODE_OUTCOMES = {"reached", "collision", "timeout", "stuck"}
GROUP = ["scenario", "scenario_kind", "map_label", "algorithm"]


def as_bool(values: pd.Series) -> pd.Series:
    """A column of flags as read back from a CSV (bools, 0/1, "True"/"False", empty) as bools;
    anything else (missing) is False."""
    if values.dtype == bool:
        return values
    words = {"true": True, "1": True, "1.0": True, "yes": True}
    return values.map(lambda v: bool(v) if isinstance(v, (bool, np.bool_)) else words.get(str(v).strip().lower(),
                                                                                          False))


def outcome_counts(trials: pd.DataFrame) -> dict[str, int]:
    """How many of `trials` had each outcome of :data:`RATE_METRICS` (one scenario x algorithm)."""
    outcome = trials["outcome"].astype(str)
    collision = outcome == "collision"
    # (an all-empty column reads back from CSV as float NaN)
    hit = (trials["collision_with"].astype(object).where(trials["collision_with"].notna(), "").astype(str)
           if "collision_with" in trials else pd.Series("", index=trials.index))
    moving = as_bool(trials["robot_moving_at_contact"]) if "robot_moving_at_contact" in trials else False
    pedestrian = collision & hit.str.startswith("pedestrian")
    return {"collision_rate": int(collision.sum()), "robot_at_fault_collision_rate": int((collision & moving).sum()),
            "pedestrian_collision_rate": int(pedestrian.sum()),
            "static_collision_rate": int((collision & ~pedestrian).sum()),
            "timeout_rate": int((outcome == "timeout").sum()), "stuck_rate": int((outcome == "stuck").sum())}


def format_rate(count: int, n: int) -> str:
    """A count with its Wilson 95 % interval: "23/30 (59-88 %)"."""
    lo, hi = wilson_interval(count, n)
    return f"{count}/{n}" if n == 0 else f"{count}/{n} ({100 * lo:.0f}-{100 * hi:.0f} %)"


def format_mean_std(mean: float, std: float, metric: str) -> str:
    if np.isnan(mean):
        return "n/a"
    digits = 3 if metric.endswith("_s") else (1 if "points" in metric or metric.endswith("_deg") else 2)
    digits = 4 if metric == "length_ratio" else digits
    std_text = "n/a" if np.isnan(std) else f"{std:.{digits}f}"
    return f"{mean:.{digits}f} ± {std_text}"


def _map_label(trials: pd.DataFrame) -> pd.Series:
    """One map label per scenario: the map name, or 'random (N maps)' when it varies per trial."""
    counts = trials.groupby("scenario")["map"].transform("nunique")
    return trials["map"].where(counts == 1, "random (" + counts.astype(str) + " maps)")


def summarise(trials: pd.DataFrame, metrics: Iterable[str] = CSV_METRICS, rates: bool = True) -> pd.DataFrame:
    """Per scenario x algorithm x metric: n (successful trials), mean, std (ddof=1), success rate
    and its Wilson 95 % interval; with `rates`, for a group that ran episodes, one row per
    :data:`RATE_METRICS` entry: n = every trial, mean = the rate, count, ci_low, ci_high."""
    t = trials.copy()
    t["map_label"] = _map_label(t)
    metrics = [m for m in metrics if m in t.columns]
    order = {name: i for i, name in enumerate(dict.fromkeys(t["algorithm"]))}
    scen_order = {name: i for i, name in enumerate(dict.fromkeys(t["scenario"]))}
    rows = []
    for key, g in t.groupby(GROUP, sort=False):
        ok = g[as_bool(g["success"])]
        lo, hi = wilson_interval(len(ok), len(g))
        common = {**dict(zip(GROUP, key)), "n_trials": len(g), "n_failed": int(len(g) - len(ok)),
                  "success_rate": len(ok) / len(g), "success_ci_low": lo, "success_ci_high": hi}
        for m in metrics:
            vals = ok[m].astype(float).dropna()
            mean = float(vals.mean()) if len(vals) else np.nan
            std = float(vals.std(ddof=1)) if len(vals) > 1 else np.nan
            rows.append({**common, "metric": m, "n": len(vals), "mean": mean, "std": std,
                         "mean_std": format_mean_std(mean, std, m)})
        if rates and g["outcome"].astype(str).isin(EPISODE_OUTCOMES).any():
            for m, count in outcome_counts(g).items():
                r_lo, r_hi = wilson_interval(count, len(g))
                rows.append({**common, "metric": m, "n": len(g), "mean": count / len(g), "std": np.nan,
                             "mean_std": format_rate(count, len(g)), "count": count, "ci_low": r_lo, "ci_high": r_hi})
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    columns = [*GROUP[:-1], "algorithm", "metric", "n", "n_trials", "n_failed", "success_rate", "success_ci_low",
               "success_ci_high", "mean", "std", "mean_std", "count", "ci_low", "ci_high"]
    out = out.reindex(columns=columns).rename(columns={"map_label": "map"})
    out["_s"] = out["scenario"].map(scen_order)
    out["_a"] = out["algorithm"].map(order)
    return out.sort_values(["_s", "_a"], kind="stable").drop(columns=["_s", "_a"]).reset_index(drop=True)


def summary_markdown(summary: pd.DataFrame, title: str, thresholds: dict | None = None,
                     metrics: Iterable[str] | None = None) -> str:
    """Markdown tables in the article's layout: one table per scenario, algorithms as rows."""
    lines = [f"# {title}", ""]
    if summary.empty:
        return "\n".join(lines + ["(no trials)", ""])
    metric_order = [m for m in (metrics or SUMMARY_METRICS) if m in set(summary["metric"])]
    for (scen, kind, mp), g in summary.groupby(["scenario", "scenario_kind", "map"], sort=False):
        lines += [f"## {scen} ({kind}, map: {mp})", ""]
        header = ["algorithm", "success"] + metric_order
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "---|" * len(header))
        for alg, ga in g.groupby("algorithm", sort=False):
            by_metric = ga.set_index("metric")
            first = ga.iloc[0]
            cells = [alg, format_rate(int(first["n_trials"] - first["n_failed"]), int(first["n_trials"]))]
            cells += [by_metric.loc[m, "mean_std"] if m in by_metric.index else "" for m in metric_order]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines.append("Means ± standard deviations (ddof = 1) over successful trials; failed trials are counted in "
                 "'success' (successes/trials and the Wilson 95 % interval) and left out of the means.")
    lines += outcome_markdown(summary)
    if thresholds:
        lines += ["", "Metric thresholds: " + ", ".join(f"{k} = {v}" for k, v in thresholds.items())]
    return "\n".join(lines) + "\n"


def outcome_markdown(summary: pd.DataFrame) -> list[str]:
    """The outcome-rate table of summary.md (closed-loop algorithms only; none: no lines)."""
    from soadwa_cli.sim.episode import MOVING_SPEED

    rates = summary[summary["metric"].isin(RATE_METRICS)]
    if rates.empty:
        return []
    names = ["collisions", "robot at fault", "with a pedestrian", "with a static obstacle", "timeouts", "stuck"]
    lines = ["", "## Outcomes", "", "Over all trials: count/trials (Wilson 95 % interval). A collision is the robot's "
             "fault when it moved at contact (commanded speed above "
             f"{MOVING_SPEED:g} m/s).", "",
             "| scenario | algorithm | " + " | ".join(names) + " |", "|" + "---|" * (len(names) + 2)]
    for (scen, alg), g in rates.groupby(["scenario", "algorithm"], sort=False):
        by = g.set_index("metric")["mean_std"]
        lines.append(f"| {scen} | {alg} | " + " | ".join(str(by.get(m, "")) for m in RATE_METRICS) + " |")
    return lines


def package_versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": sys.version.split()[0], "soadwa": __version__, "platform": platform.platform()}
    for name in ("numpy", "scipy", "pandas", "pyyaml", "typer", "rich", "matplotlib", "pillow"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True, timeout=5).stdout.strip()
    return out.stdout.strip() + ("-dirty" if dirty else "")


def package_sha256() -> str:
    """SHA-256 over the installed package's files (paths and bytes, bytecode caches left out) and
    the bundled configs and maps: identifies the code when there is no git checkout."""
    from soadwa_cli.experiments.resources import bundled_dir

    package = Path(__file__).resolve().parents[1]
    roots = [("soadwa_cli", package)]
    for name in ("configs", "maps"):
        try:
            folder = bundled_dir(name)
        except FileNotFoundError:
            continue
        if package not in folder.parents:
            roots.append((name, folder))
    digest = hashlib.sha256()
    for label, root in roots:
        for rel in walk_files(root):
            if "__pycache__" in rel or rel.endswith((".pyc", ".pyo")):
                continue
            digest.update(f"{label}/{rel}\0".encode("utf-8", "surrogateescape"))
            try:
                digest.update((root / rel).read_bytes())
            except OSError:
                digest.update(b"<unreadable>")
            digest.update(b"\0")
    return digest.hexdigest()


def command_line(argv: list[str] | None = None) -> str:
    """The command line, as a shell would take it, with the program named by its base name."""
    argv = list(sys.argv if argv is None else argv)
    if not argv:
        return ""
    prog = Path(argv[0]).name
    if prog in ("__main__.py", "-m", "-c"):
        prog = "python -m soadwa_cli"
    else:
        prog = shlex.quote(prog)
    return " ".join([prog, *(shlex.quote(a) for a in argv[1:])])


def manifest(run, command: str, extra: dict | None = None, argv: list[str] | None = None) -> dict:
    cfg = run.config
    seeds = {}
    for (scen, trial), grp in run.trials.groupby(["scenario", "trial"], sort=False):
        seeds.setdefault(scen, []).append(int(grp["seed"].iloc[0]))
    argv = list(sys.argv if argv is None else argv)
    return {
        "tool": "soadwa", "version": __version__, "command": command,
        "command_line": command_line(argv), "argv": argv, "cwd": _cwd(),
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "config_file": cfg.source, "config": cfg.as_dict(),
        "seeding": "trial i of scenario s: numpy SeedSequence(base_seed).spawn(n_scenarios)[s].spawn(trials)[i]; "
                   "'seed' is its first 32-bit state word",
        "base_seed": cfg.base_seed, "trials": cfg.trials, "trial_seeds": seeds,
        "metric_thresholds": cfg.metrics.as_dict(),
        "workers": run.workers, "wall_time_s": round(run.wall_time_s, 3),
        "git_commit": git_commit(), "package_sha256": package_sha256(), "versions": package_versions(),
        **(extra or {}),
    }


def _cwd() -> str | None:
    try:
        return os.getcwd()
    except OSError:
        return None


def write_results(run, folder: str | Path, command: str, extra_manifest: dict | None = None,
                  extra_files: dict[str, str] | None = None, argv: list[str] | None = None) -> Path:
    """Write trials.csv, summary.csv, summary.md, trajectories.npz and manifest.json (last, with
    the list of files) into the existing folder `folder` (a staging folder); for BARN scenarios
    also barn_summary.csv, barn_pairs.csv, barn.md and the figure (:mod:`soadwa_cli.analysis.barn`),
    with barn.md's section appended to summary.md."""
    from soadwa_cli.analysis.trajectories import save_artifacts

    folder = Path(folder)
    atomic_write_csv(folder / "trials.csv", run.trials)
    summary = summarise(run.trials)
    atomic_write_csv(folder / "summary.csv", summary)
    report = summary_markdown(summary, f"{run.config.name}: summary", run.config.metrics.as_dict())
    if "barn_world" in run.trials.columns:  # BARN scenarios: its own tables, figure and report section
        from soadwa_cli.analysis.barn import is_barn, write_barn_outputs

        if is_barn(run.trials):
            report += "\n" + write_barn_outputs(run.trials, folder, reference=run.config.reference_algorithm)
    atomic_write_text(folder / "summary.md", report)
    if run.artifacts:
        save_artifacts(folder / "trajectories.npz", run.artifacts)
    for name, text in (extra_files or {}).items():
        atomic_write_text(folder / name, text)
    write_manifest(folder, manifest(run, command, extra_manifest, argv))
    return folder


def write_manifest(folder: Path, data: dict) -> None:
    """Write manifest.json last, recording every file of `folder` (the checkpoint left out)."""
    files = sorted(set(walk_files(folder)) | {MANIFEST})
    atomic_write_json(folder / MANIFEST, {**data, "files": files})


def write_run(run, out_dir: str | Path, command: str, extra_manifest: dict | None = None,
              extra_files: dict[str, str] | None = None, force: bool = False) -> Path:
    """Write the results of `run` into the results folder `out_dir` (staged, locked, and placed
    by the rules of :mod:`soadwa_cli.outputs`)."""
    with ResultsFolder(out_dir, force=force) as rf:
        write_results(run, rf.stage, command, extra_manifest, extra_files)
        rf.commit()
    return Path(out_dir)
