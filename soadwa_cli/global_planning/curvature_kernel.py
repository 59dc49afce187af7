"""numba kernels of the curvature smoother (:mod:`curvature_smoothing`): its Levenberg-Marquardt iteration and its check.

Import this module only when :func:`soadwa_cli.accel.numba_available` says so (it imports numba).
Each kernel fuses what the reference does in a few dozen numpy calls per step, on the same
samples and with the same float operations:

* :func:`state` is ``_Problem.state``: the curve, its derivatives C = B P, C' = D1 P, C'' = D2 P
  at the samples, the speed v = |C'|, the cross product c = x' y'' - y' x'', the curvature gap
  kappa - kappa_t with kappa = |c| / v^3, the exact obstacle distance d and unit normal of
  ``ObstacleFinder`` (both of its branches) and the clearance gap clear_t - d, and the objective

      F = sum e v + w_speed sum e v^2 + sum bb |C''|^2 + w_kappa sum max(0, kappa - kappa_t)^2
          + w_clear sum max(0, clear_t - d)^2.

* :func:`normal_equations` is ``_Problem.system`` followed by ``_Problem.assemble``: the per-span
  gradient J^T r and Gauss-Newton blocks J^T J of the IRLS length rows, the bending rows and the
  active curvature and clearance rows, summed into the gradient and the lower band (8 rows) of
  the variables lo..hi-1.

* :func:`curve` and :func:`max_vertex_curvature` serve the exact check of a result: the sampled
  curve of ``bspline.evaluate`` and the largest discrete curvature of ``metrics.vertex_turns``.

Every element-wise expression is written in the reference's operation order, and the sums run
in the reference's order: a span's smooth rows as ``np.add.reduceat`` sums them (the first sample
plus numpy's pairwise sum of the others), its penalty rows after them (the curvature ones first,
each in sample order, as ``np.add.at`` adds them), the band span by span (``np.bincount``). So
the normal equations of a given state are the reference's floats. Two places differ in the last
bits, because the reference leaves them to BLAS, whose order depends on the CPU and its thread
count: the 4-term products C = B P (BLAS gemm, with fused multiply-adds on this machine) and the
objective's five dot products; here both are plain sums in index order. They only move the
iterates by ulps and F decides nothing closer than that: the tests check that the smoother takes
the reference's decisions (status, number of steps) and ends at the same curve to 1e-9 (about
1e-12 on the bundled and Table 1 maps). No BLAS is called here, so no BLAS threads start.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source

from soadwa_cli.global_planning.bspline_kernel import _points_clearance_runs, _seg_from_ends
from soadwa_cli.grids.geometry_kernel import _border_distance, _box_distance


@njit(cache=True)
def _near_corner(flat, width, pad, lim, gw, gh, res, ox, oy, x, y, dist, nx, ny):
    """ObstacleFinder._near_corner for one point (reach below half a cell): the squares of the
    three cells towards the point's nearest cell corner. Returns (dist, nx, ny)."""
    h = res / 2
    u = (x - ox) / res
    v = (y - oy) / res
    cx = min(max(np.int64(math.floor(u + 0.5)), -lim), gw + lim - 1)
    cy = min(max(np.int64(math.floor(v + 0.5)), -lim), gh + lim - 1)
    fx = (u - cx) * res
    fy = (v - cy) * res
    sx = -1 if fx < 0 else 1
    sy = -1 if fy < 0 else 1
    base = (cy + pad) * width + cx + pad
    own = flat[base]
    ex = h - abs(fx)
    ey = h - abs(fy)
    d_x = ex if flat[base + sx] else np.inf
    d_y = ey if flat[base + sy * width] else np.inf
    d_d = math.hypot(ex, ey) if flat[base + sy * width + sx] else np.inf
    d = min(min(d_x, d_y), d_d)
    if own:
        d = 0.0
    if not d < dist:
        return dist, nx, ny
    if own:
        a, b = fx, fy
    elif d == d_x:
        a, b = -sx * 1.0, 0.0
    elif d == d_y:
        a, b = 0.0, -sy * 1.0
    else:
        a, b = -sx * ex, -sy * ey
    norm = math.hypot(a, b)
    if norm <= 1e-12:
        return d, 1.0, 0.0
    return d, a / norm, b / norm


