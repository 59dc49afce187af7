"""Pedestrian models (sim/crowds.py) and their config (``scenarios[].pedestrians``).

* linear through the new interface is ``Crowd.states_at`` exactly; two-point walkers give the
  same numbers whatever else the crowd holds; polylines, turn back, respawn and stop by hand;
* social force: every force against pysocialforce 1.1.2's on the same states (two pedestrians and
  a wall) to 1e-9, and one whole step against a hand computation; its kernels (sim/crowds_kernel.py)
  against the numpy reference bit for bit: the nearest obstacle point (random grids, resolutions,
  origins, ties) and the whole step from random crowd states (1..20 walkers, walls near, the robot
  seen or not, with and without the random force); a patrolling walker turns back at the first
  step within the waypoint radius of its end (its farthest point by hand, reference and compiled);
  the robot's repulsion is scaled by robot_factor and the walkers' by ped_factor (unlike values, by
  hand, reference and compiled);
* ORCA: one step by hand (no constraint binds: the preferred velocity), two agents head-on never
  overlap;
* with ``sees_robot: true`` a pedestrian walking at a stopped robot goes round it, with false it
  walks into it (both reactive models);
* config: the mapping form, its errors (one line naming the key), the missing pyrvo line; random
  walkers by their criteria, drawn without touching the trial's generator, their walk check the
  same float compiled and in numpy; a trial is a pure function of its key (the same on any number
  of workers).
"""

from __future__ import annotations

import contextlib
import logging
import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from soadwa_cli import accel
from soadwa_cli.errors import InputError
from soadwa_cli.experiments.config import load_config
from soadwa_cli.grids.geometry import short_segment_clearance
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.sim import crowds
from soadwa_cli.sim.crowds import (LinearCrowd, OrcaCrowd, OrcaParams, SocialForceCrowd, SocialForceParams,
                                   capped, elliptical_repulsion, make_crowd_model, nearest_obstacle_points,
                                   obstacle_rectangles, obstacle_repulsion, orca_available)
from soadwa_cli.sim.world import Crowd, CrowdSpec, Pedestrian, World
from tests.limits import capped_address_space

needs_orca = pytest.mark.skipif(not orca_available(), reason="pyrvo missing")
DT = 0.1


@pytest.fixture(autouse=True, scope="module")
def _memory_cap():
    with capped_address_space(6 << 30):
        yield


def _open_world(peds, model="linear", params=None, sees_robot=True, wall=False, size=12) -> World:
    occ = np.zeros((size, size), bool)
    if wall:
        occ[0, :] = True  # squares y in [-0.5, 0.5]
    return World(GridMap(occ), np.zeros_like(occ), tuple(peds), CrowdSpec(model, sees_robot, params,
                                                                          np.random.SeedSequence(3)))


# ----------------------------------------------------------------------------- linear

def test_linear_through_the_interface_is_crowd_states_at():
    peds = (Pedestrian((6.0, 1.0), (2.0, 5.0), 0.6), Pedestrian((1.0, 1.0), (1.0, 4.0), 0.5, mode="once", offset_s=-3),
            Pedestrian((0.0, 0.0), (3.0, 4.0), 1.1, offset_s=2.5))
    world = _open_world(peds)
    model = make_crowd_model(world, DT)
    assert isinstance(model, LinearCrowd) and not model.reactive
    pos, vel = model.states_at_start()
    got = [(pos, vel)] + [model.advance(k, (0.0, 0.0), (0.0, 0.0), 0.3) for k in range(1, 400)]
    ref_pos, ref_vel = world.crowd.states_at(np.arange(400) * DT)
    np.testing.assert_array_equal(np.stack([g[0] for g in got]), ref_pos)
    np.testing.assert_array_equal(np.stack([g[1] for g in got]), ref_vel)
    assert not model.jumped.any()


def test_two_point_walkers_are_unchanged_beside_a_polyline():
    """The two-point walkers of a crowd that also holds a polyline (the gathered segments) give
    the numbers of Pedestrian.state (the old one-segment formula) bit for bit."""
    old = (Pedestrian((6.0, 1.0), (2.0, 5.0), 0.6, offset_s=0.3), Pedestrian((1.0, 1.0), (1.3, 4.0), 0.5, mode="once"))
    poly = Pedestrian((0.0, 0.0), (2.0, 1.0), 1.0, route=((0.0, 0.0), (2.0, 0.0), (2.0, 1.0)))
    times = np.linspace(-1.0, 40.0, 777)
    pos, vel = Crowd(old + (poly,)).states_at(times)
    for i, p in enumerate(old):
        ref_pos, ref_vel = p.state(times)
        np.testing.assert_array_equal(pos[:, i], ref_pos)
        np.testing.assert_array_equal(vel[:, i], ref_vel)


@pytest.mark.parametrize("mode, t, where, velocity", [
    ("turn_back", 2.5, (2.0, 0.5), (0.0, 1.0)),    # on the second leg
    ("turn_back", 3.5, (2.0, 0.5), (0.0, -1.0)),   # turned back at the end (3 m), 0.5 m back
    ("turn_back", 4.5, (1.5, 0.0), (-1.0, 0.0)),   # back on the first leg
    ("respawn", 3.5, (0.5, 0.0), (1.0, 0.0)),      # again from the start
    ("stop", 5.0, (2.0, 1.0), (0.0, 0.0)),         # stands at the end
    ("stop", -1.0, (0.0, 0.0), (0.0, 0.0)),        # before its start
])
def test_polyline_walks_by_hand(mode, t, where, velocity):
    p = Pedestrian((0.0, 0.0), (2.0, 1.0), 1.0, mode=mode, route=((0.0, 0.0), (2.0, 0.0), (2.0, 1.0)))
    pos, vel = p.state(t)
    np.testing.assert_allclose(pos, where, atol=1e-12)
    np.testing.assert_allclose(vel, velocity, atol=1e-12)


def test_linear_respawn_marks_the_jump_and_the_sweep_starts_there():
    world = _open_world([Pedestrian((1.0, 1.0), (3.0, 1.0), 1.0, mode="respawn")])  # a lap every 2 s
    model = make_crowd_model(world, DT)
    prev, _ = model.states_at_start()
    jumps = []
    for k in range(1, 65):
        pos, _ = model.advance(k, (9.0, 9.0), (0.0, 0.0), 0.3)
        if model.jumped.any():
            jumps.append(k)
            np.testing.assert_array_equal(model.sweep_start(prev, pos), pos)
        else:
            assert model.sweep_start(prev, pos) is prev
        prev = pos
    assert jumps == [20, 40, 60]


