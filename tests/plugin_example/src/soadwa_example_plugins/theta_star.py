"""Theta*: any-angle A* on the grid inflated by the robot radius (Nash et al., AAAI 2007).

A node's parent may be any earlier node it can see, so the path runs straight between the
corners it needs instead of along the grid. Line of sight: every cell that the segment between
two cell centres passes through (its supercover) must be free.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from soadwa_cli.experiments.plugins import GlobalPlanResult

MOVES = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]


class ThetaStar:
    def __init__(self, inflate: bool = True):
        self.inflate = inflate

    def plan(self, grid, start, goal, robot) -> GlobalPlanResult:
        blocked = grid.inflated(robot.radius_m) if self.inflate else grid.occupancy
        if blocked[start[1], start[0]] or blocked[goal[1], goal[0]]:
            return GlobalPlanResult("endpoint_blocked")
        h, w = blocked.shape
        g = {start: 0.0}
        parent = {start: start}
        heap = [(_dist(start, goal), 0, start)]
        closed, expanded, tie = set(), 0, 0
        while heap:
            _, _, s = heapq.heappop(heap)
            if s in closed:
                continue
            if s == goal:
                cells = [s]
                while cells[-1] != start:
                    cells.append(parent[cells[-1]])
                path = grid.cells_to_world(np.array(cells[::-1]))
                return GlobalPlanResult("found", path, path, expanded)
            closed.add(s)
            expanded += 1
            for dx, dy in MOVES:
                n = (s[0] + dx, s[1] + dy)
                if not (0 <= n[0] < w and 0 <= n[1] < h) or blocked[n[1], n[0]] or n in closed:
                    continue
                if dx and dy and (blocked[s[1], n[0]] or blocked[n[1], s[0]]):
                    continue  # no corner cutting
                p = parent[s]
                if line_of_sight(blocked, p, n):
                    cand, par = g[p] + _dist(p, n), p
                else:
                    cand, par = g[s] + _dist(s, n), s
                if cand < g.get(n, math.inf):
                    g[n], parent[n] = cand, par
                    tie += 1
                    heapq.heappush(heap, (cand + _dist(n, goal), tie, n))
        return GlobalPlanResult("no_path", expanded=expanded)


def _dist(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def line_of_sight(blocked, a, b) -> bool:
    """No blocked cell among those the segment between the centres of cells a and b passes
    through (an exact grid traversal; where it crosses a corner, both side cells count)."""
    (x, y), (x1, y1) = a, b
    nx, ny = abs(x1 - x), abs(y1 - y)
    sx, sy = (1 if x1 > x else -1), (1 if y1 > y else -1)
    ix = iy = 0
    while ix < nx or iy < ny:
        d = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx  # which cell border the segment meets first
        if d == 0:  # through a corner
            if blocked[y, x + sx] or blocked[y + sy, x]:
                return False
            x, y, ix, iy = x + sx, y + sy, ix + 1, iy + 1
        elif d < 0:
            x, ix = x + sx, ix + 1
        else:
            y, iy = y + sy, iy + 1
        if blocked[y, x]:
            return False
    return True
