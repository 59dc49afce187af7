"""nav2's DWB (local_planning/dwb.py, dwb_critics.py, dwb_kernel.py).

* the parameter table is the constructor's defaults;
* each critic against a case worked out by hand from nav2's formula (the costmap's cost, BaseObstacle,
  ObstacleFootprint, the map-grid critics and their aggregations, RotateToGoal, Oscillation,
  Twirling, PreferForward), the Manhattan grid against a replica of nav2's priority-queue flood;
* the twists (OneDVelocityIterator's samples and window, XYThetaIterator's order, (0, 0) never),
  the time steps and the trajectories (both generators), the plan's transform and resolution;
* the scorer: weights, scale 0, illegal trajectories, the first of equal totals;
* a closed loop of our own (the unicycle integrated) reaches a goal along a straight path in free
  space, every command inside the speed limits and the window of accelerations;
* compiled against reference (``kernel_contract``), on dense and tiled fields (a step over two tiles
  runs the reference): the same status, pruning, RotateToGoal state
  and legal count at every step, the same twist, or, where the twists differ, the compiled one's
  reference total within the bound of the reference's best (a near tie: either decision is
  acceptable), and the best totals within the contract's bound (tests/contract.py: 1e-12
  relative or 1e-9 absolute).
"""

from __future__ import annotations

import heapq
import inspect
import math
from types import SimpleNamespace

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning import dwb
from soadwa_cli.local_planning import dwb_critics as dc
from soadwa_cli.local_planning.dwb import DWBController
from soadwa_cli.robot import RobotConfig
from tests.contract import FLOAT_ATOL, FLOAT_RTOL, assert_floats_agree

ROBOT = RobotConfig()


def test_parameter_table_is_the_constructor():
    sig = inspect.signature(DWBController.__init__)
    params = [p for p in sig.parameters.values() if p.name not in ("self", "seed")]
    assert [p.name for p in params] == [row[0] for row in dwb.NAV2_PARAMETERS]
    for p, (name, default, unit, where) in zip(params, dwb.NAV2_PARAMETERS):
        assert p.default == default, name
        assert isinstance(unit, str) and where
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in sig.parameters.values() if p.name != "self")


# ----------------------------------------------------------------------------- critics by hand


def test_costmap_cost():
    # r 0.3, R 0.7, k 3: 252 exp(-3 * 0.2) = 138.29..., 252 exp(-3 * 0.15) = 160.67...
    got = dc.costmap_cost([-0.1, 0.0, 0.2, 0.3, 0.5, 0.45, 0.7, 0.71], 0.3, 0.7, 3.0)
    assert got.tolist() == [254, 254, 253, 253, 138, 160, math.trunc(252 * math.exp(-1.2)), 0]


def test_base_obstacle_last_sum_and_rejections():
    d = np.array([[1.0, 0.5, 0.45, 9.0], [1.0, 0.25, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]])
    on = np.ones_like(d, bool)
    on[2, 1] = False
    count = np.array([3, 3, 3])  # the fourth pose is padding
    raw, legal = dc.base_obstacle(d, on, count, 0.3, 0.7, 3.0)
    assert legal.tolist() == [True, False, False]  # inscribed (0.25 <= r); off the grid
    assert raw[0] == 160
    raw, _ = dc.base_obstacle(d, on, count, 0.3, 0.7, 3.0, sum_scores=True)
    assert raw[0] == 0 + 138 + 160


def test_obstacle_footprint_is_base_obstacle_at_the_outline():
    d = np.array([[0.75], [0.5], [0.3]])
    raw, legal = dc.obstacle_footprint(d, np.ones_like(d, bool), np.array([1, 1, 1]), 0.3, 0.7, 3.0)
    assert raw[:2].tolist() == [160, 253] and legal.tolist() == [True, True, False]
    _, legal = dc.obstacle_footprint(d[:1], np.zeros((1, 1), bool), np.array([1]), 0.3, 0.7, 3.0)
    assert not legal[0]  # the disc's box leaves the grid


