"""The curvature smoother's kernels (curvature_kernel.py) against its numpy reference, by the
kernels' contract (tests/contract.py).

The kernels' state and normal equations must equal the reference's (the normal equations float
for float; the state's curve up to BLAS's order of the 4-term products), and the whole smoother
must take the same Levenberg-Marquardt path: the same status, the same number of state and system
evaluations, and the same control points and curve to 1e-9. The check's curve and clearances are
arithmetic (the same floats on every CPU); its largest curvature goes through atan2 and agrees
within the contract's bound.
"""

from __future__ import annotations


import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.experiments.config import load_config, load_scenario_map
from soadwa_cli.global_planning import curvature_check as cc
from soadwa_cli.global_planning import curvature_params as params
from soadwa_cli.global_planning import curvature_problem as cp
from soadwa_cli.global_planning import curvature_smoothing as cs
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.global_planning.bench import _corners, block_grid
from soadwa_cli.global_planning.bspline import SmoothingStatus
from soadwa_cli.global_planning.curvature_start import fillet_start
from soadwa_cli.global_planning.pruning import prune_path
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.random_maps import random_map
from tests.contract import assert_floats_agree
from tests.limits import capped_address_space

pytestmark = [pytest.mark.kernel_contract,
              pytest.mark.skipif(not accel.numba_available(), reason="numba is not available")]

RADIUS = 0.3
R_MIN = 0.5
STATE_FIELDS = ("C", "d1", "d2", "v", "v2", "c", "over", "kgap", "short", "gap", "normal")


@pytest.fixture(autouse=True)
def _memory_cap():
    with capped_address_space(4 << 30):
        yield


def _kernel():
    from soadwa_cli.global_planning import curvature_kernel

    return curvature_kernel


def _random_problem(grid: GridMap, n_control: int, seed: int, radius: float):
    """A problem on `grid` with extra (curvature and clearance only) samples, and a random
    control polygon across the map that crosses obstacles and turns sharply."""
    rng = np.random.default_rng(seed)
    xmin, xmax, ymin, ymax = grid.bounds
    t = np.linspace(0.05, 0.95, n_control)
    P = np.column_stack([xmin + t * (xmax - xmin), ymin + t * (ymax - ymin)])
    P += rng.normal(0.0, 0.04 * (xmax - xmin), P.shape)
    problem = cp._Problem(grid, n_control, radius, R_MIN, 1.0)
    m = 100
    problem.add_samples(rng.integers(0, (n_control - 3) * m, 5 * n_control), m)
    return problem, P


def _grids():
    coarse = random_map(30, 30, 200, (0, 0), (29, 29), np.random.default_rng([31, 1]), clearance=RADIUS)
    fine = block_grid(120, 3, 0.05)  # reach / cell > 1/2: the finder's window branch
    return [(coarse, RADIUS), (fine, 0.25)]


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300), initial=0.0))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_state_and_system_equal_the_reference(seed):
    weights_list = [np.array([params.W_CLEAR, params.W_KAPPA]), np.array([params.W_CLEAR, params.W_KAPPA]) * 100]
    for grid, radius in _grids():
        problem, P = _random_problem(grid, 40, seed, radius)
        assert problem.longest_span > 6  # added samples: spans with more than q samples
        for weights in weights_list:
            ref = problem.state(P, weights)
            ker = problem.state_compiled(P, weights)
            assert (ref.gap > 0).sum() >= 5 and (ref.kgap > 0).sum() >= 5  # both penalties active
            for name in STATE_FIELDS:
                a, b = getattr(ref, name), getattr(ker, name)
                assert a.shape == b.shape, name
                assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, float(np.abs(a).max()))), name
            assert np.array_equal(ref.gap > 0, ker.gap > 0) and np.array_equal(ref.kgap > 0, ker.kgap > 0)
            assert ker.cost == pytest.approx(ref.cost, rel=1e-12)
            # the system from the same state: the reference's floats (sums in numpy's order)
            for lo, hi in ((2, 2 * 39), (10, 50)):
                g_ref, band_ref = problem.assemble(*problem.system(ref), lo, hi)
                g_ker, band_ker = problem.normal_equations_compiled(ref, lo, hi)
                assert g_ker.shape == g_ref.shape and band_ker.shape == band_ref.shape == (8, hi - lo)
                assert _rel(g_ref, g_ker) <= 1e-12 and _rel(band_ref, band_ker) <= 1e-12


