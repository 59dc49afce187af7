"""Figures (matplotlib, headless Agg backend, PNG): trajectories and box plots.

Nothing here runs a planner: figures are drawn from the result files (trials.csv and
trajectories.npz) of a finished run. :func:`plot_results` is the entry point behind
``soadwa plot``; it writes

* ``traj_<scenario>_trial<k>.png``: per scenario and kept trial (the first ``trials`` trials
  kept in trajectories.npz), the map with known obstacles (dark grey), unknown obstacles
  (hatched red), the global paths (dotted for closed-loop runs), key points (open circles),
  B-spline control points (crosses), the driven trajectories (one colour per algorithm),
  pedestrian walking segments (green double arrows) with their tracks and the pedestrian at the
  robot's closest approach, start (black square) and goal (gold star);
* ``box_<scenario>.png``: per scenario, one box plot per metric (successful trials only, one
  box per algorithm, n in the tick label);
* ``crowd_density_<map>.png``: for a crowd design (every scenario with a pedestrian model, some map
  and model at two densities or more, such as the ``crowd_density`` config), per map, success and
  collision rate against the number of pedestrians (:func:`crowd_density_figure`).
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError

ALG_STYLE = {
    "astar": ("tab:gray", "-"), "astar_pruned": ("tab:olive", "--"), "improved_astar": ("tab:blue", "-"),
    "dwa": ("tab:orange", "-"), "dwa_baseline": ("tab:brown", "-"), "dwa_path_terms": ("tab:pink", "-"),
    "dwa_dynamic_term": ("tab:cyan", "-"), "soa_dwa": ("tab:red", "-"),
    "fusion_keynode": ("tab:purple", "-"), "fusion_bspline": ("tab:green", "-"),
    "astar_pruned_plus": ("darkolivegreen", ":"), "improved_astar_plus": ("navy", "--"),
    "soa_dwa_plus": ("darkred", "--"),
}
_FALLBACK_COLORS = ("black", "tab:purple", "tab:brown", "tab:olive", "tab:cyan", "tab:pink")
GLOBAL_LABEL = {"astar": "A*", "astar_pruned": "pruned A*", "improved_astar": "improved A*"}

BOX_METRICS = ["path_length_m", "total_turning_angle_deg", "turning_points", "nonsmooth_turning_points",
               "planning_time_s", "travel_time_s"]
METRIC_LABELS = {
    "path_length_m": "path length (m)", "total_turning_angle_deg": "total turning angle (deg)",
    "turning_points": "turning points", "nonsmooth_turning_points": "non-smooth turning points",
    "planning_time_s": "planning time (s)", "travel_time_s": "travel time (s)",
    "path_points": "path points", "min_clearance_m": "min clearance (m)",
}
KNOWN_OBSTACLE = "#4a4a4a"
UNKNOWN_FACE, UNKNOWN_EDGE = "#f4a6a6", "#b22222"
UNMAPPED = "#c8c8c8"  # unknown in the map file (ROS -1), as ROS's map_saver greys them
PEDESTRIAN = "#1a9641"
DPI = 110


def save_figure(fig, path) -> Path:
    """Lay `fig` out and write it to `path` (its folder made first)."""
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


_FONT = {"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "xtick.labelsize": 9,
         "ytick.labelsize": 9, "legend.fontsize": 8.5, "figure.titlesize": 12}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _style(alg: str, index: int = 0) -> tuple[str, str]:
    return ALG_STYLE.get(alg, (_FALLBACK_COLORS[index % len(_FALLBACK_COLORS)], "-"))


def safe_name(text: str) -> str:
    """A file-name stem for any scenario name: letters, digits, '.', '_' and '-' only."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "-", str(text)).strip(".-")[:80]
    return stem or "scenario"


def _unique_stems(names) -> dict[str, str]:
    """Scenario name -> file stem; two names that clean up to one stem get a short hash each."""
    stems: dict[str, str] = {}
    used: set[str] = set()
    for name in names:
        stem = safe_name(name)
        if stem in used:
            stem = f"{stem}-{hashlib.sha1(str(name).encode()).hexdigest()[:6]}"
        used.add(stem)
        stems[name] = stem
    return stems