@njit(cache=True)
def _window(flat, width, pad, lim, gw, gh, res, ox, oy, R, W, x, y, dist, nx, ny):
    """ObstacleFinder.__call__ for one point: the nearest occupied square of the W x W cells that
    can lie within reach, if nearer than the border. Returns (dist, nx, ny)."""
    u = (x - ox) / res
    v = (y - oy) / res
    cx0 = min(max(np.int64(math.ceil(u - 0.5 - R)), -lim), gw - 1)
    cy0 = min(max(np.int64(math.ceil(v - 0.5 - R)), -lim), gh - 1)
    base = (cy0 + pad) * width + cx0 + pad
    half = res / 2
    best = np.inf
    bx = 0.0
    by = 0.0
    bsx = 0.0
    bsy = 0.0
    hit = False
    for i in range(W):  # window order of the reference: wy = i, wx = j
        for j in range(W):
            if not flat[base + i * width + j]:
                continue
            sx = (cx0 + j) * res + ox
            sy = (cy0 + i) * res + oy
            dx = x - min(max(x, sx - half), sx + half)
            dy = y - min(max(y, sy - half), sy + half)
            d = math.hypot(dx, dy)
            if not hit or d < best:  # argmin: the first of equal distances
                best, bx, by, bsx, bsy = d, dx, dy, sx, sy
                hit = True
    if not hit or not best < dist:
        return dist, nx, ny
    if best <= 1e-12:  # inside a square: push away from its centre
        bx = x - bsx
        by = y - bsy
    norm = max(math.hypot(bx, by), 1e-12)
    return best, bx / norm, by / norm


@njit(cache=True)
def state(P, span, B, D1, D2, e, bb, w_speed, kappa_t, clear_t, w_clear, w_kappa,
          flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin, ymax):
    """``_Problem.state`` at the control points P (n, 2) over the samples (span, basis rows B, D1,
    D2, weights e, bb): (cost, C, d1, d2, v, v2, c, over, kgap, short, gap, normal)."""
    N = len(span)
    C = np.empty((N, 2))
    d1 = np.empty((N, 2))
    d2 = np.empty((N, 2))
    v = np.empty(N)
    v2 = np.empty(N)
    c = np.empty(N)
    over = np.empty(N)
    kgap = np.empty(N)
    short = np.empty(N)
    gap = np.empty(N)
    normal = np.empty((N, 2))
    cost = state_into(P, span, B, D1, D2, e, bb, w_speed, kappa_t, clear_t, w_clear, w_kappa,
                      flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin, ymax,
                      C, d1, d2, v, v2, c, over, kgap, short, gap, normal)
    return cost, C, d1, d2, v, v2, c, over, kgap, short, gap, normal


@njit(cache=True, inline="always")
def border_wall(x, y, xmin, xmax, ymin, ymax, reach):
    """The nearest wall of the map's border from (x, y): (distance capped at reach, its inward
    normal nx, ny); of equal walls the first of left, right, bottom, top (numpy's argmin)."""
    wd = x - xmin
    nx, ny = 1.0, 0.0
    if xmax - x < wd:
        wd, nx, ny = xmax - x, -1.0, 0.0
    if y - ymin < wd:
        wd, nx, ny = y - ymin, 0.0, 1.0
    if ymax - y < wd:
        wd, nx, ny = ymax - y, 0.0, -1.0
    return min(max(wd, 0.0), reach), nx, ny


