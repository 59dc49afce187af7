"""The DWA critics' scoring compiled: :func:`soadwa_cli.local_planning.critics.score` in numba,
called by the DWA step's kernel (:mod:`dwa_kernel`) on the admissible candidates.

The same floats as the numpy reference (the kernels' contract, :mod:`soadwa_cli.accel`; numpy 2
promotion as in :mod:`dwa_kernel`):

* :func:`_score`, :func:`soadwa_cli.local_planning.critics.score`: the six critics, each
  normalised over the admissible candidates by its sum (numpy's pairwise summation,
  :func:`_pairwise_sum`, float32 for the clearance term) or its range, weighted and summed in the
  terms' order; the first maximum;
* :func:`_pairwise_sum`: numpy's pairwise summation of a contiguous array, in its precision (also
  the social force kernels' sums, :mod:`soadwa_cli.sim.crowds_kernel`);
* :func:`_wrap_abs`: the critics' angle wrap |((angle + pi) mod 2 pi) - pi|, numpy's floored
  remainder (arithmetic: the same floats on every CPU). The float64 atan2, cos and hypot of the
  heading, path-distance and path-heading terms are the C library's; numpy's may be its own SIMD
  versions, so those terms agree within the contract's bound (see :mod:`dwa_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# term codes: the order of critics.TERMS
HEADING, VELOCITY, CLEARANCE, PATH_DISTANCE, PATH_HEADING, DYNAMIC = range(6)


@njit(["float32(float32[::1], int64)", "float64(float64[::1], int64)"], cache=True)
def _pairwise_sum(a, n):
    """numpy's sum of the contiguous a[:n] (its pairwise summation), in a's precision: a block of at
    most 128 elements is summed sequentially below 8 elements, else with 8 accumulators combined as
    ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)), then the rest; a longer run is the sum of its
    two halves, split at a multiple of 8. The recursion runs on an explicit stack (numba's cache does
    not load recursive functions reliably)."""
    lo_s = np.empty(64, np.int64)
    n_s = np.empty(64, np.int64)
    phase = np.empty(64, np.int64)
    left = np.empty(64, a.dtype)  # a left half's sum, while its right half is summed
    ret = a[0]
    top = 0
    lo_s[0], n_s[0], phase[0] = 0, n, 0
    while top >= 0:
        lo, m = lo_s[top], n_s[top]
        if m <= 128:  # a block
            res = a[lo]
            res = res - res  # a zero of a's dtype
            if m < 8:
                for i in range(m):
                    res += a[lo + i]
            else:
                r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
                r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
                i = 8
                end = m - m % 8
                while i < end:
                    r0 += a[lo + i]
                    r1 += a[lo + i + 1]
                    r2 += a[lo + i + 2]
                    r3 += a[lo + i + 3]
                    r4 += a[lo + i + 4]
                    r5 += a[lo + i + 5]
                    r6 += a[lo + i + 6]
                    r7 += a[lo + i + 7]
                    i += 8
                res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
                while i < m:
                    res += a[lo + i]
                    i += 1
            ret = res
            top -= 1
            continue
        half = m // 2
        half -= half % 8
        if phase[top] == 0:  # sum the left half first
            phase[top] = 1
            top += 1
            lo_s[top], n_s[top], phase[top] = lo, half, 0
        elif phase[top] == 1:  # then the right half
            left[top] = ret
            phase[top] = 2
            top += 1
            lo_s[top], n_s[top], phase[top] = lo + half, m - half, 0
        else:
            ret = left[top] + ret
            top -= 1
    return ret


@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _wrap_abs(angle):
    """critics._wrap_abs: |((angle + pi) mod 2 pi) - pi|, numpy's floored remainder: fmod, plus
    2 pi when negative. fmod(a, b) = a - n b exactly (n = trunc(a / b)): a itself when |a| < b,
    a -/+ b when b <= |a| < 2 b (exact by Sterbenz's lemma), the libm call only beyond."""
    a = angle + np.pi
    b = 2 * np.pi
    if abs(a) < b:
        mod = a
    elif abs(a) < 2 * b:
        mod = a - b if a > 0 else a + b
    else:
        return abs(a % b - np.pi)  # numba's float % is numpy's floored remainder
    if mod < 0:
        mod += b
    return abs(mod - np.pi)


@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _score(v, w, admissible, n_ok, end_x, end_y, end_theta, gap, clear_cap32, theta, goal, start, ped_vel, nearest,
           terms, weights, minmax):
    """critics.score over the admissible candidates; the flat index of the first maximum of G."""
    nv, nw = admissible.shape
    gx, gy, sx, sy = goal[0], goal[1], start[0], start[1]
    chosen = np.empty(n_ok, np.int64)  # flat indices, in numpy's C order
    c = 0
    for i in range(nv):
        for j in range(nw):
            if admissible[i, j]:
                chosen[c] = i * nw + j
                c += 1
    d0, d1 = gx - sx, gy - sy
    length = math.hypot(d0, d1)
    total = np.zeros(n_ok)
    vals = np.empty(n_ok)
    vals32 = np.empty(n_ok, np.float32)
    walk, along, direction = 0.0, False, 0.0  # set per term below
    by_w = np.empty(nw)
    A = B = C = 0.0
    for t in range(terms.size):
        term, wt = terms[t], weights[t]
        if wt == 0:
            continue
        if term == CLEARANCE:  # float32 term: sum, scale and shift in float32
            for c in range(n_ok):
                q = chosen[c]
                vals32[c] = min(gap[q // nw, q % nw], clear_cap32)
            if minmax:
                lo32, hi32 = vals32[0], vals32[0]
                for c in range(1, n_ok):
                    lo32, hi32 = min(lo32, vals32[c]), max(hi32, vals32[c])
                lo, hi = np.float64(lo32), np.float64(hi32)
                if hi - lo > 1e-12:
                    f = np.float32(wt / (hi - lo))
                    lo32 = np.float32(lo)
                    for c in range(n_ok):
                        total[c] += np.float64(f * (vals32[c] - lo32))
            else:
                s = np.float64(_pairwise_sum(vals32, n_ok))
                if s > 0:
                    f = np.float32(wt / s)
                    for c in range(n_ok):
                        total[c] += np.float64(f * vals32[c])
            continue
        if term == DYNAMIC:
            if nearest < 0:
                continue  # no pedestrian: zero for all, adds nothing
            pv0, pv1 = ped_vel[nearest, 0], ped_vel[nearest, 1]
            if math.hypot(pv0, pv1) < 1e-9:
                continue
            walk = math.atan2(pv1, pv0)
            along = _wrap_abs(theta - walk) < np.pi / 2
        per_w = term == DYNAMIC or (term == PATH_HEADING and length > 1e-9)  # a value per omega
        if term == PATH_HEADING and length > 1e-9:
            direction = math.atan2(d1, d0)
            for j in range(nw):
                by_w[j] = np.pi - _wrap_abs(end_theta[j] - direction)
        if term == DYNAMIC:
            for j in range(nw):
                a1 = _wrap_abs(end_theta[j] - walk)
                by_w[j] = a1 if along else np.pi - a1
        if term == PATH_DISTANCE and not length < 1e-9:
            A, B = d1, -d0
            C = -(A * sx + B * sy)
        for c in range(n_ok):
            q = chosen[c]
            i, j = q // nw, q % nw
            if per_w:
                vals[c] = by_w[j]
            elif term == VELOCITY:
                vals[c] = v[i]
            elif term == HEADING:
                bearing = math.atan2(gy - np.float64(end_y[i, j]), gx - np.float64(end_x[i, j]))
                vals[c] = np.pi - _wrap_abs(end_theta[j] - bearing)
            elif term == PATH_DISTANCE:
                if length < 1e-9:
                    dist = math.hypot(np.float64(end_x[i, j]) - gx, np.float64(end_y[i, j]) - gy)
                else:
                    dist = abs(A * np.float64(end_x[i, j]) + B * np.float64(end_y[i, j]) + C) / length
                vals[c] = math.cos(dist) if dist <= np.pi / 2 else 0.0
            else:  # PATH_HEADING towards the goal itself (no segment)
                bearing = math.atan2(gy - np.float64(end_y[i, j]), gx - np.float64(end_x[i, j]))
                vals[c] = np.pi - _wrap_abs(end_theta[j] - bearing)
        if minmax:
            lo, hi = vals[0], vals[0]
            for c in range(1, n_ok):
                lo, hi = min(lo, vals[c]), max(hi, vals[c])
            if hi - lo > 1e-12:
                f = wt / (hi - lo)
                for c in range(n_ok):
                    total[c] += f * (vals[c] - lo)
        else:
            s = _pairwise_sum(vals, n_ok)
            if s > 0:
                f = wt / s
                for c in range(n_ok):
                    total[c] += f * vals[c]
    best = 0
    for c in range(1, n_ok):
        if total[c] > total[best]:
            best = c
    return chosen[best]
