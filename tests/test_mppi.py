"""nav2's MPPI controller (local_planning/mppi.py, mppi_critics.py, mppi_kernel.py).

* the constructor's defaults are the table NAV2_PARAMETERS;
* every critic against a case worked out by hand from nav2's formula (src/critics/*.cpp), the
  costmap's inflation cost against 252 exp(-k (d - r)) truncated;
* the softmax weights and the control cost by hand; the Savitzky-Golay smoothing against
  scipy.signal.savgol_coeffs and a convolution by hand, with the history before the sequence;
* the polynomials cos / sin / exp against the C library's;
* closed loops of our own (the unicycle integrated at the control period, a straight global path):
  a seeded run is reproducible (same seed, same commands; another seed, others); the robot reaches
  the goal in free space and never leaves the velocity and acceleration limits;
* the kernel contract (``kernel_contract``): the compiled step against the numpy reference on the
  very same state, at every step of closed loops near walls and pedestrians: the same command
  to the bit except where PathAngleCritic's float64 atan2 may differ by an ulp between numpy and
  the C library (then within 1e-6 m/s, rad/s; every step of these loops was exact when written),
  the same control sequence, costs within 1e-6 relative.
"""

from __future__ import annotations

import copy
import inspect
import math
from types import SimpleNamespace

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning import mppi_critics as mc
from soadwa_cli.local_planning.mppi import CRITICS, NAV2_PARAMETERS, MPPIController
from soadwa_cli.robot import RobotConfig

F32 = np.float32
ROBOT = RobotConfig()  # radius 0.3, 0..1 m/s, 2 rad/s, 1 m/s^2, 4 rad/s^2
SMALL = dict(batch_size=300)  # a smaller batch keeps the loops fast; the algorithm is the same


def world(obstacles=(), size=10.0, res=0.25):
    """A square map with boxes (x0, y0, x1, y1) of occupied cells, and its distance field."""
    n = int(round(size / res))
    occ = np.zeros((n, n), bool)
    centres = (np.arange(n) + 0.5) * res
    for x0, y0, x1, y1 in obstacles:
        occ[np.ix_((centres >= y0) & (centres <= y1), (centres >= x0) & (centres <= x1))] = True
    grid = GridMap(occ, res, (res / 2, res / 2))
    return grid, DistanceField(grid, occ)


def observation(field, pose, velocity, goal, path, peds=(), dt=0.1, robot=ROBOT):
    peds = np.asarray(peds, float).reshape(-1, 3)
    return SimpleNamespace(
        dt=dt, pose=np.asarray(pose, float), velocity=np.asarray(velocity, float), robot=robot,
        static_clearance=field, pedestrian_pos=peds[:, :2].copy(), pedestrian_vel=np.zeros((len(peds), 2)),
        pedestrian_radius=peds[:, 2].copy(), local_goal=np.asarray(goal, float), previous_waypoint=np.asarray(pose[:2]),
        goal=np.asarray(goal, float), global_path=None if path is None else np.asarray(path, float))


def closed_loop(ctrl, field, start, goal, steps, peds=(), reference=False, check=None, dt=0.1):
    """Drive the unicycle with the controller's commands; returns the poses and commands."""
    x, y, th = start
    v = w = 0.0
    path = np.linspace(start[:2], goal, 50)
    poses, cmds = [], []
    for _ in range(steps):
        obs = observation(field, (x, y, th), (v, w), goal, path, peds, dt)
        if check is not None:
            check(ctrl, obs)
        v, w = ctrl.plan_reference(obs) if reference else ctrl.plan(obs)
        cmds.append((v, w))
        x += v * dt * math.cos(th)
        y += v * dt * math.sin(th)
        th += w * dt
        poses.append((x, y, th))
        if math.hypot(x - goal[0], y - goal[1]) < 0.25:
            break
    return np.array(poses), np.array(cmds)


def compiled_available() -> bool:
    return accel.loop_compiled()


# ----------------------------------------------------------------------------- parameters


def test_constructor_defaults_are_the_table():
    params = inspect.signature(MPPIController.__init__).parameters
    names = [name for name, *_ in NAV2_PARAMETERS]
    assert len(set(names)) == len(names)
    for name, default, unit, where in NAV2_PARAMETERS:
        assert params[name].default == default, name
        assert isinstance(unit, str) and where
    assert set(params) - {"self"} == set(names) | {"seed", "compiled"}
    assert tuple(params["critics"].default) == CRITICS
    with pytest.raises(TypeError):
        MPPIController(no_such_option=1)


# ----------------------------------------------------------------------------- critics by hand