@njit(cache=True)
def state_into(P, span, B, D1, D2, e, bb, w_speed, kappa_t, clear_t, w_clear, w_kappa,
               flat, width, pad, lim, gw, gh, res, ox, oy, R, W, reach, xmin, xmax, ymin, ymax,
               C, d1, d2, v, v2, c, over, kgap, short, gap, normal):
    """:func:`state` into the given arrays (N rows each); returns the cost."""
    N = len(span)
    s_v = 0.0
    s_v2 = 0.0
    s_bend = 0.0
    s_over = 0.0
    s_short = 0.0
    near = R < 0.5
    for i in range(N):
        s = span[i]
        for d in range(2):
            a0 = B[i, 0] * P[s, d] + B[i, 1] * P[s + 1, d] + B[i, 2] * P[s + 2, d] + B[i, 3] * P[s + 3, d]
            a1 = D1[i, 0] * P[s, d] + D1[i, 1] * P[s + 1, d] + D1[i, 2] * P[s + 2, d] + D1[i, 3] * P[s + 3, d]
            a2 = D2[i, 0] * P[s, d] + D2[i, 1] * P[s + 1, d] + D2[i, 2] * P[s + 2, d] + D2[i, 3] * P[s + 3, d]
            C[i, d] = a0
            d1[i, d] = a1
            d2[i, d] = a2
        xp, yp, xpp, ypp = d1[i, 0], d1[i, 1], d2[i, 0], d2[i, 1]
        q = max(xp * xp + yp * yp, 1e-18)
        r = math.sqrt(q)
        cr = xp * ypp - yp * xpp
        kappa = abs(cr) / (q * r)
        v2[i] = q
        v[i] = r
        c[i] = cr
        kg = kappa - kappa_t
        kgap[i] = kg
        ov = max(kg, 0.0)
        over[i] = ov
        # the distance: the nearest border wall first (argmin: the first of equal walls)
        x, y = C[i, 0], C[i, 1]
        dist, nx, ny = border_wall(x, y, xmin, xmax, ymin, ymax, reach)
        if near:
            dist, nx, ny = _near_corner(flat, width, pad, lim, gw, gh, res, ox, oy, x, y, dist, nx, ny)
        else:
            dist, nx, ny = _window(flat, width, pad, lim, gw, gh, res, ox, oy, R, W, x, y, dist, nx, ny)
        normal[i, 0] = nx
        normal[i, 1] = ny
        gp = clear_t - dist
        gap[i] = gp
        sh = max(gp, 0.0)
        short[i] = sh
        s_v += e[i] * r
        s_v2 += e[i] * q
        s_bend += bb[i] * (xpp * xpp + ypp * ypp)
        s_over += ov * ov
        s_short += sh * sh
    return s_v + w_speed * s_v2 + s_bend + w_kappa * s_over + w_clear * s_short


MAX_SPAN_SAMPLES = 129  # normal_equations sums at most this many samples of a span (see _span_sums)


@njit(cache=True, inline='always')
def _span_sums(T, cnt, out):
    """out[j] = T[0, j] + the pairwise sum of T[1:cnt, j], which is what ``np.add.reduceat`` gives
    for a span's rows: numpy's ``DOUBLE_pairwise_sum`` of n = cnt - 1 terms, sequential from -0.0
    below 8 terms, else 8 accumulators combined as a tree and the remainder added in order. Above
    128 terms numpy halves the run first; the caller never passes that many
    (``cnt <= MAX_SPAN_SAMPLES``)."""
    n = cnt - 1
    for j in range(T.shape[1]):
        if n < 8:
            res = -0.0
            for i in range(1, cnt):
                res += T[i, j]
        else:
            r0, r1, r2, r3 = T[1, j], T[2, j], T[3, j], T[4, j]
            r4, r5, r6, r7 = T[5, j], T[6, j], T[7, j], T[8, j]
            i = 8
            while i < n - n % 8:
                k = 1 + i
                r0 += T[k, j]
                r1 += T[k + 1, j]
                r2 += T[k + 2, j]
                r3 += T[k + 3, j]
                r4 += T[k + 4, j]
                r5 += T[k + 5, j]
                r6 += T[k + 6, j]
                r7 += T[k + 7, j]
                i += 8
            res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
            while i < n:
                res += T[1 + i, j]
                i += 1
        out[j] = T[0, j] + res