def nav2_queue_flood(seeds, size):
    """A replica of nav2's MapGridCritic flood: costmap_queue's priority queue with Manhattan
    priorities to each cell's source, every cell admitted, value |x - sx| + |y - sy|."""
    values = np.full((size, size), float(size * size + 1))
    seen = np.zeros((size, size), bool)
    heap, order = [], 0
    for sx, sy in seeds:
        values[sy, sx] = 0.0
        if not seen[sy, sx]:
            seen[sy, sx] = True
            heapq.heappush(heap, (0, order, sx, sy, sx, sy))
            order += 1
    while heap:
        _, _, x, y, sx, sy = heapq.heappop(heap)
        values[y, x] = abs(x - sx) + abs(y - sy)
        for nx, ny in ((x - 1, y), (x, y - 1), (x + 1, y), (x, y + 1)):
            if 0 <= nx < size and 0 <= ny < size and not seen[ny, nx]:
                seen[ny, nx] = True
                heapq.heappush(heap, (abs(nx - sx) + abs(ny - sy), order, nx, ny, sx, sy))
                order += 1
    return values


def test_manhattan_grid_is_nav2s_flood():
    rng = np.random.default_rng(3)
    for _ in range(20):
        size = int(rng.integers(3, 16))
        seeds = rng.integers(0, size, (int(rng.integers(1, 6)), 2))
        want = nav2_queue_flood(seeds, size)
        assert np.array_equal(dc.manhattan_grid(seeds, size), want)
        if accel.loop_compiled():
            from soadwa_cli.local_planning import dwb_kernel

            grid = np.full((size, size), float(size * size + 1))
            grid[seeds[:, 1], seeds[:, 0]] = 0.0
            dwb_kernel.manhattan_flood(grid, 0, size - 1, 0, size - 1)
            assert np.array_equal(grid, want)
    assert (dc.manhattan_grid(np.empty((0, 2)), 4) == 17).all()  # no seed: unreachable everywhere


def test_map_grid_aggregations_and_failures():
    values = np.array([[2.0, 3.0, 4.0], [1.0, 0.0, 5.0], [7.0, 17.0, 1.0]])
    on = np.array([[True, True, True], [True, True, True], [False, True, True]])
    count = np.array([3, 3, 3])
    last, legal = dc.map_grid_score(values, on, count, "last", True, 4)
    assert last[:2].tolist() == [4.0, 5.0] and legal.tolist() == [True, True, False]
    total, _ = dc.map_grid_score(values, on, count, "sum", True, 4)
    prod, _ = dc.map_grid_score(values, on, count, "product", True, 4)
    assert total[:2].tolist() == [9.0, 6.0] and prod[:2].tolist() == [24.0, 0.0]
    # not stopping on failure, "last": only the last pose is scored (its off-grid start is fine)
    last, legal = dc.path_align(values, on, count, "last", 4)
    assert last.tolist() == [4.0, 5.0, 1.0] and legal.all()
    _, legal = dc.path_dist(values[2:], np.ones((1, 3), bool), count[:1], "last", 4)
    assert not legal[0]  # 17 = unreachable (4^2 + 1)
    assert dc.effective_scale("PathDist", 32.0, 0.05) == pytest.approx(0.8)
    assert dc.effective_scale("ObstacleFootprint", 1.0, 0.05) == pytest.approx(0.05)
    assert dc.effective_scale("BaseObstacle", 0.02, 0.05) == 0.02


def test_rotate_to_goal():
    vx, yaw = np.array([0.0, 0.1, 0.2]), np.array([0.5, 0.5, 0.5])
    raw, legal = dc.rotate_to_goal(vx, yaw, False, False, 0.04, 0.0, 5.0)
    assert raw.tolist() == [0, 0, 0] and legal.all()
    raw, legal = dc.rotate_to_goal(vx, yaw, True, False, 0.04, 0.0, 5.0)
    assert legal.tolist() == [True, True, False]  # not slowing down: illegal
    assert raw[:2] == pytest.approx([0.5, 0.01 * 5 + 0.5])
    raw, legal = dc.rotate_to_goal(vx, np.array([3.0, 0.0, 0.0]), True, True, 0.0, -3.0, 5.0)
    assert legal.tolist() == [True, False, False] and raw[0] == pytest.approx(2 * math.pi - 6.0)


def test_oscillation_twirling_prefer_forward():
    x, th = dc.CommandTrend(), dc.CommandTrend()
    assert not x.update(0.2) and x.update(-0.1) and x.negative_only  # + then -: no more +
    _, legal = dc.oscillation(np.array([0.1, -0.1, 0.0]), np.zeros(3), x, th)
    assert legal.tolist() == [False, True, True]
    assert dc.twirling(np.array([-0.5]))[0].tolist() == [0.5]
    raw, _ = dc.prefer_forward(np.array([-0.1, 0.05, 0.05, 0.2]), np.array([0.0, 0.1, 0.3, -0.1]), 1.0, 0.1,
                               0.2, 10.0)
    assert raw == pytest.approx([1.0, 1.0, 3.0, 1.0])


