"""Tests for the B-spline basis, pruning and the improved-A* pipeline (A* + pruning + smoothing)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

from soadwa_cli.experiments import resources
from soadwa_cli.experiments.config import load_config, load_scenario_map
from soadwa_cli.grids.geometry import polyline_clearance, segment_clearance
from soadwa_cli.global_planning import plan_global
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.global_planning.bspline import (
    DEGREE,
    SmoothingStatus,
    basis_matrix,
    clamped_knots,
    ensure_min_points,
    evaluate,
    smooth_path,
)
from soadwa_cli.global_planning.pruning import prune_path
from soadwa_cli.grids.formats import load_map
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.random_maps import random_map
from soadwa_cli.metrics import MetricThresholds, measure_path, path_length

RADIUS = 0.3
MARGIN = 0.05


# ----------------------------------------------------------------------------- basis

@pytest.mark.parametrize("n_control", [4, 5, 6, 9, 15])
def test_basis_matrix_matches_scipy(n_control):
    knots = clamped_knots(n_control)
    spans = n_control - DEGREE
    assert len(knots) == n_control + DEGREE + 1
    assert np.array_equal(knots[:DEGREE + 1], np.zeros(DEGREE + 1))
    assert np.array_equal(knots[-DEGREE - 1:], np.full(DEGREE + 1, float(spans)))
    assert np.array_equal(knots[DEGREE:-DEGREE], np.arange(spans + 1, dtype=float))  # uniform interior
    u = np.concatenate([np.linspace(0.0, spans, 7 * spans + 1), np.arange(spans + 1, dtype=float),
                        np.random.default_rng(n_control).uniform(0, spans, 50), [float(spans)]])
    ours = basis_matrix(knots, DEGREE, u)
    ref = BSpline.design_matrix(u, knots, DEGREE).toarray()
    assert ours.shape == (len(u), n_control)
    np.testing.assert_allclose(ours, ref, atol=1e-12)
    # the same through a full curve evaluation with random coefficients
    coef = np.random.default_rng(1).normal(size=(n_control, 2))
    np.testing.assert_allclose(ours @ coef, BSpline(knots, coef, DEGREE)(u), atol=1e-12)


@pytest.mark.parametrize("n_control", [4, 7, 12])
def test_partition_of_unity(n_control):
    knots = clamped_knots(n_control)
    u = np.linspace(0.0, knots[-1], 1001)
    N = basis_matrix(knots, DEGREE, u)
    np.testing.assert_allclose(N.sum(axis=1), 1.0, atol=1e-12)
    assert (N >= -1e-15).all()
    # clamped: only the first / last basis function is nonzero at the ends
    assert N[0, 0] == 1.0 and N[-1, -1] == 1.0


def test_clamped_knots_needs_four_points():
    with pytest.raises(ValueError):
        clamped_knots(3)


def test_evaluate_endpoints_exact():
    rng = np.random.default_rng(2)
    for n in (4, 5, 10):
        P = rng.uniform(0, 30, size=(n, 2))
        curve = evaluate(P, step=0.01)
        assert len(curve) == round((n - DEGREE) / 0.01) + 1
        assert np.array_equal(curve[0], P[0])
        assert np.array_equal(curve[-1], P[-1])


def test_ensure_min_points_inserts_on_segments():
    pts = ensure_min_points(np.array([[0.0, 0.0], [4.0, 0.0]]))
    assert len(pts) == 4
    assert np.array_equal(pts[0], [0.0, 0.0]) and np.array_equal(pts[-1], [4.0, 0.0])
    assert np.allclose(pts[:, 1], 0.0)
    three = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 5.0]])
    out = ensure_min_points(three)
    assert len(out) == 4 and np.allclose(out[2], [1.0, 2.5])  # midpoint of the longest leg


def test_smooth_path_endpoints_and_clearance():
    grid = load_map(resources.bundled_dir("maps") / "scenario1.txt")
    cells = astar(grid, (0, 0), (29, 29), 4, blocked=grid.inflated(RADIUS)).cells
    keys = prune_path(grid, grid.cells_to_world(np.array(cells)), RADIUS + MARGIN)
    res = smooth_path(grid, keys, RADIUS)
    assert res.status is SmoothingStatus.SMOOTHED
    assert np.array_equal(res.curve[0], keys[0])
    assert np.array_equal(res.curve[-1], keys[-1])
    assert np.array_equal(res.control_points[0], keys[0]) and np.array_equal(res.control_points[-1], keys[-1])
    assert res.clearance >= RADIUS
    assert polyline_clearance(grid, res.curve) >= RADIUS


def test_smooth_path_straight_two_points():
    grid = GridMap(np.zeros((10, 10), bool))
    res = smooth_path(grid, np.array([[1.0, 1.0], [8.0, 8.0]]), RADIUS)
    assert res.status is SmoothingStatus.SMOOTHED
    assert len(res.control_points) == 4
    assert np.array_equal(res.curve[0], [1.0, 1.0]) and np.array_equal(res.curve[-1], [8.0, 8.0])
    assert path_length(res.curve) == pytest.approx(np.hypot(7, 7))


# ----------------------------------------------------------------------------- pruning

def _random_grids(count: int = 10):
    for seed in range(count):
        yield seed, random_map(30, 30, 180, (0, 0), (29, 29), np.random.default_rng(1000 + seed), clearance=RADIUS)


def _is_grid_move(grid: GridMap, a: np.ndarray, b: np.ndarray) -> bool:
    d = np.abs(np.asarray(b) - np.asarray(a)) / grid.resolution
    return bool(np.all(d <= 1 + 1e-9))


@pytest.mark.parametrize("connectivity", [4, 8])
def test_pruned_key_points(connectivity):
    for seed, grid in _random_grids():
        res = astar(grid, (0, 0), (29, 29), connectivity, blocked=grid.inflated(RADIUS))
        assert res.found, seed
        pts = grid.cells_to_world(np.array(res.cells))
        keys = prune_path(grid, pts, RADIUS + MARGIN)
        assert np.array_equal(keys[0], pts[0]) and np.array_equal(keys[-1], pts[-1])
        assert 2 <= len(keys) <= len(pts)
        # key points are a subsequence of the A* cells, in order
        idx = [int(np.nonzero((pts == k).all(axis=1))[0][0]) for k in keys]
        assert idx == sorted(idx) and len(set(idx)) == len(idx)
        # pruning never lengthens the path
        assert path_length(keys) <= path_length(pts) + 1e-9
        # every shortcut keeps radius + margin; a kept single grid move keeps the A* clearance
        assert polyline_clearance(grid, keys) >= RADIUS
        for a, b in zip(keys[:-1], keys[1:]):
            if not _is_grid_move(grid, a, b):
                assert segment_clearance(grid, a, b) >= RADIUS + MARGIN, (seed, a, b)


def test_pruning_collinear_and_trivial():
    grid = GridMap(np.zeros((10, 10), bool))
    line = np.array([[x, 2.0] for x in range(1, 9)])
    keys = prune_path(grid, line, RADIUS)
    assert np.array_equal(keys, line[[0, -1]])
    two = line[:2]
    assert np.array_equal(prune_path(grid, two, RADIUS), two)


def test_pruning_keeps_corner_around_obstacle():
    occ = np.zeros((7, 7), bool)
    occ[0:5, 3] = True  # a wall x = 3, y = 0..4
    grid = GridMap(occ)
    res = astar(grid, (0, 0), (6, 0), 4)
    keys = prune_path(grid, grid.cells_to_world(np.array(res.cells)), RADIUS)
    assert len(keys) >= 3
    assert polyline_clearance(grid, keys) >= RADIUS


# ----------------------------------------------------------------------------- the pipeline

def _fixed_maps():
    cfg = load_config("table3_ablation_astar")
    return [(sc, load_scenario_map(cfg, sc), cfg) for sc in cfg.scenarios]


def test_bundled_maps_have_the_article_counts():
    counts = {sc.name: grid.obstacle_count for sc, grid, _ in _fixed_maps()}
    assert counts == {"scenario1": 178, "scenario2": 219}
    direct = load_map(resources.bundled_dir("maps") / "scenario1.txt")
    assert direct.obstacle_count == 178


@pytest.mark.parametrize("index", [0, 1])
def test_improved_astar_on_fixed_maps(index):
    sc, grid, cfg = _fixed_maps()[index]
    radius = cfg.robot.radius_m
    plans = {m: plan_global(grid, sc.start, sc.goal, m, cfg.global_planner.connectivity, radius, pruning="shortest")
             for m in ("astar", "astar_pruned", "improved_astar")}
    for m, plan in plans.items():
        assert plan.found, (sc.name, m, plan.status)
        assert np.array_equal(plan.path[0], grid.cell_to_world(sc.start))
        assert np.array_equal(plan.path[-1], grid.cell_to_world(sc.goal))
        assert polyline_clearance(grid, plan.path) >= radius, (sc.name, m)
    smooth = plans["improved_astar"]
    metrics = measure_path(smooth.path, smooth.output_points, MetricThresholds())
    assert metrics.nonsmooth_turning_points == 0
    assert metrics.turning_points >= 1
    assert smooth.output_points == len(smooth.key_points)  # the article's path points: the curve's key points
    # each stage shortens or keeps the A* path; smoothing runs inside the key-point corners
    lengths = {m: path_length(p.path) for m, p in plans.items()}
    assert lengths["astar_pruned"] <= lengths["astar"] + 1e-9
    assert lengths["improved_astar"] <= lengths["astar"] + 1e-9
    a_metrics = measure_path(plans["astar"].path, plans["astar"].output_points, MetricThresholds())
    assert a_metrics.nonsmooth_turning_points == a_metrics.turning_points  # polyline corners
    assert a_metrics.path_length_m == pytest.approx(58.0)


def test_improved_astar_on_random_maps():
    for seed, grid in _random_grids():
        plan = plan_global(grid, (0, 0), (29, 29), "improved_astar", 4, RADIUS, MARGIN)
        assert plan.found, (seed, plan.status)
        assert np.array_equal(plan.path[0], [0.0, 0.0]) and np.array_equal(plan.path[-1], [29.0, 29.0])
        assert polyline_clearance(grid, plan.path) >= RADIUS, seed


def test_improved_astar_reports_failure_statuses():
    occ = np.zeros((5, 5), bool)
    occ[2, :] = True
    grid = GridMap(occ)
    plan = plan_global(grid, (0, 0), (0, 4), "improved_astar")
    assert not plan.found and plan.status == "no_path"
    assert plan.path.shape == (0, 2)
    with pytest.raises(ValueError):
        plan_global(grid, (0, 0), (0, 1), "dijkstra")
