"""The whole closed loop of an episode in one compiled call (see :mod:`soadwa_cli.sim.episode_loop`).

:func:`run_loop` runs the control steps of :func:`soadwa_cli.sim.episode._run_episode_compiled`
(whose loop calls a kernel or two and the DWA step from Python at every step) inside numba, from
the step in ``ist[IK]`` on, until the episode ends or it needs Python for something that is not
compiled: it then returns an event (``EV_*``) and its caller does that and calls it again, which
resumes at the phase saved in ``ist[IPHASE]``. A step is, as in the Python loop:

1. (``PH_SENSE``) the unknown cells newly in range (``episode_kernel.reveal``); if any, the event
   ``EV_CELLS``: the caller lowers the planner's field (``DistanceField.add_cells``);
2. (``PH_PLAN``) the pedestrians in range (``episode_kernel.in_range``), the local goal
   (``episode_kernel.waypoint_index``, or the goal), and the DWA step of
   :meth:`~soadwa_cli.local_planning.dwa.DWAPlanner._plan_compiled`: ``dwa_kernel.window_samples``,
   the rollout headings' cos / sin (:func:`heading_cos_sin`: float64, rounded to float32, the bits
   of the C library's, which numpy's float64 ``np.cos`` / ``np.sin`` are; tested) and
   ``dwa_kernel.dwa_step`` (status 1, a state outside its table: the event ``EV_REFERENCE``, the
   caller runs the reference); the decision's counters and the step's inputs are recorded;
3. (``PH_CROWD``) the pedestrians at k dt: the linear walks from a chunk of states the caller
   computes (``EV_CROWD`` when the chunk is used up), or the social force step
   (``crowds_kernel.social_force_exponents``, numpy's own ``np.exp`` of its exponents in object
   mode, ``crowds_kernel.social_force_finish``, then ``crowds_kernel.next_waypoints``), its random force from
   a chunk of draws the caller makes (``EV_NOISE``), or ORCA (:mod:`soadwa_cli.sim.orca_kernel`),
   both in :func:`_reactive_step`; a crowd that does not see the robot comes, like linear walks, in
   chunks of its recorded steps (:func:`crowd_steps`, :mod:`soadwa_cli.sim.crowd_replay`);
4. (``PH_ADVANCE``) ``episode_kernel.advance``: drive, check, record, decide.

``EV_GROW``: the episode's arrays are full; the caller doubles them. ``EV_DONE``: the episode
ended (``ist[ISTATUS]``, ``ist[IHIT]``: advance's status and hit; ``CONTINUE`` for a timeout).

Local planning time is the thread's CPU time (``clock_gettime(CLOCK_THREAD_CPUTIME_ID)``, what
``time.thread_time`` reads; a system call, about 0.5 us, read twice a step) over the same work as
the Python loop's: sensing, guidance and the DWA step, in ``ist[ILOCAL_NS]`` (the caller adds
what it does within that span: ``add_cells``, the reference step; the navigator is not timed).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import objmode, types
from numba.core import cgutils
from numba.extending import intrinsic

from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source
from soadwa_cli.local_planning import dwa_kernel
from soadwa_cli.local_planning.critics_kernel import (COS_C1, COS_C2, COS_C3, COS_C4, COS_C5, COS_C6, PIO2_1, PIO2_1T,
                                                      SIN_S1, SIN_S2, SIN_S3, SIN_S4, SIN_S5, SIN_S6)
from soadwa_cli.sim import crowds_kernel
from soadwa_cli.sim import episode_kernel as ek
from soadwa_cli.sim import orca_kernel

# ist: the loop's integer state (int64), read and written
(IK, IPHASE, IUNSEEN, IWIDX, IBRAKING, ISCORED, IEXS, IEXY, ISTATUS, IHIT, INCELLS, ISIZE, ILOCAL_NS, ICHUNK_FIRST,
 ICHUNK_LEN, INOISE_FIRST, INOISE_LEN, IDBRAKE, IDADM, IDEXS, IDEXY, IMAX_STEPS) = range(22)
N_IST = 22
# fst: its float state: the step's decision
FDV, FDW = range(2)
N_FST = 2
# st: advance's robot state (episode_kernel.ST_*) and the velocities the robot drives at
ST_V, ST_W = 5, 6
N_ST = 7
# the phases of a step, and the events
PH_SENSE, PH_NAV, PH_PLAN, PH_DECIDED, PH_CROWD, PH_ADVANCE, PH_END = range(7)
EV_DONE, EV_CELLS, EV_REFERENCE, EV_CROWD, EV_NOISE, EV_GROW, EV_NAV, EV_PROGRESS = range(8)
# nav_f: the navigator's state as the loop needs it (the caller keeps it up to date)
NAV_ON, NAV_ACTIVE, NAV_PENDING, NAV_LAST_REPLAN, NAV_PERIOD, NAV_AWAITING = range(6)
# crowd models
CROWD_NONE, CROWD_LINEAR, CROWD_SOCIAL_FORCE, CROWD_ORCA = range(4)
# per-step records (rec, int64 (size, N_REC)): waypoint index, revealed, braking, admissible, excluded,
# a recovery's command drove the step
R_WIDX, R_REVEALED, R_BRAKING, R_ADMISSIBLE, R_EXS, R_EXY, R_COMMAND = range(7)
N_REC = 7
# sense_i (int64): blocks_x, block, test_all, width, height; sense_f: ox, oy, res, range_m
# dwa_i (int64): n_v, n_w, rows, cols, guidance (0: goal, 1: waypoints), field rows, field cols
# dwa_f: dt, x0, y0, inv_h (the field's), switch radius, x0_32, y0_32, inv_h32, robot radius
# crowd_i: model, sees_robot, noisy; crowd_f: dt, waypoint radius


@intrinsic
def _thread_cpu_ns(typingctx):
    """The calling thread's CPU time in ns: clock_gettime(CLOCK_THREAD_CPUTIME_ID), as
    ``time.thread_time_ns`` reads it (Linux; the symbol is the C library's)."""
    sig = types.int64()

    def codegen(context, builder, signature, args):
        i32, i64 = ir.IntType(32), ir.IntType(64)
        timespec = ir.LiteralStructType([i64, i64])
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i32, [i32, timespec.as_pointer()]),
                                            "clock_gettime")
        ts = cgutils.alloca_once(builder, timespec)
        builder.call(fn, [ir.Constant(i32, 3), ts])  # CLOCK_THREAD_CPUTIME_ID
        zero = ir.Constant(i32, 0)
        sec = builder.load(builder.gep(ts, [zero, zero]))
        nsec = builder.load(builder.gep(ts, [zero, ir.Constant(i32, 1)]))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return sig, codegen


