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
  remainder (arithmetic: the same floats on every CPU); :func:`_wrap_abs_many` the same of many;
* :func:`_atan2_many`: the bearings of the heading term (and of the path-heading term towards the
  goal itself), fdlibm's atan2 in plain arithmetic, within 1 ulp of the C library's;
  :func:`_cos_many`: the path-distance term's cos d, fdlibm's cos in plain arithmetic, within 1 ulp
  of the C library's. The other float64 atan2 and hypot of the heading, path-distance and
  path-heading terms are the C library's; numpy's may be its own SIMD versions, so those terms
  agree within the contract's bound (see :mod:`dwa_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

# term codes: the order of critics.TERMS
HEADING, VELOCITY, CLEARANCE, PATH_DISTANCE, PATH_HEADING, DYNAMIC = range(6)


@njit(["float32(float32[::1], int64, int64)", "float64(float64[::1], int64, int64)"], cache=True,
      no_cpython_wrapper=True)  # called from kernels only
def _block_sum(a, lo, m):
    """numpy's pairwise sum of a block a[lo:lo + m], m <= 128: sequential below 8 elements, else 8
    accumulators combined as ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)), then the rest."""
    res = a[lo]
    res = res - res  # a zero of a's dtype
    if m < 8:
        for i in range(m):
            res += a[lo + i]
        return res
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
    return res


@njit(["float32(float32[::1], int64)", "float64(float64[::1], int64)"], cache=True)
def _pairwise_sum(a, n):
    """numpy's sum of the contiguous a[:n] (its pairwise summation), in a's precision: a block of at
    most 128 elements is summed by :func:`_block_sum`; a longer run is the sum of its two halves,
    split at a multiple of 8. Where both halves are blocks (the DWA window's 147 candidates) that
    is one split, made directly; beyond, the recursion runs on an explicit stack (numba's cache does not load
    recursive functions reliably)."""
    if n <= 128:
        return _block_sum(a, 0, n)
    half = n // 2
    half -= half % 8
    if n - half <= 128:  # two blocks (to n = 240 at least)
        return _block_sum(a, 0, half) + _block_sum(a, half, n - half)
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
            ret = _block_sum(a, lo, m)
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


# fdlibm's atan (s_atan.c): atan(0.5), atan(1), atan(1.5), atan(inf) in two parts each, and its polynomial
ATAN_HI0, ATAN_HI1, ATAN_HI2, ATAN_HI3 = (4.63647609000806093515e-01, 7.85398163397448278999e-01,
                                          9.82793723247329054082e-01, 1.57079632679489655800e+00)
ATAN_LO0, ATAN_LO1, ATAN_LO2, ATAN_LO3 = (2.26987774529616870924e-17, 3.06161699786838301793e-17,
                                          1.39033110312309984516e-17, 6.12323399573676603587e-17)
AT0, AT1, AT2, AT3, AT4, AT5 = (3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
                                -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02)
AT6, AT7, AT8, AT9, AT10 = (6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
                            -3.65315727442169155270e-02, 1.62858201153657823623e-02)
PI, PI_LO = 3.1415926535897931160e+00, 1.2246467991473531772e-16
ATAN2_MAX_RATIO = 2.0 ** 60  # fdlibm's own cases beyond (and at zeros, infinities, NaN): the C library's


