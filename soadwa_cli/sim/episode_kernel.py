"""numba kernels of the closed loop around the DWA step (see :func:`soadwa_cli.sim.episode.run_episode`).

Each kernel mirrors a numpy reference, with the same float operations in the same order, so that
its results are the very floats of the reference (tested in tests/test_episode_kernel.py):

* :func:`reveal` -- :meth:`soadwa_cli.sim.world.Sensor.sense` with the unknown cells'
  :class:`~soadwa_cli.sim.world.CellIndex` (the same revealed cells, in the same row-major order);
* :func:`in_range` -- :meth:`Sensor.in_range` (the pedestrians whose disc is within the sensor range);
* :func:`waypoint_index` -- :meth:`soadwa_cli.local_planning.guidance.WaypointGuidance.update`, with
  the blocked-waypoint test read from a dense :class:`~soadwa_cli.grids.distance_field.DistanceField`
  table by the float32 index arithmetic of ``DistanceField.__call__``;
* :func:`pedestrian_gap` -- ``episode._pedestrian_gap`` (the smallest distance of two linear motions);
* :func:`advance` -- everything of a control step after the DWA decision: the unicycle step of
  :func:`soadwa_cli.robot.step`, the screen by ``DistanceField.at`` of the coarse true field, the
  exact swept-segment test ``grids.geometry.short_segment_clearance`` (through the clearance kernel
  ``soadwa_cli.grids.geometry_kernel.segment_clearance``, which computes the same float: the minimum over a
  superset of the squares within reach, capped at reach), the pedestrian check and the
  reached / stuck tests. It writes the step's pose, command, time and clearance into the
  episode's arrays.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.grids.geometry_kernel import segment_clearance as _segment_clearance


# advance(): the packed constants `par` (float64) ...
DT, RADIUS, FIELD_ERR, TRUTH_H, TX0, TY0, TINV_H, T_RES, T_OX, T_OY, GOAL_X, GOAL_Y, GOAL_TOL, G_OX, G_OY, G_RES, \
    STUCK_PROGRESS, STUCK_TIME = range(18)
N_PAR = 18
# ... and the loop state `st` (float64), read and written: the pose and the stuck test's record
ST_X, ST_Y, ST_THETA, ST_BEST_PROGRESS, ST_BEST_TIME = range(5)
# advance()'s status
CONTINUE, COLLISION, REACHED, STUCK = 0, 1, 2, 3
NO_HIT, STATIC_HIT = -2, -1


@njit(cache=True)
def in_range(pos, vel, rad, x, y, range_m):
    """``Sensor.in_range``: positions, velocities and radii of the pedestrians whose disc comes
    within `range_m` of (x, y), in their order (new arrays, as the reference's)."""
    seen = np.zeros(pos.shape[0], dtype=np.bool_)
    n = 0
    for i in range(pos.shape[0]):
        if math.hypot(pos[i, 0] - x, pos[i, 1] - y) - rad[i] <= range_m:
            seen[i] = True
            n += 1
    out_pos = np.empty((n, 2))
    out_vel = np.empty((n, 2))
    out_rad = np.empty(n)
    j = 0
    for i in range(pos.shape[0]):
        if seen[i]:
            out_pos[j, 0], out_pos[j, 1] = pos[i, 0], pos[i, 1]
            out_vel[j, 0], out_vel[j, 1] = vel[i, 0], vel[i, 1]
            out_rad[j] = rad[i]
            j += 1
    return out_pos, out_vel, out_rad


@njit(cache=True)
def reveal(x, y, cells_xs, cells_ys, starts, blocks_x, block, test_all, width, height, ox, oy, res, range_m,
           revealed):
    """``Sensor.sense``: the unknown cells newly in range of (x, y) as (N, 2) int64 x, y in row-major
    order (by y, then x), marked in `revealed` [y, x].

    The candidates are those of ``CellIndex.within`` over the window of ``Sensor._bounds`` (every
    cell when `test_all`), tested by the square-to-centre distance of ``Sensor.window``. They come
    block row by block row, the blocks of a row from left to right and each block's cells in
    row-major order, so the cells of one map row come in increasing x: a stable counting sort by
    row gives the reference's lexsort order without a comparison sort.
    """
    n = cells_xs.shape[0]
    half = res / 2
    r2 = range_m ** 2
    found = np.empty(n, dtype=np.int64)  # indices into cells_xs / cells_ys, in candidate order
    m = 0
    if test_all:
        for i in range(n):
            if _in_range(cells_xs[i], cells_ys[i], x, y, ox, oy, res, half, r2, revealed):
                found[m] = i
                m += 1
    else:
        r = range_m + res  # Sensor._bounds
        x0 = min(max(int(math.floor((x - r - ox) / res)), 0), width)
        x1 = min(max(int(math.ceil((x + r - ox) / res)) + 1, 0), width)
        y0 = min(max(int(math.floor((y - r - oy) / res)), 0), height)
        y1 = min(max(int(math.ceil((y + r - oy) / res)) + 1, 0), height)
        if x1 > x0 and y1 > y0:
            bx0, bx1 = x0 // block, (x1 - 1) // block
            for by in range(y0 // block, (y1 - 1) // block + 1):
                for i in range(starts[by * blocks_x + bx0], starts[by * blocks_x + bx1 + 1]):
                    if _in_range(cells_xs[i], cells_ys[i], x, y, ox, oy, res, half, r2, revealed):
                        found[m] = i
                        m += 1
    out = np.empty((m, 2), dtype=np.int64)
    if m == 0:
        return out
    lo, hi = cells_ys[found[0]], cells_ys[found[0]]
    for j in range(m):
        lo = min(lo, cells_ys[found[j]])
        hi = max(hi, cells_ys[found[j]])
    slot = np.zeros(hi - lo + 2, dtype=np.int64)  # counting sort by row: first the counts ...
    for j in range(m):
        slot[cells_ys[found[j]] - lo + 1] += 1
    for r in range(1, slot.shape[0]):  # ... then each row's first slot
        slot[r] += slot[r - 1]
    for j in range(m):
        i = found[j]
        cx, cy = cells_xs[i], cells_ys[i]
        pos = slot[cy - lo]
        slot[cy - lo] += 1
        out[pos, 0], out[pos, 1] = cx, cy
        revealed[cy, cx] = True
    return out


@njit(cache=True, inline="always")
def _in_range(cx, cy, x, y, ox, oy, res, half, r2, revealed):
    """Sensor.sense's test of one unknown cell: newly in range?"""
    dx = max(abs(ox + cx * res - x) - half, 0.0)
    dy = max(abs(oy + cy * res - y) - half, 0.0)
    return dy ** 2 + dx ** 2 <= r2 and not revealed[cy, cx]


@njit(cache=True)
def waypoint_index(points, index, px, py, switch_radius, check, flat, rows, cols, x0_32, y0_32, inv_h32, radius):
    """The new local-goal index of ``WaypointGuidance.update`` for the robot at (px, py).

    With `check`, a waypoint is blocked when the dense field table `flat` (``DistanceField.flat``,
    `rows` x `cols`) gives a clearance below `radius` there, looked up as ``DistanceField.__call__``
    does: ``x0_32``, ``y0_32``, ``inv_h32`` are the float32-rounded origin and inverse spacing.
    """
    last = points.shape[0] - 1
    while index < last:
        hx, hy = points[index, 0], points[index, 1]
        blocked = False
        if check:
            ix = min(max(int((hx - x0_32) * inv_h32), 0), cols - 1)
            iy = min(max(int((hy - y0_32) * inv_h32), 0), rows - 1)
            blocked = flat[iy * cols + ix] < radius
        if blocked or math.hypot(hx - px, hy - py) <= switch_radius:
            index += 1
            continue
        # WaypointGuidance._passed
        dx, dy = px - hx, py - hy
        dot = dx * (points[index + 1, 0] - hx) + dy * (points[index + 1, 1] - hy)
        if dot > 0.0 and math.hypot(dx, dy) <= 2 * switch_radius:
            index += 1
        else:
            break
    return index


@njit(cache=True)
def pedestrian_gap(p0x, p0y, p1x, p1y, q0, q1, radius_sum, out):
    """``episode._pedestrian_gap`` of the robot moving p0 -> p1 and every pedestrian q0[i] -> q1[i],
    written into `out`; returns the index of the smallest (the first, as ``np.argmin``)."""
    mx, my = p1x - p0x, p1y - p0y
    best = 0
    for i in range(q0.shape[0]):
        d0x, d0y = p0x - q0[i, 0], p0y - q0[i, 1]
        ddx = mx - (q1[i, 0] - q0[i, 0])
        ddy = my - (q1[i, 1] - q0[i, 1])
        denom = ddx ** 2 + ddy ** 2
        tau = -(d0x * ddx + d0y * ddy) / max(denom, 1e-15) if denom > 1e-15 else 0.0
        tau = min(max(tau, 0.0), 1.0)
        out[i] = math.hypot(d0x + tau * ddx, d0y + tau * ddy) - radius_sum[i]
        if out[i] < out[best]:
            best = i
    return best


@njit(cache=True)
def advance(k, v, omega, par, st, truth_table, occ, width, height, bounds, peds_now, peds_next, ped_reach, ped_gaps,
            geodesic, poses, vels, times, clear):
    """Step k of the loop after the DWA decision (v, omega): drive, check, record, decide.

    Mirrors the body of ``run_episode``'s loop from ``step(state, v, omega, dt)`` on. `par` holds the
    constants (indices DT ... STUCK_TIME), `bounds` the true map's (xmin, xmax, ymin, ymax), `st` the pose and stuck record (ST_*), updated in place;
    row k of `poses`, `times`, `clear` and row k - 1 of `vels` are written. Returns (status, hit):
    status CONTINUE, COLLISION, REACHED or STUCK; hit NO_HIT, STATIC_HIT or the pedestrian's index.
    """
    dt, radius = par[DT], par[RADIUS]
    x, y, theta = st[ST_X], st[ST_Y], st[ST_THETA]
    nx = x + v * dt * math.cos(theta)  # robot.step
    ny = y + v * dt * math.sin(theta)
    ntheta = theta + omega * dt
    vels[k - 1, 0], vels[k - 1, 1] = v, omega
    t_new = k * dt
    # DistanceField.at of the coarse true field
    ix = min(max(int((nx - par[TX0]) * par[TINV_H]), 0), truth_table.shape[1] - 1)
    iy = min(max(int((ny - par[TY0]) * par[TINV_H]), 0), truth_table.shape[0] - 1)
    static_gap = np.float64(truth_table[iy, ix]) - radius
    if static_gap < par[FIELD_ERR] + abs(v) * dt:  # near something: the exact test (see run_episode)
        reach = radius + par[FIELD_ERR] + 2 * par[TRUTH_H] + abs(v) * dt
        static_gap = _segment_clearance(occ, width, height, par[T_RES], par[T_OX], par[T_OY], bounds, x, y, nx, ny,
                                        reach, -1.0) - radius
    gap = static_gap
    hit = STATIC_HIT if static_gap < 0 else NO_HIT
    if peds_now.shape[0] > 0:
        nearest = pedestrian_gap(x, y, nx, ny, peds_now, peds_next, ped_reach, ped_gaps)
        gap = min(gap, ped_gaps[nearest])
        if hit == NO_HIT and ped_gaps[nearest] < 0:
            hit = nearest
    st[ST_X], st[ST_Y], st[ST_THETA] = nx, ny, ntheta
    poses[k, 0], poses[k, 1], poses[k, 2] = nx, ny, ntheta
    times[k] = t_new
    clear[k] = gap
    if hit != NO_HIT:
        return COLLISION, hit
    if math.hypot(nx - par[GOAL_X], ny - par[GOAL_Y]) <= par[GOAL_TOL]:
        return REACHED, hit
    cx = math.floor((nx - par[G_OX]) / par[G_RES] + 0.5)  # GridMap.world_to_cell
    cy = math.floor((ny - par[G_OY]) / par[G_RES] + 0.5)
    progress = geodesic[min(max(cy, 0), geodesic.shape[0] - 1), min(max(cx, 0), geodesic.shape[1] - 1)]
    if progress < st[ST_BEST_PROGRESS] - par[STUCK_PROGRESS]:
        st[ST_BEST_PROGRESS], st[ST_BEST_TIME] = progress, t_new
    elif t_new - st[ST_BEST_TIME] > par[STUCK_TIME]:
        return STUCK, hit
    return CONTINUE, hit
