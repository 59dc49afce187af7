"""numba kernel of the curvature smoother's Levenberg-Marquardt search: ``_Problem._solve`` of
:mod:`curvature_problem` in one call.

Import this module only when :func:`soadwa_cli.accel.numba_available` says so (it imports numba).

:func:`solve_window` runs the whole search over control points a..b-1 that the reference runs step
by step in Python: the state (:func:`curvature_kernel.state_into`, the same floats as
``curvature_kernel.state``), the normal equations (:func:`curvature_kernel.normal_into`, the same
floats as ``curvature_kernel.normal_equations``), the damped system (band[0] = diag + mu
max(diag, 1e-9)) solved by a banded Cholesky factorisation (:func:`band_cholesky_solve`, LAPACK's
dpbtf2 and two dtbsv in their loop order, in place of the reference's LAPACK dpbsv), the step
limit to MAX_STEP_M and the accept / reject / stop rules. The reference's per-step overhead (a
dozen numpy calls, the wrappers, LAPACK's per-column BLAS calls and fresh arrays for every state)
goes; the decisions are the reference's.

The one difference in floats: the Cholesky solve's sums run in LAPACK's reference order, while the
LAPACK that scipy calls may run them in another (OpenBLAS's dsyr / dtbsv kernels): the steps agree
to a few ulps, the tests hold the smoother to the reference's decisions (status, number of state
and system evaluations) and control points to 1e-9, as for the other kernels of the smoother.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.global_planning.curvature_kernel import normal_into, state_into


@njit(cache=True)
def band_cholesky_solve(bt, rhs, out):
    """Solve A x = rhs for the symmetric positive definite A given by its lower band, column by
    column (bt[j, d] = A[j + d, j], d < 8: LAPACK's band layout transposed, each column's band
    contiguous), as LAPACK's dpbsv: A = L L^T column by column (dpbtf2: l_jj = sqrt(a_jj), the
    column below scaled by 1 / l_jj, the trailing band less its outer product), then L y = rhs
    forwards and L^T x = y backwards (dtbsv). `bt` is overwritten by L, `out` by x. Returns 0, or
    j + 1 when the leading minor of order j + 1 is not positive (like LAPACK's info)."""
    kd = bt.shape[1] - 1
    n = bt.shape[0]
    for j in range(n):
        ajj = bt[j, 0]
        if not ajj > 0.0:
            return j + 1
        ajj = math.sqrt(ajj)
        bt[j, 0] = ajj
        kn = min(kd, n - 1 - j)
        r = 1.0 / ajj
        for i in range(1, kn + 1):
            bt[j, i] *= r
        for cc in range(kn):  # dsyr, lower: column j + 1 + cc of the trailing block
            t = -bt[j, 1 + cc]
            for rr in range(cc, kn):
                bt[j + 1 + cc, rr - cc] += bt[j, 1 + rr] * t
    for j in range(n):
        out[j] = rhs[j]
    for j in range(n):  # L y = rhs (dtbsv, lower, no transpose)
        if out[j] != 0.0:
            out[j] = out[j] / bt[j, 0]
            t = out[j]
            for i in range(1, min(kd, n - 1 - j) + 1):
                out[j + i] -= t * bt[j, i]
    for j in range(n - 1, -1, -1):  # L^T x = y (dtbsv, lower, transpose)
        t = out[j]
        for i in range(min(kd, n - 1 - j), 0, -1):
            t -= bt[j, i] * out[j + i]
        out[j] = t / bt[j, 0]
    return 0


@njit(cache=True)
def solve_window(P0, a, b, span, B, D1, D2, e, bb, w_speed, kappa_t, clear_t, w_clear, w_kappa,
                 flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin, ymax,
                 max_iter, max_step, tol, mu_start, mu_down, mu_up, stop_steps, stop_tol, over_ok, short_ok):
    """``_Problem._solve(P0, weights, a, b)``: Levenberg-Marquardt over control points a..b-1 from
    P0 (the others fixed). Returns (P, state evaluations, system evaluations).

    The damping mu starts at `mu_start`. Each step: the normal equations g, A at the current state; up to 12 tries of
    (A + mu diag(max(A_jj, 1e-9))) s = -g (a failed factorisation: mu x 10), s scaled to move no
    control point more than `max_step`, accepted if the cost falls (mu / mu_down, at least 1e-9),
    else mu x mu_up. Stops after `max_iter` steps, when no try is accepted, or when the relative
    decrease of the cost is below `tol`, or when the cost fell by less than a relative `stop_tol`
    over the last `stop_steps` steps while no sample's kappa - kappa_t exceeds `over_ok` and no
    sample's clear_t - d exceeds `short_ok` (``_Problem._settled``)."""
    N = len(span)
    sk = math.sqrt(w_kappa)
    sc = math.sqrt(w_clear)
    # two states, the current one (_a) and the trial (_b): C, d1, d2, normal, and v, v2, c, over, kgap,
    # short, gap as rows
    C_a, d1_a, d2_a, nr_a = np.empty((N, 2)), np.empty((N, 2)), np.empty((N, 2)), np.empty((N, 2))
    C_b, d1_b, d2_b, nr_b = np.empty((N, 2)), np.empty((N, 2)), np.empty((N, 2)), np.empty((N, 2))
    sc_a = np.empty((7, N))
    sc_b = np.empty((7, N))
    P = P0.copy()
    cost = state_into(P, span, B, D1, D2, e, bb, w_speed, kappa_t, clear_t, w_clear, w_kappa,
                      flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin, ymax,
                      C_a, d1_a, d2_a, sc_a[0], sc_a[1], sc_a[2], sc_a[3], sc_a[4], sc_a[5], sc_a[6], nr_a)
    n_state = 1
    n_system = 0
    base = 2 * span[0]
    size = 2 * span[N - 1] + 8 - base
    g = np.empty(size)
    full = np.empty((8, size))
    lo = 2 * a - base
    n = 2 * (b - a)
    diag = np.empty(n)
    scale = np.empty(n)
    band = np.empty((n, 8))
    sub = np.empty((n, 8))  # the undamped band, column by column
    rhs = np.empty(n)
    step = np.empty(n)
    trial = np.empty_like(P)
    mu = mu_start
    rel = 0.0
    costs = np.empty(max_iter + 1)  # the cost after each accepted step (costs[0]: at P0)
    costs[0] = cost
    n_costs = 1
    for _ in range(max_iter):
        g[:] = 0.0
        full[:, :] = 0.0
        normal_into(span, B, D1, D2, e, bb, w_speed, sk, sc, d1_a, d2_a, sc_a[0], sc_a[1], sc_a[2], sc_a[4],
                    sc_a[6], nr_a, g, full)
        n_system += 1
        for j in range(n):
            diag[j] = full[0, lo + j]
            scale[j] = max(diag[j], 1e-9)
            rhs[j] = -g[lo + j]
            for d in range(8):
                sub[j, d] = full[d, lo + j]
        accepted = False
        for _ in range(12):
            band[:, :] = sub
            for j in range(n):
                band[j, 0] = diag[j] + mu * scale[j]
            if band_cholesky_solve(band, rhs, step) != 0:
                mu *= 10
                continue
            biggest = 0.0
            for k in range(n // 2):
                biggest = max(biggest, step[2 * k] * step[2 * k] + step[2 * k + 1] * step[2 * k + 1])
            biggest = math.sqrt(biggest)
            f = max_step / biggest if biggest > max_step else 1.0
            trial[:, :] = P
            for k in range(n // 2):
                if biggest > max_step:
                    trial[a + k, 0] += step[2 * k] * f
                    trial[a + k, 1] += step[2 * k + 1] * f
                else:
                    trial[a + k, 0] += step[2 * k]
                    trial[a + k, 1] += step[2 * k + 1]
            cost2 = state_into(trial, span, B, D1, D2, e, bb, w_speed, kappa_t, clear_t, w_clear, w_kappa,
                               flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin, ymax,
                               C_b, d1_b, d2_b, sc_b[0], sc_b[1], sc_b[2], sc_b[3], sc_b[4], sc_b[5], sc_b[6],
                               nr_b)
            n_state += 1
            if cost2 < cost:
                rel = (cost - cost2) / max(abs(cost), 1e-300)
                cost = cost2
                P, trial = trial, P
                C_a, C_b = C_b, C_a
                d1_a, d1_b = d1_b, d1_a
                d2_a, d2_b = d2_b, d2_a
                nr_a, nr_b = nr_b, nr_a
                sc_a, sc_b = sc_b, sc_a
                mu = max(mu / mu_down, 1e-9)
                accepted = True
                break
            mu *= mu_up
        if not accepted or rel < tol:
            break
        costs[n_costs] = cost
        n_costs += 1
        if n_costs > stop_steps:
            if (costs[n_costs - 1 - stop_steps] - cost) / max(abs(cost), 1e-300) < stop_tol:
                worst_over = 0.0
                worst_short = 0.0
                for i in range(N):
                    worst_over = max(worst_over, sc_a[3, i])
                    worst_short = max(worst_short, sc_a[5, i])
                if worst_over <= over_ok and worst_short <= short_ok:
                    break
    return P, n_state, n_system
