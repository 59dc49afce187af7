"""Tests of the simulated world (SPEC 2): pedestrians, the sensor, the planner's view of the world
and the incremental distance field update."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from soadwa_cli.experiments.registry import get_algorithm
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.runner import (TrialKey, build_episode_setup, guidance_waypoints, run_trial, scenario_map,
                                    trial_seed_sequence)
from soadwa_cli.global_planning import plan_global
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning.dwa import DWAPlanner
from soadwa_cli.local_planning.guidance import WaypointGuidance
from soadwa_cli.sim.episode import run_episode
from soadwa_cli.sim.episode_record import Outcome
from soadwa_cli.sim.world import Crowd, CrowdTimeline, Pedestrian, Sensor, World, WorldView


# ----------------------------------------------------------------------------- pedestrians

def test_patrol_walks_back_and_forth():
    p = Pedestrian(a=(0.0, 0.0), b=(4.0, 0.0), speed=1.0)
    cases = {0.5: ((0.5, 0), (1, 0)), 1.0: ((1, 0), (1, 0)), 3.9: ((3.9, 0), (1, 0)),
             5.0: ((3, 0), (-1, 0)), 7.5: ((0.5, 0), (-1, 0)), 9.0: ((1, 0), (1, 0)),
             8.0 * 3 + 6.0: ((2, 0), (-1, 0))}
    for t, (pos, vel) in cases.items():
        ppos, pvel = p.state(t)
        np.testing.assert_allclose(ppos, pos, atol=1e-12, err_msg=f"t={t}")
        np.testing.assert_allclose(pvel, vel, atol=1e-12, err_msg=f"t={t}")


def test_patrol_on_a_slanted_segment_keeps_its_speed():
    p = Pedestrian(a=(1.0, 2.0), b=(4.0, 6.0), speed=0.5)  # length 5
    pos, vel = p.state(np.array([2.0, 12.0]))
    np.testing.assert_allclose(pos[0], (1.0 + 0.6, 2.0 + 0.8))
    np.testing.assert_allclose(vel[0], (0.3, 0.4))
    np.testing.assert_allclose(pos[1], (4.0 - 0.6, 6.0 - 0.8))  # 6 m walked: 1 m back from b
    np.testing.assert_allclose(vel[1], (-0.3, -0.4))
    assert np.hypot(*vel.T) == pytest.approx([0.5, 0.5])


def test_once_walks_then_stands_at_b():
    p = Pedestrian(a=(0.0, 0.0), b=(0.0, 3.0), speed=1.5, mode="once")
    pos, vel = p.state(np.array([1.0, 1.99, 2.0, 2.5, 100.0]))
    np.testing.assert_allclose(pos[:, 1], [1.5, 2.985, 3.0, 3.0, 3.0])
    np.testing.assert_allclose(vel[0], (0.0, 1.5))
    np.testing.assert_allclose(vel[1], (0.0, 1.5))
    np.testing.assert_allclose(vel[2:], 0.0)  # arrived: standing


def test_before_its_start_a_pedestrian_stands_at_a():
    for mode in ("patrol", "once"):
        p = Pedestrian(a=(2.0, 1.0), b=(6.0, 1.0), speed=1.0, mode=mode, offset_s=-3.0)
        pos, vel = p.state(np.array([0.0, 2.0, 3.0, 4.0]))
        np.testing.assert_allclose(pos[:3], [(2.0, 1.0)] * 3)
        np.testing.assert_allclose(vel[:3], 0.0)
        np.testing.assert_allclose(pos[3], (3.0, 1.0))
        np.testing.assert_allclose(vel[3], (1.0, 0.0))


def test_positive_offset_starts_part_way():
    p = Pedestrian(a=(0.0, 0.0), b=(4.0, 0.0), speed=1.0, offset_s=1.5)
    pos, vel = p.state(0.0)
    np.testing.assert_allclose(pos, (1.5, 0.0))
    np.testing.assert_allclose(vel, (1.0, 0.0))


pedestrians = st.builds(
    Pedestrian,
    a=st.tuples(st.floats(0, 30), st.floats(0, 30)),
    b=st.tuples(st.floats(0, 30), st.floats(0, 30)),
    speed=st.floats(0.0, 2.0),
    radius=st.floats(0.1, 0.6),
    mode=st.sampled_from(["patrol", "once"]),
    offset_s=st.floats(-20.0, 20.0),
)


@settings(max_examples=200, deadline=None)
@given(peds=st.lists(pedestrians, min_size=1, max_size=6), times=st.lists(st.floats(0.0, 500.0), min_size=1,
                                                                          max_size=8))
def test_crowd_states_agree_with_pedestrian_state(peds, times):
    crowd = Crowd(tuple(peds))
    assert len(crowd) == len(peds)
    for t in times:
        pos, vel = crowd.states(t)
        assert pos.shape == vel.shape == (len(peds), 2)
        for i, p in enumerate(peds):
            ppos, pvel = p.state(t)
            np.testing.assert_allclose(pos[i], ppos, atol=1e-9, rtol=0)
            np.testing.assert_allclose(vel[i], pvel, atol=1e-9, rtol=0)


@settings(max_examples=100, deadline=None)
@given(p=pedestrians, t=st.floats(0.0, 500.0))
def test_pedestrian_stays_on_its_segment_at_its_speed(p, t):
    pos, vel = p.state(t)
    a, b = np.asarray(p.a), np.asarray(p.b)
    # on the segment
    along = np.dot(pos - a, b - a) / max(p.length ** 2, 1e-18)
    assert -1e-9 <= along <= 1 + 1e-9 or p.length < 1e-9
    speed = float(np.hypot(*vel))
    if p.length > 1e-6:  # (a degenerate segment has no direction to walk in)
        assert speed == pytest.approx(p.speed, abs=1e-9) or speed == 0.0


def test_crowd_timeline_equals_states_at_every_step():
    """The episode reads pedestrian states from chunks computed ahead: the same floats."""
    rng = np.random.default_rng(4)
    for case in range(60):
        peds = tuple(Pedestrian(tuple(rng.uniform(0, 30, 2)), tuple(rng.uniform(0, 30, 2)), float(rng.uniform(0, 1.5)),
                                0.3, str(rng.choice(["patrol", "once"])), float(rng.uniform(-20, 20)))
                     for _ in range(int(rng.integers(0, 5))))
        crowd = Crowd(peds)
        dt = float(rng.choice([0.1, 0.05, 0.13]))
        timeline = CrowdTimeline(crowd, dt)
        for k in [0, 1, 2, 127, 128, 129, 300, 299, 2400, 5]:
            pos, vel = crowd.states(k * dt)
            tpos, tvel = timeline.at(k)
            np.testing.assert_array_equal(pos, tpos)
            np.testing.assert_array_equal(vel, tvel)


def test_world_pedestrian_states_and_empty_crowd():
    grid = GridMap(np.zeros((5, 5), bool))
    w = World(grid, np.zeros((5, 5), bool), (Pedestrian((0, 0), (4, 0), 1.0, radius=0.4),))
    pos, vel, rad = w.pedestrian_states(1.0)
    np.testing.assert_allclose(pos, [[1.0, 0.0]])
    np.testing.assert_allclose(rad, [0.4])
    empty = World(grid, np.zeros((5, 5), bool))
    pos, vel, rad = empty.pedestrian_states(3.0)
    assert pos.shape == (0, 2) and vel.shape == (0, 2) and rad.shape == (0,)


# ----------------------------------------------------------------------------- the sensor

def square_distance(grid: GridMap, x: float, y: float) -> np.ndarray:
    """[y, x] exact distance from (x, y) to every cell's square, written out independently."""
    res = grid.resolution
    out = np.empty(grid.occupancy.shape)
    for cy in range(grid.height):
        for cx in range(grid.width):
            wx, wy = grid.origin[0] + cx * res, grid.origin[1] + cy * res
            dx = max(abs(x - wx) - res / 2, 0.0)
            dy = max(abs(y - wy) - res / 2, 0.0)
            out[cy, cx] = math.hypot(dx, dy)
    return out