# error_model "numpy": a float division by zero gives inf / nan instead of raising (and so the loop
# has no branch and vectorises); those elements take the C library's atan2 below
@njit(cache=True, no_cpython_wrapper=True, error_model="numpy")  # called from kernels only
def _atan2_many(y, x, out, n):
    """out[:n] = atan2(y[:n], x[:n]) by fdlibm's algorithm (e_atan2.c, s_atan.c): atan(|y / x|) after
    its reduction by interval, then the quadrant. Within 1 ulp of the true value, so of the C
    library's too (measured: 1 ulp apart on 18 % of values, never more); plain arithmetic, so the
    same bits on every CPU, and a loop the compiler vectorises (about 2.5 ns a value; the C
    library's, called in a loop, 15 ns). Odd in y, as the C library's is, so mirror-symmetric
    candidates still tie exactly. Zeros, infinities, NaN and quotients beyond 2^+-60 (fdlibm's
    special cases) take the C library's atan2."""
    for c in range(n):
        yc, xc = y[c], x[c]
        r = abs(yc) / abs(xc)
        half, one, mid, big = r >= 0.4375, r >= 0.6875, r >= 1.1875, r >= 2.4375
        # s_atan.c's reduction: r itself, (2 r - 1) / (2 + r), (r - 1) / (r + 1), (r - 1.5) / (1 + 1.5 r), -1 / r
        num = 2.0 * r - 1.0 if half else r
        num = r - 1.0 if one else num
        num = r - 1.5 if mid else num
        num = -1.0 if big else num
        den = 2.0 + r if half else 1.0
        den = r + 1.0 if one else den
        den = 1.0 + 1.5 * r if mid else den
        den = r if big else den
        hi = ATAN_HI0 if half else 0.0
        hi = ATAN_HI1 if one else hi
        hi = ATAN_HI2 if mid else hi
        hi = ATAN_HI3 if big else hi
        lo = ATAN_LO0 if half else 0.0
        lo = ATAN_LO1 if one else lo
        lo = ATAN_LO2 if mid else lo
        lo = ATAN_LO3 if big else lo
        t = num / den
        z = t * t
        w = z * z
        s1 = z * (AT0 + w * (AT2 + w * (AT4 + w * (AT6 + w * (AT8 + w * AT10)))))
        s2 = w * (AT1 + w * (AT3 + w * (AT5 + w * (AT7 + w * AT9))))
        a = (hi - ((t * (s1 + s2) - lo) - t)) if half else (t - t * (s1 + s2))  # atan(r)
        a = (PI - (a - PI_LO)) if xc < 0.0 else a  # e_atan2.c's quadrants
        out[c] = -a if yc < 0.0 else a
    special = 0
    for c in range(n):
        r = abs(y[c]) / abs(x[c])
        special += not (r > 1.0 / ATAN2_MAX_RATIO and r < ATAN2_MAX_RATIO)  # false for NaN too
    if special:
        for c in range(n):
            r = abs(y[c]) / abs(x[c])
            if not (r > 1.0 / ATAN2_MAX_RATIO and r < ATAN2_MAX_RATIO):
                out[c] = math.atan2(y[c], x[c])


# fdlibm's cos on [0, pi/2] (s_cos.c, k_cos.c, k_sin.c, e_rem_pio2.c): the polynomials of
# __kernel_cos and __kernel_sin, and pi/2 in two parts (three within 2^-26 of it)
COS_C1, COS_C2, COS_C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
COS_C4, COS_C5, COS_C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
SIN_S1, SIN_S2, SIN_S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
SIN_S4, SIN_S5, SIN_S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
PIO2_1, PIO2_1T = 1.57079632673412561417e+00, 6.07710050650619224932e-11
PIO2_2, PIO2_2T = 6.07710050630396597660e-11, 2.02226624879595063154e-21


def _high_word_start(high: int) -> float:
    """The smallest non-negative double whose high 32 bits are `high` (fdlibm compares those)."""
    return float(np.array([high << 32], np.int64).view(np.float64)[0])


COS_QUARTER_PI_END = _high_word_start(0x3fe921fb + 1)  # |x| <= pi/4 by fdlibm's test: __kernel_cos
COS_SMALL_END = _high_word_start(0x3fd33333)  # |x| < 0.3: __kernel_cos's plain form
COS_QX_FIXED_FROM = _high_word_start(0x3fe90000 + 1)  # |x| > 0.78125: qx = 0.28125
COS_NEAR_PIO2_FROM = _high_word_start(0x3ff921fb)  # x - pi/2 with pi/2 in three parts


@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _cos_many(x, out, n, bits):
    """out[:n] = cos(x[:n]) for 0 <= x <= pi/2 (the path-distance critic's d), by fdlibm's
    algorithm: __kernel_cos(x, 0) up to pi/4, beyond it -__kernel_sin(y0, y1, 1) of
    x - pi/2 = y0 + y1 (e_rem_pio2.c's first case). Within 1 ulp of the true value, so of the C
    library's too (measured: 1 ulp apart on 3.3 % of uniform values, never more); plain
    arithmetic, the same bits on every CPU, in a loop the compiler vectorises (2 ns a value
    against the C library's 11). `bits`: int64 work space of n (__kernel_cos's qx, x / 4 cut to
    its high word)."""
    xb = x.view(np.int64)
    for c in range(n):
        bits[c] = ((xb[c] >> 32) - 0x00200000) << 32
    quarter = bits.view(np.float64)
    for c in range(n):
        xc = x[c]
        z = xc * xc
        r = z * (COS_C1 + z * (COS_C2 + z * (COS_C3 + z * (COS_C4 + z * (COS_C5 + z * COS_C6)))))
        qx = 0.28125 if xc >= COS_QX_FIXED_FROM else quarter[c]
        plain = 1.0 - (0.5 * z - (z * r - 0.0))
        shifted = (1.0 - qx) - ((0.5 * z - qx) - (z * r - 0.0))
        kernel_cos = plain if xc < COS_SMALL_END else shifted
        near = xc >= COS_NEAR_PIO2_FROM
        zz = xc - PIO2_1
        zz = zz - PIO2_2 if near else zz
        tail = PIO2_2T if near else PIO2_1T
        y0 = zz - tail
        y1 = (zz - y0) - tail
        z2 = y0 * y0
        v = z2 * y0
        r2 = SIN_S2 + z2 * (SIN_S3 + z2 * (SIN_S4 + z2 * (SIN_S5 + z2 * SIN_S6)))
        kernel_sin = y0 - ((z2 * (0.5 * y1 - v * r2) - y1) - v * SIN_S1)
        out[c] = kernel_cos if xc < COS_QUARTER_PI_END else -kernel_sin


