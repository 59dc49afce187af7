"""The geometry of ORCA in numba (RVO2 2.0.3 as ``pyrvo`` builds it, in float32; see
:mod:`soadwa_cli.sim.orca_kernel`, whose step uses these): Vector2's arithmetic, the obstacles'
vertices and their k-d tree, the agents' k-d tree and both neighbour queries.

* obstacles (:func:`add_obstacles`, ``RVOSimulator::addObstacle``): each polygon's vertices with
  their unit edge directions normalize(next - this) and convexity leftOf(prev, this, next) >= 0;
  the obstacle k-d tree (:func:`build_obstacle_tree`, ``KdTree::buildObstacleTreeRecursive``: the
  split edge minimising (max, min) of the two sides' counts, edges crossing its line cut into new
  vertices at t = det(e_i, p_j1 - p_i1) / det(e_i, p_j1 - p_j2)), depth first, left before right,
  as the recursion (a cut changes the vertices later levels read);
* the agent k-d tree (:func:`build_agent_tree`, ``KdTree::buildAgentTree``): leaves of at most 10
  agents, split at the middle of the box's longer side, agents swapped in place in an order that
  persists from step to step;
* neighbours (:func:`obstacle_neighbors`, :func:`agent_neighbors`): the obstacle edges within
  (tau_obst v_max + r)^2 of an agent seen from their right side, the nearest ``max_neighbors``
  agents within the neighbour distance (the range shrinking to the farthest kept once the list is
  full), each sorted by squared distance with ties in the order found; the recursions of
  ``queryObstacleTreeRecursive`` and ``queryAgentTreeRecursive`` as explicit stacks that visit in
  their order.

Every operand is a float32 (constants too), so numba keeps every result in float32, one correctly
rounded operation each, as pyrvo's build (its Vector2 operators are out-of-line functions: nothing
fused or reordered): det(a, b) = a.x b.y - a.y b.x, a * b = a.x b.x + a.y b.y, |a| = sqrt(a * a),
a / s = a * (1 / s), normalize(a) = a / |a|, leftOf(a, b, c) = det(a - c, b - a).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

F0, F1, HALF = np.float32(0.0), np.float32(1.0), np.float32(0.5)
EPS = np.float32(1e-5)  # RVO_EPSILON (0.00001F)
INF = np.float32(np.inf)
MAX_LEAF = 10  # RVO_MAX_LEAF_SIZE
# agents (float32, one row each)
PX, PY, VX, VY, PVX, PVY, NVX, NVY, RAD, VMAX, NDIST, TH, THO = range(13)
N_AGENT = 13
# obst (float32): vertex point and unit direction; topo (int64): its links and the tree node it is
OX, OY, ODX, ODY = range(4)
NEXT, PREV, CONVEX, NODE_OBST, NODE_LEFT, NODE_RIGHT = range(6)
# state (int64): counts and the agents' k-d order (from KD_ORDER on)
S_WALKERS, S_AGENTS, S_MAX_NEIGHBORS, S_VERTICES, S_ROOT, S_ROBOT = range(6)
KD_ORDER = 8


# ----------------------------------------------------------------------------- Vector2's arithmetic

@njit(cache=True, inline="always", error_model="numpy")
def _det(ax, ay, bx, by):
    return ax * by - ay * bx


@njit(cache=True, inline="always", error_model="numpy")
def _left_of(ax, ay, bx, by, cx, cy):
    """leftOf(a, b, c) = det(a - c, b - a)."""
    return _det(ax - cx, ay - cy, bx - ax, by - ay)


@njit(cache=True, inline="always", error_model="numpy")
def _normalize(x, y):
    """a / |a| as Vector2's operator/: a * (1 / sqrt(a * a))."""
    inv = F1 / np.float32(math.sqrt(x * x + y * y))
    return x * inv, y * inv


@njit(cache=True, inline="always", error_model="numpy")
def _min(a, b):
    """std::min(a, b): b < a ? b : a."""
    return b if b < a else a


@njit(cache=True, inline="always", error_model="numpy")
def _max(a, b):
    """std::max(a, b): a < b ? b : a."""
    return b if a < b else a


@njit(cache=True, inline="always", error_model="numpy")
def _pair_ge(a, b, c, d):
    """make_pair(max(a, b), min(a, b)) >= make_pair(max(c, d), min(c, d))."""
    hi, lo, hi2, lo2 = max(a, b), min(a, b), max(c, d), min(c, d)
    return hi > hi2 or (hi == hi2 and lo >= lo2)


# ----------------------------------------------------------------------------- obstacles

