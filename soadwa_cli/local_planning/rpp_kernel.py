"""One Regulated Pure Pursuit step compiled: :meth:`RPPController.plan_reference` in numba.

Import this module only through :class:`soadwa_cli.local_planning.rpp.RPPController` (it imports
numba). :func:`rpp_step` repeats the reference's operations in the same order (the module docstring
of :mod:`soadwa_cli.local_planning.rpp` lists them): path pruning, the local window, the lookahead
point, curvature, rotation to the path, both regulations, the approach slow-down, the collision
check along the commanded arc and the clip to the robot's window. Arithmetic is IEEE + - * / and
sqrt in float64, the distance table read with :meth:`DistanceField.__call__`'s float32 index
formula; the transcendental functions are the C library's (atan2, cos, sin, exp, log), which the
reference calls through Python's ``math`` module too, so the command is the reference's within the
kernels' contract (:mod:`soadwa_cli.accel`).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

# params (float64) and flags (int64) layouts, filled by RPPController._setup_kernel
(V_DES, LOOKAHEAD, LOOKAHEAD_MIN, LOOKAHEAD_MAX, LOOKAHEAD_TIME, MIN_RADIUS, MIN_REG_SPEED, COST_DIST, COST_GAIN,
 INFL_FACTOR, ROT_MIN_ANGLE, ROT_VEL, MAX_ANG_ACCEL, T_COLLISION, APPROACH_DIST, APPROACH_MIN_V, CURV_LOOKAHEAD,
 SEARCH_DIST, EXTENT, RESOLUTION, RADIUS, INFL_RADIUS, CSF, MIN_SPEED, MAX_SPEED, MAX_YAW_RATE, MAX_ACCEL,
 MAX_YAW_ACCEL) = range(28)
VEL_SCALED, CURV_REG, COST_REG, ROTATE, COLLISION, FIXED_CURV = range(6)
TRACK, ROTATING, STOPPED = 0, 1, 2  # the step's mode
OUTSIDE = -1.0  # a look-up outside the table block


@njit(cache=True, inline="always")
def _field(table, row0, col0, x0, y0, inv_h, nrows, ncols, x, y):
    """DistanceField.__call__ at one point (float32 index formula, clamped), or OUTSIDE."""
    ix = np.int64((np.float32(x) - np.float32(x0)) * np.float32(inv_h))
    iy = np.int64((np.float32(y) - np.float32(y0)) * np.float32(inv_h))
    ix = min(max(ix, 0), ncols - 1) - col0
    iy = min(max(iy, 0), nrows - 1) - row0
    if ix < 0 or iy < 0 or iy >= table.shape[0] or ix >= table.shape[1]:
        return OUTSIDE
    return np.float64(table[iy, ix])


@njit(cache=True)
def _clearance(table, row0, col0, x0, y0, inv_h, nrows, ncols, ped_pos, ped_rad, x, y):
    """Distance to the nearest obstacle: the field, or a pedestrian disc's edge if nearer."""
    d = _field(table, row0, col0, x0, y0, inv_h, nrows, ncols, x, y)
    if d == OUTSIDE:
        return OUTSIDE
    for k in range(ped_rad.shape[0]):
        dx = ped_pos[k, 0] - x
        dy = ped_pos[k, 1] - y
        dp = math.sqrt(dx * dx + dy * dy) - ped_rad[k]
        if dp < d:
            d = dp
    return d


@njit(cache=True)
def _lookahead(xr, ys, n, dist):
    """getLookAheadPoint (nav2 jazzy): the first window point at least `dist` from the robot, the
    circle-segment intersection before it; the last point if none is that far."""
    j = -1
    for i in range(n):
        if math.sqrt(xr[i] * xr[i] + ys[i] * ys[i]) >= dist:
            j = i
            break
    if j < 0:
        return xr[n - 1], ys[n - 1]
    if j == 0:
        return xr[0], ys[0]
    x1 = xr[j - 1]
    y1 = ys[j - 1]
    x2 = xr[j]
    y2 = ys[j]
    dx = x2 - x1
    dy = y2 - y1
    dr2 = dx * dx + dy * dy
    big_d = x1 * y2 - x2 * y1
    dd = (x2 * x2 + y2 * y2) - (x1 * x1 + y1 * y1)
    root = math.sqrt(max(dist * dist * dr2 - big_d * big_d, 0.0))
    sign = math.copysign(1.0, dd)
    return (big_d * dy + sign * dx * root) / dr2, (-big_d * dx + sign * dy * root) / dr2


