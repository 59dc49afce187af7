"""nav2 MPPI's critics and the optimizer's arithmetic in numpy (the reference of
:mod:`soadwa_cli.local_planning.mppi_kernel`; :mod:`soadwa_cli.local_planning.mppi` runs them).

One small function per critic of ``nav2_mppi_controller/src/critics/*.cpp`` (nav2 is Apache-2.0:
read, rewritten here). Every function gets the batch's trajectories time-major, shape (T, B)
float32 (T time steps, B rollouts: x, y, yaw, the state velocities vx) and returns the cost it
adds to each rollout, (B,) float32. ``w`` is the critic's ``cost_weight``, ``p`` its
``cost_power``: nav2 adds ``(w c)^p`` for p > 1, ``w c`` for p = 1.

The arithmetic is float32 like nav2's (Eigen ``ArrayXXf``), and every sum runs over time (or over
path points) in order, one term after the other, as the kernel's loops do: so the reference and
the kernel make the very same float operations in the same order and agree to the bit (the
contract of :mod:`soadwa_cli.accel`). The few transcendental functions are the exceptions named
where they occur (atan2, in float64 rounded to float32); cos / sin / exp are polynomials of our
own in :func:`cos_sin` and :func:`exp_neg` (identical operations in numpy and numba).

The costmap (:func:`point_costs`): nav2's ``InflationLayer::computeCost`` of the exact distance d
to the nearest obstacle (the distance field, and the edge of every visible pedestrian's disc):
254 (lethal) at d <= 0, 253 (inscribed) at d <= robot radius r, trunc(252 exp(-k (d - r))) up to
the inflation radius R, 0 beyond. The truncated exponential is counted exactly: it is the number
of n in 1..251 with d <= d_n = r + ln(252 / n) / k (:func:`inflation_thresholds`).
"""

from __future__ import annotations

import numpy as np

F32 = np.float32
PI_F = F32(3.141592653589793)  # nav2 M_PIF
LETHAL, INSCRIBED = 254, 253

# fdlibm's __kernel_sin / __kernel_cos on [-pi/4, pi/4] and Cody-Waite's split of pi/2
INV_PIO2 = 6.36619772367581382433e-01
PIO2_HI = 1.57079632673412561417e+00  # the first 33 bits of pi/2: k * PIO2_HI is exact for |k| < 2^20
PIO2_LO = 6.07710050650619224932e-11
S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
# exp(x) = 2^n exp(r), r = x - n ln 2 in [-ln2 / 2, ln2 / 2], exp(r) by Taylor to degree 13 (error < 1e-17)
LOG2E = 1.4426950408889634
LN2_HI = 6.93147180369123816490e-01  # ln 2 with 21 trailing zero bits: n * LN2_HI is exact
LN2_LO = 1.90821492927058770002e-10
EXP_TAYLOR = tuple(1.0 / float(np.prod(np.arange(1, k + 1, dtype=np.float64))) for k in range(13, -1, -1))
EXP_MIN = -700.0  # below this exp is taken as 0 (a weight of nothing)


# ----------------------------------------------------------------------------- shared arithmetic


def cos_sin(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """float32 cos and sin of float32 angles: float64 polynomials (fdlibm's kernels after
    Cody-Waite's reduction, |error| < 1e-16) rounded to float32, made only of + - * and floor so
    that :mod:`mppi_kernel` repeats them to the bit. Valid for |yaw| < 1e5."""
    x = yaw.astype(np.float64)
    k = np.floor(x * INV_PIO2 + 0.5)
    r = (x - k * PIO2_HI) - k * PIO2_LO
    z = r * r
    s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    c = 1.0 - 0.5 * z + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))))
    q = k.astype(np.int64) & 3
    swap = (q & 1) == 1
    cv = np.where(swap, s, c)
    sv = np.where(swap, c, s)
    cv = np.where((q == 1) | (q == 2), -cv, cv)
    sv = np.where(q >= 2, -sv, sv)
    return cv.astype(F32), sv.astype(F32)