# ----------------------------------------------------------------------------- social force

@pytest.fixture(scope="module")
def pysf(tmp_path_factory):
    logging.disable(logging.DEBUG)  # pysocialforce logs at import
    # its import opens a log file, file.log, in the working folder: a temporary one, not the checkout
    with contextlib.chdir(tmp_path_factory.mktemp("pysocialforce")):
        pytest.importorskip("pysocialforce")
        from pysocialforce import forces, potentials, scene
        from pysocialforce.utils import stateutils
    return potentials, scene, stateutils, forces


# x, y, vx, vy, goal x, goal y: two pedestrians passing each other, a wall along y = 1.5
STATE = np.array([[1.0, 2.0, 0.5, 0.1, 6.0, 2.5], [2.2, 2.4, -0.4, 0.0, -3.0, 2.0]])


def test_pedestrian_repulsion_is_pysocialforces(pysf):
    """The elliptical potential's force with the field of view, as PedRepulsiveForce computes it
    (its grad_r_ab passes a tuple where it means the directions, so its value_r_ab is used with
    the same forward differences)."""
    potentials = pysf[0]
    pot = potentials.PedPedPotential(1.0, v0=2.1, sigma=0.3)
    # its stateutils' r_ab, speeds and desired directions in numpy (they are numba functions that
    # compile for seconds without a cache)
    goal = STATE[:, 4:6] - STATE[:, :2]
    e = goal / np.linalg.norm(goal, axis=-1)[:, None]
    r_ab, speeds = STATE[:, None, :2] - STATE[None, :, :2], np.linalg.norm(STATE[:, 2:4], axis=-1)
    v = pot.value_r_ab(r_ab, speeds, e)
    dvdx = (pot.value_r_ab(r_ab + np.array([[[1e-3, 0.0]]]), speeds, e) - v) / 1e-3
    dvdy = (pot.value_r_ab(r_ab + np.array([[[0.0, 1e-3]]]), speeds, e) - v) / 1e-3
    np.fill_diagonal(dvdx, 0.0)
    np.fill_diagonal(dvdy, 0.0)
    f_ab = -np.stack((dvdx, dvdy), axis=-1)
    from pysocialforce.fieldofview import FieldOfView
    w = FieldOfView(phi=100.0, out_of_view_factor=0.5)(e, -f_ab)[..., None]
    ref = 1.5 * np.sum(w * f_ab, axis=1)  # PedRepulsiveForce's factor
    pos = STATE[:, :2]
    ours = 1.5 * elliptical_repulsion(pos[:, None] - pos[None], np.linalg.norm(STATE[:, 2:4], axis=-1), e, e,
                                      ~np.eye(2, dtype=bool), 2.1, 0.3, 1.0, 1e-3, 100.0, 0.5)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
    assert np.abs(ref).max() > 0.05  # a real interaction


def test_wall_repulsion_and_desired_force_and_cap_are_pysocialforces(pysf):
    potentials, scene, _, forces = pysf
    env = scene.EnvState([(0.0, 5.0, 1.5, 1.5)], 10)  # a wall from (0, 1.5) to (5, 1.5), points 10 per m
    state7 = np.concatenate([STATE, np.full((2, 1), 0.5)], axis=1)
    space = potentials.PedSpacePotential(env.obstacles, u0=10, r=0.2)
    ref = np.sum(-1.0 * space.grad_r_aB(state7), axis=1)
    closest = STATE[:, :2] - space.r_aB(state7)[:, 0]
    ours = obstacle_repulsion(STATE[:, :2], closest, np.ones(2, bool), 10.0, 0.2, 1e-3)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
    # the goal-attractive force (v0 e - v) / tau: pysocialforce's GoalAttractiveForce on a
    # pedestrian state in numpy (its PedState computes the same with numba functions that compile
    # for seconds), v0 our preferred speed where pysocialforce's is the speed at t = 0
    goal = STATE[:, 4:6] - STATE[:, :2]
    e = goal / np.linalg.norm(goal, axis=-1)[:, None]
    v0 = np.array([0.6, 0.9])
    f = forces.GoalAttractiveForce()
    f.peds, f.factor = _Peds(e, v0, STATE[:, 2:4], 0.5), 1.0
    world = _open_world([Pedestrian((1.0, 2.0), (6.0, 2.5), 0.6), Pedestrian((2.2, 2.4), (-3.0, 2.0), 0.9)],
                        "social_force", SocialForceParams(noise_std=0.0), sees_robot=False)
    model = make_crowd_model(world, DT)
    model.vel = STATE[:, 2:4].copy()  # moving as in STATE (the walk starts standing)
    np.testing.assert_allclose(model.forces(0.0, np.zeros(2), np.zeros(2))["desired"], f._get_force(),
                               rtol=0, atol=1e-12)
    wild = np.array([[3.0, 4.0], [0.1, 0.0], [0.0, 0.0]])
    np.testing.assert_array_equal(capped(wild, np.array([1.0, 1.0, 1.0])),
                                  scene.PedState.capped_velocity(wild, np.array([1.0, 1.0, 1.0])))


class _Peds:
    """The part of pysocialforce's PedState that GoalAttractiveForce reads."""

    def __init__(self, e, v0, vel, tau):
        self._e, self.initial_speeds, self._vel, self._tau = e, v0, vel, tau

    def tau(self):
        return np.full((len(self._e), 1), self._tau)

    def desired_directions(self):
        return self._e

    def vel(self):
        return self._vel


def test_the_nearest_obstacle_point_is_found_in_a_window():
    occ = np.zeros((10, 10), bool)
    occ[0, :] = True
    occ[4, 7] = True
    grid = GridMap(occ)
    closest, found = nearest_obstacle_points(grid, np.array([[3.0, 1.5], [7.2, 5.9], [3.0, 6.0]]), 2.0)
    np.testing.assert_allclose(closest[0], [3.0, 0.5])  # the wall row's square top
    np.testing.assert_allclose(closest[1], [7.2, 4.5])  # the single cell's top edge
    assert found.tolist() == [True, True, False]  # nothing within 2 m of (3, 6)