@njit(cache=True)
def normal_equations(span, B, D1, D2, e, bb, w_speed, sk, sc, d1, d2, v, v2, c, kgap, gap, normal, lo, hi):
    """``_Problem.assemble(*_Problem.system(S), lo, hi)``: the gradient (hi - lo,) and the lower
    band (8, hi - lo) of J^T J over the variables lo..hi-1 (x, y interleaved).

    Span by span (the samples are sorted by span): the smooth rows' block, summed like
    ``np.add.reduceat`` (the span's first sample plus the pairwise sum of the others); then its
    curvature rows and its clearance rows, each in sample order (the reference adds all curvature
    rows before all clearance rows, which is the same order within each span); then the block goes
    into the band, as the reference's bincount adds it (lower triangle, row by row)."""
    N = len(span)
    base = 2 * span[0]
    size = 2 * span[N - 1] + 8 - base
    g = np.zeros(size)
    band = np.zeros((8, size))
    normal_into(span, B, D1, D2, e, bb, w_speed, sk, sc, d1, d2, v, v2, c, kgap, gap, normal, g, band)
    return g[lo - base:hi - base].copy(), band[:, lo - base:hi - base].copy()


@njit(cache=True)
def normal_into(span, B, D1, D2, e, bb, w_speed, sk, sc, d1, d2, v, v2, c, kgap, gap, normal, g, band):
    """:func:`normal_equations` added into the zeroed gradient g (size,) and band (8, size) of all
    the variables from 2 span[0] on (size = 2 (span[-1] - span[0]) + 8)."""
    N = len(span)
    base = 2 * span[0]
    longest = 0
    i0 = 0
    while i0 < N:
        i1 = i0 + 1
        while i1 < N and span[i1] == span[i0]:
            i1 += 1
        longest = max(longest, i1 - i0)
        i0 = i1
    T = np.empty((longest, 18))  # per sample: gx (4), gy (4), lower triangle of H (10)
    sums = np.empty(18)
    gs = np.empty(8)
    A = np.zeros((8, 8))
    J = np.empty(8)
    i0 = 0
    while i0 < N:
        i1 = i0 + 1
        while i1 < N and span[i1] == span[i0]:
            i1 += 1
        cnt = i1 - i0
        for t in range(cnt):
            i = i0 + t
            a = e[i] / (2 * v[i]) + w_speed * e[i]  # squared row weight of C'
            ax = a * d1[i, 0]
            ay = a * d1[i, 1]
            bx = bb[i] * d2[i, 0]
            by = bb[i] * d2[i, 1]
            h = 8
            for k in range(4):
                T[t, k] = ax * D1[i, k] + bx * D2[i, k]
                T[t, 4 + k] = ay * D1[i, k] + by * D2[i, k]
                for m in range(k + 1):
                    T[t, h] = a * (D1[i, k] * D1[i, m]) + bb[i] * (D2[i, k] * D2[i, m])
                    h += 1
        _span_sums(T, cnt, sums)
        A[:, :] = 0.0
        h = 8
        for k in range(4):
            gs[2 * k] = sums[k]
            gs[2 * k + 1] = sums[4 + k]
            for m in range(k + 1):
                A[2 * k, 2 * m] = sums[h]
                A[2 * k + 1, 2 * m + 1] = sums[h]
                h += 1
        for kind in range(2):  # the curvature rows, then the clearance rows, each in sample order
            for i in range(i0, i1):
                if kind == 0:  # sqrt(w_kappa) (kappa - kappa_t)
                    if not kgap[i] > 0:
                        continue
                    xp, yp, xpp, ypp, cr = d1[i, 0], d1[i, 1], d2[i, 0], d2[i, 1], c[i]
                    q, r = v2[i], v[i]
                    v3 = q * r
                    v5 = q * q * r
                    sgn = np.sign(cr)
                    ac = abs(cr)
                    f1x = sgn * ypp / v3 - 3 * ac * xp / v5
                    f2x = -sgn * yp / v3
                    f1y = -sgn * xpp / v3 - 3 * ac * yp / v5
                    f2y = sgn * xp / v3
                    for k in range(4):
                        J[2 * k] = sk * (f1x * D1[i, k] + f2x * D2[i, k])
                        J[2 * k + 1] = sk * (f1y * D1[i, k] + f2y * D2[i, k])
                    res = sk * kgap[i]
                else:  # sqrt(w_clear) (clear_t - d); dd/dC is the unit normal
                    if not gap[i] > 0:
                        continue
                    fx = -sc * normal[i, 0]
                    fy = -sc * normal[i, 1]
                    for k in range(4):
                        J[2 * k] = fx * B[i, k]
                        J[2 * k + 1] = fy * B[i, k]
                    res = sc * gap[i]
                for k in range(8):  # the row into the span's gradient and block (lower triangle)
                    gs[k] += J[k] * res
                    for m in range(k + 1):
                        A[k, m] += J[k] * J[m]
        at = 2 * span[i0] - base
        for k in range(8):
            g[at + k] += gs[k]
        for k in range(8):  # tril_indices(8) order: (0,0), (1,0), (1,1), (2,0), ...
            for m in range(k + 1):
                band[k - m, at + m] += A[k, m]
        i0 = i1


