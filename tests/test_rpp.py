"""Regulated Pure Pursuit (local_planning/rpp.py, rpp_kernel.py).

* nav2's formulas by hand: the curvature 2 y / (x^2 + y^2) of the carrot, the circle-segment
  intersection, the curvature regulation v (1 - |R - r_min| / r_min), the cost regulation through
  the distance the inflation cost implies, (s r - ln c + ln 253) / s, and one whole step on a
  straight path beside the robot (lookahead scaled by speed, the carrot, curvature, regulated v);
* rotation to the path when the carrot lies behind; a stop (nav2's NoValidControl) when a
  pedestrian stands on the commanded arc;
* a closed loop of our own (unicycle, dt 0.1 s): the robot follows a curved path to its end,
  every command inside the robot's window (speed, yaw rate and both accelerations from the last
  command);
* compiled against reference (`kernel_contract`): at every step of the closed loops and of random
  states near obstacles and pedestrians the same mode (track, rotate, stop) and commands within the
  contract's bound (tests/contract.py: 1e-12 relative or 1e-9 absolute; the float path goes
  through the C library's atan2, cos, sin, exp and log in both).
"""

from __future__ import annotations

import inspect
import math
from types import SimpleNamespace

import numpy as np
import pytest

from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.rpp import (NAV2_PARAMETERS, ROTATING, STOPPED, TRACK, RPPController,
                                           circle_segment_intersection, cost_constraint, curvature_constraint,
                                           curvature_of, pose_cost)
from soadwa_cli.robot import RobotConfig, RobotState, step
from tests.contract import assert_floats_agree

ROBOT = RobotConfig()


def field_of(occ: np.ndarray, res: float = 0.1) -> DistanceField:
    grid = GridMap(occ, res)
    return DistanceField(grid, grid.occupancy)


def observation(field, pose, velocity, path, peds=(), dt=0.1, robot=ROBOT):
    peds = np.asarray(peds, float).reshape(-1, 3)
    path = None if path is None else np.asarray(path, float)
    goal = path[-1] if path is not None else np.asarray(pose[:2], float)
    return SimpleNamespace(dt=dt, pose=np.asarray(pose, float), velocity=np.asarray(velocity, float), robot=robot,
                           static_clearance=field, grid=field.grid, pedestrian_pos=peds[:, :2].copy(),
                           pedestrian_vel=np.zeros((len(peds), 2)), pedestrian_radius=peds[:, 2].copy(),
                           local_goal=goal, previous_waypoint=path[0] if path is not None else goal, goal=goal,
                           global_path=path)


def both(obs, **kwargs):
    """(command, mode) of a compiled and a reference controller on the same observation."""
    out = []
    for compiled in (True, False):
        ctrl = RPPController(compiled=compiled, **kwargs)
        out.append((ctrl.plan(obs), ctrl.last_mode))
    return out


def test_defaults_are_the_table():
    sig = inspect.signature(RPPController.__init__)
    for name, default, _, _ in NAV2_PARAMETERS:
        assert sig.parameters[name].default == default, name
    assert {n for n, *_ in NAV2_PARAMETERS} == {n for n in sig.parameters if n not in ("self", "seed", "compiled")}


def test_formulas_by_hand():
    assert curvature_of(1.0, 0.5) == pytest.approx(2 * 0.5 / 1.25)
    assert curvature_of(0.01, 0.01) == 0.0  # chord^2 below 0.001
    assert circle_segment_intersection(0.2, 0.0, 1.0, 0.0, 0.6) == pytest.approx((0.6, 0.0))
    assert circle_segment_intersection(0.5, 0.0, 0.5, 1.0, math.hypot(0.5, 0.3)) == pytest.approx((0.5, 0.3))
    # curvature regulation: R = 0.5 < 0.9
    assert curvature_constraint(0.5, 2.0, 0.9) == pytest.approx(0.5 * (1 - 0.4 / 0.9))
    assert curvature_constraint(0.5, 1.0, 0.9) == 0.5
    # cost regulation at 0.4 m from an obstacle, r = 0.22, s = 3
    cost = pose_cost(0.4, 0.22, 0.7, 3.0)
    assert cost == int(252 * math.exp(-3.0 * 0.18))
    d = (3.0 * 0.22 - math.log(cost) + math.log(253.0)) / 3.0
    assert 0.39 < d < 0.42
    assert cost_constraint(0.5, cost, 0.22, 3.0, 0.6, 1.0) == pytest.approx(0.5 * d / 0.6)
    assert cost_constraint(0.5, 0.0, 0.22, 3.0, 0.6, 1.0) == 0.5
    assert pose_cost(0.1, 0.22, 0.7, 3.0) == 253 and pose_cost(0.0, 0.22, 0.7, 3.0) == 254
    assert pose_cost(0.8, 0.22, 0.7, 3.0) == 0


def test_one_step_by_hand():
    """A straight path 0.25 m to the left, v0 = 0.4: L = 0.6, the carrot at (sqrt(0.6^2 - 0.25^2),
    0.25), k = 0.5 / 0.36, R = 0.72 < 0.9: v = 0.5 (1 - 0.18 / 0.9) = 0.4, omega = v k."""
    field = field_of(np.zeros((100, 100), bool))
    path = np.column_stack([np.linspace(5.0, 9.0, 81), np.full(81, 5.25)])
    obs = observation(field, (5.0, 5.0, 0.0), (0.4, 0.5), path)
    k = 2 * 0.25 / 0.36
    for (v, w), mode in both(obs):
        assert mode == TRACK
        assert v == pytest.approx(0.4, abs=1e-12)
        assert w == pytest.approx(0.4 * k, abs=1e-12)


