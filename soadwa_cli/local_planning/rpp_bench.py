"""Regulated Pure Pursuit's step, compiled against its reference, in the same run (issue 24: at
most 20 us a step compiled).

The observations of one closed loop (the reference driving a unicycle along a curved path through
a 10 m x 10 m map of 5 cm cells with scattered blocks, two standing pedestrians a metre beside
the path, dt 0.1 s, until the robot is within 0.1 m of the path's end) are recorded once; each repeat replays all of them through a fresh controller (the same
pruning states step after step), timing the whole replay with ``time.perf_counter``; a row gives
the median over repeats of the time per step. Run it on one core (``NUMBA_NUM_THREADS=1``).
"""

from __future__ import annotations

import math
import statistics
import time
from types import SimpleNamespace

import numpy as np

from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.rpp import RPPController
from soadwa_cli.robot import RobotConfig, RobotState, step


def _scene(seed: int = 24):
    rng = np.random.default_rng([24, seed])
    occ = np.zeros((200, 200), bool)
    for _ in range(25):
        x, y = rng.integers(0, 190, size=2)
        occ[y:y + 8, x:x + 8] = True
    angles = np.linspace(-math.pi / 2, 0.0, 200)
    path = np.column_stack([1.0 + 8.0 * np.cos(angles), 9.0 + 8.0 * np.sin(angles)])  # (1, 1) -> (9, 9)
    cells = np.round(path / 0.05).astype(int)
    for cx, cy in cells:  # keep a corridor of 0.6 m about the path free
        occ[max(cy - 12, 0):cy + 13, max(cx - 12, 0):cx + 13] = False
    grid = GridMap(occ, 0.05)
    return DistanceField(grid, grid.occupancy), path


def _observations(steps: int = 400):
    field, path = _scene()
    robot = RobotConfig()
    peds = np.array([[5.5, 1.2, 0.3], [6.36, 4.5, 0.3]])  # about 1 m beside the path, one each side
    controller = RPPController(compiled=False)
    state = RobotState(1.0, 1.0, 0.0)
    out = []
    for _ in range(steps):
        obs = SimpleNamespace(dt=0.1, pose=np.array([state.x, state.y, state.theta]), velocity=np.array([state.v, state.omega]),
                              robot=robot, static_clearance=field, grid=field.grid, pedestrian_pos=peds[:, :2].copy(),
                              pedestrian_vel=np.zeros((2, 2)), pedestrian_radius=peds[:, 2].copy(),
                              local_goal=path[-1], previous_waypoint=path[0], goal=path[-1], global_path=path)
        out.append(obs)
        v, w = controller.plan_reference(obs)
        state = step(state, v, w, 0.1)
        if math.hypot(state.x - path[-1, 0], state.y - path[-1, 1]) < 0.1:
            break
    return out


def _per_step(observations, compiled: bool, repeats: int) -> tuple[float, int]:
    times = []
    fallbacks = 0
    for _ in range(repeats):
        controller = RPPController(compiled=compiled)
        plan = controller.plan if compiled else controller.plan_reference
        t0 = time.perf_counter()
        for obs in observations:
            plan(obs)
        times.append((time.perf_counter() - t0) / len(observations))
        fallbacks = controller.reference_steps
    return statistics.median(times), fallbacks


def _modes(observations) -> str:
    controller = RPPController(compiled=True)
    counts = [0, 0, 0]
    for obs in observations:
        controller.plan(obs)
        counts[controller.last_mode] += 1
    return f"{counts[0]} tracking, {counts[1]} rotating, {counts[2]} stopped"


def bench_rows(repeats: int = 20) -> list[dict]:
    """One row: RPP's step, reference and compiled, seconds a step (medians over `repeats` replays)."""
    observations = _observations()
    RPPController(compiled=True).plan(observations[0])  # load / compile the kernel before timing
    compiled_s, fallbacks = _per_step(observations, True, repeats)
    reference_s, _ = _per_step(observations, False, max(1, min(repeats, 5)))
    return [{"name": "rpp step", "reference_s": reference_s, "compiled_s": compiled_s,
             "ratio": reference_s / compiled_s,
             "note": f"{len(observations)} steps of one closed loop ({_modes(observations)}), 2 pedestrians, 200 x 200 cells of 5 cm; "
                     f"{fallbacks} steps fell back to the reference; target <= 20 us compiled"}]


if __name__ == "__main__":
    for row in bench_rows():
        print(f"{row['name']}: reference {row['reference_s'] * 1e6:.1f} us, compiled {row['compiled_s'] * 1e6:.1f} us, "
              f"ratio {row['ratio']:.1f} ({row['note']})")