@pytest.mark.parametrize("seed, res", [(0, 1.0), (1, 0.25), (2, 0.05)])
def test_the_nearest_obstacle_point_is_the_brute_force_one(seed, res):
    """The windows find what a scan of every occupied square finds (points on and off the map)."""
    rng = np.random.default_rng(seed)
    grid = GridMap(rng.random((40, 30)) < 0.08, resolution=res, origin=(0.3, -0.2))
    xmin, xmax, ymin, ymax = grid.bounds
    pts = np.column_stack([rng.uniform(xmin - 1, xmax + 1, 300), rng.uniform(ymin - 1, ymax + 1, 300)])
    reach = 4 * res
    closest, found = nearest_obstacle_points(grid, pts, reach)
    ys, xs = np.nonzero(grid.occupancy)
    cx, cy = grid.origin[0] + xs * res, grid.origin[1] + ys * res
    for p, c, f in zip(pts, closest, found):
        q = np.column_stack([np.clip(p[0], cx - res / 2, cx + res / 2), np.clip(p[1], cy - res / 2, cy + res / 2)])
        d = np.hypot(*(q - p).T)
        assert f == (d.min() <= reach)
        if f:
            assert math.isclose(float(np.hypot(*(c - p))), float(d.min()), rel_tol=0, abs_tol=1e-12)


def _bits(a):
    """The float64 bits of `a` (so that -0.0 differs from 0.0 and NaN equals itself)."""
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


@pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set")
@pytest.mark.parametrize("seed, res, origin", [(0, 1.0, (0.0, 0.0)), (1, 0.25, (0.3, -0.2)), (2, 0.05, (-1.0, 2.5)),
                                               (3, 0.1, (0.05, 0.05)), (4, 0.5, (-3.25, 0.75))])
@pytest.mark.kernel_contract
def test_the_nearest_obstacle_kernel_is_the_reference(seed, res, origin):
    """crowds_kernel.nearest_obstacle_points gives the numpy reference's floats bit for bit: random
    grids and points on and off the map, at several resolutions and origins, and ties (points on
    cell centres, edges and corners, and midway between two occupied squares)."""
    from soadwa_cli.sim import crowds_kernel

    rng = np.random.default_rng(seed)
    grid = GridMap(rng.random((40, 30)) < rng.uniform(0.03, 0.2), resolution=res, origin=origin)
    xmin, xmax, ymin, ymax = grid.bounds
    rand = np.column_stack([rng.uniform(xmin - 1, xmax + 1, 300), rng.uniform(ymin - 1, ymax + 1, 300)])
    cells = np.column_stack([rng.integers(-2, 32, 300), rng.integers(-2, 42, 300)]).astype(float)
    on_grid = np.array(origin) + res * (cells + rng.choice([0.0, 0.5, -0.5, 0.25, 1.0], size=(300, 2)))
    pts = np.vstack([rand, on_grid])
    for reach in (2.0, 3.3 * res, 0.0):
        ref_c, ref_f = nearest_obstacle_points(grid, pts, reach)
        got_c, got_f = crowds_kernel.nearest_obstacle_points(np.ascontiguousarray(grid.occupancy), res, origin[0],
                                                             origin[1], pts, reach)
        np.testing.assert_array_equal(_bits(got_c), _bits(ref_c))
        np.testing.assert_array_equal(got_f, ref_f)
    # a tie by construction: a point midway between two occupied squares takes the first (lower row)
    occ = np.zeros((5, 5), bool)
    occ[1, 2] = occ[3, 2] = True
    tie = np.array([[2.0, 2.0]])
    ref_c, _ = nearest_obstacle_points(GridMap(occ), tie, 2.0)
    got_c, _ = crowds_kernel.nearest_obstacle_points(occ, 1.0, 0.0, 0.0, tie, 2.0)
    np.testing.assert_array_equal(got_c, [[2.0, 1.5]])
    np.testing.assert_array_equal(_bits(got_c), _bits(ref_c))


def _random_crowd(seed: int, n: int, sees: bool, noise: bool, monkeypatch, compiled: bool):
    """A social force crowd of n walkers on a random 20 x 16 map with walls (res 0.5), in a random
    state: positions near the walls and each other, random velocities, some standing (done or not
    yet started); the same for both `compiled` values."""
    rng = np.random.default_rng(seed)
    occ = rng.random((16, 20)) < 0.08
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    grid = GridMap(occ, resolution=0.5, origin=(-0.25, 0.25))
    peds = []
    for i in range(n):
        a = rng.uniform([0.5, 0.8], [9.0, 7.5])
        b = rng.uniform([0.5, 0.8], [9.0, 7.5])
        mode = ("patrol", "respawn", "once")[i % 3]
        peds.append(Pedestrian(tuple(a), tuple(b), float(rng.uniform(0.0, 1.4)), 0.3, mode=mode,
                               offset_s=float(rng.choice([0.0, -3.0, 2.0]))))
    params = SocialForceParams(noise_std=0.05 if noise else 0.0)
    world = World(grid, np.zeros_like(occ), tuple(peds), CrowdSpec("social_force", sees, params,
                                                                   np.random.SeedSequence(seed)))
    monkeypatch.setattr(accel, "loop_compiled", lambda: compiled)
    model = make_crowd_model(world, DT)
    assert model.compiled == compiled
    model.pos = rng.uniform([0.0, 0.5], [9.5, 7.9], (n, 2))
    if n > 1:
        model.pos[1] = model.pos[0] + rng.normal(0, 0.05, 2)  # two walkers almost on top of each other
    model.vel = rng.normal(0.0, 0.6, (n, 2)) * (rng.random((n, 1)) < 0.8)  # some stand still
    model.done[:] = rng.random(n) < 0.2
    return model, rng


