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

The episode's settings and record: :mod:`soadwa_cli.sim.episode_record`; the geodesic distance
to the goal: :mod:`soadwa_cli.sim.geodesic`; the failure columns of a failed episode
(``failure_detail`` and the others): :mod:`soadwa_cli.sim.failure`.

Three implementations of the loop give the same episodes (tested): the numpy reference
(:func:`_run_episode_reference`), the compiled loop (:func:`_run_episode_compiled`, kernels in
:mod:`soadwa_cli.sim.episode_kernel`: sensing, waypoint guidance and everything after the DWA
decision in one call a step), used whenever :func:`soadwa_cli.accel.loop_compiled` allows it,
and, where it applies (:func:`soadwa_cli.sim.episode_loop.applies`: the built-in DWA, goal or
waypoint guidance, fields in one table, the bundled pedestrian models), the whole loop in one
kernel (:mod:`soadwa_cli.sim.episode_loop`, :mod:`soadwa_cli.sim.loop_kernel`).
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from soadwa_cli import accel
from soadwa_cli.grids.geometry import short_segment_clearance
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning.dwa import DWAPlanner, Obstacles
from soadwa_cli.local_planning.guidance import WaypointGuidance
from soadwa_cli.robot import RobotState, step
from soadwa_cli.sim import episode_loop
from soadwa_cli.sim.loop_parts import start_gap
from soadwa_cli.sim.crowds import make_crowd_model
from soadwa_cli.sim.episode_record import Episode, Outcome, SimulationConfig
from soadwa_cli.sim.failure import DIAGNOSED_STEPS, StepInputs, explain_failure
from soadwa_cli.sim.failure_reason import failure_sentence
from soadwa_cli.sim.geodesic import geodesic_to_goal
from soadwa_cli.sim.navigation import NavigationConfig, Navigator, Replanner
from soadwa_cli.sim.world import CellIndex, Sensor, World, WorldView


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
                fields: WorldFields | None = None, navigation: NavigationConfig | None = None,
                replanner: Replanner | None = None, crowd_replay=None) -> Episode:
    """Drive from `start` to `goal` under `planner` and `guidance`; a pure function of its inputs.

    With the loop kernels (:func:`soadwa_cli.accel.loop_compiled`) and a true-obstacle field held
    in one table (every map whose coarse field has at most ``DENSE_MAX_SUBCELLS`` sub-cells), the
    loop runs in one kernel (:func:`soadwa_cli.sim.episode_loop.run`) where that applies, else
    :func:`_run_episode_compiled`: the same episode, with everything but the DWA step in the
    kernels of :mod:`soadwa_cli.sim.episode_kernel`.

    With `navigation` enabled (:class:`~soadwa_cli.sim.navigation.NavigationConfig`), the episode
    replans through `replanner` and tries recoveries when progress stalls (see
    :mod:`soadwa_cli.sim.navigation`); without it, the article's loop: one plan, no recovery.
    `crowd_replay` (a :class:`~soadwa_cli.sim.crowd_replay.CrowdReplay` of `world`) lets the whole
    loop replay a crowd that does not see the robot, stepped once for a trial's episodes: the same
    episode.
    """
    fields = fields if fields is not None else WorldFields.build(world, sim)
    goal = np.asarray(goal, float)
    if geodesic is None:
        geodesic = geodesic_to_goal(world.known, world.known.world_to_cell(goal))
    nav = navigation if navigation is not None and navigation.enabled else None
    if accel.loop_compiled() and _dense_table(fields.truth) is not None:
        if episode_loop.applies(world, guidance, planner, fields):
            return episode_loop.run(world, start, goal, guidance, planner, sim, geodesic, fields, nav, replanner,
                                    crowd_replay)
        return _run_episode_compiled(world, start, goal, guidance, planner, sim, geodesic, fields, nav, replanner)
    return _run_episode_reference(world, start, goal, guidance, planner, sim, geodesic, fields, nav, replanner)


