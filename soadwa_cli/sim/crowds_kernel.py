"""numba kernels of the social force model (the references: :mod:`soadwa_cli.sim.crowds`), with
the same floats.

* :func:`nearest_obstacle_points`: ``crowds.nearest_obstacle_points`` one walker at a time (the
  same window of cells, the same comparisons, floor, clip, + - *; ties to the first cell of the
  window in row-major order, as ``np.argmin``): bit-identical.
* :func:`social_force_exponents` and :func:`social_force_finish`: one step of
  ``SocialForceCrowd.forces`` + ``SocialForceCrowd._step`` (Helbing & Molnar 1995 as in
  pysocialforce 1.1.2; see the module docstring of :mod:`soadwa_cli.sim.crowds`) split at its
  exponentials. The first computes, element by element and in the reference's order of
  operations, every argument of ``np.exp`` in the step: -b/sigma of the elliptical potential at
  r_ab, r_ab + (delta, 0) and r_ab + (0, delta) for each pair (walkers, and the robot as one more
  column when seen), and -|r_aB|/r of the obstacle potential at the three points of each walker.
  The caller applies ``np.exp`` to that one array, so the exponentials are numpy's own on every
  machine (numpy may use its own SIMD exp, which can differ from libm's, that numba would call,
  in the last bit; numpy's exp is elementwise, the same function of each element whatever the
  array). The second finishes: the potentials' forward differences, the field-of-view weights,
  the sums over b by numpy's pairwise summation (``critics_kernel._pairwise_sum`` after numpy's
  identity 0, as ``.sum(axis=1)`` on a contiguous row), the forces added in the dict's order from
  0, the seeded random force (drawn by the caller with ``rng.normal``), the speed cap (numpy's
  ``linalg.norm`` of two components is sqrt(x*x + y*y)) and the explicit update.

sqrt, + - * /, min / max and comparisons are IEEE-exact in numpy and here; hypot is the C
library's in both (``np.hypot`` and numba's ``math.hypot``). Tests (tests/test_crowds.py,
tests/test_episode_kernel.py) check bit-identity on random states and whole episodes.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.local_planning.critics_kernel import _pairwise_sum

# the walkers' ends (ReactiveCrowd.ends), as next_waypoints takes them
END_TURN_BACK, END_RESPAWN, END_STOP = range(3)
ENDS = {"turn_back": END_TURN_BACK, "respawn": END_RESPAWN, "stop": END_STOP}
# the float parameters of a step, in this order (crowds.SocialForceCrowd._kernel_params)
(TAU, PED_FACTOR, PED_V0, SIGMA, ELLIPSE_STEP, DELTA, COS_FOV, FOV_FACTOR, ROBOT_FACTOR, OBSTACLE_FACTOR,
 OBSTACLE_U0, OBSTACLE_R, OBSTACLE_RANGE, DT, MAX_SPEED_MULTIPLIER) = range(15)


@njit(cache=True, inline="always")
def _clip(x, lo, hi):
    """numpy's clip of a float: min(max(x, lo), hi) with max(a, b) = a > b ? a : b (and min alike)."""
    m = x if x > lo else lo
    return m if m < hi else hi


@njit(cache=True, inline="always")
def _nearest_one(occ, res, ox, oy, x, y, reach, half):
    """The nearest occupied square point to (x, y) within `reach` in the window of half-side `half`
    cells: (qx, qy, found)."""
    height, width = occ.shape
    cx0 = np.int64(math.floor((x - ox) / res + 0.5))
    cy0 = np.int64(math.floor((y - oy) / res + 0.5))
    best = np.inf
    bqx = 0.0
    bqy = 0.0
    for oy_ in range(-half, half + 1):
        cy = cy0 + oy_
        centre_y = oy + cy * res
        qy = _clip(y, centre_y - res / 2, centre_y + res / 2)
        dy = qy - y
        for ox_ in range(-half, half + 1):
            cx = cx0 + ox_
            centre_x = ox + cx * res
            qx = _clip(x, centre_x - res / 2, centre_x + res / 2)
            if cy < 0 or cy >= height or cx < 0 or cx >= width or not occ[cy, cx]:
                continue
            dx = qx - x
            d2 = dy * dy + dx * dx
            if d2 < best:  # the first minimum in row-major order
                best, bqx, bqy = d2, qx, qy
    if best <= reach * reach:
        return bqx, bqy, True
    return 0.0, 0.0, False


