"""The whole closed loop in one kernel (sim/loop_kernel.py, driven by sim/episode_loop.py) against
the per-step compiled loop and the numpy reference (sim/episode.py): its own pieces give the
reference's floats (the rollout headings' cos / sin, the walkers' waypoint logic, the CPU clock it
times with), and whole episodes are the same: linear walks across the chunks the loop is fed in,
respawning walkers, the social force crowd with its random draws across chunks, revealed cells,
episodes longer than the first allocation, navigation with replans and recoveries."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from soadwa_cli import accel
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.dwa import DWAConfig, DWAPlanner
from soadwa_cli.local_planning.guidance import GoalGuidance, WaypointGuidance
from soadwa_cli.robot import RobotConfig, RobotState, heading_cos_sin
from soadwa_cli.sim import episode_loop
from soadwa_cli.sim.crowds import SocialForceCrowd, SocialForceParams
from soadwa_cli.sim.episode import run_episode
from soadwa_cli.sim.episode_record import SimulationConfig
from soadwa_cli.sim.loop_parts import respawn_velocity
from soadwa_cli.sim.navigation import NavigationConfig
from soadwa_cli.sim.world import CrowdSpec, Pedestrian, World
from tests.limits import capped_address_space

pytestmark = [pytest.mark.kernel_contract,
              pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set")]

if accel.numba_available():
    from soadwa_cli.sim import crowds_kernel
    from soadwa_cli.sim import loop_kernel as lk

TERMS = ("heading", "velocity", "clearance", "path_distance", "path_heading", "dynamic")


@pytest.fixture(autouse=True, scope="module")
def _memory_cap():
    with capped_address_space(6 << 30):
        yield


@pytest.mark.parametrize("scale", [0.3, 3.0, 30.0, 300.0, 3e3, 3e5])
def test_the_heading_cos_sin_kernel_is_numpys(scale):
    """cos / sin of float32 headings in float64, rounded to float32: a vectorised polynomial checked
    against the float32 rounding intervals, else the C library, in the kernel; numpy's (the C
    library's on every SIMD target: tests/contract.py's numpy_dispatch_in_use) in
    robot.heading_cos_sin: the same bits, 2 million values a scale, with zeros of both signs,
    infinities, NaN, subnormals and the fallback's bound 1e5 among them."""
    heading = (np.random.default_rng(int(scale * 10)).normal(0.0, scale, (2000, 1000))).astype(np.float32)
    heading[0, :9] = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 1e-40, -1e-38, 1e5, -99999.99], np.float32)
    heading[1] = heading[1, 0]  # a row of one heading (the rollouts' first)
    with np.errstate(invalid="ignore"):
        ref_c, ref_s = heading_cos_sin(heading)
    c, s = lk.heading_cos_sin(heading)
    assert c.dtype == s.dtype == np.float32
    np.testing.assert_array_equal(c.view(np.int32), ref_c.view(np.int32))
    np.testing.assert_array_equal(s.view(np.int32), ref_s.view(np.int32))


