"""Tests of the dynamic window and the DWA planner (SPEC 4.2, 4.3).

* `window` is exactly Vs ∩ Vd whenever that is non-empty, and a point of Vs otherwise;
* the sampled candidates lie in the window;
* boxed in (every candidate collides) the planner brakes at full deceleration and never
  accelerates; in open space it does not brake;
* the chosen (v, omega) rollout never touches a static obstacle (checked against the distance
  field the planner used and against the exact geometry) nor a predicted pedestrian;
* Va: admissible pairs satisfy v <= sqrt(2 dist a_v) and |omega| <= sqrt(2 dist a_w), dist being
  the arc length before the rollout first touches something (checked independently); with a
  horizon shorter than the stopping time, Va alone keeps the robot able to stop before a wall.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from soadwa_cli.grids.geometry import point_clearance
from soadwa_cli.grids.formats import load_map
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning.dwa import DWAConfig, DWAPlanner, Obstacles, window
from soadwa_cli.experiments.resources import resolve_path
from soadwa_cli.robot import RobotConfig, RobotState, rollout

ALL_TERMS = ("heading", "velocity", "clearance", "path_distance", "path_heading", "dynamic")
ROBOT = RobotConfig()
CFG = DWAConfig()
REACH = ROBOT.radius_m + CFG.safety_margin_m
NO_PEDS = (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))


@lru_cache(maxsize=None)
def scenario1() -> tuple[GridMap, DistanceField]:
    grid = load_map(resolve_path("scenario1", "maps", (".txt",)))
    return grid, DistanceField(grid, grid.occupancy, 20)


@lru_cache(maxsize=None)
def open_field() -> tuple[GridMap, DistanceField]:
    grid = GridMap(np.zeros((20, 20), bool))
    return grid, DistanceField(grid, grid.occupancy)


def no_peds(field) -> Obstacles:
    return Obstacles(field, *NO_PEDS)


# ----------------------------------------------------------------------------- the window

robot_configs = st.builds(
    lambda vmin_frac, vmax, wmax, a, aw: RobotConfig(min_speed=vmin_frac * vmax, max_speed=vmax, max_yaw_rate=wmax,
                                                      max_accel=a, max_yaw_accel=aw),
    st.sampled_from([0.0, 0.0, 0.1, 0.5]), st.floats(0.05, 3.0), st.floats(0.05, 4.0), st.floats(0.05, 5.0),
    st.floats(0.05, 10.0))


@settings(max_examples=400, deadline=None)
@given(robot=robot_configs, v_frac=st.floats(-0.5, 3.0), w_frac=st.floats(-3.0, 3.0),
       dt=st.floats(0.01, 1.0))
def test_window_never_leaves_vs_and_vd(robot, v_frac, w_frac, dt):
    """v0 ranges over [-0.5, 3] x max_speed (so also well above max_speed), omega0 over +-3 x limit."""
    v0, w0 = v_frac * robot.max_speed, w_frac * robot.max_yaw_rate
    v_lo, v_hi, w_lo, w_hi = window(robot, v0, w0, dt)
    eps = 1e-12
    assert v_lo <= v_hi and w_lo <= w_hi  # never empty
    # always inside Vs
    assert robot.min_speed - eps <= v_lo and v_hi <= robot.max_speed + eps
    assert -robot.max_yaw_rate - eps <= w_lo and w_hi <= robot.max_yaw_rate + eps
    # Vs ∩ Vd, speed axis
    vd_lo, vd_hi = v0 - robot.max_accel * dt, v0 + robot.max_accel * dt
    if max(vd_lo, robot.min_speed) <= min(vd_hi, robot.max_speed):
        assert v_lo == pytest.approx(max(vd_lo, robot.min_speed), abs=1e-12)  # exactly the intersection
        assert v_hi == pytest.approx(min(vd_hi, robot.max_speed), abs=1e-12)
        assert vd_lo - eps <= v_lo and v_hi <= vd_hi + eps
    else:  # no reachable speed in Vs (v0 far outside it): the point of Vs nearest to Vd
        assert v_lo == v_hi == (robot.max_speed if vd_lo > robot.max_speed else robot.min_speed)
    # Vs ∩ Vd, yaw-rate axis
    wd_lo, wd_hi = w0 - robot.max_yaw_accel * dt, w0 + robot.max_yaw_accel * dt
    if max(wd_lo, -robot.max_yaw_rate) <= min(wd_hi, robot.max_yaw_rate):
        assert w_lo == pytest.approx(max(wd_lo, -robot.max_yaw_rate), abs=1e-12)
        assert w_hi == pytest.approx(min(wd_hi, robot.max_yaw_rate), abs=1e-12)
    else:
        assert w_lo == w_hi == (robot.max_yaw_rate if wd_lo > robot.max_yaw_rate else -robot.max_yaw_rate)


def test_window_examples():
    r = RobotConfig(max_speed=1.0, max_yaw_rate=2.0, max_accel=1.0, max_yaw_accel=4.0)
    assert window(r, 0.0, 0.0, 0.1) == pytest.approx((0.0, 0.1, -0.4, 0.4))
    assert window(r, 0.95, 1.9, 0.1) == pytest.approx((0.85, 1.0, 1.5, 2.0))
    assert window(r, 1.05, 0.0, 0.1) == pytest.approx((0.95, 1.0, -0.4, 0.4))  # above max_speed, but reachable
    assert window(r, 5.0, 0.0, 0.1)[:2] == (1.0, 1.0)  # far above: clamped to Vs


@settings(max_examples=150, deadline=None)
@given(x=st.floats(3.0, 16.0), y=st.floats(3.0, 16.0), theta=st.floats(-math.pi, math.pi),
       v0=st.floats(0.0, 1.0), w0=st.floats(-2.0, 2.0), nv=st.integers(1, 9), nw=st.integers(1, 31))
def test_candidates_lie_in_the_window(x, y, theta, v0, w0, nv, nw):
    _, field = open_field()
    cfg = DWAConfig(v_samples=nv, omega_samples=nw)
    planner = DWAPlanner(ROBOT, cfg, ALL_TERMS)
    cands, admissible = planner.candidates(RobotState(x, y, theta, v0, w0), no_peds(field),
                                           np.array([19.0, 19.0]), np.array([x, y]))
    v_lo, v_hi, w_lo, w_hi = window(ROBOT, v0, w0, cfg.dt)
    eps = 1e-9
    assert np.all((cands.v >= v_lo - eps) & (cands.v <= v_hi + eps))
    assert np.all((cands.omega >= w_lo - eps) & (cands.omega <= w_hi + eps))
    assert len(cands.v) <= nv and len(cands.omega) <= nw
    assert admissible.shape == cands.end_x.shape == (len(cands.v), len(cands.omega))
    if v_hi - v_lo > 1e-9 and nv > 1:  # the grid spans the whole window
        assert cands.v[0] == pytest.approx(v_lo) and cands.v[-1] == pytest.approx(v_hi)


# ----------------------------------------------------------------------------- braking

def pocket() -> DistanceField:
    """A 5 x 5 map with only the centre cell (2, 2) free: a 1 m x 1 m pocket."""
    occ = np.ones((5, 5), bool)
    occ[2, 2] = False
    grid = GridMap(occ)
    return DistanceField(grid, grid.occupancy)


@pytest.mark.parametrize("v0, w0, theta", [(0.5, 0.0, 0.0), (1.0, 0.0, 0.7), (0.3, 1.0, -2.0), (0.3, -0.5, 3.0)])
def test_boxed_in_pocket_brakes_at_full_deceleration(v0, w0, theta):
    field = pocket()
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    state = RobotState(2.0, 2.0, theta, v0, w0)
    cands, admissible = planner.candidates(state, no_peds(field), np.array([2.0, 4.0]), np.array([2.0, 2.0]))
    assert not admissible.any()  # every sampled pair leaves the pocket within the horizon
    d = planner.plan(state, no_peds(field), np.array([2.0, 4.0]), np.array([2.0, 2.0]))
    v_lo, v_hi, w_lo, w_hi = window(ROBOT, v0, w0, CFG.dt)
    assert d.braking and d.admissible == 0
    assert d.v == pytest.approx(v_lo)  # the lowest speed of the window ...
    assert d.v == pytest.approx(max(0.0, v0 - ROBOT.max_accel * CFG.dt))  # ... i.e. full deceleration
    assert d.v <= v0  # never accelerates
    assert w_lo - 1e-9 <= d.omega <= w_hi + 1e-9


def converging_ring(n: int = 8, r: float = 1.5, speed: float = 1.0, centre=(10.0, 10.0)) -> tuple:
    """n pedestrians on a ring of radius r walking at the centre: no gap is wide enough to slip through."""
    ang = 2 * np.pi * np.arange(n) / n
    pos = np.column_stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)])
    vel = -speed * np.column_stack([np.cos(ang), np.sin(ang)])
    return pos, vel, np.full(n, 0.3)


@pytest.mark.parametrize("theta", [0.0, 0.39, 2.0])
def test_converging_pedestrians_make_the_robot_brake(theta):
    _, field = open_field()
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    v0 = 0.6
    state = RobotState(10.0, 10.0, theta, v0, 0.0)
    obstacles = Obstacles(field, *converging_ring())
    d = planner.plan(state, obstacles, np.array([18.0, 18.0]), np.array([10.0, 10.0]))
    assert d.braking and d.admissible == 0
    assert d.v == pytest.approx(window(ROBOT, v0, 0.0, CFG.dt)[0]) and d.v < v0


@pytest.mark.parametrize("v0", [0.0, 0.5, 1.0])
def test_open_space_does_not_brake(v0):
    _, field = open_field()
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    d = planner.plan(RobotState(5.0, 5.0, 0.3, v0, 0.0), no_peds(field), np.array([15.0, 15.0]),
                     np.array([5.0, 5.0]))
    assert not d.braking
    assert d.admissible > 0
    assert d.v > 0  # prefer_motion: it moves


def test_pedestrian_far_away_does_not_brake():
    _, field = open_field()
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    peds = (np.array([[17.0, 3.0]]), np.array([[0.0, 1.0]]), np.array([0.3]))
    d = planner.plan(RobotState(5.0, 5.0, 0.0, 0.5, 0.0), Obstacles(field, *peds), np.array([15.0, 5.0]),
                     np.array([5.0, 5.0]))
    assert not d.braking and d.v > 0


# ----------------------------------------------------------------------------- the choice is safe

def chosen_rollout(state: RobotState, v: float, omega: float, cfg: DWAConfig = CFG):
    xs, ys, _ = rollout(state.x, state.y, state.theta, np.array([v]), np.array([omega]), cfg.dt, cfg.steps)
    return xs[0, 0], ys[0, 0]


def check_chosen_is_clear(grid, field, state, d, peds=NO_PEDS, cfg=CFG):
    xs, ys = chosen_rollout(state, d.v, d.omega, cfg)
    # against the very look-up the planner used: no state of the rollout touches the planning disc
    assert field(xs, ys).min() >= REACH
    # against the exact geometry: the field errs by < 0.046 m (one sub-cell diagonal minus half a
    # sub-cell, h = 5 cm), less than the 5 cm safety margin, so the robot disc itself stays clear
    exact = point_clearance(grid, np.column_stack([xs, ys]).astype(float), reach=3.0)
    assert exact.min() >= ROBOT.radius_m
    times = (np.arange(cfg.steps) + 1) * cfg.dt
    for p, vel, r in zip(*peds):
        gap = np.hypot(xs - (p[0] + vel[0] * times), ys - (p[1] + vel[1] * times)) - r
        assert gap.min() >= REACH - 1e-5  # float32 rollout states


@settings(max_examples=250, deadline=None)
@given(x=st.floats(0.0, 29.0), y=st.floats(0.0, 29.0), theta=st.floats(-math.pi, math.pi),
       v0=st.floats(0.0, 1.0), w0=st.floats(-2.0, 2.0), gx=st.integers(0, 29), gy=st.integers(0, 29))
def test_chosen_rollout_never_touches_a_static_obstacle(x, y, theta, v0, w0, gx, gy):
    grid, field = scenario1()
    assume(field.at(x, y) >= REACH + 0.01)
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    state = RobotState(x, y, theta, v0, w0)
    d = planner.plan(state, no_peds(field), np.array([gx, gy], float), np.array([x, y]))
    if not d.braking:
        check_chosen_is_clear(grid, field, state, d)
    else:  # braking: full deceleration, never faster
        assert d.v == pytest.approx(window(ROBOT, v0, w0, CFG.dt)[0]) and d.v <= v0


@settings(max_examples=200, deadline=None)
@given(x=st.floats(0.0, 29.0), y=st.floats(0.0, 29.0), theta=st.floats(-math.pi, math.pi),
       v0=st.floats(0.0, 1.0), px=st.floats(-3.0, 3.0), py=st.floats(-3.0, 3.0),
       pvx=st.floats(-1.0, 1.0), pvy=st.floats(-1.0, 1.0))
def test_chosen_rollout_never_touches_a_predicted_pedestrian(x, y, theta, v0, px, py, pvx, pvy):
    grid, field = scenario1()
    assume(field.at(x, y) >= REACH + 0.01)
    assume(math.hypot(px, py) >= 0.3 + REACH + 0.01)  # not inside the margin already
    peds = (np.array([[x + px, y + py]]), np.array([[pvx, pvy]]), np.array([0.3]))
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    state = RobotState(x, y, theta, v0, 0.0)
    d = planner.plan(state, Obstacles(field, *peds), np.array([29.0, 29.0]), np.array([x, y]))
    if not d.braking:
        check_chosen_is_clear(grid, field, state, d, peds)
    else:
        assert d.v == pytest.approx(window(ROBOT, v0, 0.0, CFG.dt)[0]) and d.v <= v0


def test_robot_facing_a_wall_turns_or_brakes_never_drives_in():
    """A wall 0.6 m ahead of the planning disc at full speed: the straight candidates are dropped."""
    occ = np.zeros((9, 20), bool)
    occ[:, 12] = True
    grid = GridMap(occ)
    field = DistanceField(grid, occ)
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    state = RobotState(11.5 - REACH - 0.6, 4.0, 0.0, 1.0, 0.0)
    cands, admissible = planner.candidates(state, no_peds(field), np.array([18.0, 4.0]), np.array([2.0, 4.0]))
    straight = int(np.argmin(np.abs(cands.omega)))
    assert cands.omega[straight] == 0.0 and not admissible[:, straight].any()
    d = planner.plan(state, no_peds(field), np.array([18.0, 4.0]), np.array([2.0, 4.0]))
    if not d.braking:
        check_chosen_is_clear(grid, field, state, d)
    else:
        assert d.v == pytest.approx(0.9)


# ----------------------------------------------------------------------------- Va

def independent_contact(field, state, v, w, cfg, peds=NO_PEDS):
    """(nv, nw) arc length driven before the first rollout state that touches anything (inf if none)."""
    xs, ys, _ = rollout(state.x, state.y, state.theta, v, w, cfg.dt, cfg.steps)
    touching = field(xs, ys) < REACH
    times = (np.arange(cfg.steps) + 1) * cfg.dt
    for p, vel, r in zip(*peds):
        d = np.hypot(xs - (p[0] + vel[0] * times), ys - (p[1] + vel[1] * times))
        touching |= d < r + REACH
    first = np.where(touching.any(axis=2), touching.argmax(axis=2), -1)
    return np.where(first >= 0, v[:, None] * cfg.dt * first, np.inf)


@settings(max_examples=200, deadline=None)
@given(x=st.floats(0.0, 29.0), y=st.floats(0.0, 29.0), theta=st.floats(-math.pi, math.pi),
       v0=st.floats(0.0, 1.0), w0=st.floats(-2.0, 2.0))
def test_va_admissible_pairs_can_stop_before_contact(x, y, theta, v0, w0):
    grid, field = scenario1()
    assume(field.at(x, y) >= REACH + 0.01)
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    state = RobotState(x, y, theta, v0, w0)
    cands, admissible = planner.candidates(state, no_peds(field), np.array([29.0, 29.0]), np.array([x, y]))
    dist = independent_contact(field, state, cands.v, cands.omega, CFG)
    vv = np.broadcast_to(cands.v[:, None], dist.shape)
    ww = np.broadcast_to(np.abs(cands.omega)[None, :], dist.shape)
    ok = admissible
    assert np.all(vv[ok] <= np.sqrt(2 * dist[ok] * ROBOT.max_accel) + 1e-12)
    assert np.all(ww[ok] <= np.sqrt(2 * dist[ok] * ROBOT.max_yaw_accel) + 1e-12)
    # With the default horizon (2 s >= v_max / (2 a_v) = 0.5 s) the clear part of an admissible
    # rollout is longer than the stopping distance v^2 / (2 a_v): the robot could still stop.
    clear_arc = np.where(np.isinf(dist), vv * CFG.horizon_s, dist)
    assert np.all(vv[ok] ** 2 / (2 * ROBOT.max_accel) <= clear_arc[ok] + 1e-9)


def test_admissible_pairs_are_exactly_those_clear_over_the_horizon():
    """Near a wall, the pairs whose rollout touches it are exactly the inadmissible ones (and, with
    prefer_motion, standing still is dropped while a moving pair is admissible)."""
    grid, field = scenario1()
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    # find a free spot near an obstacle facing it
    state = None
    for cx in range(30):
        for cy in range(30):
            if not grid.occupancy[cy, cx] and cx + 1 < 30 and grid.occupancy[cy, cx + 1] \
                    and field.at(cx, cy) >= REACH + 0.01:
                state = RobotState(float(cx), float(cy), 0.0, 0.8, 0.0)
                break
        if state:
            break
    assert state is not None
    cands, admissible = planner.candidates(state, no_peds(field), np.array([29.0, 29.0]), np.array([0.0, 0.0]))
    dist = independent_contact(field, state, cands.v, cands.omega, CFG)
    assert np.isfinite(dist).any()  # some rollouts do touch the wall
    np.testing.assert_array_equal(admissible, np.isinf(dist) & (cands.v[:, None] > 0))


def test_va_short_horizon_still_requires_stopping_distance():
    occ = np.zeros((9, 20), bool)
    occ[:, 12] = True
    grid = GridMap(occ)
    field = DistanceField(grid, occ)
    cfg = DWAConfig(horizon_s=0.3)
    planner = DWAPlanner(ROBOT, cfg, ALL_TERMS)
    gap = 0.4  # free straight-line distance before the planning disc touches the wall
    state = RobotState(11.5 - REACH - gap, 4.0, 0.0, 1.0, 0.0)
    cands, admissible = planner.candidates(state, no_peds(field), np.array([18.0, 4.0]), np.array([2.0, 4.0]))
    straight = int(np.argmin(np.abs(cands.omega)))
    assert cands.omega[straight] == 0.0
    # Going straight, the obstacle on the trajectory is `gap` ahead: v <= sqrt(2 gap a_v) = 0.894 m/s,
    # but the window's speeds are 0.9 .. 1.0 m/s, so no straight pair may be admissible.
    too_fast = cands.v > math.sqrt(2 * gap * ROBOT.max_accel)
    assert too_fast.all()
    assert not admissible[too_fast, straight].any()
