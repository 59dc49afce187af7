"""ORCA in numba: RVO2 2.0.3 (van den Berg, Guy, Lin & Manocha 2011, "Reciprocal n-body collision
avoidance"), as ``pyrvo`` builds it, operation for operation in float32, for the ``orca`` crowd
of :mod:`soadwa_cli.sim.crowds` (whose :class:`~soadwa_cli.sim.crowds.OrcaCrowd`, on ``pyrvo``, is
the reference: the same positions and velocities to the bit, tested in tests/test_orca_kernel.py).

RVO2's arithmetic is float32 (``RVO::Vector2``), each operation a function of its own in pyrvo's
build (no fused multiply-adds, no reordering), so each is one correctly rounded IEEE operation
here too: x * y, x + y, det(a, b) = a.x b.y - a.y b.x, a * b = a.x b.x + a.y b.y, |a| =
sqrt(a * a), a / s = a * (1 / s), normalize(a) = a / |a|, leftOf(a, b, c) = det(a - c, b - a).
Every operand below is a float32 (constants too), so numba keeps every result in float32.

* obstacles, trees and neighbours: :mod:`soadwa_cli.sim.orca_tree_kernel`;
* a step (:func:`do_step`, ``RVOSimulator::doStep``): the agent k-d tree; for each agent in turn
  its obstacle and agent neighbours, the ORCA half-planes (``Line``: a point and a unit direction,
  the allowed side on its left) of the obstacles (:func:`_obstacle_lines`: collision with a
  vertex or the edge, else the velocity obstacle's cut-off circle, cut-off line or legs, those
  already covered skipped) and of the agents (:func:`_agent_lines`: u the smallest change of the
  relative velocity out of the truncated cone, the line through v + u / 2), and the linear
  programs 1 to 3 (``computeNewVelocity``: the velocity nearest the preferred one within v_max
  and every half-plane, or the one least violating the agents' half-planes); then every agent
  moves: v = v_new, p += v dt;
* the crowd's step (:func:`orca_advance`, ``OrcaCrowd.advance``): the walkers' preferred
  velocities v0 e plus their noise (float64, as ``ReactiveCrowd.desired_directions``), the robot's
  agent set to the robot's state, the step, the states read back, the waypoint logic (a respawn
  puts its agent at the start, read back as float32).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.sim.crowds_kernel import next_waypoints
from soadwa_cli.sim.orca_tree_kernel import (CONVEX, EPS, F0, F1, HALF, INF, KD_ORDER, N_AGENT, NDIST, NEXT, NVX,
                                             NVY, ODX, ODY, OX, OY, PREV, PVX, PVY, PX, PY, RAD, S_AGENTS,
                                             S_MAX_NEIGHBORS, S_ROBOT, S_ROOT, S_VERTICES, S_WALKERS, TH, THO, VMAX,
                                             VX, VY, _det, _max, _min, _normalize, add_obstacles, agent_neighbors,
                                             equal_distances,
                                             build_agent_tree, build_obstacle_tree, obstacle_neighbors)

# params (float64, as OrcaCrowd passes them): neighbour distance, time horizons, safety space, dt
P_NDIST, P_TH, P_THO, P_SAFETY, P_DT = range(5)


# ----------------------------------------------------------------------------- the linear programs

@njit(cache=True, error_model="numpy")
def _lp1(lines, line_no, radius, opt_x, opt_y, direction_opt, result):
    """``linearProgram1`` on line `line_no` (lines: (n, 4) point x, y, direction x, y): True and
    the result written, or False (result untouched)."""
    lpx, lpy, ldx, ldy = lines[line_no, 0], lines[line_no, 1], lines[line_no, 2], lines[line_no, 3]
    dot = lpx * ldx + lpy * ldy
    disc = dot * dot + radius * radius - (lpx * lpx + lpy * lpy)
    if disc < F0:
        return False
    sqrt_disc = np.float32(math.sqrt(disc))
    t_left = -dot - sqrt_disc
    t_right = -dot + sqrt_disc
    for i in range(line_no):
        denominator = _det(ldx, ldy, lines[i, 2], lines[i, 3])
        numerator = _det(lines[i, 2], lines[i, 3], lpx - lines[i, 0], lpy - lines[i, 1])
        if abs(denominator) <= EPS:
            if numerator < F0:
                return False
            continue
        t = numerator / denominator
        if denominator >= F0:
            t_right = _min(t_right, t)
        else:
            t_left = _max(t_left, t)
        if t_left > t_right:
            return False
    if direction_opt:
        t = t_right if opt_x * ldx + opt_y * ldy > F0 else t_left
    else:
        t = ldx * (opt_x - lpx) + ldy * (opt_y - lpy)
        if t < t_left:
            t = t_left
        elif t > t_right:
            t = t_right
    result[0] = lpx + t * ldx
    result[1] = lpy + t * ldy
    return True


@njit(cache=True, error_model="numpy")
def _lp2(lines, n, radius, opt_x, opt_y, direction_opt, result):
    """``linearProgram2`` over lines[:n]: the line it fails on, n on success; the result in `result`."""
    if direction_opt:
        result[0], result[1] = opt_x * radius, opt_y * radius
    elif opt_x * opt_x + opt_y * opt_y > radius * radius:
        ux, uy = _normalize(opt_x, opt_y)
        result[0], result[1] = ux * radius, uy * radius
    else:
        result[0], result[1] = opt_x, opt_y
    for i in range(n):
        if _det(lines[i, 2], lines[i, 3], lines[i, 0] - result[0], lines[i, 1] - result[1]) > F0:
            tx, ty = result[0], result[1]
            if not _lp1(lines, i, radius, opt_x, opt_y, direction_opt, result):
                result[0], result[1] = tx, ty
                return i
    return n


@njit(cache=True, error_model="numpy")
def _lp3(lines, n, n_obst, begin, radius, result, proj):
    """``linearProgram3`` from line `begin` (the obstacle lines are the first n_obst)."""
    distance = F0
    for i in range(begin, n):
        dix, diy = lines[i, 2], lines[i, 3]
        if _det(dix, diy, lines[i, 0] - result[0], lines[i, 1] - result[1]) > distance:
            m = n_obst
            proj[:n_obst] = lines[:n_obst]
            for j in range(n_obst, i):
                djx, djy = lines[j, 2], lines[j, 3]
                determinant = _det(dix, diy, djx, djy)
                if abs(determinant) <= EPS:
                    if dix * djx + diy * djy > F0:
                        continue
                    px = HALF * (lines[i, 0] + lines[j, 0])
                    py = HALF * (lines[i, 1] + lines[j, 1])
                else:
                    s = _det(djx, djy, lines[i, 0] - lines[j, 0], lines[i, 1] - lines[j, 1]) / determinant
                    px = lines[i, 0] + s * dix
                    py = lines[i, 1] + s * diy
                dx, dy = _normalize(djx - dix, djy - diy)
                proj[m, 0], proj[m, 1], proj[m, 2], proj[m, 3] = px, py, dx, dy
                m += 1
            tx, ty = result[0], result[1]
            if _lp2(proj, m, radius, -diy, dix, True, result) < m:
                result[0], result[1] = tx, ty
            distance = _det(dix, diy, lines[i, 0] - result[0], lines[i, 1] - result[1])


# ----------------------------------------------------------------------------- a step

@njit(cache=True, error_model="numpy")
def _obstacle_lines(agents, a, obst, topo, nb_i, n_nb, lines):
    """The ORCA lines of agent a's obstacle neighbours (``computeNewVelocity``'s first half): their count."""
    px, py, vx, vy = agents[a, PX], agents[a, PY], agents[a, VX], agents[a, VY]
    radius = agents[a, RAD]
    inv_tho = F1 / agents[a, THO]
    n = 0
    for k in range(n_nb):
        o1 = nb_i[k]
        o2 = topo[o1, NEXT]
        r1x, r1y = obst[o1, OX] - px, obst[o1, OY] - py
        r2x, r2y = obst[o2, OX] - px, obst[o2, OY] - py
        covered = False
        for j in range(n):
            if (_det(inv_tho * r1x - lines[j, 0], inv_tho * r1y - lines[j, 1], lines[j, 2], lines[j, 3])
                    - inv_tho * radius >= -EPS
                    and _det(inv_tho * r2x - lines[j, 0], inv_tho * r2y - lines[j, 1], lines[j, 2], lines[j, 3])
                    - inv_tho * radius >= -EPS):
                covered = True
                break
        if covered:
            continue
        dist_sq1 = r1x * r1x + r1y * r1y
        dist_sq2 = r2x * r2x + r2y * r2y
        radius_sq = radius * radius
        ovx, ovy = obst[o2, OX] - obst[o1, OX], obst[o2, OY] - obst[o1, OY]
        s = ((-r1x) * ovx + (-r1y) * ovy) / (ovx * ovx + ovy * ovy)
        qx, qy = -r1x - s * ovx, -r1y - s * ovy
        dist_sq_line = qx * qx + qy * qy
        if s < F0 and dist_sq1 <= radius_sq:  # collision with the left vertex
            if topo[o1, CONVEX]:
                dx, dy = _normalize(-r1y, r1x)
                lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = F0, F0, dx, dy
                n += 1
            continue
        if s > F1 and dist_sq2 <= radius_sq:  # collision with the right vertex
            if topo[o2, CONVEX] and _det(r2x, r2y, obst[o2, ODX], obst[o2, ODY]) >= F0:
                dx, dy = _normalize(-r2y, r2x)
                lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = F0, F0, dx, dy
                n += 1
            continue
        if s >= F0 and s <= F1 and dist_sq_line <= radius_sq:  # collision with the segment
            lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = F0, F0, -obst[o1, ODX], -obst[o1, ODY]
            n += 1
            continue
        if s < F0 and dist_sq_line <= radius_sq:  # seen obliquely: the left vertex makes the obstacle
            if not topo[o1, CONVEX]:
                continue
            o2 = o1
            leg1 = np.float32(math.sqrt(dist_sq1 - radius_sq))
            inv = F1 / dist_sq1
            llx, lly = (r1x * leg1 - r1y * radius) * inv, (r1x * radius + r1y * leg1) * inv
            rlx, rly = (r1x * leg1 + r1y * radius) * inv, ((-r1x) * radius + r1y * leg1) * inv
        elif s > F1 and dist_sq_line <= radius_sq:  # the right vertex makes it
            if not topo[o2, CONVEX]:
                continue
            o1 = o2
            leg2 = np.float32(math.sqrt(dist_sq2 - radius_sq))
            inv = F1 / dist_sq2
            llx, lly = (r2x * leg2 - r2y * radius) * inv, (r2x * radius + r2y * leg2) * inv
            rlx, rly = (r2x * leg2 + r2y * radius) * inv, ((-r2x) * radius + r2y * leg2) * inv
        else:  # the usual case
            if topo[o1, CONVEX]:
                leg1 = np.float32(math.sqrt(dist_sq1 - radius_sq))
                inv = F1 / dist_sq1
                llx, lly = (r1x * leg1 - r1y * radius) * inv, (r1x * radius + r1y * leg1) * inv
            else:  # the left leg extends the cut-off line
                llx, lly = -obst[o1, ODX], -obst[o1, ODY]
            if topo[o2, CONVEX]:
                leg2 = np.float32(math.sqrt(dist_sq2 - radius_sq))
                inv = F1 / dist_sq2
                rlx, rly = (r2x * leg2 + r2y * radius) * inv, ((-r2x) * radius + r2y * leg2) * inv
            else:
                rlx, rly = obst[o1, ODX], obst[o1, ODY]
        left_neighbor = topo[o1, PREV]
        left_foreign = right_foreign = False
        if topo[o1, CONVEX] and _det(llx, lly, -obst[left_neighbor, ODX], -obst[left_neighbor, ODY]) >= F0:
            llx, lly = -obst[left_neighbor, ODX], -obst[left_neighbor, ODY]
            left_foreign = True
        if topo[o2, CONVEX] and _det(rlx, rly, obst[o2, ODX], obst[o2, ODY]) <= F0:
            rlx, rly = obst[o2, ODX], obst[o2, ODY]
            right_foreign = True
        lcx, lcy = inv_tho * (obst[o1, OX] - px), inv_tho * (obst[o1, OY] - py)
        rcx, rcy = inv_tho * (obst[o2, OX] - px), inv_tho * (obst[o2, OY] - py)
        cvx, cvy = rcx - lcx, rcy - lcy
        same = o1 == o2
        t = HALF if same else ((vx - lcx) * cvx + (vy - lcy) * cvy) / (cvx * cvx + cvy * cvy)
        t_left = (vx - lcx) * llx + (vy - lcy) * lly
        t_right = (vx - rcx) * rlx + (vy - rcy) * rly
        scale = radius * inv_tho
        if (t < F0 and t_left < F0) or (same and t_left < F0 and t_right < F0):  # the left cut-off circle
            ux, uy = _normalize(vx - lcx, vy - lcy)
            lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = lcx + scale * ux, lcy + scale * uy, uy, -ux
            n += 1
            continue
        if t > F1 and t_right < F0:  # the right cut-off circle
            ux, uy = _normalize(vx - rcx, vy - rcy)
            lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = rcx + scale * ux, rcy + scale * uy, uy, -ux
            n += 1
            continue
        if t < F0 or t > F1 or same:
            dist_cutoff = INF
        else:
            qx, qy = vx - (lcx + t * cvx), vy - (lcy + t * cvy)
            dist_cutoff = qx * qx + qy * qy
        if t_left < F0:
            dist_left = INF
        else:
            qx, qy = vx - (lcx + t_left * llx), vy - (lcy + t_left * lly)
            dist_left = qx * qx + qy * qy
        if t_right < F0:
            dist_right = INF
        else:
            qx, qy = vx - (rcx + t_right * rlx), vy - (rcy + t_right * rly)
            dist_right = qx * qx + qy * qy
        if dist_cutoff <= dist_left and dist_cutoff <= dist_right:  # onto the cut-off line
            dx, dy = -obst[o1, ODX], -obst[o1, ODY]
            lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = lcx + scale * (-dy), lcy + scale * dx, dx, dy
            n += 1
            continue
        if dist_left <= dist_right:  # onto the left leg
            if left_foreign:
                continue
            lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = lcx + scale * (-lly), lcy + scale * llx, llx, lly
            n += 1
            continue
        if right_foreign:  # onto the right leg
            continue
        dx, dy = -rlx, -rly
        lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = rcx + scale * (-dy), rcy + scale * dx, dx, dy
        n += 1
    return n


@njit(cache=True, error_model="numpy")
def _agent_lines(agents, a, nb_i, n_nb, time_step, lines, n):
    """The ORCA lines of agent a's agent neighbours after the n obstacle lines: the new count."""
    px, py, vx, vy = agents[a, PX], agents[a, PY], agents[a, VX], agents[a, VY]
    inv_th = F1 / agents[a, TH]
    for k in range(n_nb):
        b = nb_i[k]
        rpx, rpy = agents[b, PX] - px, agents[b, PY] - py
        rvx, rvy = vx - agents[b, VX], vy - agents[b, VY]
        dist_sq = rpx * rpx + rpy * rpy
        combined = agents[a, RAD] + agents[b, RAD]
        combined_sq = combined * combined
        if dist_sq > combined_sq:  # no collision
            wx, wy = rvx - inv_th * rpx, rvy - inv_th * rpy
            w_len_sq = wx * wx + wy * wy
            dot = wx * rpx + wy * rpy
            if dot < F0 and dot * dot > combined_sq * w_len_sq:  # onto the cut-off circle
                w_len = np.float32(math.sqrt(w_len_sq))
                inv = F1 / w_len
                ux, uy = wx * inv, wy * inv
                dx, dy = uy, -ux
                s = combined * inv_th - w_len
                u_x, u_y = s * ux, s * uy
            else:  # onto the legs
                leg = np.float32(math.sqrt(dist_sq - combined_sq))
                inv = F1 / dist_sq
                if _det(rpx, rpy, wx, wy) > F0:
                    dx, dy = (rpx * leg - rpy * combined) * inv, (rpx * combined + rpy * leg) * inv
                else:
                    dx, dy = -((rpx * leg + rpy * combined) * inv), -(((-rpx) * combined + rpy * leg) * inv)
                s = rvx * dx + rvy * dy
                u_x, u_y = s * dx - rvx, s * dy - rvy
        else:  # collision: onto the cut-off circle of time time_step
            inv_ts = F1 / time_step
            wx, wy = rvx - inv_ts * rpx, rvy - inv_ts * rpy
            w_len = np.float32(math.sqrt(wx * wx + wy * wy))
            inv = F1 / w_len
            ux, uy = wx * inv, wy * inv
            dx, dy = uy, -ux
            s = combined * inv_ts - w_len
            u_x, u_y = s * ux, s * uy
        lines[n, 0], lines[n, 1], lines[n, 2], lines[n, 3] = vx + HALF * u_x, vy + HALF * u_y, dx, dy
        n += 1
    return n


