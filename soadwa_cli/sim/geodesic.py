"""The geodesic distance to the goal on a grid map, by which an episode's progress is judged
(:mod:`soadwa_cli.sim.episode`: "stuck" means it has not dropped by ``stuck_progress_m`` within
``stuck_time_s``).

Shortest 8-connected paths, diagonal steps of sqrt(2) cells allowed only when both orthogonal
neighbours are free (no corner cutting): :func:`geodesic_to_goal` by the grid Dijkstra kernel
(:mod:`soadwa_cli.sim.geodesic_kernel`), :func:`geodesic_to_goal_scipy` by scipy's Dijkstra on
the sparse grid graph (the reference): the same distances, bit for bit.
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.accel import use_compiled
from soadwa_cli.grids.grid import GridMap


def geodesic_to_goal(grid: GridMap, goal_cell: tuple[int, int]) -> np.ndarray:
    """Shortest 8-connected distance (m) from every cell to the goal on `grid` (inf if cut off).

    Diagonal steps cost sqrt(2) and need both orthogonal neighbours free (no corner cutting).
    A grid Dijkstra kernel (the reference under ``SOADWA_REFERENCE=1``) gives bit-identical distances without storing the graph (the sparse graph of the
    reference takes about 200 bytes a cell at its peak: 0.8 GB at 2000 x 2000).
    """
    h, w = grid.occupancy.shape
    if use_compiled(h * w):
        free = np.ascontiguousarray(~grid.occupancy).ravel()
        from soadwa_cli.sim.geodesic_kernel import grid_dijkstra

        dist = grid_dijkstra(free, w, h, goal_cell[1] * w + goal_cell[0])
        return dist.reshape(h, w) * grid.resolution
    return geodesic_to_goal_scipy(grid, goal_cell)


def geodesic_to_goal_scipy(grid: GridMap, goal_cell: tuple[int, int]) -> np.ndarray:
    """:func:`geodesic_to_goal` by scipy's Dijkstra on the sparse grid graph (the reference)."""
    free = ~grid.occupancy
    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        x0, x1 = max(0, -dx), w - max(0, dx)
        a = (slice(0, h - dy), slice(x0, x1))
        b = (slice(dy, h), slice(x0 + dx, x1 + dx))
        ok = free[a] & free[b]
        if dy and dx:
            ok &= free[(slice(dy, h), slice(x0, x1))] & free[(slice(0, h - dy), slice(x0 + dx, x1 + dx))]
        rows.append(idx[a][ok])
        cols.append(idx[b][ok])
        vals.append(np.full(int(ok.sum()), np.hypot(dx, dy)))
    from scipy.sparse import csr_matrix  # here: the reference path only, and slow to import
    from scipy.sparse.csgraph import dijkstra

    graph = csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w))
    dist = dijkstra(graph, directed=False, indices=goal_cell[1] * w + goal_cell[0])
    return dist.reshape(h, w) * grid.resolution
