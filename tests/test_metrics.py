"""Tests for soadwa_cli.metrics: turning points, smoothness, turning angle and path length on
hand-made paths with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli.metrics import (
    METRIC_NAMES,
    MetricThresholds,
    measure_path,
    path_length,
    total_turning_angle_deg,
    turning_points,
)

T = MetricThresholds()


def arc(radius: float, start_deg: float, end_deg: float, n: int, centre=(0.0, 0.0)) -> np.ndarray:
    a = np.radians(np.linspace(start_deg, end_deg, n))
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])


def test_straight_line():
    pts = np.column_stack([np.linspace(0, 10, 101), np.linspace(0, 5, 101)])
    m = measure_path(pts, len(pts), T)
    assert m.turning_points == 0
    assert m.nonsmooth_turning_points == 0
    assert m.total_turning_angle_deg == pytest.approx(0.0, abs=1e-9)
    assert m.path_length_m == pytest.approx(np.hypot(10, 5))
    assert m.path_points == 101


def test_one_square_corner():
    pts = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]])
    m = measure_path(pts, 3, T)
    assert m.turning_points == 1
    assert m.nonsmooth_turning_points == 1
    assert m.total_turning_angle_deg == pytest.approx(90.0)
    assert m.path_length_m == pytest.approx(10.0)
    (tp,) = turning_points(pts, T)
    assert tp["angle_deg"] == pytest.approx(90.0) and not tp["smooth"] and np.isinf(tp["max_curvature"])


def test_staircase_counts_every_corner():
    pts = np.array([[0, 0], [1, 0], [1, 1], [2, 1], [2, 2]], dtype=float)
    m = measure_path(pts, len(pts), T)
    assert m.turning_points == 3 and m.nonsmooth_turning_points == 3
    assert m.total_turning_angle_deg == pytest.approx(270.0)


def test_wide_circular_arc_is_one_smooth_turning_point():
    pts = arc(5.0, -90.0, 0.0, 500)  # radius 5 m, 90 degrees, densely sampled
    m = measure_path(pts, len(pts), T)
    assert m.turning_points == 1
    assert m.nonsmooth_turning_points == 0
    assert m.total_turning_angle_deg == pytest.approx(90.0, abs=0.5)
    assert m.path_length_m == pytest.approx(5.0 * np.pi / 2, rel=1e-4)
    (tp,) = turning_points(pts, T)
    assert tp["max_curvature"] == pytest.approx(1 / 5.0, rel=0.01)


def test_arc_between_straight_legs():
    legs = np.vstack([np.column_stack([np.linspace(-5, 0, 50, endpoint=False), np.full(50, -5.0)]),
                      arc(5.0, -90.0, 0.0, 300),
                      np.column_stack([np.full(50, 5.0), np.linspace(0, 5, 51)[1:]])])
    m = measure_path(legs, len(legs), T)
    assert m.turning_points == 1 and m.nonsmooth_turning_points == 0
    assert m.total_turning_angle_deg == pytest.approx(90.0, abs=0.5)


def test_tight_arc_is_nonsmooth():
    pts = arc(0.2, -90.0, 0.0, 200)  # radius 0.2 m < 0.5 m minimum turning radius
    m = measure_path(pts, len(pts), T)
    assert m.turning_points == 1
    assert m.nonsmooth_turning_points == 1
    assert m.total_turning_angle_deg == pytest.approx(90.0, abs=0.5)


def test_s_curve_has_two_turning_points():
    left = arc(5.0, -90.0, 0.0, 300)  # centre (0, 0): ends at (5, 0) heading +y, turning left
    right = arc(5.0, 180.0, 90.0, 300, centre=(10.0, 0.0))[1:]  # from (5, 0) turning right
    pts = np.vstack([left, right])
    m = measure_path(pts, len(pts), T)
    assert m.turning_points == 2
    assert m.nonsmooth_turning_points == 0
    assert m.total_turning_angle_deg == pytest.approx(180.0, abs=1.0)
    tps = turning_points(pts, T)
    assert [round(t["angle_deg"]) for t in tps] == [90, 90]


def test_small_wiggle_below_threshold_is_not_a_turning_point():
    pts = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, np.tan(np.radians(10)) * 5]])
    m = measure_path(pts, 3, T)
    assert m.turning_points == 0
    assert m.total_turning_angle_deg == pytest.approx(10.0)


def test_path_length_of_known_polyline():
    pts = np.array([[0, 0], [3, 4], [3, 10], [0, 14]], dtype=float)
    assert path_length(pts) == pytest.approx(5 + 6 + 5)
    assert path_length(pts[:1]) == 0.0
    assert measure_path(pts, 4, T).path_length_m == pytest.approx(16.0)


def test_repeated_points_are_merged():
    straight = np.array([[0, 0], [1, 0], [1, 0], [1, 0], [2, 0]], dtype=float)
    m = measure_path(straight, 5, T)
    assert m.turning_points == 0 and m.total_turning_angle_deg == 0.0
    assert m.path_length_m == pytest.approx(2.0)
    corner = np.array([[0, 0], [1, 0], [1, 0], [1, 1e-4], [1, 1]], dtype=float)
    m = measure_path(corner, 5, T)
    assert m.turning_points == 1 and m.nonsmooth_turning_points == 1
    assert m.total_turning_angle_deg == pytest.approx(90.0)
    assert np.isfinite(m.total_turning_angle_deg)


def test_u_turn_wraps_to_180():
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]])
    assert total_turning_angle_deg(pts, T) == pytest.approx(180.0)
    assert measure_path(pts, 3, T).turning_points == 1


def test_thresholds_change_the_counts():
    pts = arc(1.0, -90.0, 0.0, 300)  # radius 1 m
    assert measure_path(pts, 1, T).nonsmooth_turning_points == 0
    strict = MetricThresholds(min_turning_radius_m=2.0)
    assert measure_path(pts, 1, strict).nonsmooth_turning_points == 1
    high = MetricThresholds(min_turn_angle_deg=120.0)
    assert measure_path(pts, 1, high).turning_points == 0


def test_metric_names():
    m = measure_path(np.array([[0.0, 0.0], [1.0, 0.0]]), 2, T)
    assert tuple(m.as_dict()) == METRIC_NAMES == ("path_points", "turning_points", "nonsmooth_turning_points",
                                                  "total_turning_angle_deg", "path_length_m")


# --------------------------------------------------------------------------- the vectorised runs

def _turning_points_loop(points, thresholds):
    """The former per-vertex loop of turning_points, kept as the reference of the vectorised one."""
    from soadwa_cli.metrics import vertex_turns
    turn, curvature = vertex_turns(points, thresholds)
    bending = np.isinf(curvature) | (curvature >= 1.0 / thresholds.straight_radius_m)
    runs: list[list[int]] = []
    for i in np.nonzero(bending & (turn != 0))[0]:
        corner = np.isinf(curvature[i])
        prev = runs[-1] if runs else None
        if (prev is not None and not corner and prev[-1] == i - 1 and not np.isinf(curvature[prev[-1]])
                and np.sign(turn[prev[-1]]) == np.sign(turn[i])):
            prev.append(i)
        else:
            runs.append([i])
    out = []
    for run in runs:
        total = float(np.degrees(np.abs(turn[run].sum())))
        if total >= thresholds.min_turn_angle_deg:
            kmax = float(curvature[run].max())
            out.append({"vertex": int(run[0]), "angle_deg": total, "max_curvature": kmax,
                        "smooth": kmax <= 1.0 / thresholds.min_turning_radius_m})
    return out


def _random_polyline(rng) -> np.ndarray:
    """Pieces of straight legs, corners, smooth arcs of either sign (some tight), zigzags and
    repeated points, so runs of same-sign bends are broken by corners and by sign changes."""
    pts = [np.zeros(2)]
    heading = rng.uniform(-np.pi, np.pi)
    for _ in range(rng.integers(1, 9)):
        kind = rng.integers(0, 5)
        if kind == 0:  # straight leg
            n, step = rng.integers(1, 40), rng.uniform(0.01, 0.3)
            turns = np.zeros(n)
        elif kind == 1:  # a corner
            n, step = 1, rng.uniform(0.2, 2.0)
            turns = np.array([rng.choice([-1, 1]) * rng.uniform(np.radians(16), np.pi)])
        elif kind == 2:  # a smooth arc, radius 0.1 .. 30 m
            n, step = rng.integers(3, 400), rng.uniform(0.005, 0.1)
            turns = np.full(n, rng.choice([-1, 1]) * step / rng.uniform(0.1, 30.0))
        elif kind == 3:  # a noisy zigzag: small bends changing sign
            n, step = rng.integers(2, 60), rng.uniform(0.01, 0.2)
            turns = rng.normal(0, np.radians(rng.uniform(0.5, 20)), n)
        else:  # repeated points
            pts += [pts[-1].copy() for _ in range(rng.integers(1, 4))]
            continue
        for t in turns:
            heading += t
            pts.append(pts[-1] + step * np.array([np.cos(heading), np.sin(heading)]))
    return np.array(pts)


def test_vectorised_turning_points_equal_the_loop():
    rng = np.random.default_rng(13)
    thresholds = [T, MetricThresholds(min_turn_angle_deg=5.0, corner_angle_deg=30.0, straight_radius_m=5.0),
                  MetricThresholds(min_turn_angle_deg=0.0, min_turning_radius_m=2.0)]
    cases = [np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),  # straight
             np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),  # one corner
             np.array([[0.0, 0.0]]), np.zeros((0, 2)),  # too short
             np.vstack([arc(5.0, -90.0, 0.0, 300), [[6.0, 1.0], [6.0, 3.0]]]),  # a bend then a corner
             np.vstack([arc(5.0, -90.0, 0.0, 50), arc(5.0, 180.0, 90.0, 50, centre=(10.0, 0.0))[1:]])]
    cases += [_random_polyline(rng) for _ in range(300)]
    n_multi = 0
    for pts in cases:
        for th in thresholds:
            ref = _turning_points_loop(pts, th)
            assert turning_points(pts, th) == ref
            n_multi += len(ref) > 1
    assert n_multi > 100  # the random paths do exercise several runs per path


# --------------------------------------------------------------------------- discrete curvature by hand

# Three bends below the 15 degree corner angle, between legs of unequal length: the heading of
# each leg (degrees) and its length (m).
BENDS_HEADINGS_DEG = (0.0, 10.0, 22.0, 14.0)
BENDS_LENGTHS_M = (1.0, 3.0, 0.5, 2.0)
# turn / mean of the two legs at each interior vertex: 10 deg over (1 + 3) / 2, 12 deg over
# (3 + 0.5) / 2, -8 deg over (0.5 + 2) / 2
BENDS_TURNS = (np.pi / 18, np.pi / 15, -2 * np.pi / 45)
BENDS_CURVATURES = ((np.pi / 18) / 2.0, (np.pi / 15) / 1.75, (2 * np.pi / 45) / 1.25)


def polyline(headings_deg, lengths) -> np.ndarray:
    """The points of a polyline from (0, 0) whose legs have these headings and lengths."""
    h = np.radians(np.asarray(headings_deg, float))
    steps = np.asarray(lengths, float)[:, None] * np.column_stack([np.cos(h), np.sin(h)])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def test_vertex_turns_curvature_is_the_turn_over_the_mean_of_the_two_legs():
    """Discrete curvature at a vertex = |turn| / ((l1 + l2) / 2), the legs l1, l2 either side of it:
    on legs of 1, 3, 0.5 and 2 m turning by 10, 12 and -8 degrees, kappa = pi/36, 4 pi/105 and
    8 pi/225 per m (not the turn over the legs' sum, nor over either leg), and the signed turns."""
    from soadwa_cli.metrics import vertex_turns

    turn, curvature = vertex_turns(polyline(BENDS_HEADINGS_DEG, BENDS_LENGTHS_M), T)
    assert turn == pytest.approx(BENDS_TURNS, rel=1e-12)
    assert curvature == pytest.approx(BENDS_CURVATURES, rel=1e-12)
    assert BENDS_CURVATURES == pytest.approx((np.pi / 36, 4 * np.pi / 105, 8 * np.pi / 225), rel=1e-15)


# ----------------------------------------------------------------------------- episode metrics

from soadwa_cli.metrics import (  # noqa: E402
    EPISODE_METRIC_NAMES,
    episode_metrics,
    jerk_rms,
    min_time_to_collision,
    nearest_pedestrian_gaps,
    path_irregularity,
    proxemic_times,
    safety_time_share,
)


def _ttc(robot_xy_theta, v, ped_xy, ped_vel, r=0.3, rp=0.2):
    poses = np.array([robot_xy_theta], float)
    return min_time_to_collision(poses, np.array([v]), r, np.array([[ped_xy]], float), np.array([[ped_vel]], float),
                                 np.array([rp]))


def test_nearest_gap_and_proxemic_zones_by_hand():
    """A robot (r 0.3) at the origin; the near pedestrian (r 0.2) at gaps -0.1, 0.2, 0.5, 1.0, 2.0,
    4.0, 0.3 over poses of unequal durations 0.5, 1, 0.5, 1, 0.5, 0.5, (0: the end); a far one at
    10 m never counts. Intimate: poses 0, 1 (1.5 s; the last pose lasts no time), personal: 2, 3
    (1.5 s), social: 4 (0.5 s); 4.0 m is public."""
    gaps = np.array([-0.1, 0.2, 0.5, 1.0, 2.0, 4.0, 0.3])
    times = np.array([0.0, 0.5, 1.5, 2.0, 3.0, 3.5, 4.0])
    n = len(gaps)
    near = np.column_stack([gaps + 0.5, np.zeros(n)])
    far = np.tile([0.0, 10.0], (n, 1))
    crowd = np.stack([near, far], axis=1)
    got = nearest_pedestrian_gaps(np.zeros((n, 2)), 0.3, crowd, np.array([0.2, 0.2]))
    np.testing.assert_allclose(got, gaps, atol=1e-12)
    z = proxemic_times(got, times)
    assert z == pytest.approx({"intimate_time_s": 1.5, "personal_time_s": 1.5, "social_time_s": 0.5})
    # a zone's lower edge belongs to it: a gap of exactly 0.45 is personal, 1.2 social
    z = proxemic_times(np.array([0.45, 1.2, 3.6, 9.0]), np.arange(4.0))
    assert z == pytest.approx({"intimate_time_s": 0.0, "personal_time_s": 1.0, "social_time_s": 1.0})
    # no pedestrians: every one undefined
    none = nearest_pedestrian_gaps(np.zeros((3, 2)), 0.3, np.empty((3, 0, 2)), np.empty(0))
    assert np.isinf(none).all() and all(np.isnan(v) for v in proxemic_times(none, np.arange(3.0)).values())


def test_time_to_collision_by_hand():
    # head-on at 1 + 1 m/s from 10 m, R = 0.5: (10 - 0.5) / 2
    assert _ttc((0, 0, 0), 1.0, (10, 0), (-1, 0)) == pytest.approx(4.75)
    # the robot's velocity is its commanded speed along its heading: heading pi, the same pedestrian
    # walking away from a robot driving away: no contact; stopped robot, pedestrian walks into it
    assert np.isnan(_ttc((0, 0, np.pi), 1.0, (10, 0), (1, 0)))
    assert _ttc((0, 0, 1.0), 0.0, (3, 0), (-1, 0)) == pytest.approx(2.5)
    # crossing paths: the centres would meet at t = 5; contact when sqrt(2) |5 - t| = 0.5
    assert _ttc((0, 0, 0), 1.0, (5, -5), (0, 1)) == pytest.approx(5 - 0.5 / np.sqrt(2))
    # a pass 2 m to the side never touches; parallel at equal velocity never closes
    assert np.isnan(_ttc((0, 0, 0), 1.0, (0, 2), (1, 0)))
    assert np.isnan(_ttc((0, 0, 0), 1.0, (5, 2), (-1, 0)))
    assert _ttc((0, 0, 0), 0.0, (0.4, 0), (0, 0)) == 0.0  # touching: 0
    # the minimum over poses and pedestrians
    poses = np.array([[0, 0, 0], [1, 0, 0]], float)
    crowd = np.array([[[10, 0], [0, 5]], [[9, 0], [0, 5]]], float)
    vel = np.array([[[-1, 0], [0, 0]], [[-1, 0], [0, 0]]], float)
    t = min_time_to_collision(poses, np.array([1.0, 1.0]), 0.3, crowd, vel, np.array([0.2, 0.2]))
    assert t == pytest.approx((8 - 0.5) / 2)
    assert np.isnan(min_time_to_collision(poses, np.ones(2), 0.3, np.empty((2, 0, 2)), np.empty((2, 0, 2)),
                                          np.empty(0)))


def test_jerk_rms_by_hand():
    dt = 0.1
    times = np.arange(6) * dt
    # speeds 0, 0, 0.1, 0, 0 over five steps: second differences 10, -20, 10 m/s^3
    speeds = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 99.0])  # the last row (no step) is not used
    assert jerk_rms(speeds, times) == pytest.approx(np.sqrt((100 + 400 + 100) / 3))
    assert jerk_rms(np.full(6, 0.7), times) == 0.0  # constant speed
    assert jerk_rms(np.linspace(0, 1, 6), times) == pytest.approx(0.0, abs=1e-9)  # constant acceleration
    # speed c m^2 at each step's midpoint m, unequal steps: d2v/dt2 = 2c exactly
    t = np.array([0.0, 0.1, 0.3, 0.4, 0.7, 0.8])
    mid = (t[:-1] + t[1:]) / 2
    assert jerk_rms(np.append(1.5 * mid ** 2, 0.0), t) == pytest.approx(3.0)
    assert np.isnan(jerk_rms(np.ones(3), np.arange(3.0)))  # two steps: no jerk


