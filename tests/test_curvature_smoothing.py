"""Tests for the curvature-aware smoother (smoothing: curvature)."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli.global_planning import plan_global
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.global_planning.bspline import SmoothingStatus, evaluate, smooth_path
from soadwa_cli.global_planning.curvature_check import Verdict
from soadwa_cli.global_planning.curvature_costs import apply_costs, polyline_cost_limit
from soadwa_cli.global_planning.curvature_obstacles import nearest_obstacle
from soadwa_cli.global_planning.curvature_smoothing import smooth_curvature
from soadwa_cli.global_planning.pruning import prune_path
from soadwa_cli.grids.geometry import point_clearance, segments_clearance
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.random_maps import random_map
from soadwa_cli.metrics import MetricThresholds, measure_path, path_length, vertex_turns

RADIUS = 0.3
R_MIN = 0.5


def _keys(grid: GridMap, start, goal, pruning: str) -> np.ndarray:
    res = astar(grid, start, goal, 4, blocked=grid.inflated(RADIUS), prefer_straight=True)
    assert res.found
    return prune_path(grid, grid.cells_to_world(np.array(res.cells)), RADIUS + 0.05, pruning)


def _exact_clearance(grid: GridMap, curve: np.ndarray) -> float:
    return float(segments_clearance(grid, curve[:-1], curve[1:], reach=RADIUS + 1.0).min())


def test_guarantee_on_seeded_random_maps():
    """On random maps that are not Table 1's: (almost) always a curve; every curve returned as
    smoothed keeps the exact clearance, has no vertex tighter than r_min by the metric's discrete
    curvature (so no non-smooth turning point) and is no longer than the article's B-spline."""
    done = failed = 0
    for i in range(12):
        grid = random_map(30, 30, (180, 225)[i % 2], (0, 0), (29, 29), np.random.default_rng([4242, i]),
                          clearance=RADIUS)
        for pruning in ("shortest", "two_pass"):
            keys = _keys(grid, (0, 0), (29, 29), pruning)
            out = smooth_curvature(grid, keys, RADIUS, R_MIN)
            if out.status is not SmoothingStatus.SMOOTHED:
                failed += 1
                assert out.status is SmoothingStatus.CURVATURE_UNMET and out.reason
                continue
            done += 1
            assert np.array_equal(out.curve, evaluate(out.control_points, 0.01))  # the common sampler
            assert np.array_equal(out.curve[0], keys[0]) and np.array_equal(out.curve[-1], keys[-1])
            assert _exact_clearance(grid, out.curve) >= RADIUS
            _, kappa = vertex_turns(out.curve, MetricThresholds())
            assert kappa.max() <= 1 / R_MIN
            assert measure_path(out.curve, len(keys), MetricThresholds()).nonsmooth_turning_points == 0
            article = smooth_path(grid, keys, RADIUS)
            assert path_length(out.curve) <= path_length(article.curve)
    assert failed <= 1, failed
    assert done >= 23


def _zigzag_corridor() -> tuple[GridMap, tuple[int, int], tuple[int, int]]:
    """A one-cell corridor that turns 90 degrees every two cells: the robot's centre must stay in a
    0.4 m band, which allows arcs of about half a metre, far below r_min = 2 m."""
    occ = np.ones((9, 11), bool)
    path = [(1, 1), (2, 1), (3, 1), (3, 2), (3, 3), (4, 3), (5, 3), (5, 4), (5, 5), (6, 5), (7, 5), (7, 6), (7, 7),
            (8, 7), (9, 7)]
    for x, y in path:
        occ[y, x] = False
    return GridMap(occ), path[0], path[-1]