# --------------------------------------------------------------------------------------------- map


def draw_map(ax, occupancy: np.ndarray, resolution: float = 1.0, unknown_cells: np.ndarray | None = None,
             origin=(0.0, 0.0), unmapped: np.ndarray | None = None) -> None:
    """Known obstacles dark grey, unknown obstacle cells hatched red, the cells a map file leaves
    unknown (``unmapped``, a ROS map's -1 cells) light grey; cell (x, y) centred at origin + (x, y) * r."""
    from matplotlib.colors import ListedColormap

    h, w = occupancy.shape
    half = resolution / 2
    ox, oy = (float(v) for v in np.asarray(origin, dtype=float).ravel()[:2])
    extent = (ox - half, ox + (w - 1) * resolution + half, oy - half, oy + (h - 1) * resolution + half)
    occ = np.asarray(occupancy) > 0.5
    if unmapped is not None and np.any(np.asarray(unmapped) > 0.5):
        index = np.where(np.asarray(unmapped) > 0.5, 2, occ.astype(np.int8))
        ax.imshow(index, origin="lower", cmap=ListedColormap(["white", KNOWN_OBSTACLE, UNMAPPED]), vmin=0, vmax=2,
                  extent=extent, interpolation="nearest", zorder=0)
    else:
        ax.imshow(occ, origin="lower", cmap=ListedColormap(["white", KNOWN_OBSTACLE]),
                  vmin=0, vmax=1, extent=extent, interpolation="nearest", zorder=0)
    if unknown_cells is not None and len(unknown_cells):
        from matplotlib.collections import PatchCollection
        from matplotlib.patches import Rectangle

        rects = [Rectangle((ox + x * resolution - half, oy + y * resolution - half), resolution, resolution)
                 for x, y in np.asarray(unknown_cells)]
        ax.add_collection(PatchCollection(rects, facecolor=UNKNOWN_FACE, edgecolor=UNKNOWN_EDGE, hatch="////",
                                          lw=0.6, zorder=1))
    ax.set_aspect("equal")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    # faint cell grid every 5 cells, so positions can be read off (large maps, and maps placed
    # elsewhere than cell (0, 0) at (0, 0): matplotlib's round-number ticks)
    step = 5 * resolution if max(h, w) > 12 else resolution
    if max(h, w) * resolution / step <= 30 and (ox, oy) == (0.0, 0.0):
        ax.set_xticks(ox + np.arange(0, w * resolution, step))
        ax.set_yticks(oy + np.arange(0, h * resolution, step))
    ax.grid(True, color="#b0b0b0", lw=0.4, alpha=0.5, zorder=0.5)
    ax.set_axisbelow(False)


def _same_points(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.allclose(a, b, atol=1e-9)


def _group_point_sets(items: list[tuple[str, np.ndarray]]) -> list[tuple[list[str], np.ndarray]]:
    """Merge identical point sets: [(owner, points)] -> [([owners], points)], first-seen order."""
    groups: list[tuple[list[str], np.ndarray]] = []
    for owner, pts in items:
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        if not len(pts):
            continue
        for owners, existing in groups:
            if _same_points(existing, pts):
                owners.append(owner)
                break
        else:
            groups.append(([owner], pts))
    return groups


MARKER_LIMIT = 60  # most point markers of one set a figure draws; more would bury the path


def _sparse(pts: np.ndarray, limit: int = MARKER_LIMIT) -> tuple[np.ndarray, str]:
    """At most `limit` of the points, evenly by index (the first and the last always), and a note
    for the legend saying so when some were left out."""
    pts = np.asarray(pts).reshape(-1, 2)
    if len(pts) <= limit:
        return pts, ""
    keep = np.unique(np.round(np.linspace(0, len(pts) - 1, limit)).astype(int))
    return pts[keep], f"; {len(keep)} of {len(pts)} drawn"


def _fmt(value, fmt: str) -> str | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return None if not np.isfinite(v) else format(v, fmt)


def _wrap(text: str, width: int = 40) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width, subsequent_indent="  ", break_on_hyphens=False)) or text


