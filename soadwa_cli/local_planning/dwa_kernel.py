"""One DWA control step compiled: :meth:`DWAPlanner.plan_reference` (SPEC 4.2, 4.3) in numba.

Import this module only through :class:`soadwa_cli.local_planning.dwa.DWAPlanner` (it imports
numba). :func:`window_samples` and :func:`dwa_step` give the same
:class:`~soadwa_cli.local_planning.dwa.Decision` as the numpy reference at every step (the
kernels' contract, :mod:`soadwa_cli.accel`): each part repeats the reference's float operations in
the same order and precision (numpy 2 promotion: a Python float next to a float32 array is
float32, a numpy float64 scalar or array is float64, a comparison with a Python float is made in
float32), so its arithmetic is the reference's to the bit on every CPU. Part by part:

* :func:`window_samples`: ``dwa.window`` (Vs ∩ Vd, Python's min / max) and ``dwa._samples`` (the
  nearest sample to 0 replaced by 0), and the float32 headings theta + k dt omega_j of
  :func:`soadwa_cli.robot.rollout_time_major`. Their cosines and sines come from the caller
  (:func:`soadwa_cli.robot.heading_cos_sin`: numpy's float64 cos / sin rounded to float32, the
  same on every CPU; numpy's float32 SIMD ones differ by an ulp between CPU feature sets).
  The float64 sin, cos, atan2 and hypot used here are the C library's (except the heading
  critic's bearings and the path-distance critic's cosines: fdlibm's atan2 and cos in plain
  arithmetic, :func:`critics_kernel._atan2_many` and :func:`critics_kernel._cos_many`, within 1
  ulp of it); numpy's may be its own SIMD versions (atan2 with AVX-512: 1 ulp off on about 7 % of
  the values), so the heading, path-distance and path-heading critics agree within the
  contract's bound, and a decision could differ only where two candidates' scores tie within it
  (none in the tests' replays, under either feature set);
* rollouts (``dwa_step``, :func:`_gaps`): ``x_k = float32(x) + L_i * C_kj`` in float32, L_i =
  float32(v_i dt), C the sequential float32 cumulative sums of the cosines (sines for y);
* static clearance, :meth:`DistanceField.__call__` / :meth:`DistanceField.at`: their float32 /
  float64 index formulas on the float32 table, or on the one tile that holds the step (an index
  outside it returns status 1, and the caller runs the reference);
* pedestrian clearance (``DWAPlanner.candidates``): predictions float32(p + u t_k), squared
  distances in float32, gap = float32(min(gap, sqrt(min d^2) - r)) in float64. A pedestrian that
  cannot bring a gap below the clearance cap is skipped: a gap enters the decision only through
  min(gap, cap) and gap < allowed <= 0, so this changes nothing;
* Va's free arc (:func:`_free_arc_filters`, ``DWAPlanner._free_arc``): the exact arc past the
  horizon in samples ds apart, dist = the arc length before the first sample of clearance below
  the limit, capped. Run for clear rollouts only (touching ones get 0), stopped at the first
  contact or once the arc reached the cap (dist is the cap whatever follows), and samples that
  cannot touch are not computed: the table is 1-Lipschitz over the cell centres (distances to
  sets, clipped, lowered by distances to squares, rounded to float32), so a sample s of arc beyond
  the rollout's end e reads at least T(e) - s - 2 h (less rounding);
* the window's filters: v <= sqrt(2 dist a_v), |omega| <= sqrt(2 dist a_w) by ``va`` mode and
  their exclusion counts; the curvature window |omega| <= v / r, v >= 2 r |omega_0| - v_0 - 1e-12,
  with no moving arc in it: turns on the spot only, or (``curvature_gives_way``) the window
  without it; ``prefer_motion``;
* the critics' scoring, ``_score`` (:mod:`critics_kernel`, ``critics.score``): the six critics
  over the admissible candidates, normalised, weighted and summed; the first maximum;
* no admissible pair, :func:`_brake` (``DWAPlanner._brake`` and ``_first_contact``): the slowest
  speed (or the slowest that keeps the bend), the omega of the latest first contact (float64
  distances to the pedestrians there), ties to the first.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.local_planning.critics_kernel import _score

VA_CODES = {"both": 0, "speed": 1, "yaw_rate": 2, "none": 3}

# cfg (float64) and icfg (int64) layouts, see DWAPlanner
DT, REACH, VA_CAP, CLEARANCE_CAP, MAX_ACCEL, MAX_YAW_ACCEL, CURVE_R = range(7)
STEPS, VA_MODE, PREFER_MOTION, MINMAX, GIVES_WAY = range(5)


@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _index(q32, q0_32, inv32, size):
    """DistanceField.__call__'s index of a float32 coordinate: truncated, clamped to the table."""
    i = np.int64((q32 - q0_32) * inv32)
    if i < 0:
        i = 0
    if i > size - 1:
        i = size - 1
    return i