@pytest.mark.kernel_contract
@pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set")
@pytest.mark.parametrize("n", [1, 2, 3, 7, 8, 9, 16, 20])
@pytest.mark.parametrize("sees, noise", [(True, True), (False, True), (True, False)])
def test_the_compiled_social_force_step_is_the_reference(monkeypatch, n, sees, noise):
    """From random crowd states (walls near, 1..20 walkers: the sums over b below and from 8
    elements, with and without the robot seen, with and without the random force), the compiled
    step's positions, velocities and total force are the reference's bits, step after step."""
    for seed in range(3):
        ref, rng = _random_crowd(seed * 100 + n, n, sees, noise, monkeypatch, False)
        com, _ = _random_crowd(seed * 100 + n, n, sees, noise, monkeypatch, True)
        np.testing.assert_array_equal(_bits(com.pos), _bits(ref.pos))
        for k in range(1, 6):
            robot = rng.uniform([0.0, 0.0], [10.0, 8.0])
            robot_vel = rng.normal(0, 0.5, 2) if k % 3 else np.zeros(2)
            radius = float(rng.uniform(0.1, 0.4))
            if not noise:  # the total force too (the random one is added after)
                total = sum(ref.forces((k - 1) * DT, robot, robot_vel, radius).values())
                before = (com.pos.copy(), com.vel.copy())
                force = com._step_compiled((k - 1) * DT, robot, robot_vel, radius)
                np.testing.assert_array_equal(_bits(force), _bits(total))
                com.pos, com.vel = before
            got = com.advance(k, robot, robot_vel, radius)
            want = ref.advance(k, robot, robot_vel, radius)
            for g, w, name in zip(got, want, ("positions", "velocities")):
                np.testing.assert_array_equal(_bits(g), _bits(w), err_msg=f"{name}, seed {seed}, step {k}")
            assert np.array_equal(com.target, ref.target) and np.array_equal(com.done, ref.done)


def _b(r, speed_b, e_b, step=1.0):
    """b of the ellipse for a separation r (2,), by hand."""
    s = step * speed_b
    q = (r[0] - s * e_b[0], r[1] - s * e_b[1])
    return 0.5 * math.sqrt((math.hypot(*r) + math.hypot(*q)) ** 2 - s * s)


def _ped_force(r, speed_b, e_b, e_a, d=1e-3, factor=1.5):
    v = lambda rr: 2.1 * math.exp(-_b(rr, speed_b, e_b) / 0.3)  # noqa: E731
    f = (-(v((r[0] + d, r[1])) - v(r)) / d, -(v((r[0], r[1] + d)) - v(r)) / d)
    in_sight = -(e_a[0] * f[0] + e_a[1] * f[1]) > math.hypot(*f) * math.cos(math.radians(100))
    w = 1.0 if in_sight else 0.5
    return factor * w * f[0], factor * w * f[1]


def _wall_force(dist, d=1e-3):
    u = lambda x, y: 10 * math.exp(-math.hypot(x, y) / 0.2)  # noqa: E731
    return -(u(d, dist) - u(0, dist)) / d, -(u(0, dist + d) - u(0, dist)) / d


def test_one_social_force_step_by_hand():
    """A walks +x at 0.5 m/s (its preferred speed: no desired force), B stands and wants to go +y
    at 0.8 m/s; both 1 m above a wall; the robot far away, no noise. Forces, velocity and position
    after one step from the formulas, written out here by hand."""
    a = Pedestrian((2.5, 1.5), (9.0, 1.5), 0.5, offset_s=1.0)  # at t = 0: (3, 1.5), walking 0.5 m/s
    b = Pedestrian((6.0, 1.5), (6.0, 5.0), 0.8)  # at t = 0: (6, 1.5), standing
    world = _open_world([a, b], "social_force", SocialForceParams(noise_std=0.0), sees_robot=False, wall=True)
    model = make_crowd_model(world, DT)
    assert isinstance(model, SocialForceCrowd)
    forces = model.forces(0.0, np.array([50.0, 50.0]), np.zeros(2))
    np.testing.assert_allclose(forces["desired"], [[0.0, 0.0], [0.0, 0.8 / 0.5]], atol=1e-12)
    f_a = _ped_force((-3.0, 0.0), 0.0, (0.0, 1.0), (1.0, 0.0))  # on A from B (B stands: b = |r|)
    f_b = _ped_force((3.0, 0.0), 0.5, (1.0, 0.0), (0.0, 1.0))  # on B from A (A walks towards it)
    np.testing.assert_allclose(forces["pedestrians"], [f_a, f_b], rtol=0, atol=1e-12)
    wall = _wall_force(1.0)  # both: the wall's nearest point 1 m below
    np.testing.assert_allclose(forces["obstacles"], [wall, wall], rtol=0, atol=1e-12)
    total = [[f_a[0] + wall[0], f_a[1] + wall[1]], [f_b[0] + wall[0], 1.6 + f_b[1] + wall[1]]]
    v = np.array([[0.5, 0.0], [0.0, 0.0]]) + DT * np.array(total)
    v *= np.minimum(1.0, 1.3 * np.array([0.5, 0.8]) / np.hypot(*v.T))[:, None]
    pos, vel = model.advance(1, (50.0, 50.0), (0.0, 0.0), 0.3)
    np.testing.assert_allclose(vel, v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pos, np.array([[3.0, 1.5], [6.0, 1.5]]) + DT * v, rtol=0, atol=1e-12)


def test_the_random_force_is_seeded():
    peds = [Pedestrian((1.0, 5.0), (9.0, 5.0), 0.8)]

    def track(seed):
        world = World(GridMap(np.zeros((10, 10), bool)), np.zeros((10, 10), bool), tuple(peds),
                      CrowdSpec("social_force", True, SocialForceParams(noise_std=0.3), np.random.SeedSequence(seed)))
        m = make_crowd_model(world, DT)
        return np.stack([m.advance(k, (0.0, 0.0), (0.0, 0.0), 0.3)[0] for k in range(1, 30)])

    np.testing.assert_array_equal(track(1), track(1))
    assert np.abs(track(1) - track(2)).max() > 1e-3


COMPILED = [False, pytest.param(True, marks=pytest.mark.skipif(not accel.numba_available(),
                                                              reason="numba missing or SOADWA_REFERENCE set"))]


