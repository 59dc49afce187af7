"""The straight runs of a grid path, which path pruning (:mod:`pruning`) always joins.

A node turns unless the step into it and the step out of it point the same way
(:func:`turning_points`, pass 1 of ``turning_reconnect``); the nodes between two consecutive
turning points are one straight run (:func:`straight_runs`). Nodes of one run, consecutive nodes
included, are always joined: the segment between them is the path itself, which the planner has
already accepted. Key points inside one straight run between their neighbours are dropped
(:func:`merge_runs`: the polyline is the same).
"""

from __future__ import annotations

import numpy as np


def turning_points(pts: np.ndarray) -> np.ndarray:
    """Indices of the start, the goal and the nodes where the polyline's direction changes
    (pass 1 of ``turning_reconnect``). A node turns unless the step into it and the step out of
    it point the same way (cross product 0 and dot product > 0, to 1e-9 of |a| |b|); a repeated
    node (a zero step) counts as a turn, so nothing is dropped on a step of unknown direction."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(pts) <= 2:
        return np.arange(len(pts))
    a = pts[1:-1] - pts[:-2]
    b = pts[2:] - pts[1:-1]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    scale = np.hypot(a[:, 0], a[:, 1]) * np.hypot(b[:, 0], b[:, 1])
    straight = (np.abs(cross) <= 1e-9 * scale) & (dot > 1e-9 * scale)
    return np.r_[0, 1 + np.nonzero(~straight)[0], len(pts) - 1]


def straight_runs(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every node k: the turning point that starts its straight run (the largest turning
    index < k; 0 for k = 0) and the one that ends it (the smallest turning index > k; n - 1 for
    the goal). Nodes i < j are on one run iff i >= run_start[j], iff j <= run_end[i]."""
    n = len(pts)
    turns = turning_points(pts)
    k = np.arange(n)
    run_start = turns[np.maximum(np.searchsorted(turns, k, side="left") - 1, 0)]
    run_end = turns[np.minimum(np.searchsorted(turns, k, side="right"), len(turns) - 1)]
    return run_start.astype(np.int64), run_end.astype(np.int64)


def merge_runs(keep, run_start: np.ndarray) -> np.ndarray:
    """Drop key points that lie inside one straight run of the path between their neighbours
    (the polyline is the same). The dynamic programme of ``shortest`` otherwise keeps some: the
    cost of going on along a run through an intermediate node differs from the direct one by
    rounding only, and the last bit decides. Nothing changes for the other methods."""
    keep = np.asarray(keep, dtype=np.int64)
    out = [int(keep[0])]
    for s in range(1, len(keep) - 1):
        if run_start[keep[s + 1]] > out[-1]:  # the next key point is not on the run of the last one kept
            out.append(int(keep[s]))
    if len(keep) > 1:
        out.append(int(keep[-1]))
    return np.array(out, dtype=np.int64)