def _sensor_world(resolution: float, origin: tuple[float, float]) -> World:
    rng = np.random.default_rng(3)
    occ = rng.random((16, 18)) < 0.15
    unknown = (rng.random((16, 18)) < 0.3) & ~occ
    return World(GridMap(occ, resolution, origin), unknown)


SENSOR_WORLDS = {key: _sensor_world(*key) for key in [(1.0, (0.0, 0.0)), (0.5, (-2.0, 3.0))]}


@settings(max_examples=60, deadline=None)
@given(key=st.sampled_from(list(SENSOR_WORLDS)), rng_m=st.floats(0.3, 8.0),
       path=st.lists(st.tuples(st.floats(-0.1, 1.1), st.floats(-0.1, 1.1)), min_size=1, max_size=4))
def test_sensor_reveals_exactly_the_unknown_cells_in_range(key, rng_m, path):
    world = SENSOR_WORLDS[key]
    grid = world.known
    xmin, xmax, ymin, ymax = grid.bounds
    sensor = Sensor(rng_m)
    view = WorldView(grid)
    surely_seen = np.zeros_like(world.unknown)  # came within range - 1e-9 of a sensed position
    maybe_seen = np.zeros_like(world.unknown)  # came within range + 1e-9 (rounding at the boundary)
    for fx, fy in path:
        x, y = xmin + fx * (xmax - xmin), ymin + fy * (ymax - ymin)
        before = view.revealed.copy()
        new = sensor.sense(world, view, x, y)
        dist = square_distance(grid, x, y)
        surely_seen |= world.unknown & (dist <= rng_m - 1e-9)
        maybe_seen |= world.unknown & (dist <= rng_m + 1e-9)
        # every unknown cell in range is revealed; no cell out of range of every sensed position is
        assert not (surely_seen & ~view.revealed).any()
        assert not (view.revealed & ~maybe_seen).any()
        assert not (view.revealed & ~world.unknown).any()  # only unknown obstacle cells
        # the returned cells are exactly the newly revealed ones, as (x, y)
        newly = view.revealed & ~before
        assert sorted(map(tuple, new.tolist())) == sorted(zip(*np.nonzero(newly)[::-1]))
        for cx, cy in new:
            assert dist[cy, cx] <= rng_m + 1e-9
        np.testing.assert_array_equal(view.occupancy, grid.occupancy | view.revealed)


