"""The closed loop in one compiled call (:mod:`soadwa_cli.sim.loop_kernel`), and what it needs here.

:func:`~soadwa_cli.sim.episode.run_episode` runs an episode here when :func:`applies`: the loop
kernels are on, the planner is the built-in :class:`~soadwa_cli.local_planning.dwa.DWAPlanner`
with its compiled step, the guidance is
:class:`~soadwa_cli.local_planning.guidance.GoalGuidance` or
:class:`~soadwa_cli.local_planning.guidance.WaypointGuidance`, both distance fields are one table
each, and the pedestrians walk linearly, by the social force model (its kernels), or by ORCA
(:mod:`soadwa_cli.sim.orca_kernel`). The episode is the one of
``episode._run_episode_compiled`` (and so of the numpy reference): the same kernels in the same
order, the same floats (tested); what is gone is the Python around them, tens of microseconds a
step. Everything else runs the per-step loop.

Here, before the kernel's first call and at its events (``loop_kernel.EV_*``): the first sensing,
the planner's field lowered by newly revealed cells (``DistanceField.add_cells``), the navigator
(:class:`~soadwa_cli.sim.navigation.Navigator`: told of revealed cells; asked at a step's start
only when it can act, i.e. a recovery is active or a due replan is pending, as its ``step`` does
nothing otherwise; told of progress only while it awaits it; asked at a stall), the DWA reference
step where the compiled one cannot run, the chunks of linear walks and of random draws
(:mod:`soadwa_cli.sim.loop_parts`) or of an unseeing crowd's recorded steps
(:mod:`soadwa_cli.sim.crowd_replay`), the arrays doubled when an episode outgrows them; and at the
end the :class:`~soadwa_cli.sim.episode_record.Episode`, with the failure explanation from the
last steps' inputs as the loop recorded them.
"""

from __future__ import annotations

import math
import time

import numpy as np

from soadwa_cli.local_planning.dwa import DWAPlanner
from soadwa_cli.local_planning.guidance import GoalGuidance, WaypointGuidance
from soadwa_cli.robot import RobotState
from soadwa_cli.sim import loop_parts as lp
from soadwa_cli.sim.crowds import make_crowd_model
from soadwa_cli.sim.episode_record import Episode, Outcome, SimulationConfig
from soadwa_cli.sim.failure import explain_failure
from soadwa_cli.sim.failure_reason import failure_sentence
from soadwa_cli.sim.navigation import NavigationConfig, Navigator, Replanner
from soadwa_cli.sim.world import CellIndex, World, WorldView


def applies(world: World, guidance, planner, fields) -> bool:
    """Can :func:`run` take this episode (module docstring)?"""
    if type(planner) is not DWAPlanner or not planner.compiled:
        return False
    return type(guidance) in (GoalGuidance, WaypointGuidance) and not (fields.known.tiled or fields.truth.tiled)


