"""Seeded random maps with an exact obstacle count, drawn again until the goal is reachable."""

from __future__ import annotations

import numpy as np

from soadwa_cli.errors import InputError
from soadwa_cli.grids.grid import Cell, GridMap, reachable


def random_map(width: int, height: int, obstacles: int, start: Cell, goal: Cell,
               rng: np.random.Generator, clearance: float = 0.0, resolution: float = 1.0,
               max_tries: int = 1000, name: str = "random") -> GridMap:
    """A map with exactly `obstacles` occupied cells, start and goal free, goal reachable.

    Obstacle cells are drawn uniformly without replacement from the cells other than start and
    goal; the map is drawn again until a 4-connected path exists on the grid inflated by
    `clearance` (the robot radius). Raises InputError when `max_tries` draws all fail.
    """
    n = width * height
    if not 0 <= obstacles <= n - 2:
        raise InputError(f"cannot place {obstacles} obstacles on a {width} x {height} map with start and goal free")
    blank = GridMap(np.zeros((height, width), bool), resolution)
    for cell, label in ((start, "start"), (goal, "goal")):
        if not blank.in_bounds(cell):
            raise InputError(f"{label} cell {cell} is outside the {width} x {height} map")
    keep_free = {start[1] * width + start[0], goal[1] * width + goal[0]}
    candidates = np.array([i for i in range(n) if i not in keep_free], dtype=np.intp)
    for _ in range(max_tries):
        occ = np.zeros(n, dtype=bool)
        occ[rng.choice(candidates, size=obstacles, replace=False)] = True
        grid = GridMap(occ.reshape(height, width), resolution, name=name)
        if reachable(grid, start, goal, clearance):
            return grid
    raise InputError(f"no reachable random map after {max_tries} draws "
                     f"({obstacles} obstacles on {width} x {height}, clearance {clearance} m)")