def test_weighted_scorer():
    raw = {"A": np.array([1.0, 2.0, 3.0]), "B": np.array([4.0, 0.0, 1.0]), "C": np.array([0.0, 0.0, 0.0])}
    legal = {"A": np.array([True, True, True]), "B": np.array([True, True, False]), "C": np.array([False] * 3)}
    total, ok = dc.weighted_score(raw, legal, {"A": 2.0, "B": 0.5, "C": 0.0})  # C: scale 0, rejects nothing
    assert total.tolist() == [4.0, 4.0, 6.5] and ok.tolist() == [True, True, False]
    assert dc.best_trajectory(total, ok) == 0  # the first of equal totals
    assert dc.best_trajectory(total, np.zeros(3, bool)) == -1


# ----------------------------------------------------------------------------- twists, trajectories


def test_one_d_samples_window_and_zero():
    xs = dwb.one_d_samples(0.2, 0.0, 0.26, 1.0, -1.0, 0.1, 20)
    assert len(xs) == 20 and xs[0] == pytest.approx(0.1) and xs[-1] == pytest.approx(0.26)
    assert np.allclose(np.diff(xs), 0.16 / 19)
    ths = dwb.one_d_samples(0.0, -1.0, 1.0, 3.2, -3.2, 0.1, 20)
    assert len(ths) == 21 and ths.count(0.0) == 1  # 0 once, between the negative and the positive samples
    assert ths[0] == pytest.approx(-0.32) and ths[-1] == pytest.approx(0.32)
    assert dwb.one_d_samples(0.5, 0.0, 0.26, 1.0, -1.0, 0.1, 20)[-1] == pytest.approx(0.26)  # clamped first
    assert dwb.one_d_samples(0.0, 0.0, 0.0, 1.0, -1.0, 0.1, 20) == [0.0]


def test_twists_order_and_validity():
    ctrl = DWBController()
    kin = ctrl.kinematics(ROBOT)
    assert kin["acc_lim_x"] == 1.0 and kin["decel_lim_x"] == -1.0 and kin["acc_lim_theta"] == 3.2
    vx, vth = dwb.twist_samples(0.0, 0.0, kin, 0.1, 20, 20)
    assert len(vx) == 20 * 21 - 1 and not ((vx == 0) & (vth == 0)).any()
    assert (np.diff(vx) >= 0).all()  # x the outer loop
    assert vx.max() == pytest.approx(0.1) and np.abs(vth).max() == pytest.approx(0.32)


def test_time_steps_and_trajectories():
    n = dwb.time_steps(np.array([0.5, 0.0, 0.5]), np.array([0.0, 0.25, 0.5]), 1.0, False, 0.5, 0.125, 0.0625)
    assert n.tolist() == [4, 4, 8]
    assert dwb.time_steps(np.array([0.5]), np.array([0.0]), 1.7, True, 0.5, 0.125, 0.0625).tolist() == [4]
    kin = DWBController().kinematics(ROBOT)
    xs, ys, yaws, count, cx, cth = dwb.generate_trajectories(
        0.0, 0.0, 0.0, 0.0, 0.0, np.array([0.5, 0.5]), np.array([0.0, 1.0]), np.array([4, 2]), 1.0, kin,
        False, True, False)
    assert count.tolist() == [6, 4]
    assert xs[0, :6] == pytest.approx([0, 0.125, 0.25, 0.375, 0.5, 0.5]) and not ys[0].any()
    # the arc, Euler: x1 = 0.25, theta1 = 0.5; x2 = 0.25 + 0.25 cos 0.5, y2 = 0.25 sin 0.5
    assert (xs[1, 2], ys[1, 2], yaws[1, 2]) == pytest.approx((0.25 + 0.25 * math.cos(0.5), 0.25 * math.sin(0.5), 1.0))
    assert (xs[1, 3], ys[1, 3]) == (xs[1, 2], ys[1, 2])  # include_last_point
    # the Standard generator ramps from rest at acc_lim_x (capped to the robot's 1 m/s^2)
    xs, *_ = dwb.generate_trajectories(0.0, 0.0, 0.0, 0.0, 0.0, np.array([0.5]), np.array([0.0]), np.array([4]),
                                       1.0, kin, True, False, False)
    assert xs[0] == pytest.approx([0, 0.0625, 0.1875, 0.3125, 0.4375])