@pytest.mark.parametrize("compiled", COMPILED)
def test_a_social_force_walker_turns_back_where_its_end_is_reached(monkeypatch, compiled):
    """A social force walker patrolling (2, 6) <-> (8, 6) at 1 m/s (no noise, the robot far away)
    turns back at the first step that ends within ``waypoint_radius_m`` of an end: from then on it
    heads for the other end, relaxing from its speed s (about v0) to -v0 with tau (s' = s + dt
    (-v0 - s) / tau), so its farthest point is that step's position plus the distance of that
    relaxation while s > 0 (0.0904 m from v0), at both ends and on every lap: it never gets
    nearer than 0.3 - 0.0904 m to an end. A walker that kept its old target one step longer would
    go 0.1 m farther. In the numpy reference and in the compiled step."""
    monkeypatch.setattr(accel, "loop_compiled", lambda: compiled)
    p = SocialForceParams(noise_std=0.0)
    ped = Pedestrian((2.0, 6.0), (8.0, 6.0), 1.0, mode="patrol")
    model = make_crowd_model(_open_world([ped], "social_force", p, size=13), DT)
    assert model.compiled == compiled
    track = [model.advance(k, (50.0, 50.0), (0.0, 0.0), 0.3) for k in range(1, 201)]  # 20 s
    pos, vel = np.array([t[0][0] for t in track]), np.array([t[1][0] for t in track])
    np.testing.assert_array_equal(pos[:, 1], 6.0)
    x, vx = pos[:, 0], vel[:, 0]

    def overshoot(speed):  # the way on after the switch at `speed`, by hand
        way = 0.0
        while True:
            speed = speed + DT * (-ped.speed - speed) / p.tau_s
            if speed <= 0:
                return way
            way += DT * speed

    assert overshoot(1.0) == pytest.approx(0.0904)
    # the laps: out to 8 (steps up to 100), back to 2 (to 160), out again
    for lo, hi, end in ((0, 100, 8.0), (100, 160, 2.0), (160, 200, 8.0)):
        side = 1.0 if end > 5 else -1.0
        k = lo + int(np.argmax(np.abs(x[lo:hi] - end) < p.waypoint_radius_m))  # the first step within the radius
        farthest = side * max(side * x[lo:hi])
        assert abs(farthest - end) > p.waypoint_radius_m - overshoot(1.0) - 1e-6, (lo, end)
        assert farthest == pytest.approx(x[k] + side * overshoot(side * vx[k]), abs=1e-9), (lo, end)
    assert x[-1] < x.max()  # at 20 s it had turned back a second time


@pytest.mark.parametrize("compiled", COMPILED)
def test_the_robot_repulsion_is_scaled_by_robot_factor_and_the_walkers_by_ped_factor(monkeypatch, compiled):
    """With ``robot_factor`` (4) unlike ``ped_factor`` (0.5): two walkers (A at (3, 6) walking +x
    at 0.8 m/s, B at (4, 7) walking +y at 0.5 m/s, both at their preferred velocity: no desired
    force) and a standing robot (4, 5.2) of radius 0.3 that they see, no walls, no noise. The
    repulsion on each walker is ped_factor x the other walker's plus robot_factor x the robot's
    (its separation from the robot disc's edge), each written out by hand; in the numpy reference
    (``forces``) and in the compiled step (its total force)."""
    monkeypatch.setattr(accel, "loop_compiled", lambda: compiled)
    p = SocialForceParams(noise_std=0.0, ped_factor=0.5, robot_factor=4.0)
    a = Pedestrian((2.0, 6.0), (11.0, 6.0), 0.8, offset_s=1.25)  # at t = 0: (3, 6), walking
    b = Pedestrian((4.0, 6.5), (4.0, 11.0), 0.5, offset_s=1.0)  # at t = 0: (4, 7), walking
    model = make_crowd_model(_open_world([a, b], "social_force", p, size=13), DT)
    assert model.compiled == compiled
    robot, radius = np.array([4.0, 5.2]), 0.3

    def edge(r):  # the separation from the robot disc's edge
        d = math.hypot(*r)
        return r[0] * (d - radius) / d, r[1] * (d - radius) / d

    def on(r_other, speed_other, e_other, r_robot, e_self):
        f_ped = _ped_force(r_other, speed_other, e_other, e_self, factor=p.ped_factor)
        f_rob = _ped_force(edge(r_robot), 0.0, (0.0, 0.0), e_self, factor=p.robot_factor)
        assert math.hypot(*f_rob) > 1e-3 and math.hypot(*f_ped) > 1e-3  # both terms count here
        return f_ped[0] + f_rob[0], f_ped[1] + f_rob[1]

    want = [on((-1.0, -1.0), 0.5, (0.0, 1.0), (-1.0, 0.8), (1.0, 0.0)),  # on A
            on((1.0, 1.0), 0.8, (1.0, 0.0), (0.0, 1.8), (0.0, 1.0))]  # on B
    if compiled:
        got = model._step_compiled(0.0, robot, np.zeros(2), radius)  # desired and walls: 0
    else:
        forces = model.forces(0.0, robot, np.zeros(2), radius)
        np.testing.assert_array_equal(forces["desired"], 0.0)
        np.testing.assert_array_equal(forces["obstacles"], 0.0)
        got = forces["pedestrians"]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- ORCA

@needs_orca
def test_one_orca_step_by_hand():
    """Far apart and walking apart, 4.5 m from a wall (in the box: margin 5 m): no ORCA line binds, so each agent takes its
    preferred velocity (0.5 m/s along its way); RVO2 computes in float32."""
    a = Pedestrian((1.5, 5.0), (9.0, 5.0), 0.5, offset_s=1.0)  # at (2, 5) walking +x
    b = Pedestrian((8.0, 7.5), (8.0, 11.0), 0.5, offset_s=1.0)  # at (8, 8) walking +y
    world = _open_world([a, b], "orca", OrcaParams(obstacle_margin_m=5.0, noise_std=0.0), sees_robot=False,
                        wall=True)
    model = make_crowd_model(world, DT)
    assert isinstance(model, OrcaCrowd) and model.rectangles == [(0, 0, 11, 0)]  # the wall (within 5 m)
    pos, vel = model.advance(1, (50.0, 50.0), (0.0, 0.0), 0.3)
    np.testing.assert_allclose(vel, [[0.5, 0.0], [0.0, 0.5]], atol=1e-6)
    np.testing.assert_allclose(pos, [[2.05, 5.0], [8.0, 8.05]], atol=1e-6)


@needs_orca
def test_orca_agents_head_on_never_overlap():
    peds = [Pedestrian((1.0, 5.0), (11.0, 5.0), 1.0, mode="once"), Pedestrian((11.0, 5.0), (1.0, 5.0), 1.0, mode="once")]
    model = make_crowd_model(_open_world(peds, "orca", OrcaParams(), sees_robot=False, size=13), DT)
    gaps, track = [], []
    for k in range(1, 200):
        pos, _ = model.advance(k, (50.0, 50.0), (0.0, 0.0), 0.3)
        gaps.append(math.hypot(*(pos[0] - pos[1])) - 0.6)
        track.append(pos)
    assert min(gaps) > 0.0
    assert track[-1][0][0] > 9.0 and track[-1][1][0] < 3.0  # they passed each other