@njit(cache=True)
def thread_cpu_ns():
    """:func:`_thread_cpu_ns` from Python (for the tests)."""
    return _thread_cpu_ns()


@intrinsic
def _float32_of_bits(typingctx, bits):
    """The float32 whose bits are the int32 `bits`."""
    sig = types.float32(types.int32)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.FloatType())

    return sig, codegen


# sin / cos of |y| <= pi/4 (fdlibm's __kernel_sin / __kernel_cos: |poly - f| < 2^-58 relative), after
# Cody-Waite's reduction y = (x - n PIO2_1) - n PIO2_1T (PIO2_1: pi/2's first 33 bits); fdlibm's
# constants are the critics' cos's (critics_kernel)
INVPIO2 = 6.36619772367581382433e-01
COS_SIN_REL = 2.0 ** -46  # the bound on |approximation - true value|: 64 ulp of the value ...
COS_SIN_RED = 1e-24  # ... plus this much per unit of |n| (the reduction's error, about 2e-26 |n|)
COS_SIN_MAX = 1e5  # beyond: the C library (the reduction above is exact for |x| < 2^20)


@njit(cache=True)
def heading_cos_sin(heading):
    """:func:`soadwa_cli.robot.heading_cos_sin`: float32(cos x), float32(sin x) of x = float64(h)
    for float32 headings h, the same bits as float32 of the C library's float64 cos / sin (which
    numpy's float64 ``np.cos`` / ``np.sin`` are).

    Each value v is first approximated by a polynomial (v': fdlibm's kernels after Cody-Waite's
    reduction, a loop the compiler vectorises) within e = 2^-46 |v'| + 1e-24 |n| of the true value
    (n the quadrant count; the kernels' error is below 2^-58, the reduction's below 2e-26 |n|, the
    arithmetic's a few ulp). The C library's value is within 1 ulp of the true value, so within
    e + 1 ulp of v'. Where every double within that distance of v' lies in the rounding interval of
    float32(v') (its distance to both float32 midpoints around it exceeds e), float32(v') is the
    float32 of the C library's value too; elsewhere (about one value in 10^6, and zeros, non-finite
    values and |x| >= 1e5) the C library's cos / sin are called. Tested against numpy's on 10^8
    headings."""
    rows, cols = heading.shape
    n_all = rows * cols
    flat = heading.ravel()
    # two allocations, not five (an allocation of a kilobyte or more costs about 50 ns)
    cos_sin = np.empty((2, n_all), np.float32)
    c, s = cos_sin[0], cos_sin[1]
    approx = np.empty((3, n_all))
    vc, vs, ve = approx[0], approx[1], approx[2]
    for i in range(n_all):
        x = np.float64(flat[i])
        fn = math.floor(x * INVPIO2 + 0.5)
        y = (x - fn * PIO2_1) - fn * PIO2_1T
        z = y * y
        sp = y + y * z * (SIN_S1 + z * (SIN_S2 + z * (SIN_S3 + z * (SIN_S4 + z * (SIN_S5 + z * SIN_S6)))))
        cp = 1.0 - 0.5 * z + z * z * (COS_C1 + z * (COS_C2 + z * (COS_C3 + z * (COS_C4 + z * (COS_C5 + z * COS_C6)))))
        q = np.int64(fn) & 3
        swap = (q & 1) == 1
        cv = sp if swap else cp
        sv = cp if swap else sp
        cv = -cv if (q == 1 or q == 2) else cv
        sv = -sv if q >= 2 else sv
        vc[i], vs[i], ve[i] = cv, sv, abs(fn) * COS_SIN_RED
        c[i], s[i] = np.float32(cv), np.float32(sv)
    cb = c.view(np.int32)
    sb = s.view(np.int32)
    unsafe = 0
    for i in range(n_all):
        bad = not abs(np.float64(flat[i])) < COS_SIN_MAX
        for which in range(2):
            v = abs(vc[i]) if which == 0 else abs(vs[i])
            bits = (cb[i] if which == 0 else sb[i]) & 0x7FFFFFFF  # |float32(v')|
            f = np.float64(_float32_of_bits(bits))
            up = np.float64(_float32_of_bits(bits + 1))  # its float32 neighbours (bits of a finite, nonzero value)
            down = np.float64(_float32_of_bits(bits - 1))
            err = v * COS_SIN_REL + ve[i]
            d = v - f
            bad = bad or not (v > 1e-30 and bits < 0x7F800000 and d + err < 0.5 * (up - f)
                              and err - d < 0.5 * (f - down))
        unsafe += bad
        ve[i] = -1.0 if bad else 0.0
    if unsafe:
        for i in range(n_all):
            if ve[i] < 0:
                x = np.float64(flat[i])
                c[i], s[i] = np.float32(math.cos(x)), np.float32(math.sin(x))
    return c.reshape(rows, cols), s.reshape(rows, cols)


