"""How fast one MPPI control step is: the compiled step against the numpy reference, same run.

:func:`bench_rows` times :meth:`MPPIController.plan` (compiled) and
:meth:`MPPIController.plan_reference` step by step in turn along one closed loop each (the same
seed, so the same states: a warm control sequence, every critic of the default set at work, a
wall beside the way and a box after it, the path ahead): the median of `repeats` steps of each,
one thread. Rows:

* ``mppi_2000x56``: nav2's example configuration (nav2_params.yaml: batch_size 2000, 56 steps);
* ``mppi_1000x56``: nav2's source default (batch_size 1000);
* ``mppi_1000x56_pedestrians``: the same with three pedestrians in the costmap.

Each controller keeps its buffers between steps, as in an episode (a copy per call would time
cold memory instead).
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np

from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.mppi import MPPIController
from soadwa_cli.robot import RobotConfig


def _world() -> DistanceField:
    res, n = 0.1, 100  # 10 x 10 m, a wall beside the way and a box after it
    occ = np.zeros((n, n), bool)
    occ[28:34, 30:60] = True
    occ[45:60, 70:75] = True
    grid = GridMap(occ, res, (res / 2, res / 2))
    return DistanceField(grid, occ)


def _observation(field, pose, velocity, peds):
    peds = np.asarray(peds, float).reshape(-1, 3)
    goal = np.array([9.0, 4.0])
    return SimpleNamespace(dt=0.1, pose=np.asarray(pose, float), velocity=np.asarray(velocity, float),
                           robot=RobotConfig(), static_clearance=field, pedestrian_pos=peds[:, :2].copy(),
                           pedestrian_vel=np.zeros((len(peds), 2)), pedestrian_radius=peds[:, 2].copy(),
                           local_goal=goal, previous_waypoint=np.array([1.0, 4.0]), goal=goal,
                           global_path=_PATH)


_PATH = np.column_stack([np.linspace(1.0, 9.0, 161), np.full(161, 4.0)])


def _time_pair(batch: int, peds, repeats: int) -> tuple[float, float]:
    """Median seconds of :meth:`MPPIController.plan` and of :meth:`plan_reference`, each driving
    its own controller (the same seed: the same decisions, so the same states) through one closed
    loop, a step of each in turn; the first 10 steps (compiling, a cold start) are not counted."""
    field = _world()
    ctrls = (MPPIController(batch_size=batch, seed=0), MPPIController(batch_size=batch, seed=0))
    states = [[1.0, 4.0, 0.0, 0.0, 0.0], [1.0, 4.0, 0.0, 0.0, 0.0]]
    times: tuple[list, list] = ([], [])
    for step in range(10 + repeats):
        for which, (ctrl, st) in enumerate(zip(ctrls, states)):
            obs = _observation(field, st[:3], st[3:], peds)
            plan = ctrl.plan_reference if which == 0 else ctrl.plan
            t0 = time.perf_counter()
            v, w = plan(obs)
            if step >= 10:
                times[which].append(time.perf_counter() - t0)
            x, y, th = st[:3]
            st[:] = [x + v * 0.1 * math.cos(th), y + v * 0.1 * math.sin(th), th + w * 0.1, v, w]
    return float(np.median(times[0])), float(np.median(times[1]))


def bench_rows(repeats: int = 20) -> list[dict]:
    """Rows (name, reference_s, compiled_s, ratio, note) of one MPPI control step."""
    peds = ((5.0, 4.6, 0.3), (6.0, 3.3, 0.3), (7.5, 4.4, 0.25))
    rows = []
    for name, batch, people, note in (
            ("mppi_2000x56", 2000, (), "nav2_params.yaml's batch 2000 x 56 steps; issue 24 target <= 10 ms"),
            ("mppi_1000x56", 1000, (), "nav2's default batch 1000 x 56 steps"),
            ("mppi_1000x56_pedestrians", 1000, peds, "1000 x 56 with 3 pedestrians in the costmap")):
        ref, comp = _time_pair(batch, people, repeats)
        rows.append({"name": name, "reference_s": ref, "compiled_s": comp, "ratio": ref / comp, "note": note})
    return rows


if __name__ == "__main__":
    for row in bench_rows():
        print(f"{row['name']:28s} reference {row['reference_s'] * 1e3:8.2f} ms  "
              f"compiled {row['compiled_s'] * 1e3:7.3f} ms  x{row['ratio']:6.1f}  {row['note']}")