@njit(cache=True)
def curve(P, bases, m):
    """``bspline.evaluate(P, 1 / m)``: m samples per span at w = 0, 1/m, ..., (m-1)/m and the end
    point, each ((B0 P_j + B1 P_j+1) + B2 P_j+2) + B3 P_j+3 as ``bspline.spans_curve`` sums it;
    `bases` (64, m, 4) holds the span basis of each span type left * 8 + right."""
    n_spans = P.shape[0] - 3
    out = np.empty((n_spans * m + 1, 2))
    for j in range(n_spans):
        kind = min(j, 3) * 8 + min(n_spans - j, 4)
        for t in range(m):
            for d in range(2):
                out[j * m + t, d] = (bases[kind, t, 0] * P[j, d] + bases[kind, t, 1] * P[j + 1, d]
                                     + bases[kind, t, 2] * P[j + 2, d] + bases[kind, t, 3] * P[j + 3, d])
    out[n_spans * m, 0] = P[n_spans + 2, 0]
    out[n_spans * m, 1] = P[n_spans + 2, 1]
    return out


@njit(cache=True)
def curve_clearance(occ, width, height, res, ox, oy, bounds, curve, reach, radius):
    """``bspline.curve_clearance(grid, curve, radius, reach=reach)``: the sample clearances capped
    at `reach` (``kernels._points_clearance_runs``: consecutive samples in one cell share the look-up
    of their window) and each segment's clearance from its ends, exact below `radius`
    (``kernels._seg_from_ends``); the reference's floats."""
    n = curve.shape[0]
    k = min(int(math.ceil(reach / res + 0.5 + 1e-9)), max(width, height))
    buf = np.empty(((2 * k + 1) ** 2, 2), np.int64)
    ends = np.empty(n)
    _points_clearance_runs(occ, width, height, res, ox, oy, bounds, curve, n, reach, ends, buf)
    clear = np.empty(n - 1)
    for i in range(n - 1):
        clear[i] = _seg_from_ends(occ, width, height, res, ox, oy, bounds, curve[i, 0], curve[i, 1],
                                  curve[i + 1, 0], curve[i + 1, 1], ends[i], ends[i + 1], radius)
    return clear


@njit(cache=True, inline="always")
def _point_clear(occ, width, height, res, ox, oy, bounds, x, y, reach, k, buf, run):
    """The capped point clearance of ``kernels._points_clearance_runs`` for one point (the same
    float); `run` (3 ints: the cell of the window in `buf` and its number of occupied cells) is
    kept between calls, so consecutive points in one cell share the window's look-up."""
    cx0 = int(math.floor((x - ox) / res + 0.5))
    cy0 = int(math.floor((y - oy) / res + 0.5))
    if cx0 != run[0] or cy0 != run[1]:
        run[0] = cx0
        run[1] = cy0
        n_occ = 0
        for gy in range(max(cy0 - k, 0), min(cy0 + k, height - 1) + 1):
            for gx in range(max(cx0 - k, 0), min(cx0 + k, width - 1) + 1):
                if occ[gy * width + gx]:
                    buf[n_occ, 0] = gx
                    buf[n_occ, 1] = gy
                    n_occ += 1
        run[2] = n_occ
    d = min(_border_distance(x, y, bounds[0], bounds[1], bounds[2], bounds[3]), reach)
    half = res / 2
    for s in range(run[2]):
        e = _box_distance(x, y, buf[s, 0] * res + ox, buf[s, 1] * res + oy, half)
        if e < d:
            d = e
    return d


