"""One MPPI iteration compiled: :mod:`soadwa_cli.local_planning.mppi_critics` (the numpy
reference that :class:`~soadwa_cli.local_planning.mppi.MPPIController` runs in
``plan_reference``) in numba.

Import this module only through the controller (it imports numba). Each function repeats the
reference's float operations in the same order and precision (float32 where the reference is
float32: every constant is cast, since a float32 next to a Python float is float64 in numba but
float32 in numpy 2; sums over time, path points or rollouts in order), so its results are the
reference's to the bit, with one exception: PathAngleCritic's atan2 (float64, the C library's
here and possibly numpy's SIMD one there, rounded to float32: equal unless the two float64
values straddle a float32 rounding boundary). cos / sin / exp are the reference's polynomials.

* :func:`rollouts`: noised controls, DiffDriveMotionModel::predict, integrateStateVelocities
  (time-major (T, B) arrays, one loop per stage with the batch innermost: they vectorise), the
  box of every pose (the caller takes the distance field's table block from it) and, when asked,
  the furthest reached path point (``utils::findPathFurthestReachedPoint``);
* :func:`score`: the critics (in nav2_params.yaml's order, each switched on and given its path
  points by the caller, as the reference's gates), the control cost, the softmax and the
  weighted mean of the noised controls; the costmap (:func:`_point_costs`) reads the table block
  as ``DistanceField.__call__`` indexes it (float32), each pedestrian disc's edge in float64, and
  counts the inflation cost by mppi_critics.inflation_buckets (exactly the reference's count);
* :func:`smooth_and_constrain`: the Savitzky-Golay filter with the history, then
  applyControlSequenceConstraints; :func:`integrate_sequence`: the optimal trajectory that the
  validator checks.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.local_planning import mppi_critics as mc

# flags (int64) and fp (float32) / dp (float64) layouts, filled by pack()
CONSTRAINT, COST, GOAL, GOAL_ANGLE, ALIGN, FOLLOW, ANGLE, FORWARD = range(8)
POWER0 = 8  # + critic index
COST_STEP, ALIGN_STEP, USE_ORIENT, FURTHEST, FOLLOW_IDX, ANGLE_IDX, NEAR_GOAL, SKIP, WZ_NOISE = range(16, 25)
WEIGHT0 = 0  # + critic index
VX_MAX, VX_MIN, MODEL_DT, CRITICAL, COLLISION, NEAR_COLLISION, GAMMA_VX, GAMMA_WZ = range(8, 16)
RADIUS, INFLATION, NEG_INV_TEMP, INV_W = range(4)
_NAMES = ("ConstraintCritic", "CostCritic", "GoalCritic", "GoalAngleCritic", "PathAlignCritic",
          "PathFollowCritic", "PathAngleCritic", "PreferForwardCritic")

F32 = np.float32
INV_PIO2, PIO2_HI, PIO2_LO = mc.INV_PIO2, mc.PIO2_HI, mc.PIO2_LO
S1, S2, S3, S4, S5, S6 = mc.S1, mc.S2, mc.S3, mc.S4, mc.S5, mc.S6
C1, C2, C3, C4, C5, C6 = mc.C1, mc.C2, mc.C3, mc.C4, mc.C5, mc.C6
LOG2E, LN2_HI, LN2_LO, EXP_MIN = mc.LOG2E, mc.LN2_HI, mc.LN2_LO, mc.EXP_MIN
_PI_F = mc.PI_F
_TWO_PI_F = np.float32(2.0) * mc.PI_F
_FOUR_PI_F = np.float32(4.0) * mc.PI_F
_EXP = np.array(mc.EXP_TAYLOR)


def pack(s, lim, gates, path, fail, radius, inflation_radius, inv_w):
    """The kernel's flags, float32 and float64 parameters of one iteration (layouts above)."""
    flags = np.zeros(25, np.int64)
    fp = np.zeros(16, np.float32)
    for i, name in enumerate(_NAMES):
        flags[i] = int(bool(gates[name]))
        flags[POWER0 + i] = int(getattr(s, name + "_cost_power"))
        fp[WEIGHT0 + i] = F32(getattr(s, name + "_cost_weight"))
    flags[COST_STEP] = int(s.CostCritic_trajectory_point_step)
    flags[ALIGN_STEP] = int(s.PathAlignCritic_trajectory_point_step)
    flags[USE_ORIENT] = int(bool(s.PathAlignCritic_use_path_orientations))
    flags[FURTHEST] = int(gates["furthest"])
    flags[FOLLOW_IDX] = int(gates["follow"])
    flags[ANGLE_IDX] = int(gates["angle"])
    flags[NEAR_GOAL] = int(gates["near_goal"])
    flags[SKIP] = int(bool(fail))
    flags[WZ_NOISE] = int(s.wz_std > 0)
    fp[VX_MAX], fp[VX_MIN], fp[MODEL_DT] = F32(lim["vx_max"]), F32(lim["vx_min"]), F32(s.model_dt)
    fp[CRITICAL], fp[COLLISION] = F32(s.CostCritic_critical_cost), F32(s.CostCritic_collision_cost)
    fp[NEAR_COLLISION] = F32(s.CostCritic_near_collision_cost)
    fp[GAMMA_VX] = F32(s.gamma) / (F32(s.vx_std) * F32(s.vx_std))
    fp[GAMMA_WZ] = F32(s.gamma) / (F32(s.wz_std) * F32(s.wz_std)) if s.wz_std > 0 else F32(0)
    dp = np.array([radius, inflation_radius, -(1.0 / float(F32(s.temperature))), inv_w])
    return flags, fp, dp