@njit(cache=True)
def _social_force(k, track_pos, track_vel, robot, sf_points, sf_target, sf_dir, sf_done, sf_start, sf_v0, sf_respawn,
                  sf_npoints, sf_ends, occ, occ_f, fp, noise, noisy, sees_robot, dt, waypoint_radius, jumped):
    """SocialForceCrowd.advance(k, ...) in the kernels: the states at k dt into row k of the track."""
    pos, vel = track_pos[k - 1], track_vel[k - 1]
    t_prev = (k - 1) * dt
    x, e, desired, found = crowds_kernel.social_force_exponents(
        pos, vel, sf_points, sf_target, sf_done, sf_start, sf_v0, t_prev, robot, sees_robot, occ, occ_f[0],
        occ_f[1], occ_f[2], fp)
    with objmode(ex="float64[:]"):
        ex = np.exp(x)  # numpy's own exp, as the reference's
    new_pos, new_vel, _ = crowds_kernel.social_force_finish(ex, e, desired, found, pos, vel, sf_v0, sees_robot,
                                                            noise, noisy, fp)
    track_pos[k] = new_pos
    track_vel[k] = new_vel
    crowds_kernel.next_waypoints(track_pos[k], track_vel[k], sf_points, sf_target, sf_dir, sf_done, sf_npoints,
                                 sf_ends, sf_respawn, waypoint_radius, jumped)


