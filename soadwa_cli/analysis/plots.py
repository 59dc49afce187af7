"""Figures of a results folder (matplotlib, headless Agg backend, PNG): trajectories, box plots and
crowd density.

Nothing here runs a planner: figures are drawn from the result files (trials.csv and
trajectories.npz) of a finished run. :func:`plot_results` is the entry point behind
``soadwa plot``; it writes

* ``traj_<scenario>_trial<k>.png``: per scenario and kept trial (the first ``trials`` trials
  kept in trajectories.npz), the map with known obstacles (dark grey), unknown obstacles
  (hatched red), the global paths (dotted for closed-loop runs), key points (open circles),
  B-spline control points (crosses), the driven trajectories (one colour per algorithm),
  pedestrian walking segments (green double arrows) with their tracks and the pedestrian at the
  robot's closest approach, start (black square) and goal (gold star)
  (:func:`~soadwa_cli.analysis.trajectory_plots.trajectory_figure`);
* ``box_<scenario>.png``: per scenario, one box plot per metric (successful trials only, one
  box per algorithm, n in the tick label);
* ``crowd_density_<map>.png``: for a crowd design (some map and pedestrian model at two densities
  or more among the scenarios with pedestrians, such as the ``crowd_density`` config), per map,
  success and collision rate against the number of pedestrians (:func:`crowd_density_figure`;
  ``soadwa run`` draws these itself, :mod:`soadwa_cli.analysis.crowd_outputs`).

Colours, fonts and saving are shared with every figure (:mod:`soadwa_cli.analysis.plot_style`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from soadwa_cli.analysis.figure_keys import digest
from soadwa_cli.analysis.plot_style import (METRIC_LABELS, _FONT, _marker, _pyplot, _style, _unique_stems,
                                           margins_in_inches, save_figure)
from soadwa_cli.analysis.trajectory_plots import LEGEND_FIELDS, trajectory_figure
# re-exported for soadwa_cli.api (soadwa plan --plot, soadwa simulate --plot)
from soadwa_cli.errors import InputError

BOX_METRICS = ["path_length_m", "total_turning_angle_deg", "turning_points", "nonsmooth_turning_points",
               "planning_time_s", "travel_time_s"]


# ---------------------------------------------------------------------------------------- box plots


def _success_mask(series):
    import pandas as pd

    if series.dtype == bool:
        return series
    return series.astype(str).str.strip().str.lower().isin(("true", "1", "1.0", "yes")) \
        if not pd.api.types.is_numeric_dtype(series) else series.fillna(0).astype(float) > 0


BOX_WIDTH = 0.55  # of a box, in x units (the algorithms are 1 apart)
BOX_ALPHA = 0.45


def _boxes(ax, samples: list[np.ndarray], positions: np.ndarray, colors: list[str]) -> None:
    """Tukey box plots of `samples` at `positions` (each sample non-empty): the box from the first
    to the third quartile, the median across it, whiskers to the furthest value within 1.5 IQR of
    the box and caps half the box wide; no fliers (the figure plots every value itself). The
    statistics are matplotlib's own (``cbook.boxplot_stats``, as ``Axes.boxplot`` computes them),
    drawn as one collection of boxes and one of lines instead of six artists a box: a quarter of a
    box figure's drawing time otherwise."""
    from matplotlib import cbook
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.colors import to_rgba

    half, cap = BOX_WIDTH / 2, BOX_WIDTH / 4
    boxes, lines, widths = [], [], []
    for x, st in zip(positions, cbook.boxplot_stats(samples, whis=1.5)):
        q1, med, q3 = st["q1"], st["med"], st["q3"]
        boxes.append([(x - half, q1), (x + half, q1), (x + half, q3), (x - half, q3)])
        lines += [[(x, q1), (x, st["whislo"])], [(x, q3), (x, st["whishi"])],
                  [(x - cap, st["whislo"]), (x + cap, st["whislo"])], [(x - cap, st["whishi"]), (x + cap, st["whishi"])],
                  [(x - half, med), (x + half, med)]]
        widths += [1.1, 1.1, 1.1, 1.1, 1.6]
    ax.add_collection(PolyCollection(boxes, facecolors=[to_rgba(c, BOX_ALPHA) for c in colors],
                                     edgecolors=[to_rgba("black", BOX_ALPHA)] * len(boxes), linewidths=1.0, zorder=2))
    ax.add_collection(LineCollection(lines, colors="black", linewidths=widths, zorder=2.1))
    ax.autoscale_view()


