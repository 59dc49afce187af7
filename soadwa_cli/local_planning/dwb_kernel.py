"""One DWB control step compiled: :meth:`DWBController.step_reference` in numba, in one call.

Import this module only through :class:`soadwa_cli.local_planning.dwb.DWBController` (it imports
numba). :func:`dwb_step` repeats the reference's parts in loops (the plan's transform, RotateToGoal's
window, the map-grid critics' grids, the twists, every trajectory and critic, the first legal
minimum of the total), with the same float operations in the same order where a discrete result
rests on them (indices, twists, cells). Where its arithmetic differs:

* the headings' cos / sin come from rotations by (cos, sin) of omega dt, made once per yaw rate
  and number of steps (:func:`_column`), and a pose is x + v dt sum_{j<k} cos theta_j, not the
  sequential sum of v cos(theta_j) dt: a few ulp apart, within the kernels' contract;
* exp, hypot, atan2, cos, sin are the C library's (numpy's may be its SIMD versions, an ulp apart);
* PathDist's grid is flooded in two passes (the exact Manhattan distance transform of the grid:
  forward min(v, left + 1, below + 1), backward min(v, right + 1, above + 1)) instead of the
  reference's minimum over the seeds: the same integers;
* a pedestrian is skipped when it is farther from the robot than any trajectory reaches plus
  max(inflation radius, robot radius) plus the robot radius: it cannot lower a distance below
  the inflation radius or the radius at any pose, so no cost or legality changes;
* the distance at the poses is looked up only where it can matter: the table is 1-Lipschitz over
  the cell centres (as the DWA kernel relies on), a pose lies within |v| sim_time of the start, so
  the start's distance less that and a margin (4 cells + 1 mm) bounds a trajectory's from below:
  above r no pose is illegal (only the last pose's cost is read), above R every cost is 0; and a
  start far enough from the local grid's edges puts every pose on it (no pose before the last is
  then visited, with the default aggregations).

Distance-field look-ups read the table block of :meth:`DistanceField.block` with the index maths of
:meth:`DistanceField.__call__` on float64 points (float32 origin and inverse spacing); a point
outside the block returns status :data:`OUTSIDE`, and the caller runs the reference.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.local_planning import dwb_critics as dc

EPSILON, GENERATORS = dc.ITERATOR_EPSILON, dc.GENERATORS
# fcfg (float64) and icfg (int64) layouts
(X, Y, THETA, V0, W0, ACC_TIME, SIM_TIME, TIME_GRAN, LIN_GRAN, ANG_GRAN, MIN_VX, MAX_VX, MAX_VTH, MIN_SPEED_XY,
 MAX_SPEED_XY, MIN_SPEED_TH, ACC_X, DECEL_X, ACC_TH, DECEL_TH, RADIUS, INFL, KSCALE, RES, ORIGIN_X, ORIGIN_Y,
 PRUNE_DIST, FWD_PRUNE_DIST, GOAL_YAW, XY_TOL, PATH_LEN_TOL, STOPPED_V, PA_FPD, GA_FPD, SLOWING, LOOKAHEAD,
 PF_PENALTY, PF_STRAFE_X, PF_STRAFE_TH, PF_THETA_SCALE, FIELD_X0, FIELD_Y0, FIELD_INV) = range(43)
(NX, NTH, SIZE, BY_TIME, INCLUDE_LAST, RAMP, LIMIT_CMD, PRUNE_PLAN, SHORTEN, IN_WINDOW, ROTATING, X_POS, X_NEG,
 TH_POS, TH_NEG, AGG_GA, AGG_PA, AGG_GD, AGG_PD, SUM_BASE, SUM_FOOT) = range(21)
BASE, FOOT, GA, PA, GD, PD, RTG, OSC, TWIRL, PF = range(10)  # dwb_critics.CRITICS order
OUTSIDE = 3  # a look-up fell outside the table block


@njit(cache=True, no_cpython_wrapper=True)
def _project(v0, accel, decel, dt, target):
    if v0 < target:
        return min(target, v0 + accel * dt)
    return max(target, v0 + decel * dt)


@njit(cache=True, no_cpython_wrapper=True)
def _one_d(current, vmin, vmax, accel, decel, acc_time, n):
    """dwb.one_d_samples: the OneDVelocityIterator's values (counted, then written)."""
    current = min(max(current, vmin), vmax)
    hi = _project(current, accel, decel, acc_time, vmax)
    lo = _project(current, accel, decel, acc_time, vmin)
    inc = 1.0 if abs(lo - hi) < EPSILON else (hi - lo) / max(1, max(2, n) - 1)
    out = np.empty(0)
    for fill in range(2):
        cur, return_zero, zero_now, count = lo, True, False, 0
        while not cur > hi + EPSILON:
            if fill:
                out[count] = 0.0 if zero_now else cur
            count += 1
            if return_zero and cur < 0.0 and cur + inc > 0.0 and cur + inc <= hi + EPSILON:
                zero_now, return_zero = True, False
            else:
                cur += inc
                zero_now = False
        if not fill:
            out = np.empty(count)
    return out


