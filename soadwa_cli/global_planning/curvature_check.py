"""The curvature smoother's check (:mod:`curvature_smoothing`): the exact acceptance test of a result.

The result is sampled exactly like every other curve (``bspline.evaluate`` with the plan's step)
and accepted only if its clearance (``bspline.curve_clearance``, exact below the radius, capped
at radius + CHECK_REACH_CELLS cells) is at least the robot radius and the discrete curvature of
every vertex of the sampled curve (:func:`soadwa_cli.metrics.vertex_turns`, the metric of the
tables) is at most 1 / r_min, so it has no non-smooth turning point. Otherwise the
:class:`Verdict` names the reason and the tight samples: those whose analytic curvature

    kappa(u) = |x'(u) y''(u) - y'(u) x''(u)| / (x'(u)^2 + y'(u)^2)^(3/2)

(:func:`analytic_curvature`) exceeds KAPPA_MARGIN / r_min, or whose clearance is below
radius + CLEAR_MARGIN_M / 2 (with the sample after each), which the optimiser constrains next.

With the kernels (:mod:`curvature_kernel`), the curve, its clearance and its largest discrete
curvature come from :func:`curve_and_clearance_compiled` and ``curvature_kernel.max_vertex_curvature``:
the same floats. The segment clearances are computed exactly only below radius + CLEAR_MARGIN_M / 2
(``curvature_kernel.curve_clearance_below``: a Lipschitz bound from the last exact sample proves
the others above it), which is all the verdict reads: the smallest clearance (when it is below
that limit; otherwise all of them are computed exactly) and the samples below the limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soadwa_cli.global_planning.bspline import (
    DEGREE,
    curve_clearance,
    evaluate,
    samples_per_span,
    span_basis,
    span_basis_table,
    span_types,
)
from soadwa_cli.global_planning.curvature_params import CHECK_REACH_CELLS, CLEAR_MARGIN_M, KAPPA_MARGIN
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.metrics import MetricThresholds, vertex_turns

_CLOSE_TO_PI = 1e-08 + 1e-05 * abs(-np.pi)  # np.isclose(turn, -pi) in metrics.vertex_turns: |turn + pi| <= this


@dataclass(frozen=True)
class Verdict:
    """The exact acceptance test of a control polygon."""

    ok: bool
    reason: str
    curve: np.ndarray
    clearance: float
    tight_samples: np.ndarray  # curve samples near or beyond a limit


def check(grid: GridMap, P: np.ndarray, radius: float, min_turning_radius: float, step: float,
          kernel=None) -> Verdict:
    """Sample `P` like every other curve; exact clearance and the metric's discrete curvature.

    With `kernel` (:mod:`curvature_kernel`) the curve, its clearance and its largest discrete
    curvature come from the kernels (:func:`curve_and_clearance_compiled`,
    :func:`curvature_kernel.max_vertex_curvature`: the same floats)."""
    reach = radius + CHECK_REACH_CELLS * grid.resolution
    tight_limit = radius + CLEAR_MARGIN_M / 2
    thresholds = MetricThresholds(min_turning_radius_m=min_turning_radius)
    if kernel is None:
        curve = evaluate(P, step)
        seg_clear = curve_clearance(grid, curve, radius, reach=reach)
        _, kappa = vertex_turns(curve, thresholds)
        kmax = float(kappa.max()) if len(kappa) else 0.0
    else:
        # exact below the tight limit (all that the verdict reads, unless nothing is below it)
        curve, seg_clear = curve_and_clearance_compiled(kernel, grid, P, radius, step, reach, below=tight_limit)
        if not seg_clear.min() < tight_limit:
            curve, seg_clear = curve_and_clearance_compiled(kernel, grid, P, radius, step, reach)
        kmax = float(kernel.max_vertex_curvature(curve, float(thresholds.min_segment_m),
                                                 float(np.radians(thresholds.corner_angle_deg)), _CLOSE_TO_PI))
    clearance = float(seg_clear.min())
    if clearance >= radius and kmax <= 1.0 / min_turning_radius:
        return Verdict(True, "", curve, clearance, np.zeros(0, dtype=np.int64))
    # samples (indices into the curve) that the optimiser should constrain next time: near or
    # beyond either limit, by the analytic curvature at the samples and the exact clearance
    near_k = np.nonzero(analytic_curvature(P, samples_per_span(step)) > KAPPA_MARGIN / min_turning_radius)[0]
    near_c = np.nonzero(seg_clear < tight_limit)[0]
    tight = np.unique(np.concatenate([near_k, near_c, near_c + 1]))
    tight = tight[tight < len(curve) - 1]
    if clearance < radius:
        return Verdict(False, f"clearance {clearance:.3f} m < robot radius {radius} m", curve, clearance, tight)
    return Verdict(False, f"curvature radius {1 / kmax:.3f} m < minimum turning radius {min_turning_radius} m",
                   curve, clearance, tight)


def curve_and_clearance_compiled(kernel, grid: GridMap, P: np.ndarray, radius: float, step: float,
                                 reach: float, below: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``evaluate(P, step)`` and its ``curve_clearance(..., reach=reach)`` in kernels
    (:func:`curvature_kernel.curve`, :func:`curvature_kernel.curve_clearance`): the same floats.
    With `below`, the clearances of :func:`curvature_kernel.curve_clearance_below` instead: the same
    floats where they are below `below`, a lower bound >= `below` elsewhere (far fewer exact
    look-ups where the curve is clear)."""
    m = samples_per_span(step)
    bases = span_basis_table(m)
    P = np.ascontiguousarray(P, dtype=float)
    curve = kernel.curve(P, bases, m)
    raw = (np.ascontiguousarray(grid.occupancy).ravel(), grid.width, grid.height, float(grid.resolution),
           float(grid.origin[0]), float(grid.origin[1]), np.array(grid.bounds, dtype=float), curve, float(reach),
           float(radius))
    if below is None:
        return curve, kernel.curve_clearance(*raw)
    return curve, kernel.curve_clearance_below(*raw, float(below))


def analytic_curvature(P: np.ndarray, m: int) -> np.ndarray:
    """kappa at the m samples per span of the full sampling (the end point excluded)."""
    n_spans = len(P) - DEGREE
    left, right = span_types(n_spans)
    kind = left * 8 + right
    w = np.arange(m) / m
    out = np.empty((n_spans, m))
    for k in np.unique(kind):
        J = np.nonzero(kind == k)[0]
        D1 = span_basis(int(k) // 8, int(k) % 8, w, 1)
        D2 = span_basis(int(k) // 8, int(k) % 8, w, 2)
        L = P[J[:, None] + np.arange(4)]  # (spans, 4, 2)
        d1 = np.einsum("mk,skd->smd", D1, L)
        d2 = np.einsum("mk,skd->smd", D2, L)
        c = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        out[J] = np.abs(c) / np.maximum(np.hypot(d1[..., 0], d1[..., 1]), 1e-9) ** 3
    return out.reshape(-1)
