"""Benchmark of the global pipeline after A*: pruning and smoothing, against plain A* on the same map.

``bench_global`` plans on seeded random maps and reports medians of CPU time
(``time.thread_time``) per stage, so the figures do not grow when the machine is busy with other
work (they still vary somewhat with contention). The ratio the targets use is

    (A* + pruning + smoothing) / A*   on the same map,

computed per map and then taken as the median. Peak memory is measured with ``tracemalloc``
around pruning and smoothing (numpy allocations included).

Maps:

* ``random``: n x n cells of 1 m, 20 % of them occupied uniformly at random (start and goal
  corners free, reachable for the robot), the article's kind of map at any size;
* ``blocks``: n x n cells of `resolution` (0.05 m), obstacles of 1 m x 1 m blocks on a 1 m
  lattice, 20 % of the blocks occupied: a fine grid with a path of several thousand cells.
"""

from __future__ import annotations

import statistics
import time
import tracemalloc
from dataclasses import dataclass, field

import numpy as np

from soadwa_cli.global_planning.astar import astar
from soadwa_cli.global_planning.bspline import smooth_path
from soadwa_cli.global_planning.pruning import prune_path
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.random_maps import random_map


def random_grid(n: int, seed: int, density: float = 0.2, radius: float = 0.3) -> GridMap:
    rng = np.random.default_rng([9, n, seed])
    return random_map(n, n, int(density * n * n), (0, 0), (n - 1, n - 1), rng, clearance=radius,
                      name=f"random_{n}")


def block_grid(n: int, seed: int, resolution: float = 0.05, density: float = 0.2) -> GridMap:
    block = max(1, int(round(1.0 / resolution)))
    coarse_n = -(-n // block)
    rng = np.random.default_rng([10, n, seed])
    coarse = rng.random((coarse_n, coarse_n)) < density
    coarse[:2, :2] = False
    coarse[-2:, -2:] = False
    occ = np.kron(coarse, np.ones((block, block), bool))[:n, :n]
    return GridMap(occ, resolution, name=f"blocks_{n}")


@dataclass
class BenchResult:
    kind: str
    n: int
    resolution: float
    radius: float
    seeds: list[int]
    cells: list[int] = field(default_factory=list)  # A* path length in cells
    times: dict[str, list[float]] = field(default_factory=dict)  # stage -> CPU seconds per seed
    peak_mb: dict[str, list[float]] = field(default_factory=dict)
    statuses: dict[str, list[str]] = field(default_factory=dict)

    def median(self, stage: str) -> float:
        return statistics.median(self.times[stage])

    def ratio(self, pruning: str, smoothing: str) -> float:
        """Median over maps of (A* + pruning + smoothing) / A*."""
        a = np.array(self.times["astar"])
        total = a + np.array(self.times[f"prune_{pruning}"]) + np.array(self.times[f"smooth_{smoothing}_{pruning}"])
        return float(np.median(total / a))

    def as_dict(self) -> dict:
        out = {"kind": self.kind, "n": self.n, "resolution": self.resolution, "radius": self.radius,
               "seeds": self.seeds, "path_cells_median": statistics.median(self.cells)}
        for stage, values in self.times.items():
            out[f"{stage}_ms_median"] = 1e3 * statistics.median(values)
            out[f"{stage}_ms_max"] = 1e3 * max(values)
        for stage, values in self.peak_mb.items():
            out[f"{stage}_peak_mb_max"] = max(values)
        for key, values in self.statuses.items():
            out[f"{key}_statuses"] = sorted(set(values))
        for p in ("two_pass", "shortest"):
            for s in ("bspline", "curvature"):
                if f"smooth_{s}_{p}" in self.times:
                    out[f"ratio_{s}_{p}"] = self.ratio(p, s)
        return out


def bench_global(kind: str = "random", n: int = 300, seeds: int = 3, radius: float = 0.3, margin: float = 0.05,
                 resolution: float = 0.05, smoothers: tuple[str, ...] = ("bspline", "curvature"),
                 prunings: tuple[str, ...] = ("two_pass", "shortest"), min_turning_radius: float = 0.5,
                 measure_memory: bool = True) -> BenchResult:
    """Time A*, each pruning and each smoother on `seeds` seeded maps of one kind and size."""
    out = BenchResult(kind, n, 1.0 if kind == "random" else resolution, radius, list(range(seeds)))
    for seed in range(seeds):
        grid = random_grid(n, seed, radius=radius) if kind == "random" else block_grid(n, seed, resolution)
        start, goal = _corners(grid, radius)
        t0 = time.thread_time()
        res = astar(grid, start, goal, 4, blocked=grid.inflated(radius), prefer_straight=True)
        out.times.setdefault("astar", []).append(time.thread_time() - t0)
        if not res.found:
            raise RuntimeError(f"no path on {grid.name} seed {seed}")
        pts = grid.cells_to_world(np.array(res.cells))
        out.cells.append(len(pts))
        for pruning in prunings:
            t0 = time.thread_time()
            keys = prune_path(grid, pts, radius + margin, pruning)
            out.times.setdefault(f"prune_{pruning}", []).append(time.thread_time() - t0)
            for smoothing in smoothers:
                t0 = time.thread_time()
                sm = _smooth(grid, keys, radius, smoothing, min_turning_radius)
                out.times.setdefault(f"smooth_{smoothing}_{pruning}", []).append(time.thread_time() - t0)
                out.statuses.setdefault(f"{smoothing}_{pruning}", []).append(sm.status.value)
            if measure_memory:  # a second pass: tracemalloc slows everything down, so it is not timed
                tracemalloc.start()
                keys = prune_path(grid, pts, radius + margin, pruning)
                for smoothing in smoothers:
                    _smooth(grid, keys, radius, smoothing, min_turning_radius)
                out.peak_mb.setdefault(f"prune_smooth_{pruning}", []).append(tracemalloc.get_traced_memory()[1] / 1e6)
                tracemalloc.stop()
    return out


def _smooth(grid, keys, radius, smoothing, min_turning_radius):
    from soadwa_cli.global_planning.curvature_smoothing import smooth_curvature

    if smoothing == "bspline":
        return smooth_path(grid, keys, radius)
    return smooth_curvature(grid, keys, radius, min_turning_radius)


def _corners(grid: GridMap, radius: float) -> tuple[tuple[int, int], tuple[int, int]]:
    """The free cells nearest to the two far corners on the grid inflated by the robot."""
    blocked = grid.inflated(radius)
    k = 0
    while blocked[k, k]:
        k += 1
    j = 0
    while blocked[grid.height - 1 - j, grid.width - 1 - j]:
        j += 1
    return (k, k), (grid.width - 1 - j, grid.height - 1 - j)
