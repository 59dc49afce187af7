"""Speed of one DWB control step: compiled (:meth:`DWBController.plan`) against the numpy reference
(:meth:`DWBController.plan_reference`), timed in the same run on one core (issue 24: at most
0.1 ms a step compiled).

The step: nav2's default sampling (20 x 20 twists, sim_time 1.7 s, granularities 0.05 m /
0.025 rad, the seven default critics) on a 20 x 20 m map of 0.1 m cells with three boxes, the
robot moving (0.2 m/s, 0.3 rad/s) 1 m from a box with three pedestrians near, a straight global
path of 0.1 m steps to a goal 10 m away. Each timing is the median of `repeats` calls (each the
best of three, after ten warm-up calls), on a controller that has already taken the path.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.dwb import DWBController
from soadwa_cli.robot import RobotConfig


def bench_observation() -> SimpleNamespace:
    """The benchmark's observation (duck-typed LocalObservation)."""
    occ = np.zeros((200, 200), bool)
    occ[40:60, 70:80] = True  # boxes of 0.1 m cells: (7-8, 4-6) m, ...
    occ[90:100, 120:140] = True
    occ[20:30, 150:160] = True
    grid = GridMap(occ, resolution=0.1)
    field = DistanceField(grid, occ)
    start, goal = np.array([5.5, 5.0]), np.array([15.5, 8.0])
    steps = int(np.ceil(np.hypot(*(goal - start)) / 0.1))
    path = start + (goal - start) * np.linspace(0.0, 1.0, steps + 1)[:, None]
    return SimpleNamespace(
        time_s=0.0, dt=0.1, pose=np.array([5.5, 5.0, 0.3]), velocity=np.array([0.2, 0.3]), robot=RobotConfig(),
        static_clearance=field, grid=grid, pedestrian_pos=np.array([[6.5, 5.6], [6.0, 4.2], [4.8, 5.9]]),
        pedestrian_vel=np.zeros((3, 2)), pedestrian_radius=np.full(3, 0.3), local_goal=goal,
        previous_waypoint=start, goal=goal, global_path=path)


def _median_s(fn, repeats: int) -> float:
    for _ in range(10):  # warm caches and branch predictors (the other implementation ran just before)
        fn()
    times = []
    for _ in range(repeats):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t0)
        times.append(best)
    return float(np.median(times))


def bench_rows(repeats: int = 20) -> list[dict]:
    """One row: ``dwb_step`` (name, reference_s, compiled_s, ratio, note)."""
    obs = bench_observation()
    compiled, reference = DWBController(), DWBController()
    compiled.plan(obs)  # compiles (or loads the cache) and takes the path
    reference.plan_reference(obs)
    ref_s = _median_s(lambda: reference.plan_reference(obs), repeats)
    comp_s = _median_s(lambda: compiled.plan(obs), repeats)
    note = ("one control step, nav2 defaults (20 x 20 twists, sim_time 1.7 s, 7 critics), 3 pedestrians"
            + ("" if compiled.reference_steps == 0 else "; the compiled step fell back to the reference"))
    return [{"name": "dwb_step", "reference_s": ref_s, "compiled_s": comp_s, "ratio": ref_s / comp_s,
             "note": note}]


if __name__ == "__main__":
    for row in bench_rows():
        print(f"{row['name']}: reference {row['reference_s'] * 1e3:.3f} ms, compiled {row['compiled_s'] * 1e3:.4f} ms, "
              f"x{row['ratio']:.0f} ({row['note']})")