def test_the_kernels_clock_is_the_threads_cpu_time():
    """The kernel times with the clock time.thread_time reads: between two of its readings lies the
    CPU time Python measures around them."""
    lk.thread_cpu_ns()  # loaded
    a = time.thread_time_ns()
    k0 = lk.thread_cpu_ns()
    sum(i * i for i in range(200_000))  # some CPU time
    k1 = lk.thread_cpu_ns()
    b = time.thread_time_ns()
    assert a <= k0 <= k1 <= b
    assert k1 - k0 > (b - a) // 2


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 8))
def test_the_waypoint_kernel_is_the_reactive_crowds(seed, n):
    """crowds_kernel.next_waypoints against ReactiveCrowd._next_waypoints: walkers on and near their
    waypoints, every end (turn back, respawn, stop), routes of 2 to 4 points."""
    rng = np.random.default_rng(seed)
    ends = ("patrol", "respawn", "once")
    peds = []
    for i in range(n):
        route = tuple(tuple(p) for p in rng.uniform(0, 10, (int(rng.integers(2, 5)), 2)))
        peds.append(Pedestrian(route[0], route[-1], float(rng.uniform(0.3, 1.2)), mode=ends[i % 3], route=route))
    world = World(GridMap(np.zeros((10, 10), bool)), np.zeros((10, 10), bool), tuple(peds),
                  CrowdSpec("social_force", True, SocialForceParams(), np.random.SeedSequence(seed)))
    crowd = SocialForceCrowd(world, 0.1)
    for _ in range(6):  # put walkers on their waypoints, or near them, and go through the ends
        goal = crowd.points[np.arange(n), crowd.target]
        crowd.pos = np.where(rng.random((n, 1)) < 0.6, goal + rng.normal(0, 0.1, (n, 2)), crowd.pos)
        pos, vel = crowd.pos.copy(), crowd.vel.copy()
        target, direction, done = crowd.target.astype(np.int64), crowd.dir.astype(np.int64), crowd.done.copy()
        jumped = np.zeros(n, bool)
        crowds_kernel.next_waypoints(pos, vel, np.ascontiguousarray(crowd.points), target, direction, done,
                                     crowd.n_points.astype(np.int64),
                                     np.array([crowds_kernel.ENDS[e] for e in crowd.ends], np.int64),
                                     respawn_velocity(crowd), 0.3, jumped)
        crowd._next_waypoints(0.3)
        np.testing.assert_array_equal(pos, crowd.pos)
        np.testing.assert_array_equal(vel, crowd.vel)
        np.testing.assert_array_equal(target, crowd.target)
        np.testing.assert_array_equal(direction, crowd.dir)
        np.testing.assert_array_equal(done, crowd.done)
        np.testing.assert_array_equal(jumped, crowd.jumped)


# ----------------------------------------------------------------------------- whole episodes