def exp_neg(x: np.ndarray) -> np.ndarray:
    """exp(x) for float64 x <= 0 (0 below EXP_MIN), by + - * floor and ldexp only (see cos_sin)."""
    x = np.asarray(x, np.float64)
    n = np.floor(x * LOG2E + 0.5)
    r = (x - n * LN2_HI) - n * LN2_LO
    p = np.full(x.shape, EXP_TAYLOR[0])
    for coef in EXP_TAYLOR[1:]:
        p = p * r + coef
    out = np.ldexp(p, np.where(x < EXP_MIN, 0, n).astype(np.int32))
    return np.where(x < EXP_MIN, 0.0, out)


def normalize_angles(a: np.ndarray) -> np.ndarray:
    """nav2 ``utils::normalize_angles`` in float32: fmod(a + pi, 2 pi), shifted into [-pi, pi)."""
    rem = np.fmod(a + PI_F, F32(2.0) * PI_F)
    return np.where(rem < 0, rem + PI_F, rem - PI_F).astype(F32)


def inflation_thresholds(radius: float, inflation_radius: float, cost_scaling_factor: float) -> np.ndarray:
    """d_n = r + ln(252 / n) / k for n = 251, 250, ..., 1 (ascending, float64): the cost of a
    point at distance d in (r, R] is the number of d_n >= d, i.e. trunc(252 exp(-k (d - r)))."""
    n = np.arange(251, 0, -1, dtype=np.float64)
    return radius + np.log(252.0 / n) / cost_scaling_factor


