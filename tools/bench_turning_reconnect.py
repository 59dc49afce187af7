"""Time turning_reconnect pruning: numpy reference against its kernel, and against compiled two_pass.

Run: ``PYTHONPATH=. python tools/bench_turning_reconnect.py [--staircase]``. In one process, on
the benchmark maps of :mod:`soadwa_cli.global_planning.bench` (random 1 m maps of 300 and 1000
cells a side, 20 % occupied; 1000 x 1000 maps of 0.05 m cells with 1 m blocks), it plans 4-connected
A* from corner to corner (``prefer_straight`` unless ``--staircase``: staircases have many more
turning points), prunes with radius 0.35 m, and prints thread-CPU medians (reference once,
kernels five times after a warm-up call), the ratios, and whether the key points are equal.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from soadwa_cli.global_planning import pruning
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.global_planning.bench import _corners, block_grid, random_grid


def _cpu(f, reps: int) -> float:
    out = []
    for _ in range(reps):
        t0 = time.thread_time()
        f()
        out.append(time.thread_time() - t0)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--staircase", action="store_true", help="A* without prefer_straight")
    args = ap.parse_args()
    r = 0.35
    for kind, n in (("random", 300), ("random", 1000), ("blocks", 1000)):
        for seed in range(2):
            grid = random_grid(n, seed) if kind == "random" else block_grid(n, seed)
            s, g = _corners(grid, 0.3)
            res = astar(grid, s, g, 4, blocked=grid.inflated(0.3), prefer_straight=not args.staircase)
            pts = grid.cells_to_world(np.array(res.cells))
            fast = pruning.prune_path(grid, pts, r, "turning_reconnect")  # warm-up (loads the kernels)
            pruning.prune_path(grid, pts, r, "two_pass")
            ref = _cpu(lambda: pruning.prune_path_python(grid, pts, r, "turning_reconnect"), 1)
            tr = _cpu(lambda: pruning.prune_path(grid, pts, r, "turning_reconnect"), 5)
            tp = _cpu(lambda: pruning.prune_path(grid, pts, r, "two_pass"), 5)
            same = np.array_equal(fast, pruning.prune_path_python(grid, pts, r, "turning_reconnect"))
            print(f"{kind} {n} seed {seed}: {len(pts)} nodes, {len(pruning.turning_points(pts))} turning points; "
                  f"reference {ref * 1e3:.1f} ms, kernel {tr * 1e3:.2f} ms ({ref / tr:.0f}x); "
                  f"two_pass kernel {tp * 1e3:.2f} ms (turning_reconnect / two_pass {tr / tp:.2f}); equal: {same}",
                  flush=True)


if __name__ == "__main__":
    main()