def test_transform_and_adjust_plan():
    plan = np.stack([np.arange(11) * 0.5, np.zeros(11)], axis=1)
    assert dwb.transform_plan(plan, 2.1, 0.0, 1.5, True, 2.0, 2.0, True) == (2, 8)
    assert dwb.transform_plan(plan, 9.0, 5.0, 1.5, True, 2.0, 2.0, True) == (5, 5)  # nothing near: empty
    adjusted = dwb.adjust_plan_resolution(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.25)
    assert adjusted[:, 0] == pytest.approx([0, 0.4, 0.8, 1.2, 1.6, 2.0])
    grid = dc.LocalGrid(0.0, 0.0, 0.25, 4)  # 1 m square
    seeds, goal = dwb.plan_seeds(adjusted, grid)
    assert seeds.tolist() == [[0, 0], [1, 0], [3, 0]] and goal.tolist() == [3, 0]


def test_local_grid_is_nav2s_world_to_map():
    g = dc.LocalGrid.around(1.52, 0.0, 3.0, 0.05)
    assert g.size == 60 and g.origin_x == pytest.approx(0.0) and -1.55 - 1e-9 < g.origin_y <= -1.5 + 1e-9
    mx, my, on = g.cells(np.array([g.origin_x - 1e-9, g.origin_x + 2.999, g.origin_x + 3.0, 1.52]),
                         np.array([0.0, 0.0, 0.0, 0.0]))
    assert on.tolist() == [False, True, False, True] and mx[1] == 59 and mx[3] == 30


# ----------------------------------------------------------------------------- the controller


def free_world(size_m=12.0, boxes=()):
    occ = np.zeros((int(size_m / 0.1), int(size_m / 0.1)), bool)
    for x0, x1, y0, y1 in boxes:
        occ[int(y0 / 0.1):int(y1 / 0.1), int(x0 / 0.1):int(x1 / 0.1)] = True
    grid = GridMap(occ, resolution=0.1)
    return grid, DistanceField(grid, occ)


def observation(field, grid, pose, vel, path, peds=np.empty((0, 2)), t=0.0):
    return SimpleNamespace(time_s=t, dt=0.1, pose=np.asarray(pose, float), velocity=np.asarray(vel, float),
                           robot=ROBOT, static_clearance=field, grid=grid, pedestrian_pos=peds,
                           pedestrian_vel=np.zeros_like(peds), pedestrian_radius=np.full(len(peds), 0.3),
                           local_goal=path[-1], previous_waypoint=path[0], goal=path[-1], global_path=path)


def straight(a, b, step=0.1):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.ceil(np.hypot(*(b - a)) / step))
    return a + (b - a) * np.linspace(0, 1, n + 1)[:, None]


def closed_loop(ctrl, field, grid, start, goal, steps, compiled, check=None):
    """Drive the unicycle with the controller's commands; returns the poses and commands."""
    path = straight(start[:2], goal)
    x, y, th = start
    v, w = 0.0, 0.0
    poses, cmds = [], []
    for k in range(steps):
        obs = observation(field, grid, (x, y, th), (v, w), path, t=k * 0.1)
        if check is not None:
            check(ctrl, obs)
        nv, nw = ctrl.plan(obs) if compiled else ctrl.plan_reference(obs)
        cmds.append((v, w, nv, nw))
        v, w = nv, nw
        x, y, th = x + v * 0.1 * math.cos(th), y + v * 0.1 * math.sin(th), th + w * 0.1
        poses.append((x, y, th))
        if math.hypot(x - goal[0], y - goal[1]) <= 0.3:
            break
    return np.array(poses), np.array(cmds)