# ----------------------------------------------------------------------------- arithmetic


@njit(cache=True, inline="always")
def _mx(a, b):
    """np.maximum (a when a >= b)."""
    return a if a >= b else b


@njit(cache=True, inline="always")
def _mn(a, b):
    """np.minimum (a when a <= b)."""
    return a if a <= b else b


@njit(cache=True, inline="always")
def _cos_sin(yaw32):
    """mppi_critics.cos_sin of one float32 angle."""
    x = np.float64(yaw32)
    k = math.floor(x * INV_PIO2 + 0.5)
    r = (x - k * PIO2_HI) - k * PIO2_LO
    z = r * r
    sv = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    cv = 1.0 - 0.5 * z + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))))
    q = k - 4.0 * math.floor(k * 0.25)  # the quadrant k mod 4, as a float (exact): selects, no branches
    swap = (q == 1.0) | (q == 3.0)
    c1 = sv if swap else cv
    s1 = cv if swap else sv
    c2 = -c1 if ((q == 1.0) | (q == 2.0)) else c1
    s2 = -s1 if q >= 2.0 else s1
    return np.float32(c2), np.float32(s2)


@njit(cache=True, inline="always")
def _exp_neg(x, coefs):
    """mppi_critics.exp_neg of one float64 x <= 0."""
    if x < EXP_MIN:
        return 0.0
    n = math.floor(x * LOG2E + 0.5)
    r = (x - n * LN2_HI) - n * LN2_LO
    p = coefs[0]
    for i in range(1, coefs.size):
        p = p * r + coefs[i]
    return math.ldexp(p, np.int64(n))


@njit(cache=True, inline="always")
def _normalize(a32):
    """mppi_critics.normalize_angles of one float32 angle. fmod(x, 2 pi) is x below 2 pi and
    x -+ 2 pi (exact: Sterbenz) below 4 pi, np.fmod (exact too) beyond."""
    x = np.float32(a32 + _PI_F)
    ax = abs(x)
    if ax < _TWO_PI_F:
        rem = x
    elif ax < _FOUR_PI_F:
        rem = np.float32(x - _TWO_PI_F) if x > 0 else np.float32(x + _TWO_PI_F)
    else:
        rem = np.float32(np.fmod(x, _TWO_PI_F))
    return np.float32(rem + _PI_F) if rem < 0 else np.float32(rem - _PI_F)


