"""nav2's NavFn global planner (``nav2_navfn_planner``): a potential over the costmap, then the
path down its gradient.

Costs (``NavFn::setCostmap``, ``navfn.hpp``). The costmap is nav2's inflation cost of the known map
(:func:`soadwa_cli.grids.inflation.inflation_costs`, inscribed radius = the robot's radius,
``inflation_radius`` 0.7 m and ``cost_scaling_factor`` 3.0: nav2_bringup's ``nav2_params.yaml``,
``global_costmap.inflation_layer``). NavFn maps a cost c to

    c < 253 (free or inflated):      COST_NEUTRAL + COST_FACTOR * c = 50 + 0.8 c  (truncated to an integer)
    c = 253, 254 (inscribed, lethal): COST_OBS (impassable)
    unknown (255), allow_unknown:     COST_OBS - 1 = 253

and clears the robot's own cell (``NavfnPlanner::clearRobotCell``: FREE_SPACE, so 50).

Potential (``NavFn::propNavFnDijkstra`` / ``propNavFnAstar``). nav2 propagates it from the START
cell (``makePlan`` calls ``setGoal(map_start)``): the potential of a cell is the cost of the
cheapest way from the start to it. Here it is the exact graph Dijkstra over the 4-connected grid,
a step into cell n costing its mapped cost (:func:`potential_reference`, heapq; compiled:
:func:`navfn_kernel.navfn_potential`), stopped once the goal cell is settled (nav2 stops once the
goal cell has any potential: ``propNavFnDijkstra(..., atStart = true)``, its "start" being our
goal). With ``use_astar`` the heap key adds
navfn's heuristic COST_NEUTRAL * (Euclidean distance in cells to the goal cell), admissible and
consistent because every step costs at least 50.

``potential="quadratic"`` (soadwa's option) runs navfn's own propagation instead
(:func:`wave_reference`, compiled :func:`navfn_kernel.navfn_wave`): float32 potentials, the
planar-wave update of ``NavFn::updateCell`` (from the two lowest neighbours, ta-only when their
difference dc >= hf, else ta + hf (0.7040 + 0.5307 r - 0.2301 r^2), r = dc / hf, hf the cell's
cost), its three priority buffers with the threshold raised by 2 COST_NEUTRAL when the current one
runs dry, on the map framed by one ring of COST_OBS
cells (navfn makes the map's own outer ring impassable instead), buffers as large as the map (nav2:
10 000 entries, dropping the rest), and at most one round per cell (nav2: max(cells / 20, nx + ny)
rounds, which stops the wave before it crosses a maze of 30 x 30 cells). It approximates the Euclidean (eikonal) distance; the default
graph Dijkstra gives the Manhattan-like one (larger along diagonals, up to sqrt 2 in open space) and
is exact to compare (scipy's ``csgraph.dijkstra`` gives the same floats: tests/test_navfn.py). The
path runs at any angle either way, since it descends the interpolated gradient.

Goal (``NavfnPlanner::makePlan``): if the goal cell has no potential, the reachable cell nearest
to the goal within ``tolerance`` (m, a square as nav2 scans it, rows then columns) is used; soadwa
accepts it only within one cell of the goal (the plugin protocol wants the path to end within one
cell of the goal cell's centre), else the result is ``no_path``.

Path (``NavFn::calcPath``, ``getPlanFromPotential``): from the goal cell down the potential in
steps of half a cell along the bilinear interpolation of the normalised cell gradients
(``gradCell``), falling back to a walk to the lowest of the eight neighbours where a neighbour has
no potential or the path oscillates, until the nearest cell's potential is below COST_NEUTRAL (the
start cell); at most ``max_cycles_factor`` * max(width, height) steps, else no path. Then
reversed: start cell centre -> goal cell centre, in metres (cell (x, y) at origin + (x, y) * res,
as navfn's ``mapToWorld``). Differences from nav2, both for a path the simulator accepts: where
the descent switches to the grid walk from a point off the cell centre, the path goes through the
cell's centre first, and a diagonal step of the walk past a blocked orthogonal cell is skipped (no
segment may cut an obstacle's corner); the descent runs in float64 (navfn: float). The cells the
robot cannot occupy are those of ``grid.inflated(robot.radius_m)`` (the border a wall, distance
to the occupied squares) besides navfn's impassable costs: the same free space as the built-in
A*.

``terminal_checking_interval`` (5000 cycles, a constant of navfn.hpp) only polls for cancellation
in nav2: nothing cancels a plan here, so it is not an option. ``use_final_approach_orientation``
concerns the goal's heading, which our tasks do not have.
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
from soadwa_cli.grids.inflation import INSCRIBED, inflation_costs

COST_NEUTRAL = 50  # navfn.hpp
COST_FACTOR = 0.8  # navfn.hpp
COST_OBS = 254  # navfn.hpp: impassable
PATH_STEP = 0.5  # NavFn::pathStep (cells)
WALK = ((-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1))  # calcPath's neighbour order

NAV2_PARAMETERS = (  # (name, default, unit, where nav2 sets it)
    ("tolerance", 0.5, "m", "nav2_navfn_planner/src/parameter_handler.cpp, declare default 0.5; nav2_params.yaml GridBased.tolerance 0.5"),
    ("use_astar", False, "", "nav2_navfn_planner/src/parameter_handler.cpp, declare default false; nav2_params.yaml false"),
    ("allow_unknown", True, "", "nav2_navfn_planner/src/parameter_handler.cpp, declare default true; nav2_params.yaml true"),
    ("max_cycles_factor", 4, "", "nav2_navfn_planner/src/parameter_handler.cpp, declare default 4 (path steps = factor * max side)"),
    ("inflation_radius", 0.7, "m", "nav2_bringup/params/nav2_params.yaml, global_costmap inflation_layer.inflation_radius"),
    ("cost_scaling_factor", 3.0, "1/m", "nav2_bringup/params/nav2_params.yaml, global_costmap inflation_layer.cost_scaling_factor"),
    ("potential", "dijkstra", "", "soadwa: 'dijkstra' (graph Dijkstra, exact) or 'quadratic' (navfn.cpp NavFn::updateCell's planar wave)"),
)
POTENTIALS = ("dijkstra", "quadratic")
POT_HIGH = 1.0e10  # navfn.hpp: an unassigned cell


@dataclass(frozen=True)
class NavFnResult:
    """The global planner plugin's result (the fields of experiments.plugins.GlobalPlanResult)."""

    status: str  # "found" or "no_path"
    path: Any  # (N, 2) metres, start cell centre -> goal cell centre
    key_points: Any = None  # None: the path
    expanded: int = 0  # cells settled by the Dijkstra (quadratic: cells put into navfn's buffers)
    time_s: float = 0.0

    @property
    def found(self) -> bool:
        return self.status == "found"