def test_sensor_boundary_cell_is_revealed_at_exactly_its_range():
    grid = GridMap(np.zeros((1, 10), bool))
    unknown = np.zeros((1, 10), bool)
    unknown[0, 5] = True  # square [4.5, 5.5] x [-0.5, 0.5]
    world = World(grid, unknown)
    sensor = Sensor(2.0)
    view = WorldView(grid)
    assert len(sensor.sense(world, view, 2.4, 0.0)) == 0  # 2.1 m from the square
    assert not view.revealed.any()
    assert sensor.sense(world, view, 2.5, 0.0).tolist() == [[5, 0]]  # exactly 2.0 m
    assert view.revealed[0, 5]
    assert len(sensor.sense(world, view, 4.0, 0.0)) == 0  # nothing new


def _whole_map_in_range(grid: GridMap, range_m: float, x: float, y: float) -> np.ndarray:
    """The sensor's test over every cell of the map (what it computed each step before the window)."""
    res = grid.resolution
    cx = grid.origin[0] + np.arange(grid.width) * res
    cy = grid.origin[1] + np.arange(grid.height) * res
    dx = np.maximum(np.abs(cx - x) - res / 2, 0.0)
    dy = np.maximum(np.abs(cy - y) - res / 2, 0.0)
    return (dy[:, None] ** 2 + dx[None, :] ** 2) <= range_m ** 2


@settings(max_examples=150, deadline=None)
@given(key=st.sampled_from(list(SENSOR_WORLDS)), rng_m=st.floats(0.1, 12.0),
       fx=st.floats(-0.5, 1.5), fy=st.floats(-0.5, 1.5))
def test_sensor_window_holds_exactly_the_cells_of_the_whole_map_test(key, rng_m, fx, fy):
    """The sensor looks only at a window around the robot; it finds the very cells of the old
    whole-map test (the same arithmetic), also from outside the map."""
    grid = SENSOR_WORLDS[key].known
    xmin, xmax, ymin, ymax = grid.bounds
    x, y = xmin + fx * (xmax - xmin), ymin + fy * (ymax - ymin)
    sensor = Sensor(rng_m)
    whole = _whole_map_in_range(grid, rng_m, x, y)
    window, mask = sensor.window(grid, x, y)
    np.testing.assert_array_equal(sensor.cells_in_range(grid, x, y), whole)
    assert mask.shape == whole[window].shape
    assert whole[window].sum() == whole.sum()  # nothing in range lies outside the window
    side = 2 * rng_m / grid.resolution + 5  # the window is local
    assert mask.shape[0] <= side and mask.shape[1] <= side


