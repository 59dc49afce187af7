"""nav2's Theta* global planner (``nav2_theta_star_planner``): any-angle A* over the costmap.

The search (``ThetaStar::generatePath``, ``theta_star.cpp``), in cells:

* a node's cost is g + h with h = w_h * |n - goal| (Euclidean, w_h = min(w_euc_cost, 1), as
  nav2's ``w_heuristic_cost``);
* expanding node n (``resetParent``): if the parent's parent p'' sees n (line of sight below),
  n takes p'' as its parent when g(p'') + w_euc |n - p''| + (the line's cost) < g(n) (the lazy
  form: the line is checked when a node is expanded, not when it is generated);
* then (``setNeighbors``) each of the ``how_many_corners`` (8 or 4) neighbours m that is safe
  gets g(n) + w_euc |m - n| + T(m) if that lowers its f, with n as its parent;
* the traversal cost of a cell of costmap cost c is T = w_traversal_cost * (26 + 0.9 c)^2 / 252^2
  (``getTraversalCost``; an unknown cell allowed by ``allow_unknown`` has c = 255 there);
* the line of sight (``losCheck``) walks Bresenham's line from n to p'': every cell must be safe
  for a line, 26 + 0.9 c <= 252 (so c <= 251; an allowed unknown cell counts 253 directly), and
  where the line steps diagonally both cells beside the step too; the line's cost is the sum of T
  over the cells walked but p''. Bresenham's cells with both cells beside every diagonal step hold
  every cell the segment between the two centres touches;
* a cell is safe for a move if c <= 252 (or unknown, allowed); the start cell is cleared first
  (``clearStart``: cost 0).

Costmap: nav2's inflation cost of the known map (:func:`soadwa_cli.grids.inflation.inflation_costs`,
the robot's radius as the inscribed radius, ``inflation_radius`` 0.7 m and ``cost_scaling_factor``
3.0 of nav2_bringup's ``nav2_params.yaml`` global costmap). On top of nav2's rule, no cell of
``grid.inflated(robot.radius_m)`` is safe (for moves and lines): the free space of the built-in A*,
so every segment keeps the robot's clearance; cost 253 and 254 cells are among them.

Differences from nav2, and why:

* a line of sight crosses only cells whose centre keeps robot radius + res / sqrt 2 from the
  occupied squares (``grid.inflated`` of that, the start cell excepted), checked at p'' and beside
  diagonal steps too (nav2 skips p'' and checks the cells beside with its move rule): every point
  of such a cell keeps the robot radius, so every segment longer than one move does. nav2's rule
  (cells beyond the inscribed radius, on its 5 cm costmap) leaves lines up to half a cell closer;
  on the coarse maps here (1 m cells, a 0.3 m robot) a line could pass 0.2 m from a corner, which
  Regulated Pure Pursuit's collision check then refused to drive along (scenario1: stuck);

* no diagonal move past a blocked orthogonal cell (nav2's neighbours do not check the corner, so
  a two-cell path could cut an obstacle's corner; its lines of sight do check it);
* the open list: nav2 changes the f of a node inside its ``std::priority_queue`` (which leaves the
  heap's order stale); here an improved node is pushed again and stale entries are skipped, ties
  to the smaller flat index, so the search is the same on every run and in both implementations;
* nav2 reports failure if the queue is empty right after the goal is popped; here the goal counts;
* the path: nav2's ``linearInterpolation`` puts points ``resolution`` apart along each segment and
  leaves out the goal itself; here the goal cell's centre ends the path. ``key_points`` are the
  any-angle vertices (start, corners, goal);
* ``terminal_checking_interval`` only polls for cancellation in nav2; nothing cancels a plan here,
  so it is accepted and has no effect; ``use_final_approach_orientation`` concerns the goal's
  heading, which our tasks do not have.

:func:`search_reference` is the pure-Python reference (heapq); :func:`theta_star_kernel.theta_star_search`
the compiled search, the same result bit for bit.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from soadwa_cli.accel import use_compiled
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.inflation import inflation_costs

MAX_NON_OBSTACLE_COST = 252  # theta_star.hpp
OCCUPIED_COST = 254  # theta_star.hpp
UNKNOWN_COST = 255  # theta_star.hpp
MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, -1), (-1, 1), (1, 1), (-1, -1))  # ThetaStar::moves

NAV2_PARAMETERS = (  # (name, default, unit, where nav2 sets it)
    ("how_many_corners", 8, "", "nav2_theta_star_planner/src/parameter_handler.cpp, declare default 8 (4 or 8)"),
    ("w_euc_cost", 1.0, "", "nav2_theta_star_planner/src/parameter_handler.cpp, declare default 1.0"),
    ("w_traversal_cost", 2.0, "", "nav2_theta_star_planner/src/parameter_handler.cpp, declare default 2.0"),
    ("terminal_checking_interval", 5000, "", "nav2_theta_star_planner/src/parameter_handler.cpp, declare default 5000 (cancellation poll: no effect here)"),
    ("allow_unknown", True, "", "nav2_theta_star_planner/src/parameter_handler.cpp, declare default true"),
    ("inflation_radius", 0.7, "m", "nav2_bringup/params/nav2_params.yaml, global_costmap inflation_layer.inflation_radius"),
    ("cost_scaling_factor", 3.0, "1/m", "nav2_bringup/params/nav2_params.yaml, global_costmap inflation_layer.cost_scaling_factor"),
)


@dataclass(frozen=True)
class ThetaStarResult:
    """The global planner plugin's result (the fields of experiments.plugins.GlobalPlanResult)."""

    status: str  # "found" or "no_path"
    path: Any  # (N, 2) metres, start cell centre -> goal cell centre, points a cell apart
    key_points: Any = None  # (K, 2) metres: the any-angle vertices
    expanded: int = 0
    time_s: float = 0.0
    cells: tuple = ()  # the vertices as cells (x, y)

    @property
    def found(self) -> bool:
        return self.status == "found"


