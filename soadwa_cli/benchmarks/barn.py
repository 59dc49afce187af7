"""The BARN benchmark: protocol constants, world lists, BARN's clock and its score.

Source: the MIT-licensed ``Daffan/the-barn-challenge`` repository (its commit is in
``maps/barn/SOURCE``): ``run.py`` (protocol and score), ``jackal_helper/worlds/BARN/world_N.world``
(the worlds), ``path_files/path_N.npy`` (the A* paths) and ``jackal_helper/configs/params/*.yaml``
(the Jackal's footprint and the DWA baseline's limits). The worlds come from the generator of
Perille, Truong, Xiao and Stone, "Benchmarking Metric Ground Navigation" (IEEE SSRR 2020).

The layout of the worlds (the field, the start area, the margins, the map's origin) is
:mod:`soadwa_cli.grids.barn_layout`, beside the reader of the bundled worlds; its names are
imported here too.

Protocol (``run.py``): the robot starts at :data:`START` facing +y (yaw 1.57) and must come within
:data:`GOAL_RADIUS_M` of :data:`GOAL` (the start + (0, 10)). BARN's clock starts the first time the
robot is :data:`CLOCK_START_M` from the nominal start; a collision or :data:`TIME_LIMIT_S` on that
clock ends the run. Score (``run.py``, "navigation metric")::

    score = 1[success] * OT / clip(T, 2 OT, 8 OT),   OT = L / 2

with T the clock's time and L the world's A* path length in metres (:func:`path_length_m`,
computed as run.py computes it). The 2022-2023 challenge clipped at 4 OT (``barn_score_4ot``).
The local test split is worlds 0, 6, ..., 294 (``test.sh``), 10 runs each.
"""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.grids.barn_layout import (  # noqa: F401 (the layout, read here as barn.NAME too)
    CYLINDER_RADIUS, FIELD_COLS, FIELD_ROW0, FIELD_ROWS, FIELD_X0, LATTICE_Y0, MAP_HEIGHT, MAP_WIDTH, MARGIN_COLS,
    N_WORLDS, ORIGIN, RESOLUTION, START_AREA_ROWS, TOP_ROW, field_cell_to_map, start_area_walls)

START = (-2.25, 3.0)  # run.py INIT_POSITION for worlds 0..299
START_YAW_DEG = 90.0  # run.py's 1.57 rad, rounded as intended: facing the field (+y)
GOAL = (START[0] + 0.0, START[1] + 10.0)  # run.py GOAL_POSITION is relative to the start
GOAL_RADIUS_M = 1.0
TIME_LIMIT_S = 100.0
CLOCK_START_M = 0.1

# run.py's path_coord_to_gazebo_coord (used for L only): x = px * 0.15 - 4.575, y = py * 0.15 + 5.075.
# It sits one cell left of and 0.1 m below the lattice the cylinders are on (see the guide); L is
# computed with it all the same, so that the scores are BARN's.
_PATH_X_SHIFT = -CYLINDER_RADIUS - FIELD_COLS * 2 * CYLINDER_RADIUS
_PATH_Y_SHIFT = CYLINDER_RADIUS + 5.0

# The Jackal (costmap_common_params.yaml: footprint [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165],
# [0.21, -0.165]], footprint_padding 0.1) and the DWA baseline's limits (base_local_planner_params.yaml).
FOOTPRINT_HALF = (0.21, 0.165)
CIRCUMSCRIBED_RADIUS_M = math.hypot(*FOOTPRINT_HALF)  # 0.2671 m
INSCRIBED_RADIUS_M = min(FOOTPRINT_HALF)
DWA_LIMITS = {"max_vel_x": 0.5, "min_vel_x": 0.1, "max_vel_theta": 1.57, "min_in_place_vel_theta": 0.314,
              "acc_lim_x": 10.0, "acc_lim_theta": 20.0, "sim_time": 2.0, "controller_frequency": 20.0}

WORLD_SETS = {"test": tuple(range(0, N_WORLDS, 6)), "all": tuple(range(N_WORLDS))}

COLUMNS = ["barn_world", "barn_run", "barn_path_length_m", "barn_time_s", "barn_success", "barn_collision",
           "barn_timeout", "barn_score", "barn_score_4ot"]


def point_cell(point: tuple[float, float]) -> tuple[int, int]:
    """The map cell holding Gazebo point `point` (a point on a cell edge goes to the upper cell,
    as GridMap.world_to_cell; the 1e-9 keeps -2.25 from landing either side by rounding)."""
    return tuple(int(math.floor((p - o) / RESOLUTION + 0.5 + 1e-9)) for p, o in zip(point, ORIGIN))


START_CELL = point_cell(START)
GOAL_CELL = point_cell(GOAL)


