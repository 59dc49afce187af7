"""Tests for soadwa_cli.grids.geometry: exact point/segment clearance against a brute-force check."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from soadwa_cli.grids.geometry import (
    point_clearance,
    polyline_clearance,
    segment_clearance,
    segment_is_free,
    segments_clearance,
    short_segment_clearance,
)
from soadwa_cli.grids.grid import GridMap

SAMPLES = 3000


def brute_point_clearance(grid: GridMap, points: np.ndarray) -> np.ndarray:
    """Exact distance of each point to every occupied square and the border (0 outside the map)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    xmin, xmax, ymin, ymax = grid.bounds
    border = np.maximum(np.minimum.reduce([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin,
                                           ymax - pts[:, 1]]), 0.0)
    ys, xs = np.nonzero(grid.occupancy)
    if len(xs) == 0:
        return border
    centres = np.column_stack([xs * grid.resolution + grid.origin[0], ys * grid.resolution + grid.origin[1]])
    half = grid.resolution / 2
    out = border.copy()
    for cx, cy in centres:
        dx = np.maximum(np.abs(pts[:, 0] - cx) - half, 0.0)
        dy = np.maximum(np.abs(pts[:, 1] - cy) - half, 0.0)
        out = np.minimum(out, np.hypot(dx, dy))
    return out