@njit(cache=True, no_cpython_wrapper=True)
def _cell(x, y, ox, oy, res, size):
    """dwb_critics.LocalGrid.cells of one point: (mx, my), (-1, -1) off the grid."""
    if x < ox or y < oy:
        return -1, -1
    fx, fy = (x - ox) / res, (y - oy) / res
    if not (fx < size and fy < size):
        return -1, -1
    return int(fx), int(fy)


@njit(cache=True, no_cpython_wrapper=True)
def _adjust(px, py, res):
    """dwb.adjust_plan_resolution (counted, then written)."""
    n = px.size
    min_sq = res * res * 4.0
    ax, ay = np.empty(0), np.empty(0)
    for fill in range(2):
        if fill:
            ax[0] = px[0]
            ay[0] = py[0]
        count = 1
        lx, ly = px[0], py[0]
        for i in range(1, n):
            sq = (px[i] - lx) * (px[i] - lx) + (py[i] - ly) * (py[i] - ly)
            if sq > min_sq:
                steps = int((math.sqrt(sq) - math.sqrt(min_sq)) / res) - 1
                if steps > 1:
                    dx, dy = (px[i] - lx) / steps, (py[i] - ly) / steps
                    for j in range(1, steps):
                        if fill:
                            ax[count] = lx + j * dx
                            ay[count] = ly + j * dy
                        count += 1
            if fill:
                ax[count] = px[i]
                ay[count] = py[i]
            count += 1
            lx, ly = px[i], py[i]
        if not fill:
            ax, ay = np.empty(count), np.empty(count)
    return ax, ay


@njit(cache=True, no_cpython_wrapper=True)
def _seed_walk(ax, ay, ox, oy, res, size, grid):
    """dwb.plan_seeds: 0 into `grid` at PathDist's seeds; GoalDist's cell or (-1, -1); the seeds' box."""
    gx, gy, x_lo, x_hi, y_lo, y_hi = -1, -1, size, -1, size, -1
    for i in range(ax.size):
        mx, my = _cell(ax[i], ay[i], ox, oy, res, size)
        if mx >= 0:
            gx, gy = mx, my
            x_lo, x_hi, y_lo, y_hi = min(x_lo, mx), max(x_hi, mx), min(y_lo, my), max(y_hi, my)
            if grid.size:
                grid[my, mx] = 0.0
        elif gx >= 0:
            break
    return gx, gy, x_lo, x_hi, y_lo, y_hi


@njit(cache=True)
def manhattan_flood(grid, x_lo, x_hi, y_lo, y_hi):
    """The exact Manhattan distance transform in place over cells x_lo..x_hi, y_lo..y_hi (two passes):
    exact there when the box holds every seed (a monotone path between two of its cells stays in it)."""
    for my in range(y_lo, y_hi + 1):
        for mx in range(x_lo, x_hi + 1):
            if mx > x_lo:
                grid[my, mx] = min(grid[my, mx], grid[my, mx - 1] + 1.0)
            if my > y_lo:
                grid[my, mx] = min(grid[my, mx], grid[my - 1, mx] + 1.0)
    for my in range(y_hi, y_lo - 1, -1):
        for mx in range(x_hi, x_lo - 1, -1):
            if mx < x_hi:
                grid[my, mx] = min(grid[my, mx], grid[my, mx + 1] + 1.0)
            if my < y_hi:
                grid[my, mx] = min(grid[my, mx], grid[my + 1, mx] + 1.0)


@njit(cache=True, no_cpython_wrapper=True)
def _field_at(px, py, table, r0, c0, fx0, fy0, finv, rows, cols):
    """DistanceField.__call__ at one float64 point, read from the table block; NaN outside it."""
    ix = min(max(int((px - fx0) * finv), 0), cols - 1) - c0
    iy = min(max(int((py - fy0) * finv), 0), rows - 1) - r0
    if ix < 0 or iy < 0 or ix >= table.shape[1] or iy >= table.shape[0]:
        return np.nan
    return np.float64(table[iy, ix])