def theta_star_costs(grid: GridMap, robot_radius: float, inflation_radius: float, cost_scaling_factor: float,
                     allow_unknown: bool, w_traversal_cost: float, start: tuple[int, int]):
    """Flat per-cell inputs of the search: (step_ok, los_ok, step_cost, los_cost) (module docstring)."""
    raw = inflation_costs(grid, robot_radius, inflation_radius, cost_scaling_factor).astype(np.float64)
    unknown = np.zeros(raw.shape, bool)
    if grid.unmapped is not None:
        unknown = grid.unmapped & ~grid.occupancy
        raw[unknown] = UNKNOWN_COST
    sx, sy = start
    raw[sy, sx] = 0.0  # ThetaStar::clearStart
    unknown[sy, sx] = False
    scaled = 26 + 0.9 * raw  # ThetaStar::getCost
    fits = ~grid.inflated(robot_radius)
    fits[sy, sx] = True
    # a line may cross only cells every point of which keeps the robot radius (module docstring)
    clear_cell = ~grid.inflated(robot_radius + grid.resolution * math.sqrt(0.5))
    clear_cell[sy, sx] = True
    step_ok = fits & ((unknown & allow_unknown) | (raw <= MAX_NON_OBSTACLE_COST))
    los_ok = fits & clear_cell & ((unknown & allow_unknown) | (scaled <= MAX_NON_OBSTACLE_COST))
    step_cost = w_traversal_cost * scaled * scaled / MAX_NON_OBSTACLE_COST / MAX_NON_OBSTACLE_COST
    line = np.where(unknown, float(OCCUPIED_COST - 1), scaled)
    los_cost = w_traversal_cost * line * line / MAX_NON_OBSTACLE_COST / MAX_NON_OBSTACLE_COST
    return (np.ascontiguousarray(step_ok.ravel()), np.ascontiguousarray(los_ok.ravel()),
            np.ascontiguousarray(step_cost.ravel()), np.ascontiguousarray(los_cost.ravel()))


def line_of_sight_reference(los_ok, los_cost, step_ok, width, x0, y0, x1, y1):
    """:func:`theta_star_kernel._line_of_sight` in Python (nav2's losCheck)."""
    cost = 0.0
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    sx = 1 if x0 < x1 else -1
    sy = 1 if y0 < y1 else -1
    cx, cy, e = x0, y0, dx - dy
    while cx != x1 or cy != y1:
        k = cy * width + cx
        if not los_ok[k]:
            return False, cost
        cost += los_cost[k]
        e2 = 2 * e
        if e2 > -dy and e2 <= dx:
            if not los_ok[cy * width + cx + sx] or not los_ok[(cy + sy) * width + cx]:
                return False, cost
            cx, cy, e = cx + sx, cy + sy, e + dx - dy
        elif e2 > -dy:
            cx, e = cx + sx, e - dy
        else:
            cy, e = cy + sy, e + dx
    return bool(los_ok[y1 * width + x1]), cost