def brute_segment_clearance(grid: GridMap, p, q, samples: int = SAMPLES) -> tuple[float, float]:
    """(min clearance over dense samples of p-q, sample spacing)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    pts = p + t * (q - p)
    return float(brute_point_clearance(grid, pts).min()), float(np.hypot(*(q - p)) / (samples - 1))


@st.composite
def grid_and_segment(draw):
    w = draw(st.integers(2, 7))
    h = draw(st.integers(2, 7))
    bits = draw(st.lists(st.booleans(), min_size=w * h, max_size=w * h))
    res = draw(st.sampled_from([1.0, 0.5, 2.0]))
    ox = draw(st.floats(-3, 3, allow_nan=False))
    oy = draw(st.floats(-3, 3, allow_nan=False))
    grid = GridMap(np.array(bits, bool).reshape(h, w), resolution=res, origin=(ox, oy))
    xmin, xmax, ymin, ymax = grid.bounds
    frac = st.floats(0.0, 1.0, allow_nan=False)
    p = np.array([xmin + draw(frac) * (xmax - xmin), ymin + draw(frac) * (ymax - ymin)])
    if draw(st.booleans()):
        q = np.array([xmin + draw(frac) * (xmax - xmin), ymin + draw(frac) * (ymax - ymin)])
    else:  # short segments, axis-parallel ones included
        q = p + np.array([draw(st.sampled_from([0.0, 0.01, -0.3])), draw(st.sampled_from([0.0, 0.2, -0.05]))])
    return grid, p, q


@settings(max_examples=50, deadline=None)
@given(grid_and_segment(), st.sampled_from([3.0, 0.7]))
def test_segment_clearance_matches_brute_force(case, reach):
    grid, p, q = case
    exact = segment_clearance(grid, p, q, reach=reach)
    sampled, spacing = brute_segment_clearance(grid, p, q)
    sampled = min(sampled, reach)
    # sampling can only miss the minimum, by at most half a spacing (clearance is 1-Lipschitz)
    assert exact <= sampled + 1e-9
    assert exact >= sampled - spacing / 2 - 1e-9


@settings(max_examples=50, deadline=None)
@given(grid_and_segment())
def test_point_clearance_matches_brute_force(case):
    grid, p, q = case
    pts = np.vstack([p, q, (p + q) / 2])
    np.testing.assert_allclose(point_clearance(grid, pts, reach=50.0), brute_point_clearance(grid, pts),
                               atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(grid_and_segment())
def test_vectorised_segments_and_polyline_agree(case):
    grid, p, q = case
    mid = (p + q) / 2 + np.array([0.1, -0.2])
    starts = np.vstack([p, mid])
    ends = np.vstack([mid, q])
    many = segments_clearance(grid, starts, ends)
    one = [segment_clearance(grid, starts[i], ends[i]) for i in range(2)]
    np.testing.assert_allclose(many, one)
    assert polyline_clearance(grid, np.vstack([p, mid, q])) == pytest.approx(min(one))


def test_random_small_grids_seeded():
    """A seeded sweep in addition to hypothesis: many random segments on random grids."""
    rng = np.random.default_rng(2024)
    for _ in range(150):
        w, h = rng.integers(2, 8, size=2)
        grid = GridMap(rng.random((h, w)) < 0.3, resolution=float(rng.choice([1.0, 0.5])),
                       origin=tuple(rng.uniform(-1, 1, 2)))
        xmin, xmax, ymin, ymax = grid.bounds
        p, q = rng.uniform([xmin, ymin], [xmax, ymax], size=(2, 2))
        exact = segment_clearance(grid, p, q)
        sampled, spacing = brute_segment_clearance(grid, p, q, samples=2000)
        sampled = min(sampled, 3.0)
        assert sampled - spacing / 2 - 1e-9 <= exact <= sampled + 1e-9


def test_segment_through_obstacle_has_zero_clearance():
    occ = np.zeros((5, 5), bool)
    occ[2, 2] = True
    grid = GridMap(occ)
    assert segment_clearance(grid, (0, 2), (4, 2)) == 0.0  # straight through the centre
    assert segment_clearance(grid, (0, 0), (4, 4)) == 0.0  # diagonal through the centre
    assert segment_clearance(grid, (1.6, 0.0), (1.6, 4.0)) == 0.0  # clips the square's edge
    assert not segment_is_free(grid, (0, 2), (4, 2), 0.1)
    # grazing past: the square spans [1.5, 2.5]; a line at x = 1.2 stays 0.3 away
    assert segment_clearance(grid, (1.2, 0.0), (1.2, 4.0)) == pytest.approx(0.3)
    assert segment_is_free(grid, (1.2, 0.0), (1.2, 4.0), 0.3)
    assert not segment_is_free(grid, (1.2, 0.0), (1.2, 4.0), 0.31)


def test_corner_distance_and_border():
    occ = np.zeros((5, 5), bool)
    occ[2, 2] = True
    grid = GridMap(occ)
    # passing the square's corner (1.5, 1.5) diagonally: closest approach along x + y = 2.5
    d = segment_clearance(grid, (0.0, 2.5), (2.5, 0.0))
    assert d == pytest.approx(np.hypot(0.25, 0.25))
    # the border is a wall: the map spans [-0.5, 4.5]
    assert point_clearance(grid, np.array([[0.0, 0.0]]))[0] == pytest.approx(0.5)
    assert point_clearance(grid, np.array([[-1.0, 0.0]]))[0] == 0.0
    assert segment_clearance(grid, (0.0, 0.0), (0.0, -2.0)) == 0.0  # leaves the map
    # empty map: only the border counts
    empty = GridMap(np.zeros((9, 9), bool))
    assert segment_clearance(empty, (4.0, 1.0), (4.0, 7.0), reach=10.0) == pytest.approx(1.5)


def test_reach_caps_the_distance():
    empty = GridMap(np.zeros((20, 20), bool))
    assert segment_clearance(empty, (9.0, 9.0), (10.0, 10.0), reach=3.0) == 3.0
    assert point_clearance(empty, np.array([[9.5, 9.5]]), reach=2.0)[0] == 2.0


# ----------------------------------------------------------------------------- local = brute force, float for float

def _random_grid(rng) -> GridMap:
    w, h = rng.integers(1, 16, size=2)
    res = float(rng.choice([1.0, 0.5, 0.05, 2.0]))
    return GridMap(rng.random((h, w)) < rng.uniform(0, 0.6), resolution=res, origin=tuple(rng.uniform(-2, 2, 2)))


def test_local_clearance_equals_brute_force_exactly():
    """point_clearance / segments_clearance look only at nearby cells; the minimum over them must
    be the very float the brute force over every occupied square gives (same kernels), for points
    inside and outside the map, long and short and axis-parallel segments and several reaches."""
    import planning_reference as ref

    rng = np.random.default_rng(0)
    for _ in range(600):
        grid = _random_grid(rng)
        xmin, xmax, ymin, ymax = grid.bounds
        res = grid.resolution
        p = rng.uniform([xmin - res, ymin - res], [xmax + res, ymax + res], size=(12, 2))
        kind = rng.integers(0, 3)
        if kind == 0:
            q = rng.uniform([xmin - res, ymin - res], [xmax + res, ymax + res], size=(12, 2))
        elif kind == 1:
            q = p + rng.normal(0, 0.3 * res, size=(12, 2))
        else:
            q = p.copy()
            q[:, 0] += rng.uniform(-3, 3, 12) * res
        reach = float(rng.choice([0.3, 1.35, 3.0, 50.0])) * res
        assert np.array_equal(segments_clearance(grid, p, q, reach), ref.segments_clearance(grid, p, q, reach))
        assert np.array_equal(point_clearance(grid, p, reach), ref.point_clearance(grid, p, reach))


def test_segment_clearance_is_symmetric():
    rng = np.random.default_rng(1)
    for _ in range(200):
        grid = _random_grid(rng)
        xmin, xmax, ymin, ymax = grid.bounds
        p, q = rng.uniform([xmin, ymin], [xmax, ymax], size=(2, 8, 2))
        assert np.array_equal(segments_clearance(grid, p, q), segments_clearance(grid, q, p))


def test_point_clearance_runs_of_points_in_one_cell():
    """Consecutive points in the same cell share one look-up (a sampled curve): same answers."""
    import planning_reference as ref

    grid = GridMap(np.random.default_rng(2).random((20, 20)) < 0.25)
    t = np.linspace(0, 1, 2000)[:, None]
    curve = np.array([1.0, 2.0]) + t * np.array([15.0, 9.0]) + 0.3 * np.sin(t * 20)
    assert np.array_equal(point_clearance(grid, curve, 1.3), ref.point_clearance(grid, curve, 1.3))


def test_short_segment_clearance_equals_the_general_function_bit_for_bit():
    """The closed loop's one-segment check: the same float as segments_clearance, on many grids,
    resolutions, origins, reaches and segments (in and out of the map, through obstacles)."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        w, h = int(rng.integers(3, 25)), int(rng.integers(3, 25))
        res = float(rng.choice([1.0, 0.5, 0.1, 0.05, 0.15]))
        origin = tuple(rng.uniform(-2, 2, 2))
        grid = GridMap(rng.random((h, w)) < rng.uniform(0.05, 0.4), resolution=res, origin=origin)
        for _ in range(10):
            p = np.array(origin) + rng.uniform(-0.5, [w * res + 0.5, h * res + 0.5])
            q = p + rng.normal(0, res * rng.choice([0.1, 1.0, 3.0]), 2)
            reach = float(rng.uniform(0.01, 3.0) * max(res, 0.3))
            expected = float(segments_clearance(grid, p[None], q[None], reach=reach)[0])
            assert short_segment_clearance(grid, p, q, reach) == expected, (p, q, reach)
            assert short_segment_clearance(grid, q, p, reach) == expected


