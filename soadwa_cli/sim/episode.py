"""Closed-loop episodes: sense, plan, drive, check, until reached / collision / timeout / stuck.

Every control period dt:

1. the sensor reveals unknown cells and reports pedestrians in range (the planner never sees
   anything else); the static distance field is rebuilt only when a cell was revealed;
2. the guidance picks the local goal; the DWA picks (v, omega) (timed as local planning time);
3. the robot drives one step of the unicycle model, and the move is checked against the TRUE
   world: the swept segment against every true obstacle square (exact, see geometry.py) and the
   robot against every pedestrian (exact minimum distance of the two linear motions over the
   step). Touching anything ends the episode as a collision.

The pedestrians move by the world's model (:mod:`soadwa_cli.sim.crowds`: linear walks, social
force or ORCA), advanced once a step from their states and the robot's at the step's start.

"Stuck" means the geodesic distance to the goal (on the known map) has not dropped by
``stuck_progress_m`` within ``stuck_time_s``.

Two implementations of the loop give the same episodes (tested): the numpy reference
(:func:`_run_episode_reference`) and the compiled loop (:func:`_run_episode_compiled`, kernels in
:mod:`soadwa_cli.sim.episode_kernel`: sensing, waypoint guidance and everything after the DWA
decision in one call a step), used whenever :func:`soadwa_cli.accel.loop_compiled` allows it.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from soadwa_cli import accel
from soadwa_cli.accel import use_compiled
from soadwa_cli.grids.geometry import short_segment_clearance
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning.critics import CRITICS, weighted_terms
from soadwa_cli.local_planning.dwa import DWAPlanner, Obstacles
from soadwa_cli.local_planning.guidance import WaypointGuidance
from soadwa_cli.robot import RobotState, step
from soadwa_cli.sim.crowds import make_crowd_model
from soadwa_cli.sim.world import CellIndex, Sensor, World, WorldView


class Outcome(str, Enum):
    REACHED = "reached"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    STUCK = "stuck"


@dataclass(frozen=True)
class SimulationConfig:
    sensor_range_m: float = field(default=5.0, metadata={"min": 0.1})
    goal_tolerance_m: float = field(default=0.3, metadata={"min": 0.01})
    switch_radius_m: float = field(default=1.0, metadata={"min": 0.01})
    max_time_s: float = field(default=240.0, metadata={"min": 1.0})
    stuck_time_s: float = field(default=20.0, metadata={"min": 1.0})
    stuck_progress_m: float = field(default=0.5, metadata={"min": 0.0})
    field_subdivision: int = field(default=20, metadata={"min": 2, "max": 100})


@dataclass
class Episode:
    outcome: Outcome
    reason: str
    poses: np.ndarray  # (N, 3) x, y, theta; N = steps + 1
    velocities: np.ndarray  # (N, 2) v, omega commanded for the step that starts at each pose
    times: np.ndarray  # (N,)
    clearance: np.ndarray  # (N,) gap between the robot disc and the nearest true obstacle/pedestrian
    local_time_s: float  # CPU time of the local planner (time.thread_time)
    braking_steps: int
    candidates_scored: int = 0  # admissible (v, omega) pairs scored over the episode: a work count
    va_excluded_speed: int = 0  # clear rollouts dropped by Va's speed part, summed over the steps
    va_excluded_yaw: int = 0  # ... by its yaw-rate part
    failure: dict = field(default_factory=dict)  # the FAILURE_COLUMNS (see explain_failure)
    # the pedestrians' true positions and velocities (N, P, 2) at each pose's time (P = 0: none)
    crowd_positions: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 2)))
    crowd_velocities: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 2)))

    @property
    def steps(self) -> int:
        return len(self.poses) - 1

    @property
    def travel_time_s(self) -> float:
        return float(self.times[-1])

    @property
    def min_clearance_m(self) -> float:
        return float(self.clearance.min())


def geodesic_to_goal(grid: GridMap, goal_cell: tuple[int, int]) -> np.ndarray:
    """Shortest 8-connected distance (m) from every cell to the goal on `grid` (inf if cut off).

    Diagonal steps cost sqrt(2) and need both orthogonal neighbours free (no corner cutting).
    A grid Dijkstra kernel (the reference under ``SOADWA_REFERENCE=1``) gives bit-identical distances without storing the graph (the sparse graph of the
    reference takes about 200 bytes a cell at its peak: 0.8 GB at 2000 x 2000).
    """
    h, w = grid.occupancy.shape
    if use_compiled(h * w):
        free = np.ascontiguousarray(~grid.occupancy).ravel()
        from soadwa_cli.sim.geodesic_kernel import grid_dijkstra

        dist = grid_dijkstra(free, w, h, goal_cell[1] * w + goal_cell[0])
        return dist.reshape(h, w) * grid.resolution
    return geodesic_to_goal_scipy(grid, goal_cell)


def geodesic_to_goal_scipy(grid: GridMap, goal_cell: tuple[int, int]) -> np.ndarray:
    """:func:`geodesic_to_goal` by scipy's Dijkstra on the sparse grid graph (the reference)."""
    free = ~grid.occupancy
    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        x0, x1 = max(0, -dx), w - max(0, dx)
        a = (slice(0, h - dy), slice(x0, x1))
        b = (slice(dy, h), slice(x0 + dx, x1 + dx))
        ok = free[a] & free[b]
        if dy and dx:
            ok &= free[(slice(dy, h), slice(x0, x1))] & free[(slice(0, h - dy), slice(x0 + dx, x1 + dx))]
        rows.append(idx[a][ok])
        cols.append(idx[b][ok])
        vals.append(np.full(int(ok.sum()), np.hypot(dx, dy)))
    from scipy.sparse import csr_matrix  # here: the reference path only, and slow to import
    from scipy.sparse.csgraph import dijkstra

    graph = csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w))
    dist = dijkstra(graph, directed=False, indices=goal_cell[1] * w + goal_cell[0])
    return dist.reshape(h, w) * grid.resolution