@njit(cache=True)
def _reactive_step(k, model, track_pos, track_vel, robot, noise_k, crowd_i, crowd_f, jumped, sf_points, sf_target,
                   sf_dir, sf_done, sf_start, sf_v0, sf_respawn, sf_npoints, sf_ends, occ, occ_f, sf_fp, orca_f,
                   orca_i, orca_agents, orca_obst, orca_topo):
    """Step k of a reactive crowd (social force or ORCA, `model`): row k of the track from row
    k - 1, the robot's state (`robot`, read only where the walkers see it) and the step's noise;
    `jumped` says who respawned within it."""
    sees_robot, noisy = crowd_i[1] != 0, crowd_i[2] != 0
    if model == CROWD_SOCIAL_FORCE:
        _social_force(k, track_pos, track_vel, robot, sf_points, sf_target, sf_dir, sf_done, sf_start, sf_v0,
                      sf_respawn, sf_npoints, sf_ends, occ, occ_f, sf_fp, noise_k, noisy, sees_robot, crowd_f[0],
                      crowd_f[1], jumped)
    else:
        orca_kernel.orca_advance(k, track_pos, track_vel, robot, sf_points, sf_target, sf_dir, sf_done, sf_start,
                                 sf_v0, sf_respawn, sf_npoints, sf_ends, noise_k, noisy, sees_robot, crowd_f[0],
                                 crowd_f[1], jumped, orca_f, orca_i, orca_agents, orca_obst, orca_topo)


@njit(cache=True)
def crowd_steps(first, last, track_pos, track_vel, jumped_rows, noise, noise_first, crowd_i, crowd_f, sf_points,
                sf_target, sf_dir, sf_done, sf_start, sf_v0, sf_respawn, sf_npoints, sf_ends, occ, occ_f, sf_fp,
                orca_f, orca_i, orca_agents, orca_obst, orca_topo):
    """Steps first .. last of a reactive crowd that does not see the robot, as :func:`run_loop`
    makes them (:func:`_reactive_step`, the robot's array unread): rows of the track and of
    `jumped_rows`; the noise of step k in row k - noise_first (:mod:`soadwa_cli.sim.crowd_replay`)."""
    model = crowd_i[0]
    noisy = crowd_i[2] != 0
    robot = np.zeros(5)
    for k in range(first, last + 1):
        _reactive_step(k, model, track_pos, track_vel, robot, noise[k - noise_first if noisy else 0], crowd_i,
                       crowd_f, jumped_rows[k], sf_points, sf_target, sf_dir, sf_done, sf_start, sf_v0, sf_respawn,
                       sf_npoints, sf_ends, occ, occ_f, sf_fp, orca_f, orca_i, orca_agents, orca_obst, orca_topo)