def search_reference(step_ok, los_ok, step_cost, los_cost, width, height, sx, sy, gx, gy, corners, w_euc, w_h):
    """Theta* in pure Python (heapq): what :func:`theta_star_kernel.theta_star_search` computes."""
    step_ok_l, los_ok_l = step_ok.tolist(), los_ok.tolist()
    step_cost_l, los_cost_l = step_cost.tolist(), los_cost.tolist()
    n = width * height
    inf = math.inf
    g, f = [inf] * n, [inf] * n
    parent = [-1] * n
    in_queue = [False] * n
    src, dst = sy * width + sx, gy * width + gx
    sqrt = math.sqrt
    g[src] = step_cost_l[src]
    f[src] = g[src] + w_h * sqrt(float((sx - gx) ** 2 + (sy - gy) ** 2))
    parent[src] = src
    in_queue[src] = True
    heap = [(f[src], src)]
    expanded = 0
    diagonal = sqrt(2.0)
    while heap:
        key, cur = heapq.heappop(heap)
        if not in_queue[cur] or key != f[cur]:
            continue
        in_queue[cur] = False
        expanded += 1
        if cur == dst:
            return True, np.array(parent, np.int64), np.array(g), expanded
        cy, cx = divmod(cur, width)
        gp = parent[parent[cur]]
        gpy, gpx = divmod(gp, width)
        clear, line_cost = line_of_sight_reference(los_ok_l, los_cost_l, step_ok_l, width, cx, cy, gpx, gpy)
        if clear:
            ox, oy = cx - gpx, cy - gpy
            via = g[gp] + w_euc * sqrt(float(ox * ox + oy * oy)) + line_cost
            if via < g[cur]:
                parent[cur] = gp
                g[cur] = via
                f[cur] = via + w_h * sqrt(float((cx - gx) ** 2 + (cy - gy) ** 2))
        for k in range(corners):
            dx, dy = MOVES[k]
            mx, my = cx + dx, cy + dy
            if not (0 <= mx < width and 0 <= my < height):
                continue
            nb = my * width + mx
            if not step_ok_l[nb]:
                continue
            if k >= 4 and (not step_ok_l[cy * width + mx] or not step_ok_l[my * width + cx]):
                continue
            new_g = g[cur] + w_euc * (1.0 if k < 4 else diagonal) + step_cost_l[nb]
            new_f = new_g + w_h * sqrt(float((mx - gx) ** 2 + (my - gy) ** 2))
            if f[nb] > new_f:
                g[nb], f[nb], parent[nb] = new_g, new_f, cur
                in_queue[nb] = True
                heapq.heappush(heap, (new_f, nb))
    return False, np.array(parent, np.int64), np.array(g), expanded


def interpolate(vertices: np.ndarray, spacing: float) -> np.ndarray:
    """nav2's ThetaStarPlanner::linearInterpolation of the vertices (metres), points `spacing`
    apart along each segment, and the last vertex (which nav2 leaves out)."""
    out = []
    for (x1, y1), (x2, y2) in zip(vertices[:-1], vertices[1:]):
        out.append((x1, y1))
        distance = math.hypot(x2 - x1, y2 - y1)
        loops = int(distance / spacing)
        sin_a, cos_a = (y2 - y1) / distance, (x2 - x1) / distance
        out.extend((x1 + k * spacing * cos_a, y1 + k * spacing * sin_a) for k in range(1, loops))
    out.append(tuple(vertices[-1]))
    return np.array(out, float)