def box_figure(path: str | Path, scenario_rows, title: str, metrics=BOX_METRICS,
               algorithms: list[str] | None = None) -> Path:
    """One figure, one subplot per metric: a box per algorithm over its successful trials.

    A metric is shown when it is a column and not all-NaN among the successful trials. An
    algorithm appears in a subplot when the metric applies to it (some trial has a value); with no
    successful trial it still gets its tick (n=0) and no box.
    """
    import pandas as pd

    plt = _pyplot()
    g = scenario_rows.copy()
    g["_ok"] = _success_mask(g["success"])
    algorithms = algorithms or list(dict.fromkeys(g["algorithm"]))
    for m in metrics:
        if m in g.columns:
            g[m] = pd.to_numeric(g[m], errors="coerce")
    ok = g[g["_ok"]]
    shown = [m for m in metrics if m in g.columns and ok[m].notna().any()]
    counts = {a: (int(ok["algorithm"].eq(a).sum()), int(g["algorithm"].eq(a).sum())) for a in algorithms}
    success_line = "successful trials: " + ",  ".join(f"{a} {s}/{n}" for a, (s, n) in counts.items())

    n = max(1, len(shown))
    ncols = min(3, n)
    nrows = int(np.ceil(n / ncols))
    many = len(algorithms) > 3
    with plt.rc_context(_FONT):
        fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, (4.0 if many else 3.6) * nrows),
                                 squeeze=False)
        try:
            for ax in axes.ravel()[len(shown):]:
                ax.set_visible(False)
            if not shown:
                ax = axes[0, 0]
                ax.set_visible(True)
                ax.axis("off")
                ax.text(0.5, 0.5, "no successful trial has a value\nfor any of the box-plot metrics",
                        ha="center", va="center", transform=ax.transAxes)
            rng = np.random.default_rng(0)
            for ax, m in zip(axes.ravel(), shown):
                algs = [a for a in algorithms if g.loc[g["algorithm"] == a, m].notna().any()]
                data = [ok.loc[ok["algorithm"] == a, m].dropna().to_numpy(float) for a in algs]
                pos = np.arange(1, len(algs) + 1)
                filled = [i for i, d in enumerate(data) if len(d)]
                if filled:
                    _boxes(ax, [data[i] for i in filled], pos[filled], [_style(algs[i], i)[0] for i in filled])
                    for i in filled:
                        jitter = rng.uniform(-0.12, 0.12, len(data[i]))
                        ax.plot(pos[i] + jitter, data[i], _marker(algs[i], i), ms=3.5, color=_style(algs[i], i)[0], mec="black",
                                mew=0.4, alpha=0.85, zorder=3)
                for i, d in enumerate(data):
                    if not len(d):
                        ax.text(pos[i], 0.5, "no\nsuccess", transform=ax.get_xaxis_transform(), ha="center",
                                va="center", color="#888888", fontsize=8.5)
                ax.set_xticks(pos)
                ax.set_xticklabels([f"{a}\nn={len(d)}" for a, d in zip(algs, data)],
                                   rotation=25 if many else 0, ha="right" if many else "center")
                ax.set_xlim(0.4, len(algs) + 0.6)
                values = np.concatenate([d for d in data if len(d)]) if filled else np.array([])
                if m.endswith("_time_s") and len(values) and values.min() > 0 and values.max() / values.min() > 50:
                    ax.set_yscale("log")
                if m.endswith("_points"):
                    from matplotlib.ticker import MaxNLocator

                    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
                    if len(values) and values.max() - values.min() < 2:  # flat counts: a readable +-1 range
                        ax.set_ylim(max(values.min() - 1, -0.5), values.max() + 1)
                ax.set_title(METRIC_LABELS.get(m, m))
                ax.grid(True, axis="y", alpha=0.35)
            fig.suptitle(f"{title}\n{success_line}", y=1 - 0.1 / fig.get_size_inches()[1], va="top")
            # fixed margins (inches): two tick-label lines below each row (rotated with many
            # algorithms), a subplot title above it, the two-line suptitle on top
            below = 0.9 if many else 0.5
            margins_in_inches(fig, left=0.6, right=0.15, bottom=below, top=0.95, wspace=0.65, hspace=below + 0.4,
                              ncols=ncols, nrows=nrows)
            path = save_figure(fig, path, tight=False)
        finally:
            plt.close(fig)
    return path


# -------------------------------------------------------------------------------------- entry point