def _run_episode_reference(world: World, start: RobotState, goal: np.ndarray, guidance, planner: DWAPlanner,
                           sim: SimulationConfig, geodesic: np.ndarray, fields: WorldFields,
                           navigation: NavigationConfig | None = None, replanner: Replanner | None = None) -> Episode:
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
    first = sensor.sense(world, view, start.x, start.y)
    static_field.add_cells(first)
    local_time += time.thread_time() - t0
    nav = None if navigation is None else Navigator(navigation, robot, dt, guidance, world.known, view.revealed,
                                                    replanner, goal)
    if nav is not None:
        nav.sensed(first)
    stall_time = sim.stuck_time_s if nav is None else nav.stall_time_s

    state = start
    t = 0.0
    poses, vels, times, clear = [[state.x, state.y, state.theta]], [], [0.0], []
    braking = 0
    scored = excluded_speed = excluded_yaw = 0
    recent, brakes, hit_index = deque(maxlen=DIAGNOSED_STEPS), [], None  # for explain_failure
    best_progress, best_time = np.inf, 0.0
    outcome, reason = Outcome.TIMEOUT, f"no arrival within {sim.max_time_s:g} s"
    max_steps = int(np.ceil(sim.max_time_s / dt))
    command = None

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
        if nav is not None:
            local_time += time.thread_time() - t_plan
            nav.sensed(revealed)
            word = nav.step(t, state, static_field.at)
            command = word.command
            if word.reset_stall:
                best_time = t
            changed = nav.take_geodesic()
            if changed is not None:  # progress is judged on the map as sensed from now on
                geodesic = changed
                cx = math.floor((state.x - origin_x) / res + 0.5)
                cy = math.floor((state.y - origin_y) / res + 0.5)
                best_progress, best_time = geodesic[min(max(cy, 0), last_row), min(max(cx, 0), last_col)], t
            t_plan = time.thread_time()
        if command is None:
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
            v_cmd, w_cmd = decision.v, decision.omega
        else:  # a recovery behaviour drives this step
            local_time += time.thread_time() - t_plan
            brakes.append(False)
            v_cmd, w_cmd = command

        new = step(state, v_cmd, w_cmd, dt)
        vels.append([v_cmd, w_cmd])
        t_new = k * dt  # not a running sum: no drift over thousands of steps
        # --- check the move against the true world
        p1 = np.array([new.x, new.y])
        static_gap = truth_field.at(new.x, new.y) - radius
        if static_gap < field_err + abs(v_cmd) * dt:  # near something: exact test of the swept segment
            # The look-up is within 1.21 h of the exact clearance at p1, so the segment's exact
            # clearance is below radius + field_err + |v| dt + 1.21 h: squares farther than `reach`
            # cannot be the nearest, and leaving them out changes no value.
            reach = radius + field_err + 2 * truth_field.h + abs(v_cmd) * dt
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
            if nav is not None:
                nav.on_progress()
        elif t - best_time > stall_time:
            if nav is not None and nav.on_stall(t, state):
                best_time = t
                continue
            outcome, reason = Outcome.STUCK, f"no progress for {stall_time:g} s near ({state.x:.2f}, {state.y:.2f})"
            break
    vels.append([state.v, state.omega])
    poses, vels = np.array(poses), np.array(vels)
    track = _track(track_pos, track_vel, len(poses), crowd)
    failure = explain_failure(world, planner, sim, outcome, hit_index, poses, vels, list(recent), brakes,
                              static_field, track, model.reactive)
    record = None if nav is None else nav.record
    reason = failure_sentence(outcome, reason, world, view.revealed, guidance, radius, poses[-1], goal, record)
    return Episode(outcome, reason, poses, vels, np.array(times), np.array(clear),
                   local_time, braking, scored, excluded_speed, excluded_yaw, failure, *track, navigation=record)


def _dense_table(field: DistanceField) -> np.ndarray | None:
    """The field's whole table when it is held as one (not in tiles), else None."""
    return None if field.tiled else field.table