@njit(cache=True, error_model="numpy")
def do_step(agents, state, obst, topo, time_step):
    """``RVOSimulator::doStep``: the agent tree, every agent's new velocity, then every move."""
    n = state[S_AGENTS]
    order = state[KD_ORDER:KD_ORDER + n]
    nodes = max(2 * n - 1, 1)
    t_begin, t_end = np.zeros(nodes, np.int64), np.zeros(nodes, np.int64)
    t_left, t_right = np.zeros(nodes, np.int64), np.zeros(nodes, np.int64)
    t_box = np.zeros((nodes, 4), np.float32)
    if n:
        build_agent_tree(agents, order, n, t_begin, t_end, t_left, t_right, t_box)
    n_vert = state[S_VERTICES]
    root = state[S_ROOT]
    max_neighbors = state[S_MAX_NEIGHBORS]
    lines = np.empty((n_vert + max_neighbors + 1, 4), np.float32)
    proj = np.empty_like(lines)
    ob_d, ob_i = np.empty(n_vert + 1, np.float32), np.empty(n_vert + 1, np.int64)
    ag_d, ag_i = np.empty(max_neighbors + 1, np.float32), np.empty(max_neighbors + 1, np.int64)
    depth = 2 * n_vert + 2 * nodes + 4
    stack_n, stack_s = np.empty(depth, np.int64), np.empty(depth, np.int64)
    stack_f = np.empty(depth, np.float32)
    result = np.empty(2, np.float32)
    for a in range(n):
        reach = agents[a, THO] * agents[a, VMAX] + agents[a, RAD]
        n_ob = obstacle_neighbors(agents, a, obst, topo, root, reach * reach, ob_d, ob_i, stack_n, stack_s, stack_f)
        n_ag = 0
        if max_neighbors > 0:
            range_sq = agents[a, NDIST] * agents[a, NDIST]
            n_ag = agent_neighbors(agents, a, order, t_begin, t_end, t_left, t_right, t_box, range_sq, max_neighbors,
                                   ag_d, ag_i, stack_n, stack_s, stack_f, True)
            if equal_distances(agents, a, n, n_ag, max_neighbors, ag_d):  # the tree's order decides, as in RVO2
                n_ag = agent_neighbors(agents, a, order, t_begin, t_end, t_left, t_right, t_box, range_sq,
                                       max_neighbors, ag_d, ag_i, stack_n, stack_s, stack_f, False)
        n_obst_lines = _obstacle_lines(agents, a, obst, topo, ob_i, n_ob, lines)
        n_lines = _agent_lines(agents, a, ag_i, n_ag, time_step, lines, n_obst_lines)
        vmax = agents[a, VMAX]
        fail = _lp2(lines, n_lines, vmax, agents[a, PVX], agents[a, PVY], False, result)
        if fail < n_lines:
            _lp3(lines, n_lines, n_obst_lines, fail, vmax, result, proj)
        agents[a, NVX], agents[a, NVY] = result[0], result[1]
    for a in range(n):
        agents[a, VX], agents[a, VY] = agents[a, NVX], agents[a, NVY]
        agents[a, PX] = agents[a, PX] + agents[a, VX] * time_step
        agents[a, PY] = agents[a, PY] + agents[a, VY] * time_step


