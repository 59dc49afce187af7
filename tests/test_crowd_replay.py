"""sim/crowd_replay.py: a crowd that does not see the robot, stepped once for a trial's episodes and
replayed by the whole-loop kernel, gives the very episodes that stepping it in each would give."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.dwa import DWAConfig, DWAPlanner
from soadwa_cli.local_planning.guidance import WaypointGuidance
from soadwa_cli.robot import RobotConfig, RobotState
from soadwa_cli.sim.crowd_replay import CrowdReplay
from soadwa_cli.sim.crowds import OrcaParams, SocialForceParams, orca_available
from soadwa_cli.sim.episode import run_episode
from soadwa_cli.sim.episode_record import SimulationConfig
from soadwa_cli.sim.world import CrowdSpec, Pedestrian, World
from tests.test_episode_loop import TERMS, _compare, _room

pytestmark = [pytest.mark.kernel_contract,
              pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set")]

PEDS = (Pedestrian((17.5, 10.0), (17.5, 1.5), 0.9, mode="respawn"),
        Pedestrian((7.0, 1.5), (7.0, 10.0), 0.7, mode="respawn", offset_s=-3.0),
        Pedestrian((20.0, 10.0), (3.0, 10.0), 0.5, mode="patrol", offset_s=2.0))
WAYPOINTS = np.array([[2.0, 6.0], [8.0, 2.5], [13.0, 3.0], [15.0, 5.0], [21.0, 6.0]])


def _spec(model: str, sees_robot: bool) -> CrowdSpec:
    if model == "orca":
        if not orca_available():
            pytest.skip("pyrvo missing")
        return CrowdSpec("orca", sees_robot, OrcaParams(), np.random.SeedSequence(3))
    return CrowdSpec(model, sees_robot, SocialForceParams(), np.random.SeedSequence(3))


@pytest.mark.parametrize("model", ["social_force", "orca"])
def test_a_replayed_unseeing_crowd_gives_the_same_episodes(model):
    """Three episodes of one trial (three planners, a short one first, then one of more than four
    chunks of steps, then one between) share one CrowdReplay; each is the episode run with its own
    crowd, to the bit (poses, the walkers' states, outcome, failure columns). The random force is
    drawn across several chunks, and walkers respawn."""
    occ, unknown = _room()
    world = World(GridMap(occ), unknown, PEDS, _spec(model, False))
    start, goal = RobotState(2.0, 6.0, 0.0), np.array([21.0, 6.0])
    robot = RobotConfig()
    cases = [(DWAConfig(), SimulationConfig(max_time_s=12.0, stuck_time_s=100.0)),
             (DWAConfig(horizon_s=1.5), SimulationConfig(max_time_s=70.0, stuck_time_s=100.0)),
             (DWAConfig(v_samples=5), SimulationConfig(max_time_s=40.0, stuck_time_s=100.0))]
    replay = CrowdReplay(world)
    assert replay.applies()

    def episode(dwa, sim, shared):
        planner = DWAPlanner(robot, dwa, TERMS)
        return run_episode(world, start, goal, WaypointGuidance(WAYPOINTS, 1.0), planner, sim, None, None, None, None,
                           shared)

    steps = []
    for dwa, sim in cases:
        replayed, own = episode(dwa, sim, replay), episode(dwa, sim, None)
        _compare(own, replayed)
        steps.append(replayed.steps)
    from soadwa_cli.sim import loop_kernel as lk

    assert steps[0] < 128 < 512 < steps[1]
    assert replay.track(0.1, lk).steps == steps[1]  # recorded as far as the longest episode needed
    # one machine code for both models (their inputs typed alike), compiled or loaded by the warm-up
    assert len(lk.crowd_steps.signatures) == 1


@pytest.mark.parametrize("model, sees_robot", [("social_force", True), ("orca", True), ("linear", False)])
def test_a_crowd_that_sees_the_robot_or_walks_linearly_is_not_replayed(model, sees_robot):
    """A crowd that sees the robot moves with it; a linear one is read from its closed form: neither
    is recorded."""
    from soadwa_cli.sim import loop_kernel as lk

    spec = CrowdSpec() if model == "linear" else _spec(model, sees_robot)
    occ, unknown = _room()
    replay = CrowdReplay(World(GridMap(occ), unknown, PEDS, spec))
    assert not replay.applies() and replay.track(0.1, lk) is None
