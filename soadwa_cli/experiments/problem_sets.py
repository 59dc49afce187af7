"""MovingAI problem sets (``.scen``): a scenario's start/goal pairs, one per trial.

A ``.scen`` file (N. Sturtevant, "Benchmarks for Grid-Based Pathfinding", IEEE TCIAIG 2012) is a
``version 1`` line, then one problem a line, tab-separated::

    bucket  map  width  height  start_x  start_y  goal_x  goal_y  optimal_length

with MovingAI coordinates (x, row from the top) and the optimal 8-connected length in cells
(diagonal sqrt 2, no corner cutting). The problem list ends at the first blank line; what follows
(the benchmark files end with a citation block) is ignored.

A scenario with ``scen: {file, buckets, limit}`` selects the problems of the listed buckets (all
by default), in file order, then keeps the first ``limit``. Trial i of the scenario is problem i
of that selection, so the config's ``trials`` must not exceed its size. The seed streams are
unchanged: each trial still draws its perturbations from its own stream. Every trial's row has
its start and goal cells; a problem set adds ``optimal_length_m`` (optimal x resolution),
``scen_line`` (the problem's line in the file) and ``length_ratio`` (path length over the
optimal length, for trials that found a path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError, short
from soadwa_cli.grids.formats.common import decode_text, read_file_bytes
from soadwa_cli.grids.formats.movingai import movingai_cell
from soadwa_cli.grids.grid import GridMap

SCEN_SUFFIXES = (".scen",)
MAX_SCEN_BYTES = 64 << 20
VERSIONS = ("1", "1.0")


@dataclass(frozen=True)
class Problem:
    """One line of a .scen file."""

    line: int  # 1-based line number in the file
    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]  # MovingAI (x, row from the top)
    goal: tuple[int, int]
    optimal: float  # cells (8-connected, diagonal sqrt 2)


def read_scen(path: str | Path) -> list[Problem]:
    """Every problem of a ``.scen`` file (see the module docstring), else InputError naming the line."""
    path = Path(path)
    text = decode_text(read_file_bytes(path, "scenario (.scen) file", MAX_SCEN_BYTES), path)
    lines = text.splitlines()
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        raise InputError("the .scen file is empty", source=str(path))
    head = lines[first].split()
    if len(head) != 2 or head[0] != "version" or head[1] not in VERSIONS:
        raise InputError(f"line {first + 1}: expected 'version 1', got {short(lines[first], 30)}", source=str(path))
    problems = []
    for number, line in enumerate(lines[first + 1:], start=first + 2):
        if not line.strip():
            break  # the problem list ends here (a citation block may follow)
        problems.append(_parse_line(line, number, path))
    if not problems:
        raise InputError("the .scen file has no problems after its 'version' line", source=str(path))
    return problems


def _parse_line(line: str, number: int, path: Path) -> Problem:
    fields = line.rstrip("\r\n").split("\t") if "\t" in line else line.split()
    fields = [f.strip() for f in fields]
    if len(fields) != 9:
        raise InputError(f"line {number}: expected 9 fields (bucket, map, width, height, start x, start y, goal x, "
                         f"goal y, optimal length), got {len(fields)}: {short(line, 40)}", source=str(path))
    names = ("bucket", "map", "width", "height", "start x", "start y", "goal x", "goal y")
    ints = []
    for i in (0, 2, 3, 4, 5, 6, 7):
        try:
            value = int(fields[i])
        except ValueError:
            raise InputError(f"line {number}: {names[i]} must be a whole number, got {short(fields[i])}",
                             source=str(path)) from None
        if value < 0 or value > 10**9:
            raise InputError(f"line {number}: {names[i]} must be in [0, 1e9], got {value}", source=str(path))
        ints.append(value)
    try:
        optimal = float(fields[8])
    except ValueError:
        optimal = math.nan
    if not (math.isfinite(optimal) and optimal >= 0):
        raise InputError(f"line {number}: the optimal length must be a finite number >= 0, got {short(fields[8])}",
                         source=str(path))
    bucket, width, height, sx, sy, gx, gy = ints
    return Problem(number, bucket, fields[1], width, height, (sx, sy), (gx, gy), optimal)


def select_problems(problems: list[Problem], buckets: list[int] | None, limit: int | None) -> list[Problem]:
    """The problems of `buckets` (all when None), in file order, then the first `limit`."""
    chosen = [p for p in problems if buckets is None or p.bucket in set(buckets)]
    return chosen if limit is None else chosen[:limit]


def scen_file_path(cfg, spec) -> Path:
    """The .scen file of `spec`: relative to the config's folder, else a bundled file under maps/."""
    from soadwa_cli.experiments.resources import resolve_path

    given = Path(spec.file)
    if not given.is_absolute():
        local = Path(cfg.base_dir) / given
        if local.exists():
            return local
    return resolve_path(given, "maps", SCEN_SUFFIXES)


