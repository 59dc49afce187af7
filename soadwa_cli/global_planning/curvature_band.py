"""The curvature smoother's taut start (:mod:`curvature_smoothing`): an elastic band on the start's
control points, pulled toward the shortest curve that keeps clearance, before the
Levenberg-Marquardt search.

The filleted start (:mod:`curvature_start`) follows the pruned key polyline, whose corners sit on
cell centres: on the 1 m maps of ``soadwa bench --scale`` its curve is ~3 % longer than the
result, and its control points lie up to ~1 m from the result's, which the search, whose steps
move no control point more than MAX_STEP_M, needs many steps to cover. The band moves them most of
the way in a few cheap geometric iterations. Each of BAND_ITER iterations, over the control points
P_0..P_{n-1} (the end points fixed):

* tension (a Jacobi step of the discrete speed energy sum_i |P_{i+1} - P_i|^2: shortens the
  polygon and evens its spacing), for i = 1..n-2, all from the same P:

      P_i <- P_i + BAND_TENSION ((P_{i-1} + P_{i+1}) / 2 - P_i);

* clearance at the knots: the uniform cubic B-spline's point C_i = (P_{i-1} + 4 P_i + P_{i+1}) / 6
  moves by 4/6 of P_i's move, so with the exact obstacle distance d and unit normal n at C_i
  (:class:`~soadwa_cli.global_planning.curvature_obstacles.ObstacleFinder`, reach t + BAND_SKIP_CELLS
  cells), i = 1..n-2:

      P_i <- P_i + 3/2 max(0, t - d(C_i)) n(C_i);

* clearance inside the spans, at w = 1/2, then 1/4, then 3/4 (:func:`span_phases`): the point
  H_i = b0 P_{i-1} + b1 P_i + b2 P_{i+1} + b3 P_{i+2} (b_k = b_k(w), the uniform basis), i = 1..n-3,
  moved by the deficit with the least move of P_i and P_{i+1}, f_k = b_k / (b1^2 + b2^2):

      P_i <- P_i + f1 max(0, t - d(H_i)) n(H_i),  then  P_{i+1} <- P_{i+1} + f2 max(0, t - d(H_i)) n(H_i).

  (The samples 1/4 m apart on the 1 m spacing: a curve passing an obstacle corner at t between
  two of them is at most sqrt(t^2 + 1/8^2) from it there.)

The kernel skips a distance where it cannot lead to a push: each sample keeps its last distance
d' (capped at the reach) and place H'; while d' - |H - H'| >= t the sample is at least t away
(d is 1-Lipschitz), its push is 0, and the query is not made. The result is the reference's.

The target t = robot radius + CLEAR_MARGIN_M + BAND_MARGIN_M, a little more than the search's
clearance target, since the curve between the band's samples may come closer. The formulas are
the uniform spline's (the clamped end spans differ a little): the band makes a start, the search
and the check decide. The curvature bound is left to the search (the band's corners are about as
gentle as the fillets').

:func:`taut_start` dispatches to the kernel (:func:`curvature_band_kernel.band`) when numba is
available; :func:`band_reference` is its numpy reference (the same floats, but for the obstacle
distance's hypot: tests/test_curvature_band.py).
"""

from __future__ import annotations

import numpy as np

from soadwa_cli import accel
from soadwa_cli.global_planning.curvature_obstacles import ObstacleFinder
from soadwa_cli.global_planning.curvature_params import (
    BAND_ITER,
    BAND_MARGIN_M,
    BAND_SKIP_CELLS,
    BAND_TENSION,
    CLEAR_MARGIN_M,
)
from soadwa_cli.grids.grid import GridMap


def band_target(radius: float) -> float:
    """The band's clearance target t = radius + CLEAR_MARGIN_M + BAND_MARGIN_M."""
    return radius + CLEAR_MARGIN_M + BAND_MARGIN_M


def taut_start(grid: GridMap, P: np.ndarray, radius: float, iterations: int = BAND_ITER,
               tension: float = BAND_TENSION, compiled: bool | None = None) -> np.ndarray:
    """The control points P after `iterations` band iterations (module docstring) with target
    :func:`band_target` (radius); a new array. `compiled` None: the kernel when numba is available."""
    P = np.ascontiguousarray(P, dtype=float).copy()
    if len(P) < 3 or iterations <= 0:
        return P
    target = band_target(radius)
    finder = ObstacleFinder(grid, target + BAND_SKIP_CELLS * grid.resolution)
    if compiled is None:
        compiled = accel.numba_available()
    if compiled:
        from soadwa_cli.global_planning.curvature_band_kernel import band

        band(P, int(iterations), float(tension), span_phases(), float(target), *finder.kernel_args())
        return P
    return band_reference(P, finder, target, iterations, tension)


def span_phases() -> np.ndarray:
    """The band's samples inside a span (rows w, b0, b1, b2, b3, f1, f2): at w = 1/2, 1/4 and 3/4, the
    uniform cubic B-spline's basis b_k(w) = ((1-w)^3, 3w^3 - 6w^2 + 4, -3w^3 + 3w^2 + 3w + 1, w^3) / 6
    and the push factors f_k = b_k / (b1^2 + b2^2), k = 1, 2 (the least move of P_i and P_{i+1}
    that moves the sample by the deficit)."""
    rows = []
    for w in (0.5, 0.25, 0.75):
        b = np.array([(1 - w) ** 3, 3 * w ** 3 - 6 * w ** 2 + 4, -3 * w ** 3 + 3 * w ** 2 + 3 * w + 1, w ** 3]) / 6
        s2 = b[1] * b[1] + b[2] * b[2]
        rows.append([w, *b, b[1] / s2, b[2] / s2])
    return np.array(rows)


def band_reference(P: np.ndarray, finder: ObstacleFinder, t: float, iterations: int, tension: float) -> np.ndarray:
    """The band (module docstring) with target t (at most the finder's reach) in numpy, in place on
    P (returned)."""
    phases = span_phases()
    for _ in range(iterations):
        mid = 0.5 * (P[:-2] + P[2:])
        P[1:-1] += tension * (mid - P[1:-1])
        C = (P[:-2] + 4 * P[1:-1] + P[2:]) / 6
        d, nr = finder(C)
        P[1:-1] += (1.5 * np.maximum(t - d, 0.0))[:, None] * nr
        if len(P) < 4:
            continue
        for _, b0, b1, b2, b3, f1, f2 in phases:
            H = b0 * P[:-3] + b1 * P[1:-2] + b2 * P[2:-1] + b3 * P[3:]
            d, nr = finder(H)
            deficit = np.maximum(t - d, 0.0)[:, None] * nr
            P[1:-2] += f1 * deficit
            P[2:-1] += f2 * deficit
    return P