@njit(cache=True, inline="always")
def _power(v, p):
    out = v
    for _ in range(p - 1):
        out = np.float32(out * v)
    return out


@njit(cache=True, inline="always")
def _clamp_by_accel(last, curr, min_delta, max_delta):
    """mppi_critics.clamp_by_accel (Python's min / max: the first of equals)."""
    if last >= 0:
        lo, hi = np.float32(last + min_delta), np.float32(last + max_delta)
    else:
        lo, hi = np.float32(last - max_delta), np.float32(last - min_delta)
    v = lo if lo > curr else curr
    return hi if hi < v else v


# ----------------------------------------------------------------------------- rollouts


@njit(cache=True)
def rollouts(u_vx, u_wz, eps_vx, eps_wz, speed_vx, speed_wz, x0, y0, yaw0, dyn, want_box, want_furthest, path_x,
             path_y, path_cum, vx, x, y, yaw):
    """mppi_critics.rollouts into the (T, B) arrays vx, x, y, yaw (the noised controls eps + u
    are recomputed where they are read, the same floats, rather than stored: less memory
    traffic), one loop per stage with the batch innermost, without branches, so that they
    vectorise; returns (x_min, x_max, y_min, y_max) of every pose (with `want_box`, else the start
    twice) and the furthest reached path point (-1 unless `want_furthest`:
    mppi_critics.furthest_reached_point)."""
    T, B = eps_vx.shape
    dt, max_dvx, min_dvx, max_dwz = dyn[0], dyn[1], dyn[2], dyn[3]
    c0, s0 = _cos_sin(yaw0)
    wz = np.empty(B, np.float32)
    for b in range(B):
        vx[0, b] = speed_vx
        wz[b] = speed_wz
        yaw[0, b] = np.float32(yaw0 + np.float32(speed_wz * dt))
        x[0, b] = np.float32(x0 + np.float32(np.float32(speed_vx * c0) * dt))
        y[0, b] = np.float32(y0 + np.float32(np.float32(speed_vx * s0) * dt))
    cos_prev = np.empty(B, np.float32)  # cos / sin of the heading before the step
    sin_prev = np.empty(B, np.float32)
    for t in range(1, T):
        ut, wt = u_vx[t - 1], u_wz[t - 1]
        for b in range(B):
            prev = vx[t - 1, b]
            up = prev > 0
            lo = np.float32(prev + min_dvx) if up else np.float32(prev - max_dvx)
            hi = np.float32(prev + max_dvx) if up else np.float32(prev - min_dvx)
            vx[t, b] = _mn(_mx(np.float32(eps_vx[t - 1, b] + ut), lo), hi)
            w = wz[b]
            wz[b] = _mn(_mx(np.float32(eps_wz[t - 1, b] + wt), np.float32(w - max_dwz)), np.float32(w + max_dwz))
        for b in range(B):
            cos_prev[b], sin_prev[b] = _cos_sin(yaw[t - 1, b])
        for b in range(B):
            yaw[t, b] = np.float32(yaw[t - 1, b] + np.float32(wz[b] * dt))
            v = vx[t, b]
            x[t, b] = np.float32(x[t - 1, b] + np.float32(np.float32(v * cos_prev[b]) * dt))
            y[t, b] = np.float32(y[t - 1, b] + np.float32(np.float32(v * sin_prev[b]) * dt))
    x_lo, x_hi, y_lo, y_hi = x0, x0, y0, y0
    if want_box:
        for t in range(T):
            for b in range(B):
                xv, yv = x[t, b], y[t, b]
                x_lo, x_hi = min(x_lo, xv), max(x_hi, xv)
                y_lo, y_hi = min(y_lo, yv), max(y_hi, yv)
    furthest = -1
    n = path_x.size
    if want_furthest and n > 0:
        length = np.zeros(B, np.float32)
        for t in range(1, T):
            for b in range(B):
                dx, dy = np.float32(x[t, b] - x[t - 1, b]), np.float32(y[t, b] - y[t - 1, b])
                seg = np.float32(math.sqrt(np.float32(np.float32(dx * dx) + np.float32(dy * dy))))
                length[b] = np.float32(length[b] + seg)
        furthest = 0
        for b in range(B):
            reach = n - 1
            for j in range(n):  # std::lower_bound: the first >= the rollout's length
                if not path_cum[j] < length[b]:
                    reach = j
                    break
            xe, ye = x[T - 1, b], y[T - 1, b]
            best, best_d = 0, np.float32(np.inf)
            for j in range(reach + 1):
                dx, dy = np.float32(path_x[j] - xe), np.float32(path_y[j] - ye)
                d = np.float32(np.float32(dx * dx) + np.float32(dy * dy))
                if d < best_d:
                    best, best_d = j, d
            if best > furthest:
                furthest = best
                if furthest == n - 1:
                    break
    return np.float64(x_lo), np.float64(x_hi), np.float64(y_lo), np.float64(y_hi), furthest