@njit(cache=True, error_model="numpy")
def add_obstacles(vertices, counts):
    """``addObstacle`` of each polygon (counts[i] vertices of `vertices` (n, 2) float32 in turn):
    (obst (capacity, 4) float32, topo (capacity, 6) int64, n vertices); the tree's cuts add rows."""
    n = vertices.shape[0]
    cap = 2 * n + 16
    obst = np.zeros((cap, 4), np.float32)
    topo = np.full((cap, 6), -1, np.int64)
    first = 0
    for c in counts:
        for i in range(c):
            v = first + i
            nxt = first + (0 if i == c - 1 else i + 1)
            prv = first + (c - 1 if i == 0 else i - 1)
            obst[v, OX], obst[v, OY] = vertices[v, 0], vertices[v, 1]
            topo[v, PREV], topo[v, NEXT] = prv, nxt
            dx, dy = _normalize(vertices[nxt, 0] - vertices[v, 0], vertices[nxt, 1] - vertices[v, 1])
            obst[v, ODX], obst[v, ODY] = dx, dy
            if c == 2:
                topo[v, CONVEX] = 1
            else:
                topo[v, CONVEX] = 1 if _left_of(vertices[prv, 0], vertices[prv, 1], vertices[v, 0], vertices[v, 1],
                                                vertices[nxt, 0], vertices[nxt, 1]) >= F0 else 0
        first += c
    return obst, topo, n


@njit(cache=True, error_model="numpy")
def build_obstacle_tree(obst, topo, n):
    """``buildObstacleTree`` over vertices 0 .. n - 1 (edges from each to its next): returns (root
    node, vertices after the cuts, obst, topo: grown if the cuts needed more rows); a node is
    numbered by the vertex of its split edge (each vertex is one node): topo[v, NODE_*]."""
    if n == 0:
        return -1, 0, obst, topo
    stack = [np.arange(n)]
    parents = [-1]
    sides = [0]
    root = -1
    count = n
    while len(stack):
        obstacles = stack.pop()
        parent = parents.pop()
        side = sides.pop()
        m = obstacles.shape[0]
        optimal = 0
        min_left, min_right = m, m
        for i in range(m):
            left_size, right_size = 0, 0
            i1 = obstacles[i]
            i2 = topo[i1, NEXT]
            for j in range(m):
                if i == j:
                    continue
                j1 = obstacles[j]
                j2 = topo[j1, NEXT]
                j1_left = _left_of(obst[i1, OX], obst[i1, OY], obst[i2, OX], obst[i2, OY], obst[j1, OX], obst[j1, OY])
                j2_left = _left_of(obst[i1, OX], obst[i1, OY], obst[i2, OX], obst[i2, OY], obst[j2, OX], obst[j2, OY])
                if j1_left >= -EPS and j2_left >= -EPS:
                    left_size += 1
                elif j1_left <= EPS and j2_left <= EPS:
                    right_size += 1
                else:
                    left_size += 1
                    right_size += 1
                if _pair_ge(left_size, right_size, min_left, min_right):
                    break
            if not _pair_ge(left_size, right_size, min_left, min_right):
                min_left, min_right = left_size, right_size
                optimal = i
        left_list = np.empty(min_left, np.int64)
        right_list = np.empty(min_right, np.int64)
        lc, rc = 0, 0
        i1 = obstacles[optimal]
        i2 = topo[i1, NEXT]
        for j in range(m):
            if j == optimal:
                continue
            j1 = obstacles[j]
            j2 = topo[j1, NEXT]
            j1_left = _left_of(obst[i1, OX], obst[i1, OY], obst[i2, OX], obst[i2, OY], obst[j1, OX], obst[j1, OY])
            j2_left = _left_of(obst[i1, OX], obst[i1, OY], obst[i2, OX], obst[i2, OY], obst[j2, OX], obst[j2, OY])
            if j1_left >= -EPS and j2_left >= -EPS:
                left_list[lc] = j1
                lc += 1
            elif j1_left <= EPS and j2_left <= EPS:
                right_list[rc] = j1
                rc += 1
            else:  # cut edge j at the split line
                ex, ey = obst[i2, OX] - obst[i1, OX], obst[i2, OY] - obst[i1, OY]
                t = (_det(ex, ey, obst[j1, OX] - obst[i1, OX], obst[j1, OY] - obst[i1, OY])
                     / _det(ex, ey, obst[j1, OX] - obst[j2, OX], obst[j1, OY] - obst[j2, OY]))
                sx = obst[j1, OX] + t * (obst[j2, OX] - obst[j1, OX])
                sy = obst[j1, OY] + t * (obst[j2, OY] - obst[j1, OY])
                if count >= obst.shape[0]:
                    obst = np.concatenate((obst, np.zeros_like(obst)))
                    topo = np.concatenate((topo, np.full_like(topo, -1)))
                new = count
                count += 1
                obst[new, OX], obst[new, OY] = sx, sy
                obst[new, ODX], obst[new, ODY] = obst[j1, ODX], obst[j1, ODY]
                topo[new, NEXT], topo[new, PREV], topo[new, CONVEX] = j2, j1, 1
                topo[j1, NEXT] = new
                topo[j2, PREV] = new
                if j1_left > F0:
                    left_list[lc] = j1
                    right_list[rc] = new
                else:
                    right_list[rc] = j1
                    left_list[lc] = new
                lc += 1
                rc += 1
        node = i1
        topo[node, NODE_OBST] = i1
        topo[node, NODE_LEFT] = topo[node, NODE_RIGHT] = -1
        if parent < 0:
            root = node
        elif side == 0:
            topo[parent, NODE_LEFT] = node
        else:
            topo[parent, NODE_RIGHT] = node
        if rc:  # the right subtree after the whole left one, as the recursion
            stack.append(right_list)
            parents.append(node)
            sides.append(1)
        if lc:
            stack.append(left_list)
            parents.append(node)
            sides.append(0)
    return root, count, obst, topo