@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _samples(lo, hi, n, include):
    """dwa._samples: n evenly spaced values lo + (hi - lo) / (n - 1) * i, the nearest to `include`
    replaced by it when it lies strictly inside (the first nearest, as argmin)."""
    if hi - lo < 1e-12 or n == 1:
        out = np.empty(1)
        out[0] = (lo + hi) / 2
        return out
    out = np.empty(n)
    spacing = (hi - lo) / (n - 1)
    for i in range(n):
        out[i] = lo + spacing * np.float64(i)
    if lo < include < hi:
        best = 0
        for i in range(1, n):
            if abs(out[i] - include) < abs(out[best] - include):
                best = i
        out[best] = include
    return out


@njit(cache=True)
def window_samples(v0, w0, theta, limits, dt, n_v, n_w, k_dt):
    """dwa.window (Vs ∩ Vd) and its samples, and the float32 rollout headings
    theta + k dt omega_j (k = 0 .. K - 1) of rollout_time_major, whose cos / sin numpy takes.
    `limits`: min_speed, max_speed, max_yaw_rate, max_accel, max_yaw_accel."""
    v_min, v_max, w_max, a_v, a_w = limits[0], limits[1], limits[2], limits[3], limits[4]
    # Python's max(a, b) / min(a, b): b only when strictly greater / smaller
    v_lo = v0 - a_v * dt if v0 - a_v * dt > v_min else v_min
    v_hi = v0 + a_v * dt if v0 + a_v * dt < v_max else v_max
    w_lo = w0 - a_w * dt if w0 - a_w * dt > -w_max else -w_max
    w_hi = w0 + a_w * dt if w0 + a_w * dt < w_max else w_max
    if v_lo > v_hi:
        v_lo = v_min if v_min > v0 else v0
        v_lo = v_max if v_max < v_lo else v_lo
        v_hi = v_lo
    if w_lo > w_hi:
        w_lo = w_hi = min(max(w0, -w_max), w_max)  # np.clip
    v = _samples(v_lo, v_hi, n_v, 0.0)
    w = _samples(w_lo, w_hi, n_w, 0.0)
    theta32 = np.float32(theta)
    heading = np.empty((k_dt.size, w.size), np.float32)
    for j in range(w.size):
        w32 = np.float32(w[j])
        for k in range(k_dt.size):
            heading[k, j] = k_dt[k] * w32 + theta32
    return v, w, heading


