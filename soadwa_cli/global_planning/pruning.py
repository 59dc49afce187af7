"""Redundant-node removal for a grid path (SPEC 3.2).

Pass 1 (forward line of sight): from the last kept node, every later node that a straight,
robot-clear segment (clearance >= radius) reaches makes the nodes in between redundant; the
farthest such node is kept and becomes the next anchor. Start and goal are always kept.

Pass 2 (backward reconnection): walk back from the goal; from the current key point, connect
to the earliest key point that a free segment reaches, dropping the turning points in between.
This removes sharp turns that pass 1 keeps because it only looks forward.

Both passes only ever replace a sub-path by a straight segment between two of its points, so by
the triangle inequality pruning never lengthens the path.
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.grids.geometry import segments_clearance
from soadwa_cli.grids.grid import GridMap


PRUNING_METHODS = ("shortest", "two_pass")


def prune_path(grid: GridMap, points: np.ndarray, radius: float, method: str = "shortest") -> np.ndarray:
    """Key points (K, 2) of the polyline `points` (N, 2), in world metres.

    ``"two_pass"``: the forward and backward passes above. ``"shortest"`` (default): their fixed
    point, computed directly: the shortest subsequence of the path nodes whose consecutive nodes
    are joined by robot-clear segments (dynamic programming over line of sight,
    L(j) = min_{i < j, i sees j} L(i) + |p_i p_j|). It removes every node the two passes remove,
    and no further reconnection can shorten it.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) <= 2:
        return pts.copy()
    los = LineOfSight(grid, radius)
    if method == "two_pass":
        keep = _backward_pass(los, pts, _forward_pass(los, pts))
    elif method == "shortest":
        keep = _shortest_subsequence(los, pts)
    else:
        raise ValueError(f"unknown pruning method {method!r}; choose from {PRUNING_METHODS}")
    return pts[keep]


def _shortest_subsequence(los: LineOfSight, pts: np.ndarray) -> list[int]:
    n = len(pts)
    length = np.full(n, np.inf)
    length[0] = 0.0
    parent = np.zeros(n, dtype=int)
    for j in range(1, n):
        seen = los.visible(pts[j], pts[:j])
        seen[j - 1] = True
        i = np.nonzero(seen)[0]
        cost = length[i] + np.hypot(*(pts[i] - pts[j]).T)
        k = int(np.argmin(cost))  # ties: the earliest node, i.e. the longest shortcut
        length[j], parent[j] = cost[k], i[k]
    keep = [n - 1]
    while keep[-1] != 0:
        keep.append(int(parent[keep[-1]]))
    return keep[::-1]


class LineOfSight:
    """Which straight segments keep `radius` clear of every occupied square (exact answers).

    A distance field (a look-up, accurate to a few cm) settles most segments at once: a segment
    whose samples, at most s apart, all lie farther than radius + s/2 + the field's error from any
    obstacle is clear (clearance is 1-Lipschitz); one with a sample nearer than radius - error is
    blocked. Only the rest get the exact segment test.
    """

    def __init__(self, grid: GridMap, radius: float, subdivision: int = 10):
        from soadwa_cli.grids.distance_field import DistanceField

        self.grid = grid
        self.radius = radius
        self.field = DistanceField(grid, grid.occupancy, subdivision, cap=radius + 2 * grid.resolution)
        self.spacing = grid.resolution / 4
        self.margin = radius + self.spacing / 2 + 2 * self.field.h

    def visible(self, origin: np.ndarray, targets: np.ndarray) -> np.ndarray:
        targets = np.asarray(targets, dtype=float).reshape(-1, 2)
        d = targets - origin
        lengths = np.hypot(d[:, 0], d[:, 1])
        steps = max(1, int(np.ceil(lengths.max() / self.spacing))) if len(targets) else 1  # spacing <= s
        t = np.linspace(0.0, 1.0, steps + 1)
        xs = origin[0] + d[:, 0, None] * t[None, :]
        ys = origin[1] + d[:, 1, None] * t[None, :]
        lowest = self.field(xs, ys).min(axis=1)  # samples lie on the segments (t in [0, 1])
        out = lowest >= self.margin  # clear for sure
        # a sample closer than radius (allowing for the field's error) proves the segment blocked
        doubtful = np.nonzero(~out & (lowest + 2 * self.field.h >= self.radius))[0]
        if len(doubtful):
            starts = np.broadcast_to(origin, (len(doubtful), 2))
            out[doubtful] = segments_clearance(self.grid, starts, targets[doubtful],
                                               reach=self.radius + self.grid.resolution) >= self.radius
        return out


def _forward_pass(los: LineOfSight, pts: np.ndarray) -> list[int]:
    """From each kept node jump to the farthest later node it sees (the next node always counts)."""
    keep = [0]
    last = len(pts) - 1
    while keep[-1] < last:
        anchor = keep[-1]
        seen = los.visible(pts[anchor], pts[anchor + 1:])
        seen[0] = True  # consecutive path nodes are joined by the path itself
        keep.append(anchor + 1 + int(np.nonzero(seen)[0][-1]))
    return keep


def _backward_pass(los: LineOfSight, pts: np.ndarray, keep: list[int]) -> list[int]:
    """From the goal back: connect each key point to the earliest key point it sees."""
    out = [keep[-1]]
    j = len(keep) - 1
    while j > 0:
        seen = los.visible(pts[keep[j]], pts[keep[:j]])
        seen[j - 1] = True
        i = int(np.nonzero(seen)[0][0])
        out.append(keep[i])
        j = i
    return out[::-1]