@pytest.mark.parametrize("count", [1, 2, 7, 8, 9, 15, 16, 17, 64, 100, 128, 129])
def test_span_sums_are_numpys_reduceat(count):
    rng = np.random.default_rng(count)
    T = rng.normal(size=(count, 5)) * 10.0 ** rng.integers(-6, 6, (count, 5))
    out = np.empty(5)
    _kernel()._span_sums(T, count, out)
    assert np.array_equal(out, np.add.reduceat(T, [0], axis=0)[0])


def _plans():
    """Key points (soadwa's shortest pruning) of the bundled scenarios and of a few random maps."""
    cfg = load_config("table3_ablation_astar")
    cases = [(load_scenario_map(cfg, sc), sc.start, sc.goal, cfg.robot.radius_m) for sc in cfg.scenarios]
    for i in range(4):
        grid = random_map(30, 30, (180, 225)[i % 2], (0, 0), (29, 29), np.random.default_rng([77, i]),
                          clearance=RADIUS)
        cases.append((grid, (0, 0), (29, 29), RADIUS))
    fine = block_grid(100, 1, 0.05)
    cases.append((fine, *_corners(fine, 0.25), 0.25))
    out = []
    for grid, start, goal, radius in cases:
        res = astar(grid, start, goal, 4, blocked=grid.inflated(radius), prefer_straight=True)
        assert res.found
        keys = prune_path(grid, grid.cells_to_world(np.array(res.cells)), radius + 0.05, "shortest")
        out.append((grid, keys, radius))
    return out


def _counted_smooth(monkeypatch, grid, keys, radius):
    """smooth_curvature and the number of state and system evaluations it made (in Python or in
    the search's kernel, curvature_lm_kernel.solve_window, which reports its own)."""
    problems = []
    original = cp._Problem.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        problems.append(self)
    monkeypatch.setattr(cp._Problem, "__init__", init)
    out = cs.smooth_curvature(grid, keys, radius, R_MIN)
    monkeypatch.undo()
    assert len(problems) == 1
    return out, dict(problems[0].evaluations)


def test_smoother_takes_the_reference_path(monkeypatch, contract_tally):
    statuses = set()
    for grid, keys, radius in _plans():
        ker, ker_calls = _counted_smooth(monkeypatch, grid, keys, radius)
        monkeypatch.setenv(accel.REFERENCE_ENV, "1")
        assert cp._kernel_module() is None
        ref, ref_calls = _counted_smooth(monkeypatch, grid, keys, radius)
        assert cp._kernel_module() is not None
        assert ker.status is ref.status and ker.reason == ref.reason
        assert ker_calls == ref_calls and ref_calls["system"] >= 2  # the search steps (fewer from the taut start)
        assert ker.control_points.shape == ref.control_points.shape
        assert np.allclose(ker.control_points, ref.control_points, rtol=0, atol=1e-9)
        assert ker.curve.shape == ref.curve.shape
        assert np.allclose(ker.curve, ref.curve, rtol=0, atol=1e-9)
        assert ker.clearance == pytest.approx(ref.clearance, abs=1e-9)
        statuses.add(ker.status)
        contract_tally["curvature smoothings"] += 1
    assert SmoothingStatus.SMOOTHED in statuses