@njit(cache=True)
def nearest_obstacle_points(occ, res, ox, oy, pos, reach):
    """``crowds.nearest_obstacle_points`` of the points pos (P, 2) on the occupancy `occ` (height,
    width) bool: (closest (P, 2), found (P,)), the same floats."""
    n = pos.shape[0]
    closest = np.zeros((n, 2))
    found = np.zeros(n, dtype=np.bool_)
    half = int(math.ceil(reach / res)) + 1
    for i in range(n):
        qx, qy, f = _nearest_one(occ, res, ox, oy, pos[i, 0], pos[i, 1], reach, half)
        closest[i, 0] = qx
        closest[i, 1] = qy
        found[i] = f
    return closest, found


@njit(cache=True, inline="always")
def _ellipse_exponent(rx, ry, s, dx, dy, sigma):
    """-b / sigma for the separation (rx, ry), s = dT v_b, e_b = (dx, dy) (crowds.ellipse_b)."""
    qx = rx - s * dx
    qy = ry - s * dy
    root = math.sqrt(rx * rx + ry * ry) + math.sqrt(qx * qx + qy * qy)
    in_sqrt = root * root - s * s  # numpy's ** 2 is a square: x * x
    b = 0.5 * math.sqrt(max(in_sqrt, 0.0))
    return -b / sigma


@njit(cache=True)
def social_force_exponents(pos, vel, points, target, done, start_time, v0, t_prev, robot, sees_robot,
                           occ, res, ox, oy, fp):
    """The first half of a step: (x, e, desired, closest, found). x: every exponent of the step,
    flat: [3, P, B] of the pedestrian potential (at r_ab, + (delta, 0), + (0, delta); B = P, + 1
    column for the robot when seen), then [3, P] of the obstacle potential. e (P, 2): the desired
    directions (``desired_directions``), desired (P, 2) the desired force. `robot`: x, y, vx, vy,
    radius."""
    n = pos.shape[0]
    cols = n + 1 if sees_robot else n
    tau, sigma, step, delta = fp[TAU], fp[SIGMA], fp[ELLIPSE_STEP], fp[DELTA]
    e = np.zeros((n, 2))
    desired = np.empty((n, 2))
    speeds = np.empty(cols)
    dirs = np.empty((cols, 2))
    for i in range(n):
        gx = points[i, target[i], 0] - pos[i, 0]
        gy = points[i, target[i], 1] - pos[i, 1]
        norm = math.hypot(gx, gy)
        if norm > 0 and not (done[i] or t_prev < start_time[i]):
            e[i, 0] = gx / norm
            e[i, 1] = gy / norm
        desired[i, 0] = (v0[i] * e[i, 0] - vel[i, 0]) / tau
        desired[i, 1] = (v0[i] * e[i, 1] - vel[i, 1]) / tau
        speeds[i] = math.sqrt(vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1])
        dirs[i, 0] = e[i, 0]
        dirs[i, 1] = e[i, 1]
    if sees_robot:
        rs = math.hypot(robot[2], robot[3])
        speeds[n] = rs
        if rs > 0:
            dirs[n, 0] = robot[2] / rs
            dirs[n, 1] = robot[3] / rs
        else:
            dirs[n, 0] = 0.0
            dirs[n, 1] = 0.0
    x = np.empty(3 * n * cols + 3 * n)
    plane = n * cols
    for a in range(n):
        for b in range(cols):
            if b < n:
                rx = pos[a, 0] - pos[b, 0]
                ry = pos[a, 1] - pos[b, 1]
            else:  # from the robot disc's edge
                rx = pos[a, 0] - robot[0]
                ry = pos[a, 1] - robot[1]
                dist = math.hypot(rx, ry)
                shrink = max(dist - robot[4], 1e-6) / max(dist, 1e-12)
                rx = rx * shrink
                ry = ry * shrink
            s = step * speeds[b]
            k = a * cols + b
            x[k] = _ellipse_exponent(rx, ry, s, dirs[b, 0], dirs[b, 1], sigma)
            x[plane + k] = _ellipse_exponent(rx + delta, ry + 0.0, s, dirs[b, 0], dirs[b, 1], sigma)
            x[2 * plane + k] = _ellipse_exponent(rx + 0.0, ry + delta, s, dirs[b, 0], dirs[b, 1], sigma)
    closest, found = nearest_obstacle_points(occ, res, ox, oy, pos, fp[OBSTACLE_RANGE])
    base = 3 * plane
    r = fp[OBSTACLE_R]
    for a in range(n):
        rx = pos[a, 0] - closest[a, 0]
        ry = pos[a, 1] - closest[a, 1]
        x[base + a] = -math.sqrt(rx * rx + ry * ry) / r
        px, py = rx + delta, ry + 0.0
        x[base + n + a] = -math.sqrt(px * px + py * py) / r
        px, py = rx + 0.0, ry + delta
        x[base + 2 * n + a] = -math.sqrt(px * px + py * py) / r
    return x, e, desired, found