@pytest.mark.kernel_contract
def test_polyline_clearance_compiled_equals_the_reference(monkeypatch):
    """The kernels' polyline clearance is the reference's float (random polylines on a random map)."""
    from soadwa_cli import accel

    rng = np.random.default_rng(5)
    occ = rng.random((25, 30)) < 0.15
    grid = GridMap(occ, 0.2, (1.0, -2.0))
    xmin, xmax, ymin, ymax = grid.bounds
    for n in (1, 2, 7):
        pts = rng.uniform([xmin, ymin], [xmax, ymax], size=(n, 2))
        for reach in (0.3, 3.0):
            fast = polyline_clearance(grid, pts, reach)
            monkeypatch.setenv(accel.REFERENCE_ENV, "1")
            assert polyline_clearance(grid, pts, reach) == fast
            monkeypatch.delenv(accel.REFERENCE_ENV)


def test_plan_reports_the_exact_clearance_of_its_path():
    from soadwa_cli import api

    out = api.plan_once("scenario1", (0, 0), (29, 29))
    m = out["metrics"]
    assert m["path_clearance_m"] >= out["settings"]["robot_radius_m"]
    assert m["min_gap_m"] == pytest.approx(m["path_clearance_m"] - out["settings"]["robot_radius_m"])
    grid_path = np.asarray(out["path"])
    from soadwa_cli.grids.formats import load_map
    from soadwa_cli.experiments.resources import resolve_path

    grid = load_map(resolve_path("scenario1", "maps", (".txt",)))
    assert m["path_clearance_m"] == pytest.approx(polyline_clearance(grid, grid_path), abs=1e-6)