def _run_episode_compiled(world: World, start: RobotState, goal: np.ndarray, guidance, planner: DWAPlanner,
                          sim: SimulationConfig, geodesic: np.ndarray, fields: WorldFields,
                          navigation: NavigationConfig | None = None, replanner: Replanner | None = None) -> Episode:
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
    first = np.empty((0, 2), dtype=np.int64)
    if unseen:
        first = cells = ek.reveal(start.x, start.y, cells_xs, cells_ys, starts, blocks_x, CellIndex.BLOCK, test_all,
                                  width, height, ox, oy, res, range_m, revealed)
        if len(cells):
            unseen -= len(cells)
            static_field.add_cells(cells)
    local_time += time.thread_time() - t0
    nav = None if navigation is None else Navigator(navigation, planner.robot, dt, guidance, known, revealed,
                                                    replanner, goal)
    if nav is not None:
        nav.sensed(first)
    stall_time = sim.stuck_time_s if nav is None else nav.stall_time_s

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
    clear[0] = start_gap(truth_field, peds_now, ped_radius, start.x, start.y, radius)
    par = np.empty(ek.N_PAR)
    par[[ek.DT, ek.RADIUS, ek.FIELD_ERR, ek.TRUTH_H, ek.TX0, ek.TY0, ek.TINV_H, ek.T_RES, ek.T_OX, ek.T_OY,
         ek.GOAL_X, ek.GOAL_Y, ek.GOAL_TOL, ek.G_OX, ek.G_OY, ek.G_RES, ek.STUCK_PROGRESS, ek.STUCK_TIME]] = (
        dt, radius, 2 * truth_field.h, truth_field.h, truth_field.x0, truth_field.y0, truth_field.inv_h,
        truth.resolution, truth.origin[0], truth.origin[1], goal[0], goal[1], sim.goal_tolerance_m,
        ox, oy, res, sim.stuck_progress_m, stall_time)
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
        command = None
        if nav is not None:
            local_time += time.thread_time() - t_plan
            if any_revealed:
                nav.sensed(cells)
            word = nav.step(float(times[k - 1]), state, static_field.at)
            command = word.command
            if word.reset_stall:
                st[ek.ST_BEST_TIME] = times[k - 1]
            changed = nav.take_geodesic()
            if changed is not None:  # progress is judged on the map as sensed from now on
                geodesic = np.ascontiguousarray(changed, dtype=float)
                cx = min(max(math.floor((x - ox) / res + 0.5), 0), geodesic.shape[1] - 1)
                cy = min(max(math.floor((y - oy) / res + 0.5), 0), geodesic.shape[0] - 1)
                st[ek.ST_BEST_PROGRESS], st[ek.ST_BEST_TIME] = geodesic[cy, cx], times[k - 1]
            if word.replanned and compiled_guidance:
                points = np.ascontiguousarray(guidance.points, dtype=float)
            t_plan = time.thread_time()
        if command is None:
            if crowd:
                pos, vel, rad = ek.in_range(peds_now, peds_vel, ped_radius, x, y, range_m)
            if compiled_guidance:
                i = guidance.index = ek.waypoint_index(points, guidance.index, x, y, switch_radius, True,
                                                       field_flat, rows, cols, x0_32, y0_32, inv_h32, radius)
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
            v_cmd, w_cmd = float(decision.v), float(decision.omega)
        else:  # a recovery behaviour drives this step
            local_time += time.thread_time() - t_plan
            brakes.append(False)
            v_cmd, w_cmd = float(command[0]), float(command[1])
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
        best_before = st[ek.ST_BEST_PROGRESS]
        status, hit = ek.advance(k, v_cmd, w_cmd, par, st, truth_table, truth_occ,
                                 t_width, t_height, bounds, sweep_from, peds_next, ped_reach, ped_gaps, geodesic,
                                 poses, vels, times, clear)
        peds_now = peds_next
        state = RobotState(float(st[0]), float(st[1]), float(st[2]), v_cmd if command is not None else decision.v,
                           w_cmd if command is not None else decision.omega)
        if nav is not None and st[ek.ST_BEST_PROGRESS] != best_before:
            nav.on_progress()
        if status == ek.CONTINUE:
            continue
        t = float(times[k])
        if status == ek.STUCK and nav is not None and nav.on_stall(t, state):
            st[ek.ST_BEST_TIME] = t
            continue
        if status == ek.COLLISION:
            what = "static obstacle" if hit == ek.STATIC_HIT else f"pedestrian {hit}"
            hit_index = -1 if hit == ek.STATIC_HIT else int(hit)
            outcome, reason = Outcome.COLLISION, f"collision with {what} at ({state.x:.2f}, {state.y:.2f}), t = {t:.1f} s"
        elif status == ek.REACHED:
            outcome, reason = Outcome.REACHED, ""
        else:
            outcome, reason = Outcome.STUCK, f"no progress for {stall_time:g} s near ({state.x:.2f}, {state.y:.2f})"
        break
    vels[k] = state.v, state.omega
    n = k + 1
    poses, vels = poses[:n].copy(), vels[:n].copy()
    track = _track(track_pos, track_vel, n, crowd)
    failure = explain_failure(world, planner, sim, outcome, hit_index, poses, vels, list(recent), brakes,
                              static_field, track, model.reactive)
    record = None if nav is None else nav.record
    reason = failure_sentence(outcome, reason, world, revealed, guidance, radius, poses[-1], goal, record)
    return Episode(outcome, reason, poses, vels, times[:n].copy(), clear[:n].copy(),
                   local_time, braking, scored, excluded_speed, excluded_yaw, failure, *track, navigation=record)


def _robot_motion(state: RobotState) -> tuple[tuple[float, float], tuple[float, float]]:
    """The robot's position and velocity vector at a pose (what reactive pedestrians see)."""
    return (state.x, state.y), (state.v * math.cos(state.theta), state.v * math.sin(state.theta))


def _track(positions: list, velocities: list, n: int, crowd: bool) -> tuple[np.ndarray, np.ndarray]:
    """The recorded pedestrian states as (n, P, 2) arrays, one row per pose."""
    if not crowd:
        return np.empty((n, 0, 2)), np.empty((n, 0, 2))
    return np.stack(positions[:n]), np.stack(velocities[:n])