@njit(cache=True, no_cpython_wrapper=True)
def _column(col, b, th, cos_th, sin_th, w, dt, steps):
    """The headings of yaw rate w over `steps` steps of dt: col[b] = (sum_{j<k} cos theta_j,
    sum_{j<k} sin theta_j, cos theta_k, sin theta_k, theta_k) for k = 0 .. steps, theta_k summed
    as the reference sums it, cos / sin by rotations of w dt."""
    cd, sd = math.cos(w * dt), math.sin(w * dt)
    cum_c, cum_s, c, s, yaw = 0.0, 0.0, cos_th, sin_th, th
    for k in range(steps + 1):
        col[b, 0, k] = cum_c
        col[b, 1, k] = cum_s
        col[b, 2, k] = c
        col[b, 3, k] = s
        col[b, 4, k] = yaw
        cum_c += c
        cum_s += s
        yaw += w * dt
        c, s = c * cd - s * sd, s * cd + c * sd


@njit(cache=True, no_cpython_wrapper=True)
def _cost(d, r, big_r, k):
    """dwb_critics.costmap_cost of one distance."""
    if d <= 0.0:
        return 254.0
    if d <= r:
        return 253.0
    if d <= big_r:
        return min(float(math.trunc(252.0 * math.exp(-k * (d - r)))), 252.0)
    return 0.0


@njit(cache=True, no_cpython_wrapper=True)
def _aggregate(score, value, mode):
    """map_grid.cpp's aggregation (0 last, 1 sum, 2 product)."""
    if mode == 0:
        return value
    if mode == 1:
        return score + value
    return score * value if score > 0 else score


