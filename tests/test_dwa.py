"""Tests of the dynamic window and the DWA planner (SPEC 4.2, 4.3).

* `window` is exactly Vs ∩ Vd whenever that is non-empty, and a point of Vs otherwise;
* the sampled candidates lie in the window;
* boxed in (every candidate collides) the planner brakes at full deceleration and never
  accelerates; in open space it does not brake;
* the chosen (v, omega) rollout never touches a static obstacle (checked against the distance
  field the planner used and against the exact geometry) nor a predicted pedestrian;
* Va: admissible pairs satisfy v <= sqrt(2 dist a_v) and |omega| <= sqrt(2 dist a_w), dist being
  the free arc length along the candidate's arc, past the horizon up to d_cap (followed
  independently along the exact arc); next to a wall the yaw part drops tight arcs that Vd allows;
  with a horizon shorter than the stopping time, the speed part keeps the robot able to stop; a
  clear rollout that fails both parts counts once, as a speed exclusion; d_cap is the larger of
  the two stopping terms (BARN's Jackal, whose terms differ);
* the curvature limit keeps every moving candidate on an arc no tighter than r_min and turns in
  place only when no moving candidate is admissible;
* the standstill recovery (``curvature_gives_way``): the limit alone leaves the robot standing in
  front of a box on its way (Table 6's standstill, staged); with the key, the limit gives way to
  the article's window exactly where it admits no moving candidate and nowhere else, and the
  robot gets round the box; only the soadwa profile sets it.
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


def braking_tie(posts):
    """A staged brake, mirror-symmetric about the robot's heading: 0.1 m cells, the robot at
    (2, 2) heading +x at 1 m/s with omega 0 (so the window's yaw rates are symmetric about 0), and
    one-cell posts at (dx, +-dy) cells from it for each (dx, dy) of `posts`. Every rollout touches
    something; mirrored yaw rates touch at the same step with the same clearance. Returns
    (state, obstacles, goal, segment start)."""
    occ = np.zeros((41, 41), bool)
    for dx, dy in posts:
        occ[20 + dy, 20 + dx] = occ[20 - dy, 20 + dx] = True
    grid = GridMap(occ, resolution=0.1)
    obstacles = Obstacles(DistanceField(grid, occ, 4), *NO_PEDS)
    return RobotState(2.0, 2.0, 0.0, 1.0, 0.0), obstacles, np.array([3.9, 2.0]), np.array([1.0, 2.0])


# the staged brakes: posts, and the yaw rate the rule picks (found by a seeded search of such
# layouts, kept where several yaw rates share the latest contact)
BRAKING_TIES = [(((7, 6), (11, 2)), -0.04), (((14, 0), (10, 4)), -0.12), (((16, 0), (10, 6)), -0.28)]


@pytest.mark.parametrize("posts, expected", BRAKING_TIES)
def test_braking_among_equal_times_to_contact_takes_the_clearest_then_the_lowest_yaw_rate(posts, expected):
    """The braking rule among equal times to contact (DWAPlanner._brake): the latest first contact;
    among those, the largest clearance of the rollout (capped; here the least deep penetration,
    neither the smallest |omega| nor the first sample); between mirrored yaw rates that tie
    exactly in both, the first in the window's order, i.e. the lower yaw rate -|omega| (numpy's
    argmax)."""
    state, obstacles, goal, seg = braking_tie(posts)
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS, compiled=False)
    cands, admissible = planner.candidates(state, obstacles, goal, seg)
    assert not admissible.any()
    ttc = planner._first_contact(cands, obstacles, 0)
    clearance = cands.clearance[0]
    w = cands.omega
    assert np.allclose(w, -w[::-1], rtol=0, atol=1e-12)  # the window's samples, to rounding
    assert np.array_equal(ttc, ttc[::-1]) and np.array_equal(clearance, clearance[::-1])  # exact ties
    latest = np.nonzero(ttc == ttc.max())[0]
    assert len(latest) >= 4 and len(set(clearance[latest])) > 1  # a tie in time that clearance breaks
    d = planner.plan_reference(state, obstacles, goal, seg)
    assert d.braking and d.admissible == 0 and d.v == pytest.approx(0.9)
    assert d.omega == pytest.approx(expected) and d.omega < 0
    j = int(np.nonzero(w == d.omega)[0][0])
    assert ttc[j] == ttc.max() and clearance[j] == clearance[latest].max()
    assert d.omega != w[latest[np.argmin(np.abs(w[latest]))]]  # not the smallest |omega| of the latest
    mirror = len(w) - 1 - j
    assert ttc[mirror] == ttc[j] and clearance[mirror] == clearance[j] and w[mirror] > 0  # its mirror ties exactly
    if posts == BRAKING_TIES[0][0]:
        assert j != latest[0]  # clearance, not the order, picks among the latest contacts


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


def independent_free_arc(grid, state, v, w, robot, limit, ds=0.005):
    """(nv, nw) Va distance followed independently: the exact unicycle arc from the start pose (not
    the planner's Euler rollout plus extension) in steps of `ds`, with EXACT clearance to the
    occupied squares (not the distance field), up to d_cap; the arc length of the first point whose
    clearance is below `limit`."""
    cap = max(robot.max_speed ** 2 / (2 * robot.max_accel), robot.max_yaw_rate ** 2 / (2 * robot.max_yaw_accel))
    s = np.arange(1, int(np.ceil(cap / ds)) + 1) * ds
    vv, ww = np.meshgrid(v, w, indexing="ij")
    moving = vv > 1e-9
    t = s[None, None, :] / np.where(moving, vv, 1.0)[..., None]
    turning = np.abs(ww) > 1e-9
    k = np.where(turning, ww, 1.0)[..., None]
    th = state.theta
    x = np.where(turning[..., None], state.x + (np.sin(th + k * t) - np.sin(th)) * vv[..., None] / k,
                 state.x + np.cos(th) * s[None, None, :])
    y = np.where(turning[..., None], state.y + (np.cos(th) - np.cos(th + k * t)) * vv[..., None] / k,
                 state.y + np.sin(th) * s[None, None, :])
    clear = point_clearance(grid, np.column_stack([x.ravel(), y.ravel()]), reach=1.0).reshape(x.shape)
    hit = clear < limit
    out = np.where(hit.any(axis=2), s[hit.argmax(axis=2)], cap)
    return np.where(moving, out, cap), cap


# States next to the walls of scenario1, slow and turning: where the free arc past a 2 s horizon
# matters (a fast rollout is 2 m long, far beyond d_cap = 0.5 m).
def _near_wall_states():
    grid, field = scenario1()
    rng = np.random.default_rng(11)
    states = []
    while len(states) < 60:
        x, y = rng.uniform(0, 29, 2)
        if REACH + 0.02 <= field.at(x, y) <= REACH + 0.4:
            states.append(RobotState(x, y, rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 0.3),
                                     rng.uniform(-2.0, 2.0)))
    return states


def test_va_admissible_pairs_can_stop_before_contact():
    """Every admissible pair satisfies both inequalities of Va, with dist followed independently
    along the exact arc with exact clearance; and the test is not vacuous: some clear pairs are
    excluded by Va. The planner reads clearance off a 5 cm distance field and samples the arc
    every 5 cm, so it is held to contacts at least two field cells deep (such a contact spans
    more than 10 cm of arc, which its samples cannot skip), plus one sample of arc."""
    grid, field = scenario1()
    planner = DWAPlanner(ROBOT, CFG, ALL_TERMS)
    excluded = 0
    for state in _near_wall_states():
        cands, admissible = planner.candidates(state, no_peds(field), np.array([29.0, 29.0]),
                                               np.array([state.x, state.y]))
        dist, cap = independent_free_arc(grid, state, cands.v, cands.omega, ROBOT, REACH - 2 * field.h)
        dist = dist + 0.05
        vv = np.broadcast_to(cands.v[:, None], dist.shape)
        ww = np.broadcast_to(np.abs(cands.omega)[None, :], dist.shape)
        assert np.all(vv[admissible] <= np.sqrt(2 * dist[admissible] * ROBOT.max_accel) + 1e-9)
        assert np.all(ww[admissible] <= np.sqrt(2 * dist[admissible] * ROBOT.max_yaw_accel) + 1e-9)
        excluded += sum(cands.excluded)
    assert excluded > 0


def test_va_yaw_part_excludes_fast_turning_next_to_a_wall():
    """Slow and turning towards a wall 0.2 m away: the tight arcs are clear over the horizon (and
    allowed by Vd) but reach the wall soon after it, and |omega| <= sqrt(2 dist a_w) drops them."""
    occ = np.zeros((12, 12), bool)
    occ[6:, :] = True  # a wall whose face is y = 5.5
    grid = GridMap(occ)
    field = DistanceField(grid, occ)
    robot = RobotConfig(max_yaw_accel=1.0)
    cfg = DWAConfig(omega_samples=9, v_samples=5)
    planner = DWAPlanner(robot, cfg, ALL_TERMS)
    gap = 0.2
    state = RobotState(5.0, 5.5 - REACH - gap, 0.0, 0.1, 0.8)  # heading along the wall, turning towards it
    cands, admissible = planner.candidates(state, no_peds(field), np.array([10.0, 3.0]), np.array([2.0, 3.0]))
    v_lo, v_hi, w_lo, w_hi = window(robot, state.v, state.omega, cfg.dt)
    assert w_hi == pytest.approx(0.9)  # Vd allows turning at 0.9 rad/s
    i = int(np.argmin(np.abs(cands.v - 0.1)))
    j = int(np.argmax(cands.omega))
    xs, ys, _ = rollout(state.x, state.y, state.theta, cands.v[i:i + 1], cands.omega[j:j + 1], cfg.dt, cfg.steps)
    assert point_clearance(grid, np.column_stack([xs.ravel(), ys.ravel()])).min() > REACH  # clear over the horizon
    dist, _ = independent_free_arc(grid, state, cands.v[i:i + 1], cands.omega[j:j + 1], robot, REACH)
    assert dist[0, 0] < 0.3  # but the arc reaches the wall soon after
    assert cands.omega[j] > math.sqrt(2 * (dist[0, 0] + 0.05) * robot.max_yaw_accel)
    assert cands.v[i] <= math.sqrt(2 * dist[0, 0] * robot.max_accel)  # the speed part holds
    assert not admissible[i, j]
    assert cands.excluded[1] > 0
    # without the wall the same pair is admissible
    free = GridMap(np.zeros((12, 12), bool))
    cands2, admissible2 = planner.candidates(state, no_peds(DistanceField(free, free.occupancy)),
                                             np.array([10.0, 3.0]), np.array([2.0, 3.0]))
    assert admissible2[i, j]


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


SHORT_HORIZON = DWAConfig(horizon_s=0.1)  # one 0.1 s step: 0.1 m at full speed, under the 0.5 m stopping distance
VA_BOTH_FAIL_GOAL, VA_BOTH_FAIL_SEGMENT_START = np.array([6.0, 11.0]), np.array([1.0, 6.0])


@lru_cache(maxsize=None)
def wall_face_at_6_5() -> tuple[GridMap, DistanceField]:
    """A 12 x 12 map of 1 m cells whose columns 7.. are a wall: its face is x = 6.5."""
    occ = np.zeros((12, 12), bool)
    occ[:, 7:] = True
    grid = GridMap(occ)
    return grid, DistanceField(grid, occ)


def fast_turn_at_a_wall() -> RobotState:
    """On wall_face_at_6_5, the planning disc 0.2 m before the wall, driving straight at it at 1 m/s
    and turning left at 2 rad/s. The default robot's window is then v in [0.9, 1] m/s, omega in
    [1.6, 2] rad/s (7 x 21 samples): with SHORT_HORIZON every rollout is at most 0.1 m long, clear of
    the wall, and every arc (radius v / omega of 0.45 .. 0.625 m) reaches it after R asin(0.2 / R)
    <= 0.21 m of arc."""
    return RobotState(6.5 - REACH - 0.2, 6.0, 0.0, 1.0, 2.0)


@pytest.mark.parametrize("va", ["both", "speed", "yaw_rate"])
def test_va_a_clear_rollout_failing_both_parts_counts_once_as_a_speed_exclusion(va):
    """Va's exclusion counts where every clear rollout fails both of its parts (fast_turn_at_a_wall
    with a 0.1 s horizon): the 147 rollouts are all clear over the horizon, and each free arc, at
    most about 0.26 m (0.21 m of arc to the wall, plus the distance field's error of under 5 cm), is
    below both 0.9^2 / (2 a_v) = 0.405 m and 1.6^2 / (2 a_w) = 0.32 m, so every pair fails
    v <= sqrt(2 dist a_v) and |omega| <= sqrt(2 dist a_w) alike (either part alone admits nothing).
    Each rollout counts once, as a speed exclusion: (va_excluded_speed, va_excluded_yaw) = (147, 0)
    whichever parts apply (the yaw count is of rollouts that pass the speed part); nothing is
    admissible and the robot brakes."""
    _, field = wall_face_at_6_5()
    state = fast_turn_at_a_wall()
    cfg = DWAConfig(horizon_s=SHORT_HORIZON.horizon_s, va=va)
    planner = DWAPlanner(ROBOT, cfg, ALL_TERMS, compiled=False)
    cands, admissible = planner.candidates(state, no_peds(field), VA_BOTH_FAIL_GOAL, VA_BOTH_FAIL_SEGMENT_START)
    assert (len(cands.v), len(cands.omega)) == (7, 21)
    assert (cands.v.min(), cands.omega.min()) == pytest.approx((0.9, 1.6))
    assert np.isinf(independent_contact(field, state, cands.v, cands.omega, cfg)).all()  # all 147 clear
    assert not admissible.any()
    d = planner.plan_reference(state, no_peds(field), VA_BOTH_FAIL_GOAL, VA_BOTH_FAIL_SEGMENT_START)
    assert (d.va_excluded_speed, d.va_excluded_yaw) == (7 * 21, 0)
    assert d.braking and d.admissible == 0


# BARN's Jackal (configs/barn_test.yaml): v_max^2 / (2 a_v) = 0.5^2 / 20 = 0.0125 m and
# omega_max^2 / (2 a_w) = 1.57^2 / 40 = 0.0616 m differ (the default robot makes both 0.5 m)
JACKAL = RobotConfig(radius_m=0.268, min_speed=0.0, max_speed=0.5, max_yaw_rate=1.57, max_accel=10.0,
                     max_yaw_accel=20.0)
JACKAL_CAP = 1.57 ** 2 / (2 * 20.0)


def test_va_cap_is_the_larger_of_the_two_stopping_terms():
    """d_cap = max(v_max^2 / (2 a_v), omega_max^2 / (2 a_w)), the free arc past which neither part of Va
    can bind: 0.0616 m for the Jackal (not its 0.0125 m speed term). In open space every clear
    rollout's free arc is d_cap (from rest the slowest moving rollout, 1/12 m/s over 2 s, is longer),
    so the yaw part admits |omega| up to sqrt(2 d_cap a_w) = omega_max: from rest, every moving pair
    of the window (6 speeds up to 0.5 m/s, 21 yaw rates in [-1.57, 1.57]) with |omega| < 1.5 is
    admissible, at least 6 x 19 = 114 pairs, |omega| up to 1.41 or more. With the smaller term as
    the cap only |omega| <= sqrt(2 0.0125 20) = 0.707 would be (6 x 9 pairs)."""
    _, field = open_field()
    planner = DWAPlanner(JACKAL, CFG, ALL_TERMS, compiled=False)
    assert planner.va_cap == pytest.approx(JACKAL_CAP, rel=1e-12)
    assert JACKAL_CAP == pytest.approx(0.0616225) and 0.5 ** 2 / (2 * 10.0) == pytest.approx(0.0125)
    state = RobotState(10.0, 10.0, 0.0, 0.0, 0.0)
    cands, admissible = planner.candidates(state, no_peds(field), np.array([5.0, 11.0]), np.array([10.0, 10.0]))
    assert cands.v[0] == 0.0 and len(cands.v) == 7 and len(cands.omega) == 21
    inner = np.abs(cands.omega) < 1.5
    assert inner.sum() == 19 and admissible[1:, inner].all()  # every moving pair with |omega| < 1.5
    ww = np.broadcast_to(np.abs(cands.omega)[None, :], admissible.shape)
    assert ww[admissible].max() > 1.41
    d = planner.plan_reference(state, no_peds(field), np.array([5.0, 11.0]), np.array([10.0, 10.0]))
    assert 6 * 19 <= d.admissible <= 6 * 21 and d.va_excluded_speed == 0
    assert not d.braking and d.omega > 1.41  # the goal behind it, on the left: it turns as fast as the window allows


def test_curvature_limit_keeps_arcs_no_tighter_than_r_min():
    grid, field = scenario1()
    cfg = DWAConfig(min_turning_radius_m=0.5)
    planner = DWAPlanner(ROBOT, cfg, ALL_TERMS)
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(200):
        x, y = rng.uniform(0, 29, 2)
        if field.at(x, y) < REACH + 0.02:
            continue
        state = RobotState(x, y, rng.uniform(-math.pi, math.pi), rng.uniform(0, 1), rng.uniform(-2, 2))
        cands, admissible = planner.candidates(state, no_peds(field), np.array([29.0, 29.0]), np.array([x, y]))
        vv = np.broadcast_to(cands.v[:, None], admissible.shape)
        ww = np.broadcast_to(np.abs(cands.omega)[None, :], admissible.shape)
        moving = admissible & (vv > 1e-9)
        assert np.all(ww[moving] <= vv[moving] / 0.5 + 1e-9)
        # ... and the bend the previous step left stays within r_min too
        assert np.all(vv[moving] + state.v >= 2 * 0.5 * abs(state.omega) - 1e-9) if state.v > 0 else True
        if admissible.any() and not moving.any():
            assert np.all(vv[admissible] <= 1e-9)  # turning in place, only when no arc is admissible
        checked += int(moving.any())
    assert checked > 50


def test_curvature_limit_turns_in_place_when_no_arc_is_admissible():
    """At rest facing a wall, every moving arc within r_min reaches the wall: turning in place is
    then the only admissible kind of motion; without the limit, tight arcs would be used."""
    occ = np.zeros((12, 12), bool)
    occ[:, 7:] = True  # wall face at x = 6.5
    grid = GridMap(occ)
    field = DistanceField(grid, occ)
    state = RobotState(6.5 - REACH - 0.05, 6.0, 0.0, 0.0, 0.0)
    limited = DWAPlanner(ROBOT, DWAConfig(min_turning_radius_m=0.5, horizon_s=5.0), ALL_TERMS)
    cands, admissible = limited.candidates(state, no_peds(field), np.array([1.0, 6.0]), np.array([6.0, 6.0]))
    assert admissible.any()
    assert np.all(np.broadcast_to(cands.v[:, None], admissible.shape)[admissible] <= 1e-9)
    free = DWAPlanner(ROBOT, DWAConfig(horizon_s=5.0), ALL_TERMS)
    cands, admissible = free.candidates(state, no_peds(field), np.array([1.0, 6.0]), np.array([6.0, 6.0]))
    assert (admissible & (cands.v[:, None] > 0)).any()  # without the limit: creeping away on tight arcs


# ----------------------------------------------------------------------------- standstill recovery

LIMITED = DWAConfig(min_turning_radius_m=0.5)
GIVES_WAY = DWAConfig(min_turning_radius_m=0.5, curvature_gives_way=True)


@lru_cache(maxsize=None)
def box_ahead() -> tuple[GridMap, DistanceField]:
    """Table 6's standstill staged: a box of two cells (x 11.5 .. 13.5, y 5.5 .. 6.5) on the way to
    the local goal (20, 6), on an otherwise open floor."""
    occ = np.zeros((12, 24), bool)
    occ[6, 12:14] = True
    grid = GridMap(occ)
    return grid, DistanceField(grid, occ, 20)


def box_start() -> RobotState:
    """At rest 3 cm before the box (the field's 5 cm cells read 2.5 cm), turned 0.1 rad from it."""
    return RobotState(11.5 - REACH - 0.03, 6.0, 0.1, 0.0, 0.0)


def drive(planner: DWAPlanner, field: DistanceField, state: RobotState, steps: int):
    """The closed loop on the staged box (no pedestrians): the states and the decisions."""
    states, decisions = [state], []
    for _ in range(steps):
        d = planner.plan(state, no_peds(field), np.array([20.0, 6.0]), np.array([2.0, 6.0]))
        s = state
        state = RobotState(s.x + d.v * 0.1 * math.cos(s.theta), s.y + d.v * 0.1 * math.sin(s.theta),
                           s.theta + d.omega * 0.1, d.v, d.omega)
        states.append(state)
        decisions.append(d)
    return states, decisions


def test_curvature_limit_alone_stands_still_in_front_of_a_box():
    """Without the recovery: every arc within r_min from rest touches the box, the turns on the spot
    are scored by the heading terms alone, the best faces the goal through the box, and the robot
    stands there: the fixed point of Table 6's soa_dwa_plus."""
    _, field = box_ahead()
    state = box_start()
    art = DWAPlanner(ROBOT, CFG, ALL_TERMS, compiled=False)
    cands, admissible = art.candidates(state, no_peds(field), np.array([20.0, 6.0]), np.array([2.0, 6.0]))
    assert (admissible & (cands.v[:, None] > 0)).any()  # the article's window has tight arcs away from it
    states, decisions = drive(DWAPlanner(ROBOT, LIMITED, ALL_TERMS, compiled=False), field, state, 60)
    assert all(d.v == 0.0 and not d.braking for d in decisions)
    assert all(d.omega == 0.0 for d in decisions[30:])  # at rest, facing the goal, for good
    assert states[-1].x == state.x and abs(states[-1].theta) < 0.05


def test_curvature_gives_way_where_it_leaves_no_moving_candidate():
    """With curvature_gives_way the limited window gives way to the article's window (exactly its
    admissible set) at the standstill, and the robot turns away from the box, gets round it and
    on to the goal, never touching it."""
    _, field = box_ahead()
    state = box_start()
    goal, seg = np.array([20.0, 6.0]), np.array([2.0, 6.0])
    art = DWAPlanner(ROBOT, CFG, ALL_TERMS, compiled=False)
    recovering = DWAPlanner(ROBOT, GIVES_WAY, ALL_TERMS, compiled=False)
    _, a_art = art.candidates(state, no_peds(field), goal, seg)
    cands, a_rec = recovering.candidates(state, no_peds(field), goal, seg)
    np.testing.assert_array_equal(a_rec, a_art)
    d = recovering.plan(state, no_peds(field), goal, seg)
    assert d.v > 0 and d.omega > 0.3  # a tight arc at creeping speed, turning away (to the free side)
    states, decisions = drive(recovering, field, state, 120)
    assert states[-1].x > 14.0  # past the box's far end (13.5)
    assert min(field.at(s.x, s.y) for s in states) >= REACH
    # the limit holds again once an arc within it is admissible: the last 40 steps all keep it
    for s, d in zip(states[-41:-1], decisions[-40:]):
        assert abs(d.omega) <= d.v / 0.5 + 1e-9


def test_curvature_gives_way_changes_no_decision_where_an_arc_is_admissible():
    """The rule's criterion (fixed before it was chosen): where the curvature-limited window admits
    a moving candidate, the admissible set and the decision are the limited window's; where it
    admits none, the set is the article window's (collision-free, Va). Random states near the
    walls of scenario1, at rest or slow (where the standstill happens) and faster."""
    grid, field = scenario1()
    limited = DWAPlanner(ROBOT, LIMITED, ALL_TERMS, compiled=False)
    recovering = DWAPlanner(ROBOT, GIVES_WAY, ALL_TERMS, compiled=False)
    art = DWAPlanner(ROBOT, CFG, ALL_TERMS, compiled=False)
    rng = np.random.default_rng(14)
    counts = {"arc": 0, "gives_way": 0}
    for _ in range(3000):
        x, y = rng.uniform(0, 29, 2)
        near = rng.random() < 0.5  # at rest a few cm from a wall, or anywhere within 0.4 m of one
        if not REACH <= field.at(x, y) < REACH + (0.06 if near else 0.4):
            continue
        v0 = 0.0 if near else float(rng.uniform(0, 1))
        state = RobotState(x, y, rng.uniform(-math.pi, math.pi), v0, rng.uniform(-0.5, 0.5))
        goal, seg = np.array([x, y]) + rng.uniform(-6, 6, 2), np.array([x, y])
        cl, al = limited.candidates(state, no_peds(field), goal, seg)
        _, ar = recovering.candidates(state, no_peds(field), goal, seg)
        if (al & (cl.v[:, None] > 1e-9)).any():
            np.testing.assert_array_equal(ar, al)
            assert recovering.plan(state, no_peds(field), goal, seg) == limited.plan(state, no_peds(field), goal, seg)
            counts["arc"] += 1
        else:
            _, aa = art.candidates(state, no_peds(field), goal, seg)
            np.testing.assert_array_equal(ar, aa)
            counts["gives_way"] += bool((aa & (cl.v[:, None] > 1e-9)).any())
    assert counts["arc"] > 60 and counts["gives_way"] > 8


def test_curvature_gives_way_is_soadwas_only(tmp_path):
    """The soadwa profile (soa_dwa_plus) sets the recovery; the article's algorithms run without it;
    an algorithm defined on soa_dwa_plus can switch it off (the ablation); and without the
    curvature limit the key changes nothing."""
    from soadwa_cli.experiments.config import algorithm_settings, load_config

    cfg = load_config("table6_lab")
    for name in cfg.algorithms:
        _, dwa = algorithm_settings(cfg, cfg.algorithm(name))
        assert dwa.curvature_gives_way == (name == "soa_dwa_plus"), name
        assert (dwa.min_turning_radius_m is not None) == dwa.curvature_gives_way
    path = tmp_path / "ablation.yaml"
    path.write_text("name: ablation\ntrials: 2\nscenarios: [lab]\nreference_algorithm: soa_dwa_plus\n"
                    "algorithms:\n  - soa_dwa_plus\n  - {name: no_recovery, base: soa_dwa_plus, "
                    "dwa: {curvature_gives_way: false}}\n")
    cfg = load_config(path)
    _, dwa = algorithm_settings(cfg, cfg.algorithm("no_recovery"))
    assert (dwa.min_turning_radius_m, dwa.curvature_gives_way) == (0.5, False)
    _, field = box_ahead()
    plain = DWAPlanner(ROBOT, CFG, ALL_TERMS, compiled=False)
    keyed = DWAPlanner(ROBOT, DWAConfig(curvature_gives_way=True), ALL_TERMS, compiled=False)
    assert drive(plain, field, box_start(), 40) == drive(keyed, field, box_start(), 40)


def test_table6_trial_stuck_without_the_recovery_reaches_the_goal_with_it(tmp_path):
    """Table 6's lab, trial 0, soa_dwa_plus: without the recovery it stands in front of the unknown
    boxes at about (30.1, 17.7-18.0; the pedestrians' timing follows the article profile's global path)
    until the stuck timer ends; with it, it reaches the goal."""
    from soadwa_cli.experiments.config import load_config
    from soadwa_cli.experiments.runner import TrialKey, run_trial

    path = tmp_path / "t6.yaml"
    # soa_dwa_plus as it was before its clearance-aware plans, replanning and recoveries, with and
    # without the standstill recovery of the curvature-limited window
    before = ("global_planner: {cost_weight: 0.0, plan_margin_m: 0.0, heuristic: euclidean}, "
              "navigation: {replan: false, recoveries: []}")
    path.write_text("name: t6\ntrials: 1\nbase_seed: 2025\nscenarios: [lab]\nreference_algorithm: soa_dwa_plus\n"
                    f"algorithms:\n  - {{name: gives_way, base: soa_dwa_plus, {before}}}\n"
                    f"  - {{name: no_recovery, base: soa_dwa_plus, dwa: {{curvature_gives_way: false}}, {before}}}\n"
                    "  - soa_dwa_plus\n")
    cfg = load_config(path)  # Table 6's seed and scenario: its trial 0
    rows = {r["algorithm"]: r for r in run_trial(cfg, TrialKey(0, 0)).rows}
    stuck = rows["no_recovery"]
    assert stuck["outcome"] == "stuck"
    assert math.hypot(stuck["failure_x"] - 30.1, stuck["failure_y"] - 17.85) < 0.3
    assert stuck["moving_candidates"] in (0, None)  # nothing forward left: the standstill, not a slow drive
    assert rows["gives_way"]["outcome"] == "reached"
    assert rows["soa_dwa_plus"]["outcome"] == "reached"  # and today's soa_dwa_plus


def ring_around(x: float = 2.0, y: float = 2.0, radius: float = 1.0):
    """A ring of occupied 0.1 m cells `radius` from (x, y): every rollout that moves touches it."""
    ys, xs = np.mgrid[0:41, 0:41]
    d = np.hypot(xs * 0.1 - x, ys * 0.1 - y)
    occ = np.abs(d - radius) < 0.06
    grid = GridMap(occ, resolution=0.1)
    return Obstacles(DistanceField(grid, occ, 4), *NO_PEDS)


def test_braking_with_curvature_gives_way_is_the_articles_braking():
    """Nothing admissible in a tight bend (1 m/s, 1.9 rad/s, a ring 1 m round): the curvature-limited
    brake keeps the bend and so most of the speed (0.95 m/s instead of 0.9), which drove soadwa's
    robot into walls while it braked for pedestrians; with curvature_gives_way the limit gives way
    here too and it brakes as the article does, at full deceleration."""
    obstacles = ring_around()
    state = RobotState(2.0, 2.0, 0.0, 1.0, 1.9)
    goal, seg = np.array([3.9, 2.0]), np.array([1.0, 2.0])
    article = DWAPlanner(ROBOT, DWAConfig(), ALL_TERMS, compiled=False).plan(state, obstacles, goal, seg)
    limited = DWAPlanner(ROBOT, DWAConfig(min_turning_radius_m=0.5), ALL_TERMS, compiled=False).plan(
        state, obstacles, goal, seg)
    gives_way = DWAPlanner(ROBOT, DWAConfig(min_turning_radius_m=0.5, curvature_gives_way=True), ALL_TERMS,
                           compiled=False).plan(state, obstacles, goal, seg)
    assert article.braking and limited.braking and gives_way.braking
    assert article.v == pytest.approx(1.0 - ROBOT.max_accel * CFG.dt)  # full deceleration
    assert limited.v > article.v + 0.01
    assert (gives_way.v, gives_way.omega) == (article.v, article.omega)