@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _gaps(v, cum_cos, cum_sin, step_len, x, y, table, r0, c0, fx0, fy0, finv, rows, cols, ped_x, ped_y, ped_reach,
          reach32, clear_cap32, lip):
    """The smallest gap along every rollout (float32, (nv, nw)), the rollouts' end points and the
    static clearance there; ok False: a state fell outside the table block."""
    nv, nw, K = v.size, cum_cos.shape[0], cum_cos.shape[1]
    P = ped_x.shape[0]
    brows, bcols = table.shape
    x32, y32 = np.float32(x), np.float32(y)
    fx0_32, fy0_32, finv32 = np.float32(fx0), np.float32(fy0), np.float32(finv)
    # --- smallest gap along every rollout: static field, then each pedestrian in turn.
    # A gap matters only below the clearance cap: through min(gap, cap) (the clearance critic, the
    # braking preference) and gap < allowed <= 0. So a pedestrian that cannot bring a gap below
    # the cap is skipped, exactly: each state is within K L of the start (L = v dt), so its
    # distance to the pedestrian's prediction at that time is at least (that prediction's distance
    # to the start) - K L, less float32 rounding (`lip`).
    # one allocation for four arrays, and below two for five (an allocation costs 20-60 ns)
    per_rollout = np.empty((4, nv, nw), np.float32)
    gap, end_x, end_y = per_rollout[0], per_rollout[1], per_rollout[2]
    end_static = per_rollout[3]  # the static clearance at the rollout's end
    ped_near = np.zeros((nv, P), np.bool_)  # pedestrian p can bring the gaps of speed row i below the cap
    for p in range(P):
        # the pedestrian's nearest predicted centre to the start (a square root once, not a hypot
        # per time: an ulp of difference is far inside lip, and only decides what is skipped)
        d2_far = np.inf
        for k in range(K):
            dx = np.float64(ped_x[p, k]) - x
            dy = np.float64(ped_y[p, k]) - y
            d2_far = min(d2_far, dx * dx + dy * dy)
        far = math.sqrt(d2_far)
        for i in range(nv):
            ped_near[i, p] = far - np.float64(step_len[i]) * K - ped_reach[p] - lip < np.float64(clear_cap32)
    # one speed's states, all its rollouts at once (each contiguous): one long loop vectorises
    # better than 21 of K; their flat indices into the table block, columns and static clearances
    states = np.empty((3, nw * K), np.float32)
    xs_all, ys_all, sval_all = states[0], states[1], states[2]
    indices = np.empty((2, nw * K), np.int32)
    cell_all, col_all = indices[0], indices[1]
    cc_flat = cum_cos.ravel()
    cs_flat = cum_sin.ravel()
    flat = table.ravel()
    whole_table = r0 == 0 and c0 == 0 and brows == rows and bcols == cols  # no index can fall outside
    block_size = np.int32(brows * bcols)
    # DistanceField.__call__'s index trunc((q - q0) h^-1) clamped to the table, with the float
    # clamped to [-1, size] first (the same index; keeps the int32 conversion defined), int32 so
    # that the loop vectorises
    x_hi, y_hi = np.float32(cols), np.float32(rows)
    lo_f = np.float32(-1.0)
    c_last, r_last = np.int32(cols - 1), np.int32(rows - 1)
    zero = np.int32(0)
    c0_32, r0_32, bcols32 = np.int32(c0), np.int32(r0), np.int32(bcols)
    for i in range(nv):
        L32 = step_len[i]
        peds_near = False
        for p in range(P):
            peds_near = peds_near or ped_near[i, p]
        for q in range(nw * K):
            xk = cc_flat[q] * L32 + x32
            yk = cs_flat[q] * L32 + y32
            xs_all[q] = xk
            ys_all[q] = yk
            jx = min(max(np.int32(min(max((xk - fx0_32) * finv32, lo_f), x_hi)), zero), c_last) - c0_32
            jy = min(max(np.int32(min(max((yk - fy0_32) * finv32, lo_f), y_hi)), zero), r_last) - r0_32
            cell_all[q] = jy * bcols32 + jx
            col_all[q] = jx
        if not whole_table:  # a tile: every state must fall into it
            for q in range(nw * K):
                if col_all[q] < zero or col_all[q] >= bcols32 or cell_all[q] < zero or cell_all[q] >= block_size:
                    return False, gap, end_x, end_y, end_static
        for q in range(nw * K):  # the gather on its own (a loop that also computes indices does not vectorise)
            sval_all[q] = flat[cell_all[q]]
        for j in range(nw):
            base = j * K  # rollout j's states (indices, not slices: a view costs its reference counts)
            smin = np.float32(np.inf)
            for k in range(K):
                smin = min(smin, sval_all[j * K + k])
            g = smin - reach32
            if peds_near:
                for p in range(P):
                    if ped_near[i, p]:
                        d2min = np.float32(np.inf)
                        for k in range(K):
                            dx = xs_all[base + k] - ped_x[p, k]
                            dy = ys_all[base + k] - ped_y[p, k]
                            d2 = dx * dx
                            d2 += dy * dy
                            d2min = min(d2min, d2)
                        other = np.float64(np.sqrt(d2min)) - ped_reach[p]
                        if other < np.float64(g):  # np.minimum in float64, rounded into the float32 gap
                            g = np.float32(other)
            gap[i, j] = g
            end_x[i, j] = xs_all[base + K - 1]
            end_y[i, j] = ys_all[base + K - 1]
            end_static[i, j] = sval_all[j * K + K - 1]

    return True, gap, end_x, end_y, end_static