def test_orca_walls_are_merged_rectangles():
    occ = np.zeros((6, 8), bool)
    occ[1:4, 2:5] = True  # a 3 x 3 block: one rectangle
    occ[5, 0:2] = True
    occ[2, 7] = True
    rects = obstacle_rectangles(occ, 0, 7, 0, 5)
    assert sorted(rects) == sorted([(2, 1, 4, 3), (7, 2, 7, 2), (0, 5, 1, 5)])
    covered = np.zeros_like(occ)
    for x0, y0, x1, y1 in rects:
        covered[y0:y1 + 1, x0:x1 + 1] = True
    np.testing.assert_array_equal(covered, occ)


# ----------------------------------------------------------------------------- the robot

MODELS = ["social_force", pytest.param("orca", marks=needs_orca)]


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("sees", [True, False])
def test_a_pedestrian_goes_round_a_stopped_robot_it_sees(model, sees):
    """A walker heading straight at a robot standing in its way: seeing it, it goes round (never
    touching); not seeing it, it walks into it."""
    robot, robot_radius = np.array([6.0, 6.0]), 0.3
    ped = Pedestrian((1.0, 6.0), (11.0, 6.0), 0.8, mode="once")
    params = SocialForceParams() if model == "social_force" else OrcaParams()
    m = make_crowd_model(_open_world([ped], model, params, sees_robot=sees, size=13), DT)
    gaps, xs = [], []
    for k in range(1, 300):
        pos, _ = m.advance(k, tuple(robot), (0.0, 0.0), robot_radius)
        gaps.append(float(np.hypot(*(pos[0] - robot))) - robot_radius - ped.radius)
        xs.append(pos[0][0])
    if sees:
        assert min(gaps) > 0.0
        assert xs[-1] > 9.0  # it got past
    else:
        assert min(gaps) < 0.0


# ----------------------------------------------------------------------------- config

BASE = {"name": "crowd_case", "trials": 2, "algorithms": ["soa_dwa"],
        "scenarios": [{"name": "s", "kind": "dynamic_unknown", "map": {"file": "scenario1"}, "start": [0, 0],
                       "goal": [29, 29]}]}


def _config(tmp_path, pedestrians, **extra):
    data = yaml.safe_load(yaml.safe_dump(BASE))
    data["scenarios"][0]["pedestrians"] = pedestrians
    data["scenarios"][0].update(extra)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_config(path)


def test_the_list_form_is_linear_and_unchanged(tmp_path):
    cfg = _config(tmp_path, [{"a": [6.0, 1.0], "b": [2.0, 5.0], "speed": 0.6, "mode": "once"}])
    sc = cfg.scenarios[0]
    assert sc.crowd is None and sc.crowd_config.model == "linear" and sc.pedestrians[0].end == "stop"


def test_the_mapping_form(tmp_path):
    cfg = _config(tmp_path, {"model": "social_force", "sees_robot": False, "at_end": "respawn",
                             "walkers": [{"a": [6.0, 1.0], "b": [2.0, 5.0]},
                                         {"waypoints": [[19.5, 12.5], [14.5, 17.5], [14.5, 20.0]], "mode": "once"}],
                             "random": {"count": 3, "speed": [0.5, 0.9]}, "params": {"tau_s": 0.4}})
    sc = cfg.scenarios[0]
    crowd = sc.crowd_config
    assert (crowd.model, crowd.sees_robot, crowd.at_end, crowd.random.count) == ("social_force", False, "respawn", 3)
    assert crowd.params == SocialForceParams(tau_s=0.4)
    assert [p.end for p in sc.pedestrians] == ["respawn", "stop"]  # the mapping's at_end; a walker's own mode
    assert sc.pedestrians[1].points[-1] == (14.5, 20.0)


@pytest.mark.parametrize("pedestrians, mention", [
    ({"model": "crowdsim"}, "key 'scenarios[0].pedestrians.model': expected one of"),
    ({"modle": "orca"}, "unknown key 'scenarios[0].pedestrians.modle'"),
    ({"at_end": "vanish"}, "key 'scenarios[0].pedestrians.at_end'"),
    ({"sees_robot": "yes"}, "key 'scenarios[0].pedestrians.sees_robot'"),
    ({"model": "social_force", "params": {"tau_s": -1}}, "key 'scenarios[0].pedestrians.params.tau_s': must be >="),
    ({"model": "social_force", "params": {"neighbor_dist_m": 3}}, "unknown key 'scenarios[0].pedestrians.params.neighbor"),
    ({"model": "social_force", "params": {"noise_std": float("nan")}}, "pedestrians.params.noise_std': must be a finite"),
    ({"params": {"tau_s": 1}}, "key 'scenarios[0].pedestrians.params': model linear has no parameters"),
    ({"walkers": [{"a": [6.0, 1.0]}]}, "key 'scenarios[0].pedestrians.walkers[0]': give 'a' and 'b'"),
    ({"walkers": [{"a": [1, 1], "b": [2, 2], "waypoints": [[1, 1], [2, 2]]}]}, "walkers[0]': give either"),
    ({"walkers": [{"waypoints": [[1, 1], [99, 2]]}]}, "scenarios[0].pedestrians.walkers[0].waypoints[1]: point"),
    ({"walkers": [{"a": [1, 1], "b": [2, 2], "speed": -1}]}, "key 'scenarios[0].pedestrians.walkers[0].speed'"),
    ({"random": {"count": 2, "speed": [1.0, 0.5]}}, "key 'scenarios[0].pedestrians.random': 'speed'"),
    ({"random": {"count": 2, "speed": [float("inf"), 0.5]}}, "pedestrians.random.speed[0]': must be a finite"),
    ({"random": {"cnt": 2}}, "unknown key 'scenarios[0].pedestrians.random.cnt'"),
])
def test_bad_pedestrian_keys_are_one_line_naming_the_key(tmp_path, pedestrians, mention):
    with pytest.raises(InputError) as info:
        _config(tmp_path, pedestrians)
    message = str(info.value)
    assert mention in message and "\n" not in message, message