@njit(cache=True)
def dwb_step(plan, fcfg, icfg, order, eff, table, r0, c0, rows, cols, ped_pos, ped_rad):
    """:meth:`DWBController.step_reference`'s tuple (status :data:`OUTSIDE`: run the reference)."""
    x, y, th, v0, w0 = fcfg[X], fcfg[Y], fcfg[THETA], fcfg[V0], fcfg[W0]
    res, ox, oy, size = fcfg[RES], fcfg[ORIGIN_X], fcfg[ORIGIN_Y], icfg[SIZE]
    in_window, rotating = icfg[IN_WINDOW] != 0, icfg[ROTATING] != 0
    # --- the plan (dwb.transform_plan)
    n = plan.shape[0]
    dist_thr = size * res / 2.0
    start_thr = min(dist_thr, fcfg[PRUNE_DIST]) if icfg[PRUNE_PLAN] != 0 else dist_thr
    end_thr = min(dist_thr, fcfg[FWD_PRUNE_DIST]) if icfg[SHORTEN] != 0 else dist_thr
    cum, prune_point = 0.0, n
    for i in range(n - 1):
        cum += math.hypot(plan[i + 1, 0] - plan[i, 0], plan[i + 1, 1] - plan[i, 1])
        if cum > fcfg[PRUNE_DIST]:
            prune_point = i + 1
            break
    begin = prune_point
    for i in range(prune_point):
        if math.hypot(plan[i, 0] - x, plan[i, 1] - y) < start_thr:
            begin = i
            break
    end = n
    for i in range(begin, n):
        if math.hypot(plan[i, 0] - x, plan[i, 1] - y) > end_thr:
            end = i
            break
    if end <= begin:
        return 2, 0.0, 0.0, begin, in_window, rotating, 0, 0.0
    gx, gy = plan[n - 1, 0], plan[n - 1, 1]
    # --- RotateToGoal::prepare
    dxy_sq = (x - gx) * (x - gx) + (y - gy) * (y - gy)
    path_length = 0.0
    for i in range(begin, end - 1):
        path_length += math.hypot(plan[i + 1, 0] - plan[i, 0], plan[i + 1, 1] - plan[i, 1])
    tol, stopped = fcfg[XY_TOL], fcfg[STOPPED_V]
    in_window = in_window or (dxy_sq <= tol * tol and path_length <= fcfg[PATH_LEN_TOL])
    speed_sq = v0 * v0
    rotating = rotating or (in_window and speed_sq <= stopped * stopped)
    # --- the map-grid critics' grids
    lx = plan[begin:end, 0].copy()
    ly = plan[begin:end, 1].copy()
    unreachable = float(size * size + 1)
    path_grid = np.full((size, size), unreachable)
    ax, ay = _adjust(lx, ly, res)
    goal_mx, goal_my, sx_lo, sx_hi, sy_lo, sy_hi = _seed_walk(ax, ay, ox, oy, res, size, path_grid)
    angle = math.atan2(gy - y, gx - x)
    lx[-1] += fcfg[GA_FPD] * math.cos(angle)
    ly[-1] += fcfg[GA_FPD] * math.sin(angle)
    ax, ay = _adjust(lx, ly, res)
    align_mx, align_my, _, _, _, _ = _seed_walk(ax, ay, ox, oy, res, size, np.empty((0, 0)))
    # --- the twists (dwb.twist_samples)
    xs = _one_d(v0, fcfg[MIN_VX], fcfg[MAX_VX], fcfg[ACC_X], fcfg[DECEL_X], fcfg[ACC_TIME], icfg[NX])
    ths = _one_d(w0, -fcfg[MAX_VTH], fcfg[MAX_VTH], fcfg[ACC_TH], fcfg[DECEL_TH], fcfg[ACC_TIME], icfg[NTH])
    if xs.size == 0 or ths.size == 0:
        return 1, 0.0, 0.0, begin, in_window, rotating, 0, 0.0
    feps = 1.1920928955078125e-07
    max_sxy, min_sxy, min_sth = fcfg[MAX_SPEED_XY], fcfg[MIN_SPEED_XY], fcfg[MIN_SPEED_TH]
    r, big_r, k_scale = fcfg[RADIUS], fcfg[INFL], fcfg[KSCALE]
    sim_time = fcfg[SIM_TIME]
    # pedestrians that can matter (module docstring)
    reach = max(abs(v0), max(abs(xs[0]), abs(xs[-1]))) * sim_time
    if goal_mx >= 0:  # PathDist's grid over the seeds and every cell a pose or forward point can read
        mx0, my0 = _cell(x, y, ox, oy, res, size)
        span = int(math.ceil((reach + max(fcfg[PA_FPD], fcfg[GA_FPD])) / res)) + 2
        manhattan_flood(path_grid, max(0, min(sx_lo, mx0 - span)), min(size - 1, max(sx_hi, mx0 + span)),
                        max(0, min(sy_lo, my0 - span)), min(size - 1, max(sy_hi, my0 + span)))
    near = np.empty(ped_rad.size, np.int64)
    n_near = 0
    for p in range(ped_rad.size):
        if math.hypot(x - ped_pos[p, 0], y - ped_pos[p, 1]) - ped_rad[p] - reach <= max(big_r, r) + r + 1e-6:
            near[n_near] = p
            n_near += 1
    need_base, need_foot = eff[BASE] != 0.0, eff[FOOT] != 0.0
    need_pd, need_gd, need_pa, need_ga = eff[PD] != 0.0, eff[GD] != 0.0, eff[PA] != 0.0, eff[GA] != 0.0
    agg_pd, agg_gd, agg_pa, agg_ga = icfg[AGG_PD], icfg[AGG_GD], icfg[AGG_PA], icfg[AGG_GA]
    big = float(size * size)
    pa_fpd, ga_fpd = fcfg[PA_FPD], fcfg[GA_FPD]
    fx0, fy0, finv = fcfg[FIELD_X0], fcfg[FIELD_Y0], fcfg[FIELD_INV]
    # Lower bounds of the distance at the poses: the table is 1-Lipschitz over the cell centres
    # (module docstring), a pose of a trajectory of speeds up to |v| lies within |v| sim_time of the
    # start, and `lip` covers the cells' offsets and float32 rounding. A trajectory whose bound from
    # the field is above r needs no look-up of the field before its last pose (nor one from a
    # pedestrian whose own bound is above r); above R (R + r for the outline) the last cost is 0.
    lip = 4.0 / finv + 1e-3 + 1e-6 * (abs(x) + abs(y) + 100.0)
    obstacles = need_base or need_foot
    start_field = np.inf
    if obstacles:
        start_field = _field_at(x, y, table, r0, c0, fx0, fy0, finv, rows, cols)
        if start_field != start_field:
            return OUTSIDE, 0.0, 0.0, begin, in_window, rotating, 0, 0.0
    sums = (need_base and icfg[SUM_BASE] != 0) or (need_foot and icfg[SUM_FOOT] != 0)
    free_above = big_r + (r if need_foot else 0.0)
    # every pose's cell, outline box and forward points are on the grid when the start is far enough
    # from its edges: then only the last pose needs them (aggregation "last")
    ext = max(r if need_foot else 0.0, max(pa_fpd if need_pa else 0.0, ga_fpd if need_ga else 0.0))
    edge = min(min(x - ox, ox + size * res - x), min(y - oy, oy + size * res - y))
    cells_every_pose = ((need_pd and agg_pd != 0) or (need_gd and agg_gd != 0) or (need_pa and agg_pa != 0)
                        or (need_ga and agg_ga != 0) or sums)
    relevant = np.empty(n_near, np.int64)  # the pedestrians that may make a pose of this trajectory illegal
    cos_th, sin_th = math.cos(th), math.sin(th)
    ramp = icfg[RAMP] != 0
    limit_cmd = icfg[LIMIT_CMD] != 0
    acc_x, decel_x, acc_th, decel_th = fcfg[ACC_X], fcfg[DECEL_X], fcfg[ACC_TH], fcfg[DECEL_TH]
    look = fcfg[LOOKAHEAD]
    sum_base, sum_foot = icfg[SUM_BASE] != 0, icfg[SUM_FOOT] != 0
    raw = np.zeros(10)
    best_total, best_v, best_w, n_legal = 0.0, 0.0, 0.0, 0
    # per yaw rate: the steps its headings were made for, and (cumulative cos, cumulative sin, cos,
    # sin, yaw) of the poses (not for the Standard generator's ramp, which integrates each trajectory)
    n_max = int(math.ceil(max(max(abs(xs[0]), abs(xs[-1])) * sim_time / fcfg[LIN_GRAN],
                              max(abs(ths[0]), abs(ths[-1])) * sim_time / fcfg[ANG_GRAN]))) + 2
    if icfg[BY_TIME]:
        n_max = int(math.ceil(sim_time / fcfg[TIME_GRAN])) + 2
    col = np.empty((ths.size, 5, n_max + 1))
    col_n = np.full(ths.size, -1, np.int64)
    for a in range(xs.size):
        for b in range(ths.size):
            cx, cth = xs[a], ths[b]
            sq = cx * cx
            if max_sxy >= 0.0 and sq > max_sxy * max_sxy + feps:
                continue
            if (min_sxy >= 0.0 and sq + feps < min_sxy * min_sxy and min_sth >= 0.0
                    and abs(cth) + feps < min_sth):
                continue
            if sq == 0.0 and cth == 0.0:
                continue
            # --- the trajectory (dwb.time_steps, dwb.generate_trajectories), critic by critic
            if icfg[BY_TIME]:
                steps = max(int(math.ceil(sim_time / fcfg[TIME_GRAN])), 1)
            else:
                steps = max(int(math.ceil(max(abs(cx) * sim_time / fcfg[LIN_GRAN],
                                              abs(cth) * sim_time / fcfg[ANG_GRAN]))), 1)
            dt = sim_time / steps
            count = steps + 1 + icfg[INCLUDE_LAST]
            traj_reach = (max(abs(cx), abs(v0)) if ramp else abs(cx)) * sim_time
            fast = not cells_every_pose and edge - traj_reach - ext > 1e-6
            if not ramp and col_n[b] != steps:  # this yaw rate's headings over `steps` steps
                _column(col, b, th, cos_th, sin_th, cth, dt, steps)
                col_n[b] = steps
            vdt = cx * dt
            # the bounds about the start, or tighter about the middle pose m (no pose is more than
            # (steps - m) |v| dt of path from it)
            centre_field, centre_x, centre_y, around = start_field, x, y, traj_reach
            if obstacles and not ramp:
                m = steps // 2
                mid_x, mid_y = x + vdt * col[b, 0, m], y + vdt * col[b, 1, m]
                mid_field = _field_at(mid_x, mid_y, table, r0, c0, fx0, fy0, finv, rows, cols)
                if mid_field == mid_field:
                    centre_field, centre_x, centre_y, around = mid_field, mid_x, mid_y, (steps - m) * abs(vdt)
            lower = centre_field - around - lip
            n_rel = 0
            for q in range(n_near):
                p = near[q]
                ped_lower = math.hypot(centre_x - ped_pos[p, 0], centre_y - ped_pos[p, 1]) - ped_rad[p] - around - 1e-6
                lower = min(lower, ped_lower)
                if not ped_lower > r:
                    relevant[n_rel] = q
                    n_rel += 1
            field_safe = centre_field - around - lip > r
            free = obstacles and lower > free_above
            check_all = obstacles and (not lower > r or (sums and not free))
            px, py, yaw = x, y, th
            c, s = cos_th, sin_th
            vel_x, vel_th = v0, w0
            cmd_x, cmd_th = cx, cth
            turn_w, cd, sd = np.nan, 1.0, 0.0
            legal = True
            raw[BASE], raw[FOOT] = 0.0, 0.0
            raw[PD], raw[GD] = (1.0 if agg_pd == 2 else 0.0), (1.0 if agg_gd == 2 else 0.0)
            raw[PA], raw[GA] = (1.0 if agg_pa == 2 else 0.0), (1.0 if agg_ga == 2 else 0.0)
            la_yaw, prev_yaw = th, th
            kk = -1
            while kk < count - 1:
                kk += 1
                if 0 < kk <= steps:
                    if ramp:
                        vel_x = _project(vel_x, acc_x, decel_x, dt, cx)
                        vel_th = _project(vel_th, acc_th, decel_th, dt, cth)
                        if kk == 1 and limit_cmd:
                            cmd_x, cmd_th = vel_x, vel_th
                        px += vel_x * c * dt
                        py += vel_x * s * dt
                        prev_yaw = yaw
                        yaw += vel_th * dt
                        if vel_th != turn_w:  # the rotation of this step's heading change
                            turn_w = vel_th
                            cd, sd = math.cos(vel_th * dt), math.sin(vel_th * dt)
                        c, s = c * cd - s * sd, s * cd + c * sd
                    else:  # the column's headings: pose k at x + v dt sum_{j<k} cos(theta_j)
                        px, py = x + vdt * col[b, 0, kk], y + vdt * col[b, 1, kk]
                        c, s, prev_yaw, yaw = col[b, 2, kk], col[b, 3, kk], col[b, 4, kk - 1], col[b, 4, kk]
                    if look >= 0.0 and (kk - 1) * dt <= look < kk * dt:
                        la_yaw = prev_yaw + (yaw - prev_yaw) * ((look - (kk - 1) * dt) / dt)
                if fast and not ramp and not check_all and look < 0.0 and kk < count - 1:
                    # nothing to check before the last pose: straight to it
                    px, py = x + vdt * col[b, 0, steps], y + vdt * col[b, 1, steps]
                    c, s, yaw = col[b, 2, steps], col[b, 3, steps], col[b, 4, steps]
                    kk = count - 2
                    continue
                last = kk == count - 1
                if fast and not last:  # on the grid (above): only the obstacle critics' legality
                    if check_all:
                        d = np.inf
                        if not field_safe:
                            d = _field_at(px, py, table, r0, c0, fx0, fy0, finv, rows, cols)
                            if d != d:
                                return OUTSIDE, 0.0, 0.0, begin, in_window, rotating, 0, 0.0
                        for q in range(n_rel):
                            p = near[relevant[q]]
                            dx, dy = px - ped_pos[p, 0], py - ped_pos[p, 1]
                            d = min(d, math.sqrt(dx * dx + dy * dy) - ped_rad[p])
                        if d <= r:
                            legal = False
                            break
                    continue
                mx, my = _cell(px, py, ox, oy, res, size)
                if (need_base or need_pd or need_gd) and mx < 0:
                    legal = False
                    break
                if need_foot:
                    fa, _ = _cell(px - r, py - r, ox, oy, res, size)
                    fc, _ = _cell(px + r, py + r, ox, oy, res, size)
                    if fa < 0 or fc < 0:
                        legal = False
                        break
                if obstacles and (check_all or (last and not free)):
                    d = np.inf
                    if mx >= 0:
                        d = _field_at(px, py, table, r0, c0, fx0, fy0, finv, rows, cols)
                        if d != d:
                            return OUTSIDE, 0.0, 0.0, begin, in_window, rotating, 0, 0.0
                    for q in range(n_near):
                        p = near[q]
                        dx, dy = px - ped_pos[p, 0], py - ped_pos[p, 1]
                        d = min(d, math.sqrt(dx * dx + dy * dy) - ped_rad[p])
                    if d <= r:  # BaseObstacle: inscribed or lethal; ObstacleFootprint: lethal on the outline
                        legal = False
                        break
                    if need_base and (last or sum_base):
                        cost = _cost(d, r, big_r, k_scale)
                        raw[BASE] = raw[BASE] + cost if sum_base else cost
                    if need_foot and (last or sum_foot):
                        cost = _cost(d - r, r, big_r, k_scale)
                        raw[FOOT] = raw[FOOT] + cost if sum_foot else cost
                if need_pd:
                    g = path_grid[my, mx]
                    if g >= big:
                        legal = False
                        break
                    raw[PD] = _aggregate(raw[PD], g, agg_pd)
                if need_gd:
                    if goal_mx < 0:
                        legal = False
                        break
                    raw[GD] = _aggregate(raw[GD], float(abs(mx - goal_mx) + abs(my - goal_my)), agg_gd)
                if need_pa and (last or agg_pa != 0):
                    fmx, fmy = _cell(px + pa_fpd * c, py + pa_fpd * s, ox, oy, res, size)
                    if fmx < 0:
                        legal = False
                        break
                    raw[PA] = _aggregate(raw[PA], path_grid[fmy, fmx], agg_pa)
                if need_ga and (last or agg_ga != 0):
                    fmx, fmy = _cell(px + ga_fpd * c, py + ga_fpd * s, ox, oy, res, size)
                    if fmx < 0:
                        legal = False
                        break
                    value = unreachable if align_mx < 0 else float(abs(fmx - align_mx) + abs(fmy - align_my))
                    raw[GA] = _aggregate(raw[GA], value, agg_ga)
            if not legal:
                continue
            if look >= 0.0 and look >= steps * dt:
                la_yaw = yaw
            if look >= 0.0 and look <= 0.0:
                la_yaw = th
            end_yaw = yaw if look < 0.0 else la_yaw
            # --- the velocity critics
            raw[RTG] = 0.0
            if in_window:
                err = abs((fcfg[GOAL_YAW] - end_yaw + math.pi) % (2 * math.pi) - math.pi)  # dwb_critics.angle_between
                if not rotating:
                    v_sq = cmd_x * cmd_x
                    if eff[RTG] != 0.0 and not v_sq < speed_sq:
                        continue
                    raw[RTG] = v_sq * fcfg[SLOWING] + err
                else:
                    if eff[RTG] != 0.0 and abs(cmd_x) != 0.0:
                        continue
                    raw[RTG] = err
            if eff[OSC] != 0.0 and ((icfg[X_POS] != 0 and cmd_x < 0.0) or (icfg[X_NEG] != 0 and cmd_x > 0.0)
                                    or (icfg[TH_POS] != 0 and cmd_th < 0.0) or (icfg[TH_NEG] != 0 and cmd_th > 0.0)):
                continue
            raw[OSC] = 0.0
            raw[TWIRL] = abs(cmd_th)
            turn = abs(cmd_th)
            if cmd_x < 0.0 or (cmd_x < fcfg[PF_STRAFE_X] and turn < fcfg[PF_STRAFE_TH]):
                raw[PF] = fcfg[PF_PENALTY]
            else:
                raw[PF] = turn * fcfg[PF_THETA_SCALE]
            total = 0.0  # + the first term: that term (dwb_critics.weighted_score)
            for q in range(order.size):
                if eff[order[q]] != 0.0:
                    total += eff[order[q]] * raw[order[q]]
            if n_legal == 0 or total < best_total:
                best_total, best_v, best_w = total, cmd_x, cmd_th
            n_legal += 1
    if n_legal == 0:
        return 1, 0.0, 0.0, begin, in_window, rotating, 0, 0.0
    return 0, best_v, best_w, begin, in_window, rotating, n_legal, best_total