def test_reference_runs_with_one_blas_thread(monkeypatch):
    """The reference's products would start BLAS threads on large problems: it limits them."""
    from threadpoolctl import threadpool_info

    seen = []
    original = cs._smooth_curvature

    def spy(*args):
        seen.append({i["internal_api"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})
        return original(*args)

    monkeypatch.setattr(cs, "_smooth_curvature", spy)
    grid, keys, radius = _plans()[2]
    monkeypatch.setenv(accel.REFERENCE_ENV, "1")
    cs.smooth_curvature(grid, keys, radius, R_MIN)
    assert seen and all(n == 1 for n in seen[0].values())


def test_check_kernels_give_the_reference_floats():
    """The check's curve, segment clearances and largest discrete curvature from the kernels are
    the reference's floats, on smoothed curves and on disturbed ones (which fail the check)."""
    from soadwa_cli.global_planning.bspline import curve_clearance, evaluate
    from soadwa_cli.metrics import MetricThresholds, vertex_turns

    K = _kernel()
    rng = np.random.default_rng(5)
    checked = {True: 0, False: 0}
    for grid, keys, radius in _plans()[1:]:
        P = cs.smooth_curvature(grid, keys, radius, R_MIN).control_points
        for Q in (P, P + rng.normal(0, 0.05, P.shape), P + rng.normal(0, 0.3, P.shape)):
            Q[0], Q[-1] = P[0], P[-1]
            reach = radius + params.CHECK_REACH_CELLS * grid.resolution
            curve, clear = cc.curve_and_clearance_compiled(K, grid, Q, radius, 0.01, reach)
            ref_curve = evaluate(Q, 0.01)
            # arithmetic only: the same floats on every CPU
            assert np.array_equal(curve, ref_curve)
            assert np.array_equal(clear, curve_clearance(grid, ref_curve, radius, reach=reach))
            th = MetricThresholds(min_turning_radius_m=R_MIN)
            _, kappa = vertex_turns(ref_curve, th)
            kmax = K.max_vertex_curvature(curve, th.min_segment_m, float(np.radians(th.corner_angle_deg)),
                                          cc._CLOSE_TO_PI)
            # through atan2 (numpy's may be SIMD code): within the contract's bound
            assert_floats_agree(kmax, kappa.max() if len(kappa) else 0.0, "largest vertex curvature")
            ref, ker = cc.check(grid, Q, radius, R_MIN, 0.01), cc.check(grid, Q, radius, R_MIN, 0.01, K)
            assert (ref.ok, ref.reason) == (ker.ok, ker.reason)
            assert_floats_agree(ker.clearance, ref.clearance, "the check's clearance")
            assert np.array_equal(ref.tight_samples, ker.tight_samples)
            checked[ref.ok] += 1
    assert checked[True] >= 3 and checked[False] >= 3


def test_clearance_below_a_limit_is_the_reference_below_it():
    """``curve_clearance_below(..., theta)``: the reference's segment clearances (the same floats)
    wherever they are below theta, a value >= theta wherever they are not; on smoothed and
    disturbed curves, on 1 m and 0.05 m cells, with limits near the radius, at the reach and
    above it (where it proves nothing)."""
    from soadwa_cli.global_planning.bspline import curve_clearance, evaluate

    K = _kernel()
    rng = np.random.default_rng(9)
    seen_below = 0
    for grid, keys, radius in _plans()[1:]:
        P = cs.smooth_curvature(grid, keys, radius, R_MIN).control_points
        reach = radius + params.CHECK_REACH_CELLS * grid.resolution
        for Q in (P, P + rng.normal(0, 0.05, P.shape), P + rng.normal(0, 0.3, P.shape)):
            Q[0], Q[-1] = P[0], P[-1]
            ref = curve_clearance(grid, evaluate(Q, 0.01), radius, reach=reach)
            for theta in (radius, radius + params.CLEAR_MARGIN_M / 2, reach, reach + 1.0):
                _, got = cc.curve_and_clearance_compiled(K, grid, Q, radius, 0.01, reach, below=theta)
                assert np.array_equal(np.minimum(got, theta), np.minimum(ref, theta))
                assert np.all(got[ref >= theta] >= theta)
                seen_below += int((ref < theta).sum() > 0)
    assert seen_below >= 6


def test_max_vertex_curvature_on_short_steps_and_corners():
    """Points closer than the metric's minimum segment (dropped), corners (inf), straight and
    circular stretches, turns near +-pi: the metric's value every time."""
    from soadwa_cli.metrics import MetricThresholds, vertex_turns

    K = _kernel()
    rng = np.random.default_rng(9)
    finite = 0
    for t in range(200):
        n = int(rng.integers(2, 300))
        if t % 4 == 0:
            pts = np.cumsum(rng.normal(0, 0.002, (n, 2)), axis=0)  # many steps under 1 mm
        elif t % 4 == 1:
            u = np.linspace(0, rng.uniform(0.5, 6), n)
            pts = rng.uniform(0.2, 5) * np.column_stack([np.cos(u), np.sin(u)])
            pts[rng.integers(0, n, 3)] += rng.normal(0, 2e-4, (3, 2))
        elif t % 4 == 2:  # back and forth: turns of about pi
            pts = np.column_stack([np.tile([0.0, 1.0], n)[:n] + rng.normal(0, 1e-7, n), rng.normal(0, 1e-7, n)])
        else:
            pts = np.column_stack([np.linspace(0, 10, n), 0.01 * np.sin(np.linspace(0, 3, n))])
        for angle in (15.0, 3.0, 40.0, 100.0):  # the corner angle bounds the screening
            th = MetricThresholds(corner_angle_deg=angle)
            corner = float(np.radians(th.corner_angle_deg))
            _, kappa = vertex_turns(pts, th)
            ref = float(kappa.max()) if len(kappa) else 0.0
            # inf at a corner on both sides: a turn within an ulp of the corner angle would flip it (none here)
            assert_floats_agree(K.max_vertex_curvature(pts, th.min_segment_m, corner, cc._CLOSE_TO_PI), ref,
                                f"case {t}, corner {angle} deg")
            finite += np.isfinite(ref) and ref > 0
    assert finite >= 200


def test_long_spans_keep_the_numpy_system(monkeypatch):
    """A span with more samples than the kernel's sums follow (MAX_SPAN_SAMPLES) is assembled by the
    reference's system; the iteration still gives the reference's control points."""
    grid, keys, radius = _plans()[2]
    P0 = fillet_start(keys, 2 * R_MIN, R_MIN / params.KAPPA_MARGIN * params.FILLET_FACTOR)
    weights = np.array([params.W_CLEAR, params.W_KAPPA])
    out = {}
    for mode in ("compiled", "reference"):
        if mode == "reference":
            monkeypatch.setenv(accel.REFERENCE_ENV, "1")
        problem = cp._Problem(grid, len(P0), radius, R_MIN, 2 * R_MIN)
        m = 200  # a spline step of 5 mm: up to 206 samples a span
        problem.add_samples(np.arange(0, 3 * m), m)
        assert problem.longest_span > _kernel().MAX_SPAN_SAMPLES
        assert (problem.kernel is None) == (mode == "reference")
        used = []
        monkeypatch.setattr(cp._Problem, "normal_equations_compiled", lambda *a: used.append(1) or None)
        out[mode] = problem.solve(P0.copy(), weights)
        assert not used
        monkeypatch.undo()
    assert np.allclose(out["compiled"], out["reference"], rtol=0, atol=1e-9)
    assert not np.array_equal(out["compiled"], P0)


def test_max_vertex_curvature_by_hand():
    """The kernel's discrete curvature is the turn over the MEAN of the two legs at a vertex, on
    test_metrics.py's hand-computed bends (legs of 1, 3, 0.5 and 2 m turning by 10, 12 and -8
    degrees): each three-point piece gives its vertex's kappa, pi/36, 4 pi/105 and 8 pi/225 per m,
    and the whole polyline the largest, 4 pi/105 (the turn over the legs' sum would halve them all)."""
    from test_metrics import BENDS_CURVATURES, BENDS_HEADINGS_DEG, BENDS_LENGTHS_M, polyline

    from soadwa_cli.metrics import MetricThresholds

    K = _kernel()
    th = MetricThresholds()
    corner = float(np.radians(th.corner_angle_deg))
    pts = polyline(BENDS_HEADINGS_DEG, BENDS_LENGTHS_M)
    for v, kappa in enumerate(BENDS_CURVATURES):
        got = K.max_vertex_curvature(np.ascontiguousarray(pts[v:v + 3]), th.min_segment_m, corner, cc._CLOSE_TO_PI)
        assert got == pytest.approx(kappa, rel=1e-12), v
    got = K.max_vertex_curvature(pts, th.min_segment_m, corner, cc._CLOSE_TO_PI)
    assert got == pytest.approx(4 * np.pi / 105, rel=1e-12)


def test_band_cholesky_solves_like_lapack():
    """The search kernel's banded Cholesky solve against LAPACK's dpbsv (the reference's): the same
    solution within 1e-12 of its size, and the same refusal of a matrix that is not positive
    definite (info, the order of the first leading minor that is not positive)."""
    from scipy.linalg.lapack import dpbsv

    from soadwa_cli.global_planning.curvature_lm_kernel import band_cholesky_solve

    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 8, 9, 40, 301):
        J = rng.normal(size=(3 * n, n)) * (np.abs(np.subtract.outer(np.arange(3 * n) / 3, np.arange(n))) <= 3.5)
        A = J.T @ J + 1e-3 * np.eye(n)
        band = np.zeros((8, n))
        for d in range(min(8, n)):
            band[d, :n - d] = np.diagonal(A, -d)
        rhs = rng.normal(size=n)
        _, ref, info = dpbsv(band, rhs, lower=1)
        assert info == 0
        out = np.empty(n)
        assert band_cholesky_solve(band.T.copy(), rhs, out) == 0
        assert np.max(np.abs(out - ref)) <= 1e-12 * max(1.0, np.abs(ref).max())
        if n >= 9:
            bad = band.copy()
            bad[0, 5] = -1.0
            info = dpbsv(bad, rhs, lower=1)[2]
            assert band_cholesky_solve(bad.T.copy(), rhs, np.empty(n)) == info > 0