def test_crowd_is_no_user_key(tmp_path):
    with pytest.raises(InputError, match=r"unknown key 'scenarios\[0\]\.crowd'"):
        _config(tmp_path, [], crowd={"model": "orca"})


def test_orca_without_pyrvo_is_refused_at_validation(tmp_path, monkeypatch):
    monkeypatch.setattr(crowds, "orca_available", lambda: False)
    with pytest.raises(InputError) as info:
        _config(tmp_path, {"model": "orca"})
    assert "key 'scenarios[0].pedestrians.model': model orca needs pyrvo: pip install 'soadwa[crowds]'" in str(info.value)


def test_bad_input_exits_2(tmp_path):
    from cli_in_process import main_in_process

    data = yaml.safe_load(yaml.safe_dump(BASE))
    data["scenarios"][0]["pedestrians"] = {"model": "social_force", "params": {"tau_s": 0}}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(data))
    code, out, err = main_in_process(["run", str(path), "--out", str(tmp_path / "res")])
    assert code == 2 and "pedestrians.params.tau_s" in err, (out, err)


# ----------------------------------------------------------------------------- random walkers, seeds

def _setup(cfg, trial=0):
    from soadwa_cli.experiments.runner import trial_seed_sequence
    from soadwa_cli.sim.scenario import build_episode_setup, global_plan, scenario_map

    sc = cfg.scenarios[0]
    rng = np.random.default_rng(trial_seed_sequence(cfg.base_seed, 1, 0, cfg.trials, trial))
    grid = scenario_map(cfg, sc, rng)
    setup = build_episode_setup(cfg, sc, grid, rng, lambda m: global_plan(cfg, sc, grid, m, cfg.global_planner))
    return setup, rng


def test_random_walkers_follow_their_criteria_and_leave_the_trial_draws_alone(tmp_path):
    walker = {"a": [6.0, 1.0], "b": [2.0, 5.0], "speed": 0.6}
    plain = _config(tmp_path, [walker])
    spec = {"count": 6, "speed": [0.5, 0.9], "min_start_distance_m": 4.0, "min_length_m": 3.0, "radius": 0.35}
    rich = _config(tmp_path, {"model": "social_force", "walkers": [walker], "random": spec})
    (s0, rng0), (s1, rng1) = _setup(plain), _setup(rich)
    assert s0.start == s1.start  # the heading: drawn from the trial generator
    assert s1.world.pedestrians[0] == replace(s0.world.pedestrians[0], mode="turn_back")  # speed, offset
    assert rng0.random() == rng1.random()  # nothing more was drawn from it
    randoms = s1.world.pedestrians[1:]
    assert len(randoms) == 6
    start = np.array([s1.start.x, s1.start.y])
    truth = s1.world.truth
    for p in randoms:
        a, b = np.array(p.a), np.array(p.b)
        assert np.hypot(*(a - start)) >= 4.0 and np.hypot(*(b - a)) >= 3.0 and 0.5 <= p.speed <= 0.9
        assert short_segment_clearance(truth, a, b, 1.0) >= 0.35
    again, _ = _setup(rich)
    assert again.world.pedestrians == s1.world.pedestrians  # seeded
    other, _ = _setup(rich, trial=1)
    assert other.world.pedestrians[1:] != randoms


needs_numba = pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set")


@needs_numba
@pytest.mark.parametrize("seed, res, origin", [(0, 1.0, (0.0, 0.0)), (1, 0.25, (0.3, -0.2)), (2, 0.05, (-1.0, 2.5)),
                                               (3, 0.5, (0.25, 0.25))])