@pytest.mark.parametrize("compiled", [False, True])
def test_reaches_goal_along_straight_path_within_limits(compiled):
    if compiled and not accel.loop_compiled():
        pytest.skip("no compiled loop")
    grid, field = free_world()
    poses, cmds = closed_loop(DWBController(), field, grid, (2.0, 2.0, 0.0), (5.0, 3.0), 250, compiled)
    assert math.hypot(poses[-1, 0] - 5.0, poses[-1, 1] - 3.0) <= 0.3
    v0, w0, v, w = cmds.T
    assert (v >= 0).all() and (v <= 0.26 + 1e-12).all() and (np.abs(w) <= 1.0 + 1e-12).all()
    assert (np.abs(v - v0) <= ROBOT.max_accel * 0.1 + 1e-9).all()
    assert (np.abs(w - w0) <= 3.2 * 0.1 + 1e-9).all()
    # it follows the path: never more than 0.2 m from the line
    d = np.abs((poses[:, 0] - 2.0) * 1.0 - (poses[:, 1] - 2.0) * 3.0) / math.hypot(1.0, 3.0)
    assert d.max() < 0.2


def test_wall_ahead_rejects_driving_into_it():
    grid, field = free_world(boxes=[(3.0, 3.4, 0.0, 12.0)])
    path = straight((2.0, 5.0), (6.0, 5.0))
    ctrl = DWBController()
    ctrl._take_path(observation(field, grid, (2.55, 5.0, 0.0), (0.26, 0.0), path))
    status, v, w, *_ = ctrl.step_reference(observation(field, grid, (2.55, 5.0, 0.0), (0.26, 0.0), path))
    # 0.45 m to the wall, radius 0.3: driving on at >= 0.16 m/s reaches the inscribed zone within 1.7 s
    assert status == dwb.NO_LEGAL or v < 0.1


def test_fallback_and_oscillation_state():
    grid, field = free_world()
    path = straight((2.0, 2.0), (5.0, 2.0))
    ctrl = DWBController()
    obs = observation(lambda x, y: field(x, y), grid, (2.0, 2.0, 0.0), (0.0, 0.0), path)
    ctrl.plan(obs)  # not a DistanceField: the reference
    assert ctrl.reference_steps == 1
    ctrl.reset_critics()
    ctrl._finish(obs, dwb.OK, 0.0, 0.3, 0, False, False)
    ctrl._finish(obs, dwb.OK, 0.0, -0.3, 0, False, False)
    assert ctrl.theta_trend.positive_only is False and ctrl.theta_trend.negative_only
    moved = observation(field, grid, (2.1, 2.0, 0.0), (0.0, 0.0), path)
    ctrl._finish(moved, dwb.OK, 0.0, -0.3, 0, False, False)  # moved 0.1 > 0.05 m: reset
    assert not ctrl.theta_trend.flipped


def test_controller_prunes_the_plan_and_a_new_path_resets():
    grid, field = free_world()
    path = straight((2.0, 2.0), (8.0, 2.0))
    ctrl = DWBController()
    ctrl.plan_reference(observation(field, grid, (4.0, 2.0, 0.0), (0.0, 0.0), path))
    # the first pose within 1.5 m (min(half the 3 m costmap, prune_distance)) of the robot: x = 2.5 or 2.6
    assert len(ctrl._plan) < len(path) and 2.45 < ctrl._plan[0, 0] < 2.65
    kept = len(ctrl._plan)
    ctrl.plan_reference(observation(field, grid, (4.0, 2.0, 0.0), (0.0, 0.0), path.copy()))  # equal values
    assert len(ctrl._plan) == kept
    ctrl.in_window = True
    other = straight((4.0, 2.0), (4.0, 8.0))
    ctrl.plan_reference(observation(field, grid, (4.0, 2.0, 0.0), (0.0, 0.0), other))
    assert ctrl._plan[-1].tolist() == [4.0, 8.0] and not ctrl.in_window  # newPathReceived: reset


# ----------------------------------------------------------------------------- compiled vs reference


def assert_same_step(ctrl, obs, fallback_ok=False):
    """The compiled step against the reference on the same state (module docstring's contract);
    returns False where the kernel declined the step (allowed with `fallback_ok`)."""
    from soadwa_cli.local_planning import dwb_kernel

    ctrl._take_path(obs)
    ref = ctrl.step_reference(obs, details=True)
    got = dwb_kernel.run(ctrl, obs)
    if got is None and fallback_ok:
        return False
    assert got is not None
    assert (got[0], got[3], bool(got[4]), bool(got[5]), got[6]) == (ref[0], ref[3], ref[4], ref[5], ref[6])
    if ref[0] != dwb.OK:
        return True
    if (got[1], got[2]) != (ref[1], ref[2]):
        vx, vth, total, ok = ref[8]
        i = int(np.flatnonzero((vx == got[1]) & (vth == got[2]))[0])
        assert ok[i] and total[i] - ref[7] <= max(FLOAT_ATOL, FLOAT_RTOL * abs(ref[7])), "not a near tie"
    assert_floats_agree(got[7], ref[7], "best total")
    return True