@njit(cache=True)
def integrate_sequence(u_vx, u_wz, x0, y0, yaw0, dt):
    """mppi_critics.integrate of one sequence used as velocities (the optimal trajectory)."""
    T = u_vx.size
    x = np.empty(T, np.float32)
    y = np.empty(T, np.float32)
    c, s = _cos_sin(yaw0)
    yaw, px, py = yaw0, x0, y0
    for t in range(T):
        if t > 0:
            c, s = _cos_sin(yaw)
        yaw = np.float32(yaw + np.float32(u_wz[t] * dt))
        px = np.float32(px + np.float32(np.float32(u_vx[t] * c) * dt))
        py = np.float32(py + np.float32(np.float32(u_vx[t] * s) * dt))
        x[t], y[t] = px, py
    return x, y


# ----------------------------------------------------------------------------- critics and update


@njit(cache=True)
def _point_costs(x, y, step, n_pts, table, r0, c0, fx0, fy0, finv, rows, cols, ped_pos, ped_rad, radius, inflation,
                 inv_w, above, inside, out):
    """mppi_critics.point_costs of every `step`-th pose into out (n_pts, B): the index of
    DistanceField.__call__ (float32, clamped to the field; the caller's block holds every pose,
    from the rollouts' box: a dense field's block is its whole table), the pedestrians' disc edges
    in float64, the count of thresholds >= d by mppi_critics.inflation_buckets. One loop per
    stage, the batch innermost: they vectorise."""
    B = x.shape[1]
    fx0_32, fy0_32, finv32 = np.float32(fx0), np.float32(fy0), np.float32(finv)
    t_rows, t_cols = table.shape
    flat = table.ravel()
    last = above.size - 1
    x_hi = min(cols - 1, c0 + t_cols - 1)
    y_hi = min(rows - 1, r0 + t_rows - 1)
    index = np.empty(B, np.int64)
    dist = np.empty(B, np.float64)
    for j in range(n_pts):
        t = j * step
        for b in range(B):
            ix = np.int64(np.float32(np.float32(x[t, b] - fx0_32) * finv32))
            iy = np.int64(np.float32(np.float32(y[t, b] - fy0_32) * finv32))
            ix = min(max(ix, c0), x_hi) - c0
            iy = min(max(iy, r0), y_hi) - r0
            index[b] = iy * t_cols + ix
        for b in range(B):
            dist[b] = np.float64(flat[index[b]])
        for k in range(ped_rad.size):
            px, py, pr = ped_pos[k, 0], ped_pos[k, 1], ped_rad[k]
            for b in range(B):
                dx = np.float64(x[t, b]) - px
                dy = np.float64(y[t, b]) - py
                dp = math.sqrt(dx * dx + dy * dy) - pr
                d = dist[b]
                dist[b] = d if d <= dp else dp
        for b in range(B):
            d = dist[b]
            i = np.int64((d - radius) * inv_w)
            i = min(max(i, 0), last)
            count = np.float32(above[i] + (1 if d <= inside[i] else 0))
            c = np.float32(0.0) if not d <= inflation else count
            c = np.float32(253.0) if d <= radius else c
            out[j, b] = np.float32(254.0) if d <= 0.0 else c