def test_inflation_cost_matches_nav2_formula():
    r, big_r, k = 0.3, 0.7, 3.0
    thr = mc.inflation_thresholds(r, big_r, k)
    d = np.array([-0.1, 0.0, 0.2, 0.3, 0.5, 0.69, 0.71, 2.0])
    got = mc.costs_of_distance(d, r, big_r, thr)
    assert list(got[:4]) == [254, 254, 253, 253]
    assert got[4] == int(252 * math.exp(-k * 0.2)) == 138
    assert got[5] == int(252 * math.exp(-k * 0.39))
    assert list(got[6:]) == [0, 0]
    rng = np.random.default_rng(1)
    dd = rng.uniform(r + 1e-6, big_r, 2000)
    want = np.array([int(252 * math.exp(-k * (v - r))) for v in dd])
    assert (mc.costs_of_distance(dd, r, big_r, thr) == want).all()
    # the kernel's table look-up of the same count (mppi_critics.inflation_buckets), on the
    # thresholds themselves and their float neighbours too
    inv_w, above, inside = mc.inflation_buckets(r, thr)
    edges = thr[thr <= big_r]
    for d in (dd, edges, np.nextafter(edges, 0), np.nextafter(edges, 9)):
        i = np.clip(((d - r) * inv_w).astype(np.int64), 0, len(above) - 1)
        assert (above[i] + (d <= inside[i]) == len(thr) - np.searchsorted(thr, d, side="left")).all()


def test_constraint_and_prefer_forward_critics():
    vx = np.array([[0.6], [-0.1], [0.2]], F32)  # T = 3, B = 1
    # (0.6 - 0.5) + (0 - (-0.1)) over dt 0.05, weight 4
    assert mc.constraint_critic(vx, 0.5, 0.0, 0.05, 4.0, 1)[0] == pytest.approx(0.2 * 0.05 * 4, rel=1e-6)
    assert mc.constraint_critic(vx, 0.5, 0.0, 0.05, 4.0, 2)[0] == pytest.approx((0.2 * 0.05 * 4) ** 2, rel=1e-5)
    assert mc.prefer_forward_critic(vx, 0.05, 5.0, 1)[0] == pytest.approx(0.1 * 0.05 * 5, rel=1e-6)


def test_cost_critic():
    costs = np.array([[0, 0, 0, 0], [100, 253, 0, 254], [50, 10, 0, 3]], F32).astype(F32)  # (n = 3, B = 4)
    add, fail = mc.cost_critic(costs, False, 253, 300.0, 1e6, 3.81, 1)
    scale = 3.81 / 254 / 3
    assert add == pytest.approx([150 * scale, 1e6 * scale, 0.0, 1e6 * scale], rel=1e-6)
    assert not fail
    near, _ = mc.cost_critic(costs, True, 253, 300.0, 1e6, 3.81, 1)  # near the goal: only collisions count
    assert near == pytest.approx([0.0, 1e6 * scale, 0.0, 1e6 * scale], rel=1e-6)
    crit, _ = mc.cost_critic(costs, False, 60, 300.0, 1e6, 3.81, 1)  # 100 >= 60: the critical cost instead
    assert crit[0] == pytest.approx((300 + 50) * scale, rel=1e-6)
    _, fail = mc.cost_critic(np.full((2, 3), 253, F32), False, 253, 300.0, 1e6, 3.81, 1)
    assert fail


def test_goal_and_goal_angle_critics():
    x = np.array([[0.0], [3.0]], F32)
    y = np.array([[0.0], [4.0]], F32)
    assert mc.goal_critic(x, y, 0.0, 0.0, 5.0, 1)[0] == pytest.approx((0 + 5) / 2 * 5, rel=1e-6)
    yaw = np.array([[0.0], [math.pi / 2]], F32)
    assert mc.goal_angle_critic(yaw, 0.0, 3.0, 1)[0] == pytest.approx(math.pi / 4 * 3, rel=1e-6)
    yaw = np.array([[3.0], [-3.0]], F32)  # across +-pi: the shortest distances pi - 3 each
    assert mc.goal_angle_critic(yaw, math.pi, 1.0, 1)[0] == pytest.approx(math.pi - 3.0, abs=1e-6)


def _straight_path(n=41, spacing=0.05):
    px = (np.arange(n) * spacing).astype(F32)
    py = np.zeros(n, F32)
    cum = np.concatenate([[F32(0)], np.cumsum(np.diff(px), dtype=F32)]).astype(F32)
    return px, py, np.zeros(n, F32), cum