class _Loop:
    """One episode's kernel arguments and the handling of its events."""

    def __init__(self, world: World, start: RobotState, goal: np.ndarray, guidance, planner: DWAPlanner,
                 sim: SimulationConfig, geodesic: np.ndarray, fields, navigation, replanner, replay=None):
        from soadwa_cli.sim import episode_kernel as ek
        from soadwa_cli.sim import loop_kernel as lk

        self.ek, self.lk = ek, lk
        self.world, self.start, self.goal, self.guidance, self.planner, self.sim = (world, start, goal, guidance,
                                                                                    planner, sim)
        dt = self.dt = planner.config.dt
        radius = planner.robot.radius_m
        truth, known = world.truth, world.known
        truth_field = fields.truth
        self.range_m = range_m = float(sim.sensor_range_m)
        self.revealed = WorldView(known).revealed
        index = world.unknown_cells
        unseen = world.unknown_count
        test_all = len(index) <= CellIndex.BLOCK
        self.cells_xs, self.cells_ys = index.xs.astype(np.int64), index.ys.astype(np.int64)
        self.starts = np.asarray(index.starts, dtype=np.int64)
        ox, oy = (float(v) for v in known.origin)
        self.ox, self.oy = ox, oy
        self.res = res = float(known.resolution)
        self.sense_i = np.array([index.blocks_x, CellIndex.BLOCK, int(test_all), known.width, known.height], np.int64)
        self.sense_f = np.array([ox, oy, res, range_m])

        self.local_time = 0.0
        t0 = time.thread_time()
        self.static_field = static_field = fields.known.copy()  # lowered as the sensor reveals cells
        first = np.empty((0, 2), dtype=np.int64)
        if unseen:
            first = ek.reveal(start.x, start.y, self.cells_xs, self.cells_ys, self.starts, index.blocks_x,
                              CellIndex.BLOCK, test_all, known.width, known.height, ox, oy, res, range_m,
                              self.revealed)
            if len(first):
                unseen -= len(first)
                static_field.add_cells(first)
        self.local_time += time.thread_time() - t0
        self.nav = nav = None if navigation is None else Navigator(navigation, planner.robot, dt, guidance, known,
                                                                   self.revealed, replanner, goal)
        if nav is not None:
            nav.sensed(first)
        self.stall_time = sim.stuck_time_s if nav is None else nav.stall_time_s

        # a crowd that does not see the robot: its recorded steps, read as linear walks are (crowd_replay)
        self.track = track = None if replay is None else replay.track(dt, lk)
        if track is not None:
            self.model = model = track.model
            code = lk.CROWD_LINEAR
        else:
            self.model = model = make_crowd_model(world, dt, simulate=False)  # ORCA: stepped by orca_kernel
            code = lp.crowd_code(model, lk)
        peds_now, peds_vel = model.states_at_start()
        self.n_peds = n_peds = len(peds_now)
        self.ped_radius = np.ascontiguousarray(model.radius, dtype=float)
        self.max_steps = max_steps = int(np.ceil(sim.max_time_s / dt))
        self.size = size = min(max_steps + 1, 4096)  # rows; doubled when an episode runs longer
        shapes = {"poses": (3,), "vels": (2,), "times": (), "clear": (), "rec": (lk.N_REC,), "rec_v": (2,),
                  "track_pos": (n_peds, 2), "track_vel": (n_peds, 2)}
        self.arr = arr = {name: np.zeros((size,) + shape, np.int64 if name == "rec" else float)
                          for name, shape in shapes.items()}
        arr["track_pos"][0], arr["track_vel"][0] = peds_now, peds_vel
        arr["poses"][0] = start.x, start.y, start.theta
        arr["clear"][0] = lp.start_gap(truth_field, peds_now, self.ped_radius, start.x, start.y, radius)
        par = self.par = np.empty(ek.N_PAR)
        par[[ek.DT, ek.RADIUS, ek.FIELD_ERR, ek.TRUTH_H, ek.TX0, ek.TY0, ek.TINV_H, ek.T_RES, ek.T_OX, ek.T_OY,
             ek.GOAL_X, ek.GOAL_Y, ek.GOAL_TOL, ek.G_OX, ek.G_OY, ek.G_RES, ek.STUCK_PROGRESS, ek.STUCK_TIME]] = (
            dt, radius, 2 * truth_field.h, truth_field.h, truth_field.x0, truth_field.y0, truth_field.inv_h,
            truth.resolution, truth.origin[0], truth.origin[1], goal[0], goal[1], sim.goal_tolerance_m,
            ox, oy, res, sim.stuck_progress_m, self.stall_time)
        self.st = np.array([start.x, start.y, start.theta, np.inf, 0.0, start.v, start.omega], dtype=float)
        self.truth, self.truth_table = truth, truth_field.table
        self.truth_occ = np.ascontiguousarray(truth.occupancy).ravel()
        self.bounds = np.array(truth.bounds, dtype=float)
        self.geodesic = np.ascontiguousarray(geodesic, dtype=float)

        self.waypoints = waypoints = type(guidance) is WaypointGuidance
        self.points = np.ascontiguousarray(guidance.points if waypoints else np.zeros((2, 2)), dtype=float)
        self.g_start = np.ascontiguousarray(guidance.start if not waypoints else np.zeros(2), dtype=float)
        self.g_goal = np.ascontiguousarray(guidance.goal if not waypoints else np.zeros(2), dtype=float)
        rows, cols = static_field.shape
        x0_32, y0_32, inv_h32 = (float(np.float32(v)) for v in (static_field.x0, static_field.y0, static_field.inv_h))
        cfg = planner.config
        self.dwa_i = np.array([cfg.v_samples, cfg.omega_samples, rows, cols, int(waypoints), rows, cols], np.int64)
        self.dwa_f = np.array([cfg.dt, static_field.x0, static_field.y0, static_field.inv_h,
                               guidance.switch_radius if waypoints else 0.0, x0_32, y0_32, inv_h32, radius])

        ist = self.ist = np.zeros(lk.N_IST, np.int64)
        ist[lk.IK], ist[lk.IPHASE], ist[lk.IUNSEEN], ist[lk.ISIZE] = 1, lk.PH_SENSE, unseen, size
        ist[lk.IWIDX] = guidance.index if waypoints else 1
        ist[lk.IMAX_STEPS] = max_steps
        ist[lk.INOISE_FIRST] = 1  # the first draw is step 1's
        self.fst = np.zeros(lk.N_FST)
        self.nav_f = np.zeros(6)
        self.cells_buf = np.empty((max(len(index), 1), 2), np.int64)
        self.crowd = lp.crowd_arrays(model, code, lk, dt, n_peds)
        self.ped_reach = self.ped_radius + radius
        self.ped_gaps, self.sweep = np.empty(n_peds), np.empty((n_peds, 2))
        self.jumped = np.zeros(n_peds, dtype=bool)
        if code == lk.CROWD_LINEAR:
            self._crowd_chunk(0)
        self._nav_state()
        self._args = None
        self._read_only = lp.ReadOnlyViews()  # the inputs' read-only views, made once an episode

    def _crowd_chunk(self, first: int) -> None:
        """The walkers' states from step `first` on, a chunk of them: recorded, or linear walks."""
        if self.track is not None:
            self.track.chunk(first, self.max_steps, self.crowd, self.ist)
        else:
            lp.linear_chunk(self.model, first, self.dt, self.crowd, self.ist, self.lk)

    def _call(self) -> int:
        """The kernel from where it stopped; its arguments made anew only after an event that
        replaced one of them (a chunk, a replan, grown arrays)."""
        if self._args is None:
            self._args = self._arguments()
        return self.lk.run_loop(*self._args)

    def _arguments(self) -> tuple:
        ro, c, a, p = self._read_only, self.crowd, self.arr, self.planner
        field = self.static_field
        return (
            self.ist, self.fst, self.st, ro(self.par), self.nav_f, ro(self.cells_xs), ro(self.cells_ys),
            ro(self.starts), self.revealed, self.cells_buf, ro(self.sense_i), ro(self.sense_f), ro(self.points),
            ro(self.g_start), ro(self.g_goal), ro(field.flat), ro(field.table), ro(p._klimits), ro(p._k_dt),
            ro(p.times), ro(p._kcfg), ro(p._kicfg), ro(p._kterms), ro(p._kweights), ro(self.dwa_i), ro(self.dwa_f),
            ro(self.truth_table), ro(self.truth_occ), self.truth.width, self.truth.height, ro(self.bounds),
            ro(self.geodesic), a["poses"], a["vels"], a["times"], a["clear"], a["rec"], a["rec_v"],
            ro(c["crowd_i"]), ro(c["crowd_f"]), ro(self.ped_radius), ro(self.ped_reach), self.ped_gaps,
            a["track_pos"], a["track_vel"], self.sweep, self.jumped, ro(c["lin_pos"]), ro(c["lin_vel"]),
            ro(c["lin_jumped"]), ro(c["noise"]), *lp.reactive_arguments(c, ro))

    def _nav_state(self) -> None:
        """The navigator's state as the kernel reads it (nav_f), and the guidance's index as the
        navigator reads it."""
        nav = self.nav
        if nav is None:
            return
        self.nav_f[:] = (1.0, nav.active is not None, nav.pending, nav.last_replan_t, nav.config.replan_period_s,
                         nav.awaiting is not None)

    def _sync_index(self) -> None:
        if self.waypoints:
            self.guidance.index = int(self.ist[self.lk.IWIDX])

    def run(self) -> Episode:
        lk, ek, ist, st, arr = self.lk, self.ek, self.ist, self.st, self.arr
        while True:
            event = self._call()
            k = int(ist[lk.IK])
            if event == lk.EV_DONE:
                if ist[lk.ISTATUS] == ek.STUCK and self.nav is not None:
                    t = float(arr["times"][k])
                    self._sync_index()
                    if self.nav.on_stall(t, lp.state_of(st, lk)):
                        st[ek.ST_BEST_TIME] = t
                        self._nav_state()
                        if k >= self.max_steps:  # that was the last step: a timeout
                            ist[lk.ISTATUS] = ek.CONTINUE
                            break
                        ist[lk.IK], ist[lk.IPHASE] = k + 1, lk.PH_SENSE
                        continue
                break
            if event == lk.EV_CELLS:
                cells = self.cells_buf[:ist[lk.INCELLS]].copy()
                t0 = time.thread_time()
                self.static_field.add_cells(cells)
                self.local_time += time.thread_time() - t0
                if self.nav is not None:
                    self._sync_index()
                    self.nav.sensed(cells)
                    self._nav_state()
            elif event == lk.EV_NAV:
                self._navigate(k)
                self._args = None  # a replan replaces the waypoints and the geodesic distances
            elif event == lk.EV_PROGRESS:
                self.nav.on_progress()
                self._nav_state()
            elif event == lk.EV_REFERENCE:
                self._reference_step(k)
            elif event == lk.EV_CROWD:
                self._crowd_chunk(k - k % lp.CHUNK)
                self._args = None
            elif event == lk.EV_NOISE:
                lp.noise_chunk(self.model, int(ist[lk.INOISE_FIRST] + ist[lk.INOISE_LEN]), self.crowd, ist, lk)
                self._args = None
            elif event == lk.EV_GROW:
                self.size = size = min(2 * self.size, self.max_steps + 1)
                for name, a in arr.items():
                    arr[name] = np.concatenate([a, np.zeros((size - len(a),) + a.shape[1:], a.dtype)])
                ist[lk.ISIZE] = size
                self._args = None
            else:  # pragma: no cover - the kernel returns nothing else
                raise RuntimeError(f"loop kernel event {event}")
        self.local_time += ist[lk.ILOCAL_NS] * 1e-9
        self._sync_index()
        return self._episode()

    def _navigate(self, k: int) -> None:
        """Navigator.step at step k's start, as the Python loop calls it."""
        lk, ek, ist, st, times = self.lk, self.ek, self.ist, self.st, self.arr["times"]
        self._sync_index()
        state = lp.state_of(st, lk)
        word = self.nav.step(float(times[k - 1]), state, self.static_field.at)
        if word.reset_stall:
            st[ek.ST_BEST_TIME] = times[k - 1]
        changed = self.nav.take_geodesic()
        if changed is not None:  # progress is judged on the map as sensed from now on
            self.geodesic = g = np.ascontiguousarray(changed, dtype=float)
            cx = min(max(math.floor((state.x - self.ox) / self.res + 0.5), 0), g.shape[1] - 1)
            cy = min(max(math.floor((state.y - self.oy) / self.res + 0.5), 0), g.shape[0] - 1)
            st[ek.ST_BEST_PROGRESS], st[ek.ST_BEST_TIME] = g[cy, cx], times[k - 1]
        if self.waypoints:
            if word.replanned:
                self.points = np.ascontiguousarray(self.guidance.points, dtype=float)
            ist[lk.IWIDX] = self.guidance.index
        if word.command is not None:  # a recovery behaviour drives this step
            self.fst[lk.FDV], self.fst[lk.FDW] = float(word.command[0]), float(word.command[1])
            self.arr["rec"][k, lk.R_COMMAND] = 1
            self.arr["rec"][k, lk.R_BRAKING] = 0
            ist[lk.IPHASE] = lk.PH_CROWD
        self._nav_state()

    def _reference_step(self, k: int) -> None:
        """The DWA step in numpy where the compiled one could not run (DWAPlanner.plan's fallback)."""
        lk, arr = self.lk, self.arr
        t0 = time.thread_time()
        local_goal, seg_start = lp.goals(self.guidance, self.waypoints, int(self.ist[lk.IWIDX]))
        obstacles = lp.obstacles_at(self.static_field, arr["track_pos"][k - 1], arr["track_vel"][k - 1],
                                    self.ped_radius, self.st, self.range_m)
        decision = self.planner.plan_reference(lp.state_of(self.st, lk), obstacles, local_goal, seg_start)
        self.planner.reference_steps += 1
        self.local_time += time.thread_time() - t0
        self.fst[lk.FDV], self.fst[lk.FDW] = decision.v, decision.omega
        self.ist[[lk.IDBRAKE, lk.IDADM, lk.IDEXS, lk.IDEXY]] = (int(decision.braking), decision.admissible,
                                                                decision.va_excluded_speed, decision.va_excluded_yaw)

    def _episode(self) -> Episode:
        """The Episode of the finished loop: outcome, reason, arrays and the failure columns."""
        lk, ek, ist, arr = self.lk, self.ek, self.ist, self.arr
        k = int(ist[lk.IK])
        status, hit = int(ist[lk.ISTATUS]), int(ist[lk.IHIT])
        state = lp.state_of(self.st, lk)
        t = float(arr["times"][k])
        hit_index = None
        if status == ek.COLLISION:
            what = "static obstacle" if hit == ek.STATIC_HIT else f"pedestrian {hit}"
            hit_index = -1 if hit == ek.STATIC_HIT else hit
            outcome = Outcome.COLLISION
            reason = f"collision with {what} at ({state.x:.2f}, {state.y:.2f}), t = {t:.1f} s"
        elif status == ek.REACHED:
            outcome, reason = Outcome.REACHED, ""
        elif status == ek.STUCK:
            outcome = Outcome.STUCK
            reason = f"no progress for {self.stall_time:g} s near ({state.x:.2f}, {state.y:.2f})"
        else:
            outcome, reason = Outcome.TIMEOUT, f"no arrival within {self.sim.max_time_s:g} s"
        arr["vels"][k] = state.v, state.omega
        n = k + 1
        poses, vels = arr["poses"][:n].copy(), arr["vels"][:n].copy()
        track = ((arr["track_pos"][:n].copy(), arr["track_vel"][:n].copy()) if self.n_peds
                 else (np.empty((n, 0, 2)), np.empty((n, 0, 2))))
        rec = arr["rec"]
        brakes = rec[1:n, lk.R_BRAKING].astype(bool).tolist()
        recent = [] if outcome is Outcome.REACHED else lp.recent_inputs(
            k, self.start, poses, vels, rec, arr["rec_v"], track, self.static_field, self.ped_radius, self.range_m,
            self.guidance, self.waypoints, lk)
        failure = explain_failure(self.world, self.planner, self.sim, outcome, hit_index, poses, vels, recent, brakes,
                                  self.static_field, track, self.model.reactive)
        record = None if self.nav is None else self.nav.record
        reason = failure_sentence(outcome, reason, self.world, self.revealed, self.guidance,
                                  self.planner.robot.radius_m, poses[-1], self.goal, record)
        return Episode(outcome, reason, poses, vels, arr["times"][:n].copy(), arr["clear"][:n].copy(),
                       self.local_time, int(ist[lk.IBRAKING]), int(ist[lk.ISCORED]), int(ist[lk.IEXS]),
                       int(ist[lk.IEXY]), failure, *track, navigation=record)


def run(world: World, start: RobotState, goal: np.ndarray, guidance, planner: DWAPlanner, sim: SimulationConfig,
        geodesic: np.ndarray, fields, navigation: NavigationConfig | None = None,
        replanner: Replanner | None = None, replay=None) -> Episode:
    """The episode of ``episode._run_episode_compiled`` (`navigation`: an enabled config or None),
    its loop compiled; `replay`: the trial's :class:`~soadwa_cli.sim.crowd_replay.CrowdReplay`
    (the same episode, an unseeing crowd's steps shared with the trial's other episodes)."""
    return _Loop(world, start, goal, guidance, planner, sim, geodesic, fields, navigation, replanner, replay).run()