def test_path_irregularity_by_hand():
    # heading east, the goal due north, then facing it: (pi/2 + 0) / 2
    poses = np.array([[0, 0, 0], [0, 0, np.pi / 2]], float)
    assert path_irregularity(poses, (0, 10), reached=False) == pytest.approx(np.pi / 4)
    # reached: the goal is the last point (SocNavBench), which itself has no direction and is left out
    poses = np.array([[0, 0, 0], [1, 0, np.pi / 2], [1, 1, np.pi / 2]], float)
    assert path_irregularity(poses, (5, 5), reached=True) == pytest.approx(np.pi / 8)
    # the angle wraps (heading 350 deg, goal at 10 deg: 20 deg) and moving the map changes nothing
    poses = np.array([[0, 0, np.radians(350)]], float)
    assert path_irregularity(poses, (np.cos(0.1745329), np.sin(0.1745329)), False) == pytest.approx(np.radians(20))
    shifted = poses + [100.0, -50.0, 0.0]
    assert path_irregularity(shifted, (100 + np.cos(0.1745329), -50 + np.sin(0.1745329)), False) == \
        pytest.approx(np.radians(20))
    straight = np.column_stack([np.linspace(0, 5, 6), np.zeros(6), np.zeros(6)])
    assert path_irregularity(straight, (5, 0), True) == 0.0