def _read_trials(results_dir: Path):
    import pandas as pd

    csv = results_dir / "trials.csv"
    if not csv.is_file():
        what = "results folder not found" if not results_dir.exists() else "no trials.csv (not a results folder?)"
        raise InputError(what, source=str(csv))
    try:
        trials = pd.read_csv(csv)
    except Exception as exc:  # empty or malformed file
        raise InputError(f"cannot read the trials table: {exc}", source=str(csv)) from None
    missing = [c for c in ("scenario", "algorithm", "trial", "success") if c not in trials.columns]
    if missing:
        raise InputError(f"not a trials table: missing column(s) {', '.join(missing)}", source=str(csv))
    return trials


def _manifest_config(results_dir: Path) -> dict:
    """The config a run's manifest records (empty when there is none)."""
    try:
        cfg = json.loads((results_dir / "manifest.json").read_text()).get("config", {})
        return cfg if isinstance(cfg, dict) else {}
    except (OSError, ValueError, AttributeError, TypeError):
        return {}


def _robot_radius(config: dict) -> float:
    try:
        return float(config.get("robot", {}).get("radius_m", 0.3))
    except (ValueError, AttributeError, TypeError):
        return 0.3


def _algorithm_specs(config: dict) -> dict:
    """The algorithms a run's config records (a config's own definitions among them), by name."""
    from types import SimpleNamespace

    try:
        listed = config.get("algorithm_specs", [])
        return {d["name"]: SimpleNamespace(global_method=d.get("global_method"), guidance=d.get("guidance"))
                for d in listed if isinstance(d, dict) and isinstance(d.get("name"), str)}
    except (AttributeError, TypeError, KeyError):
        return {}


def _first(values):
    return values.iloc[0] if len(values) else ""


@dataclass
class FigureJob:
    """One figure :func:`plot_results` draws: its file name, the digest of what it is drawn from
    (:mod:`~soadwa_cli.analysis.figure_keys`) and how to draw it into a given path."""

    name: str
    key: str
    draw: Callable[[Path], Path]

    def place(self, out: Path, drawn: dict | None = None) -> Path:
        """Draw into `out`, or move there the PNG of `drawn` (digest -> path) of the same digest."""
        target = out / self.name
        ready = (drawn or {}).get(self.key)
        if ready is not None and Path(ready).is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(ready, target)
            return target
        return self.draw(target)


def figure_jobs(table, artifacts: dict, config: dict, trials: int = 1, *, kinds=("trajectory", "box"),
                scenarios: list[str] | None = None, algorithms: list[str] | None = None) -> list[FigureJob]:
    """The figures of :func:`plot_results` for a trials table (its scenario column as str), the
    trajectories of its kept trials ((scenario, trial) -> by algorithm, as
    :func:`~soadwa_cli.analysis.trajectories.load_artifacts` reads them) and the run's config:
    per scenario its trajectory figures, then its box plot (`kinds` chooses). `scenarios` (for
    the file-name stems) and `algorithms` (their order) default to the table's; a part of a
    run's table (a scenario's trials) is given the run's."""
    import pandas as pd

    scenarios = scenarios if scenarios is not None else list(dict.fromkeys(table["scenario"]))
    algorithms = algorithms if algorithms is not None else list(dict.fromkeys(table["algorithm"].astype(str)))
    stems = _unique_stems(scenarios)
    radius, specs = _robot_radius(config), _algorithm_specs(config)
    groups = {str(scen): g for scen, g in table.groupby("scenario", sort=False)}
    jobs: list[FigureJob] = []
    for scen in [s for s in scenarios if s in groups]:
        g = groups[scen]
        if "trajectory" in kinds:
            jobs += _trajectory_jobs(g, scen, stems[scen], artifacts, algorithms, radius, specs, trials)
        if "box" in kinds:
            kind = _first(g["scenario_kind"]) if "scenario_kind" in g else ""
            maps = list(dict.fromkeys(g["map"].astype(str))) if "map" in g else []
            mp = maps[0] if len(maps) == 1 else (f"{len(maps)} random maps" if maps else "")
            sub = ", ".join(str(v) for v in (kind, f"map {mp}" if len(maps) == 1 else mp) if v != "")
            title = f"{scen}" + (f" ({sub})" if sub else "")
            algs = [a for a in algorithms if a in set(g["algorithm"].astype(str))]
            name = f"box_{stems[scen]}.png"
            key = digest("box", name, title, algs, g["algorithm"].astype(str).tolist(),
                         _success_mask(g["success"]).to_numpy(bool),
                         {m: pd.to_numeric(g[m], errors="coerce").to_numpy(float) for m in BOX_METRICS if m in g})
            jobs.append(FigureJob(name, key, lambda path, g=g, title=title, algs=algs:
                                  box_figure(path, g, title, algorithms=algs)))
    return jobs


