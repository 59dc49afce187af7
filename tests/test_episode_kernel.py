"""The closed-loop kernels (sim/episode_kernel.py) against their numpy references: the exact move
check, the swept pedestrian check, the pedestrian and unknown-cell sensing and the waypoint
guidance give the very same floats / cells / indices; whole episodes compiled and reference give
the same trajectories, counters and outcomes on a trial of every bundled closed-loop scenario."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from soadwa_cli import accel
from soadwa_cli.grids import geometry_kernel
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.runner import TIMING_COLUMNS, TrialKey, run_trial
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.geometry import short_segment_clearance
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.dwa import Decision, DWAConfig, DWAPlanner
from soadwa_cli.local_planning.guidance import GoalGuidance, WaypointGuidance
from soadwa_cli.robot import RobotConfig, RobotState
from soadwa_cli.sim.episode import WorldFields, _pedestrian_gap, run_episode
from soadwa_cli.sim.episode_record import SimulationConfig
from soadwa_cli.sim.world import CellIndex, Pedestrian, Sensor, World, WorldView
from tests.contract import assert_floats_agree
from tests.limits import capped_address_space

pytestmark = [pytest.mark.kernel_contract,
              pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set")]

if accel.numba_available():
    from soadwa_cli.sim import episode_kernel as ek

EXAMPLES = 40


@pytest.fixture(autouse=True, scope="module")
def _memory_cap():
    with capped_address_space(6 << 30):
        yield


def _grid(seed: int, w: int = 14, h: int = 11, fill: float = 0.25, res: float = 1.0, origin=(0.0, 0.0)) -> GridMap:
    occ = np.random.default_rng(seed).random((h, w)) < fill
    return GridMap(occ, resolution=res, origin=origin)


# ----------------------------------------------------------------------------- single kernels

@settings(max_examples=EXAMPLES, deadline=None)
@given(seed=st.integers(0, 10_000), res=st.sampled_from([1.0, 0.5, 0.05]),
       ends=st.lists(st.floats(-0.2, 1.2), min_size=4, max_size=4), step=st.floats(0.0, 0.4),
       reach=st.floats(0.05, 2.0))
def test_the_clearance_kernel_is_the_short_segment_clearance(seed, res, ends, step, reach):
    """advance() measures the move with kernels.segment_clearance: the same float as
    geometry.short_segment_clearance (short moves, near and beyond the map border)."""
    grid = _grid(seed, res=res, origin=(0.5 * res, -0.3))
    xmin, xmax, ymin, ymax = grid.bounds
    px, py = xmin + ends[0] * (xmax - xmin), ymin + ends[1] * (ymax - ymin)
    ang = ends[2] * 7.0
    qx, qy = px + step * np.cos(ang), py + step * np.sin(ang)
    ref = short_segment_clearance(grid, np.array([px, py]), np.array([qx, qy]), reach)
    occ = np.ascontiguousarray(grid.occupancy).ravel()
    got = geometry_kernel.segment_clearance(occ, grid.width, grid.height, grid.resolution, grid.origin[0],
                                            grid.origin[1], np.array(grid.bounds, float), px, py, qx, qy, reach, -1.0)
    assert got == ref


@settings(max_examples=EXAMPLES, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), frozen=st.booleans())
def test_the_pedestrian_gap_kernel_is_the_reference(seed, n, frozen):
    rng = np.random.default_rng(seed)
    p0 = rng.uniform(0, 5, 2)
    p1 = p0 + rng.uniform(-0.1, 0.1, 2)
    q0 = rng.uniform(0, 5, (n, 2))
    q1 = q0 if frozen else q0 + rng.uniform(-0.1, 0.1, (n, 2))
    if frozen:
        p1 = p0.copy()  # denominators of zero: tau = 0
    reach = rng.uniform(0.3, 0.8, n)
    ref = _pedestrian_gap(p0[None], p1[None], q0, q1, reach)
    out = np.empty(n)
    best = ek.pedestrian_gap(p0[0], p0[1], p1[0], p1[1], q0, q1, reach, out)
    np.testing.assert_array_equal(out, ref)
    assert best == int(np.argmin(ref))


@settings(max_examples=EXAMPLES, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 6), range_m=st.floats(0.5, 6.0))
def test_the_pedestrian_sensing_kernel_is_sensor_in_range(seed, n, range_m):
    rng = np.random.default_rng(seed)
    pos, vel, rad = rng.uniform(0, 10, (n, 2)), rng.uniform(-1, 1, (n, 2)), rng.uniform(0.2, 0.4, n)
    x, y = rng.uniform(0, 10, 2)
    ref = Sensor(range_m).in_range(pos, vel, rad, x, y)
    got = ek.in_range(pos, vel, rad, x, y, range_m)
    for a, b in zip(got, ref):
        np.testing.assert_array_equal(a, b)


def _reveal_both(known: GridMap, unknown: np.ndarray, path: np.ndarray, range_m: float):
    """The cells revealed along `path` by Sensor.sense and by the kernel, step by step."""
    world = World(known, unknown)
    sensor = Sensor(range_m)
    view_ref, view_k = WorldView(known), WorldView(known)
    index = world.unknown_cells
    xs, ys = index.xs.astype(np.int64), index.ys.astype(np.int64)
    starts = np.asarray(index.starts, np.int64)
    test_all = len(index) <= CellIndex.BLOCK
    ref_steps, k_steps = [], []
    for x, y in path:
        ref_steps.append(sensor.sense(world, view_ref, x, y))
        k_steps.append(ek.reveal(x, y, xs, ys, starts, index.blocks_x, CellIndex.BLOCK, test_all, known.width,
                                 known.height, float(known.origin[0]), float(known.origin[1]),
                                 float(known.resolution), range_m, view_k.revealed))
    return ref_steps, k_steps, view_ref.revealed, view_k.revealed


@settings(max_examples=EXAMPLES // 2, deadline=None)
@given(seed=st.integers(0, 10_000), fill=st.sampled_from([0.05, 0.1, 0.4]), range_m=st.floats(2.0, 8.0),
       res=st.sampled_from([1.0, 0.25]))
def test_the_cell_sensing_kernel_reveals_the_same_cells_in_the_same_order(seed, fill, range_m, res):
    """Few unknown cells (tested all at once) and many (found through the block index), on a map
    wider than one block; the robot walks across and beyond it."""
    rng = np.random.default_rng(seed)
    w, h = 70, 45
    known = GridMap(rng.random((h, w)) < 0.1, resolution=res, origin=(-1.0, 2.0))
    unknown = (rng.random((h, w)) < fill) & ~known.occupancy
    xmin, xmax, ymin, ymax = known.bounds
    path = np.column_stack([np.linspace(xmin - 3, xmax + 3, 25), np.linspace(ymin - 1, ymax + 2, 25)])
    path += rng.uniform(-0.5, 0.5, path.shape)
    ref_steps, k_steps, rev_ref, rev_k = _reveal_both(known, unknown, path, range_m)
    assert sum(len(c) for c in ref_steps) > 0
    for a, b in zip(ref_steps, k_steps):
        np.testing.assert_array_equal(b, a.reshape(-1, 2))
    np.testing.assert_array_equal(rev_k, rev_ref)


def test_the_cell_sensing_kernel_with_a_handful_of_cells():
    known = GridMap(np.zeros((40, 40), bool))
    unknown = np.zeros((40, 40), bool)
    unknown[[3, 3, 20, 35], [30, 4, 20, 1]] = True  # 4 cells <= BLOCK: tested all at once
    path = np.array([[0.0, 0.0], [5.0, 3.0], [20.0, 21.0], [30.0, 5.0], [2.0, 36.0], [2.0, 36.0]])
    ref_steps, k_steps, rev_ref, rev_k = _reveal_both(known, unknown, path, 4.0)
    assert [len(c) for c in ref_steps] == [0, 1, 1, 1, 1, 0]
    for a, b in zip(ref_steps, k_steps):
        np.testing.assert_array_equal(b, a.reshape(-1, 2))
    np.testing.assert_array_equal(rev_k, rev_ref)


@settings(max_examples=EXAMPLES, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 8), switch=st.floats(0.2, 2.0))
def test_the_guidance_kernel_is_waypoint_guidance(seed, n, switch):
    """The local-goal index along a random walk, with waypoints inside obstacles (blocked) and
    near the robot, on a field with its origin off the grid (the float32 look-up arithmetic)."""
    rng = np.random.default_rng(seed)
    grid = _grid(seed, w=12, h=10, fill=0.3, res=1.0, origin=(0.37, -1.21))
    field = DistanceField(grid, grid.occupancy, 20)
    xmin, xmax, ymin, ymax = grid.bounds
    points = np.column_stack([rng.uniform(xmin, xmax, n), rng.uniform(ymin, ymax, n)])
    ref, kern = WaypointGuidance(points, switch), WaypointGuidance(points, switch)
    x0_32, y0_32, inv_h32 = (float(np.float32(v)) for v in (field.x0, field.y0, field.inv_h))
    p = points[0].copy()
    for _ in range(30):
        p += rng.uniform(-1.0, 1.0, 2)
        seg, goal = ref.update(p, field, 0.3)
        kern.index = ek.waypoint_index(kern.points, kern.index, p[0], p[1], switch, True, field.flat,
                                       field.shape[0], field.shape[1], x0_32, y0_32, inv_h32, 0.3)
        assert kern.index == ref.index
        np.testing.assert_array_equal(kern.points[kern.index], goal)


# ----------------------------------------------------------------------------- whole episodes

def _compare_episodes(ep_ref, ep_com):
    assert ep_com.outcome == ep_ref.outcome and ep_com.reason == ep_ref.reason
    for name in ("poses", "velocities", "times", "clearance", "crowd_positions", "crowd_velocities"):
        np.testing.assert_array_equal(getattr(ep_com, name), getattr(ep_ref, name), err_msg=name)
    assert len(ep_com.crowd_positions) == len(ep_com.poses)  # one row of pedestrian states per pose
    for name in ("braking_steps", "candidates_scored", "va_excluded_speed", "va_excluded_yaw"):
        assert getattr(ep_com, name) == getattr(ep_ref, name), name
    assert ep_com.failure == ep_ref.failure  # the failure explanation too (FAILURE_COLUMNS)


def _both(monkeypatch, fn):
    monkeypatch.setattr(accel, "loop_compiled", lambda: False)
    ref = fn()
    monkeypatch.setattr(accel, "loop_compiled", lambda: True)
    return ref, fn()


class FixedCommand(DWAPlanner):
    """Always the same (v, omega), whatever it sees."""

    def __init__(self, v: float, omega: float = 0.0):
        super().__init__(RobotConfig(), DWAConfig(), ("heading", "velocity", "clearance"))
        self.command = (v, omega)

    def plan(self, state, obstacles, local_goal, segment_start):
        return Decision(self.command[0], self.command[1], False, 1)


def _corridor(length: int, wall_at: int | None = None) -> GridMap:
    occ = np.ones((3, length), bool)
    occ[1, :] = False
    if wall_at is not None:
        occ[1, wall_at] = True
    return GridMap(occ)


def _room_with_unknown():
    """A 24 x 12 room with a wall stub and unknown cells across the way."""
    occ = np.zeros((12, 24), bool)
    occ[0, :] = occ[-1, :] = True
    occ[4:8, 10] = True
    unknown = np.zeros_like(occ)
    unknown[3:7, 15] = True
    return World(GridMap(occ), unknown)


@pytest.mark.parametrize("case", ["pedestrian", "wall", "stuck", "timeout", "long", "waypoints", "tiled"])
def test_every_ending_is_the_same_compiled(monkeypatch, case):
    """Collision with a pedestrian (the real DWA in a corridor) or a wall, stuck, timeout; the
    waypoint guidance among revealed cells; and the known field in tiles (the guidance then runs
    its Python update), or the true field too (the whole reference loop). "long" turns on the spot
    for 5000 steps (beyond the compiled loop's first allocation)."""
    dwa = DWAPlanner(RobotConfig(), DWAConfig(), ("heading", "velocity", "clearance"))
    sim, fields = SimulationConfig(), None
    start = RobotState(2.0, 1.0, 0.0)
    guidance = lambda: GoalGuidance(np.array([start.x, start.y]), goal)  # noqa: E731
    expected = "collision"
    if case == "pedestrian":
        grid = _corridor(16)
        world = World(grid, np.zeros_like(grid.occupancy), (Pedestrian((14.0, 1.0), (0.0, 1.0), 1.0, mode="once"),))
        goal, planner = np.array([15.0, 1.0]), dwa
    elif case == "wall":
        grid = _corridor(12, wall_at=6)
        world, goal, planner = World(grid, np.zeros_like(grid.occupancy)), np.array([10.0, 1.0]), FixedCommand(1.0)
    elif case in ("stuck", "timeout"):
        grid = GridMap(np.zeros((20, 20), bool))
        world, goal = World(grid, np.zeros_like(grid.occupancy)), np.array([18.0, 18.0])
        planner = FixedCommand(0.0, 1.0) if case == "stuck" else dwa
        sim = SimulationConfig(stuck_time_s=2.0) if case == "stuck" else SimulationConfig(max_time_s=1.0)
        expected = case
    elif case == "long":
        grid = GridMap(np.zeros((20, 20), bool))
        world, goal, planner = World(grid, np.zeros_like(grid.occupancy)), np.array([18.0, 18.0]), FixedCommand(0.0, 0.5)
        sim, expected = SimulationConfig(max_time_s=500.0, stuck_time_s=1000.0), "timeout"
    else:
        world, goal, planner, expected = _room_with_unknown(), np.array([21.0, 6.0]), dwa, "reached"
        start = RobotState(2.0, 6.0, 0.0)
        waypoints = np.array([[2.0, 6.0], [8.0, 2.5], [13.0, 3.0], [15.0, 5.0], [21.0, 6.0]])  # one is unknown
        guidance = lambda: WaypointGuidance(waypoints, 1.0)  # noqa: E731
        if case == "tiled":
            fields = WorldFields(DistanceField(world.truth, world.truth.occupancy, 10),
                                 DistanceField(world.known, world.known.occupancy, 20, tile=64))

    def run(fields=fields):
        return run_episode(world, start, goal, guidance(), planner, sim, None, fields)

    ref, com = _both(monkeypatch, run)
    _compare_episodes(ref, com)
    assert ref.outcome.value == expected, ref.reason
    if case == "long":
        assert ref.steps == 5000
    if case == "tiled":  # the true field in tiles too: the reference loop, the same episode
        _compare_episodes(ref, run(WorldFields(DistanceField(world.truth, world.truth.occupancy, 10, tile=64),
                                               fields.known)))


# every bundled config with closed-loop scenarios; one trial each, the algorithms taken in turn
CLOSED_LOOP_CONFIGS = ["table4_ablation_dwa", "table5_soa_dwa", "table6_lab", "figure15_comparison",
                       "rooms_local_minima"]


def _closed_loop_cases():
    cases = []
    for name in CLOSED_LOOP_CONFIGS:
        cfg = load_config(name)
        for s, sc in enumerate(cfg.scenarios):
            algos = [a for a in cfg.scenario_algorithms(sc) if cfg.algorithm(a).closed_loop]
            if algos:
                cases.append((name, sc.name, algos[(s + len(cases)) % len(algos)], (s * 7 + len(cases)) % 30))
    return cases


@pytest.mark.parametrize("config,scenario,algorithm,trial", _closed_loop_cases())
def test_compiled_trials_are_the_reference_trials(monkeypatch, contract_tally, config, scenario, algorithm, trial):
    cfg = load_config(config)
    sc = next(s for s in cfg.scenarios if s.name == scenario)
    cfg = replace(cfg, scenarios=[sc], algorithms=[algorithm], trials=trial + 1)
    ref, com = _both(monkeypatch, lambda: run_trial(cfg, TrialKey(0, trial), keep_artifacts=True))
    for a, b in zip(ref.rows, com.rows, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            if key in TIMING_COLUMNS:
                continue
            if isinstance(a[key], float):
                assert_floats_agree(b[key], a[key], key)
            else:
                assert b[key] == a[key], key
    assert_floats_agree(com.artifacts[algorithm]["trajectory"], ref.artifacts[algorithm]["trajectory"], "trajectory")
    contract_tally["trials"] += len(ref.rows)


@pytest.mark.parametrize("model, sees, crowded", [("social_force", True, False), ("social_force", False, False),
                                                   ("social_force", True, True), ("orca", True, False)])
def test_reactive_pedestrians_give_the_same_episodes_compiled(monkeypatch, model, sees, crowded):
    """With a reactive pedestrian model (sim/crowds.py: social force with its random force, ORCA),
    seeing the robot or not, respawning at the ends of their ways, both loops give the same episode:
    the model is advanced identically from the robot's state at each step's start. The social
    force step runs in its kernels in the compiled loop (sim/crowds_kernel.py, called from the
    whole-loop kernel, sim/loop_kernel.py), in numpy in the reference one; `crowded`: 10 walkers near the walls (the sums over b of 8 and more)."""
    from soadwa_cli.sim.crowds import OrcaParams, SocialForceParams, orca_available
    from soadwa_cli.sim.world import CrowdSpec

    if model == "orca" and not orca_available():
        pytest.skip("pyrvo missing")
    occ = np.zeros((12, 24), bool)
    occ[0, :] = occ[-1, :] = True
    occ[4:8, 10] = True
    peds = (Pedestrian((14.0, 10.0), (14.0, 1.5), 0.9, mode="respawn"),
            Pedestrian((7.0, 1.5), (7.0, 10.0), 0.7, mode="respawn", offset_s=2.0),
            Pedestrian((20.0, 6.0), (3.0, 6.0), 0.8, mode="patrol"))
    if crowded:
        peds += tuple(Pedestrian((3.0 + 2 * i, 1.3 + 9.4 * (i % 2)), (20.0 - 2 * i, 1.3 + 9.4 * (i % 2)),
                                 0.5 + 0.1 * i, mode=("patrol", "respawn", "once")[i % 3]) for i in range(7))
    params = SocialForceParams() if model == "social_force" else OrcaParams()
    spec = CrowdSpec(model, sees, params, np.random.SeedSequence(7))
    world = World(GridMap(occ), np.zeros_like(occ), peds, spec)
    dwa = DWAPlanner(RobotConfig(), DWAConfig(), ("heading", "velocity", "clearance"))
    start, goal = RobotState(2.0, 6.0, 0.0), np.array([21.0, 6.0])
    from soadwa_cli.sim import episode_loop

    whole = []  # episodes of the whole-loop kernel (sim/loop_kernel.py), which steps the crowd in its kernels
    loop_run = episode_loop.run
    monkeypatch.setattr(episode_loop, "run", lambda *a, **kw: whole.append(1) or loop_run(*a, **kw))

    def run():
        return run_episode(world, start, goal, GoalGuidance(np.array([start.x, start.y]), goal), dwa,
                           SimulationConfig(max_time_s=40.0), None, None)

    ref, com = _both(monkeypatch, run)
    _compare_episodes(ref, com)
    assert ref.steps > 20
    if model == "social_force":  # the compiled loop stepped the crowd in its kernels, the reference never
        assert whole == [1]
    # the pedestrians reacted: their track is not the linear walks'
    linear = world.crowd.states_at(ref.times)[0]
    assert np.abs(ref.crowd_positions - linear).max() > 0.05