_BOUND_SLACK = 1e-9  # m: covers the rounding of a clearance and of a distance (coordinates up to 10^6 m) in a Lipschitz bound


@njit(cache=True)
def curve_clearance_below(occ, width, height, res, ox, oy, bounds, curve, reach, radius, theta):
    """:func:`curve_clearance` where it is below `theta` (the same floats), a lower bound of it
    that is >= `theta` elsewhere: min(out, theta) == min(curve_clearance(...), theta) exactly.

    The capped point clearance p is 1-Lipschitz (the distance to a set is, and so is its minimum
    with `reach`), so a sample i at distance s from a sample a whose p_a is known has
    p_i >= p_a - s. Walking along the curve, a sample within p_a - theta of the last exactly
    computed one (the anchor a) gets the bound theta; any other is computed exactly and becomes
    the anchor. A segment whose end values l_a, l_b (exact or bounds) are both >= `theta` with
    |ab| <= l_a + l_b - 2 `radius` has the clearance min(p_a, p_b) >= min(l_a, l_b) >= `theta`
    (``segment_clearance_from_ends``: its lower bound (p_a + p_b - |ab|) / 2 is >= `radius`), which
    it reports; any other segment gets its ends computed exactly and the reference's value
    (``kernels._seg_from_ends``). The tests compare squared lengths with a slack for
    rounding (no square roots): 1e-9 m."""
    n = curve.shape[0]
    k = min(int(math.ceil(reach / res + 0.5 + 1e-9)), max(width, height))
    buf = np.empty(((2 * k + 1) ** 2, 2), np.int64)
    run = np.array([-(1 << 40), -(1 << 40), 0], np.int64)
    exact = np.zeros(n, np.bool_)
    p = np.empty(n)  # the exact clearance, or theta, a lower bound of it (exact[i] False)
    ax = 0.0
    ay = 0.0
    room2 = -1.0  # (p_a - theta - slack)^2 of the anchor, -1 when it proves nothing
    for i in range(n):
        dx = curve[i, 0] - ax
        dy = curve[i, 1] - ay
        if dx * dx + dy * dy <= room2:
            p[i] = theta
            continue
        ax = curve[i, 0]
        ay = curve[i, 1]
        p[i] = _point_clear(occ, width, height, res, ox, oy, bounds, ax, ay, reach, k, buf, run)
        exact[i] = True
        room = p[i] - theta - _BOUND_SLACK
        room2 = room * room if room > 0 else -1.0
    clear = np.empty(n - 1)
    for i in range(n - 1):
        la = p[i]
        lb = p[i + 1]
        room = la + lb - 2 * radius - _BOUND_SLACK
        if la >= theta and lb >= theta and room > 0:
            dx = curve[i + 1, 0] - curve[i, 0]
            dy = curve[i + 1, 1] - curve[i, 1]
            if dx * dx + dy * dy <= room * room:
                clear[i] = min(la, lb)
                continue
        for j in (i, i + 1):
            if not exact[j]:
                p[j] = _point_clear(occ, width, height, res, ox, oy, bounds, curve[j, 0], curve[j, 1], reach, k,
                                    buf, run)
                exact[j] = True
        clear[i] = _seg_from_ends(occ, width, height, res, ox, oy, bounds, curve[i, 0], curve[i, 1],
                                  curve[i + 1, 0], curve[i + 1, 1], p[i], p[i + 1], radius)
    return clear


@njit(cache=True)
def _turn(dh, close_pi):
    """metrics.vertex_turns' turn of a heading change dh: angle(exp(i dh)) = atan2(sin dh, cos dh),
    and pi for a value within `close_pi` of -pi."""
    turn = math.atan2(math.sin(dh), math.cos(dh))
    if abs(turn - (-math.pi)) <= close_pi:
        turn = math.pi
    return turn