@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _free_arc_filters(v, w, gap, end_x, end_y, end_static, end_theta, table, r0, c0, fx0, fy0, finv, rows, cols,
                      allowed, reach, v0, w0, cfg, icfg, lip):
    """Va (DWAPlanner._free_arc and the va modes) on the clear rollouts, then the curvature window
    and prefer_motion: (ok, admissible, va_excluded_speed, va_excluded_yaw); ok False: a state
    fell outside the table block."""
    nv, nw = gap.shape
    K = icfg[STEPS]
    va_mode = icfg[VA_MODE]
    dt, cap, a_v, a_w = cfg[DT], cfg[VA_CAP], cfg[MAX_ACCEL], cfg[MAX_YAW_ACCEL]
    curve_r = cfg[CURVE_R]  # r_min (1 + margin); 0: no curvature limit
    brows, bcols = table.shape
    fx0_32, fy0_32, finv32 = np.float32(fx0), np.float32(fy0), np.float32(finv)
    allowed32 = np.float32(allowed)
    horizon = dt * K
    ds = cap / 4 if cap / 4 < 0.05 else 0.05
    min_start = np.inf
    for i in range(nv):
        arc = v[i] * horizon
        if arc < cap and v[i] > 1e-9:
            min_start = min(min_start, arc)
    n = int(np.ceil((cap - min_start) / ds)) if min_start < np.inf else 0
    limit32 = np.float32(reach + allowed)
    # A free-arc sample s along the arc from the rollout's end e cannot touch while
    # T(e) >= limit + s + skip_margin: the table is a 1-Lipschitz function of the cell centres
    # (a distance to a set, clipped, lowered by other distances to sets, rounded to float32), a
    # point's cell centre is within h of it (2 h allowing for the float32 index), and the chord
    # is no longer than the arc. Such samples are not computed: the result is the same.
    skip_margin = lip
    admissible = np.zeros((nv, nw), np.bool_)
    excluded_speed = 0
    excluded_yaw = 0
    # sin / cos of each end heading, made when a sample first needs them (the same values for
    # every speed; none at all where every sample is skipped)
    end_sin_cos = np.empty((2, nw))
    sin_end, cos_end = end_sin_cos[0], end_sin_cos[1]
    have_end = np.zeros(nw, np.bool_)
    for i in range(nv):
        vi = v[i]
        start_arc = vi * horizon
        short = start_arc < cap and vi > 1e-9
        for j in range(nw):
            if gap[i, j] < allowed32:  # touches something: dropped
                continue
            dist = cap
            if short:
                th0 = end_theta[j]
                wj = w[j]
                xe, ye = np.float64(end_x[i, j]), np.float64(end_y[i, j])
                room = np.float64(end_static[i, j]) - (reach + allowed) - skip_margin
                first = 0  # the samples before it cannot touch
                while first < n and (first + 1) * ds <= room:
                    first += 1
                if first < n and not have_end[j]:
                    sin_end[j], cos_end[j] = math.sin(th0), math.cos(th0)
                    have_end[j] = True
                sin0, cos0 = sin_end[j], cos_end[j]
                for m in range(first, n):
                    before = start_arc if m == 0 else start_arc + m * ds  # arc length at sample m - 1
                    if before >= cap:
                        break  # dist = min(before, cap) = cap from here on
                    t = ((m + 1) * ds) / vi
                    if abs(wj) > 1e-9:
                        a = th0 + wj * t
                        dx = (math.sin(a) - sin0) * vi / wj
                        dy = (cos0 - math.cos(a)) * vi / wj
                    else:
                        dx = cos0 * vi * t
                        dy = sin0 * vi * t
                    ex, ey = np.float32(xe + dx), np.float32(ye + dy)
                    jx = _index(ex, fx0_32, finv32, cols) - c0
                    jy = _index(ey, fy0_32, finv32, rows) - r0
                    if jx < 0 or jx >= bcols or jy < 0 or jy >= brows:
                        return False, admissible, 0, 0
                    if table[jy, jx] < limit32:
                        dist = before
                        break
            speed_ok = vi <= math.sqrt(2 * dist * a_v)
            yaw_ok = abs(w[j]) <= math.sqrt(2 * dist * a_w)
            if not speed_ok:
                excluded_speed += 1
            elif not yaw_ok:
                excluded_yaw += 1
            ok = True
            if va_mode == 0 or va_mode == 1:
                ok = ok and speed_ok
            if va_mode == 0 or va_mode == 2:
                ok = ok and yaw_ok
            admissible[i, j] = ok
    if curve_r != 0.0:
        bend = 2 * curve_r * abs(w0) - v0 - 1e-12
        arcs = np.zeros((nv, nw), np.bool_)
        any_moving_arc = False
        for i in range(nv):
            for j in range(nw):
                a = admissible[i, j] and abs(w[j]) <= v[i] / curve_r
                if v0 > 1e-9:
                    a = a and v[i] >= bend
                arcs[i, j] = a
                any_moving_arc = any_moving_arc or (a and v[i] > 1e-9)
        gives_way = icfg[GIVES_WAY] != 0
        if any_moving_arc or not gives_way:  # else the limit gives way: admissible stays the article's
            for i in range(nv):
                for j in range(nw):
                    if any_moving_arc:
                        admissible[i, j] = arcs[i, j]
                    else:
                        admissible[i, j] = admissible[i, j] and not v[i] > 1e-9
    if icfg[PREFER_MOTION]:
        any_moving = False
        for i in range(nv):
            for j in range(nw):
                any_moving = any_moving or (admissible[i, j] and v[i] > 1e-9)
        if any_moving:
            for i in range(nv):
                if not v[i] > 1e-9:
                    for j in range(nw):
                        admissible[i, j] = False

    return True, admissible, excluded_speed, excluded_yaw