def problem_set(cfg, sc) -> list[Problem]:
    """The selected problems of scenario `sc` (InputError naming the scenario's key if unreadable)."""
    path = scen_file_path(cfg, sc.scen)
    if not path.is_file():
        raise InputError(f"scenario '{sc.name}', key 'scen.file': file '{sc.scen.file}' not found", source=cfg.source)
    problems = read_scen(path)
    chosen = select_problems(problems, sc.scen.buckets, sc.scen.limit)
    if not chosen:
        raise InputError(f"scenario '{sc.name}', key 'scen': no problem of {path} is selected (buckets "
                         f"{sc.scen.buckets}, limit {sc.scen.limit})", source=cfg.source)
    return chosen


def check_trial_count(cfg, sc, where: str, trials: int | None = None, problems: list[Problem] | None = None) -> None:
    """Refuse more trials than the scenario's problem set has problems."""
    trials = cfg.trials if trials is None else trials
    problems = problem_set(cfg, sc) if problems is None else problems
    if trials > len(problems):
        raise InputError(f"{where}.scen: {trials} trials, but the selection of {sc.scen.file} has only "
                         f"{len(problems)} problems (trial i is problem i: lower 'trials' or select more)",
                         source=cfg.source)


def problem_cells(grid: GridMap, problem: Problem) -> tuple[tuple[int, int], tuple[int, int]]:
    """Start and goal of `problem` as our cells (x, y up)."""
    return movingai_cell(grid, *problem.start), movingai_cell(grid, *problem.goal)


def validate_problem_set(cfg, sc, grid: GridMap, truth: GridMap, where: str) -> None:
    """Every problem that runs (the first `trials` of the selection) fits the map, has free and
    distinct start and goal cells, and joins them for the robot on the true map."""
    from scipy import ndimage

    problems = problem_set(cfg, sc)
    check_trial_count(cfg, sc, where, problems=problems)
    path = scen_file_path(cfg, sc.scen)
    labels = None
    for p in problems[:cfg.trials]:
        at = f"{where}.scen: problem at line {p.line} of {path}"
        if (p.width, p.height) != (grid.width, grid.height):
            raise InputError(f"{at} is for a {p.width} x {p.height} map, but the map is {grid.width} x {grid.height}",
                             source=cfg.source)
        for label, (x, row) in (("start", p.start), ("goal", p.goal)):
            if not (0 <= x < grid.width and 0 <= row < grid.height):
                raise InputError(f"{at}: {label} ({x}, {row}) is outside the map", source=cfg.source)
        start, goal = problem_cells(grid, p)
        for label, cell in (("start", start), ("goal", goal)):
            if not truth.is_free(cell):
                raise InputError(f"{at}: the {label} cell {cell} (MovingAI {p.start if label == 'start' else p.goal}) "
                                 "is inside an obstacle", source=cfg.source)
        if start == goal:
            raise InputError(f"{at}: start and goal are the same cell {start}; there is nothing to plan",
                             source=cfg.source)
        if labels is None:
            blocked = truth.inflated(cfg.robot.radius_m)
            labels, _ = ndimage.label(~blocked)  # 4-connected, as grid.reachable
        a, b = labels[start[1], start[0]], labels[goal[1], goal[0]]
        if a == 0 or b == 0 or a != b:
            raise InputError(f"{at}: the goal cell {goal} is unreachable from the start cell {start} for a robot of "
                             f"radius {cfg.robot.radius_m} m", source=cfg.source)


def trial_problem(cfg, sc, grid: GridMap, trial: int, seq: np.random.SeedSequence | None = None):
    """(`sc` with trial `trial`'s start and goal, the row fields of its problem); `sc` itself and
    no fields when the scenario has neither a problem set nor missions. Missions are drawn from
    the trial's seed sequence `seq` (:mod:`soadwa_cli.experiments.missions`)."""
    if sc.missions is not None:
        from soadwa_cli.experiments.missions import trial_mission

        if seq is None:
            raise ValueError("a mission scenario's trial needs its seed sequence")
        return trial_mission(cfg, sc, grid, trial, seq)
    if sc.scen is None:
        return sc, {}
    problems = problem_set(cfg, sc)
    if trial >= len(problems):
        raise InputError(f"scenario '{sc.name}': trial {trial}, but the selection of {sc.scen.file} has only "
                         f"{len(problems)} problems", source=cfg.source)
    p = problems[trial]
    start, goal = problem_cells(grid, p)
    return replace(sc, start=start, goal=goal), {"optimal_length_m": p.optimal * grid.resolution,
                                                 "scen_line": p.line}


def endpoint_fields(sc) -> dict:
    """The start and goal cells of a trial's row."""
    return {"start_x": int(sc.start[0]), "start_y": int(sc.start[1]),
            "goal_x": int(sc.goal[0]), "goal_y": int(sc.goal[1])}


def with_length_ratio(row: dict) -> dict:
    """`row` with ``length_ratio`` = path_length_m / optimal_length_m when it has both (NaN for a
    failed trial); unchanged without an optimal length."""
    optimal = row.get("optimal_length_m")
    if optimal is None:
        return row
    length = row.get("path_length_m")
    ok = bool(row.get("success")) and length is not None and np.isfinite(length) and optimal > 0
    return {**row, "length_ratio": float(length) / optimal if ok else math.nan}