@njit(cache=True)
def score(costs, eps_vx, eps_wz, vx, x, y, yaw, u_vx, u_wz, flags, fp, dp, table, r0, c0, fx0, fy0, finv, rows, cols,
          ped_pos, ped_rad, above, inside, path_x, path_y, path_yaw, path_cum, path_valid, out_vx, out_wz):
    """The critics into `costs` (in place), the control cost, softmax and weighted means into
    out_vx / out_wz. Returns 1 if CostCritic set the fail flag, else 0."""
    T, B = vx.shape
    zero = np.float32(0.0)
    add = np.zeros(B, np.float32)
    if flags[SKIP] == 0 and flags[COST] == 1:  # into `add`, added after ConstraintCritic's
        step = flags[COST_STEP]
        n_pts = (T - 1) // step + 1
        pts = np.empty((n_pts, B), np.float32)
        _point_costs(x, y, step, n_pts, table, r0, c0, fx0, fy0, finv, rows, cols, ped_pos, ped_rad,
                     dp[RADIUS], dp[INFLATION], dp[INV_W], above, inside, pts)
        critical, collision, near = fp[CRITICAL], fp[COLLISION], fp[NEAR_COLLISION]
        near_goal = flags[NEAR_GOAL] == 1
        all_hit = True
        for b in range(B):
            acc = zero
            hit = False
            for j in range(n_pts):
                c = pts[j, b]
                if c < np.float32(1.0):
                    continue
                if c >= np.float32(253.0):
                    acc = collision
                    hit = True
                    break
                if c >= near:
                    acc = np.float32(acc + critical)
                elif not near_goal:
                    acc = np.float32(acc + c)
            all_hit = all_hit and hit
            add[b] = acc
        weight = np.float32(fp[WEIGHT0 + COST] / np.float32(254.0))
        scale = np.float32(weight / np.float32(n_pts))
        for b in range(B):
            add[b] = _power(np.float32(add[b] * scale), flags[POWER0 + COST])
    else:
        all_hit = False
    skip = flags[SKIP] == 1
    if not skip and flags[CONSTRAINT] == 1:
        hi, lo, dt = fp[VX_MAX], fp[VX_MIN], fp[MODEL_DT]
        w, p = fp[WEIGHT0 + CONSTRAINT], flags[POWER0 + CONSTRAINT]
        over_sum = np.zeros(B, np.float32)  # over time per rollout, the batch innermost (vectorises)
        for t in range(T):
            for b in range(B):
                v = vx[t, b]
                over = np.float32(_mx(np.float32(v - hi), zero) + _mx(np.float32(lo - v), zero))
                over_sum[b] = np.float32(over_sum[b] + np.float32(over * dt))
        for b in range(B):
            costs[b] = np.float32(costs[b] + _power(np.float32(over_sum[b] * w), p))
    if not skip and flags[COST] == 1:
        for b in range(B):
            costs[b] = np.float32(costs[b] + add[b])
    if not skip and not all_hit:
        _path_critics(costs, vx, x, y, yaw, flags, fp, path_x, path_y, path_yaw, path_cum, path_valid)
    # updateControlSequence: the control cost, then the softmax and the weighted means
    for which in range(2):
        if which == 1 and flags[WZ_NOISE] == 0:
            break
        eps, u, g = (eps_vx, u_vx, fp[GAMMA_VX]) if which == 0 else (eps_wz, u_wz, fp[GAMMA_WZ])
        control = np.zeros(B, np.float32)
        for t in range(T):
            ut = u[t]
            for b in range(B):
                noised = np.float32(eps[t, b] + ut)  # the noised control, as mppi_critics.rollouts makes it
                control[b] = np.float32(control[b] + np.float32(np.float32(noised - ut) * ut))
        for b in range(B):
            costs[b] = np.float32(costs[b] + np.float32(g * control[b]))
    c_min = costs[0]
    for b in range(1, B):
        c_min = costs[b] if costs[b] < c_min else c_min
    weights = np.empty(B)
    total = 0.0
    neg_inv = dp[NEG_INV_TEMP]
    c_min64 = np.float64(c_min)
    for b in range(B):
        e = _exp_neg(neg_inv * (np.float64(costs[b]) - c_min64), _EXP)
        weights[b] = e
        total += e
    for b in range(B):
        weights[b] = weights[b] / total
    acc_v = np.zeros(T)
    acc_w = np.zeros(T)
    for b in range(B):
        wb = weights[b]
        for t in range(T):
            acc_v[t] += np.float64(np.float32(eps_vx[t, b] + u_vx[t])) * wb
            acc_w[t] += np.float64(np.float32(eps_wz[t, b] + u_wz[t])) * wb
    for t in range(T):
        out_vx[t] = np.float32(acc_v[t])
        out_wz[t] = np.float32(acc_w[t])
    return 1 if all_hit else 0