def _search(problem, P, weights):
    """The search on the whole polygon and on a window of it, and the evaluations it made."""
    whole = problem.solve(P.copy(), weights)
    a, b = len(P) // 3, 2 * len(P) // 3
    part = problem._window(a, b)._solve(P.copy(), weights * 10, a, b)
    assert np.array_equal(part[:a], P[:a]) and np.array_equal(part[b:], P[b:])
    return whole, part, dict(problem.evaluations)


def test_search_kernel_takes_the_reference_steps(monkeypatch):
    """curvature_lm_kernel.solve_window against _Problem._solve in numpy, from the smoother's starts
    on the plans' key points, on the whole polygon and on a window of it (with tenfold penalties):
    the same numbers of state and system evaluations and the same control points to 1e-9. (From
    random polygons across obstacles the search is chaotic: ulps of the state grow there, as they
    do between the reference and the kernels of the state and the system alone.)"""
    weights = np.array([params.W_CLEAR, params.W_KAPPA])
    cases = []
    for grid, keys, radius in _plans():
        P0 = fillet_start(keys, 2 * R_MIN, R_MIN / params.KAPPA_MARGIN * params.FILLET_FACTOR)
        cases.append((lambda g=grid, r=radius, n=len(P0): cp._Problem(g, n, r, R_MIN, 2 * R_MIN), P0))
    for make, P0 in cases:
        out = {}
        for mode in ("compiled", "reference"):
            if mode == "reference":
                monkeypatch.setenv(accel.REFERENCE_ENV, "1")
            problem = make()
            assert (problem.kernel is None) == (mode == "reference")
            out[mode] = _search(problem, P0, weights)
            monkeypatch.undo()
        (w_ker, p_ker, n_ker), (w_ref, p_ref, n_ref) = out["compiled"], out["reference"]
        assert n_ker == n_ref and n_ref["system"] >= 10
        assert np.allclose(w_ker, w_ref, rtol=0, atol=1e-9) and np.allclose(p_ker, p_ref, rtol=0, atol=1e-9)