@njit(cache=True)
def _exact_kappa(curve, a, b, c, corner, close_pi):
    """vertex_turns' curvature at the vertex b between the kept points a and c."""
    l1 = math.hypot(curve[b, 0] - curve[a, 0], curve[b, 1] - curve[a, 1])
    l2 = math.hypot(curve[c, 0] - curve[b, 0], curve[c, 1] - curve[b, 1])
    h1 = math.atan2(curve[b, 1] - curve[a, 1], curve[b, 0] - curve[a, 0])
    h2 = math.atan2(curve[c, 1] - curve[b, 1], curve[c, 0] - curve[b, 0])
    turn = abs(_turn(h2 - h1, close_pi))
    if turn > corner:
        return np.inf
    return turn / ((l1 + l2) / 2)


@njit(cache=True)
def max_vertex_curvature(curve, min_segment, corner, close_pi):
    """The largest discrete curvature of ``metrics.vertex_turns(curve, thresholds)`` (0 with fewer
    than 3 vertices), within the kernels' contract (the arc tangents are the C library's, numpy's
    may be SIMD code, 1 ulp apart): the points closer than `min_segment` to the last one kept
    dropped (the last point always ends the path); at each interior vertex the heading change
    wrapped to (-pi, pi] as angle(exp(i dh)) = atan2(sin dh, cos dh) (|turn + pi| <= `close_pi`
    counts as pi), over the mean of the two segment lengths; inf where |turn| > `corner` (rad).

    The exact value takes two arc tangents, a sine, a cosine and two hypot per vertex; most
    vertices cannot hold the maximum, which bounds show without them: a step is surely kept or
    dropped when its squared length is off min_segment^2 by a relative 1e-6 (else hypot decides),
    and with s = |u x v| / (|u| |v|) for the legs u, v (the sine of the turn theta when u . v > 0)
    s <= theta <= s corner / sin(corner) below the corner angle, up to 1e-12 of rounding. Only the vertices whose upper bound reaches the largest lower bound (or whose turn
    the bounds cannot place against the corner angle) get the exact value."""
    n = curve.shape[0]
    keep = np.empty(n, np.int64)
    cnt = 1
    keep[0] = 0
    last = 0
    lo2 = (min_segment * (1 - 1e-6)) ** 2
    hi2 = (min_segment * (1 + 1e-6)) ** 2
    for i in range(1, n):
        dx = curve[i, 0] - curve[last, 0]
        dy = curve[i, 1] - curve[last, 1]
        q = dx * dx + dy * dy
        if q < lo2:
            continue
        if q <= hi2 and math.hypot(dx, dy) < min_segment:
            continue
        keep[cnt] = i
        cnt += 1
        last = i
    if cnt > 1 and keep[cnt - 1] != n - 1:  # the goal replaces the last point kept
        keep[cnt - 1] = n - 1
    if cnt < 3:
        return 0.0
    m = cnt - 2  # interior vertices
    lower = np.empty(m)
    upper = np.empty(m)
    best_lower = 0.0
    s_corner = math.sin(corner)
    # theta / sin(theta) grows on (0, pi/2): below the corner angle, theta <= s corner / sin(corner)
    grow = corner / s_corner if 0.0 < corner < 1.5 else np.inf
    for v in range(m):
        a, b, c = keep[v], keep[v + 1], keep[v + 2]
        ux = curve[b, 0] - curve[a, 0]
        uy = curve[b, 1] - curve[a, 1]
        wx = curve[c, 0] - curve[b, 0]
        wy = curve[c, 1] - curve[b, 1]
        lu = math.sqrt(ux * ux + uy * uy)
        lw = math.sqrt(wx * wx + wy * wy)
        s = abs(ux * wy - uy * wx) / (lu * lw)
        mean = (lu + lw) / 2
        if ux * wx + uy * wy <= 0 or s >= s_corner * (1 - 1e-9) or grow == np.inf:  # wide, or near the corner
            lower[v] = -1.0  # exact below
            upper[v] = np.inf
            continue
        lower[v] = (s - 1e-12) / mean * (1 - 1e-9)
        upper[v] = (grow * s + 1e-12) / mean * (1 + 1e-9)
        best_lower = max(best_lower, lower[v])
    kmax = -np.inf
    for v in range(m):
        if upper[v] >= best_lower:
            kmax = max(kmax, _exact_kappa(curve, keep[v], keep[v + 1], keep[v + 2], corner, close_pi))
    return kmax