def test_furthest_reached_point_and_path_follow():
    px, py, _, cum = _straight_path()
    # one rollout along the path, 12 steps of 0.05 m (0.55 m driven: up to point 11), one that
    # turned back (0.55 m driven but ending at x = 0.1: point 2)
    t = np.arange(12, dtype=F32)
    x = np.stack([t * 0.05, np.concatenate([t[:7] * 0.05, 0.3 - (t[7:] - 6) * 0.04])], axis=1).astype(F32)
    y = np.zeros_like(x)
    assert mc.furthest_reached_point(x[:, 1:], y[:, 1:], px, py, cum) <= 3
    assert mc.furthest_reached_point(x, y, px, py, cum) == 11
    valid = np.ones(40, bool)
    assert mc.path_follow_target(valid, 11, 5, 41) == 16
    valid[16:19] = False
    assert mc.path_follow_target(valid, 11, 5, 41) == 19  # past the blocked points
    assert mc.path_follow_target(valid, 38, 5, 41) == 40
    xe, ye = np.array([[1.0]], F32), np.array([[0.0]], F32)
    assert mc.path_follow_critic(xe, ye, 1.0, 0.5, 5.0, 1)[0] == pytest.approx(2.5, rel=1e-6)


def test_path_align_critic():
    px, py, pyaw, cum = _straight_path()
    t = np.arange(13, dtype=F32)
    x = (t * 0.05)[:, None].astype(F32)  # along the path, 0.1 m beside it
    y = np.full_like(x, 0.1)
    valid = np.ones(40, bool)
    got = mc.path_align_critic(x, y, np.zeros_like(x), px, py, pyaw, cum, valid, 25, 20, 4, 0.05, False, 14.0, 1)
    assert got[0] == pytest.approx(0.1 * 14.0, rel=1e-5)  # every sampled point 0.1 m from its match
    assert mc.path_align_critic(x, y, x, px, py, pyaw, cum, valid, 19, 20, 4, 0.05, False, 14.0, 1) is None
    valid[:3] = False  # 3 of 25 blocked: more than 5 % and more than 2: skipped
    assert mc.path_align_critic(x, y, x, px, py, pyaw, cum, valid, 25, 20, 4, 0.05, False, 14.0, 1) is None
    # nav2's findClosestPathPt: the point at the same arc length, the nearer of the two around it
    assert list(mc._closest_path_pt(cum[:25], np.array([0.12, 0.13, 5.0], F32), np.zeros(3, np.int64))) == [2, 3, 24]


def test_path_angle_critic_and_gate():
    x = np.array([[0.0]], F32)
    y = np.array([[0.0]], F32)
    yaw = np.array([[0.0]], F32)
    assert mc.path_angle_critic(x, y, yaw, 0.0, 1.0, 2.0, 1)[0] == pytest.approx(math.pi / 2 * 2.0, rel=1e-6)
    assert mc.pose_point_angle(0.0, 0.0, 0.0, 1.0, 1.0) == pytest.approx(math.pi / 4, rel=1e-6)
    assert mc.pose_point_angle(0.0, 0.0, 3.0, -1.0, 0.0) == pytest.approx(math.pi - 3.0, abs=1e-6)


# ----------------------------------------------------------------------------- update and smoothing


def test_softmax_weights_and_control_cost_by_hand():
    costs = np.array([1.0, 1.3, 1.6], F32)
    w = mc.softmax_weights(costs, 0.3)
    e = np.exp(-np.array([0.0, 0.3, 0.6]) / 0.3)
    assert w == pytest.approx(e / e.sum(), rel=1e-6)
    huge = mc.softmax_weights(np.array([0.0, 1e6], F32), 0.3)
    assert list(huge) == [1.0, 0.0]
    u = np.array([0.2, 0.4], F32)
    noised = np.array([[0.3, 0.2], [0.4, 0.5]], F32)  # (T = 2, B = 2)
    got = mc.control_cost(noised, u, 0.015, 0.2)
    g = 0.015 / 0.04
    assert got == pytest.approx([g * (0.1 * 0.2 + 0.0), g * (0.0 + 0.1 * 0.4)], rel=1e-5)
    assert mc.weighted_mean(noised, np.array([0.25, 0.75])) == pytest.approx([0.225, 0.475], rel=1e-6)


def test_polynomials_match_the_c_library():
    yaw = np.random.default_rng(2).uniform(-40, 40, 5000).astype(F32)
    c, s = mc.cos_sin(yaw)
    assert np.array_equal(c, np.array([F32(math.cos(float(v))) for v in yaw]))
    assert np.array_equal(s, np.array([F32(math.sin(float(v))) for v in yaw]))
    x = -np.random.default_rng(3).exponential(30, 5000)
    assert mc.exp_neg(x) == pytest.approx(np.exp(x), rel=1e-15, abs=1e-300)
    assert mc.exp_neg(np.array([-800.0, 0.0]))[0] == 0.0