def test_rotates_to_a_path_behind():
    field = field_of(np.zeros((100, 100), bool))
    path = np.column_stack([np.linspace(5.0, 2.0, 61), np.linspace(5.0, 6.0, 61)])  # back and left
    obs = observation(field, (5.0, 5.0, 0.0), (0.0, 0.0), path)
    for (v, w), mode in both(obs):
        assert mode == ROTATING and v == 0.0
        assert w == pytest.approx(min(1.8, 3.2 * 0.1, ROBOT.max_yaw_accel * 0.1))


def test_stops_for_a_pedestrian_on_the_arc():
    field = field_of(np.zeros((100, 100), bool))
    path = np.column_stack([np.linspace(5.0, 9.0, 81), np.full(81, 5.0)])
    obs = observation(field, (5.0, 5.0, 0.0), (0.5, 0.0), path, peds=[(5.9, 5.0, 0.3)])
    for (v, w), mode in both(obs):
        assert mode == STOPPED
        assert v == pytest.approx(0.5 - ROBOT.max_accel * 0.1) and w == 0.0
    clear = observation(field, (5.0, 5.0, 0.0), (0.5, 0.0), path, peds=[(5.9, 7.0, 0.3)])
    for (_, _), mode in both(clear):
        assert mode == TRACK


def _closed_loop(field, path, pose, steps=600, peds=(), **kwargs):
    """Drive with the reference, check the compiled command at every step; the final state."""
    ctrl_c, ctrl_r = RPPController(compiled=True, **kwargs), RPPController(compiled=False, **kwargs)
    state = RobotState(*pose)
    dt = 0.1
    for _ in range(steps):
        obs = observation(field, (state.x, state.y, state.theta), (state.v, state.omega), path, peds)
        v, w = ctrl_r.plan_reference(obs)
        vc, wc = ctrl_c.plan(obs)
        assert ctrl_c.last_mode == ctrl_r.last_mode
        assert_floats_agree([vc, wc], [v, w], "RPP command")
        # the robot's window from the last command
        assert ROBOT.min_speed - 1e-12 <= v <= ROBOT.max_speed + 1e-12 and abs(w) <= ROBOT.max_yaw_rate + 1e-12
        assert abs(v - state.v) <= ROBOT.max_accel * dt + 1e-9
        assert abs(w - state.omega) <= ROBOT.max_yaw_accel * dt + 1e-9
        state = step(state, v, w, dt)
        if math.hypot(state.x - path[-1, 0], state.y - path[-1, 1]) < 0.1:
            break
        assert field.at(state.x, state.y) > ROBOT.radius_m  # never touches a wall
    assert ctrl_c.reference_steps == 0
    return state


@pytest.mark.kernel_contract
def test_closed_loop_reaches_the_end_of_a_curved_path():
    occ = np.zeros((80, 80), bool)
    occ[50:58, 20:26] = True  # a block inside the bend, clear of the path
    field = field_of(occ)
    angles = np.linspace(-math.pi / 2, 0.0, 60)
    path = np.column_stack([1.5 + 5.0 * np.cos(angles), 6.5 + 5.0 * np.sin(angles)])  # (1.5, 1.5) -> (6.5, 6.5)
    state = _closed_loop(field, path, (1.5, 1.5, 0.0))
    assert math.hypot(state.x - 6.5, state.y - 6.5) < 0.1


@pytest.mark.kernel_contract
def test_closed_loop_tight_s_curve_and_fixed_curvature():
    field = field_of(np.zeros((80, 80), bool))
    t = np.linspace(0.0, 2 * math.pi, 120)
    path = np.column_stack([1.0 + 5.0 * t / (2 * math.pi), 4.0 + 0.8 * np.sin(t)])
    for kwargs in ({}, {"use_fixed_curvature_lookahead": True}, {"use_velocity_scaled_lookahead_dist": False}):
        state = _closed_loop(field, path, (1.0, 4.0, math.atan2(0.8, 5.0 / (2 * math.pi))), **kwargs)
        assert math.hypot(state.x - path[-1, 0], state.y - path[-1, 1]) < 0.1


@pytest.mark.kernel_contract
def test_random_states_compiled_equals_reference():
    rng = np.random.default_rng(24)
    occ = rng.random((60, 60)) < 0.04
    field = field_of(occ)
    modes = set()
    for _ in range(300):
        x, y, theta = rng.uniform(1.0, 5.0), rng.uniform(1.0, 5.0), rng.uniform(-math.pi, math.pi)
        v0, w0 = rng.uniform(0.0, 1.0), rng.uniform(-2.0, 2.0)
        heading = theta + rng.normal(0.0, 1.0)
        bend = rng.normal(0.0, 0.5)
        s = np.linspace(0.0, 3.0, 40)
        path = np.column_stack([x + s * np.cos(heading + bend * s), y + s * np.sin(heading + bend * s)])
        peds = [(x + rng.uniform(-1, 1), y + rng.uniform(-1, 1), 0.3)] if rng.random() < 0.5 else []
        obs = observation(field, (x, y, theta), (v0, w0), path, peds)
        ((vc, wc), mc), ((vr, wr), mr) = both(obs)
        assert mc == mr
        assert_floats_agree([vc, wc], [vr, wr], "RPP command")
        modes.add(mr)
    assert modes == {TRACK, ROTATING, STOPPED}


def test_no_global_path_heads_for_the_goal():
    field = field_of(np.zeros((80, 80), bool))
    obs = observation(field, (2.0, 2.0, 0.0), (0.3, 0.0), None)
    obs.goal = np.array([6.0, 2.0])
    for (v, w), mode in both(obs):
        assert mode == TRACK and v > 0.2 and abs(w) < 1e-9
