"""`soadwa sweep`: one results folder per point of a parameter grid, under one sweep folder.

The sweep folder is placed like a run's (:mod:`soadwa_cli.outputs`: checked, locked, staged in
``.NAME.partial`` and renamed into place at the end; ``--force`` and ``--resume`` as for a run).
Inside it:

* one results folder per point (see :mod:`soadwa_cli.experiments.sweep` for the names), each a
  complete run: trials.csv, summary, manifest (with the point's ``--set`` changes), trajectories;
* ``sweep.csv``: every point's trials in one tidy table, the point's name and one column per swept
  key first (a list or mapping value as JSON text), then the trial columns;
* ``sweep_summary.csv``: per point, scenario, algorithm and metric, as ``summary.csv``; and
  ``sweep_summary.md``: per scenario and algorithm, one row per point;
* ``figures/sweep_<key>_<scenario>.png``: each metric (and the success rate) against each swept
  key, one line per algorithm and combination of the other keys, with ± one standard deviation;
* ``manifest.json`` (``"kind": "sweep"``): the grid, the points, the seeding and every file.

Every point runs on one executor (the local pool, or the one given). A sweep is checkpointed
point by point: with ``resume``, an interrupted sweep skips the finished points and resumes the
unfinished one from its own checkpoint; the grid, the config, the trials and the seed must be
the same (they are fingerprinted).
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from soadwa_cli import __version__
from soadwa_cli.analysis.summary import SUMMARY_METRICS, format_rate, summarise
from soadwa_cli.errors import InputError, Interrupted
from soadwa_cli.experiments.sweep import GridAxis, SweepPoint, axis_labels, load_points, parse_grids
from soadwa_cli.fileio import atomic_write_csv, atomic_write_json, atomic_write_text

SWEEP_FILES = ("sweep.csv", "sweep_summary.csv", "sweep_summary.md")


@dataclass
class Sweep:
    out_dir: Path
    axes: list[GridAxis]
    points: list[dict]  # name, values, folder, rows, base_seed, trials
    table: pd.DataFrame  # sweep.csv
    summary: pd.DataFrame  # sweep_summary.csv
    figures: list[Path]
    wall_time_s: float
    resumed: bool = False
    points_skipped: int = 0


def _cell(value: Any) -> Any:
    """A swept value as a table cell: scalars as they are, lists and mappings as JSON text."""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value, separators=(",", ":"), sort_keys=True)
    return value


def point_columns(axes: Sequence[GridAxis], reserved: Sequence[str]) -> list[str]:
    """The column names of the swept keys (the key itself; prefixed ``grid:`` if it clashes)."""
    return [a.key if a.key not in reserved and a.key != "point" else f"grid:{a.key}" for a in axes]


def with_point_columns(frame: pd.DataFrame, point: SweepPoint, columns: Sequence[str]) -> pd.DataFrame:
    front = pd.DataFrame({"point": [point.name] * len(frame),
                          **{c: [_cell(v)] * len(frame) for c, (_, v) in zip(columns, point.values)}},
                         index=frame.index)
    return pd.concat([front, frame], axis=1)


def sweep_markdown(summary: pd.DataFrame, columns: Sequence[str], title: str) -> str:
    lines = [f"# {title}", ""]
    if summary.empty:
        return "\n".join(lines + ["(no trials)", ""])
    metrics = [m for m in SUMMARY_METRICS if m in set(summary["metric"])]
    for (scen, alg), g in summary.groupby(["scenario", "algorithm"], sort=False):
        lines += [f"## {scen}: {alg}", ""]
        header = ["point", *columns, "success", *metrics]
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for name, gp in g.groupby("point", sort=False):
            first = gp.iloc[0]
            by = gp.set_index("metric")
            cells = [name, *[str(first[c]) for c in columns],
                     format_rate(int(first["n_trials"] - first["n_failed"]), int(first["n_trials"]))]
            cells += [by.loc[m, "mean_std"] if m in by.index else "" for m in metrics]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines.append("Means ± standard deviations (ddof = 1) over successful trials. With shared seeds (the default) "
                 "trial i of a scenario meets the same world at every point: compare points with "
                 "`soadwa stats SWEEP_FOLDER` (paired tests).")
    return "\n".join(lines) + "\n"


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def sweep_figures(summary: pd.DataFrame, axes: Sequence[GridAxis], columns: Sequence[str],
                  folder: Path) -> list[Path]:
    """One PNG per swept key and scenario: each metric against the key (see the module docstring)."""
    from soadwa_cli.analysis.plot_style import METRIC_LABELS, _pyplot, _unique_stems, write_png

    if summary.empty:
        return []
    plt = _pyplot()
    labels = axis_labels(axes)
    scenarios = list(dict.fromkeys(summary["scenario"]))
    stems = _unique_stems(scenarios)
    metrics = ["success_rate"] + [m for m in SUMMARY_METRICS if m in set(summary["metric"])
                                  and summary.loc[summary["metric"] == m, "n"].sum() > 0]
    written = []
    folder.mkdir(parents=True, exist_ok=True)
    for ai, (axis, col, label) in enumerate(zip(axes, columns, labels)):
        raw = list(axis.values)
        numeric = _numeric(raw)
        cells = [_cell(v) for v in raw]
        xpos = {c: (float(v) if numeric else i) for i, (c, v) in enumerate(zip(cells, raw))}
        others = [c for j, c in enumerate(columns) if j != ai]
        for scen in scenarios:
            sub = summary[summary["scenario"] == scen]
            ncols = min(3, len(metrics))
            nrows = int(np.ceil(len(metrics) / ncols))
            fig, grid = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows), squeeze=False)
            try:
                for k, metric in enumerate(metrics):
                    ax = grid[k // ncols][k % ncols]
                    src = sub if metric != "success_rate" else sub.drop_duplicates(["point", "algorithm"])
                    if metric != "success_rate":
                        src = src[src["metric"] == metric]
                    for key, g in src.groupby(["algorithm", *others], sort=False):
                        key = key if isinstance(key, tuple) else (key,)
                        g = g.assign(_x=g[col].map(xpos)).sort_values("_x")
                        y = g["success_rate"] if metric == "success_rate" else g["mean"]
                        name = str(key[0]) + "".join(f", {o}={v}" for o, v in zip(others, key[1:]))
                        if metric == "success_rate":
                            ax.plot(g["_x"], y, "o-", label=name)
                        else:
                            ax.errorbar(g["_x"], y, yerr=g["std"].fillna(0.0), fmt="o-", capsize=3, label=name)
                    ax.set_title(METRIC_LABELS.get(metric, metric.replace("_", " ")), fontsize=10)
                    ax.set_xlabel(axis.key, fontsize=9)
                    if not numeric:
                        ax.set_xticks(range(len(cells)), [str(c) for c in cells], fontsize=8)
                    ax.grid(True, alpha=0.3)
                for k in range(len(metrics), nrows * ncols):
                    grid[k // ncols][k % ncols].axis("off")
                handles, names = grid[0][0].get_legend_handles_labels()
                fig.legend(handles, names, loc="lower center", ncol=min(4, max(1, len(names))), fontsize=8,
                           bbox_to_anchor=(0.5, 0.0))
                fig.suptitle(f"{scen}: metrics against {axis.key} (mean ± std over successful trials)", fontsize=11)
                fig.tight_layout(rect=(0, 0.04 + 0.025 * int(np.ceil(len(names) / 4)), 1, 0.96))
                path = folder / f"sweep_{label}_{stems[scen]}.png"
                tmp = path.with_name(f".{path.name}.part.png")
                write_png(fig, tmp, dpi=100)
                tmp.replace(path)
                written.append(path)
            finally:
                plt.close(fig)
    return written


def sweep_fingerprint(points: list[tuple[SweepPoint, Any]]) -> str:
    from soadwa_cli.experiments.checkpoint import fingerprint

    blob = json.dumps([[p.name, fingerprint(cfg, cfg.keep_trajectories)] for p, cfg in points])
    return hashlib.sha256(blob.encode()).hexdigest()


def default_sweep_dir(cfg) -> Path:
    return Path("results") / f"{cfg.name}-sweep"


def run_sweep(config: str | Path, grids: Sequence[str], sets: Sequence[str] = (), out: str | Path | None = None,
              trials: int | None = None, seed: int | None = None, workers: int | None = None,
              executor: Executor | None = None, vary_seeds: bool = False,
              progress: Callable[[str, int, int], None] | None = None, figures: bool = True, *,
              force: bool = False, resume: bool = False, notify: Callable[[str], None] | None = None,
              argv: list[str] | None = None) -> Sweep:
    """Run the sweep of `config` over the ``--grid`` axes `grids` into one sweep folder.

    Every point is validated before anything runs (InputError naming the point). `sets` are
    ``--set`` changes for every point. `executor` (any concurrent.futures Executor, such as a Dask
    client's) runs the trials of every point; by default a local pool of `workers` processes.
    Returns a :class:`Sweep`; an interrupt raises :class:`~soadwa_cli.errors.Interrupted` with
    the trials done over all points.
    """
    from soadwa_cli.analysis.reporting import command_line, git_commit, package_sha256, package_versions, \
        write_manifest
    from soadwa_cli.analysis.runs import folder_state, run_into, total_trials
    from soadwa_cli.experiments.checkpoint import count_finished
    from soadwa_cli.experiments.config import check_run_memory
    from soadwa_cli.experiments.executors import describe_executor
    from soadwa_cli.experiments.runner import default_workers, make_executor, stop_executor
    from soadwa_cli.outputs import INTERNAL, MANIFEST, ResultsFolder

    t0 = time.perf_counter()
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be at least 1, got {workers}")
    axes = parse_grids(grids, sets)
    points = load_points(config, axes, sets, trials=trials, seed=seed, vary_seeds=vary_seeds)
    base_cfg = points[0][1]
    out = Path(out) if out is not None else default_sweep_dir(base_cfg)
    own = executor is None
    if own:
        for _, cfg in points:
            check_run_memory(cfg, default_workers() if workers is None else workers)
    say = notify or (lambda message: None)
    total = sum(total_trials(cfg) for _, cfg in points)
    own_print = sweep_fingerprint(points)
    columns = point_columns(axes, list(_trial_columns()))
    done_trials, skipped, current = 0, 0, points[0][0].name
    infos: list[dict] = []
    with ResultsFolder(out, force=force, resume=resume, notify=say) as rf:
        stage = rf.stage
        state, state_path = folder_state(rf, "sweep.json", own_print, {"finished": []}, "sweep",
                                         "for another sweep (the config, the grid, the trials or the seed differ)",
                                         resume, say)
        pool = make_executor(workers) if own else executor
        try:
            for point, cfg in points:
                current = point.name
                folder = stage / point.name
                n = total_trials(cfg)
                if point.name in state["finished"] and (folder / MANIFEST).is_file():
                    skipped += 1
                    if progress:
                        progress(point.name, n, n)
                else:
                    cb = (lambda d, t, _l=point.name: progress(_l, d, t)) if progress else None
                    with ResultsFolder(folder, resume=True, lock=False, label=f"point {point.name} folder") as sub:
                        run_into(sub, cfg, f"sweep ({point.name})", executor=pool, workers=workers, progress=cb,
                                 argv=argv)
                        sub.commit()
                    state["finished"].append(point.name)
                    atomic_write_json(state_path, state)
                done_trials += n
                infos.append({"name": point.name, "values": {k: v for k, v in point.values}, "sets": list(point.sets),
                              "folder": point.name, "base_seed": cfg.base_seed, "trials": cfg.trials})
        except Interrupted as exc:
            if own:
                stop_executor(pool, now=True)
            partial = count_finished(stage / f".{current}.partial" / INTERNAL)
            raise Interrupted(exc.signum, done_trials + partial, total, str(stage)) from None
        except BaseException:
            if own:
                stop_executor(pool, now=True)
            raise
        if own:
            pool.shutdown(wait=True)
        frames, summaries = [], []
        for (point, cfg), info in zip(points, infos):
            trials_frame = pd.read_csv(stage / point.name / "trials.csv")
            info["rows"] = len(trials_frame)
            frames.append(with_point_columns(trials_frame, point, columns))
            s = summarise(trials_frame)
            summaries.append(with_point_columns(s, point, columns))
        table = pd.concat(frames, ignore_index=True)
        summary = pd.concat(summaries, ignore_index=True)
        atomic_write_csv(stage / "sweep.csv", table)
        atomic_write_csv(stage / "sweep_summary.csv", summary)
        atomic_write_text(stage / "sweep_summary.md", sweep_markdown(summary, columns, f"{base_cfg.name}: sweep"))
        made = sweep_figures(summary, axes, columns, stage / "figures") if figures else []
        argv = list(sys.argv if argv is None else argv)
        write_manifest(stage, {
            "tool": "soadwa", "kind": "sweep", "version": __version__, "command": "sweep",
            "command_line": command_line(argv), "argv": argv, "config_file": base_cfg.source,
            "grid": [{"key": a.key, "column": c, "values": list(a.values)} for a, c in zip(axes, columns)],
            "sets": list(sets), "seeds": "varied per point" if vary_seeds else "shared (common random numbers)",
            "points": infos, "executor": describe_executor(executor, workers),
            "resume": {"resumed": rf.resumed, "points_skipped": skipped},
            "wall_time_s": round(time.perf_counter() - t0, 3), "git_commit": git_commit(),
            "package_sha256": package_sha256(), "versions": package_versions()})
        rf.commit()
    figs = [out / "figures" / p.name for p in made]
    return Sweep(out, list(axes), infos, table, summary, figs, time.perf_counter() - t0, rf.resumed, skipped)


def _trial_columns() -> list[str]:
    from soadwa_cli.experiments.runner import TRIAL_COLUMNS

    return TRIAL_COLUMNS


def read_sweep(folder: str | Path) -> dict | None:
    """A sweep folder's manifest (``"kind": "sweep"``), or None if `folder` is not one."""
    from soadwa_cli.outputs import read_manifest

    manifest = read_manifest(Path(folder))
    return manifest if manifest is not None and manifest.get("kind") == "sweep" else None