def test_status_when_the_turning_radius_cannot_be_met():
    grid, start, goal = _zigzag_corridor()
    keys = _keys(grid, start, goal, "shortest")
    out = smooth_curvature(grid, keys, RADIUS, 2.0)
    assert out.status is SmoothingStatus.CURVATURE_UNMET
    assert "curvature" in out.reason or "clearance" in out.reason
    plan = plan_global(grid, start, goal, "improved_astar", 4, RADIUS, smoothing="curvature", min_turning_radius=2.0,
                       pruning="shortest")
    assert plan.status == "curvature_unmet" and not plan.found
    # the same corridor with the article's robot limit is fine
    ok = smooth_curvature(grid, keys, RADIUS, 0.3)
    assert ok.status is SmoothingStatus.SMOOTHED
    assert _exact_clearance(grid, ok.curve) >= RADIUS


def test_deterministic():
    grid = random_map(30, 30, 225, (0, 0), (29, 29), np.random.default_rng([4242, 99]), clearance=RADIUS)
    keys = _keys(grid, (0, 0), (29, 29), "shortest")
    a = smooth_curvature(grid, keys, RADIUS, R_MIN)
    b = smooth_curvature(grid, keys.copy(), RADIUS, R_MIN)
    assert a.status is b.status
    assert np.array_equal(a.control_points, b.control_points) and np.array_equal(a.curve, b.curve)
    assert a.clearance == b.clearance


def test_plan_global_curvature_counts_key_points():
    grid = random_map(30, 30, 180, (0, 0), (29, 29), np.random.default_rng([4242, 7]), clearance=RADIUS)
    plan = plan_global(grid, (0, 0), (29, 29), "improved_astar", 4, RADIUS, smoothing="curvature", pruning="shortest")
    assert plan.found
    assert plan.output_points == len(plan.key_points)  # the article's path points: the curve's key points
    assert len(plan.control_points) > len(plan.key_points)
    assert plan.time_s > 0


def test_nearest_obstacle_matches_exact_clearance():
    rng = np.random.default_rng(3)
    for _ in range(50):
        grid = GridMap(rng.random((8, 9)) < 0.3, resolution=float(rng.choice([1.0, 0.5])))
        xmin, xmax, ymin, ymax = grid.bounds
        pts = rng.uniform([xmin - 0.2, ymin - 0.2], [xmax + 0.2, ymax + 0.2], size=(40, 2))
        dist, normal = nearest_obstacle(grid, pts, 0.8)
        np.testing.assert_allclose(dist, point_clearance(grid, pts, 0.8), atol=1e-12)
        np.testing.assert_allclose(np.hypot(*normal.T), 1.0)
        # moving a little along the normal increases the distance (where it is below the cap)
        free = (dist > 1e-3) & (dist < 0.7)
        ahead = point_clearance(grid, pts[free] + 1e-4 * normal[free], 0.8)
        assert (ahead > dist[free]).all()


def _wall_corner() -> tuple[GridMap, np.ndarray]:
    """A wall from the bottom edge to be passed over its top: key points (2, 2), (5, 11), (9, 11),
    (13, 2), whose curve cuts inside both top corners (cells (5, 9) and (9, 9), which the key
    polyline does not pass)."""
    occ = np.zeros((16, 16), bool)
    occ[0:11, 6:9] = True
    grid = GridMap(occ)
    return grid, _keys(grid, (2, 2), (13, 2), "shortest")


def _curve_costs(grid: GridMap, costs: np.ndarray, curve: np.ndarray) -> np.ndarray:
    cells = np.floor(curve + 0.5).astype(int)
    return costs[cells[:, 1], cells[:, 0]]


def test_costs_none_or_flat_change_nothing():
    """costs=None is today's smoother; a cost grid the curve cannot exceed (all zero, or high cost
    only where neither the key polyline nor the curve goes) gives the same floats."""
    grid, keys = _wall_corner()
    plain = smooth_curvature(grid, keys, RADIUS, R_MIN)
    assert plain.status is SmoothingStatus.SMOOTHED
    far = np.zeros((16, 16), np.uint8)
    far[12:16, 12:16] = 250  # the top right corner: no key segment, no curve sample
    for costs in (None, np.zeros((16, 16), np.uint8), far):
        out = smooth_curvature(grid, keys, RADIUS, R_MIN, costs=costs)
        assert out.status is plain.status and out.reason == plain.reason
        assert np.array_equal(out.control_points, plain.control_points) and np.array_equal(out.curve, plain.curve)
        assert out.clearance == plain.clearance