def test_safety_time_share_by_hand():
    clearance = np.array([0.1, 0.6, 0.4, 1.0, 0.2])
    times = np.arange(5.0)  # four seconds; the last pose lasts none
    assert safety_time_share(clearance, times, 0.5) == pytest.approx(0.5)
    assert safety_time_share(clearance, times, 0.05) == 0.0
    assert safety_time_share(clearance, times, 2.0) == 1.0
    assert np.isnan(safety_time_share(clearance[:1], times[:1], 0.5))


def test_episode_metrics_of_a_real_episode():
    """A robot driven at a fixed 1 m/s from (2, 10) at a pedestrian standing at (8.02, 10) (both
    radii 0.3): the gap is 5.42 - t, contact in the step that ends at 5.5 s. Intimate (gap < 0.45):
    poses 5.0 .. 5.4 (0.5 s); personal: 4.3 .. 4.9 (0.7 s); social (gap < 3.6): 1.9 .. 4.2 (2.4 s);
    the last pose overlaps by 0.08 m (time to collision 0); constant speed (no jerk), heading at
    the goal (no irregularity); the clearance is under 0.5 m in poses 5.0 .. 5.4 of 5.5 s."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_episode_kernel import FixedCommand

    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.local_planning.guidance import GoalGuidance
    from soadwa_cli.robot import RobotState
    from soadwa_cli.sim.episode import run_episode
    from soadwa_cli.sim.episode_record import SimulationConfig
    from soadwa_cli.sim.world import Pedestrian, World

    grid = GridMap(np.zeros((21, 21), bool))
    world = World(grid, np.zeros_like(grid.occupancy), (Pedestrian((8.02, 10.0), (8.02, 12.0), 0.0, radius=0.3),))
    goal = np.array([15.0, 10.0])
    planner = FixedCommand(1.0)
    ep = run_episode(world, RobotState(2.0, 10.0, 0.0), goal, GoalGuidance(np.array([2.0, 10.0]), goal), planner,
                     SimulationConfig(), None, None)
    assert ep.outcome.value == "collision" and ep.times[-1] == pytest.approx(5.5)
    m = episode_metrics(ep.poses, ep.velocities, ep.times, ep.clearance, planner.robot.radius_m, ep.crowd_positions,
                        ep.crowd_velocities, world.crowd.radius, goal, False, T)
    assert set(m) == set(EPISODE_METRIC_NAMES)
    assert m["min_pedestrian_distance_m"] == pytest.approx(-0.08, abs=1e-6)
    assert m["intimate_time_s"] == pytest.approx(0.5)
    assert m["personal_time_s"] == pytest.approx(0.7)
    assert m["social_time_s"] == pytest.approx(2.4)
    assert m["min_time_to_collision_s"] == 0.0
    assert m["jerk_rms"] == 0.0 and m["path_irregularity"] == pytest.approx(0.0, abs=1e-12)
    assert m["safety_time_share"] == pytest.approx(0.5 / 5.5)
    # the same without the pedestrian's arrays: the pedestrian metrics are undefined, the rest are not
    empty = np.empty((len(ep.poses), 0, 2))
    m = episode_metrics(ep.poses, ep.velocities, ep.times, ep.clearance, 0.3, empty, empty, np.empty(0), goal,
                        False, T)
    assert all(np.isnan(m[k]) for k in EPISODE_METRIC_NAMES[:5]) and m["jerk_rms"] == 0.0


def test_safety_distance_is_a_validated_config_key():
    from soadwa_cli.errors import InputError
    from soadwa_cli.experiments.config import load_config

    cfg = load_config("table5_soa_dwa", overrides=["metrics.safety_distance_m=0.8"])
    assert cfg.metrics.safety_distance_m == 0.8 and MetricThresholds().safety_distance_m == 0.5
    with pytest.raises(InputError, match="metrics.safety_distance_m"):
        load_config("table5_soa_dwa", overrides=["metrics.safety_distance_m=-1"])


@pytest.mark.kernel_contract
@pytest.mark.skipif(not __import__("soadwa_cli.accel", fromlist=["x"]).numba_available(),
                    reason="numba missing or SOADWA_REFERENCE set")
def test_the_metrics_kernels_give_the_references_floats(monkeypatch):
    """metrics_kernel's min_time_to_collision and _dedupe's mask: the numpy reference's very
    floats, on random episodes in open crowds, dense ones (contact) and with a robot that stops and
    turns on the spot (runs of short steps); both paths are taken."""
    from soadwa_cli import accel, metrics

    rng = np.random.default_rng(11)
    cases = []
    for k in range(60):
        n, p = int(rng.integers(10, 300)), int(rng.integers(1, 17))
        xy = np.cumsum(rng.normal(0, 0.05, (n, 2)) * (rng.random((n, 1)) < 0.7), axis=0)  # standing still now and then
        theta = np.cumsum(rng.normal(0, 0.2, n))
        poses = np.column_stack([xy, theta])
        speeds = np.abs(rng.normal(0.4, 0.3, n))
        spread = 0.5 if k % 3 == 0 else 6.0
        crowd = xy[:, None, :] + rng.uniform(-spread, spread, (n, p, 2))
        vel = rng.normal(0, 0.7, (n, p, 2))
        cases.append((poses, speeds, crowd, vel, rng.uniform(0.2, 0.4, p)))
    got = [(metrics.min_time_to_collision(*c[:2], 0.3, *c[2:]), metrics._dedupe(c[0][:, :2], 0.02)) for c in cases]
    monkeypatch.setattr(metrics, "numba_available", lambda: False)
    ref = [(metrics.min_time_to_collision(*c[:2], 0.3, *c[2:]), metrics._dedupe(c[0][:, :2], 0.02)) for c in cases]
    for (t, pts), (t_ref, pts_ref) in zip(got, ref):
        assert (t == t_ref or (np.isnan(t) and np.isnan(t_ref))) and np.array_equal(pts, pts_ref)
    times = [t for t, _ in ref]
    assert 0.0 in times and any(np.isfinite(t) and t > 0 for t in times)
    assert any(len(pts) < len(c[0]) for (_, pts), c in zip(ref, cases))
    assert accel.numba_available()