@njit(cache=True)
def _path_critics(costs, vx, x, y, yaw, flags, fp, path_x, path_y, path_yaw, path_cum, path_valid):
    """Goal, GoalAngle, PathAlign, PathFollow, PathAngle and PreferForward critics (in order)."""
    T, B = vx.shape
    n = path_x.size
    zero = np.float32(0.0)
    T32 = np.float32(T)
    if flags[GOAL] == 1:
        gx, gy = path_x[n - 1], path_y[n - 1]
        w, p = fp[WEIGHT0 + GOAL], flags[POWER0 + GOAL]
        dist_sum = np.zeros(B, np.float32)
        for t in range(T):
            for b in range(B):
                dx, dy = np.float32(x[t, b] - gx), np.float32(y[t, b] - gy)
                d = np.float32(math.sqrt(np.float32(np.float32(dx * dx) + np.float32(dy * dy))))
                dist_sum[b] = np.float32(dist_sum[b] + d)
        for b in range(B):
            costs[b] = np.float32(costs[b] + _power(np.float32(np.float32(dist_sum[b] / T32) * w), p))
    if flags[GOAL_ANGLE] == 1:
        g = path_yaw[n - 1]
        w, p = fp[WEIGHT0 + GOAL_ANGLE], flags[POWER0 + GOAL_ANGLE]
        for b in range(B):
            acc = zero
            for t in range(T):
                acc = np.float32(acc + abs(_normalize(np.float32(g - yaw[t, b]))))
            costs[b] = np.float32(costs[b] + _power(np.float32(np.float32(acc / T32) * w), p))
    if flags[ALIGN] == 1:
        count = flags[FURTHEST]
        step = flags[ALIGN_STEP]
        cols = (T - 1) // step + 1
        use_orient = flags[USE_ORIENT] == 1
        w, p = fp[WEIGHT0 + ALIGN], flags[POWER0 + ALIGN]
        for b in range(B):
            summed = zero
            samples = 0
            travelled = zero
            pt = 0
            for q in range(1, cols):
                tb, ta = q * step, (q - 1) * step
                dx, dy = np.float32(x[tb, b] - x[ta, b]), np.float32(y[tb, b] - y[ta, b])
                seg = np.float32(math.sqrt(np.float32(np.float32(dx * dx) + np.float32(dy * dy))))
                travelled = np.float32(travelled + seg)
                i = pt + 1  # utils::findClosestPathPt over path_cum[:count]
                while i < count and not path_cum[i] > travelled:
                    i += 1
                if i >= count:
                    pt = count - 1
                elif np.float32(travelled - path_cum[i - 1]) < np.float32(path_cum[i] - travelled):
                    pt = i - 1
                else:
                    pt = i
                if path_valid[pt]:
                    ex, ey = np.float32(path_x[pt] - x[tb, b]), np.float32(path_y[pt] - y[tb, b])
                    d2 = np.float32(np.float32(ex * ex) + np.float32(ey * ey))
                    if use_orient:
                        dyaw = _normalize(np.float32(yaw[tb, b] - path_yaw[pt]))
                        d2 = np.float32(d2 + np.float32(dyaw * dyaw))
                    summed = np.float32(summed + np.float32(math.sqrt(d2)))
                    samples += 1
            cost = np.float32(summed / np.float32(samples)) if samples > 0 else zero
            costs[b] = np.float32(costs[b] + _power(np.float32(cost * w), p))
    if flags[FOLLOW] == 1:
        i = flags[FOLLOW_IDX]
        tx, ty = path_x[i], path_y[i]
        w, p = fp[WEIGHT0 + FOLLOW], flags[POWER0 + FOLLOW]
        for b in range(B):
            dx, dy = np.float32(x[T - 1, b] - tx), np.float32(y[T - 1, b] - ty)
            d = np.float32(math.sqrt(np.float32(np.float32(dx * dx) + np.float32(dy * dy))))
            costs[b] = np.float32(costs[b] + _power(np.float32(d * w), p))
    if flags[ANGLE] == 1:
        i = flags[ANGLE_IDX]
        tx, ty = path_x[i], path_y[i]
        w, p = fp[WEIGHT0 + ANGLE], flags[POWER0 + ANGLE]
        for b in range(B):
            ang = np.float32(math.atan2(np.float64(np.float32(ty - y[T - 1, b])),
                                        np.float64(np.float32(tx - x[T - 1, b]))))
            d = abs(_normalize(np.float32(ang - yaw[T - 1, b])))
            costs[b] = np.float32(costs[b] + _power(np.float32(d * w), p))
    if flags[FORWARD] == 1:
        dt = fp[MODEL_DT]
        w, p = fp[WEIGHT0 + FORWARD], flags[POWER0 + FORWARD]
        back_sum = np.zeros(B, np.float32)
        for t in range(T):
            for b in range(B):
                back_sum[b] = np.float32(back_sum[b] + np.float32(_mx(np.float32(-vx[t, b]), zero) * dt))
        for b in range(B):
            costs[b] = np.float32(costs[b] + _power(np.float32(back_sum[b] * w), p))