def _pedestrian_gap(p0, p1, q0, q1, radius_sum):
    """Smallest distance minus radius_sum between two points moving linearly p0->p1 and q0->q1."""
    d0 = p0 - q0
    dd = (p1 - p0) - (q1 - q0)
    denom = (dd ** 2).sum(axis=-1)
    tau = np.clip(np.where(denom > 1e-15, -(d0 * dd).sum(axis=-1) / np.maximum(denom, 1e-15), 0.0), 0.0, 1.0)
    closest = d0 + tau[..., None] * dd
    return np.hypot(closest[..., 0], closest[..., 1]) - radius_sum


@dataclass(frozen=True)
class WorldFields:
    """The distance fields of a world that every episode in it starts from (built once a trial)."""

    truth: DistanceField  # coarse, of the true obstacles: only screens moves for the exact test
    known: DistanceField  # the planner's resolution, of the known map

    @classmethod
    def build(cls, world: World, sim: SimulationConfig) -> "WorldFields":
        truth = world.truth
        return cls(DistanceField(truth, truth.occupancy, max(2, sim.field_subdivision // 2)),
                   DistanceField(world.known, world.known.occupancy, sim.field_subdivision))


def run_episode(world: World, start: RobotState, goal: np.ndarray, guidance, planner: DWAPlanner,
                sim: SimulationConfig, geodesic: np.ndarray | None = None,
                fields: WorldFields | None = None) -> Episode:
    """Drive from `start` to `goal` under `planner` and `guidance`; a pure function of its inputs.

    With the loop kernels (:func:`soadwa_cli.accel.loop_compiled`) and a true-obstacle field held
    in one table (every map whose coarse field has at most ``DENSE_MAX_SUBCELLS`` sub-cells), the
    loop runs :func:`_run_episode_compiled`: the same episode, with everything but the DWA step
    in the kernels of :mod:`soadwa_cli.sim.episode_kernel`.
    """
    fields = fields if fields is not None else WorldFields.build(world, sim)
    goal = np.asarray(goal, float)
    if geodesic is None:
        geodesic = geodesic_to_goal(world.known, world.known.world_to_cell(goal))
    if accel.loop_compiled() and _dense_table(fields.truth) is not None:
        return _run_episode_compiled(world, start, goal, guidance, planner, sim, geodesic, fields)
    return _run_episode_reference(world, start, goal, guidance, planner, sim, geodesic, fields)


def _run_episode_reference(world: World, start: RobotState, goal: np.ndarray, guidance, planner: DWAPlanner,
                           sim: SimulationConfig, geodesic: np.ndarray, fields: WorldFields) -> Episode:
    """The loop of :func:`run_episode` in numpy (the reference of the compiled loop)."""
    robot = planner.robot
    dt = planner.config.dt
    radius = robot.radius_m
    truth = world.truth
    truth_field = fields.truth
    field_err = 2 * truth_field.h  # the look-up's error bound, with room to spare
    sensor = Sensor(sim.sensor_range_m)
    view = WorldView(world.known)

    local_time = 0.0
    t0 = time.thread_time()
    static_field = fields.known.copy()  # what the planner knows; lowered as the sensor reveals cells
    static_field.add_cells(sensor.sense(world, view, start.x, start.y))
    local_time += time.thread_time() - t0

    state = start
    t = 0.0
    poses, vels, times, clear = [[state.x, state.y, state.theta]], [], [0.0], []
    braking = 0
    scored = excluded_speed = excluded_yaw = 0
    recent, brakes, hit_index = deque(maxlen=DIAGNOSED_STEPS), [], None  # for explain_failure
    best_progress, best_time = np.inf, 0.0
    outcome, reason = Outcome.TIMEOUT, f"no arrival within {sim.max_time_s:g} s"
    max_steps = int(np.ceil(sim.max_time_s / dt))

    # Pedestrian states at the current time, computed once a step: the sensor reads them at t,
    # and the collision check of the step that ends at t reads them too.
    model = make_crowd_model(world, dt)
    peds_now, peds_vel = model.states_at_start()
    ped_radius = model.radius
    crowd = len(peds_now) > 0
    ped_reach = ped_radius + radius
    track_pos, track_vel = [peds_now], [peds_vel]
    gap0 = truth_field.at(state.x, state.y) - radius
    if crowd:
        gap0 = min(gap0, float((np.hypot(*(peds_now - [state.x, state.y]).T) - ped_radius - radius).min()))
    clear.append(gap0)
    origin_x, origin_y = world.known.origin
    res = world.known.resolution
    last_row, last_col = geodesic.shape[0] - 1, geodesic.shape[1] - 1
    p0 = np.array([state.x, state.y])
    for k in range(1, max_steps + 1):
        t_plan = time.thread_time()
        revealed = sensor.sense(world, view, state.x, state.y)
        if len(revealed):
            static_field.add_cells(revealed)
        pos, vel, rad = sensor.in_range(peds_now, peds_vel, ped_radius, state.x, state.y) if crowd else (
            peds_now, peds_now, ped_radius)
        seg_start, local_goal = guidance.update(p0, static_field, radius)
        obstacles = Obstacles(static_field, pos, vel, rad)
        decision = planner.plan(state, obstacles, local_goal, seg_start)
        local_time += time.thread_time() - t_plan
        recent.append(StepInputs(state, obstacles, local_goal, seg_start, decision, len(revealed) > 0))
        brakes.append(bool(decision.braking))
        braking += decision.braking
        scored += decision.admissible
        excluded_speed += decision.va_excluded_speed
        excluded_yaw += decision.va_excluded_yaw

        new = step(state, decision.v, decision.omega, dt)
        vels.append([decision.v, decision.omega])
        t_new = k * dt  # not a running sum: no drift over thousands of steps
        # --- check the move against the true world
        p1 = np.array([new.x, new.y])
        static_gap = truth_field.at(new.x, new.y) - radius
        if static_gap < field_err + decision.v * dt:  # near something: exact test of the swept segment
            # The look-up is within 1.21 h of the exact clearance at p1, so the segment's exact
            # clearance is below radius + field_err + v dt + 1.21 h: squares farther than `reach`
            # cannot be the nearest, and leaving them out changes no value.
            reach = radius + field_err + 2 * truth_field.h + decision.v * dt
            static_gap = short_segment_clearance(truth, p0, p1, reach) - radius
        gap = static_gap
        hit = "static obstacle" if static_gap < 0 else None
        hit_index = -1 if hit is not None else None
        if crowd:
            peds_next, peds_vel = model.advance(k, *_robot_motion(state), radius)  # at t_new = k dt
            track_pos.append(peds_next)
            track_vel.append(peds_vel)
            ped_gaps = _pedestrian_gap(p0[None], p1[None], model.sweep_start(peds_now, peds_next), peds_next,
                                       ped_reach)
            peds_now = peds_next
            nearest = int(np.argmin(ped_gaps))
            gap = min(gap, float(ped_gaps[nearest]))
            if hit is None and ped_gaps[nearest] < 0:
                hit, hit_index = f"pedestrian {nearest}", nearest
        p0 = p1
        state, t = new, t_new
        poses.append([state.x, state.y, state.theta])
        times.append(t)
        clear.append(gap)
        if hit is not None:
            outcome, reason = Outcome.COLLISION, f"collision with {hit} at ({state.x:.2f}, {state.y:.2f}), t = {t:.1f} s"
            break
        if np.hypot(state.x - goal[0], state.y - goal[1]) <= sim.goal_tolerance_m:
            outcome, reason = Outcome.REACHED, ""
            break
        cx = math.floor((state.x - origin_x) / res + 0.5)  # GridMap.world_to_cell
        cy = math.floor((state.y - origin_y) / res + 0.5)
        progress = geodesic[min(max(cy, 0), last_row), min(max(cx, 0), last_col)]
        if progress < best_progress - sim.stuck_progress_m:
            best_progress, best_time = progress, t
        elif t - best_time > sim.stuck_time_s:
            outcome, reason = Outcome.STUCK, f"no progress for {sim.stuck_time_s:g} s near ({state.x:.2f}, {state.y:.2f})"
            break
    vels.append([state.v, state.omega])
    poses, vels = np.array(poses), np.array(vels)
    track = _track(track_pos, track_vel, len(poses), crowd)
    failure = explain_failure(world, planner, sim, outcome, hit_index, poses, vels, list(recent), brakes,
                              static_field, track, model.reactive)
    return Episode(outcome, reason, poses, vels, np.array(times), np.array(clear),
                   local_time, braking, scored, excluded_speed, excluded_yaw, failure, *track)


def _dense_table(field: DistanceField) -> np.ndarray | None:
    """The field's whole table when it is held as one (not in tiles), else None."""
    return None if field.tiled else field.table


def _start_gap(truth_field: DistanceField, peds_now: np.ndarray, ped_radius: np.ndarray, x: float, y: float,
               radius: float) -> float:
    """The clearance at the start pose (as the reference loop computes it)."""
    gap0 = truth_field.at(x, y) - radius
    if len(peds_now):
        gap0 = min(gap0, float((np.hypot(*(peds_now - [x, y]).T) - ped_radius - radius).min()))
    return gap0


def _run_episode_compiled(world: World, start: RobotState, goal: np.ndarray, guidance, planner: DWAPlanner,
                          sim: SimulationConfig, geodesic: np.ndarray, fields: WorldFields) -> Episode:
    """:func:`_run_episode_reference` with the sensing, the waypoint guidance and everything after
    the DWA decision in kernels (:mod:`soadwa_cli.sim.episode_kernel`); ``planner.plan`` is still
    called from here once a step. The same trajectory, counters, outcome and reason (tested);
    local planning time covers the same work (sensing, guidance and the DWA step).

    The episode's arrays are allocated ahead (grown by doubling) and written row by row by the
    kernels, which get everything they need as arrays prepared here: a step makes no numpy call.
    """
    from soadwa_cli.sim import episode_kernel as ek

    dt = planner.config.dt
    radius = planner.robot.radius_m
    truth, known = world.truth, world.known
    truth_field = fields.truth
    range_m = float(sim.sensor_range_m)
    # the unknown cells, for the sensing kernel
    view = WorldView(known)
    revealed = view.revealed
    index = world.unknown_cells
    unseen = world.unknown_count  # unknown cells not revealed yet
    test_all = len(index) <= CellIndex.BLOCK
    cells_xs, cells_ys = index.xs.astype(np.int64), index.ys.astype(np.int64)
    starts = np.asarray(index.starts, dtype=np.int64)
    blocks_x, width, height = index.blocks_x, known.width, known.height
    ox, oy = (float(v) for v in known.origin)
    res = float(known.resolution)

    local_time = 0.0
    t0 = time.thread_time()
    static_field = fields.known.copy()  # what the planner knows; lowered as the sensor reveals cells
    if unseen:
        cells = ek.reveal(start.x, start.y, cells_xs, cells_ys, starts, blocks_x, CellIndex.BLOCK, test_all, width,
                          height, ox, oy, res, range_m, revealed)
        if len(cells):
            unseen -= len(cells)
            static_field.add_cells(cells)
    local_time += time.thread_time() - t0

    model = make_crowd_model(world, dt)
    peds_now, peds_vel = model.states_at_start()
    crowd = len(peds_now) > 0
    ped_radius = np.ascontiguousarray(model.radius, dtype=float)
    ped_reach = ped_radius + radius
    ped_gaps = np.empty(len(ped_radius))
    track_pos, track_vel = [peds_now], [peds_vel]
    max_steps = int(np.ceil(sim.max_time_s / dt))
    size = min(max_steps + 1, 4096)  # rows; doubled when an episode runs longer (max_time_s has no bound)
    poses, vels, times, clear = np.empty((size, 3)), np.empty((size, 2)), np.empty(size), np.empty(size)
    poses[0] = start.x, start.y, start.theta
    times[0] = 0.0
    clear[0] = _start_gap(truth_field, peds_now, ped_radius, start.x, start.y, radius)
    par = np.empty(ek.N_PAR)
    par[[ek.DT, ek.RADIUS, ek.FIELD_ERR, ek.TRUTH_H, ek.TX0, ek.TY0, ek.TINV_H, ek.T_RES, ek.T_OX, ek.T_OY,
         ek.GOAL_X, ek.GOAL_Y, ek.GOAL_TOL, ek.G_OX, ek.G_OY, ek.G_RES, ek.STUCK_PROGRESS, ek.STUCK_TIME]] = (
        dt, radius, 2 * truth_field.h, truth_field.h, truth_field.x0, truth_field.y0, truth_field.inv_h,
        truth.resolution, truth.origin[0], truth.origin[1], goal[0], goal[1], sim.goal_tolerance_m,
        ox, oy, res, sim.stuck_progress_m, sim.stuck_time_s)
    st = np.array([start.x, start.y, start.theta, np.inf, 0.0])
    truth_table = _dense_table(truth_field)
    truth_occ = np.ascontiguousarray(truth.occupancy).ravel()
    t_width, t_height = truth.width, truth.height
    bounds = np.array(truth.bounds, dtype=float)
    geodesic = np.ascontiguousarray(geodesic, dtype=float)
    # WaypointGuidance in its kernel when the planner's field is one table (the kernel reads it)
    compiled_guidance = type(guidance) is WaypointGuidance and _dense_table(static_field) is not None
    if compiled_guidance:
        points = np.ascontiguousarray(guidance.points, dtype=float)
        switch_radius = guidance.switch_radius
        field_flat = static_field.flat  # lowered in place by add_cells
        rows, cols = static_field.shape
        x0_32, y0_32, inv_h32 = (float(np.float32(v)) for v in (static_field.x0, static_field.y0,
                                                                static_field.inv_h))

    state = start
    braking = scored = excluded_speed = excluded_yaw = 0
    outcome, reason = Outcome.TIMEOUT, f"no arrival within {sim.max_time_s:g} s"
    pos, vel, rad = peds_now, peds_now, ped_radius  # no pedestrians: what the reference passes
    recent, brakes, hit_index = deque(maxlen=DIAGNOSED_STEPS), [], None  # for explain_failure
    k = 0
    for k in range(1, max_steps + 1):
        t_plan = time.thread_time()
        x, y = state.x, state.y
        any_revealed = False
        if unseen:
            cells = ek.reveal(x, y, cells_xs, cells_ys, starts, blocks_x, CellIndex.BLOCK, test_all, width, height,
                              ox, oy, res, range_m, revealed)
            any_revealed = len(cells) > 0
            if len(cells):
                unseen -= len(cells)
                static_field.add_cells(cells)
        if crowd:
            pos, vel, rad = ek.in_range(peds_now, peds_vel, ped_radius, x, y, range_m)
        if compiled_guidance:
            i = guidance.index = ek.waypoint_index(points, guidance.index, x, y, switch_radius, True, field_flat,
                                                   rows, cols, x0_32, y0_32, inv_h32, radius)
            seg_start, local_goal = guidance.points[i - 1], guidance.points[i]
        else:
            seg_start, local_goal = guidance.update(np.array([x, y]), static_field, radius)
        obstacles = Obstacles(static_field, pos, vel, rad)
        decision = planner.plan(state, obstacles, local_goal, seg_start)
        local_time += time.thread_time() - t_plan
        recent.append(StepInputs(state, obstacles, local_goal, seg_start, decision, any_revealed))
        brakes.append(bool(decision.braking))
        braking += decision.braking
        scored += decision.admissible
        excluded_speed += decision.va_excluded_speed
        excluded_yaw += decision.va_excluded_yaw
        if crowd:
            peds_next, peds_vel = model.advance(k, *_robot_motion(state), radius)  # at t_new = k dt
            track_pos.append(peds_next)
            track_vel.append(peds_vel)
            sweep_from = model.sweep_start(peds_now, peds_next)
        else:
            peds_next = sweep_from = peds_now
        if k >= size:
            size = min(2 * size, max_steps + 1)
            poses, vels, times, clear = (np.concatenate([a, np.empty((size - len(a),) + a.shape[1:])])
                                         for a in (poses, vels, times, clear))
        status, hit = ek.advance(k, float(decision.v), float(decision.omega), par, st, truth_table, truth_occ,
                                 t_width, t_height, bounds, sweep_from, peds_next, ped_reach, ped_gaps, geodesic,
                                 poses, vels, times, clear)
        peds_now = peds_next
        state = RobotState(float(st[0]), float(st[1]), float(st[2]), decision.v, decision.omega)
        if status == ek.CONTINUE:
            continue
        t = float(times[k])
        if status == ek.COLLISION:
            what = "static obstacle" if hit == ek.STATIC_HIT else f"pedestrian {hit}"
            hit_index = -1 if hit == ek.STATIC_HIT else int(hit)
            outcome, reason = Outcome.COLLISION, f"collision with {what} at ({state.x:.2f}, {state.y:.2f}), t = {t:.1f} s"
        elif status == ek.REACHED:
            outcome, reason = Outcome.REACHED, ""
        else:
            outcome, reason = Outcome.STUCK, f"no progress for {sim.stuck_time_s:g} s near ({state.x:.2f}, {state.y:.2f})"
        break
    vels[k] = state.v, state.omega
    n = k + 1
    poses, vels = poses[:n].copy(), vels[:n].copy()
    track = _track(track_pos, track_vel, n, crowd)
    failure = explain_failure(world, planner, sim, outcome, hit_index, poses, vels, list(recent), brakes,
                              static_field, track, model.reactive)
    return Episode(outcome, reason, poses, vels, times[:n].copy(), clear[:n].copy(),
                   local_time, braking, scored, excluded_speed, excluded_yaw, failure, *track)


def _robot_motion(state: RobotState) -> tuple[tuple[float, float], tuple[float, float]]:
    """The robot's position and velocity vector at a pose (what reactive pedestrians see)."""
    return (state.x, state.y), (state.v * math.cos(state.theta), state.v * math.sin(state.theta))


def _track(positions: list, velocities: list, n: int, crowd: bool) -> tuple[np.ndarray, np.ndarray]:
    """The recorded pedestrian states as (n, P, 2) arrays, one row per pose."""
    if not crowd:
        return np.empty((n, 0, 2)), np.empty((n, 0, 2))
    return np.stack(positions[:n]), np.stack(velocities[:n])


# ----------------------------------------------------------------------------- failure explanations

DIAGNOSED_STEPS = 10  # the last decisions whose DWA terms are re-examined (1 s at dt = 0.1 s)
MOVING_SPEED = 0.05  # m/s: above this the robot counts as moving at contact
FAILURE_COLUMNS = ("collision_with", "robot_moving_at_contact", "robot_speed_at_contact_mps", "braking_at_contact",
                   "pedestrian_speed_mps", "pedestrian_heading_rel_deg", "pedestrian_bearing_deg",
                   "pedestrian_walking_for_s", "pedestrian_began", "failure_x", "failure_y", "local_goal_x",
                   "local_goal_y", "local_goal_clearance_m", "dominant_term", "moving_candidates", "braking_share",
                   "mean_speed_mps", "final_speed_mps", "turned_deg", "failure_detail")
FINAL_WINDOW_S = 2.0  # final_speed_mps: the mean commanded speed over the episode's last seconds


@dataclass(frozen=True)
class StepInputs:
    """What the local planner was given at one control step, and what it decided (kept for the
    last :data:`DIAGNOSED_STEPS` steps, for :func:`explain_failure`)."""

    state: RobotState
    obstacles: Obstacles
    local_goal: np.ndarray
    segment_start: np.ndarray
    decision: object  # Decision
    revealed: bool  # cells were revealed at this step (the known field changed before the decision)


def _wrap_deg(angle: float) -> float:
    """An angle in radians as degrees in (-180, 180]."""
    deg = math.degrees(math.atan2(math.sin(angle), math.cos(angle)))
    return 180.0 if deg == -180.0 else deg


def term_contributions(planner: DWAPlanner, inputs: StepInputs) -> tuple[dict[str, np.ndarray], np.ndarray] | None:
    """The weighted normalised score w_t * norm(s_t) of every term for every candidate of one step
    (the terms of :func:`soadwa_cli.local_planning.critics.score`, recomputed by the reference
    :meth:`DWAPlanner.candidates`), and the admissible mask; None when nothing was admissible."""
    cands, admissible = planner.candidates(inputs.state, inputs.obstacles, inputs.local_goal, inputs.segment_start)
    if not admissible.any():
        return None
    terms = weighted_terms(cands, planner.weights, admissible, planner.config.normalization)
    zeros = np.zeros(admissible.shape)  # a term that adds nothing still has its (zero) entry
    out = {name: terms.get(name, zeros) for name, w in planner.weights.items() if w != 0}
    out["_heading_raw"] = np.asarray(CRITICS["heading"](cands))
    return out, admissible


def dominant_term(planner: DWAPlanner, inputs: StepInputs) -> str:
    """Which DWA term steered one decision away from the local goal.

    The chosen candidate c (largest G) is compared with the goal-directed one g: the admissible
    candidate whose end heading points most directly at the local goal (largest raw heading score
    pi - |angle|; among equals, the largest G). The dominant term is the one with the largest
    w_t norm(s_t)(c) - w_t norm(s_t)(g), the term that made the planner prefer c. "braking": no
    candidate was admissible; "goal-directed": c is g (the planner drove at the local goal).
    """
    if inputs.decision.braking:
        return "braking"
    found = term_contributions(planner, inputs)
    if found is None:
        return "braking"
    contrib, admissible = found
    heading_raw = contrib.pop("_heading_raw")
    total = sum(contrib.values(), np.zeros(admissible.shape))
    total = np.where(admissible, total, -np.inf)
    c = int(np.argmax(total))
    best_heading = np.where(admissible, heading_raw, -np.inf)
    ties = best_heading >= best_heading.max() - 1e-12
    g = int(np.argmax(np.where(ties, total, -np.inf)))
    if c == g or not contrib:
        return "goal-directed"
    diff = {name: float(v.flat[c] - v.flat[g]) for name, v in contrib.items()}
    return max(diff, key=diff.get)


def explain_failure(world: World, planner, sim: SimulationConfig, outcome: Outcome, hit: int | None,
                    poses: np.ndarray, vels: np.ndarray, recent: list[StepInputs], brakes: list[bool],
                    known_field: DistanceField, track: tuple[np.ndarray, np.ndarray] | None = None,
                    reactive: bool = False) -> dict:
    """The :data:`FAILURE_COLUMNS` of a failed episode (all empty for a reached one), computed
    from the episode's arrays and its last steps alike by both loops.

    * collision: what was hit (``pedestrian i``, or ``static cell (cx, cy)``: the true occupied
      cell whose square is nearest the contact point, ``map edge`` when none is within reach),
      the commanded speed of the contact step (moving: above :data:`MOVING_SPEED`), whether that
      step was braking; for a pedestrian its speed at contact, its walking direction relative
      to the robot's heading (0: same way, 180: head-on) and where it was seen from the robot
      (bearing relative to the heading: 0 ahead, +-180 behind), all from the recorded track
      (`track`: the episode's crowd positions and velocities per pose), and how long it had been
      walking its current way (since it set off or last turned round at a segment end; 0:
      standing; after a walk done once, since it stopped; None, began ``reactive``, for the reactive
      models, whose walks have no such plan);
    * stuck / timeout: the position, the local goal and its clearance on the known map (below the
      robot radius the waypoint is blocked), over the last ``stuck_time_s`` the share of braking
      steps, the mean commanded speed and the total turn |d theta| (0 and 0: it stood still), the
      mean commanded speed over the last :data:`FINAL_WINDOW_S` (a robot that drove up to where it
      stopped has a mean speed above it), the most frequent :func:`dominant_term` of the last decisions, and how many admissible
      candidates of the last decision move (v > 0; 0: only turns on the spot were left; None:
      nothing was admissible).
    """
    row = dict.fromkeys(FAILURE_COLUMNS, None)
    row["collision_with"] = row["failure_detail"] = row["dominant_term"] = row["pedestrian_began"] = ""
    if outcome is Outcome.REACHED:
        return row
    dt = planner.config.dt
    x, y, theta = (float(v) for v in poses[-1])
    row["failure_x"], row["failure_y"] = round(x, 3), round(y, 3)
    steps = len(poses) - 1
    window = max(1, min(steps, int(round(sim.stuck_time_s / dt))))
    row["braking_share"] = float(np.mean(brakes[-window:])) if brakes else 0.0
    row["mean_speed_mps"] = round(float(np.mean(np.abs(vels[-window - 1:-1, 0]))), 4) if steps else 0.0
    final = max(1, min(steps, int(round(FINAL_WINDOW_S / dt))))
    row["final_speed_mps"] = round(float(np.mean(np.abs(vels[-final - 1:-1, 0]))), 4) if steps else 0.0
    row["turned_deg"] = round(float(np.degrees(np.abs(np.diff(poses[-window - 1:, 2])).sum())), 1)
    last = recent[-1] if recent else None
    if last is not None:
        lg = np.asarray(last.local_goal, float)
        row["local_goal_x"], row["local_goal_y"] = round(float(lg[0]), 3), round(float(lg[1]), 3)
        row["local_goal_clearance_m"] = round(float(known_field.at(float(lg[0]), float(lg[1]))), 3)
    # the terms only for the DWA itself (a plugin's or a test's own plan() has none), and only for
    # steps after the last reveal, whose known field is the final one
    exact = []
    for inputs in reversed(recent):
        exact.append(inputs)
        if inputs.revealed:
            break
    terms = []
    if isinstance(planner, DWAPlanner) and type(planner).plan is DWAPlanner.plan:
        terms = [dominant_term(planner, inputs) for inputs in reversed(exact)]
    if terms and outcome is not Outcome.COLLISION:
        cands, admissible = planner.candidates(last.state, last.obstacles, last.local_goal, last.segment_start)
        if admissible.any():  # (None when nothing was admissible: it braked)
            row["moving_candidates"] = int((admissible & (cands.v[:, None] > 1e-9)).sum())
    if terms:
        names, counts = np.unique(terms, return_counts=True)
        top = int(np.argmax(counts))
        row["dominant_term"] = str(names[top])
        share = f"{counts[top]}/{len(terms)}"
    if outcome is Outcome.COLLISION:
        speed = float(vels[-2, 0])  # the command of the contact step
        row["robot_speed_at_contact_mps"] = round(speed, 4)
        row["robot_moving_at_contact"] = bool(abs(speed) > MOVING_SPEED)
        row["braking_at_contact"] = bool(last.decision.braking) if last is not None else None
        if hit is not None and hit >= 0:
            if track is not None:
                pos, vel = track[0][steps], track[1][steps]
            else:  # a caller without the track: the linear walk's
                pos, vel = world.crowd.states(steps * dt)
            px, py = (float(v) for v in pos[hit])
            pvx, pvy = (float(v) for v in vel[hit])
            pspeed = math.hypot(pvx, pvy)
            row["collision_with"] = f"pedestrian {hit}"
            row["pedestrian_speed_mps"] = round(pspeed, 4)
            row["pedestrian_heading_rel_deg"] = (round(_wrap_deg(math.atan2(pvy, pvx) - theta), 1)
                                                 if pspeed > 1e-9 else None)
            row["pedestrian_bearing_deg"] = round(_wrap_deg(math.atan2(py - y, px - x) - theta), 1)
            walked, began = (None, "reactive") if reactive else _walking_for(world.crowd, hit, steps * dt)
            row["pedestrian_walking_for_s"] = None if walked is None else round(walked, 2)
            row["pedestrian_began"] = began
            rel = row["pedestrian_heading_rel_deg"]
            since = (f", {row['pedestrian_walking_for_s']:.1f} s since it {began}" if walked is not None
                     else " (reactive model)")
            walking = (f"walking {pspeed:.2f} m/s at {rel:+.0f} deg to the robot's heading{since}" if rel is not None
                       else "standing" + (f", {walked:.1f} s since it stopped" if began == "stopped" else ""))
            what = f"pedestrian {hit} ({walking}, seen at bearing {row['pedestrian_bearing_deg']:+.0f} deg)"
        else:
            row["collision_with"] = _static_contact(world, poses[-2, :2], poses[-1, :2], planner.robot.radius_m)
            what = row["collision_with"]
        motion = f"robot moving at {speed:.2f} m/s" if row["robot_moving_at_contact"] else "robot (nearly) stopped"
        brake = ", braking" if row["braking_at_contact"] else ""
        row["failure_detail"] = f"hit {what}; {motion}{brake}"
    else:
        parts = [f"at ({x:.2f}, {y:.2f})"]
        if last is not None:
            dist = math.hypot(float(lg[0]) - x, float(lg[1]) - y)
            blocked = " (blocked)" if row["local_goal_clearance_m"] < planner.robot.radius_m else ""
            parts.append(f"local goal ({lg[0]:.2f}, {lg[1]:.2f}) {dist:.2f} m away, clearance "
                         f"{row['local_goal_clearance_m']:.2f} m{blocked}")
        parts.append(f"over the last {window * dt:g} s: braking {row['braking_share']:.0%}, mean speed "
                     f"{row['mean_speed_mps']:.2f} m/s ({row['final_speed_mps']:.2f} m/s over the last "
                     f"{final * dt:g} s), turned {row['turned_deg']:.0f} deg")
        if terms:
            parts.append(f"dominant term {row['dominant_term']} ({share} of the last decisions)")
            if row["moving_candidates"] is not None:
                parts.append(f"{row['moving_candidates']} moving candidates admissible at the last decision")
        row["failure_detail"] = "; ".join(parts)
    return row


def _walking_for(crowd, i: int, t: float) -> tuple[float, str]:
    """Seconds pedestrian i has walked its current way at time t, and how that began: ``set off``
    (from standing at its start), ``turned round`` (at an end of its way) or ``respawned`` (put
    back at its start), as in the motion of ``Crowd.states_at``; (0, ``standing``) before its
    start, and after a walk done once (seconds since it ended, ``stopped``): a pedestrian that has
    just stopped was predicted by the dynamic term to walk on."""
    walk = t + float(crowd.offset[i])
    speed, length = float(crowd.speed[i]), float(crowd.length[i])
    if walk <= 0 or speed <= 0:
        return 0.0, "standing"
    s = walk * speed
    if crowd.once[i]:
        return (walk, "set off") if s < length else (walk - length / speed, "stopped")
    if crowd.respawn[i]:
        return (walk, "set off") if s < length else (float(np.mod(s, length)) / speed, "respawned")
    return (walk, "set off") if s < length else (float(np.mod(s, length)) / speed, "turned round")


def _static_contact(world: World, p0: np.ndarray, p1: np.ndarray, radius: float) -> str:
    """The true occupied cell nearest the contact step's end (exact point-to-square distance)."""
    truth = world.truth
    res = truth.resolution
    reach = radius + res + float(np.hypot(*(p1 - p0)))
    cx0, cy0 = truth.world_to_cell((p1[0] - reach, p1[1] - reach))
    cx1, cy1 = truth.world_to_cell((p1[0] + reach, p1[1] + reach))
    cx0, cy0 = max(cx0, 0), max(cy0, 0)
    cx1, cy1 = min(cx1, truth.width - 1), min(cy1, truth.height - 1)
    if cx1 < cx0 or cy1 < cy0:
        return "map edge"
    ys, xs = np.nonzero(truth.occupancy[cy0:cy1 + 1, cx0:cx1 + 1])
    if len(xs) == 0:
        return "map edge"
    xs, ys = xs + cx0, ys + cy0
    centres = truth.cells_to_world(np.column_stack([xs, ys]))
    d = np.hypot(np.maximum(np.abs(centres[:, 0] - p1[0]) - res / 2, 0.0),
                 np.maximum(np.abs(centres[:, 1] - p1[1]) - res / 2, 0.0))
    i = int(np.argmin(d))
    kind = "unknown" if world.unknown[ys[i], xs[i]] else "known"
    return f"static cell ({xs[i]}, {ys[i]}), {kind} obstacle"