# ----------------------------------------------------------------------------- neighbours

@njit(cache=True, error_model="numpy")
def obstacle_neighbors(agents, a, obst, topo, root, range_sq, nb_d, nb_i, stack_n, stack_s, stack_l):
    """``queryObstacleTreeRecursive`` from the root: the neighbours' count (sorted in nb_d, nb_i)."""
    count = 0
    if root < 0:
        return 0
    px, py = agents[a, PX], agents[a, PY]
    sp = 1
    stack_n[0], stack_s[0] = root, 0
    while sp:
        sp -= 1
        node, stage = stack_n[sp], stack_s[sp]
        v = topo[node, NODE_OBST]
        w = topo[v, NEXT]
        if stage == 0:
            left = _left_of(obst[v, OX], obst[v, OY], obst[w, OX], obst[w, OY], px, py)
            stack_n[sp], stack_s[sp], stack_l[sp] = node, 1, left
            sp += 1
            child = topo[node, NODE_LEFT] if left >= F0 else topo[node, NODE_RIGHT]
            if child >= 0:
                stack_n[sp], stack_s[sp] = child, 0
                sp += 1
        else:
            left = stack_l[sp]
            ex, ey = obst[w, OX] - obst[v, OX], obst[w, OY] - obst[v, OY]
            dist_sq_line = left * left / (ex * ex + ey * ey)
            if dist_sq_line < range_sq:
                if left < F0:
                    # insertObstacleNeighbor, written out: a call taking the arrays costs their
                    # reference counts at every edge, several times the distance itself (ex, ey: above)
                    r = ((px - obst[v, OX]) * ex + (py - obst[v, OY]) * ey) / (ex * ex + ey * ey)
                    if r < F0:
                        dx, dy = px - obst[v, OX], py - obst[v, OY]
                    elif r > F1:
                        dx, dy = px - obst[w, OX], py - obst[w, OY]
                    else:
                        dx, dy = px - (obst[v, OX] + r * ex), py - (obst[v, OY] + r * ey)
                    dist_sq = dx * dx + dy * dy
                    if dist_sq < range_sq:
                        i = count
                        count += 1
                        while i != 0 and dist_sq < nb_d[i - 1]:
                            nb_d[i], nb_i[i] = nb_d[i - 1], nb_i[i - 1]
                            i -= 1
                        nb_d[i], nb_i[i] = dist_sq, v
                child = topo[node, NODE_RIGHT] if left >= F0 else topo[node, NODE_LEFT]
                if child >= 0:
                    stack_n[sp], stack_s[sp] = child, 0
                    sp += 1
    return count


@njit(cache=True, error_model="numpy")
def build_agent_tree(agents, order, n, t_begin, t_end, t_left, t_right, t_box):
    """``buildAgentTree``: nodes over order[begin:end], the agents swapped in `order` in place."""
    stack = np.empty(3 * (2 * n + 2), np.int64)  # (begin, end, node) frames, at most one per node
    stack[0], stack[1], stack[2] = 0, n, 0
    sp = 1
    while sp:
        sp -= 1
        begin, end, node = stack[3 * sp], stack[3 * sp + 1], stack[3 * sp + 2]
        t_begin[node], t_end[node] = begin, end
        a = order[begin]
        max_x = min_x = agents[a, PX]
        max_y = min_y = agents[a, PY]
        for i in range(begin + 1, end):
            a = order[i]
            max_x = _max(max_x, agents[a, PX])
            min_x = _min(min_x, agents[a, PX])
            max_y = _max(max_y, agents[a, PY])
            min_y = _min(min_y, agents[a, PY])
        t_box[node, 0], t_box[node, 1], t_box[node, 2], t_box[node, 3] = max_x, max_y, min_x, min_y
        if end - begin > MAX_LEAF:
            vertical = max_x - min_x > max_y - min_y
            split = HALF * (max_x + min_x if vertical else max_y + min_y)
            c = PX if vertical else PY
            left, right = begin, end
            while left < right:
                while left < right and agents[order[left], c] < split:
                    left += 1
                while right > left and agents[order[right - 1], c] >= split:
                    right -= 1
                if left < right:
                    order[left], order[right - 1] = order[right - 1], order[left]
                    left += 1
                    right -= 1
            if left == begin:
                left += 1
                right += 1
            t_left[node] = node + 1
            t_right[node] = node + 2 * (left - begin)
            for b, e, nd in ((begin, left, t_left[node]), (left, end, t_right[node])):  # disjoint: any order
                stack[3 * sp], stack[3 * sp + 1], stack[3 * sp + 2] = b, e, nd
                sp += 1