_AGG = {name: i for i, name in enumerate(dc.AGGREGATIONS)}


def _constants(ctrl, obs):
    """The inputs that stay the same over an episode: fcfg and icfg templates, scales, order."""
    o = ctrl.options
    robot = obs.robot
    kin = ctrl.kinematics(robot)
    field = obs.static_clearance
    res = o["local_costmap_resolution"]
    size = int(round(o["local_costmap_width"] / res))
    ramp = o["trajectory_generator_name"] == GENERATORS[1]
    fcfg = np.array([  # in the layout's order; 0: set each step (run)
        0, 0, 0, 0, 0, ctrl._acc_time(obs), o["sim_time"], o["time_granularity"], o["linear_granularity"],
        o["angular_granularity"], kin["min_vel_x"], kin["max_vel_x"], kin["max_vel_theta"], kin["min_speed_xy"],
        kin["max_speed_xy"], kin["min_speed_theta"], kin["acc_lim_x"], kin["decel_lim_x"], kin["acc_lim_theta"],
        kin["decel_lim_theta"], robot.radius_m, o["inflation_radius"], o["cost_scaling_factor"], res, 0, 0,
        o["prune_distance"], o["forward_prune_distance"], 0, o["xy_goal_tolerance"], o["path_length_tolerance"],
        o["trans_stopped_velocity"], o["PathAlign_forward_point_distance"], o["GoalAlign_forward_point_distance"],
        o["RotateToGoal_slowing_factor"], o["RotateToGoal_lookahead_time"], o["PreferForward_penalty"],
        o["PreferForward_strafe_x"], o["PreferForward_strafe_theta"], o["PreferForward_theta_scale"],
        np.float32(field.x0), np.float32(field.y0), np.float32(field.inv_h)], np.float64)
    icfg = np.array([
        o["vx_samples"], o["vtheta_samples"], size, o["discretize_by_time"], o["include_last_point"], ramp,
        ramp and o["limit_vel_cmd_in_traj"], o["prune_plan"], o["shorten_transformed_plan"], 0, 0, 0, 0, 0, 0,
        _AGG[o["GoalAlign_aggregation_type"]], _AGG[o["PathAlign_aggregation_type"]],
        _AGG[o["GoalDist_aggregation_type"]], _AGG[o["PathDist_aggregation_type"]], o["BaseObstacle_sum_scores"],
        o["ObstacleFootprint_sum_scores"]], np.int64)
    eff = np.zeros(len(dc.CRITICS))
    for name in o["critics"]:
        eff[dc.CRITICS.index(name)] = dc.effective_scale(name, o[f"{name}_scale"], res)
    order = np.array([dc.CRITICS.index(name) for name in o["critics"]], np.int64)
    return fcfg, icfg, eff, order, size