class ThetaStarPlanner:
    """nav2's Theta* as a global planner plugin: ``plan(grid, start, goal, robot)`` (module docstring).

    Options (nav2's names and defaults, :data:`NAV2_PARAMETERS`): ``how_many_corners`` (4 or 8),
    ``w_euc_cost``, ``w_traversal_cost``, ``terminal_checking_interval`` (no effect), ``allow_unknown``,
    and the global costmap's ``inflation_radius`` (m) and ``cost_scaling_factor`` (1/m)."""

    def __init__(self, *, how_many_corners: int = 8, w_euc_cost: float = 1.0, w_traversal_cost: float = 2.0,
                 terminal_checking_interval: int = 5000, allow_unknown: bool = True, inflation_radius: float = 0.7,
                 cost_scaling_factor: float = 3.0, compiled: bool | None = None):
        if int(how_many_corners) not in (4, 8):
            raise ValueError("how_many_corners must be 4 or 8")  # nav2 overrides anything else with 8
        if not w_euc_cost > 0 or not w_traversal_cost >= 0:
            raise ValueError("w_euc_cost must be > 0 and w_traversal_cost >= 0")
        self.how_many_corners = int(how_many_corners)
        self.w_euc_cost = float(w_euc_cost)
        self.w_traversal_cost = float(w_traversal_cost)
        self.w_heuristic_cost = min(self.w_euc_cost, 1.0)  # nav2 parameter_handler.cpp
        self.terminal_checking_interval = int(terminal_checking_interval)
        self.allow_unknown = bool(allow_unknown)
        self.inflation_radius = float(inflation_radius)
        self.cost_scaling_factor = float(cost_scaling_factor)
        self.compiled = compiled

    def plan(self, grid: GridMap, start, goal, robot) -> ThetaStarResult:
        compiled = use_compiled(grid.width * grid.height) if self.compiled is None else bool(self.compiled)
        return self._plan(grid, tuple(start), tuple(goal), robot, compiled)

    def plan_reference(self, grid: GridMap, start, goal, robot) -> ThetaStarResult:
        return self._plan(grid, tuple(start), tuple(goal), robot, False)

    def _plan(self, grid: GridMap, start, goal, robot, compiled: bool) -> ThetaStarResult:
        t0 = time.thread_time()
        empty = np.empty((0, 2))
        if not (grid.in_bounds(start) and grid.in_bounds(goal)):
            return ThetaStarResult("no_path", empty, None, 0, time.thread_time() - t0)
        if start == goal:
            point = np.asarray(grid.cell_to_world(start), float)
            pair = np.vstack([point, point])
            return ThetaStarResult("found", pair, pair, 0, time.thread_time() - t0, (start, goal))
        step_ok, los_ok, step_cost, los_cost = theta_star_costs(
            grid, robot.radius_m, self.inflation_radius, self.cost_scaling_factor, self.allow_unknown,
            self.w_traversal_cost, start)
        w, h = grid.width, grid.height
        if not step_ok[goal[1] * w + goal[0]]:  # ThetaStar::isUnsafeToPlan
            return ThetaStarResult("no_path", empty, None, 0, time.thread_time() - t0)
        args = (step_ok, los_ok, step_cost, los_cost, w, h, start[0], start[1], goal[0], goal[1],
                self.how_many_corners, self.w_euc_cost, self.w_heuristic_cost)
        if compiled:
            from soadwa_cli.global_planning import theta_star_kernel

            found, parent, _, expanded = theta_star_kernel.theta_star_search(*args)
        else:
            found, parent, _, expanded = search_reference(*args)
        if not found:
            return ThetaStarResult("no_path", empty, None, int(expanded), time.thread_time() - t0)
        chain = [goal[1] * w + goal[0]]
        while parent[chain[-1]] != chain[-1]:
            chain.append(int(parent[chain[-1]]))
        chain.reverse()
        cells = tuple((k % w, k // w) for k in chain)
        vertices = grid.cells_to_world(np.array(cells))
        path = interpolate(vertices, grid.resolution)
        return ThetaStarResult("found", path, vertices, int(expanded), time.thread_time() - t0, cells)


def warm_up() -> None:
    """Compile (or load) the Theta* kernel for the argument types real plans pass (for soadwa_cli.warmup)."""
    from types import SimpleNamespace

    occ = np.zeros((12, 12), bool)
    occ[3:9, 6] = True
    ThetaStarPlanner()._plan(GridMap(occ, 0.1), (1, 1), (10, 10), SimpleNamespace(radius_m=0.1), True)