def _trajectory_jobs(g, scen: str, stem: str, artifacts: dict, algorithms: list[str], radius: float, specs: dict,
                     trials: int) -> list[FigureJob]:
    jobs = []
    for trial in sorted(t for s, t in artifacts if s == scen)[:trials]:
        by_alg = dict(artifacts[(scen, trial)])
        world = by_alg.pop("_world", {})
        if "occupancy" not in world:
            continue
        order = [a for a in algorithms if a in by_alg] + [a for a in by_alg if a not in algorithms]
        by_alg = {a: by_alg[a] for a in order}
        sel = g[g["trial"] == trial]
        ok = _success_mask(sel["success"])
        rows = {str(r["algorithm"]): {**{f: r[f] for f in LEGEND_FIELDS if f in r}, "success": bool(ok.loc[i])}
                for i, r in sel.iterrows()}
        kind, mp = _first(sel.get("scenario_kind", [])), _first(sel.get("map", []))
        seed = _first(sel.get("seed", []))
        head = f"{scen}, trial {trial}" + (f" (seed {seed})" if seed != "" else "")
        sub = ", ".join(str(v) for v in (kind, f"map {mp}" if mp != "" else "") if v != "")
        title = head + (f"\n{sub}" if sub else "")
        res = float(np.asarray(world.get("resolution", [1.0])).ravel()[0])
        name = f"traj_{stem}_trial{trial}.png"
        key = digest("trajectory", name, title, list(by_alg.items()), world, res, rows, radius, specs)
        jobs.append(FigureJob(name, key, lambda path, by_alg=by_alg, world=world, title=title, res=res, rows=rows:
                              trajectory_figure(path, world["occupancy"], by_alg, title, world=world, resolution=res,
                                                start=world.get("start"), goal=world.get("goal"), rows=rows,
                                                robot_radius=radius, specs=specs)))
    return jobs


def plot_results(results_dir: str | Path, out_dir: str | Path | None = None, trials: int = 1, *,
                 drawn: dict | None = None, density: bool = True) -> list[Path]:
    """Draw the figures of a results folder into `<results>/figures/` (or `out_dir`).

    Per scenario: one trajectory figure for each of the first `trials` trials kept in
    trajectories.npz (skipped when that file is missing) and one box-plot figure; for a crowd
    design its density figures (`density`). Returns the PNG paths written, sorted. `drawn`
    (digest -> PNG path) holds figures drawn ahead of time (:class:`FigureJob`): one whose inputs
    have the same digest is moved into place instead of being drawn again.
    """
    from soadwa_cli.analysis.trajectories import load_artifacts

    results_dir = Path(results_dir)
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 0:
        raise InputError(f"--trials: must be a whole number >= 0, got {trials!r}")
    table = _read_trials(results_dir)
    out = Path(out_dir) if out_dir is not None else results_dir / "figures"
    table["scenario"] = table["scenario"].astype(str)
    artifacts: dict = {}
    npz = results_dir / "trajectories.npz"
    if trials > 0 and npz.is_file():
        try:
            artifacts = load_artifacts(npz)
        except Exception as exc:
            raise InputError(f"cannot read the trajectories: {exc}", source=str(npz)) from None
    config = _manifest_config(results_dir)
    written = [job.place(out, drawn) for job in figure_jobs(table, artifacts, config, trials)]
    if density:
        written += crowd_density_figures(results_dir, table, out, config)
    return sorted(written)


def crowd_density_figures(results_dir: Path, table, out: Path, config: dict | None = None) -> list[Path]:
    """``crowd_density_<map>.png`` per map of a crowd design (from the trials' crowd columns, or for
    an older trials.csv the run's manifest, or `config`, its config:
    :func:`soadwa_cli.analysis.crowd_tables.design_of`); none for any other run."""
    from soadwa_cli.analysis.crowd_tables import crowd_density_table, design_of, is_density_design

    scenarios = (_manifest_config(results_dir) if config is None else config).get("scenarios", [])
    design = design_of(table, scenarios if isinstance(scenarios, list) else [])
    if not is_density_design(design):
        return []
    return density_figures(crowd_density_table(table, design), out)


