"""NavFn and Theta*, compiled against their references, in the same run, on a 200 x 200 map.

The map: :func:`soadwa_cli.global_planning.bench.block_grid` (200 x 200 cells of 5 cm, 1 m blocks
on a 1 m lattice, 20 % of them occupied), a robot of radius 0.22 m (nav2_params.yaml), from cell
(10, 10) to (189, 189) (half a metre from the border, which the inflated grid keeps the robot
away from). Each row: the median over repeats of one ``plan`` call (``time.perf_counter``; the
reference with at most 3 repeats, it takes up to seconds). Run it on one core.
"""

from __future__ import annotations

import statistics
import time
from types import SimpleNamespace

from soadwa_cli.global_planning.bench import block_grid
from soadwa_cli.global_planning.navfn import NavFnPlanner, navfn_costs
from soadwa_cli.global_planning.theta_star import ThetaStarPlanner

ROBOT = SimpleNamespace(radius_m=0.22)


def _median_time(fn, repeats: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def bench_rows(repeats: int = 20) -> list[dict]:
    """Rows (name, reference_s, compiled_s, ratio, note) for NavFn (Dijkstra, A*, navfn's quadratic wave) and Theta*."""
    grid = block_grid(200, 0)
    start, goal = (10, 10), (189, 189)
    rows = []
    setup_s, _ = _median_time(lambda: navfn_costs(grid, ROBOT.radius_m, 0.7, 3.0, True, start), repeats)
    for name, planner in (("navfn", NavFnPlanner()), ("navfn use_astar", NavFnPlanner(use_astar=True)),
                          ("navfn potential=quadratic", NavFnPlanner(potential="quadratic")),
                          ("theta_star", ThetaStarPlanner())):
        planner._plan(grid, start, goal, ROBOT, True)  # load / compile the kernels before timing
        compiled_s, res = _median_time(lambda: planner._plan(grid, start, goal, ROBOT, True), repeats)
        reference_s, ref = _median_time(lambda: planner._plan(grid, start, goal, ROBOT, False), max(1, min(repeats, 3)))
        same = res.status == ref.status and res.expanded == ref.expanded
        rows.append({"name": name, "reference_s": reference_s, "compiled_s": compiled_s,
                     "ratio": reference_s / compiled_s,
                     "note": f"200 x 200 cells of 5 cm, {res.status}, {res.expanded} expanded, "
                             f"{'same as' if same else 'DIFFERS from'} the reference; both include the costmap "
                             f"and inflated grid (numpy / scipy, {setup_s * 1e3:.1f} ms)"})
    return rows


if __name__ == "__main__":
    for row in bench_rows():
        print(f"{row['name']}: reference {row['reference_s'] * 1e3:.2f} ms, compiled {row['compiled_s'] * 1e3:.3f} ms, "
              f"ratio {row['ratio']:.1f} ({row['note']})")