@pytest.mark.kernel_contract
def test_compiled_matches_reference_random_states():
    """Random poses and velocities near boxes and pedestrians, every critic on (both generators,
    sum / product aggregations, a lookahead): same decisions, totals within 1e-12 relative or 1e-9."""
    if not accel.loop_compiled():
        pytest.skip("no compiled loop")
    grid, field = free_world(boxes=[(4.0, 5.0, 4.0, 6.0), (7.0, 7.5, 2.0, 9.0)])
    rng = np.random.default_rng(11)
    path = straight((2.0, 5.0), (9.0, 5.5))
    variants = [{}, {"critics": dc.CRITICS}, {"trajectory_generator_name": dwb.GENERATORS[1], "critics": dc.CRITICS},
                {"critics": dc.CRITICS, "PathDist_aggregation_type": "sum", "GoalAlign_aggregation_type": "product",
                 "BaseObstacle_sum_scores": True, "ObstacleFootprint_sum_scores": True,
                 "RotateToGoal_lookahead_time": 0.4, "xy_goal_tolerance": 3.0, "path_length_tolerance": 9.0}]
    for k in range(60):
        ctrl = DWBController(**variants[k % len(variants)])
        pose = (rng.uniform(2.0, 9.0), rng.uniform(3.0, 7.5), rng.uniform(-np.pi, np.pi))
        vel = (rng.uniform(0.0, 0.26), rng.uniform(-1.0, 1.0))
        peds = rng.uniform([2.0, 3.0], [9.0, 7.5], (int(rng.integers(0, 4)), 2))
        obs = observation(field, grid, pose, vel, path, peds)
        ctrl._take_path(obs)
        if k % 3 == 0:
            ctrl.x_trend.update(0.1)
            ctrl.x_trend.update(-0.1)  # oscillation flags set
        assert_same_step(ctrl, obs)


@pytest.mark.kernel_contract
def test_compiled_matches_reference_along_closed_loops():
    """Every step of closed loops (the reference driving) in free space and past a box: the
    compiled step decides the same as the reference on the same state."""
    if not accel.loop_compiled():
        pytest.skip("no compiled loop")
    grid, field = free_world(boxes=[(4.0, 4.4, 2.8, 3.3)])
    for start, goal in (((2.0, 2.0, 0.0), (5.0, 3.0)), ((2.0, 3.0, 0.5), (6.0, 3.0))):
        closed_loop(DWBController(), field, grid, start, goal, 200, False, check=assert_same_step)


@pytest.mark.kernel_contract
def test_tiled_field_and_its_fallback():
    """A tiled field (tiles of 64 sub-cells: 3.2 m) gives the dense field's decisions; a step whose
    local window spans two tiles runs the reference (counted in reference_steps)."""
    if not accel.loop_compiled():
        pytest.skip("no compiled loop")
    grid, dense = free_world(boxes=[(4.0, 4.4, 2.8, 3.3)])
    tiled = DistanceField(grid, grid.occupancy, tile=64)
    path = straight((2.0, 3.0), (6.0, 3.0))
    rng = np.random.default_rng(5)
    fell_back = 0
    for _ in range(20):
        pose = (rng.uniform(2.0, 6.0), rng.uniform(2.5, 3.5), rng.uniform(-1.0, 1.0))
        vel = (rng.uniform(0.0, 0.26), rng.uniform(-0.5, 0.5))
        ref_dense = DWBController()
        ref_dense._take_path(observation(dense, grid, pose, vel, path))
        ctrl = DWBController()
        obs = observation(tiled, grid, pose, vel, path)
        if assert_same_step(ctrl, obs, fallback_ok=True):
            # the tiles hold the dense table's values: the same step as on the dense field
            on_dense = observation(dense, grid, pose, vel, path)
            assert ctrl.step_reference(obs)[:7] == ref_dense.step_reference(on_dense)[:7]
        else:
            fell_back += 1
            ctrl.plan(obs)
            assert ctrl.reference_steps == 1
    assert fell_back > 0  # a 3.6 m window does not fit a 3.2 m tile (plus overlap) everywhere
