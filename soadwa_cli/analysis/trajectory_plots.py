"""Trajectory figures (matplotlib, PNG): the map, the global paths, key and control points, the
driven trajectories and the pedestrians, of one scenario and trial.

:func:`trajectory_figure` draws the ``traj_<scenario>_trial<k>.png`` figures of
:func:`~soadwa_cli.analysis.plots.plot_results` from the arrays it is given;
:func:`plan_figure` (``soadwa plan --plot``) and :func:`episode_figure` (``soadwa simulate
--plot``) draw one planned path or one episode with it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from soadwa_cli.analysis.plot_style import _FONT, _guide_style, _marker, _pyplot, _style, write_png
from soadwa_cli.errors import InputError

GLOBAL_LABEL = {"astar": "A*", "astar_pruned": "pruned A*", "improved_astar": "improved A*"}
KNOWN_OBSTACLE = "#4a4a4a"
UNKNOWN_FACE, UNKNOWN_EDGE = "#f4a6a6", "#b22222"
UNMAPPED = "#c8c8c8"  # unknown in the map file (ROS -1), as ROS's map_saver greys them
PEDESTRIAN = "#1a9641"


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


# the fields of a trials.csv row that a trajectory figure reads (its legend, and the failure marks)
LEGEND_FIELDS = ("outcome", "success", "path_length_m", "travel_time_s", "turning_points")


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
                # one owner: its own colour and its method's line; shared: its global method's colour
                color = colors[owners[0]] if len(owners) == 1 else (_style(method)[0] if method else "black")
                (line,) = ax.plot(p[:, 0], p[:, 1], _guide_style(owners[0]), color=color, lw=1.8, zorder=3,
                                  label=_wrap(f"{GLOBAL_LABEL.get(method, 'global')} path (guides {', '.join(owners)})"))
                handles.append(line)

            # key points (open circles) and control points (crosses)
            keys = [(a, art["key_points"]) for a, art in global_only.items()
                    if a != "astar" and "key_points" in art]
            keys += [(a, art["waypoints"]) for a, art in closed.items() if "waypoints" in art]
            for owners, pts in _group_point_sets(keys):
                spec = ALGORITHMS.get(owners[0])
                kind = "key points" if spec is None or spec.guidance in (None, "key_points") else "waypoints"
                if len(owners) == 1:
                    color = colors[owners[0]]  # its algorithm's colour and marker
                elif owners[0] in closed and spec is not None and spec.global_method:
                    color = _style(spec.global_method)[0]  # the colour of the global path they come from
                else:
                    color = "black"
                drawn, note = _sparse(pts)
                marker = _marker(owners[0], list(by_algorithm).index(owners[0])) if len(owners) == 1 else "o"
                (h,) = ax.plot(drawn[:, 0], drawn[:, 1], marker, ms=7, mfc="white", mec=color, mew=1.6, ls="none",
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
                (line,) = ax.plot(traj[:, 0], traj[:, 1], _style(alg, i)[1], color=colors[alg], lw=lw, zorder=8,
                                  marker=_marker(alg, i), ms=6, mfc="white", mec=colors[alg],
                                  markevery=max(1, len(traj) // 12), label=_row_label(alg, row, True),
                                  solid_capstyle="round")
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
            # one layout pass: the saved box is the drawn artists' (the legend outside the axes
            # included), so tight_layout's measuring pass before it would only cost time
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            write_png(fig, path, bbox_inches="tight")
        finally:
            plt.close(fig)
    return path


def _algorithm_specs(specs: dict | None) -> dict:
    """The built-in algorithms with `specs` (a run's own) over them: name -> object with
    global_method and guidance."""
    from soadwa_cli.experiments.registry import ALGORITHMS

    return {**dict(ALGORITHMS), **(specs or {})}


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