@njit(cache=True, inline="always")
def _curvature(x, y):
    d2 = x * x + y * y
    return 2.0 * y / d2 if d2 > 0.001 else 0.0


@njit(cache=True, inline="always")
def _window(v0, rate, hi, lo, dt):
    """[max(lo, v0 - rate dt), min(hi, v0 + rate dt)] (dwa.window's rule: never empty)."""
    a = max(lo, v0 - rate * dt)
    b = min(hi, v0 + rate * dt)
    if a > b:
        a = b = min(max(v0, lo), hi)
    return a, b


@njit(cache=True)
def rpp_step(path_x, path_y, begin, x, y, theta, cos_t, sin_t, v0, w0, dt,
             table, row0, col0, x0, y0, inv_h, nrows, ncols, ped_pos, ped_rad, prm, flags):
    """One step: (status, v, omega, new begin, mode). status 1: a look-up fell outside the table
    block (the caller runs the reference)."""
    n_path = path_x.shape[0]
    # prune: the closest pose within SEARCH_DIST of integrated distance (nav2 min_by: the last minimum)
    upper = n_path
    acc = 0.0
    for i in range(begin, n_path - 1):
        ddx = path_x[i + 1] - path_x[i]
        ddy = path_y[i + 1] - path_y[i]
        acc += math.sqrt(ddx * ddx + ddy * ddy)
        if acc > prm[SEARCH_DIST]:
            upper = i + 1
            break
    closest = begin
    best = np.inf
    for i in range(begin, upper):
        ddx = x - path_x[i]
        ddy = y - path_y[i]
        d = math.sqrt(ddx * ddx + ddy * ddy)
        if d <= best:
            best = d
            closest = i
    if closest == upper - 1 and upper - 2 >= begin:
        closest = upper - 2
    # the local window: up to the first pose beyond the costmap's extent, in the robot frame
    end = closest
    while end < n_path:
        ddx = path_x[end] - x
        ddy = path_y[end] - y
        if math.sqrt(ddx * ddx + ddy * ddy) > prm[EXTENT]:
            break
        end += 1
    if end == closest:
        end = closest + 1
    n = end - closest
    xr = np.empty(n)
    yr = np.empty(n)
    for i in range(n):
        ddx = path_x[closest + i] - x
        ddy = path_y[closest + i] - y
        xr[i] = cos_t * ddx + sin_t * ddy
        yr[i] = -sin_t * ddx + cos_t * ddy
    lookahead = prm[LOOKAHEAD]
    if flags[VEL_SCALED]:
        lookahead = min(max(abs(v0) * prm[LOOKAHEAD_TIME], prm[LOOKAHEAD_MIN]), prm[LOOKAHEAD_MAX])
    cx, cy = _lookahead(xr, yr, n, lookahead)
    curvature = _curvature(cx, cy)
    rx, ry = cx, cy
    if flags[FIXED_CURV]:
        rx, ry = _lookahead(xr, yr, n, prm[CURV_LOOKAHEAD])
        curvature = _curvature(rx, ry)
    v = prm[V_DES]
    w = 0.0
    mode = TRACK
    angle = math.atan2(ry, rx)
    if flags[ROTATE] and abs(angle) > prm[ROT_MIN_ANGLE]:  # rotateToHeading
        mode = ROTATING
        v = 0.0
        sign = 1.0 if angle > 0.0 else -1.0
        w = sign * prm[ROT_VEL]
        w = min(max(w, w0 - prm[MAX_ANG_ACCEL] * dt), w0 + prm[MAX_ANG_ACCEL] * dt)
        stop = math.sqrt(2.0 * prm[MAX_ANG_ACCEL] * abs(angle))
        if abs(w) > stop:
            w = sign * stop
    else:  # applyConstraints
        curv_v = v
        cost_v = v
        if flags[CURV_REG] and curvature != 0.0:
            radius = abs(1.0 / curvature)
            if radius < prm[MIN_RADIUS]:
                curv_v = v * (1.0 - abs(radius - prm[MIN_RADIUS]) / prm[MIN_RADIUS])
        if flags[COST_REG]:
            d = _clearance(table, row0, col0, x0, y0, inv_h, nrows, ncols, ped_pos, ped_rad, x, y)
            if d == OUTSIDE:
                return 1, 0.0, 0.0, begin, mode
            cost = 0.0
            if d <= 0.0:
                cost = 254.0
            elif d <= prm[RADIUS]:
                cost = 253.0
            elif d <= prm[INFL_RADIUS]:
                cost = float(int(min(252.0 * math.exp(-1.0 * prm[CSF] * (d - prm[RADIUS])), 252.0)))
            if cost != 0.0:
                k = prm[INFL_FACTOR]
                d_min = (k * prm[RADIUS] - math.log(cost) + math.log(253.0)) / k
                if d_min < prm[COST_DIST]:
                    cost_v = v * (prm[COST_GAIN] * d_min / prm[COST_DIST])
        v = max(min(cost_v, curv_v), prm[MIN_REG_SPEED])
        remaining = 0.0
        for i in range(n - 1):
            ddx = xr[i + 1] - xr[i]
            ddy = yr[i + 1] - yr[i]
            remaining += math.sqrt(ddx * ddx + ddy * ddy)
        scaling = 1.0
        if remaining < prm[APPROACH_DIST]:
            scaling = math.sqrt(xr[n - 1] * xr[n - 1] + yr[n - 1] * yr[n - 1]) / prm[APPROACH_DIST]
        approach_v = max(v * scaling, prm[APPROACH_MIN_V])
        v = min(v, approach_v)
        v = min(max(abs(v), 0.0), prm[V_DES])
        w = v * curvature
    if flags[COLLISION]:  # isCollisionImminent
        carrot = math.sqrt(cx * cx + cy * cy)
        d = _clearance(table, row0, col0, x0, y0, inv_h, nrows, ncols, ped_pos, ped_rad, x, y)
        if d == OUTSIDE:
            return 1, 0.0, 0.0, begin, mode
        hit = d <= prm[RADIUS]
        if not hit:
            if abs(v) < 0.01 and abs(w) > 0.01:
                step_t = 2.0 * math.sin((prm[RESOLUTION] / 2) / prm[RADIUS]) / abs(w)
            elif v != 0.0:
                step_t = prm[RESOLUTION] / abs(v)
            else:
                step_t = np.inf
            px = x
            py = y
            heading = theta
            i = 1
            while i * step_t < prm[T_COLLISION]:
                i += 1
                px += step_t * (v * math.cos(heading))
                py += step_t * (v * math.sin(heading))
                heading += step_t * w
                ddx = px - x
                ddy = py - y
                if math.sqrt(ddx * ddx + ddy * ddy) > carrot:
                    break
                d = _clearance(table, row0, col0, x0, y0, inv_h, nrows, ncols, ped_pos, ped_rad, px, py)
                if d == OUTSIDE:
                    return 1, 0.0, 0.0, begin, mode
                if d <= prm[RADIUS]:
                    hit = True
                    break
        if hit:  # nav2 throws NoValidControl: the controller server stops the robot
            mode = STOPPED
            v = 0.0
            w = 0.0
    v_lo, v_hi = _window(v0, prm[MAX_ACCEL], prm[MAX_SPEED], prm[MIN_SPEED], dt)
    w_lo, w_hi = _window(w0, prm[MAX_YAW_ACCEL], prm[MAX_YAW_RATE], -prm[MAX_YAW_RATE], dt)
    v = min(max(v, v_lo), v_hi)
    if mode == TRACK:
        w = v * curvature  # keep the arc where the speed was clipped
    w = min(max(w, w_lo), w_hi)
    return 0, v, w, closest, mode
