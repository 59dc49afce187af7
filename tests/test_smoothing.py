"""Tests for the B-spline basis, pruning and the improved-A* pipeline (A* + pruning + smoothing)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

from soadwa_cli.experiments import resources
from soadwa_cli.errors import InputError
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


# ----------------------------------------------------------------------------- local evaluation

@pytest.mark.parametrize("n_control", [4, 5, 6, 7, 8, 12, 30])
def test_local_evaluation_matches_the_dense_basis(n_control):
    """evaluate() works span by span from relative-knot tables; it must equal the Cox-de Boor
    basis of the whole knot vector (and so scipy, tested above)."""
    P = np.random.default_rng(n_control).uniform(0, 20, size=(n_control, 2))
    spans = n_control - DEGREE
    u = np.linspace(0.0, float(spans), spans * 100 + 1)
    dense = basis_matrix(clamped_knots(n_control), DEGREE, u) @ P
    np.testing.assert_allclose(evaluate(P, 0.01), dense, atol=1e-12)


@pytest.mark.parametrize("n_control", [4, 6, 11])
@pytest.mark.parametrize("derivative", [1, 2])
def test_span_derivative_bases_match_scipy(n_control, derivative):
    from soadwa_cli.global_planning.bspline import span_basis, span_types

    P = np.random.default_rng(3).normal(size=(n_control, 2))
    spans = n_control - DEGREE
    spline = BSpline(clamped_knots(n_control), P, DEGREE).derivative(derivative)
    left, right = span_types(spans)
    w = np.linspace(0.0, 0.99, 12)
    for j in range(spans):
        ours = span_basis(int(left[j]), int(right[j]), w, derivative) @ P[j:j + 4]
        np.testing.assert_allclose(ours, spline(j + w), atol=1e-9)


# ----------------------------------------------------------------------------- the hug fix

def test_hug_polygon_never_backtracks():
    """Whatever the requested hugs, consecutive control points along every key leg stay in order,
    at least HUG_GAP x the leg apart between the hugging points of its two ends."""
    from soadwa_cli.global_planning.bspline import HUG_GAP, hug_polygon

    rng = np.random.default_rng(8)
    for _ in range(300):
        keys = np.cumsum(rng.normal(size=(int(rng.integers(3, 9)), 2)) * rng.choice([0.2, 1.0, 4.0]), axis=0)
        hug = np.where(rng.random(len(keys)) < 0.7, rng.uniform(0, 5, len(keys)), np.nan)
        P, used_in, used_out = hug_polygon(keys, hug)
        # walk the polygon leg by leg: the points between key i and key i + 1 lie on that leg, in order
        at = 0
        for i in range(len(keys) - 1):
            a, b = keys[i], keys[i + 1]
            L = np.hypot(*(b - a))
            e = (b - a) / L
            pts = [P[at]]
            at += 1
            while not np.array_equal(P[at], b):
                pts.append(P[at])
                at += 1
            pts.append(P[at])
            s = np.array([(p - a) @ e for p in pts])
            off = np.array([abs((p - a) @ np.array([-e[1], e[0]])) for p in pts])
            assert (off < 1e-9 * max(L, 1)).all()
            assert (np.diff(s) >= -1e-12).all(), s
            assert s[0] == pytest.approx(0.0, abs=1e-12) and s[-1] == pytest.approx(L)
            if len(pts) == 4:  # both ends hugged on this leg
                assert s[2] - s[1] >= HUG_GAP * L - 1e-9
            if not np.isnan(hug[i]) and 0 < i:
                assert used_out[i] <= hug[i] + 1e-12


def test_find_cusps_on_synthetic_curves():
    from soadwa_cli.global_planning.bspline import find_cusps

    arc = np.column_stack([np.cos(np.linspace(0, np.pi, 400)), np.sin(np.linspace(0, np.pi, 400))]) * 0.5
    assert len(find_cusps(arc)) == 0  # a half turn over 1.57 m of arc is no cusp
    # a backtracking control polygon: the curve reverses on the spot
    back = evaluate(np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 0.0], [3.0, 1.0], [4.0, 1.0]]))
    assert len(find_cusps(back)) > 0
    tight = np.vstack([np.linspace([0, 0], [1, 0], 50), np.linspace([1, 0], [0, 0.01], 50)[1:]])
    assert len(find_cusps(tight)) > 0


def _table1_map(scenario: int, trial: int) -> GridMap:
    from soadwa_cli.experiments.runner import trial_seed_sequence

    rng = np.random.default_rng(trial_seed_sequence(2025, 2, scenario, 30, trial))
    return random_map(30, 30, (180, 225)[scenario], (0, 0), (29, 29), rng, clearance=RADIUS)


@pytest.mark.parametrize("pruning", ["two_pass", "shortest"])
def test_table1_complex_trial10_has_no_cusp(pruning):
    """The map of the issue: with shortest pruning the hugs of a corner and a foot point crossed on
    a short leg and the curve got two 180 degree cusps."""
    from soadwa_cli.global_planning.bspline import find_cusps

    grid = _table1_map(1, 10)
    plan = plan_global(grid, (0, 0), (29, 29), "improved_astar", 4, RADIUS, MARGIN, pruning=pruning)
    assert plan.found
    assert len(find_cusps(plan.path)) == 0
    assert polyline_clearance(grid, plan.path) >= RADIUS


def _property_maps():
    """500 seeded maps: 150 of 30 x 30 (180 and 225 obstacles), 350 of 20 x 20 (80 and 100)."""
    for i in range(500):
        size, obstacles = ((30, 180), (30, 225))[i % 2] if i < 150 else ((20, 80), (20, 100))[i % 2]
        yield i, size, random_map(size, size, obstacles, (0, 0), (size - 1, size - 1),
                                  np.random.default_rng([2718, i]), clearance=RADIUS)


def test_no_cusp_and_exact_clearance_on_500_random_maps():
    """Property: no smoothed path has a cusp (find_cusps: a heading change over 150 degrees within
    0.1 m of arc) and every one keeps the exact clearance of the robot radius, with both prunings."""
    from soadwa_cli.global_planning.bspline import find_cusps
    from soadwa_cli.grids.geometry import segments_clearance

    checked = 0
    for i, size, grid in _property_maps():
        res = astar(grid, (0, 0), (size - 1, size - 1), 4, blocked=grid.inflated(RADIUS), prefer_straight=True)
        pts = grid.cells_to_world(np.array(res.cells))
        for method in ("two_pass", "shortest"):
            out = smooth_path(grid, prune_path(grid, pts, RADIUS + MARGIN, method), RADIUS)
            assert out.status is SmoothingStatus.SMOOTHED, (i, method, out.reason)
            assert len(find_cusps(out.curve)) == 0, (i, method)
            c = out.curve
            assert segments_clearance(grid, c[:-1], c[1:], reach=RADIUS + 1.0).min() >= RADIUS, (i, method)
            checked += 1
    assert checked == 1000


# ----------------------------------------------------------------------------- equivalence with the references

REFERENCE_RANDOM_MAPS = 100  # of every size, density, radius and resolution drawn; 240 took 45 s of the suite


def _reference_cases():
    """The fixed maps (4- and 8-connected) and random maps of several sizes, densities, robot radii
    and resolutions, each with its A* path."""
    for name, start, goal in (("scenario1", (0, 0), (29, 29)), ("scenario2", (0, 0), (29, 29)),
                              ("lab", (5, 4), (44, 31))):
        grid = load_map(resources.bundled_dir("maps") / f"{name}.txt")
        for conn in (4, 8):
            res = astar(grid, start, goal, conn, blocked=grid.inflated(RADIUS), prefer_straight=True)
            yield (name, conn), grid, grid.cells_to_world(np.array(res.cells)), RADIUS
    rng = np.random.default_rng(5)
    made = 0
    seed = 0
    while made < REFERENCE_RANDOM_MAPS:
        seed += 1
        n = int(rng.choice([10, 14, 20, 30], p=[0.35, 0.35, 0.25, 0.05]))
        obstacles = int(n * n * rng.choice([0.1, 0.2, 0.25]))
        radius = float(rng.choice([0.3, 0.3, 0.6]))
        res_m = float(rng.choice([1.0, 0.5]))
        # one cell in from the corners: a corner cell's centre is half a cell from the map's edge,
        # nearer than a 0.6 m radius at 1 m and a 0.3 m one at 0.5 m, so no map would be made
        start, goal = (1, 1), (n - 2, n - 2)
        try:
            grid = random_map(n, n, obstacles, start, goal, np.random.default_rng(seed), clearance=radius,
                              resolution=res_m, max_tries=50)
        except InputError:
            continue
        conn = int(rng.choice([4, 8]))
        res = astar(grid, start, goal, conn, blocked=grid.inflated(radius), prefer_straight=True)
        if res.found:
            made += 1
            yield (seed, n, obstacles, radius, res_m, conn), grid, grid.cells_to_world(np.array(res.cells)), radius


def test_pruning_matches_the_brute_force_reference():
    """Both pruning methods give exactly the key points of the O(n^2) passes over the brute-force
    exact line of sight, on the fixed maps and REFERENCE_RANDOM_MAPS (100) random maps."""
    import planning_reference as ref

    for tag, grid, pts, radius in _reference_cases():
        for method in ("two_pass", "shortest"):
            fast = prune_path(grid, pts, radius + MARGIN, method)
            slow = ref.prune_path(grid, pts, radius + MARGIN, method)
            assert np.array_equal(fast, slow), (tag, method)


def test_incremental_smoothing_matches_the_full_reference():
    """smooth_path (local re-evaluation, local exact clearance) returns float for float what the
    loop re-evaluating the whole curve and its brute-force clearance returns: fixed maps and
    random maps, from both prunings and from the raw A* path (fusion_bspline)."""
    import planning_reference as ref

    for k, (tag, grid, pts, radius) in enumerate(_reference_cases()):
        # all three inputs on the fixed maps; on the random ones, one of them in turn
        inputs = [prune_path(grid, pts, radius + MARGIN, "two_pass"), prune_path(grid, pts, radius + MARGIN, "shortest"),
                  pts]
        for keys in (inputs if k < 6 else [inputs[k % 3]]):
            out = smooth_path(grid, keys, radius)
            status, P, curve, insertions, clearance = ref.smooth_path(grid, keys, radius)
            assert out.status is status, tag
            assert np.array_equal(out.control_points, P), tag
            assert np.array_equal(out.curve, curve), tag
            assert (out.insertions, out.clearance) == (insertions, clearance), tag