def test_curve_does_not_cut_into_higher_cost():
    """The limit is the highest cost of the cells the key polyline passes and their eight
    neighbours (here 40 to the wall's left; 200 one cell inside a corner raises it to 200); a curve
    sample above the limit fails the check with the rule as its reason, and the smoother never
    returns a curve that breaks it: with 200 on every cell farther than a cell from the polyline,
    the curve stays below."""
    grid, keys = _wall_corner()
    costs = np.zeros((16, 16), np.uint8)
    costs[:, 0:5] = 40
    assert polyline_cost_limit(grid, costs, keys) == 40
    costs[9, 5] = 200  # inside the corner, next to a cell the polyline passes
    assert polyline_cost_limit(grid, costs, keys) == 200
    plain = smooth_curvature(grid, keys, RADIUS, R_MIN)
    costs[:] = 40
    costs[9, 5] = costs[9, 9] = 200  # (cells of the curve)
    verdict = Verdict(True, "", plain.curve, plain.clearance, np.empty(0, np.int64))
    failed = apply_costs(verdict, grid, costs, 40)
    assert not failed.ok and failed.reason == "cost 200 on the curve > 40, the highest on the key points"
    assert len(failed.tight_samples) and (_curve_costs(grid, costs, plain.curve[failed.tight_samples]) == 200).all()
    far = np.full((16, 16), 200, np.uint8)  # 200 beyond a cell of the polyline, 40 within
    cells = np.floor(np.vstack([keys[i] + (keys[i + 1] - keys[i]) * t for i in range(len(keys) - 1)
                                for t in np.linspace(0, 1, 400)[:, None]]) + 0.5).astype(int)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            far[np.clip(cells[:, 1] + dy, 0, 15), np.clip(cells[:, 0] + dx, 0, 15)] = 40
    out = smooth_curvature(grid, keys, RADIUS, R_MIN, costs=far)
    assert out.status is SmoothingStatus.SMOOTHED and _curve_costs(grid, far, out.curve).max() <= 40


def test_costs_must_be_the_grids_uint8():
    grid, keys = _wall_corner()
    for bad in (np.zeros((16, 15), np.uint8), np.zeros((16, 16), np.int64)):
        with pytest.raises(ValueError, match="uint8"):
            smooth_curvature(grid, keys, RADIUS, R_MIN, costs=bad)


@pytest.mark.parametrize("n_control", [4, 5, 6, 7, 8, 11, 480])
def test_initial_samples_basis_is_the_general_one(n_control):
    """_Problem's initial samples take their basis rows from per-kind tables (_grid_basis): the
    same floats as the general _basis on the same samples."""
    from soadwa_cli.global_planning.curvature_problem import _Problem

    problem = _Problem(GridMap(np.zeros((20, 20), bool)), n_control, 0.3, 0.5, 1.0)
    for got, ref in zip((problem.B, problem.D1, problem.D2), problem._basis(problem.span, problem.w)):
        assert np.array_equal(got, ref)


@pytest.mark.parametrize("n_spans", [1, 2, 5, 9, 40])
def test_fit_spline_recovers_a_spline_from_its_samples(n_spans):
    """fit_spline's banded normal equations: samples of a clamped uniform B-spline at u = k / 4
    give back its control points."""
    from soadwa_cli.global_planning.bspline import span_basis, span_types
    from soadwa_cli.global_planning.curvature_start import fit_spline

    rng = np.random.default_rng(n_spans)
    P = rng.normal(size=(n_spans + 3, 2)) * 3
    u = np.arange(4 * n_spans + 1) / 4
    span = np.minimum(np.floor(u).astype(int), n_spans - 1)
    left, right = span_types(n_spans)
    X = np.array([span_basis(int(left[j]), int(right[j]), np.array([t - j]))[0] @ P[j:j + 4] for t, j in zip(u, span)])
    assert np.allclose(fit_spline(X, u, n_spans), P, atol=1e-6)