@njit(cache=True)
def dwa_step(v, w, cos_t, sin_t, times, x, y, theta, v0, w0, goal, start, table, r0, c0, fx0, fy0, finv, rows, cols,
             ped_pos, ped_vel, ped_rad, cfg, icfg, terms, weights):
    """The decision of one DWA step for the sampled window v x w (see the module docstring): the
    robot at (x, y, theta) driving (v0, w0), the local goal and the segment's start, the field's
    table block (r0, c0 its offset in the table of rows x cols points, world x = fx0 + col / finv),
    the visible pedestrians.

    Returns (status, v, omega, braking, admissible, va_excluded_speed, va_excluded_yaw); status 1:
    some state fell outside the table block (r0, c0 its offset), nothing else is valid then.
    """
    K = icfg[STEPS]
    dt = cfg[DT]
    reach = cfg[REACH]
    curve_r = cfg[CURVE_R]  # r_min (1 + margin); 0: no curvature limit
    fx0_32, fy0_32, finv32 = np.float32(fx0), np.float32(fy0), np.float32(finv)
    brows, bcols = table.shape
    nv, nw = v.size, w.size
    fail = (1, 0.0, 0.0, False, 0, 0, 0)

    # --- clearance now (DistanceField.at in float64, then the pedestrians' discs)
    ix = min(max(int((x - fx0) * finv), 0), cols - 1)
    iy = min(max(int((y - fy0) * finv), 0), rows - 1)
    if iy - r0 < 0 or iy - r0 >= brows or ix - c0 < 0 or ix - c0 >= bcols:
        return fail
    now = np.float64(table[iy - r0, ix - c0]) - reach
    P = ped_pos.shape[0]
    ped_reach = np.empty(P)
    nearest = np.int64(-1)
    if P:
        closest = np.inf
        nearest_gap = np.inf
        for p in range(P):
            ped_reach[p] = ped_rad[p] + reach
            centre = math.hypot(ped_pos[p, 0] - x, ped_pos[p, 1] - y)
            closest = min(closest, centre - ped_reach[p])
            if centre - ped_rad[p] < nearest_gap:  # argmin: the first minimum
                nearest_gap = centre - ped_rad[p]
                nearest = p
        if closest < now:
            now = closest
    allowed = now - 1e-9 if now - 1e-9 < 0.0 else 0.0
    reach32 = np.float32(reach)
    ped_xy = np.empty((2, P, K), np.float32)
    ped_x, ped_y = ped_xy[0], ped_xy[1]
    for p in range(P):
        for k in range(K):
            ped_x[p, k] = np.float32(ped_pos[p, 0] + ped_vel[p, 0] * np.float64(times[k]))
            ped_y[p, k] = np.float32(ped_pos[p, 1] + ped_vel[p, 1] * np.float64(times[k]))

    # --- rollouts (rollout_time_major): sequential float32 cumulative sums of the heading table
    cum = np.empty((2, nw, K), np.float32)  # by omega: a rollout's states are contiguous
    cum_cos, cum_sin = cum[0], cum[1]
    for j in range(nw):
        cc, cs = cos_t[0, j], sin_t[0, j]
        cum_cos[j, 0], cum_sin[j, 0] = cc, cs
        for k in range(1, K):
            cc += cos_t[k, j]
            cs += sin_t[k, j]
            cum_cos[j, k], cum_sin[j, k] = cc, cs
    step_len = np.empty(nv, np.float32)
    for i in range(nv):
        step_len[i] = np.float32(v[i] * dt)
    end_theta = np.empty(nw)
    for j in range(nw):
        end_theta[j] = theta + w[j] * dt * K
    x32, y32 = np.float32(x), np.float32(y)

    clear_cap32 = np.float32(cfg[CLEARANCE_CAP])
    lip = 4.0 / finv + 1e-3 + 1e-6 * (abs(x) + abs(y) + 100.0)  # 2 h of look-up + float32 rounding
    ok, gap, end_x, end_y, end_static = _gaps(v, cum_cos, cum_sin, step_len, x, y, table, r0, c0, fx0, fy0, finv,
                                              rows, cols, ped_x, ped_y, ped_reach, reach32, clear_cap32, lip)
    if not ok:
        return fail
    ok, admissible, excluded_speed, excluded_yaw = _free_arc_filters(
        v, w, gap, end_x, end_y, end_static, end_theta, table, r0, c0, fx0, fy0, finv, rows, cols, allowed, reach,
        v0, w0, cfg, icfg, lip)
    if not ok:
        return fail

    n_ok = np.int64(0)
    for i in range(nv):
        for j in range(nw):
            n_ok += admissible[i, j]
    if n_ok == 0:
        # nothing admissible: with curvature_gives_way the limit gives way here too (the article's braking)
        brake_r = 0.0 if icfg[GIVES_WAY] != 0 else curve_r
        ok, vb, wb = _brake(v, w, gap, clear_cap32, cum_cos, cum_sin, step_len, x32, y32, table, r0, c0, rows, cols,
                        fx0_32, fy0_32, finv32, ped_pos, ped_vel, ped_reach, times, allowed, reach, brake_r, v0, w0, K)
        if not ok:
            return fail
        return 0, vb, wb, True, 0, excluded_speed, excluded_yaw
    best = _score(v, w, admissible, n_ok, end_x, end_y, end_theta, gap, clear_cap32, theta, goal, start,
                  ped_vel, nearest, terms, weights, icfg[MINMAX] != 0)
    return 0, v[best // nw], w[best % nw], False, n_ok, excluded_speed, excluded_yaw



@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _brake(v, w, gap, clear_cap32, cum_cos, cum_sin, step_len, x32, y32, table, r0, c0, rows, cols,
           fx0_32, fy0_32, finv32, ped_pos, ped_vel, ped_reach, times, allowed, reach, curve_r, v0, w0, K):
    """DWAPlanner._brake with _first_contact: (ok, v, omega) of the braking step; not ok: a state
    fell outside the table block."""
    nv, nw = gap.shape
    brows, bcols = table.shape
    row = 0
    if curve_r != 0.0 and v0 > 1e-9:
        bend = 2 * curve_r * abs(w0) - v0 - 1e-12
        row = nv - 1
        for i in range(nv):
            if v[i] >= bend:
                row = i
                break
    static_limit = np.float32(allowed + reach)
    vb = v[row]
    P = ped_pos.shape[0]
    preference = np.empty(nw)
    for j in range(nw):
        ttc = K + 1
        for k in range(K):
            xk = cum_cos[j, k] * step_len[row] + x32
            yk = cum_sin[j, k] * step_len[row] + y32
            jx = _index(xk, fx0_32, finv32, cols) - c0
            jy = _index(yk, fy0_32, finv32, rows) - r0
            if jx < 0 or jx >= bcols or jy < 0 or jy >= brows:
                return False, 0.0, 0.0
            touching = table[jy, jx] < static_limit
            for p in range(P):
                limit = ped_reach[p] + allowed
                if limit > 0:
                    t = np.float64(times[k])
                    dx = np.float64(xk) - (ped_pos[p, 0] + ped_vel[p, 0] * t)
                    dy = np.float64(yk) - (ped_pos[p, 1] + ped_vel[p, 1] * t)
                    touching = touching or dx * dx + dy * dy < limit * limit
            if touching:
                ttc = k
                break
        preference[j] = np.float64(ttc) + np.float64(np.float32(1e-3) * min(gap[row, j], clear_cap32))
    if curve_r != 0.0 and vb > 1e-9:
        excess = np.empty(nw)
        for j in range(nw):
            excess[j] = max(abs(w[j]) - vb / curve_r, 0.0)
        least = excess[0]
        for j in range(1, nw):
            least = min(least, excess[j])
        least += 1e-9
        for j in range(nw):
            if not excess[j] <= least:
                preference[j] = -np.inf
    best = 0
    for j in range(1, nw):
        if preference[j] > preference[best]:
            best = j
    return True, vb, w[best]