def _compare(a, b):
    assert b.outcome == a.outcome and b.reason == a.reason
    for name in ("poses", "velocities", "times", "clearance", "crowd_positions", "crowd_velocities"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    for name in ("braking_steps", "candidates_scored", "va_excluded_speed", "va_excluded_yaw", "replans",
                 "recoveries", "recovery_freed"):
        assert getattr(b, name) == getattr(a, name), name
    assert b.failure == a.failure
    if a.navigation is not None:  # the navigator's record, but its CPU time
        from dataclasses import replace

        assert replace(b.navigation, replan_time_s=0.0) == replace(a.navigation, replan_time_s=0.0)


def _three_loops(monkeypatch, make):
    """The episode `make()` runs by the reference loop, the per-step compiled loop and the whole-loop
    kernel (`make` builds its planner, which reads accel.loop_compiled)."""
    whole = []
    loop_run = episode_loop.run
    monkeypatch.setattr(episode_loop, "run", lambda *a, **kw: whole.append(1) or loop_run(*a, **kw))
    monkeypatch.setattr(accel, "loop_compiled", lambda: False)
    ref = make()
    monkeypatch.setattr(accel, "loop_compiled", lambda: True)
    monkeypatch.setattr(episode_loop, "applies", lambda *a: False)
    per_step = make()
    assert not whole
    monkeypatch.undo()
    monkeypatch.setattr(episode_loop, "run", lambda *a, **kw: whole.append(1) or loop_run(*a, **kw))
    com = make()
    assert whole == [1], "the whole-loop kernel did not run the episode"
    _compare(ref, per_step)
    _compare(ref, com)
    assert com.local_time_s > 0
    return ref


def replanner(occupancy, xy):
    """Plans from the robot's cell on the map as sensed (as scenario.replanner_for)."""
    from soadwa_cli.global_planning import plan_global

    grid = GridMap(occupancy)
    return plan_global(grid, grid.world_to_cell(xy), grid.world_to_cell((21.0, 6.0)), "improved_astar")


def _room():
    """A 24 x 12 room: a wall stub, unknown cells across the way, the goal's bay walled in."""
    occ = np.zeros((12, 24), bool)
    occ[0, :] = occ[-1, :] = True
    occ[4:8, 10] = True
    occ[3:9, 19] = True
    occ[3, 19:24] = occ[8, 19:24] = True
    unknown = np.zeros_like(occ)
    unknown[3:7, 15] = True
    return occ, unknown


@pytest.mark.parametrize("case", ["linear", "social_force", "orca", "long", "navigation"])
def test_the_whole_loop_gives_the_same_episodes(monkeypatch, case):
    """linear: respawning, patrolling and late walkers among revealed cells, waypoint guidance, over
    more steps than four chunks of walks (512), to a collision; social_force: walkers seeing the
    robot, their random force drawn over more than one chunk, to a timeout; orca: the same walkers
    by ORCA (sim/orca_kernel.py, against pyrvo in the other loops); long: 5000 steps,
    beyond the first allocation (4096); navigation: the soadwa profile's replans and recoveries."""
    occ, unknown = _room()
    robot = RobotConfig()
    sim = SimulationConfig(max_time_s=70.0, stuck_time_s=100.0)
    start, goal = RobotState(2.0, 6.0, 0.0), np.array([21.0, 6.0])
    nav, spec = None, CrowdSpec()
    peds = (Pedestrian((17.5, 10.0), (17.5, 1.5), 0.9, mode="respawn"),
            Pedestrian((7.0, 1.5), (7.0, 10.0), 0.7, mode="respawn", offset_s=-3.0),
            Pedestrian((20.0, 10.0), (3.0, 10.0), 0.5, mode="patrol", offset_s=2.0))
    waypoints = np.array([[2.0, 6.0], [8.0, 2.5], [13.0, 3.0], [15.0, 5.0], [21.0, 6.0]])  # one is unknown
    make_guidance = lambda: WaypointGuidance(waypoints, 1.0)  # noqa: E731
    if case == "social_force":
        spec = CrowdSpec("social_force", True, SocialForceParams(), np.random.SeedSequence(3))
    elif case == "orca":
        from soadwa_cli.sim.crowds import OrcaParams, orca_available

        if not orca_available():
            pytest.skip("pyrvo missing")
        spec = CrowdSpec("orca", True, OrcaParams(), np.random.SeedSequence(3))
    elif case == "long":
        peds = ()
        sim = SimulationConfig(max_time_s=500.0, stuck_time_s=1000.0)
        make_guidance = lambda: GoalGuidance(np.array([start.x, start.y]), goal)  # noqa: E731
    elif case == "navigation":
        occ[3:9, 19] = False  # the bay open, but a sensed wall closes the room: replans fail, recoveries
        unknown[1:11, 15] = True
        nav = NavigationConfig(replan=True, recoveries=("spin", "wait", "back_up"), stall_time_s=3.0, wait_s=1.0)
        sim = SimulationConfig(max_time_s=60.0)

    def make():
        world = World(GridMap(occ), unknown, peds, spec)
        planner = DWAPlanner(robot, DWAConfig(), TERMS)
        return run_episode(world, start, goal, make_guidance(), planner, sim, None, None, nav,
                           replanner if nav is not None else None)

    ep = _three_loops(monkeypatch, make)
    if case in ("linear", "social_force", "orca"):
        assert ep.steps > 512 and ep.outcome.value == ("collision" if case == "linear" else "timeout"), ep.reason
    if case == "long":
        assert ep.steps == 5000
    if case == "navigation":
        assert ep.recoveries > 0 and ep.replans > 0, ep.reason


def test_read_only_views_are_made_once_an_array():
    """loop_parts.ReadOnlyViews: one read-only view per array, handed out again for the same
    array; a new array (a chunk, a replan's waypoints) gets its own; the data stay shared."""
    from soadwa_cli.sim.loop_parts import ReadOnlyViews

    views = ReadOnlyViews()
    a, b = np.arange(4.0), np.arange(3.0)
    first = views(a)
    assert views(a) is first and not first.flags.writeable and a.flags.writeable
    assert views(b) is not first and views(b) is views(b)
    a[0] = 7.0
    assert first[0] == 7.0
    replaced = a[1:]
    assert views(replaced) is not first and views(replaced).shape == (3,)