def test_savitzky_golay_is_nav2s():
    from scipy.signal import savgol_coeffs

    assert mc.sgf_coefficients(2) == pytest.approx(savgol_coeffs(9, 2), abs=1e-7)
    rng = np.random.default_rng(4)
    u_vx, u_wz = rng.normal(size=56).astype(F32), rng.normal(size=56).astype(F32)
    hist = rng.normal(size=(4, 2)).astype(F32)
    vx, wz, new_hist = mc.savitzky_golay(u_vx, u_wz, hist, 2, 1)
    for u, got, axis in ((u_vx, vx, 0), (u_wz, wz, 1)):
        pad = np.concatenate([hist[:, axis], u, np.repeat(u[-1], 4)]).astype(np.float64)
        by_hand = np.correlate(pad, savgol_coeffs(9, 2), mode="valid")[:55]
        assert got[:55] == pytest.approx(by_hand, abs=2e-6)
        assert got[55] == u[55]  # the last control is not filtered
    assert np.array_equal(new_hist[:3], hist[1:]) and list(new_hist[3]) == [vx[1], wz[1]]
    quad = (0.01 * np.arange(60) ** 2 / 60).astype(F32)  # order 2 keeps a parabola inside the window
    out, _, _ = mc.savitzky_golay(quad[4:], quad[4:], np.stack([quad[:4], quad[:4]], 1), 2, 0)
    assert out[:51] == pytest.approx(quad[4:55], abs=1e-5)
    short = rng.normal(size=20).astype(F32)  # nav2 leaves sequences under 21 steps alone
    assert mc.savitzky_golay(short, short, hist, 2, 1)[0] is short


# ----------------------------------------------------------------------------- closed loops


def test_seeded_runs_are_reproducible():
    _, field = world()
    run = lambda seed: closed_loop(MPPIController(seed=seed, **SMALL), field, (1.0, 5.0, 0.3), (5.0, 5.0), 25)[1]
    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_reaches_goal_in_free_space_within_limits():
    _, field = world()
    ctrl = MPPIController(seed=3)
    poses, cmds = closed_loop(ctrl, field, (1.0, 2.0, 0.8), (7.0, 2.5), 250)
    assert math.hypot(poses[-1, 0] - 7.0, poses[-1, 1] - 2.5) < 0.25
    v, w = cmds[:, 0], cmds[:, 1]
    vx_max, wz_max = min(0.5, ROBOT.max_speed), min(1.9, ROBOT.max_yaw_rate)
    assert v.max() <= vx_max + 1e-6 and v.min() >= -1e-6 and np.abs(w).max() <= wz_max + 1e-6
    dv = np.diff(np.concatenate([[0.0], v]))
    dw = np.diff(np.concatenate([[0.0], w]))
    # a command moves at most model_dt * accel from the speed now (mppi.py: u_1 is sent)
    assert np.abs(dv).max() <= 0.05 * min(3.0, ROBOT.max_accel) + 1e-6
    assert np.abs(dw).max() <= 0.05 * min(3.5, ROBOT.max_yaw_accel) + 1e-6
    assert ctrl.failures == 0


def test_keeps_clear_of_a_wall_and_stops_when_boxed_in():
    _, field = world([(3.0, 0.0, 3.5, 3.2)])  # a wall across the straight line, open above it
    ctrl = MPPIController(seed=5, **SMALL)
    poses, _ = closed_loop(ctrl, field, (1.0, 2.0, 0.0), (6.0, 2.0), 60)
    # the inscribed cost is a collision: the robot keeps its radius (less a field step) from the wall
    assert (field(poses[:, 0].astype(F32), poses[:, 1].astype(F32)) > ROBOT.radius_m - 0.05).all()
    # boxed in, 0.25 m from every wall (inside the inscribed radius): every rollout collides
    _, boxed = world([(0.0, 0.0, 10.0, 1.7), (0.0, 2.3, 10.0, 10.0), (0.0, 0.0, 1.7, 10.0), (2.3, 0.0, 10.0, 10.0)])
    stuck = MPPIController(seed=5, **SMALL)
    obs = observation(boxed, (2.0, 2.0, 0.0), (0.0, 0.0), (6.0, 2.0), None)
    assert stuck.plan_reference(obs) == (0.0, 0.0) and stuck.failures == 1  # nav2: NoValidControl