def path_length_m(path_cells: np.ndarray) -> float:
    """L as run.py computes it: the A* path's cells (px, py) through its coordinate conversion,
    with the start before and the goal after, as a polyline length in metres."""
    p = np.asarray(path_cells, dtype=float).reshape(-1, 2)
    pts = np.column_stack([p[:, 0] * 2 * CYLINDER_RADIUS + _PATH_X_SHIFT, p[:, 1] * 2 * CYLINDER_RADIUS + _PATH_Y_SHIFT])
    pts = np.vstack([START, pts, GOAL])
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def score(success: bool, time_s: float, length_m: float, low: float = 2.0) -> float:
    """1[success] * OT / clip(T, low OT, 8 OT) with OT = L / 2: ``low`` = 2 is today's run.py
    (commit bf5a226), ``low`` = 4 its 2022-2023 version (commits aa448aa to d1aaf01: "clip(actual_time,
    4 * optimal_time, 8 * optimal_time)"), the variant behind the README's published 0.1693."""
    if not success:
        return 0.0
    ot = length_m / 2.0
    return float(ot / np.clip(time_s, low * ot, 8.0 * ot))


def barn_clock(poses: np.ndarray, times: np.ndarray) -> float | None:
    """The time at which BARN's clock starts: the first pose at least CLOCK_START_M from the
    nominal start (run.py waits while the distance is below 0.1 m); None if never."""
    d = np.hypot(poses[:, 0] - START[0], poses[:, 1] - START[1])
    moved = np.nonzero(d >= CLOCK_START_M)[0]
    return None if len(moved) == 0 else float(times[moved[0]])


def judge(outcome: str, poses: np.ndarray | None, times: np.ndarray | None) -> tuple[float, bool, bool, bool]:
    """(T, success, collision, timeout) of one run as run.py would log it, from soadwa's outcome
    and trajectory. The episode ends at the goal (within GOAL_RADIUS_M of GOAL), at a collision,
    stuck, or at its time limit; BARN's loop ends at the goal, a collision or 100 s on its clock:

    * reached or collision before the clock shows 100 s: that, with T = end - clock start;
    * everything else is BARN's timeout with T = 100 s: an episode that ran out of time, one that
      ended later than 100 s on the clock, a robot that never moved 0.1 m (run.py would wait for
      ever), a missing global path, and ``stuck`` (soadwa stops a robot that made no progress for
      simulation.stuck_time_s; BARN would let it sit until its 100 s ran out).
    """
    if poses is None or times is None or len(times) == 0:
        return TIME_LIMIT_S, False, False, True
    t0 = barn_clock(poses, times)
    if t0 is None:
        return TIME_LIMIT_S, False, False, True
    elapsed = float(times[-1]) - t0
    if elapsed < TIME_LIMIT_S and outcome in ("reached", "collision"):
        return elapsed, outcome == "reached", outcome == "collision", False
    return TIME_LIMIT_S, False, False, True


def trial_columns(world: int, run: int, length_m: float, outcome: str, poses, times) -> dict:
    """The BARN columns of one trial's row (see COLUMNS)."""
    t, success, collision, timeout = judge(outcome, poses, times)
    return {"barn_world": int(world), "barn_run": int(run), "barn_path_length_m": float(length_m),
            "barn_time_s": float(t), "barn_success": bool(success), "barn_collision": bool(collision),
            "barn_timeout": bool(timeout), "barn_score": score(success, t, length_m, 2.0),
            "barn_score_4ot": score(success, t, length_m, 4.0)}


def world_list(worlds, source: str | None = None, key: str = "barn.worlds") -> list[int]:
    """`worlds` as a list: ``test`` (0, 6, ..., 294), ``all`` (0..299) or a list of indices."""
    from soadwa_cli.errors import InputError, short

    if isinstance(worlds, str):
        if worlds not in WORLD_SETS:
            raise InputError(f"key '{key}': expected test, all or a list of world numbers 0..{N_WORLDS - 1}, "
                             f"got {short(worlds)}", source=source)
        return list(WORLD_SETS[worlds])
    if not isinstance(worlds, list) or not worlds:
        raise InputError(f"key '{key}': expected test, all or a non-empty list of world numbers, got "
                         f"{short(worlds)}", source=source)
    out = []
    for i, w in enumerate(worlds):
        if isinstance(w, bool) or not isinstance(w, int) or not 0 <= w < N_WORLDS:
            raise InputError(f"key '{key}[{i}]': expected a world number 0..{N_WORLDS - 1}, got {short(w)}",
                             source=source)
        if w in out:
            raise InputError(f"key '{key}[{i}]': world {w} is listed twice", source=source)
        out.append(w)
    return out


def barn_columns(sc, trial: int, outcome: str, artifact: dict) -> dict:
    """The BARN columns of a row of scenario `sc` (none outside BARN scenarios): world, run (the
    trial), L from the bundled archive, and BARN's judgement of the trajectory in `artifact`."""
    if getattr(sc, "barn", None) is None:
        return {}
    from soadwa_cli.grids.formats.barn import barn_path_length

    world = sc.barn.world
    return trial_columns(world, trial, barn_path_length(world), outcome, artifact.get("trajectory"),
                         artifact.get("times"))