@njit(cache=True, error_model="numpy")
def agent_neighbors(agents, a, order, t_begin, t_end, t_left, t_right, t_box, range_sq, max_neighbors, nb_d, nb_i,
                    stack_n, stack_s, stack_d, direct):
    """``queryAgentTreeRecursive`` from the root (range_sq shrinks as the list fills): the count.
    With `direct`, no tree: every agent in index order, as if all were one leaf. With distinct
    distances that gives the tree's list, the nearest ``max_neighbors`` within range, sorted,
    whatever the order of insertion (the tree visits every node whose box is nearer than the
    range, and a box is never farther than an agent in it, in float32 too); where two are equal
    (:func:`equal_distances`) the tree's visiting order decides."""
    count = 0
    px, py = agents[a, PX], agents[a, PY]
    sp = 1
    stack_n[0], stack_s[0] = 0, 0
    while sp:
        sp -= 1
        node, stage = stack_n[sp], stack_s[sp]
        if stage == 1:  # the farther child, if still within range
            if stack_d[sp] < range_sq:
                stack_n[sp], stack_s[sp] = node, 0
                sp += 1
            continue
        if direct or t_end[node] - t_begin[node] <= MAX_LEAF:
            lo, hi = (0, order.shape[0]) if direct else (t_begin[node], t_end[node])
            for i in range(lo, hi):
                b = i if direct else order[i]
                if a == b:
                    continue
                # insertAgentNeighbor, written out: a call taking the arrays costs their reference
                # counts at every agent, ten times the insertion itself
                dx, dy = px - agents[b, PX], py - agents[b, PY]
                dist_sq = dx * dx + dy * dy
                if dist_sq < range_sq:
                    if count < max_neighbors:
                        count += 1
                    j = count - 1
                    while j != 0 and dist_sq < nb_d[j - 1]:
                        nb_d[j], nb_i[j] = nb_d[j - 1], nb_i[j - 1]
                        j -= 1
                    nb_d[j], nb_i[j] = dist_sq, b
                    if count == max_neighbors:
                        range_sq = nb_d[count - 1]
            continue
        lft, rgt = t_left[node], t_right[node]
        d1 = _max(F0, t_box[lft, 2] - px)
        d2 = _max(F0, px - t_box[lft, 0])
        d3 = _max(F0, t_box[lft, 3] - py)
        d4 = _max(F0, py - t_box[lft, 1])
        dist_left = d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4
        d1 = _max(F0, t_box[rgt, 2] - px)
        d2 = _max(F0, px - t_box[rgt, 0])
        d3 = _max(F0, t_box[rgt, 3] - py)
        d4 = _max(F0, py - t_box[rgt, 1])
        dist_right = d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4
        if dist_left < dist_right:
            if dist_left < range_sq:
                stack_n[sp], stack_s[sp], stack_d[sp] = rgt, 1, dist_right
                stack_n[sp + 1], stack_s[sp + 1] = lft, 0
                sp += 2
        elif dist_right < range_sq:
            stack_n[sp], stack_s[sp], stack_d[sp] = lft, 1, dist_left
            stack_n[sp + 1], stack_s[sp + 1] = rgt, 0
            sp += 2
    return count


@njit(cache=True, error_model="numpy")
def equal_distances(agents, a, n, count, max_neighbors, nb_d):
    """Could the tree's visiting order change agent a's list of `count` neighbours (nb_d, sorted)?
    True when two of the agents it keeps are equally far, or, with the list full, one it leaves
    out is as far as the last kept."""
    for i in range(1, count):
        if nb_d[i] == nb_d[i - 1]:
            return True
    if count == max_neighbors and count > 0:
        last = nb_d[count - 1]
        px, py = agents[a, PX], agents[a, PY]
        within = 0
        for b in range(n):
            if b != a:
                dx, dy = px - agents[b, PX], py - agents[b, PY]
                if dx * dx + dy * dy <= last:
                    within += 1
        return within > count
    return False