# ----------------------------------------------------------------------------- kernel contract


def _compare(ctrl, obs):
    """The compiled step of a copy against the reference step of `ctrl` (which the loop follows)."""
    twin = copy.deepcopy(ctrl)
    twin.compiled = True
    got = twin.plan(obs)
    ref_ctrl = copy.deepcopy(ctrl)
    ref = ref_ctrl.plan_reference(obs)
    assert twin.reference_steps == 0
    assert abs(got[0] - ref[0]) <= 1e-6 and abs(got[1] - ref[1]) <= 1e-6, (got, ref)
    _compare.exact += got == ref
    _compare.steps += 1
    assert np.allclose(twin._u, ref_ctrl._u, rtol=0, atol=1e-6)
    assert np.allclose(twin._costs, ref_ctrl._costs, rtol=1e-6, atol=1e-6)


@pytest.mark.kernel_contract
@pytest.mark.skipif(not compiled_available(), reason="no compiled loop (numba missing or SOADWA_REFERENCE=1)")
@pytest.mark.parametrize("case", ["walls", "pedestrians", "goal", "behind", "options"])
def test_compiled_step_is_the_reference(case):
    """Bound: commands within 1e-6 (exact unless an atan2 differs by an ulp), sequences 1e-6, costs 1e-6 relative."""
    _compare.exact = _compare.steps = 0
    options = {}
    if case == "walls":
        _, field = world([(3.0, 0.0, 3.5, 2.6), (4.5, 3.4, 5.0, 6.0)])
        start, goal, peds, steps = (1.0, 2.0, 0.0), (7.0, 3.0), (), 40
    elif case == "pedestrians":
        _, field = world()
        # one on the path (its points blocked), two beside it (in the costmap, the path valid there)
        peds = ((5.0, 5.1, 0.3), (2.6, 5.8, 0.3), (3.6, 4.2, 0.25))
        start, goal, steps = (1.0, 5.0, 0.0), (8.0, 5.0), 50
        options = dict(PathAlignCritic_offset_from_furthest=10)  # PathAlignCritic at work (20: faster rollouts)
    elif case == "goal":  # near the goal: GoalCritic, GoalAngleCritic, the near-goal CostCritic
        _, field = world([(4.0, 3.0, 4.5, 3.5)])
        start, goal, peds, steps = (3.0, 4.0, 0.2), (4.2, 4.2), (), 60
    elif case == "behind":  # facing away from the path: PathAngleCritic
        _, field = world([(0.0, 6.0, 10.0, 10.0)])
        start, goal, peds, steps = (2.0, 5.0, 3.0), (7.0, 5.0), ((3.0, 4.2, 0.3),), 30
    else:  # the other branches: cost powers, path orientations, two iterations, fresh noise, order-1 smoothing
        _, field = world([(3.0, 0.0, 3.5, 2.6)])
        start, goal, peds, steps = (1.0, 2.0, 0.5), (6.0, 3.0), ((2.0, 3.0, 0.3),), 25
        options = dict(PathAlignCritic_use_path_orientations=True, GoalCritic_cost_power=2, CostCritic_cost_power=2,
                       PathAngleCritic_cost_power=2, ConstraintCritic_cost_power=3, iteration_count=2,
                       regenerate_noises=True, sgf_order=1, PathAlignCritic_offset_from_furthest=5)
    ctrl = MPPIController(seed=11, **SMALL, **options)
    closed_loop(ctrl, field, start, goal, steps, peds, reference=True, check=_compare)
    assert _compare.steps > 5


@pytest.mark.kernel_contract
@pytest.mark.skipif(not compiled_available(), reason="no compiled loop (numba missing or SOADWA_REFERENCE=1)")
def test_tiled_field_gives_the_dense_fields_commands():
    """A field in tiles: the compiled steps read one tile (64 sub-cells: the rollouts fit), or run
    the reference where the rollouts straddle two (16 sub-cells; counted in reference_steps), and
    give the dense field's commands, exactly."""
    grid, dense = world([(3.0, 0.0, 3.5, 2.6)])
    runs = []
    for field in (dense, DistanceField(grid, grid.occupancy, tile=64), DistanceField(grid, grid.occupancy, tile=16)):
        ctrl = MPPIController(seed=2, **SMALL)
        runs.append((closed_loop(ctrl, field, (1.0, 2.0, 0.0), (6.0, 3.0), 30)[1], ctrl.reference_steps))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][0], runs[2][0])
    assert runs[0][1] == runs[1][1] == 0 and runs[2][1] > 0