@njit(cache=True)
def run_loop(ist, fst, st, par, nav_f, cells_xs, cells_ys, starts, revealed, cells_buf, sense_i, sense_f,
             points, g_start, g_goal, field_flat, table, klimits, k_dt, times32, kcfg, kicfg, kterms, kweights,
             dwa_i, dwa_f, truth_table, truth_occ, t_width, t_height, bounds, geodesic,
             poses, vels, times, clear, rec, rec_v,
             crowd_i, crowd_f, ped_radius, ped_reach, ped_gaps, track_pos, track_vel, sweep, jumped,
             lin_pos, lin_vel, lin_jumped, noise, sf_points, sf_target, sf_dir, sf_done, sf_start, sf_v0,
             sf_respawn, sf_npoints, sf_ends, occ, occ_f, sf_fp, orca_f, orca_i, orca_agents, orca_obst, orca_topo):
    """Run steps from ist[IK] at phase ist[IPHASE] until the episode ends or an event needs the
    caller (module docstring); returns the event. Rows k of poses / vels / times / clear / rec /
    rec_v (v, omega) and of the track are written as in the Python loop."""
    model = crowd_i[0]
    noisy = crowd_i[2] != 0
    P = ped_radius.shape[0]
    radius = dwa_f[8]
    range_m = sense_f[3]
    max_steps = ist[IMAX_STEPS]
    t0 = np.int64(-1)  # the start of the timed span (sensing to the decision), -1: not timing
    while True:
        k = ist[IK]
        phase = ist[IPHASE]
        if phase == PH_SENSE:
            if k >= ist[ISIZE]:
                return EV_GROW
            t0 = _thread_cpu_ns()
            rec[k, R_REVEALED] = 0
            rec[k, R_COMMAND] = 0
            ist[IPHASE] = PH_NAV
            if ist[IUNSEEN] > 0:
                cells = ek.reveal(st[0], st[1], cells_xs, cells_ys, starts, sense_i[0], sense_i[1], sense_i[2] != 0,
                                  sense_i[3], sense_i[4], sense_f[0], sense_f[1], sense_f[2], range_m, revealed)
                m = cells.shape[0]
                if m > 0:
                    ist[IUNSEEN] -= m
                    cells_buf[:m] = cells
                    ist[INCELLS] = m
                    rec[k, R_REVEALED] = 1
                    ist[ILOCAL_NS] += _thread_cpu_ns() - t0
                    return EV_CELLS
            phase = PH_NAV
        if phase == PH_NAV:
            # Navigator.step does nothing unless a recovery is active or a due replan is pending
            ist[IPHASE] = phase = PH_PLAN
            if nav_f[NAV_ON] != 0.0 and (nav_f[NAV_ACTIVE] != 0.0 or (
                    nav_f[NAV_PENDING] != 0.0 and times[k - 1] - nav_f[NAV_LAST_REPLAN] >= nav_f[NAV_PERIOD] - 1e-9)):
                if t0 >= 0:  # the navigator is not timed (as in the Python loop)
                    ist[ILOCAL_NS] += _thread_cpu_ns() - t0
                return EV_NAV  # the caller sets the phase: PH_PLAN, or PH_CROWD with a recovery's command
        if phase == PH_PLAN:
            if t0 < 0:  # resumed after an event
                t0 = _thread_cpu_ns()
            x, y, theta, v0, w0 = st[0], st[1], st[2], st[ST_V], st[ST_W]
            if P > 0:
                pos, vel, rad = ek.in_range(track_pos[k - 1], track_vel[k - 1], ped_radius, x, y, range_m)
            else:
                pos, vel, rad = track_pos[k - 1], track_pos[k - 1], ped_radius
            if dwa_i[4] == 1:
                i = ek.waypoint_index(points, ist[IWIDX], x, y, dwa_f[4], True, field_flat, dwa_i[5], dwa_i[6],
                                      dwa_f[5], dwa_f[6], dwa_f[7], radius)
                ist[IWIDX] = i
                start, goal = points[i - 1], points[i]
            else:
                start, goal = g_start, g_goal
            rec[k, R_WIDX] = ist[IWIDX]
            v, w, heading = dwa_kernel.window_samples(v0, w0, theta, klimits, dwa_f[0], dwa_i[0], dwa_i[1], k_dt)
            cos_h, sin_h = heading_cos_sin(heading)
            status, dv, dw, braking, n_ok, exs, exy = dwa_kernel.dwa_step(
                v, w, cos_h, sin_h, times32, x, y, theta, v0, w0, goal, start, table, 0, 0, dwa_f[1], dwa_f[2],
                dwa_f[3], dwa_i[2], dwa_i[3], pos, vel, rad, kcfg, kicfg, kterms, kweights)
            ist[ILOCAL_NS] += _thread_cpu_ns() - t0
            t0 = -1
            ist[IPHASE] = PH_DECIDED
            if status != 0:
                return EV_REFERENCE  # the caller writes the reference's decision
            fst[FDV], fst[FDW] = dv, dw
            ist[IDBRAKE], ist[IDADM], ist[IDEXS], ist[IDEXY] = braking, n_ok, exs, exy
            phase = PH_DECIDED
        if phase == PH_DECIDED:
            ist[IBRAKING] += ist[IDBRAKE]
            ist[ISCORED] += ist[IDADM]
            ist[IEXS] += ist[IDEXS]
            ist[IEXY] += ist[IDEXY]
            rec[k, R_BRAKING], rec[k, R_ADMISSIBLE] = ist[IDBRAKE], ist[IDADM]
            rec[k, R_EXS], rec[k, R_EXY] = ist[IDEXS], ist[IDEXY]
            rec_v[k, 0], rec_v[k, 1] = fst[FDV], fst[FDW]
            ist[IPHASE] = phase = PH_CROWD
        if phase == PH_CROWD:
            if model == CROWD_LINEAR:
                j = k - ist[ICHUNK_FIRST]
                if j >= ist[ICHUNK_LEN]:
                    return EV_CROWD
                track_pos[k] = lin_pos[j]
                track_vel[k] = lin_vel[j]
                jumped[:] = lin_jumped[j]
            elif model == CROWD_SOCIAL_FORCE or model == CROWD_ORCA:
                j = k - ist[INOISE_FIRST]
                if noisy and j >= ist[INOISE_LEN]:
                    return EV_NOISE
                speed = st[ST_V]
                robot = np.array([st[0], st[1], speed * math.cos(st[2]), speed * math.sin(st[2]), radius])
                _reactive_step(k, model, track_pos, track_vel, robot, noise[j if noisy else 0], crowd_i, crowd_f,
                               jumped, sf_points, sf_target, sf_dir, sf_done, sf_start, sf_v0, sf_respawn,
                               sf_npoints, sf_ends, occ, occ_f, sf_fp, orca_f, orca_i, orca_agents, orca_obst,
                               orca_topo)
            ist[IPHASE] = phase = PH_ADVANCE
        if phase == PH_ADVANCE:
            # the sweep of every walker starts where it was (where it respawned, if it did)
            for p in range(P):  # indices, not a row view per walker (a view costs its reference counts)
                row = k if jumped[p] else k - 1
                sweep[p, 0], sweep[p, 1] = track_pos[row, p, 0], track_pos[row, p, 1]
            best_before = st[ek.ST_BEST_PROGRESS]
            status, hit = ek.advance(k, fst[FDV], fst[FDW], par, st, truth_table, truth_occ, t_width, t_height,
                                     bounds, sweep, track_pos[k], ped_reach, ped_gaps, geodesic, poses, vels, times,
                                     clear)
            st[ST_V], st[ST_W] = fst[FDV], fst[FDW]
            ist[ISTATUS], ist[IHIT] = status, hit
            ist[IPHASE] = PH_END
            if nav_f[NAV_AWAITING] != 0.0 and st[ek.ST_BEST_PROGRESS] != best_before:
                return EV_PROGRESS  # Navigator.on_progress: a recovery freed the robot
        # PH_END
        if ist[ISTATUS] != ek.CONTINUE or k >= max_steps:
            return EV_DONE
        ist[IK] = k + 1
        ist[IPHASE] = PH_SENSE