def test_sensor_on_a_map_of_many_blocks_reveals_what_the_whole_map_test_finds():
    """The sensor finds the unknown cells near the robot through blocks of 32 x 32 cells; on a map
    of many blocks it reveals exactly what the old whole-map test revealed, step after step."""
    rng = np.random.default_rng(8)
    occ = rng.random((90, 140)) < 0.1
    unknown = (rng.random((90, 140)) < 0.05) & ~occ
    grid = GridMap(occ, 0.25, (-3.0, 1.0))
    world = World(grid, unknown)
    sensor = Sensor(2.3)
    view = WorldView(grid)
    expected = np.zeros_like(unknown)
    xmin, xmax, ymin, ymax = grid.bounds
    for x, y in zip(rng.uniform(xmin - 1, xmax + 1, 60), rng.uniform(ymin - 1, ymax + 1, 60)):
        new_expected = unknown & _whole_map_in_range(grid, 2.3, x, y) & ~expected
        expected |= new_expected
        new = sensor.sense(world, view, x, y)
        np.testing.assert_array_equal(view.revealed, expected)
        ys, xs = np.nonzero(new_expected)  # row-major, as before
        assert new.tolist() == np.column_stack([xs, ys]).tolist()
    assert view.revealed_count == int(expected.sum()) > 20


def test_world_view_keeps_its_occupancy_and_counts():
    world = SENSOR_WORLDS[(1.0, (0.0, 0.0))]
    view = WorldView(world.known)
    sensor = Sensor(4.0)
    occ0 = view.occupancy
    assert not occ0.flags.writeable
    total = 0
    for x, y in ((2.0, 2.0), (9.0, 7.0), (15.0, 12.0), (9.0, 7.0)):
        total += len(sensor.sense(world, view, x, y))
        assert view.revealed_count == total == int(view.revealed.sum())
        np.testing.assert_array_equal(view.occupancy, world.known.occupancy | view.revealed)
    assert world.unknown_count == int(world.unknown.sum())
    assert world.truth is world.truth  # built once
    np.testing.assert_array_equal(world.truth.occupancy, world.known.occupancy | world.unknown)
    # once everything is revealed the sensor stops looking
    full = WorldView(world.known, world.unknown.copy())
    assert full.revealed_count == world.unknown_count
    assert len(sensor.sense(world, full, 5.0, 5.0)) == 0


@settings(max_examples=100, deadline=None)
@given(peds=st.lists(pedestrians, min_size=0, max_size=8), x=st.floats(0, 30), y=st.floats(0, 30),
       t=st.floats(0, 100), rng_m=st.floats(0.5, 10.0))
def test_visible_pedestrians_are_exactly_those_in_range(peds, x, y, t, rng_m):
    grid = GridMap(np.zeros((31, 31), bool))
    world = World(grid, np.zeros((31, 31), bool), tuple(peds))
    pos, vel, rad = Sensor(rng_m).visible_pedestrians(world, x, y, t)
    assert np.all(np.hypot(pos[:, 0] - x, pos[:, 1] - y) - rad <= rng_m)
    expected = []
    for p in peds:
        ppos, pvel = p.state(t)
        if math.hypot(ppos[0] - x, ppos[1] - y) - p.radius <= rng_m:
            expected.append((*ppos, *pvel, p.radius))
    got = [(*a, *b, c) for a, b, c in zip(pos, vel, rad)]
    np.testing.assert_allclose(np.array(got).reshape(-1, 5), np.array(expected).reshape(-1, 5), atol=1e-9)


# ----------------------------------------------------------------------------- the planner's view