@njit(cache=True, no_cpython_wrapper=True)  # called from kernels only
def _wrap_abs_many(angle, out, n):
    """out[:n] = _wrap_abs(angle[:n]): the same floats, in selects the compiler vectorises (where
    |angle + pi| < 4 pi; beyond, _wrap_abs itself)."""
    b = 2 * np.pi
    far = 0
    for c in range(n):
        x = angle[c] + np.pi
        ax = abs(x)
        mod = x if ax < b else (x - b if x > 0 else x + b)
        mod = mod + b if mod < 0 else mod
        far += not ax < 2 * b
        out[c] = abs(mod - np.pi)
    if far:
        for c in range(n):
            if not abs(angle[c] + np.pi) < 2 * b:
                out[c] = _wrap_abs(angle[c])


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
    # two allocations for the candidates' work arrays, not ten (an allocation costs 20-60 ns)
    ints = np.empty((3, n_ok), np.int64)
    chosen_i, chosen_j = ints[0], ints[1]  # the admissible (i, j), in numpy's C order
    cos_bits = ints[2]
    floats = np.empty((5, n_ok))
    c = 0
    for i in range(nv):
        for j in range(nw):
            if admissible[i, j]:
                chosen_i[c] = i
                chosen_j[c] = j
                c += 1
    d0, d1 = gx - sx, gy - sy
    length = math.hypot(d0, d1)
    total, vals = floats[0], floats[1]
    total[:] = 0.0
    vals32 = np.empty(n_ok, np.float32)
    walk, along, direction = 0.0, False, 0.0  # set per term below
    by_w = np.empty(nw)
    bearing = floats[2]  # atan2 of each candidate's end to the goal (the heading critic's), made once
    dy, dx = floats[3], floats[4]
    have_bearing = False
    A = B = C = 0.0
    for t in range(terms.size):
        term, wt = terms[t], weights[t]
        if wt == 0:
            continue
        if term == CLEARANCE:  # float32 term: sum, scale and shift in float32
            for c in range(n_ok):
                vals32[c] = min(gap[chosen_i[c], chosen_j[c]], clear_cap32)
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
        if term == HEADING or (term == PATH_HEADING and not per_w):  # the bearings to the goal, at once
            if not have_bearing:
                for c in range(n_ok):
                    i, j = chosen_i[c], chosen_j[c]
                    dy[c] = gy - np.float64(end_y[i, j])
                    dx[c] = gx - np.float64(end_x[i, j])
                _atan2_many(dy, dx, bearing, n_ok)
                have_bearing = True
        # one loop per kind of term, none branching on the term inside (they vectorise)
        if per_w:
            for c in range(n_ok):
                vals[c] = by_w[chosen_j[c]]
        elif term == VELOCITY:
            for c in range(n_ok):
                vals[c] = v[chosen_i[c]]
        elif term == PATH_DISTANCE:
            if length < 1e-9:
                for c in range(n_ok):
                    i, j = chosen_i[c], chosen_j[c]
                    dx[c] = math.hypot(np.float64(end_x[i, j]) - gx, np.float64(end_y[i, j]) - gy)
            else:
                for c in range(n_ok):
                    i, j = chosen_i[c], chosen_j[c]
                    dx[c] = abs(A * np.float64(end_x[i, j]) + B * np.float64(end_y[i, j]) + C) / length
            # dx, dy: the bearings' work space, free outside their making; cos of d <= pi / 2 only
            for c in range(n_ok):
                dy[c] = dx[c] if dx[c] <= np.pi / 2 else 0.0
            _cos_many(dy, vals, n_ok, cos_bits)
            for c in range(n_ok):
                vals[c] = vals[c] if dx[c] <= np.pi / 2 else 0.0
        else:  # HEADING, or PATH_HEADING towards the goal itself (no segment): pi - |wrap(end heading - bearing)|
            for c in range(n_ok):
                dy[c] = end_theta[chosen_j[c]] - bearing[c]  # dy: free once the bearings are made
            _wrap_abs_many(dy, vals, n_ok)
            for c in range(n_ok):
                vals[c] = np.pi - vals[c]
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
    return chosen_i[best] * nw + chosen_j[best]