def _row_label(alg: str, row: dict | None, closed_loop: bool) -> str:
    if not row:
        return alg
    parts = []
    if closed_loop:
        parts.append(str(row.get("outcome", "")) or ("reached" if row.get("success") else "failed"))
    elif not row.get("success"):
        parts.append(str(row.get("outcome", "failed")))
    length = _fmt(row.get("path_length_m"), ".1f")
    if length is not None:
        parts.append(f"{length} m")
    if closed_loop:
        travel = _fmt(row.get("travel_time_s"), ".1f")
        if travel is not None:
            parts.append(f"{travel} s")
    else:
        turns = _fmt(row.get("turning_points"), ".0f")
        if turns is not None:
            parts.append(f"{turns} turns")
    return f"{alg}: " + ", ".join(parts) if parts else alg


def trajectory_figure(path: str | Path, occupancy: np.ndarray, by_algorithm: dict[str, dict], title: str,
                      world: dict | None = None, resolution: float = 1.0, start=None, goal=None,
                      rows: dict[str, dict] | None = None, robot_radius: float = 0.3,
                      closest_within_m: float = 5.0, specs: dict | None = None) -> Path:
    """One map with every algorithm's global path, key points, control points and driven trajectory.

    by_algorithm: {algorithm: artifact fields} (global-only: path, key_points, control_points;
    closed-loop: trajectory, times and optionally path, waypoints, pedestrians). rows: the
    trials.csv row of each algorithm, for the legend (outcome, length, time or turns).
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    plt = _pyplot()
    rows = rows or {}
    world = world or {}
    closed = {a: art for a, art in by_algorithm.items() if "trajectory" in art and len(art["trajectory"])}
    global_only = {a: art for a, art in by_algorithm.items() if a not in closed and "trajectory" not in art
                   and "path" in art}
    colors = {a: _style(a, i)[0] for i, a in enumerate(by_algorithm)}

    with plt.rc_context(_FONT):
        fig, ax = plt.subplots(figsize=(10.4, 7.2))
        try:
            unknown = world.get("unknown_cells")
            unmapped = world.get("unmapped")
            draw_map(ax, occupancy, resolution, unknown, origin=world.get("origin", (0.0, 0.0)), unmapped=unmapped)
            handles: list = [Patch(facecolor=KNOWN_OBSTACLE, label="known obstacle")]
            if unmapped is not None and np.any(np.asarray(unmapped) > 0.5):
                planned = "occupied" if np.all(np.asarray(occupancy)[np.asarray(unmapped) > 0.5] > 0.5) else "free"
                handles.append(Patch(facecolor=UNMAPPED, label=f"unknown in the map (planned as {planned})"))
            if unknown is not None and len(unknown):
                handles.append(Patch(facecolor=UNKNOWN_FACE, edgecolor=UNKNOWN_EDGE, hatch="////",
                                     label="unknown obstacle"))

            # global-only planners: their path is the result (solid when alone, dotted under driven runs)
            for alg, art in global_only.items():
                p = np.asarray(art["path"]).reshape(-1, 2)
                if not len(p):
                    continue
                style = ":" if closed else _style(alg)[1]
                lw = 1.6 if closed else (2.2 if alg == "improved_astar" else 1.6)
                (line,) = ax.plot(p[:, 0], p[:, 1], style, color=colors[alg], lw=lw, zorder=3,
                                  label=_row_label(alg, rows.get(alg), False) + (" (global only)" if closed else ""))
                if alg == "astar" and not closed and len(p) <= 4 * MARKER_LIMIT:  # cell dots, on short paths only
                    ax.plot(p[:, 0], p[:, 1], ".", color=colors[alg], ms=3, zorder=3)
                handles.append(line)

            # the global paths that guide closed-loop algorithms (dotted, one line per distinct path)
            ALGORITHMS = _algorithm_specs(specs)

            guide = _group_point_sets([(a, art["path"]) for a, art in closed.items() if "path" in art])
            for owners, p in guide:
                method = ALGORITHMS[owners[0]].global_method if owners[0] in ALGORITHMS else None
                color = _style(method)[0] if method else "black"
                (line,) = ax.plot(p[:, 0], p[:, 1], ":", color=color, lw=1.8, zorder=3,
                                  label=_wrap(f"{GLOBAL_LABEL.get(method, 'global')} path (guides {', '.join(owners)})"))
                handles.append(line)

            # key points (open circles) and control points (crosses)
            keys = [(a, art["key_points"]) for a, art in global_only.items()
                    if a != "astar" and "key_points" in art]
            keys += [(a, art["waypoints"]) for a, art in closed.items() if "waypoints" in art]
            for owners, pts in _group_point_sets(keys):
                spec = ALGORITHMS.get(owners[0])
                kind = "key points" if spec is None or spec.guidance in (None, "key_points") else "waypoints"
                if owners[0] in closed and spec is not None and spec.global_method:
                    color = _style(spec.global_method)[0]  # the colour of the global path they come from
                else:
                    color = colors[owners[0]] if len(owners) == 1 else "black"
                drawn, note = _sparse(pts)
                (h,) = ax.plot(drawn[:, 0], drawn[:, 1], "o", ms=7, mfc="white", mec=color, mew=1.6, ls="none",
                               zorder=5, label=_wrap(f"{kind} ({', '.join(owners)}{note})"))
                handles.append(h)
            ctrl = [(a, art["control_points"]) for a, art in by_algorithm.items() if "control_points" in art]
            for owners, pts in _group_point_sets(ctrl):
                drawn, note = _sparse(pts)
                (h,) = ax.plot(drawn[:, 0], drawn[:, 1], "x", ms=7, mew=1.6, color=colors[owners[0]], ls="none",
                               zorder=6, label=_wrap(f"B-spline control points ({', '.join(owners)}{note})"))
                handles.append(h)

            # pedestrians: walking segments, tracks and the pedestrian at each robot's closest approach
            segments = np.asarray(world.get("pedestrian_segments", np.zeros((0, 5)))).reshape(-1, 5)
            tracks = [art["pedestrians"] for art in closed.values() if "pedestrians" in art]
            if len(segments) or tracks:
                for ax0, ay0, bx, by, _ in segments:
                    ax.annotate("", xy=(bx, by), xytext=(ax0, ay0), zorder=4,
                                arrowprops=dict(arrowstyle="<|-|>", color=PEDESTRIAN, lw=1.8, alpha=0.85, mutation_scale=14,
                                                shrinkA=0, shrinkB=0))
                handles.append(Line2D([], [], color=PEDESTRIAN, lw=2.0, marker=">", ms=6,
                                      label="pedestrian walking segment"))
                if tracks:
                    longest = max(tracks, key=len)
                    ax.plot(longest[:, :, 0].ravel(), longest[:, :, 1].ravel(), ".", color=PEDESTRIAN, ms=4,
                            alpha=0.3, zorder=4.5)
                    handles.append(Line2D([], [], color=PEDESTRIAN, marker=".", ls="none", alpha=0.5, ms=6,
                                          label="pedestrian track"))
                drew_disc = False
                for alg, art in closed.items():
                    peds = art.get("pedestrians")
                    if peds is None or not len(peds):
                        continue
                    robot = np.asarray(art["trajectory"])[::5, :2][: len(peds)]
                    peds = peds[: len(robot)]
                    for k in range(peds.shape[1]):
                        d = np.hypot(*(peds[:, k] - robot).T)
                        i = int(np.argmin(d))
                        if d[i] > closest_within_m:
                            continue
                        radius = float(segments[k, 4]) if k < len(segments) else 0.3
                        ax.add_patch(Circle(peds[i, k], radius, facecolor=PEDESTRIAN, alpha=0.8,
                                            edgecolor=colors[alg], lw=2.0, zorder=11))
                        ax.add_patch(Circle(robot[i], robot_radius, facecolor="none", edgecolor=colors[alg],
                                            lw=1.4, ls="--", zorder=11))
                        ax.plot(*np.vstack([robot[i], peds[i, k]]).T, "-", color=colors[alg], lw=0.8, zorder=11)
                        drew_disc = True
                if drew_disc:
                    handles.append(Line2D([], [], marker="o", ms=9, ls="none", mfc=PEDESTRIAN, alpha=0.7,
                                          mec="black", label="pedestrian at closest approach\n(dashed: robot then)"))

            # driven trajectories
            for i, (alg, art) in enumerate(closed.items()):
                traj = np.asarray(art["trajectory"])
                row = rows.get(alg, {})
                lw = max(1.4, 3.4 - 0.7 * i) if len(closed) > 1 else 2.2  # the first drawn widest: overlaps show
                (line,) = ax.plot(traj[:, 0], traj[:, 1], "-", color=colors[alg], lw=lw, zorder=8,
                                  label=_row_label(alg, row, True), solid_capstyle="round")
                handles.append(line)
                if row and not row.get("success"):
                    ax.plot(traj[-1, 0], traj[-1, 1], "X", color=colors[alg], mec="black", ms=11, zorder=9)
            if closed and any(rows.get(a) and not rows[a].get("success") for a in closed):
                handles.append(Line2D([], [], marker="X", ls="none", color="white", mec="black", ms=9,
                                      label="where a failed run stopped"))

            if start is not None:
                (h,) = ax.plot(*start, "s", color="black", ms=10, zorder=12, ls="none", label="start", clip_on=False)
                handles.append(h)
            if goal is not None:
                (h,) = ax.plot(*goal, "*", color="gold", mec="black", mew=1.0, ms=19, zorder=12, ls="none",
                               label="goal", clip_on=False)
                handles.append(h)
            ax.set_title(title)
            ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                      framealpha=0.95)
            fig.tight_layout()
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(path, dpi=DPI, bbox_inches="tight")
        finally:
            plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------- box plots


def _success_mask(series):
    import pandas as pd

    if series.dtype == bool:
        return series
    return series.astype(str).str.strip().str.lower().isin(("true", "1", "1.0", "yes")) \
        if not pd.api.types.is_numeric_dtype(series) else series.fillna(0).astype(float) > 0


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
                    bp = ax.boxplot([data[i] for i in filled], positions=pos[filled], widths=0.55, patch_artist=True,
                                    showfliers=False, medianprops=dict(color="black", lw=1.6),
                                    whiskerprops=dict(lw=1.1), capprops=dict(lw=1.1))
                    for patch, i in zip(bp["boxes"], filled):
                        patch.set_facecolor(_style(algs[i], i)[0])
                        patch.set_alpha(0.45)
                    for i in filled:
                        jitter = rng.uniform(-0.12, 0.12, len(data[i]))
                        ax.plot(pos[i] + jitter, data[i], "o", ms=3.5, color=_style(algs[i], i)[0], mec="black",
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
            fig.suptitle(f"{title}\n{success_line}")
            path = save_figure(fig, path)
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


def _robot_radius(results_dir: Path) -> float:
    try:
        cfg = json.loads((results_dir / "manifest.json").read_text()).get("config", {})
        return float(cfg.get("robot", {}).get("radius_m", 0.3))
    except (OSError, ValueError, AttributeError, TypeError):
        return 0.3


def _manifest_specs(results_dir: Path) -> dict:
    """The algorithms a run's manifest records (a config's own definitions among them), by name."""
    from types import SimpleNamespace

    try:
        listed = json.loads((results_dir / "manifest.json").read_text()).get("config", {}).get("algorithm_specs", [])
        return {d["name"]: SimpleNamespace(global_method=d.get("global_method"), guidance=d.get("guidance"))
                for d in listed if isinstance(d, dict) and isinstance(d.get("name"), str)}
    except (OSError, ValueError, AttributeError, TypeError, KeyError):
        return {}


def _algorithm_specs(specs: dict | None) -> dict:
    """The built-in algorithms with `specs` (a run's own) over them: name -> object with
    global_method and guidance."""
    from soadwa_cli.experiments.registry import ALGORITHMS

    return {**dict(ALGORITHMS), **(specs or {})}


def _first(values):
    return values.iloc[0] if len(values) else ""


def plot_results(results_dir: str | Path, out_dir: str | Path | None = None, trials: int = 1) -> list[Path]:
    """Draw the figures of a results folder into `<results>/figures/` (or `out_dir`).

    Per scenario: one trajectory figure for each of the first `trials` trials kept in
    trajectories.npz (skipped when that file is missing) and one box-plot figure. Returns the
    PNG paths written, sorted.
    """
    from soadwa_cli.analysis.trajectories import load_artifacts

    results_dir = Path(results_dir)
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 0:
        raise InputError(f"--trials: must be a whole number >= 0, got {trials!r}")
    table = _read_trials(results_dir)
    out = Path(out_dir) if out_dir is not None else results_dir / "figures"
    table["scenario"] = table["scenario"].astype(str)
    scenarios = list(dict.fromkeys(table["scenario"]))
    algorithms = list(dict.fromkeys(table["algorithm"].astype(str)))
    stems = _unique_stems(scenarios)
    written: list[Path] = []

    npz = results_dir / "trajectories.npz"
    if trials > 0 and npz.is_file():
        try:
            artifacts = load_artifacts(npz)
        except Exception as exc:
            raise InputError(f"cannot read the trajectories: {exc}", source=str(npz)) from None
        radius = _robot_radius(results_dir)
        for scen in scenarios:
            kept = sorted(t for s, t in artifacts if s == scen)[:trials]
            for trial in kept:
                by_alg = dict(artifacts[(scen, trial)])
                world = by_alg.pop("_world", {})
                if "occupancy" not in world:
                    continue
                order = [a for a in algorithms if a in by_alg] + [a for a in by_alg if a not in algorithms]
                by_alg = {a: by_alg[a] for a in order}
                sel = table[(table["scenario"] == scen) & (table["trial"] == trial)]
                rows = {str(r["algorithm"]): {**r, "success": bool(_success_mask(sel["success"]).loc[i])}
                        for i, r in sel.iterrows()}
                kind, mp = _first(sel.get("scenario_kind", [])), _first(sel.get("map", []))
                seed = _first(sel.get("seed", []))
                head = f"{scen}, trial {trial}" + (f" (seed {seed})" if seed != "" else "")
                sub = ", ".join(str(v) for v in (kind, f"map {mp}" if mp != "" else "") if v != "")
                res = float(np.asarray(world.get("resolution", [1.0])).ravel()[0])
                written.append(trajectory_figure(
                    out / f"traj_{stems[scen]}_trial{trial}.png", world["occupancy"], by_alg,
                    head + (f"\n{sub}" if sub else ""), world=world, resolution=res,
                    start=world.get("start"), goal=world.get("goal"), rows=rows, robot_radius=radius,
                    specs=_manifest_specs(results_dir)))

    for scen in scenarios:
        g = table[table["scenario"] == scen]
        kind = _first(g["scenario_kind"]) if "scenario_kind" in g else ""
        maps = list(dict.fromkeys(g["map"].astype(str))) if "map" in g else []
        mp = maps[0] if len(maps) == 1 else (f"{len(maps)} random maps" if maps else "")
        sub = ", ".join(str(v) for v in (kind, f"map {mp}" if len(maps) == 1 else mp) if v != "")
        written.append(box_figure(out / f"box_{stems[scen]}.png", g, f"{scen}" + (f" ({sub})" if sub else ""),
                                  algorithms=[a for a in algorithms if a in set(g["algorithm"].astype(str))]))
    written += crowd_density_figures(results_dir, table, out)
    return sorted(written)


def _manifest_scenarios(results_dir: Path) -> list:
    try:
        scenarios = json.loads((results_dir / "manifest.json").read_text()).get("config", {}).get("scenarios", [])
        return scenarios if isinstance(scenarios, list) else []
    except (OSError, ValueError, AttributeError, TypeError):
        return []


def crowd_density_figures(results_dir: Path, table, out: Path) -> list[Path]:
    """``crowd_density_<map>.png`` per map of a crowd design (read from the run's manifest, see
    :func:`soadwa_cli.analysis.crowd_tables.crowd_design`); none for any other run."""
    from soadwa_cli.analysis.crowd_tables import crowd_density_table, crowd_design, is_density_design

    design = crowd_design(_manifest_scenarios(results_dir))
    if not is_density_design(design):
        return []
    rates = crowd_density_table(table, design)
    if rates.empty:
        return []
    stems = _unique_stems(list(dict.fromkeys(rates["map"])))
    return [crowd_density_figure(out / f"crowd_density_{stems[mp]}.png", g, f"map {mp}")
            for mp, g in rates.groupby("map", sort=False)]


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
                        axes[row, col].errorbar(x, y, yerr=np.clip(err, 0, None), color=color, ls=style, marker="o",
                                                ms=4, lw=1.5, capsize=3, label=alg if row == 0 else None)
                    axes[1, col].plot(x, g["fault_rate"].to_numpy(float), color=color, ls="none", marker="o", ms=7,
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


# ------------------------------------------------------------------------------------- single runs


def plan_figure(path: str | Path, grid, plan, algorithm: str, start, goal, metrics: dict | None = None,
                robot_radius: float = 0.3) -> Path:
    """``soadwa plan --plot``: the map (unknown cells too), the path, its key points and control
    points, start, goal and the outcome. `plan` is a GlobalPlan; `start` and `goal` are cells."""
    art = {"path": plan.path, "key_points": plan.key_points, "control_points": plan.control_points}
    row = {"success": plan.found, "outcome": plan.status, **(metrics or {})}
    world = {"origin": grid.origin}
    if grid.unmapped is not None:
        world["unmapped"] = grid.unmapped
    title = f"{algorithm} on {grid.name}: {plan.status}"
    if plan.found and metrics:
        title += f", {metrics['path_length_m']:.2f} m, {metrics['turning_points']} turning points"
    title += f"\n{grid.width} x {grid.height} cells of {grid.resolution:g} m, robot radius {robot_radius:g} m"
    return _checked_figure(path, lambda p: trajectory_figure(
        p, grid.occupancy, {algorithm: art}, title, world=world, resolution=grid.resolution,
        start=grid.cell_to_world(start), goal=grid.cell_to_world(goal), rows={algorithm: row},
        robot_radius=robot_radius))


def episode_figure(path: str | Path, artifacts: dict, row: dict, algorithm: str, title: str,
                   robot_radius: float = 0.3) -> Path:
    """``soadwa simulate --plot``: the map (unknown cells and unknown obstacles too), the global
    path and its waypoints, the driven trajectory, the pedestrians, start, goal and the outcome.
    `artifacts` are run_trial's kept artifacts (the algorithm's and ``_world``)."""
    world = dict(artifacts.get("_world", {}))
    art = artifacts.get(algorithm, {})
    outcome = str(row.get("outcome", ""))
    head = f"{title}: {outcome}" + (f" ({row['failure_reason']})" if row.get("failure_reason") and
                                    row["failure_reason"] != outcome else "")
    occupancy = np.asarray(world["occupancy"])
    res = float(np.asarray(world.get("resolution", [1.0])).ravel()[0])
    head += f"\n{occupancy.shape[1]} x {occupancy.shape[0]} cells of {res:g} m, robot radius {robot_radius:g} m"
    return _checked_figure(path, lambda p: trajectory_figure(
        p, occupancy, {algorithm: art} if art else {}, head, world=world, resolution=res,
        start=world.get("start"), goal=world.get("goal"), rows={algorithm: row}, robot_radius=robot_radius))


def _checked_figure(path: str | Path, draw) -> Path:
    """Draw into `path` (a .png whose folder exists), as one line of InputError on failure; the
    file is written to a temporary name and renamed."""
    import os
    import tempfile

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InputError(f"--plot: expected a .png file name, got {path}")
    if not path.parent.is_dir():
        raise InputError(f"--plot: the folder {path.parent} does not exist")
    if path.is_dir():
        raise InputError(f"--plot: {path} is a folder")
    if path.exists() or path.is_symlink():  # replace a figure, never another kind of file
        try:
            with open(path, "rb") as fh:
                is_png = fh.read(8) == b"\x89PNG\r\n\x1a\n"
        except OSError:
            is_png = False
        if not is_png or path.is_symlink():
            raise InputError(f"--plot: {path} exists and is not a PNG image; not replacing it")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        draw(Path(tmp))
        from soadwa_cli.fileio import current_umask

        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError(f"--plot: cannot write {path} ({exc.strerror or exc})") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