class ViewCheckingPlanner(DWAPlanner):
    """A DWAPlanner that checks, at every control step, that the static clearance it is handed
    shows exactly the known map plus the unknown cells a sensor of the episode's range could have
    revealed so far, and nothing the robot has not yet sensed.

    Why a planner subclass: `run_episode` takes the planner as an argument, so the spy needs no
    patching of library internals, and `plan` receives exactly what the planner may use (the
    static clearance look-up, the visible pedestrians, the robot state). The look-up is mutated in
    place as cells are revealed, so it is checked at the call rather than stored. The oracle of
    what may be known is built independently: the union over all poses handed to `plan` so far
    (the simulator senses at each of them before planning) of the unknown cells whose square
    comes within sensor range, each computed here with an exact point-to-square distance.
    At a free cell's centre the clearance is at least about half a cell (0.45 m allowing for the
    field's error); at an occupied cell's centre it is 0.
    """

    def __init__(self, *args, world: World, sensor_range: float, **kwargs):
        super().__init__(*args, **kwargs)
        self.world = world
        self.range = sensor_range
        grid = world.known
        cy, cx = np.mgrid[0:grid.height, 0:grid.width]
        self.cx = grid.origin[0] + cx * grid.resolution  # cell centres (float64, for the oracle)
        self.cy = grid.origin[1] + cy * grid.resolution
        self.cx32, self.cy32 = self.cx.astype(np.float32), self.cy.astype(np.float32)  # for the look-up
        self.may_know = np.zeros_like(world.unknown)
        self.calls = 0
        self.revealed_per_call: list[int] = []
        self.max_visible = 0

    def plan(self, state, obstacles, local_goal, segment_start):
        grid, res = self.world.known, self.world.known.resolution
        dx = np.maximum(np.abs(self.cx - state.x) - res / 2, 0.0)
        dy = np.maximum(np.abs(self.cy - state.y) - res / 2, 0.0)
        self.may_know |= self.world.unknown & (np.hypot(dx, dy) <= self.range)
        shown = obstacles.static_clearance(self.cx32, self.cy32)  # clearance at every cell centre
        seen_occupied = shown <= 1e-6  # what the field shows as blocked
        free_looking = shown >= 0.45 * res
        expected = grid.occupancy | self.may_know
        assert np.array_equal(seen_occupied, expected), (
            f"step {self.calls}: field shows cells {np.argwhere(seen_occupied != expected)[:5].tolist()} wrongly")
        assert np.all(free_looking == ~expected)
        # and the pedestrians handed over are within sensor range only
        d = np.hypot(obstacles.pedestrian_pos[:, 0] - state.x, obstacles.pedestrian_pos[:, 1] - state.y)
        assert np.all(d - obstacles.pedestrian_radius <= self.range)
        self.max_visible = max(self.max_visible, len(d))
        self.revealed_per_call.append(int(self.may_know.sum()))
        self.calls += 1
        return super().plan(state, obstacles, local_goal, segment_start)


def _episode_parts(cfg, scenario: str, trial: int = 0):
    """The world, start, goal, guidance and planner inputs of `run_trial` for soa_dwa, built the same way."""
    index = [s.name for s in cfg.scenarios].index(scenario)
    sc = cfg.scenarios[index]
    rng = np.random.default_rng(trial_seed_sequence(cfg.base_seed, len(cfg.scenarios), index, cfg.trials, trial))
    grid = scenario_map(cfg, sc, rng)
    plans = {}
    gp = cfg.global_planner

    def plan_for(method):
        if method not in plans:
            plans[method] = plan_global(grid, sc.start, sc.goal, method, gp.connectivity, cfg.robot.radius_m,
                                        gp.safety_margin_m, gp.spline_step, prefer_straight=gp.tie_break == "straight",
                                        pruning=gp.pruning)
        return plans[method]

    setup = build_episode_setup(cfg, sc, grid, rng, plan_for)
    spec = get_algorithm("soa_dwa")
    waypoints = guidance_waypoints(cfg, spec, plan_for, grid)
    return index, setup, spec, WaypointGuidance(waypoints, cfg.simulation.switch_radius_m)


@pytest.mark.parametrize("scenario", ["s1_static_unknown", "s1_dynamic_unknown"])
def test_planner_never_sees_an_unrevealed_obstacle(scenario):
    cfg = load_config("table5_soa_dwa")
    cfg = replace(cfg, algorithms=["soa_dwa"])
    index, setup, spec, guidance = _episode_parts(cfg, scenario)
    planner = ViewCheckingPlanner(cfg.robot, cfg.dwa, spec.terms, world=setup.world,
                                  sensor_range=cfg.simulation.sensor_range_m)
    ep = run_episode(setup.world, setup.start, setup.goal, guidance, planner, cfg.simulation, setup.geodesic)
    assert ep.outcome is Outcome.REACHED
    assert planner.calls == ep.steps
    # the spy changes nothing: the episode is the one run_trial runs
    row = next(r for r in run_trial(cfg, TrialKey(index, 0)).rows if r["algorithm"] == "soa_dwa")
    assert row["steps"] == ep.steps and row["min_clearance_m"] == pytest.approx(ep.min_clearance_m)
    if setup.world.unknown.any():
        # meaningful: some unknown cells were hidden at the start and revealed on the way
        assert planner.revealed_per_call[0] < planner.revealed_per_call[-1]
        assert planner.revealed_per_call[0] < int(setup.world.unknown.sum())
    if setup.world.pedestrians:
        assert planner.max_visible > 0


