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