# ----------------------------------------------------------------------------- the crowd's step

@njit(cache=True, error_model="numpy")
def orca_advance(k, track_pos, track_vel, robot, points, target, direction, done, start_time, v0, respawn_vel,
                 n_points, ends, noise, noisy, sees_robot, dt, waypoint_radius, jumped, params, state, agents, obst,
                 topo):
    """``OrcaCrowd.advance(k, ...)``: from the walkers' states at (k - 1) dt (track row k - 1) and
    the robot's (`robot`: x, y, vx, vy, radius) to row k of the track. The preferred velocities
    v0 e (+ the step's noise where v0 > 0) in float64 as ``ReactiveCrowd.desired_directions``, the
    robot's agent at the robot's state (its speed capped from below at 1e-3), one step, the
    agents read back, the waypoints (crowds_kernel.next_waypoints; a respawned walker's agent is
    put at its start, and read back)."""
    n = state[S_WALKERS]
    t_prev = (k - 1) * dt
    pos = track_pos[k - 1]
    for i in range(n):
        gx = points[i, target[i], 0] - pos[i, 0]
        gy = points[i, target[i], 1] - pos[i, 1]
        norm = math.hypot(gx, gy)
        ex, ey = (gx / norm, gy / norm) if norm > 0 else (0.0, 0.0)
        if done[i] or t_prev < start_time[i]:
            ex, ey = 0.0, 0.0
        px, py = v0[i] * ex, v0[i] * ey
        if noisy:
            if v0[i] > 0:
                px, py = px + noise[i, 0], py + noise[i, 1]
            else:
                px, py = px + 0.0, py + 0.0
        agents[i, PVX], agents[i, PVY] = np.float32(px), np.float32(py)
    if sees_robot:
        r = n
        speed = math.hypot(robot[2], robot[3])
        agents[r, PX], agents[r, PY] = np.float32(robot[0]), np.float32(robot[1])
        agents[r, VX], agents[r, VY] = np.float32(robot[2]), np.float32(robot[3])
        agents[r, PVX], agents[r, PVY] = np.float32(robot[2]), np.float32(robot[3])
        agents[r, RAD] = np.float32(robot[4] + params[P_SAFETY])
        agents[r, VMAX] = np.float32(1e-3 if 1e-3 > speed else speed)
    do_step(agents, state, obst, topo, np.float32(params[P_DT]))
    out_pos, out_vel = track_pos[k], track_vel[k]
    for i in range(n):
        out_pos[i, 0], out_pos[i, 1] = np.float64(agents[i, PX]), np.float64(agents[i, PY])
        out_vel[i, 0], out_vel[i, 1] = np.float64(agents[i, VX]), np.float64(agents[i, VY])
    next_waypoints(out_pos, out_vel, points, target, direction, done, n_points, ends, respawn_vel, waypoint_radius,
                   jumped)
    for i in range(n):
        if jumped[i]:  # OrcaCrowd._respawned: the agent put there, its float32 state read back
            agents[i, PX], agents[i, PY] = np.float32(out_pos[i, 0]), np.float32(out_pos[i, 1])
            agents[i, VX], agents[i, VY] = np.float32(out_vel[i, 0]), np.float32(out_vel[i, 1])
            out_pos[i, 0], out_pos[i, 1] = np.float64(agents[i, PX]), np.float64(agents[i, PY])
            out_vel[i, 0], out_vel[i, 1] = np.float64(agents[i, VX]), np.float64(agents[i, VY])