def inflation_buckets(radius: float, thresholds: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The same count as a table look-up (for the kernel): bucket(d) = int64((d - r) * inv_w) is
    monotone in d, and w is small enough that no two thresholds share a bucket, so for d in (r, R]
    the count of thresholds >= d is ``above[i] + (d <= inside[i])`` with i = bucket(d), above[i]
    the thresholds in later buckets and inside[i] the one in bucket i (or -inf). Exact."""
    gap = float(np.diff(thresholds).min()) if len(thresholds) > 1 else 1.0
    width = gap / 4
    while True:
        inv_w = 1.0 / width
        buckets = ((thresholds - radius) * inv_w).astype(np.int64)
        if (np.diff(buckets) > 0).all():
            break
        width /= 2
    size = int(buckets[-1]) + 2
    inside = np.full(size, -np.inf)
    inside[buckets] = thresholds
    above = (len(thresholds) - np.searchsorted(buckets, np.arange(size), side="right")).astype(np.int64)
    return inv_w, above, inside


def costs_of_distance(d: np.ndarray, radius: float, inflation_radius: float, thresholds: np.ndarray) -> np.ndarray:
    """nav2's inflation cost (float32 0..254) of float64 distances d (module docstring)."""
    count = len(thresholds) - np.searchsorted(thresholds, d, side="left")  # thresholds >= d
    cost = np.where(d <= inflation_radius, count, 0)
    cost = np.where(d <= radius, INSCRIBED, cost)
    return np.where(d <= 0.0, LETHAL, cost).astype(F32)


def clearance(x: np.ndarray, y: np.ndarray, field, ped_pos: np.ndarray, ped_radius: np.ndarray) -> np.ndarray:
    """float64 distance to the nearest obstacle: the field at the float32 points, and each
    pedestrian disc's edge, sqrt((x - px)^2 + (y - py)^2) - r_p in float64 (pedestrians marked
    where they are now, as a laser marks them in nav2's costmap)."""
    d = np.asarray(field(x, y), np.float32).astype(np.float64)
    xd, yd = x.astype(np.float64), y.astype(np.float64)
    for (px, py), pr in zip(np.asarray(ped_pos, np.float64), np.asarray(ped_radius, np.float64)):
        dx = xd - px
        dy = yd - py
        np.minimum(d, np.sqrt(dx * dx + dy * dy) - pr, out=d)
    return d


def point_costs(x, y, field, ped_pos, ped_radius, radius, inflation_radius, thresholds) -> np.ndarray:
    """The costmap's cost at points (float32 arrays of any shape)."""
    return costs_of_distance(clearance(x, y, field, ped_pos, ped_radius), radius, inflation_radius, thresholds)


def _power(v: np.ndarray, p: int) -> np.ndarray:
    """v^p by p - 1 float32 products (p > 1 only: nav2's cost_power), as the kernel computes it."""
    out = v
    for _ in range(int(p) - 1):
        out = (out * v).astype(F32)
    return out


def _weighted(c: np.ndarray, w: float, p: int) -> np.ndarray:
    return _power((c * F32(w)).astype(F32), p)


# ----------------------------------------------------------------------------- the critics


def constraint_critic(vx: np.ndarray, vx_max: float, vx_min: float, model_dt: float, w: float, p: int) -> np.ndarray:
    """ConstraintCritic (diff drive): ``w * sum_t (max(vx_t - vx_max, 0) + max(vx_min - vx_t, 0)) dt``."""
    acc = np.zeros(vx.shape[1], F32)
    hi, lo, dt = F32(vx_max), F32(vx_min), F32(model_dt)
    for t in range(vx.shape[0]):
        acc += (np.maximum(vx[t] - hi, F32(0)) + np.maximum(lo - vx[t], F32(0))) * dt
    return _weighted(acc, w, p)


def cost_critic(costs: np.ndarray, near_goal: bool, near_collision_cost: float, critical_cost: float,
                collision_cost: float, w: float, p: int) -> tuple[np.ndarray, bool]:
    """CostCritic, `costs` the costmap at every ``trajectory_point_step``-th point, (n, B). Along
    each rollout: a point of cost < 1 adds nothing; the first of cost >= 253 (lethal or inscribed:
    a circular robot in collision) sets the rollout's cost to ``collision_cost`` and ends it; a
    point of cost >= ``near_collision_cost`` adds ``critical_cost``, any other its cost unless
    near the goal (local path shorter than ``near_goal_distance``). Added:
    ``w / 254 / n * cost``. Also returns nav2's fail flag: every rollout collides."""
    n, batch = costs.shape
    acc = np.zeros(batch, F32)
    hit = np.zeros(batch, bool)
    for j in range(n):
        c = costs[j]
        live = ~hit & (c >= F32(1.0))
        collide = live & (c >= F32(INSCRIBED))
        acc = np.where(collide, F32(collision_cost), acc)
        hit |= collide
        rest = live & ~collide
        add = np.where(c >= F32(near_collision_cost), F32(critical_cost), F32(0.0) if near_goal else c)
        acc = np.where(rest, acc + add, acc).astype(F32)
    weight = F32(w) / F32(254.0)
    return _power((acc * (weight / F32(n))).astype(F32), p), bool(hit.all())


def goal_critic(x, y, goal_x: float, goal_y: float, w: float, p: int) -> np.ndarray:
    """GoalCritic (local path no longer than its threshold): ``w * mean_t |(x_t, y_t) - goal|``,
    goal the local path's last point."""
    acc = np.zeros(x.shape[1], F32)
    gx, gy = F32(goal_x), F32(goal_y)
    for t in range(x.shape[0]):
        dx = x[t] - gx
        dy = y[t] - gy
        acc += np.sqrt(dx * dx + dy * dy)
    return _weighted(acc / F32(x.shape[0]), w, p)


def goal_angle_critic(yaw, goal_yaw: float, w: float, p: int) -> np.ndarray:
    """GoalAngleCritic (local path no longer than its threshold):
    ``w * mean_t |shortest_angular_distance(yaw_t, goal_yaw)|``."""
    acc = np.zeros(yaw.shape[1], F32)
    g = F32(goal_yaw)
    for t in range(yaw.shape[0]):
        acc += np.abs(normalize_angles(g - yaw[t]))
    return _weighted(acc / F32(yaw.shape[0]), w, p)


def furthest_reached_point(x, y, path_x, path_y, path_cum) -> int:
    """nav2 ``utils::findPathFurthestReachedPoint``: for each rollout, the path point nearest its
    end among those whose path length from the start is within the rollout's own length (the
    first >= it, std::lower_bound); the largest such index over the batch."""
    n = len(path_x)
    length = np.zeros(x.shape[1], F32)
    for t in range(1, x.shape[0]):
        dx = x[t] - x[t - 1]
        dy = y[t] - y[t - 1]
        length += np.sqrt(dx * dx + dy * dy)
    reach = np.minimum(np.searchsorted(path_cum, length, side="left"), n - 1)
    dx = path_x[None, :] - x[-1][:, None]
    dy = path_y[None, :] - y[-1][:, None]
    d2 = dx * dx + dy * dy  # (B, n) float32, as Eigen's (px - x)^2 + (py - y)^2
    d2 = np.where(np.arange(n)[None, :] <= reach[:, None], d2, np.inf)
    return int(np.argmin(d2, axis=1).max())


def path_align_critic(x, y, yaw, path_x, path_y, path_yaw, path_cum, path_valid, furthest: int, offset: int,
                      step: int, max_occupancy: float, use_orientations: bool, w: float, p: int) -> np.ndarray | None:
    """PathAlignCritic: the mean distance from every ``step``-th trajectory point to the path
    point at the same arc length (``utils::findClosestPathPt`` over the path's integrated
    distances, from the previous match on), over the points whose match is not in collision
    (with ``use_path_orientations``, sqrt(dx^2 + dy^2 + dyaw^2)). Skipped (None) when the
    furthest reached point is under ``offset_from_furthest`` or when more than
    ``max_path_occupancy_ratio`` (and more than 2) of the path points up to it are blocked."""
    if not path_align_applies(path_valid, furthest, offset, max_occupancy):
        return None
    count = furthest
    cum = path_cum[:count]  # nav2's integrated distances up to the furthest point: the same sums
    batch = x.shape[1]
    idx = np.arange(0, x.shape[0], step)  # the strided columns
    summed = np.zeros(batch, F32)
    samples = np.zeros(batch, np.int64)
    travelled = np.zeros(batch, F32)
    pt = np.zeros(batch, np.int64)
    for a, b in zip(idx[:-1], idx[1:]):
        dx = x[b] - x[a]
        dy = y[b] - y[a]
        travelled = (travelled + np.sqrt(dx * dx + dy * dy)).astype(F32)
        pt = _closest_path_pt(cum, travelled, pt)
        ok = np.asarray(path_valid)[pt]
        ex = path_x[pt] - x[b]
        ey = path_y[pt] - y[b]
        if use_orientations:
            dyaw = normalize_angles(yaw[b] - path_yaw[pt])
            dist = np.sqrt(ex * ex + ey * ey + dyaw * dyaw)
        else:
            dist = np.sqrt(ex * ex + ey * ey)
        summed = np.where(ok, summed + dist, summed).astype(F32)
        samples += ok
    cost = np.where(samples > 0, summed / np.maximum(samples, 1).astype(F32), F32(0)).astype(F32)
    return _weighted(cost, w, p)


def path_align_applies(path_valid, furthest: int, offset: int, max_occupancy: float) -> bool:
    """PathAlignCritic's gates: at least ``offset_from_furthest`` path points reached, and no more
    than ``max_path_occupancy_ratio`` (or no more than 2) of those points blocked."""
    count = furthest
    if count < offset or count < 1:
        return False
    invalid = F32(0.0)
    for i in range(count):
        if not path_valid[i]:
            invalid += F32(1.0)
        if invalid / F32(count) > F32(max_occupancy) and invalid > F32(2.0):
            return False
    return True


def _closest_path_pt(cum: np.ndarray, dist: np.ndarray, init: np.ndarray) -> np.ndarray:
    """nav2 ``utils::findClosestPathPt`` for every rollout: the first i > init with cum[i] > dist,
    or i - 1 when dist is nearer cum[i - 1]; the last index when there is none."""
    size = len(cum)
    i = np.maximum(init + 1, np.searchsorted(cum, dist, side="right"))
    inside = i < size
    j = np.minimum(i, size - 1)
    before = cum[j - 1] if size > 1 else cum[j]
    nearer_before = (dist - before) < (cum[j] - dist)
    return np.where(inside, np.where(nearer_before, j - 1, j), size - 1)


def path_follow_target(path_valid, furthest: int, offset: int, n: int) -> int:
    """PathFollowCritic's path point: furthest + offset (at most the last), moved on past blocked
    points (not beyond the one before the last)."""
    last = n - 1
    i = min(furthest + offset, last)
    while i < last - 1 and not path_valid[i]:
        i += 1
    return i


def path_follow_critic(x, y, target_x: float, target_y: float, w: float, p: int) -> np.ndarray:
    """PathFollowCritic: ``w * |(x_T, y_T) - path[target]|`` of each rollout's last point."""
    dx = x[-1] - F32(target_x)
    dy = y[-1] - F32(target_y)
    return _weighted(np.sqrt(dx * dx + dy * dy), w, p)


def pose_point_angle(px: float, py: float, pyaw: float, gx: float, gy: float) -> float:
    """nav2 ``utils::posePointAngle`` (forward preference): |shortest_angular_distance(bearing,
    yaw)| of the pose's float32 heading and the float32 bearing atan2f(gy - py, gx - px) (the
    differences in double, as nav2's double point minus float pose; atan2 in float64 rounded to
    float32 here), the angle in double (``angles::normalize_angle``)."""
    bearing = F32(np.arctan2(np.float64(F32(np.float64(gy) - np.float64(F32(py)))),
                             np.float64(F32(np.float64(gx) - np.float64(F32(px))))))
    return float(F32(abs(normalize_angle64(float(F32(pyaw)) - float(bearing)))))


def normalize_angle64(a: float) -> float:
    """angles::normalize_angle (double): fmod(a + pi, 2 pi) moved into (-pi, pi]."""
    r = float(np.fmod(a + np.pi, 2.0 * np.pi))
    return r + np.pi if r <= 0.0 else r - np.pi


def path_angle_critic(x, y, yaw, target_x: float, target_y: float, w: float, p: int) -> np.ndarray:
    """PathAngleCritic, mode 0 (forward preference), when the robot's heading is more than
    ``max_angle_to_furthest`` off the bearing to path[furthest + offset] (checked by the caller):
    ``w * |shortest_angular_distance(yaw_T, atan2(ty - y_T, tx - x_T))|``."""
    ang = np.arctan2((F32(target_y) - y[-1]).astype(np.float64), (F32(target_x) - x[-1]).astype(np.float64)).astype(F32)
    return _weighted(np.abs(normalize_angles(ang - yaw[-1])), w, p)


def prefer_forward_critic(vx, model_dt: float, w: float, p: int) -> np.ndarray:
    """PreferForwardCritic (local path at least its threshold): ``w * sum_t max(-vx_t, 0) dt``."""
    acc = np.zeros(vx.shape[1], F32)
    dt = F32(model_dt)
    for t in range(vx.shape[0]):
        acc += np.maximum(-vx[t], F32(0)) * dt
    return _weighted(acc, w, p)


# ----------------------------------------------------------------------------- the optimizer's arithmetic


def clamp_by_accel(last, curr, min_delta, max_delta):
    """utils::clampVelocityByAccel in float32: max for speeding up, min for slowing down."""
    last, curr = F32(last), F32(curr)
    if last >= 0:
        return min(last + max_delta, max(curr, last + min_delta))
    return min(last - min_delta, max(curr, last - max_delta))


def rollouts(u, eps, speed, pose, dyn):
    """mppi.py's steps 2-3: noised controls c = eps + u (T, B), the state velocities of
    DiffDriveMotionModel::predict (`dyn`: float32 model_dt, max dvx, min dvx, max dwz) and the poses."""
    dt, max_dvx, min_dvx, max_dwz = dyn
    cvx = eps[0] + u[0][:, None]
    cwz = eps[1] + u[1][:, None]
    T, B = cvx.shape
    vx = np.empty((T, B), F32)
    wz = np.empty((T, B), F32)
    vx[0], wz[0] = speed
    for t in range(1, T):
        prev = vx[t - 1]
        up = prev > 0
        lo = np.where(up, prev + min_dvx, prev - max_dvx)
        hi = np.where(up, prev + max_dvx, prev - min_dvx)
        vx[t] = np.minimum(np.maximum(cvx[t - 1], lo), hi)
        wz[t] = np.minimum(np.maximum(cwz[t - 1], wz[t - 1] - max_dwz), wz[t - 1] + max_dwz)
    x, y, yaw = integrate(vx, wz, pose, dt)
    return cvx, cwz, vx, x, y, yaw


def integrate(vx, wz, pose, dt):
    """integrateStateVelocities: yaw_t = yaw_{t-1} + w_t dt; x_t = x_{t-1} + (v_t cos yaw_{t-1}) dt."""
    T, B = vx.shape
    x0, y0, yaw0 = pose
    yaw = np.empty((T, B), F32)
    last = np.full(B, yaw0, F32)
    for t in range(T):
        last = last + wz[t] * dt
        yaw[t] = last
    c, s = cos_sin(np.concatenate([np.full((1, B), yaw0, F32), yaw[:-1]]))  # the heading before each step
    x = np.empty((T, B), F32)
    y = np.empty((T, B), F32)
    lx, ly = np.full(B, x0, F32), np.full(B, y0, F32)
    for t in range(T):
        lx = lx + (vx[t] * c[t]) * dt
        ly = ly + (vx[t] * s[t]) * dt
        x[t], y[t] = lx, ly
    return x, y, yaw


def control_cost(noised, u, gamma, std) -> np.ndarray:
    """updateControlSequence's control term: gamma / std^2 * sum_t (c_t - u_t) u_t (float32)."""
    g = F32(gamma) / (F32(std) * F32(std))
    acc = np.zeros(noised.shape[1], F32)
    for t in range(noised.shape[0]):
        acc += (noised[t] - u[t]) * u[t]
    return (g * acc).astype(F32)


def softmax_weights(costs, temperature) -> np.ndarray:
    """exp(-(S - min S) / temperature), normalised (float64; the sum in order)."""
    neg_inv = -(1.0 / float(F32(temperature)))
    e = exp_neg(neg_inv * (costs.astype(np.float64) - float(costs.min())))
    return e / np.cumsum(e)[-1]


def weighted_mean(noised, weights) -> np.ndarray:
    """u_t = sum_k w_k c_kt, the sum in order of k (float64), rounded to float32."""
    return np.cumsum(noised.astype(np.float64) * weights[None, :], axis=1)[:, -1].astype(F32)


def savitzky_golay(u_vx, u_wz, history, order, offset):
    """utils::savitskyGolayFilter (mppi.py's step 6): u_0 .. u_{T-2} by the 9-point filter over
    [4 history values, u, u_{T-1} x 4]; returns the sequences and the history (the filtered
    command at `offset` appended). Sequences under 21 steps are left as they are."""
    T = len(u_vx)
    if T - 1 < 20:
        return u_vx, u_wz, history
    coef = sgf_coefficients(order)
    out = []
    for axis, u in enumerate((u_vx, u_wz)):
        pad = np.concatenate([history[:, axis], u, np.repeat(u[-1:], 4)]).astype(F32)
        acc = np.zeros(T - 1, F32)
        for j in range(9):
            acc = acc + pad[j:j + T - 1] * coef[j]
        out.append(np.concatenate([acc, u[-1:]]).astype(F32))
    history = np.vstack([history[1:], [[out[0][offset], out[1][offset]]]]).astype(F32)
    return out[0], out[1], history


def apply_constraints(u_vx, u_wz, speed, lims, dt0, dt, shifted) -> None:
    """applyControlSequenceConstraints in place (mppi.py's step 7); lims float32 (vx_min, vx_max,
    wz_max, ax_min, ax_max, az_max), dt0 the control period (first step), dt model_dt."""
    vx_min, vx_max, wz_max, ax_min, ax_max, az_max = lims
    last_v, last_w = speed
    if shifted:
        u_vx[0], u_wz[0] = speed
    for i in range(len(u_vx)):
        step = dt0 if i == 0 else dt
        v = min(vx_max, max(u_vx[i], vx_min))
        v = clamp_by_accel(last_v, v, step * ax_min, step * ax_max)
        w = min(wz_max, max(u_wz[i], -wz_max))
        w = clamp_by_accel(last_w, w, -(step * az_max), step * az_max)
        u_vx[i], u_wz[i] = v, w
        last_v, last_w = v, w


def sgf_coefficients(order: int) -> np.ndarray:
    """nav2's 9-point Savitzky-Golay weights (float32): order 2, (-21, 14, 39, 54, 59, 54, 39, 14,
    -21) / 231 (scipy.signal.savgol_coeffs(9, 2)); order 1, the mean."""
    if order == 1:
        return np.full(9, F32(1.0)) / F32(9.0)
    return np.array([-21, 14, 39, 54, 59, 54, 39, 14, -21], F32) / F32(231.0)
