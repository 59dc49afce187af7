"""Curvature-aware cubic B-spline smoothing (``smoothing: curvature``).

The curve is the same clamped uniform cubic B-spline as the article's (:mod:`bspline`),
C(u) = sum_i N_{i,3}(u) P_i, sampled the same way, but its control points are optimised instead
of hugging corners. Its curvature is

    kappa(u) = |x'(u) y''(u) - y'(u) x''(u)| / (x'(u)^2 + y'(u)^2)^(3/2),

where C' and C'' are linear in the control points (derivatives of the span basis,
:func:`bspline.span_basis`).

The smoother, part by part:

* Start (:mod:`curvature_start`): the key polyline with its corners replaced by circular arcs,
  fitted by a B-spline with a control point every SPACING_PER_RADIUS x r_min, then pulled
  taut by a few elastic-band iterations that keep clearance (:mod:`curvature_band`);
* Objective, constraints and method (:mod:`curvature_problem`): the length plus small speed and
  bending energies, the curvature bound and the clearance as quadratic penalties, minimised by
  iteratively reweighted least squares and banded Levenberg-Marquardt steps; the exact obstacle
  distance and its normal (:mod:`curvature_obstacles`);
* Check (:mod:`curvature_check`): the result sampled like every other curve, accepted only if
  its exact clearance is at least the robot radius and its discrete curvature
  (:func:`soadwa_cli.metrics.vertex_turns`) at most 1 / r_min at every vertex;
* Rounds (here, :func:`smooth_curvature`): otherwise the check's offending samples join the
  constraints, the penalty weights grow tenfold and the optimisation goes on, up to ROUNDS rounds.
  Then the status is ``curvature_unmet`` with the reason: never the plain B-spline in its place.
  The parameters: :mod:`curvature_params`.
* Costs (:mod:`curvature_costs`, keyword ``costs``): on a cost grid, no sample of the curve in a
  cell costing more than the highest cost the key polyline passes; a failure of this rule is
  handled like a clearance failure of the check.

Speed. With numba (``accel.numba_available()``), each Levenberg-Marquardt step's state and normal
equations and the check's curve, clearance and curvature run in the kernels of
:mod:`curvature_kernel` (one call each instead of a few dozen numpy calls, and no BLAS), on every
map: the steps' fixed numpy cost is what the kernels remove, and it is the same on small maps.
The numpy code stays the reference; the tests hold the two to the same decisions and the
same curve to 1e-9 (tests/test_curvature_kernel.py).
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.global_planning.bspline import SmoothingResult, SmoothingStatus, samples_per_span
from soadwa_cli.global_planning.curvature_band import taut_start
from soadwa_cli.global_planning.curvature_check import check
from soadwa_cli.global_planning.curvature_costs import apply_costs, check_costs, polyline_cost_limit
from soadwa_cli.global_planning.curvature_params import (
    FILLET_FACTOR,
    KAPPA_MARGIN,
    ROUNDS,
    SPACING_PER_RADIUS,
    W_CLEAR,
    W_KAPPA,
)
from soadwa_cli.global_planning.curvature_problem import _kernel_module, _Problem
from soadwa_cli.global_planning.curvature_start import fillet_start
from soadwa_cli.grids.grid import GridMap


def smooth_curvature(grid: GridMap, key_points: np.ndarray, radius: float, min_turning_radius: float,
                     step: float = 0.01, spacing: float | None = None, *,
                     costs: np.ndarray | None = None) -> SmoothingResult:
    """Curvature-limited clamped cubic B-spline in the corridor of `key_points`.

    Returns SMOOTHED when the exact checks hold (clearance >= `radius`, discrete curvature <=
    1 / `min_turning_radius` at every vertex of the sampled curve), else CURVATURE_UNMET with the
    reason. Deterministic: the same input gives the same output.

    `costs` (uint8 [y, x], the grid's shape; None: no cost rule) adds the rule of
    :mod:`curvature_costs`: no curve sample in a cell costing more than the highest cost of the
    cells the key polyline passes (over the whole polyline); a failure is treated like a
    clearance failure of the check (its samples are constrained in the next round; after the
    last one the status is CURVATURE_UNMET with the reason).

    The iteration runs in the kernels of :mod:`curvature_kernel` when numba is available (they
    call no BLAS). The numpy reference's products run on ~10^4 samples on large maps, past
    OpenBLAS's threading threshold, where each costs far more in threads than in one: it runs with
    BLAS limited to one thread (which also makes its sums independent of the machine's cores).
    """
    costs = check_costs(costs, grid)
    if _kernel_module() is not None:
        return _smooth_curvature(grid, key_points, radius, min_turning_radius, step, spacing, costs)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _smooth_curvature(grid, key_points, radius, min_turning_radius, step, spacing, costs)


def _smooth_curvature(grid: GridMap, key_points: np.ndarray, radius: float, min_turning_radius: float,
                      step: float, spacing: float | None, costs: np.ndarray | None = None) -> SmoothingResult:
    keys = np.asarray(key_points, dtype=float).reshape(-1, 2)
    limit = None if costs is None else polyline_cost_limit(grid, costs, keys)
    spacing = float(SPACING_PER_RADIUS * min_turning_radius if spacing is None else spacing)
    P = fillet_start(keys, spacing, min_turning_radius / KAPPA_MARGIN * FILLET_FACTOR)
    P = taut_start(grid, P, radius)
    problem = _Problem(grid, len(P), radius, min_turning_radius, spacing)
    weights = np.array([W_CLEAR, W_KAPPA])
    m = samples_per_span(step)
    for _ in range(ROUNDS):
        P = problem.solve(P, weights)
        verdict = check(grid, P, radius, min_turning_radius, step, problem.kernel)
        if costs is not None:
            verdict = apply_costs(verdict, grid, costs, limit)
        if verdict.ok:
            return SmoothingResult(SmoothingStatus.SMOOTHED, P, verdict.curve, 0, verdict.clearance)
        problem.add_samples(verdict.tight_samples, m)
        weights = weights * 10
    return SmoothingResult(SmoothingStatus.CURVATURE_UNMET, P, verdict.curve, 0, verdict.clearance, verdict.reason)
