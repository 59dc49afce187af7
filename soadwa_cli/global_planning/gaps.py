"""The narrowest place a global path passes, for the warning of ``soadwa plan``.

A gap is a place where the way is narrow across the path: its width is measured along the normal
to the path, each way, up to the last step before the first occupied square or the map's edge,
in steps of a twentieth of a cell (so the width is at most a tenth of a cell short, never more:
the advice errs small). A path that merely keeps near one wall of a wide space passes no gap.
A gap counts when a robot of radius r would keep less than the margin to both sides even in its
middle (width < 2 (r + margin)); a robot of radius ``width / 2 - margin`` would keep the margin.
The path's clearance there is the exact distance to the nearest occupied square or the map's edge
(:func:`soadwa_cli.grids.geometry.point_clearance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from soadwa_cli.grids.geometry import point_clearance
from soadwa_cli.grids.grid import GridMap

GAP_MARGIN_M = 0.05  # a gap passed with less to spare than this is warned about


@dataclass(frozen=True)
class NarrowGap:
    """Where a path keeps least clearance, and how wide the way is there."""

    point: tuple[float, float]  # metres, in the map's frame
    clearance_m: float  # from the path to the nearest occupied square or the map's edge
    width_m: float  # across the path, wall to wall: at most a tenth of a cell short, never more

    def radius_passing(self, margin: float = GAP_MARGIN_M) -> float:
        """The largest robot radius that passes the gap's middle with `margin` to both sides."""
        return max(self.width_m / 2 - margin, 0.0)

    def radius_advice(self, margin: float = GAP_MARGIN_M) -> float:
        """The radius to advise: :meth:`radius_passing` rounded down to the centimetre below it, so
        that the advised robot keeps more than `margin` (a local planner that keeps exactly `margin`
        may still refuse a robot of exactly :meth:`radius_passing`)."""
        return max(math.floor(self.radius_passing(margin) * 100 - 1e-6) / 100, 0.0)


def _free_run(grid: GridMap, p: np.ndarray, direction: np.ndarray, reach: float) -> float:
    """How far from `p` along `direction` (a unit vector) the way is free, to the last step (of a
    twentieth of a cell) before the first occupied square or the map's edge, up to `reach`: at most
    a step short of the true distance, never beyond it."""
    step = grid.resolution / 20
    s = np.arange(0.0, reach + step, step)
    q = p[None, :] + s[:, None] * direction[None, :]
    cells = np.floor((q - np.asarray(grid.origin)) / grid.resolution + 0.5).astype(np.int64)
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < grid.width) & (cells[:, 1] >= 0) & (cells[:, 1] < grid.height)
    hit = ~inside
    hit[inside] = grid.occupancy[cells[inside, 1], cells[inside, 0]]
    first = np.flatnonzero(hit)
    return float(s[first[0] - 1]) if len(first) and first[0] else (0.0 if len(first) else reach)


def narrowest_gap(grid: GridMap, path: np.ndarray, radius: float, margin: float = GAP_MARGIN_M,
                  samples: int = 400) -> NarrowGap | None:
    """The narrowest gap `path` ((N, 2) metres) passes that a robot of `radius` would pass with
    less than `margin` to spare on both sides even in its middle (width < 2 (radius + margin)),
    else None. Only points nearer than radius + margin to an obstacle can lie in such a gap; at
    most `samples` of them, evenly spread, are measured across."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(path) < 2:
        return None
    limit = radius + margin
    clear = point_clearance(grid, path, reach=limit + grid.resolution)
    near = np.flatnonzero(clear < limit)
    if not len(near):
        return None
    near = near[np.unique(np.linspace(0, len(near) - 1, min(samples, len(near))).round().astype(np.int64))]
    best = None
    for i in near:
        a, b = path[max(i - 1, 0)], path[min(i + 1, len(path) - 1)]
        tangent = b - a
        length = float(np.hypot(*tangent))
        if length == 0.0:
            continue
        normal = np.array([-tangent[1], tangent[0]]) / length
        reach = 2 * limit + grid.resolution  # enough to tell a gap narrower than 2 limit
        width = _free_run(grid, path[i], normal, reach) + _free_run(grid, path[i], -normal, reach)
        if width < 2 * limit and (best is None or width < best.width_m):
            best = NarrowGap((float(path[i, 0]), float(path[i, 1])), float(clear[i]), width)
    return best


def closed_by_margin(radius: float, margin: float) -> str:
    """Why a plan that keeps `margin` beyond the robot's `radius` found no way when one exists for
    the radius alone, and what to change (the plan's note and the episode's failure_reason)."""
    return (f"every way to the goal passes a gap narrower than {2 * (radius + margin):.2f} m, which a {radius:g} m "
            f"robot passes with less than the local planner's {margin:g} m to both sides; a smaller --robot-radius, "
            "or global_planner.plan_margin_m: 0 to try it anyway")