# ----------------------------------------------------------------------------- smoothing and constraints


@njit(cache=True)
def smooth_and_constrain(u_vx, u_wz, history, coef, lims, speed_vx, speed_wz, dt0, dt, shifted, offset):
    """mppi_critics.savitzky_golay then mppi_critics.apply_constraints, in place."""
    T = u_vx.size
    if T - 1 >= 20:
        pad = np.empty(T + 8, np.float32)
        for axis in range(2):
            u = u_vx if axis == 0 else u_wz
            for i in range(4):
                pad[i] = history[i, axis]
            for i in range(T):
                pad[4 + i] = u[i]
            for i in range(4):
                pad[4 + T + i] = u[T - 1]
            for i in range(T - 1):
                acc = np.float32(0.0)
                for j in range(9):
                    acc = np.float32(acc + np.float32(pad[i + j] * coef[j]))
                u[i] = acc
        for i in range(3):
            history[i, 0], history[i, 1] = history[i + 1, 0], history[i + 1, 1]
        history[3, 0], history[3, 1] = u_vx[offset], u_wz[offset]
    vx_min, vx_max, wz_max, ax_min, ax_max, az_max = lims[0], lims[1], lims[2], lims[3], lims[4], lims[5]
    last_v, last_w = speed_vx, speed_wz
    if shifted:
        u_vx[0], u_wz[0] = speed_vx, speed_wz
    for i in range(T):
        step = dt0 if i == 0 else dt
        v = u_vx[i]
        v = vx_min if vx_min > v else v  # Python's max(v, vx_min), then min(vx_max, .)
        v = v if v < vx_max else vx_max
        v = _clamp_by_accel(last_v, v, np.float32(step * ax_min), np.float32(step * ax_max))
        w = u_wz[i]
        w = -wz_max if -wz_max > w else w
        w = w if w < wz_max else wz_max
        max_dw = np.float32(step * az_max)
        w = _clamp_by_accel(last_w, w, -max_dw, max_dw)
        u_vx[i], u_wz[i] = v, w
        last_v, last_w = v, w