@njit(cache=True)
def social_force_finish(ex, e, desired, found, pos, vel, v0, sees_robot, noise, add_noise, fp):
    """The second half of a step from ex = np.exp(x): (new positions, new velocities, the total
    force without the random one), the reference's floats."""
    n = pos.shape[0]
    cols = n + 1 if sees_robot else n
    plane = n * cols
    v0p, delta, cos_fov, fov_factor = fp[PED_V0], fp[DELTA], fp[COS_FOV], fp[FOV_FACTOR]
    u0, dt = fp[OBSTACLE_U0], fp[DT]
    row_x = np.empty(max(cols, 1))
    row_y = np.empty(max(cols, 1))
    force = np.empty((n, 2))
    new_vel = np.empty((n, 2))
    new_pos = np.empty((n, 2))
    base = 3 * plane
    for a in range(n):
        for b in range(cols):
            k = a * cols + b
            if b == a:  # not a pair: 0 force, weight 0
                row_x[b] = 0.0 * 0.0
                row_y[b] = 0.0 * 0.0
                continue
            v = v0p * ex[k]
            fx = -(v0p * ex[plane + k] - v) / delta
            fy = -(v0p * ex[2 * plane + k] - v) / delta
            in_sight = -(e[a, 0] * fx + e[a, 1] * fy) > math.sqrt(fx * fx + fy * fy) * cos_fov
            weight = fp[ROBOT_FACTOR] if b == n else fp[PED_FACTOR]
            w = (1.0 if in_sight else fov_factor) * weight
            row_x[b] = w * fx
            row_y[b] = w * fy
        ped_x = 0.0 + _pairwise_sum(row_x, cols)
        ped_y = 0.0 + _pairwise_sum(row_y, cols)
        if found[a]:
            v = u0 * ex[base + a]
            obs_x = fp[OBSTACLE_FACTOR] * -((u0 * ex[base + n + a] - v) / delta)
            obs_y = fp[OBSTACLE_FACTOR] * -((u0 * ex[base + 2 * n + a] - v) / delta)
        else:
            obs_x = fp[OBSTACLE_FACTOR] * 0.0
            obs_y = fp[OBSTACLE_FACTOR] * 0.0
        fx = ((0.0 + desired[a, 0]) + ped_x) + obs_x
        fy = ((0.0 + desired[a, 1]) + ped_y) + obs_y
        force[a, 0] = fx
        force[a, 1] = fy
        if add_noise:
            fx = fx + noise[a, 0]
            fy = fy + noise[a, 1]
        ux = vel[a, 0] + dt * fx
        uy = vel[a, 1] + dt * fy
        speed = math.sqrt(ux * ux + uy * uy)
        if speed > 0:
            factor = min(1.0, (fp[MAX_SPEED_MULTIPLIER] * v0[a]) / speed)
        else:
            factor = 0.0
        new_vel[a, 0] = ux * factor
        new_vel[a, 1] = uy * factor
        new_pos[a, 0] = pos[a, 0] + dt * new_vel[a, 0]
        new_pos[a, 1] = pos[a, 1] + dt * new_vel[a, 1]
    return new_pos, new_vel, force


@njit(cache=True)
def next_waypoints(pos, vel, points, target, direction, done, n_points, ends, respawn_vel, radius, jumped):
    """``ReactiveCrowd._next_waypoints``: each walker within `radius` of its waypoint takes the
    next, or at the last one turns back, respawns at its first point (with the velocity
    `respawn_vel`, its speed along its first segment: ``loop_parts.respawn_velocity``; ``jumped``)
    or stops; `pos`, `vel` and the walk state are updated in place."""
    n = pos.shape[0]
    reached = np.zeros(n, np.bool_)
    for i in range(n):
        jumped[i] = False
        gx = points[i, target[i], 0] - pos[i, 0]
        gy = points[i, target[i], 1] - pos[i, 1]
        reached[i] = math.hypot(gx, gy) < radius and not done[i]
    for i in range(n):
        if not reached[i]:
            continue
        nxt = target[i] + direction[i]
        if 0 <= nxt < n_points[i]:
            target[i] = nxt
        elif ends[i] == END_TURN_BACK:
            direction[i] = -direction[i]
            target[i] += direction[i]
        elif ends[i] == END_RESPAWN:
            pos[i, 0], pos[i, 1] = points[i, 0, 0], points[i, 0, 1]
            vel[i, 0], vel[i, 1] = respawn_vel[i, 0], respawn_vel[i, 1]
            direction[i], target[i] = 1, 1
            jumped[i] = True
        else:
            done[i] = True