def density_jobs(rates) -> list[tuple[str, object, str, str]]:
    """The density figures of a density table: per map (file name, its rows, title, the digest of
    what it is drawn from, as :class:`FigureJob` keys them)."""
    if rates.empty:
        return []
    stems = _unique_stems(list(dict.fromkeys(rates["map"])))
    out = []
    for mp, g in rates.groupby("map", sort=False):
        name, title = f"crowd_density_{stems[mp]}.png", f"map {mp}"
        out.append((name, g, title, digest("density", name, title, list(g.columns), g)))
    return out


def density_figures(rates, out: Path, pool=None, drawing: list | None = None, drawn: dict | None = None) -> list[Path]:
    """``crowd_density_<map>.png`` in `out` per map of a density table (none when it is empty);
    with `pool` (an executor whose workers see `out`), drawn there, all at once: waited for here,
    or, given `drawing`, their futures appended to it and their paths returned at once. One in
    `drawn` (digest -> PNG path, drawn ahead of time) is moved into place instead."""
    paths, jobs = [], []
    for name, g, title, key in density_jobs(rates):
        path, ready = out / name, (drawn or {}).get(key)
        if ready is not None and Path(ready).is_file():
            path.parent.mkdir(parents=True, exist_ok=True)
            os.replace(ready, path)
        elif pool is None:
            crowd_density_figure(path, g, title)
        else:
            jobs.append(pool.submit(crowd_density_figure, path, g, title))
        paths.append(path)
    if drawing is None:
        for job in jobs:
            job.result()
    else:
        drawing += jobs
    return paths


def crowd_density_figure(path: str | Path, rates, title: str) -> Path:
    """Success rate (top row) and collision rate (bottom row, all collisions; robot-at-fault ones
    as open markers) against the number of pedestrians, one column per model and visibility, one
    line per algorithm, Wilson 95 % intervals as error bars. `rates` are one map's rows of
    :func:`soadwa_cli.analysis.crowd_tables.crowd_density_table`. The x axis is log2 (2, 4, 8, 16);
    algorithms are spread a little sideways so that their bars do not hide each other."""
    plt = _pyplot()
    variants = list(dict.fromkeys(rates["variant"]))
    algorithms = list(dict.fromkeys(rates["algorithm"]))
    densities = sorted(set(int(d) for d in rates["density"]))
    n = max(1, len(variants))
    with plt.rc_context(_FONT):
        fig, axes = plt.subplots(2, n, figsize=(3.3 * n + 0.8, 6.4), squeeze=False, sharex=True, sharey=True)
        try:
            for col, variant in enumerate(variants):
                vg = rates[rates["variant"] == variant]
                for i, alg in enumerate(algorithms):
                    g = vg[vg["algorithm"] == alg].sort_values("density")
                    if g.empty:
                        continue
                    color, style = _style(alg, i)
                    shift = 2.0 ** ((i - (len(algorithms) - 1) / 2) * 0.09)  # a sideways spread in log2 x
                    x = g["density"].to_numpy(float) * shift
                    for row, key in ((0, "success"), (1, "collision")):
                        y = g[f"{key}_rate"].to_numpy(float)
                        err = np.vstack([y - g[f"{key}_ci_low"].to_numpy(float), g[f"{key}_ci_high"].to_numpy(float) - y])
                        axes[row, col].errorbar(x, y, yerr=np.clip(err, 0, None), color=color, ls=style, marker=_marker(alg, i),
                                                ms=4, lw=1.5, capsize=3, label=alg if row == 0 else None)
                    axes[1, col].plot(x, g["fault_rate"].to_numpy(float), color=color, ls="none", marker=_marker(alg, i), ms=7,
                                      mfc="none", mew=1.0, label=f"{alg}: robot at fault" if col == 0 else None)
                n_trials = sorted(set(int(v) for v in vg["n"]))
                axes[0, col].set_title(f"{variant}\n(n = {', '.join(map(str, n_trials))} per point)")
            for ax in axes.ravel():
                ax.set_xscale("log", base=2)
                ax.set_xticks(densities)
                ax.set_xticklabels([str(d) for d in densities])
                ax.set_ylim(-0.04, 1.04)
                ax.grid(True, alpha=0.35)
            for ax in axes[1]:
                ax.set_xlabel("pedestrians")
            axes[0, 0].set_ylabel("success rate")
            axes[1, 0].set_ylabel("collision rate")
            axes[0, 0].legend(loc="lower left", framealpha=0.9)
            axes[1, 0].legend(loc="upper left", framealpha=0.9, fontsize=7.5)
            fig.suptitle(f"Crowd density, {title}: success and collisions (Wilson 95 % intervals); "
                         "not an article figure")
            path = save_figure(fig, path)
        finally:
            plt.close(fig)
    return path