# ----------------------------------------------------------------------------- from Python

def empty_state() -> dict:
    """The kernel's ORCA arguments of an episode without ORCA (typed, empty)."""
    return {"orca_f": np.zeros(5), "orca_i": np.zeros(KD_ORDER, np.int64),
            "orca_agents": np.zeros((0, N_AGENT), np.float32), "orca_obst": np.zeros((0, 4), np.float32),
            "orca_topo": np.full((0, 6), -1, np.int64)}


def initial_state(model) -> dict:
    """The ORCA arguments of an episode of `model` (an :class:`~soadwa_cli.sim.crowds.OrcaCrowd`):
    its agents as OrcaCrowd adds them (the walkers; the robot, when seen, last, set at every step),
    its walls' rectangles as obstacles (OrcaCrowd's vertices, counter-clockwise) and their tree."""
    p = model.params
    walkers = len(model.pos)
    n = walkers + (1 if model.sees_robot else 0)
    agents = np.zeros((n, N_AGENT), np.float32)
    agents[:walkers, PX], agents[:walkers, PY] = model.pos[:, 0], model.pos[:, 1]
    agents[:walkers, VX], agents[:walkers, VY] = model.vel[:, 0], model.vel[:, 1]
    agents[:walkers, RAD] = [float(r) + p.safety_space_m for r in model.radius]
    agents[:walkers, VMAX] = model.max_speed
    agents[:, NDIST], agents[:, TH], agents[:, THO] = p.neighbor_dist_m, p.time_horizon_s, p.time_horizon_obst_s
    key = ("orca_tree", p.obstacle_margin_m)
    if key not in model.world.derived:  # the same for every episode of the world (never written after)
        vertices = np.array([v for rect in model.obstacle_polygons() for v in rect], np.float32).reshape(-1, 2)
        obst, topo, n_vert = add_obstacles(vertices, np.full(len(model.rectangles), 4, np.int64))
        model.world.derived[key] = build_obstacle_tree(obst, topo, n_vert)
    root, n_vert, obst, topo = model.world.derived[key]
    state = np.zeros(KD_ORDER + n, np.int64)
    state[S_WALKERS], state[S_AGENTS], state[S_MAX_NEIGHBORS] = walkers, n, p.max_neighbors
    state[S_VERTICES], state[S_ROOT], state[S_ROBOT] = n_vert, root, int(model.sees_robot)
    state[KD_ORDER:] = np.arange(n)  # the agent tree's order, as its first build takes them
    return {"orca_f": np.array([p.neighbor_dist_m, p.time_horizon_s, p.time_horizon_obst_s, p.safety_space_m,
                                model.dt]),
            "orca_i": state, "orca_agents": agents, "orca_obst": obst, "orca_topo": topo}
