"""Grid A* (the article's "traditional A*", SPEC 3.1).

    f(n) = g(n) + h(n),   h(n) = || n - goal ||   with (dx, dy) = n - goal and one of the heuristics:

    euclidean  sqrt(dx^2 + dy^2)                          the article's; admissible on both connectivities
    manhattan  |dx| + |dy|                                4-connected moves only (the exact distance on an open grid)
    octile     max(|dx|, |dy|) + (sqrt 2 - 1) min(|dx|, |dy|)   8-connected moves only (likewise)

Each is the length of the shortest move sequence on an empty grid for its connectivity
(euclidean: a lower bound of both), so it is admissible and consistent there; the tight ones
(manhattan, octile) expand far fewer cells and find a path of the same, optimal cost (ties may
resolve to another equally short path). A tight heuristic with the other connectivity is refused
(ValueError): manhattan overestimates a diagonal move (2 for sqrt 2), and octile on 4-connected
moves is only a weaker bound than manhattan, so it is never what was meant.

4-connected moves cost 1 cell; 8-connected diagonal moves cost sqrt(2) and are allowed only when
both orthogonal neighbours are free (no cutting of an obstacle corner).

With a cost grid (uint8 ``costs[y, x]``, nav2's inflation cost: :mod:`soadwa_cli.grids.inflation`)
and ``cost_weight`` w > 0, a move into a cell of cost c costs

    base * (1 + w * c / 252)        (nav2 Smac 2D, ``Node2D::getTraversalCost``: 1 + cost_travel_multiplier * cost / 252, times sqrt 2 on a diagonal)

computed as ``base * s[c]`` with ``s[c] = 1.0 + (w * c) / 252.0`` (:func:`step_scales`, the one
table both implementations use, so their costs are the same floats). Every step then costs at
least its length, so each heuristic stays admissible and consistent. Without costs (or
w = 0) nothing is multiplied: the search is the plain one. Ties in f are broken by
smaller h, then by the smaller flat cell index, so the same map always gives the same path.
The open list is a binary heap with lazy deletion; g-values, parents and the closed set live in
flat Python lists indexed by ``y * width + x``. The heuristic is computed from the exact integer
offsets: ``sqrt(dx*dx + dy*dy)`` (correctly rounded: the same value as ``math.hypot``),
``float(|dx| + |dy|)``, or ``float(M) + OCTILE * float(m)`` with ``OCTILE = sqrt(2.0) - 1.0``; the
compiled kernel computes the same floats.

:func:`astar_python` is that reference. :func:`astar_compiled` runs the same search in a numba
kernel (:mod:`soadwa_cli.global_planning.astar_kernel`) and returns the same
result: the same path, cost and expansion count (tested on hundreds of random grids).
:func:`astar` runs the kernel, and the reference under ``SOADWA_REFERENCE=1`` (see
:mod:`soadwa_cli.accel`).
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from enum import Enum

import numpy as np

from soadwa_cli.accel import use_compiled
from soadwa_cli.grids.grid import Cell, GridMap


class PlanStatus(str, Enum):
    FOUND = "found"
    NO_PATH = "no_path"
    START_BLOCKED = "start_blocked"
    GOAL_BLOCKED = "goal_blocked"
    OUT_OF_MAP = "out_of_map"


@dataclass(frozen=True)
class AStarResult:
    status: PlanStatus
    cells: tuple[Cell, ...]  # start..goal inclusive; empty unless FOUND
    cost: float  # in cells (multiply by resolution for metres); inf unless FOUND
    expanded: int
    time_s: float  # CPU time of this thread (time.thread_time)

    @property
    def found(self) -> bool:
        return self.status is PlanStatus.FOUND


_SQRT2 = math.sqrt(2.0)
OCTILE = _SQRT2 - 1.0  # the octile heuristic's weight of the shorter offset
HEURISTICS = ("euclidean", "manhattan", "octile")
HEURISTIC_CONNECTIVITY = {"manhattan": 4, "octile": 8}  # the tight heuristics and their connectivity


def heuristic_mismatch(heuristic: str, connectivity: int) -> str | None:
    """Why `heuristic` cannot run with `connectivity` (one line), or None when it can."""
    if heuristic not in HEURISTICS:
        return f"unknown heuristic {heuristic!r}; choose from {', '.join(HEURISTICS)}"
    need = HEURISTIC_CONNECTIVITY.get(heuristic)
    if need is not None and connectivity != need:
        return (f"heuristic {heuristic!r} is for {need}-connected moves, got connectivity {connectivity} "
                f"(use {'octile' if need == 4 else 'manhattan'} or euclidean)")
    return None


def heuristic_value(heuristic: str, dx: int, dy: int) -> float:
    """h of the integer offset (dx, dy) to the goal: sqrt(dx^2 + dy^2), |dx| + |dy|, or
    max + (sqrt 2 - 1) min of |dx|, |dy| (module docstring; the floats both implementations compute)."""
    if heuristic == "euclidean":
        return math.sqrt(dx * dx + dy * dy)
    ax, ay = abs(dx), abs(dy)
    if heuristic == "manhattan":
        return float(ax + ay)
    return float(max(ax, ay)) + OCTILE * float(min(ax, ay))


def step_scales(cost_weight: float) -> np.ndarray:
    """s[c] = 1 + w c / 252 for c = 0..255 (float64; nav2 Smac 2D's traversal cost factor), computed as
    ``1.0 + (w * c) / 252.0``."""
    w = float(cost_weight)
    return np.array([1.0 + (w * c) / 252.0 for c in range(256)])


def _weighted(costs, cost_weight: float) -> bool:
    return costs is not None and cost_weight > 0


def astar(grid: GridMap, start: Cell, goal: Cell, connectivity: int = 4,
          blocked: np.ndarray | None = None, prefer_straight: bool = False,
          costs: np.ndarray | None = None, cost_weight: float = 0.0, heuristic: str = "euclidean") -> AStarResult:
    """Shortest grid path from `start` to `goal` (see :func:`astar_python`).

    The compiled kernel runs unless ``SOADWA_REFERENCE=1``; it gives the same result as the
    reference, only faster.
    """
    if use_compiled(grid.width * grid.height) and max(grid.width, grid.height) < 32768:
        return astar_compiled(grid, start, goal, connectivity, blocked, prefer_straight, costs, cost_weight, heuristic)
    return astar_python(grid, start, goal, connectivity, blocked, prefer_straight, costs, cost_weight, heuristic)


def _checked_start(grid: GridMap, start: Cell, goal: Cell, connectivity: int, blocked, t0: float,
                   heuristic: str = "euclidean"):
    """The occupancy to plan on, or the result of a search that cannot start."""
    if connectivity not in (4, 8):
        raise ValueError("connectivity must be 4 or 8")
    why = heuristic_mismatch(heuristic, connectivity)
    if why is not None:
        raise ValueError(why)
    occ_arr = grid.occupancy if blocked is None else np.asarray(blocked, dtype=bool)
    for cell in (start, goal):
        if not grid.in_bounds(cell):
            return occ_arr, _result(PlanStatus.OUT_OF_MAP, t0)
    if occ_arr[start[1], start[0]]:
        return occ_arr, _result(PlanStatus.START_BLOCKED, t0)
    if occ_arr[goal[1], goal[0]]:
        return occ_arr, _result(PlanStatus.GOAL_BLOCKED, t0)
    return occ_arr, None


def _result(status: PlanStatus, t0: float, cells=(), cost=math.inf, expanded=0) -> AStarResult:
    return AStarResult(status, tuple(cells), cost, expanded, time.thread_time() - t0)


def astar_compiled(grid: GridMap, start: Cell, goal: Cell, connectivity: int = 4,
                   blocked: np.ndarray | None = None, prefer_straight: bool = False,
                   costs: np.ndarray | None = None, cost_weight: float = 0.0,
                   heuristic: str = "euclidean") -> AStarResult:
    """:func:`astar_python` in a numba kernel (raises ImportError without numba)."""
    t0 = time.thread_time()
    occ_arr, early = _checked_start(grid, start, goal, connectivity, blocked, t0, heuristic)
    if early is not None:
        return early
    width, height = grid.width, grid.height
    if max(width, height) >= 32768 or width * height >= 2 ** 31:
        raise ValueError("the compiled A* takes maps below 32768 cells a side and 2^31 cells")
    n = (width + 2) * (height + 2)  # the kernel frames the grid with blocked cells
    weighted = _weighted(costs, cost_weight)
    g = np.full(n, np.inf) if connectivity == 8 or weighted else np.full(n, 2 ** 31 - 1, np.int32)
    if weighted:
        cost_arr = np.ascontiguousarray(costs, dtype=np.uint8).ravel()
        if cost_arr.shape[0] != width * height:
            raise ValueError("costs must have the shape of the occupancy")
        scales = step_scales(cost_weight)
    else:
        cost_arr, scales = np.zeros(0, np.uint8), np.zeros(0)
    from soadwa_cli.global_planning.astar_kernel import astar_grid

    found, cost, flat, expanded = astar_grid(
        np.ascontiguousarray(occ_arr, dtype=np.bool_).ravel(), g, width, height,
        start[1] * width + start[0], goal[1] * width + goal[0], connectivity == 8, bool(prefer_straight),
        cost_arr, scales, HEURISTICS.index(heuristic))
    if not found:
        return _result(PlanStatus.NO_PATH, t0, expanded=int(expanded))
    ys, xs = np.divmod(flat, width)
    return _result(PlanStatus.FOUND, t0, zip(xs.tolist(), ys.tolist()), float(cost), int(expanded))


def astar_python(grid: GridMap, start: Cell, goal: Cell, connectivity: int = 4,
                 blocked: np.ndarray | None = None, prefer_straight: bool = False,
                 costs: np.ndarray | None = None, cost_weight: float = 0.0,
                 heuristic: str = "euclidean") -> AStarResult:
    """Shortest grid path from `start` to `goal`: the pure-Python reference.

    `blocked` overrides the occupancy (for example the grid inflated by the robot radius).
    With `prefer_straight`, every cell also carries the number of turns of its best path so far;
    a cell reached again at the same cost but with fewer turns takes the new parent. This prefers
    the straighter of equally short paths (greedily, cell by cell: it is not a full minimum-turn
    search over headings). The cost is optimal either way.

    `costs` (uint8 [y, x]) with `cost_weight` > 0 weighs the steps; `heuristic` is euclidean,
    manhattan (4-connected) or octile (8-connected) (module docstring).
    """
    t0 = time.thread_time()
    occ_arr, early = _checked_start(grid, start, goal, connectivity, blocked, t0, heuristic)
    if early is not None:
        return early
    width, height = grid.width, grid.height

    def done(status: PlanStatus, cells=(), cost=math.inf, expanded=0) -> AStarResult:
        return _result(status, t0, cells, cost, expanded)

    occ = occ_arr.ravel().tolist()
    weighted = _weighted(costs, cost_weight)
    if weighted:
        cost_list = np.asarray(costs, dtype=np.uint8).ravel().tolist()
        if len(cost_list) != width * height:
            raise ValueError("costs must have the shape of the occupancy")
        scale = step_scales(cost_weight).tolist()
    n = width * height
    s = start[1] * width + start[0]
    t = goal[1] * width + goal[0]
    gx, gy = goal
    g = [math.inf] * n
    parent = [-1] * n
    turns = [0] * n  # turns along the current best path (used by prefer_straight)
    closed = [False] * n
    g[s] = 0.0
    h0 = heuristic_value(heuristic, start[0] - gx, start[1] - gy)
    heap = [(h0, h0, s)]
    moves = [(1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0)]
    if connectivity == 8:
        moves += [(1, 1, _SQRT2), (-1, 1, _SQRT2), (1, -1, _SQRT2), (-1, -1, _SQRT2)]
    expanded = 0
    sqrt = math.sqrt
    kind = HEURISTICS.index(heuristic)
    octile = OCTILE
    push, pop = heapq.heappush, heapq.heappop
    while heap:
        _, _, cur = pop(heap)
        if closed[cur]:
            continue
        closed[cur] = True
        expanded += 1
        if cur == t:
            break
        cy, cx = divmod(cur, width)
        gc = g[cur]
        pc = parent[cur]
        for dx, dy, step_cost in moves:
            nx, ny = cx + dx, cy + dy
            if not (0 <= nx < width and 0 <= ny < height):
                continue
            nb = ny * width + nx
            if occ[nb] or closed[nb] or (dx and dy and (occ[cy * width + nx] or occ[ny * width + cx])):
                continue  # blocked, done, or a diagonal that would cut an obstacle corner
            ng = gc + step_cost * scale[cost_list[nb]] if weighted else gc + step_cost
            nt = turns[cur] + (pc != -1 and pc != cur - (nb - cur))
            if ng < g[nb]:
                g[nb] = ng
                parent[nb] = cur
                turns[nb] = nt
                ex, ey = nx - gx, ny - gy
                if kind == 0:
                    h = sqrt(ex * ex + ey * ey)
                else:  # heuristic_value, inline
                    ax, ay = abs(ex), abs(ey)
                    if kind == 1:
                        h = float(ax + ay)
                    elif ax > ay:
                        h = float(ax) + octile * float(ay)
                    else:
                        h = float(ay) + octile * float(ax)
                push(heap, (ng + h, h, nb))
            elif prefer_straight and nt < turns[nb] and abs(ng - g[nb]) < 1e-9:
                parent[nb] = cur  # same cost, fewer turns
                turns[nb] = nt
    if not closed[t]:
        return done(PlanStatus.NO_PATH, expanded=expanded)
    path = []
    cur = t
    while cur != -1:
        path.append((cur % width, cur // width))
        cur = parent[cur]
    path.reverse()
    return done(PlanStatus.FOUND, path, g[t], expanded)