# ----------------------------------------------------------------------------- incremental field

@pytest.mark.parametrize("resolution, origin, subdivision", [(1.0, (0.0, 0.0), 20), (0.5, (-3.0, 2.0), 10),
                                                             (1.0, (0.0, 0.0), 8)])
def test_add_cells_equals_a_rebuild_within_2cm(resolution, origin, subdivision):
    """add_cells writes the exact sub-cell-centre-to-square distance; the rebuilt transform gives the
    distance to the nearest occupied sub-cell centre minus h/2, which overestimates the exact value by
    at most (sqrt 2 - 1) h / 2 (a diagonal neighbour): 1.04 cm at h = 5 cm (the default 1 m / 20,
    and 0.5 m / 10), so 2 cm holds there; at h = 12.5 cm (1 m / 8) the bound itself is 2.6 cm."""
    h = resolution / subdivision
    tol = 0.02 if h <= 0.05 + 1e-12 else (math.sqrt(2) - 1) / 2 * h + 1e-6
    rng = np.random.default_rng(11)
    occ = rng.random((14, 17)) < 0.15
    grid = GridMap(occ, resolution, origin)
    field = DistanceField(grid, occ, subdivision)
    total = occ.copy()
    free = np.argwhere(~occ)  # (y, x)
    for batch in range(3):
        pick = free[rng.choice(len(free), size=6, replace=False)]
        cells = np.column_stack([pick[:, 1], pick[:, 0]])  # (x, y)
        cells = np.vstack([cells, [[0, 0], [16, 13]]])  # corner cells touch the border wall too
        field.add_cells(cells)
        total[cells[:, 1], cells[:, 0]] = True
        rebuilt = DistanceField(grid, total, subdivision)
        err = np.abs(field.table - rebuilt.table)
        assert err.max() <= tol, f"batch {batch}: max difference {err.max():.4f} m"
        # point queries agree too
        xs = rng.uniform(grid.bounds[0], grid.bounds[1], 500).astype(np.float32)
        ys = rng.uniform(grid.bounds[2], grid.bounds[3], 500).astype(np.float32)
        assert np.abs(field(xs, ys) - rebuilt(xs, ys)).max() <= tol
        assert field.at(float(xs[0]), float(ys[0])) == pytest.approx(float(rebuilt(xs[:1], ys[:1])[0]), abs=tol)


def test_add_cells_blocks_the_new_cells_and_never_raises_clearance():
    grid = GridMap(np.zeros((10, 10), bool))
    field = DistanceField(grid, grid.occupancy)
    before = field.table.copy()
    field.add_cells(np.array([[4, 6]]))
    assert field.at(4.0, 6.0) == 0.0
    assert field.at(4.0, 7.0) == pytest.approx(0.5, abs=0.03)
    assert np.all(field.table <= before)


def test_a_pedestrian_whose_disc_but_not_centre_is_in_range_is_seen():
    """Centre 0.2 m beyond the sensor range, disc of radius 0.3 m: its edge is in range, so it is
    reported (by the reference and by the compiled sensor); 0.31 m beyond, it is not."""
    from soadwa_cli.sim import episode_kernel

    sensor = Sensor(5.0)
    for beyond, seen in ((0.2, True), (0.29, True), (0.31, False)):
        pos = np.array([[1.0 + 5.0 + beyond, 2.0]])
        vel, rad = np.array([[0.0, 1.0]]), np.array([0.3])
        got = sensor.in_range(pos, vel, rad, 1.0, 2.0)
        assert (len(got[0]) == 1) == seen, beyond
        fast = episode_kernel.in_range(pos, vel, rad, 1.0, 2.0, 5.0)
        assert all(np.array_equal(a, b) for a, b in zip(fast, got)), beyond