def run(ctrl, obs):
    """:func:`dwb_step` on this observation and the controller's state, or None: run the reference."""
    o = ctrl.options
    field = obs.static_clearance
    key = (obs.robot, obs.dt, field.x0, field.y0, field.inv_h)
    cached = getattr(ctrl, "_kernel_constants", None)
    if cached is None or cached[0] != key:
        cached = ctrl._kernel_constants = (key, *_constants(ctrl, obs))
    _, fcfg0, icfg0, eff0, order, size = cached
    x, y, th = (float(c) for c in obs.pose)
    res = fcfg0[RES]
    half = size * res / 2
    ox, oy = math.floor((x - half) / res) * res, math.floor((y - half) / res) * res  # dwb_critics.LocalGrid.around
    margin = obs.robot.radius_m + 2 * field.h + 1e-6
    extent = size * res
    block = field.block(ox - margin, ox + extent + margin, oy - margin, oy + extent + margin)
    if block is None:
        return None
    table, r0, c0 = block
    plan = ctrl._plan
    gx, gy = float(plan[-1, 0]), float(plan[-1, 1])
    fcfg = fcfg0.copy()
    fcfg[X], fcfg[Y], fcfg[THETA] = x, y, th
    fcfg[V0], fcfg[W0] = float(obs.velocity[0]), float(obs.velocity[1])
    fcfg[ORIGIN_X], fcfg[ORIGIN_Y], fcfg[GOAL_YAW] = ox, oy, ctrl.goal_yaw
    icfg = icfg0.copy()
    xt, tt = ctrl.x_trend, ctrl.theta_trend
    icfg[IN_WINDOW], icfg[ROTATING] = ctrl.in_window, ctrl.rotating
    icfg[X_POS], icfg[X_NEG], icfg[TH_POS], icfg[TH_NEG] = (xt.positive_only, xt.negative_only, tt.positive_only,
                                                            tt.negative_only)
    eff = eff0
    fpd = o["PathAlign_forward_point_distance"]
    if eff[PA] != 0.0 and (x - gx) * (x - gx) + (y - gy) * (y - gy) <= fpd * fpd:  # DWBController.effective_scales
        eff = eff0.copy()
        eff[PA] = 0.0
    pos, rad = obs.pedestrian_pos, obs.pedestrian_radius
    pos = np.ascontiguousarray(pos, np.float64).reshape(-1, 2)  # no copy when it is so already
    rad = np.ascontiguousarray(rad, np.float64).reshape(-1)
    out = dwb_step(plan, fcfg, icfg, order, eff, table, r0, c0, field.shape[0], field.shape[1], pos, rad)
    if out[0] == OUTSIDE:
        return None
    return out
