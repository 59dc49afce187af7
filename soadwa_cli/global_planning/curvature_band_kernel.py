"""numba kernel of the curvature smoother's taut start: :func:`curvature_band.band_reference` in one
call (the same floats in the same order; the obstacle distance as :func:`curvature_kernel.state`
computes it).

Import this module only when :func:`soadwa_cli.accel.numba_available` says so (it imports numba).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.global_planning.curvature_kernel import _near_corner, _window, border_wall


@njit(cache=True)
def _distance(flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin, ymax, x, y):
    """ObstacleFinder for one point: (distance capped at reach, nx, ny), the border first, as in
    :func:`curvature_kernel.state_into`."""
    dist, nx, ny = border_wall(x, y, xmin, xmax, ymin, ymax, reach)
    if R < 0.5:
        return _near_corner(flat, width, pad, lim, gw, gh, res, ox, oy, x, y, dist, nx, ny)
    return _window(flat, width, pad, lim, gw, gh, res, ox, oy, R, W, x, y, dist, nx, ny)


@njit(cache=True)
def band(P, iterations, tension, phases, t, flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach,
         xmin, xmax, ymin, ymax):
    """:func:`curvature_band.band_reference` on P in place (target t <= reach; `phases` =
    :func:`curvature_band.span_phases`): per iteration the tension step from the same P, the knot
    pushes, then per phase the span pushes (all from the points before that phase, added to P_i
    first and to P_{i+1} after). A sample's distance is queried only when its last one (d', at H')
    less |H - H'| is below t: otherwise it is at least t and its push 0, as in the reference."""
    n = P.shape[0]
    mid = np.empty((n, 2))
    push = np.empty((n, 2))
    n_ph = phases.shape[0] + 1  # the knots, then the span phases
    last_d = np.full((n_ph, n), -np.inf)
    last_x = np.zeros((n_ph, n))
    last_y = np.zeros((n_ph, n))
    for _ in range(iterations):
        for i in range(1, n - 1):
            for k in range(2):
                mid[i, k] = 0.5 * (P[i - 1, k] + P[i + 1, k])
        for i in range(1, n - 1):
            for k in range(2):
                P[i, k] += tension * (mid[i, k] - P[i, k])
        for i in range(1, n - 1):
            cx = (P[i - 1, 0] + 4 * P[i, 0] + P[i + 1, 0]) / 6
            cy = (P[i - 1, 1] + 4 * P[i, 1] + P[i + 1, 1]) / 6
            if last_d[0, i] - math.hypot(cx - last_x[0, i], cy - last_y[0, i]) >= t:
                push[i, 0] = 0.0
                push[i, 1] = 0.0
                continue
            d, nx, ny = _distance(flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin, ymax,
                                  cx, cy)
            last_d[0, i], last_x[0, i], last_y[0, i] = d, cx, cy
            f = 1.5 * max(t - d, 0.0)
            push[i, 0] = f * nx
            push[i, 1] = f * ny
        for i in range(1, n - 1):
            P[i, 0] += push[i, 0]
            P[i, 1] += push[i, 1]
        if n < 4:
            continue
        for ph in range(phases.shape[0]):
            b0, b1, b2, b3, f1, f2 = phases[ph, 1], phases[ph, 2], phases[ph, 3], phases[ph, 4], phases[ph, 5], phases[ph, 6]
            for i in range(1, n - 2):
                hx = b0 * P[i - 1, 0] + b1 * P[i, 0] + b2 * P[i + 1, 0] + b3 * P[i + 2, 0]
                hy = b0 * P[i - 1, 1] + b1 * P[i, 1] + b2 * P[i + 1, 1] + b3 * P[i + 2, 1]
                if last_d[ph + 1, i] - math.hypot(hx - last_x[ph + 1, i], hy - last_y[ph + 1, i]) >= t:
                    push[i, 0] = 0.0
                    push[i, 1] = 0.0
                    continue
                d, nx, ny = _distance(flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin,
                                      ymax, hx, hy)
                last_d[ph + 1, i], last_x[ph + 1, i], last_y[ph + 1, i] = d, hx, hy
                f = max(t - d, 0.0)
                push[i, 0] = f * nx
                push[i, 1] = f * ny
            for i in range(1, n - 2):
                P[i, 0] += f1 * push[i, 0]
                P[i, 1] += f1 * push[i, 1]
            for i in range(1, n - 2):
                P[i + 1, 0] += f2 * push[i, 0]
                P[i + 1, 1] += f2 * push[i, 1]
    return P