@pytest.mark.kernel_contract
def test_the_walk_check_is_the_same_compiled(monkeypatch, seed, res, origin):
    """random_walkers' clearance check of a drawn walk (pieces of CLEARANCE_PIECE_M): the compiled
    clearance (scenario._walk_clearance, and _WalkCheck as random_walkers calls it) gives the very
    float of the numpy reference, on random maps, for walks between cell
    centres (as drawn: axis-parallel and diagonal ones among them), long and short, near the edge."""
    from soadwa_cli.sim import scenario

    rng = np.random.default_rng(seed)
    grid = GridMap(rng.random((60, 45)) < 0.06, resolution=res, origin=origin)
    free = np.flatnonzero(~grid.occupancy.ravel())
    cells = rng.choice(free, size=(150, 2))
    walks = [(np.array(grid.cell_to_world((int(i % grid.width), int(i // grid.width)))),
              np.array(grid.cell_to_world((int(j % grid.width), int(j // grid.width))))) for i, j in cells]
    walks += [(a, a + np.array([0.0, 7 * res])) for a, _ in walks[:10]] + [(a, a + 5 * res) for a, _ in walks[10:20]]
    radii = rng.uniform(0.1, 0.6, len(walks)) * res / 0.25
    monkeypatch.setattr(accel, "numba_available", lambda: False)
    ref = [scenario._walk_clearance(grid, a, b, r) for (a, b), r in zip(walks, radii)]
    monkeypatch.undo()
    got = [scenario._walk_clearance(grid, a, b, r) for (a, b), r in zip(walks, radii)]
    assert got == ref
    # random_walkers' own check (the map's arrays and the pieces' fractions made once): the same floats
    assert [scenario._WalkCheck(grid, r).clearance(a, b) for (a, b), r in zip(walks, radii)] == ref
    kept = [g >= r for g, r in zip(got, radii)]
    assert 0 < sum(kept) < len(kept)  # both decisions occur
    # its decision, each piece searched only until a square closer than the radius: the same
    assert [scenario._WalkCheck(grid, r).clear(*a, *b) for (a, b), r in zip(walks, radii)] == kept


@pytest.mark.kernel_contract
@needs_numba
def test_random_walkers_are_the_same_compiled(monkeypatch, tmp_path):
    """The same walkers, drawn with the compiled and the reference walk check."""
    spec = {"count": 8, "speed": [0.5, 0.9], "min_start_distance_m": 2.0, "min_length_m": 3.0, "radius": 0.35}
    cfg = _config(tmp_path, {"model": "social_force", "random": spec})
    monkeypatch.setattr(accel, "numba_available", lambda: False)
    ref = _setup(cfg)[0].world.pedestrians
    monkeypatch.undo()
    assert _setup(cfg)[0].world.pedestrians == ref


def test_a_reactive_trial_is_a_pure_function_of_its_key(tmp_path):
    """The same rows whatever ran before in the process (so on any number of workers)."""
    from soadwa_cli.experiments.runner import TIMING_COLUMNS, TrialKey, run_trial

    cfg = _config(tmp_path, {"model": "social_force", "at_end": "respawn",
                             "walkers": [{"a": [6.0, 1.0], "b": [2.0, 5.0], "speed": 0.6}],
                             "random": {"count": 2}})
    cfg = replace(cfg, algorithms=["dwa"])
    first = run_trial(cfg, TrialKey(0, 1)).rows
    run_trial(cfg, TrialKey(0, 0))
    again = run_trial(cfg, TrialKey(0, 1)).rows
    strip = lambda rows: [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]  # noqa: E731
    assert strip(first) == strip(again)


def test_a_reactive_collision_is_explained_from_the_recorded_track():
    """A walker that does not see the robot walks into it standing: the failure columns read its
    state at contact from the episode's track (not from the linear walk), and say "reactive"
    where the linear walk's timing would be."""
    from soadwa_cli.local_planning.dwa import Decision, DWAConfig, DWAPlanner
    from soadwa_cli.local_planning.guidance import GoalGuidance
    from soadwa_cli.robot import RobotConfig, RobotState
    from soadwa_cli.sim.episode import run_episode
    from soadwa_cli.sim.episode_record import SimulationConfig

    class Standing(DWAPlanner):
        def plan(self, state, obstacles, local_goal, segment_start):
            return Decision(0.0, 0.0, False, 1)

    world = _open_world([Pedestrian((1.0, 6.0), (11.0, 6.0), 0.8, mode="once")], "social_force",
                        SocialForceParams(), sees_robot=False, size=13)
    start, goal = RobotState(6.0, 6.0, 0.0), np.array([11.0, 11.0])
    ep = run_episode(world, start, goal, GoalGuidance(np.array([6.0, 6.0]), goal),
                     Standing(RobotConfig(), DWAConfig(), ("heading",)), SimulationConfig(max_time_s=30.0))
    assert ep.outcome.value == "collision" and ep.failure["collision_with"] == "pedestrian 0"
    vel = ep.crowd_velocities[-1, 0]
    assert ep.failure["pedestrian_speed_mps"] == round(float(np.hypot(*vel)), 4)
    assert ep.failure["pedestrian_began"] == "reactive" and ep.failure["pedestrian_walking_for_s"] is None
    assert "reactive model" in ep.failure["failure_detail"]
    linear = world.crowd.states(ep.times[-1])[1][0]
    assert abs(float(np.hypot(*linear)) - float(np.hypot(*vel))) > 1e-6  # the track is not the linear walk


def test_random_walkers_no_trial_could_place_are_refused_when_the_config_is_read(tmp_path):
    with pytest.raises(InputError) as info:
        _config(tmp_path, {"random": {"count": 1, "min_length_m": 100.0}})  # longer than the 30 x 30 map
    assert "key 'scenarios[0].pedestrians.random': no walk found for random walker 0" in str(info.value)


def test_the_article_scenarios_under_an_explicit_linear_model_give_the_same_trials(tmp_path):
    """Issue 15: with the default model the reproduction's trials do not change. Table 5's
    s1_dynamic_unknown as bundled (list form) and the same walkers under an explicit
    ``model: linear`` mapping give identical rows (timing aside), for DWA and SOA-DWA; the
    linear model itself is Crowd.states_at, the walks the loops used before
    (test_linear_through_the_interface_is_crowd_states_at)."""
    from soadwa_cli.experiments.runner import TIMING_COLUMNS, TrialKey, run_trial
    by_name = tmp_path / "by_name.yaml"  # the scenario library's entry, as table5_soa_dwa lists it
    by_name.write_text("name: by_name\ntrials: 2\nbase_seed: 2025\nalgorithms: [dwa, soa_dwa]\n"
                       "reference_algorithm: soa_dwa\nscenarios: [s1_dynamic_unknown]\n")
    bundled = load_config(by_name)
    sc = bundled.scenarios[0]
    data = {"name": "explicit", "trials": 2, "base_seed": bundled.base_seed, "algorithms": ["dwa", "soa_dwa"],
            "reference_algorithm": "soa_dwa",
            "scenarios": [{"name": sc.name, "kind": sc.kind, "map": {"file": "scenario1"}, "start": list(sc.start),
                           "goal": list(sc.goal),
                           "pedestrians": {"model": "linear", "walkers": [
                               {"a": list(p.a), "b": list(p.b), "speed": p.speed, "mode": p.mode}
                               for p in sc.pedestrians]}}]}
    path = tmp_path / "explicit.yaml"
    path.write_text(yaml.safe_dump(data))
    explicit = load_config(path)
    assert explicit.scenarios[0].crowd_config.model == "linear"
    strip = lambda rows: [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]  # noqa: E731
    for trial in (0, 1):
        assert strip(run_trial(bundled, TrialKey(0, trial)).rows) == strip(run_trial(explicit, TrialKey(0, trial)).rows)


@needs_orca
def test_orca_agents_carry_the_safety_space_and_keep_clear_of_a_slow_robot():
    """RVO2 gets every radius plus safety_space_m (CrowdNav's 0.01 m): without it ORCA lets a walker
    skim a slow robot exactly touching, and RVO2's float32 state puts the discs a hair inside each
    other (collisions the robot did nothing for)."""
    peds = [Pedestrian((1.0, 5.0), (11.0, 5.0), 1.0, mode="once")]
    model = make_crowd_model(_open_world(peds, "orca", OrcaParams(noise_std=0.0), sees_robot=True, size=13), DT)
    robot = np.array([6.0, 5.05])
    gaps = []
    for k in range(1, 160):
        robot = robot + DT * np.array([-0.05, 0.0])  # creeping towards the walker, as a hesitant DWA does
        pos, _ = model.advance(k, robot, (-0.05, 0.0), 0.3)
        gaps.append(math.hypot(*(pos[0] - robot)) - 0.6)
    assert model.sim.get_agent_radius(0) == pytest.approx(0.31, abs=1e-6)
    assert model.sim.get_agent_radius(model.robot_agent) == pytest.approx(0.31, abs=1e-6)
    assert min(gaps) > 0.005  # clear by about the margin (0.002 m without it in this staging)