def navfn_costs(grid: GridMap, robot_radius: float, inflation_radius: float, cost_scaling_factor: float,
                allow_unknown: bool, start: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(cell_cost float64 [y, x], blocked bool [y, x]): navfn's mapped cost of every cell (module
    docstring) and the cells no path may enter (navfn's COST_OBS, the inflated grid, unknown cells
    without ``allow_unknown``); the start cell is cleared."""
    raw = inflation_costs(grid, robot_radius, inflation_radius, cost_scaling_factor)
    mapped = (COST_NEUTRAL + COST_FACTOR * raw.astype(np.float64)).astype(np.int64)  # C's int conversion
    mapped = np.minimum(mapped, COST_OBS - 1)
    blocked = (raw >= INSCRIBED) | grid.inflated(robot_radius)
    if grid.unmapped is not None:
        unknown = grid.unmapped & ~grid.occupancy
        if allow_unknown:
            mapped[unknown] = COST_OBS - 1
        else:
            blocked |= unknown
    sx, sy = start
    mapped[sy, sx] = COST_NEUTRAL
    blocked[sy, sx] = False
    return mapped.astype(np.float64), blocked


def potential_reference(cell_cost: np.ndarray, blocked: np.ndarray, width: int, height: int, source: int,
                        target: int, use_astar: bool, hx: int, hy: int) -> tuple[np.ndarray, int]:
    """:func:`navfn_kernel.navfn_potential` with heapq (flat arrays in, flat potential out)."""
    cost = cell_cost.ravel().tolist()
    block = blocked.ravel().tolist()
    n = width * height
    pot = [math.inf] * n
    closed = [False] * n
    pot[source] = 0.0
    h0 = 0.0
    if use_astar:
        ex, ey = source % width - hx, source // width - hy
        h0 = COST_NEUTRAL * math.sqrt(float(ex * ex + ey * ey))
    heap = [(h0, source)]
    expanded = 0
    pop, push, sqrt = heapq.heappop, heapq.heappush, math.sqrt
    while heap:
        _, cur = pop(heap)
        if closed[cur]:
            continue
        closed[cur] = True
        expanded += 1
        if cur == target:
            break
        cy, cx = divmod(cur, width)
        g = pot[cur]
        for nx, ny in ((cx + 1, cy), (cx - 1, cy), (cx, cy + 1), (cx, cy - 1)):
            if not (0 <= nx < width and 0 <= ny < height):
                continue
            nb = ny * width + nx
            if block[nb] or closed[nb]:
                continue
            ng = g + cost[nb]
            if ng < pot[nb]:
                pot[nb] = ng
                key = ng
                if use_astar:
                    ex, ey = nx - hx, ny - hy
                    key = ng + COST_NEUTRAL * sqrt(float(ex * ex + ey * ey))
                push(heap, (key, nb))
    return np.array(pot), expanded


def wave_reference(cost: np.ndarray, nx: int, ny: int, source: int, goal_x: int, goal_y: int, use_astar: bool,
                   cycles: int, stop_at_goal: bool) -> tuple[np.ndarray, int]:
    """:func:`navfn_kernel.navfn_wave` (nav2's propNavFnDijkstra / propNavFnAstar) in Python, with
    numpy float32 scalars where navfn computes in float and Python floats where C promotes to double."""
    f32 = np.float32
    ns = nx * ny
    cost_l = [int(c) for c in cost.ravel()]
    pot = [f32(1.0e10)] * ns
    high = f32(1.0e10)
    pending = [False] * ns
    cur, nxt, over = [], [], []
    cur_t, pri_inc = f32(254.0), f32(100.0)
    target = goal_y * nx + goal_x
    if use_astar:
        sx, sy = source % nx, source // nx
        cur_t = f32(f32(math.sqrt(float((sx - goal_x) ** 2 + (sy - goal_y) ** 2)) * 50.0) + cur_t)
    pot[source] = f32(0.0)
    for nb in (source + 1, source - 1, source - nx, source + nx):
        if 0 <= nb < ns and not pending[nb] and cost_l[nb] < COST_OBS:
            cur.append(nb)
            pending[nb] = True
    visited = 0
    for _ in range(cycles):
        if not cur and not nxt:
            break
        visited += len(cur)
        for n in cur:
            pending[n] = False
        for n in cur:
            left, right, up, down = pot[n - 1], pot[n + 1], pot[n - nx], pot[n + nx]
            tc = left if left < right else right
            ta = up if up < down else down
            if cost_l[n] >= COST_OBS:
                continue
            hf = f32(cost_l[n])
            dc = f32(tc - ta)
            if dc < 0:
                dc, ta = -dc, tc
            if dc >= hf:
                new = f32(ta + hf)
            else:
                div = float(f32(dc / hf))
                v = f32(-0.2301 * div * div + 0.5307 * div + 0.7040)
                new = f32(ta + f32(hf * v))
            if new < pot[n]:
                edges = [f32(0.707106781 * float(f32(cost_l[k]))) for k in (n - 1, n + 1, n - nx, n + nx)]
                pot[n] = new
                key = new
                if use_astar:
                    x, y = n % nx, n // nx
                    key = f32(new + f32(math.sqrt(float((x - goal_x) ** 2 + (y - goal_y) ** 2)) * 50.0))
                to_next = key < cur_t
                for nb, edge, p in zip((n - 1, n + 1, n - nx, n + nx), edges, (left, right, up, down)):
                    if p > f32(key + edge) and 0 <= nb < ns and not pending[nb] and cost_l[nb] < COST_OBS:
                        (nxt if to_next else over).append(nb)
                        pending[nb] = True
        cur, nxt = nxt, []
        if not cur:
            cur_t = f32(cur_t + pri_inc)
            cur, over = over, []
        if stop_at_goal and pot[target] < high:
            break
    return np.array(pot, np.float32), visited


def _round_half_away(v: float) -> int:
    return int(math.floor(v + 0.5)) if v >= 0.0 else -int(math.floor(-v + 0.5))


def descent_reference(pot: np.ndarray, blocked: np.ndarray, width: int, height: int, from_x: int, from_y: int,
                      source_x: int, source_y: int, max_cycles: int) -> tuple[bool, np.ndarray, np.ndarray]:
    """:func:`navfn_kernel.navfn_descent` in Python (NavFn::calcPath; module docstring)."""
    P = pot.reshape(height, width)
    B = blocked.reshape(height, width)
    inf = math.inf

    def p_at(x, y):
        return float(P[y, x]) if 0 <= x < width and 0 <= y < height else inf

    def b_at(x, y):
        return bool(B[y, x]) if 0 <= x < width and 0 <= y < height else True

    def grad(x, y):
        cv, left, right, down, up = p_at(x, y), p_at(x - 1, y), p_at(x + 1, y), p_at(x, y - 1), p_at(x, y + 1)
        gx = gy = 0.0
        if cv == inf:
            if left < inf:
                gx = -254.0
            elif right < inf:
                gx = 254.0
            if down < inf:
                gy = -254.0
            elif up < inf:
                gy = 254.0
        else:
            if left < inf:
                gx += left - cv
            if right < inf:
                gx += cv - right
            if down < inf:
                gy += down - cv
            if up < inf:
                gy += cv - up
        norm = math.sqrt(gx * gx + gy * gy)
        if norm > 0.0:
            inv = 1.0 / norm
            return inv * gx, inv * gy
        return 0.0, 0.0

    xs: list[float] = []
    ys: list[float] = []
    cx, cy, dx, dy = from_x, from_y, 0.0, 0.0
    empty = np.empty(0)
    for _ in range(max_cycles):
        nx = min(max(cx + _round_half_away(dx), 0), width - 1)
        ny = min(max(cy + _round_half_away(dy), 0), height - 1)
        if P[ny, nx] < COST_NEUTRAL:
            xs.append(float(source_x))
            ys.append(float(source_y))
            return True, np.array(xs), np.array(ys)
        xs.append(cx + dx)
        ys.append(cy + dy)
        oscillation = len(xs) > 2 and xs[-1] == xs[-3] and ys[-1] == ys[-3]
        boundary = oscillation or any(p_at(cx + ox, cy + oy) == inf for oy in (-1, 0, 1) for ox in (-1, 0, 1))
        if boundary:
            if dx != 0.0 or dy != 0.0:
                xs.append(float(cx))
                ys.append(float(cy))
            best_x, best_y, best_p = cx, cy, p_at(cx, cy)
            for ox, oy in WALK:
                p = p_at(cx + ox, cy + oy)
                if p < best_p:
                    if ox and oy and (b_at(cx + ox, cy) or b_at(cx, cy + oy)):
                        continue
                    best_x, best_y, best_p = cx + ox, cy + oy, p
            cx, cy, dx, dy = best_x, best_y, 0.0, 0.0
            if best_p == inf:
                return False, empty, empty
        else:
            g00x, g00y = grad(cx, cy)
            g10x, g10y = grad(cx + 1, cy)
            g01x, g01y = grad(cx, cy + 1)
            g11x, g11y = grad(cx + 1, cy + 1)
            x1 = (1.0 - dx) * g00x + dx * g10x
            x2 = (1.0 - dx) * g01x + dx * g11x
            gx = (1.0 - dy) * x1 + dy * x2
            y1 = (1.0 - dx) * g00y + dx * g10y
            y2 = (1.0 - dx) * g01y + dx * g11y
            gy = (1.0 - dy) * y1 + dy * y2
            if gx == 0.0 and gy == 0.0:
                return False, empty, empty
            ss = PATH_STEP / math.sqrt(gx * gx + gy * gy)
            dx += gx * ss
            dy += gy * ss
            if dx > 1.0:
                cx, dx = cx + 1, dx - 1.0
            if dx < -1.0:
                cx, dx = cx - 1, dx + 1.0
            if dy > 1.0:
                cy, dy = cy + 1, dy - 1.0
            if dy < -1.0:
                cy, dy = cy - 1, dy + 1.0
    return False, empty, empty


class NavFnPlanner:
    """nav2's NavFn as a global planner plugin: ``plan(grid, start, goal, robot)`` (module docstring).

    Options (nav2's names and defaults, :data:`NAV2_PARAMETERS`): ``tolerance`` (m), ``use_astar``,
    ``allow_unknown``, ``max_cycles_factor``, the global costmap's ``inflation_radius`` (m) and
    ``cost_scaling_factor`` (1/m), and soadwa's ``potential`` ("dijkstra" or "quadratic"). `compiled`
    None: the kernels unless ``SOADWA_REFERENCE=1``."""

    def __init__(self, *, tolerance: float = 0.5, use_astar: bool = False, allow_unknown: bool = True,
                 max_cycles_factor: int = 4, inflation_radius: float = 0.7, cost_scaling_factor: float = 3.0,
                 potential: str = "dijkstra", compiled: bool | None = None):
        if not tolerance >= 0 or int(max_cycles_factor) < 1:
            raise ValueError("tolerance must be >= 0 and max_cycles_factor >= 1")
        if potential not in POTENTIALS:
            raise ValueError(f"potential must be one of {POTENTIALS}, got {potential!r}")
        self.potential_kind = potential
        self.tolerance = float(tolerance)
        self.use_astar = bool(use_astar)
        self.allow_unknown = bool(allow_unknown)
        self.max_cycles_factor = int(max_cycles_factor)
        self.inflation_radius = float(inflation_radius)
        self.cost_scaling_factor = float(cost_scaling_factor)
        self.compiled = compiled

    def plan(self, grid: GridMap, start, goal, robot) -> NavFnResult:
        compiled = use_compiled(grid.width * grid.height) if self.compiled is None else bool(self.compiled)
        return self._plan(grid, tuple(start), tuple(goal), robot, compiled)

    def plan_reference(self, grid: GridMap, start, goal, robot) -> NavFnResult:
        return self._plan(grid, tuple(start), tuple(goal), robot, False)

    def potential(self, grid: GridMap, start, robot, compiled: bool = True, cycles: int | None = None) -> np.ndarray:
        """The whole potential [y, x] from `start` (float64, inf where unreached), for tests; the
        quadratic wave with at most `cycles` rounds (default: one a cell)."""
        cost, blocked = navfn_costs(grid, robot.radius_m, self.inflation_radius, self.cost_scaling_factor,
                                    self.allow_unknown, tuple(start))
        if self.potential_kind == "quadratic":
            pot, _ = self._wave(cost, blocked, grid, tuple(start), (0, 0), False, compiled, False, cycles)
        else:
            pot, _ = self._potential(cost, blocked, grid, tuple(start), -1, (0, 0), False, compiled)
        return pot.reshape(grid.height, grid.width)

    def _wave(self, cost, blocked, grid, start, goal, use_astar, compiled, stop_at_goal=True, cycles=None):
        """navfn's propagation (module docstring) on the framed map: (potential float64 flat, inf
        where unassigned; cells put into the buffers)."""
        w, h = grid.width, grid.height
        nx, ny = w + 2, h + 2
        framed = np.full((ny, nx), COST_OBS, np.uint8)
        framed[1:-1, 1:-1] = np.where(blocked, COST_OBS, cost).astype(np.uint8)
        source = (start[1] + 1) * nx + start[0] + 1
        if cycles is None:  # nav2: max(nx * ny / 20, nx + ny) (calcNavFnDijkstra), too few on small maps
            cycles = nx * ny
        args = (framed.ravel(), nx, ny, source, goal[0] + 1, goal[1] + 1, bool(use_astar), int(cycles), bool(stop_at_goal))
        if compiled:
            from soadwa_cli.global_planning import navfn_kernel

            pot32, visited = navfn_kernel.navfn_wave(*args)
        else:
            pot32, visited = wave_reference(*args)
        inner = pot32.reshape(ny, nx)[1:-1, 1:-1].astype(np.float64)
        inner[inner >= POT_HIGH] = math.inf
        return np.ascontiguousarray(inner.ravel()), int(visited)

    def _potential(self, cost, blocked, grid, start, target, towards, use_astar, compiled):
        w, h = grid.width, grid.height
        source = start[1] * w + start[0]
        if compiled:
            from soadwa_cli.global_planning import navfn_kernel

            return navfn_kernel.navfn_potential(np.ascontiguousarray(cost.ravel()), np.ascontiguousarray(blocked.ravel()),
                                                w, h, source, target, use_astar, towards[0], towards[1])
        return potential_reference(cost, blocked, w, h, source, target, use_astar, towards[0], towards[1])

    def _plan(self, grid: GridMap, start, goal, robot, compiled: bool) -> NavFnResult:
        t0 = time.thread_time()
        empty = np.empty((0, 2))

        def failed(expanded=0):
            return NavFnResult("no_path", empty, None, expanded, time.thread_time() - t0)

        if not (grid.in_bounds(start) and grid.in_bounds(goal)):
            return failed()
        if start == goal:  # nav2 returns the one pose; the protocol wants two
            point = np.asarray(grid.cell_to_world(start), float)
            return NavFnResult("found", np.vstack([point, point]), None, 0, time.thread_time() - t0)
        cost, blocked = navfn_costs(grid, robot.radius_m, self.inflation_radius, self.cost_scaling_factor,
                                    self.allow_unknown, start)
        w, h = grid.width, grid.height
        target = goal[1] * w + goal[0]
        if self.potential_kind == "quadratic":
            pot, expanded = self._wave(cost, blocked, grid, start, goal, self.use_astar, compiled)
        else:
            pot, expanded = self._potential(cost, blocked, grid, start, target, goal, self.use_astar, compiled)
        end = self._reachable_end(pot.reshape(h, w), grid, goal)
        if end is None:
            return failed(int(expanded))
        max_cycles = self.max_cycles_factor * max(w, h)
        flat_blocked = np.ascontiguousarray(blocked.ravel())
        if compiled:
            from soadwa_cli.global_planning import navfn_kernel

            ok, xs, ys = navfn_kernel.navfn_descent(pot, flat_blocked, w, h, end[0], end[1], start[0], start[1],
                                                    max_cycles)
        else:
            ok, xs, ys = descent_reference(pot, flat_blocked, w, h, end[0], end[1], start[0], start[1], max_cycles)
        if not ok or len(xs) < 2:
            return failed(int(expanded))
        cells = np.column_stack([xs[::-1], ys[::-1]])  # start -> goal
        path = cells * grid.resolution + np.asarray(grid.origin)
        return NavFnResult("found", path, None, int(expanded), time.thread_time() - t0)

    def _reachable_end(self, pot: np.ndarray, grid: GridMap, goal) -> tuple[int, int] | None:
        """The goal cell if it has a potential, else the nearest one within ``tolerance`` that has
        (nav2's scan: rows from the bottom, columns from the left, the first of the nearest), if it
        lies within one cell of the goal; else None."""
        gx, gy = goal
        if pot[gy, gx] < math.inf:
            return goal
        reach = int(math.floor(self.tolerance / grid.resolution + 1e-9))
        best, best_d2 = None, math.inf
        for j in range(-reach, reach + 1):
            for i in range(-reach, reach + 1):
                x, y = gx + i, gy + j
                if 0 <= x < grid.width and 0 <= y < grid.height and pot[y, x] < math.inf and i * i + j * j < best_d2:
                    best, best_d2 = (x, y), i * i + j * j
        if best is None or best_d2 > 1:
            return None
        return best


def warm_up() -> None:
    """Compile (or load) the NavFn kernels for the argument types real plans pass: both potentials,
    with and without use_astar, on a small map (for soadwa_cli.warmup)."""
    from types import SimpleNamespace

    occ = np.zeros((12, 12), bool)
    occ[3:9, 6] = True
    grid = GridMap(occ, 0.1)
    robot = SimpleNamespace(radius_m=0.1)
    for potential in POTENTIALS:
        for use_astar in (False, True):
            NavFnPlanner(potential=potential, use_astar=use_astar)._plan(grid, (1, 1), (10, 10), robot, True)
