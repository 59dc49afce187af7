"""numba kernel of the article's corner-hugging B-spline (the reference:
:func:`soadwa_cli.global_planning.bspline.smooth_path`), with the same floats at every step.
"""

from __future__ import annotations

import math

import numpy as np
from soadwa_cli.kernel_cache import njit  # numba's, its cache keyed by every kernel's source
from soadwa_cli.grids.geometry_kernel import _border_distance, _box_distance, segment_clearance


# ----------------------------------------------------------------------------- the article's B-spline
#
# :func:`smooth_bspline` is :func:`soadwa_cli.global_planning.bspline.smooth_path` (the corner-hugging
# loop over an ``IncrementalCurve``) in one kernel, with the same floats at every step: the control
# polygon of ``hug_polygon``, the span samples of ``spans_curve`` (the same basis tables and the same
# order of products and sums), the point and segment clearances of ``geometry``, the bound of
# ``segment_clearance_from_ends``, ``nearest_leg`` and the choice of the corner. Spans whose control
# points and type did not change keep their values, as in ``IncrementalCurve``; a span keeps only its
# first and last sample and the smallest clearance of its segments, not all its samples (the curve is
# evaluated once at the end, by ``bspline.evaluate``). With a cost grid a span also keeps the highest
# cell cost of its samples and the first sample with it (``IncrementalCurve.worst_cost``).

@njit(cache=True)
def _hug_polygon(K, nk, hug, hug_gap, P, used_in, used_out):
    """``bspline.hug_polygon`` of the first nk key points: writes P and the hugs used; returns len(P)."""
    count = 0
    for i in range(nk):
        used_in[i] = np.nan
        used_out[i] = np.nan
    for i in range(nk):
        hugged = 0 < i < nk - 1 and not np.isnan(hug[i])
        if not hugged:
            P[count, 0] = K[i, 0]
            P[count, 1] = K[i, 1]
            count += 1
            continue
        # the leg before i (from i - 1) and after i (to i + 1)
        s_in = 0.0
        s_out = 0.0
        for leg in range(2):
            a = i - 1 + leg
            dx = K[a + 1, 0] - K[a, 0]
            dy = K[a + 1, 1] - K[a, 1]
            length = math.hypot(dx, dy)
            want_out = hug[a] if (0 < a < nk - 1 and not np.isnan(hug[a])) else 0.0
            want_in = hug[a + 1] if (0 < a + 1 < nk - 1 and not np.isnan(hug[a + 1])) else 0.0
            cap = max(length * (1.0 - hug_gap), 0.0)
            half = cap / 2
            if leg == 0:
                s_in = max(min(want_in, max(half, cap - want_out)), 0.0)
                ex_in = dx / length if length > 0 else 0.0
                ey_in = dy / length if length > 0 else 0.0
            else:
                s_out = max(min(want_out, max(half, cap - want_in)), 0.0)
                ex_out = dx / length if length > 0 else 0.0
                ey_out = dy / length if length > 0 else 0.0
        P[count, 0] = K[i, 0] - s_in * ex_in
        P[count, 1] = K[i, 1] - s_in * ey_in
        P[count + 1, 0] = K[i, 0]
        P[count + 1, 1] = K[i, 1]
        P[count + 2, 0] = K[i, 0] + s_out * ex_out
        P[count + 2, 1] = K[i, 1] + s_out * ey_out
        used_in[i] = s_in
        used_out[i] = s_out
        count += 3
    return count


@njit(cache=True, inline="always")
def _span_kind(j, n_spans):
    return min(j, 3) * 8 + min(n_spans - j, 4)


@njit(cache=True, inline="always")
def _sample(P, j, k, B):
    """Sample k of span j, from its basis table B (m, 4): the floats of ``bspline.spans_curve``."""
    x = B[k, 0] * P[j, 0]
    y = B[k, 0] * P[j, 1]
    x = x + B[k, 1] * P[j + 1, 0]
    y = y + B[k, 1] * P[j + 1, 1]
    x = x + B[k, 2] * P[j + 2, 0]
    y = y + B[k, 2] * P[j + 2, 1]
    x = x + B[k, 3] * P[j + 3, 0]
    y = y + B[k, 3] * P[j + 3, 1]
    return x, y


@njit(cache=True)
def _points_clearance_runs(occ, width, height, res, ox, oy, bounds, pts, count, reach, out, buf):
    """:func:`point_clearance` of pts[:count] (the same floats); consecutive points in one cell
    share one look-up of their window's occupied cells (buf: scratch of (2k+1)^2 x 2 ints)."""
    k = min(int(math.ceil(reach / res + 0.5 + 1e-9)), max(width, height))
    half = res / 2
    run_x = -(1 << 40)
    run_y = -(1 << 40)
    n_occ = 0
    for i in range(count):
        x = pts[i, 0]
        y = pts[i, 1]
        cx0 = int(math.floor((x - ox) / res + 0.5))
        cy0 = int(math.floor((y - oy) / res + 0.5))
        if cx0 != run_x or cy0 != run_y:
            run_x, run_y = cx0, cy0
            n_occ = 0
            for gy in range(max(cy0 - k, 0), min(cy0 + k, height - 1) + 1):
                for gx in range(max(cx0 - k, 0), min(cx0 + k, width - 1) + 1):
                    if occ[gy * width + gx]:
                        buf[n_occ, 0] = gx
                        buf[n_occ, 1] = gy
                        n_occ += 1
        d = min(_border_distance(x, y, bounds[0], bounds[1], bounds[2], bounds[3]), reach)
        for s in range(n_occ):
            e = _box_distance(x, y, buf[s, 0] * res + ox, buf[s, 1] * res + oy, half)
            if e < d:
                d = e
        out[i] = d


@njit(cache=True, inline="always")
def _point_cost(costs, width, height, res, ox, oy, x, y):
    """``cost_rule.cell_costs`` of one point: costs[cy * width + cx] of its cell
    (cx = floor((x - ox) / res + 1/2), likewise cy), -1 off the map."""
    cx = int(math.floor((x - ox) / res + 0.5))
    cy = int(math.floor((y - oy) / res + 0.5))
    if cx < 0 or cx >= width or cy < 0 or cy >= height:
        return -1
    return np.int64(costs[cy * width + cx])


@njit(cache=True, inline="always")
def _seg_from_ends(occ, width, height, res, ox, oy, bounds, ax, ay, bx, by, ca, cb, radius):
    """``bspline.segment_clearance_from_ends`` of one segment."""
    seg_len = math.hypot(bx - ax, by - ay)
    lower = (ca + cb - seg_len) / 2
    if lower < radius:
        return segment_clearance(occ, width, height, res, ox, oy, bounds, ax, ay, bx, by, radius + res, -1.0)
    return min(ca, cb)


@njit(cache=True)
def smooth_bspline(keys_in, occ, width, height, res, ox, oy, bounds, radius, bases, insert_fraction, shrink,
                   budget, hug_gap, min_hug, corner_reach, costs, limit):
    """``bspline.smooth_path`` (see the section comment). Returns (status, P, insertions, lowest,
    reason, worst): status 0 smoothed, 1 failed; reason 0 none, 1 budget spent, 2 too few key points,
    3 every corner fully hugged; worst the highest cell cost of a sample (-1 without costs). `bases`
    is (64, m, 4): the basis table of each span kind (left * 8 + right, ``bspline.span_types``).
    `costs` (uint8, y * width + x; empty: no cost rule) with `limit`: a sample in a cell costing more
    than `limit` is fixed like a collision once the curve is clear of obstacles."""
    m = bases.shape[1]
    reach = radius + res
    nk = keys_in.shape[0]
    cap_k = nk + budget + 2
    K = np.empty((cap_k, 2))
    K[:nk] = keys_in
    hug = np.full(cap_k, np.nan)
    cap_p = 3 * cap_k + 4
    P = np.empty((cap_p, 2))
    old = np.empty((cap_p, 2))
    n_old_p = -1
    used_in = np.empty(cap_k)
    used_out = np.empty(cap_k)
    cap_s = cap_p
    fmin = np.empty(cap_s)  # smallest clearance of segments 0..m-2 of the span
    fk = np.empty(cap_s, np.int64)
    last = np.empty(cap_s)  # clearance of its last segment (to the next span's first sample)
    first_pt = np.empty((cap_s, 2))
    first_pc = np.empty(cap_s)
    last_pt = np.empty((cap_s, 2))
    last_pc = np.empty(cap_s)
    with_costs = costs.shape[0] > 0
    cmax = np.full(cap_s, -1, np.int64)  # highest cell cost of the span's samples
    ck = np.zeros(cap_s, np.int64)  # its first sample
    kwin = min(int(math.ceil(reach / res + 0.5 + 1e-9)), max(width, height))
    buf = np.empty(((2 * kwin + 1) ** 2, 2), np.int64)
    spts = np.empty((m, 2))
    spc = np.empty(m)
    end_clear = 0.0
    insertions = 0
    while True:
        n_p = _hug_polygon(K, nk, hug, hug_gap, P, used_in, used_out)
        n_spans = n_p - 3
        # -- IncrementalCurve.update
        pre = 0
        suf = 0
        if n_old_p >= 0:
            n_old = n_old_p - 3
            n = min(n_p, n_old_p)
            same_head = n
            for i in range(n):
                if P[i, 0] != old[i, 0] or P[i, 1] != old[i, 1]:
                    same_head = i
                    break
            pre = max(0, min(same_head - 3, n_spans - 3 - 1, n_old - 3 - 1))
            same_tail = n
            for t in range(n):
                if P[n_p - 1 - t, 0] != old[n_old_p - 1 - t, 0] or P[n_p - 1 - t, 1] != old[n_old_p - 1 - t, 1]:
                    same_tail = t
                    break
            suf = max(0, min(same_tail - 3, n_spans - pre - 3, n_old - pre - 3))
            if same_head == n and same_tail == n and n_p == n_old_p:
                pre, suf = n_spans, 0
            # move the suffix spans to their new indices
            shift = n_spans - n_old
            if shift > 0:
                rng = range(suf - 1, -1, -1)
            else:
                rng = range(suf)
            for t in rng:
                a = n_old - suf + t
                b = n_spans - suf + t
                fmin[b] = fmin[a]
                fk[b] = fk[a]
                last[b] = last[a]
                first_pt[b, 0] = first_pt[a, 0]
                first_pt[b, 1] = first_pt[a, 1]
                first_pc[b] = first_pc[a]
                last_pt[b, 0] = last_pt[a, 0]
                last_pt[b, 1] = last_pt[a, 1]
                last_pc[b] = last_pc[a]
                cmax[b] = cmax[a]
                ck[b] = ck[a]
        else:
            ep = np.empty((1, 2))
            ep[0, 0] = P[n_p - 1, 0]
            ep[0, 1] = P[n_p - 1, 1]
            eo = np.empty(1)
            _points_clearance_runs(occ, width, height, res, ox, oy, bounds, ep, 1, reach, eo, buf)
            end_clear = eo[0]
        lo_new = pre
        hi_new = n_spans - suf
        if hi_new > lo_new:
            for j in range(lo_new, hi_new):
                B = bases[_span_kind(j, n_spans)]
                for k in range(m):
                    x, y = _sample(P, j, k, B)
                    spts[k, 0] = x
                    spts[k, 1] = y
                _points_clearance_runs(occ, width, height, res, ox, oy, bounds, spts, m, reach, spc, buf)
                best = np.inf
                bk = 0
                for k in range(m - 1):
                    c = _seg_from_ends(occ, width, height, res, ox, oy, bounds, spts[k, 0], spts[k, 1],
                                       spts[k + 1, 0], spts[k + 1, 1], spc[k], spc[k + 1], radius)
                    if c < best:
                        best = c
                        bk = k
                fmin[j] = best
                fk[j] = bk
                if with_costs:
                    top = np.int64(-2)
                    tk = 0
                    for k in range(m):
                        c = _point_cost(costs, width, height, res, ox, oy, spts[k, 0], spts[k, 1])
                        if c > top:
                            top = c
                            tk = k
                    cmax[j] = top
                    ck[j] = tk
                first_pt[j, 0] = spts[0, 0]
                first_pt[j, 1] = spts[0, 1]
                first_pc[j] = spc[0]
                last_pt[j, 0] = spts[m - 1, 0]
                last_pt[j, 1] = spts[m - 1, 1]
                last_pc[j] = spc[m - 1]
            # last segments: of the new spans and of the span before them
            for j in range(max(lo_new - 1, 0), hi_new):
                if j + 1 < n_spans:
                    nx_, ny_, nc = first_pt[j + 1, 0], first_pt[j + 1, 1], first_pc[j + 1]
                else:
                    nx_, ny_, nc = P[n_p - 1, 0], P[n_p - 1, 1], end_clear
                last[j] = _seg_from_ends(occ, width, height, res, ox, oy, bounds, last_pt[j, 0], last_pt[j, 1],
                                         nx_, ny_, last_pc[j], nc, radius)
        for i in range(n_p):
            old[i, 0] = P[i, 0]
            old[i, 1] = P[i, 1]
        n_old_p = n_p
        # the first smallest segment clearance
        span = 0
        lowest = np.inf
        for j in range(n_spans):
            v = fmin[j] if fmin[j] <= last[j] else last[j]
            if v < lowest:
                lowest = v
                span = j
        k_hit = fk[span] if fmin[span] <= last[span] else m - 1
        worst = np.int64(-1)
        c_span = 0
        if with_costs:
            for j in range(n_spans):
                if cmax[j] > worst:
                    worst = cmax[j]
                    c_span = j
        # -- smooth_path's decision
        if lowest >= radius:
            if worst <= limit:
                return 0, P[:n_p].copy(), insertions, lowest, 0, worst
            span = c_span  # clear of obstacles: fix the highest cost instead
            k_hit = ck[c_span]
        if insertions >= budget or nk < 3:
            return 1, P[:n_p].copy(), insertions, lowest, 1 if nk >= 3 else 2, worst
        hx, hy = _sample(P, span, k_hit, bases[_span_kind(span, n_spans)])
        # nearest_leg
        leg = 0
        best = np.inf
        foot_x = foot_y = along = 0.0
        for i in range(nk - 1):
            abx = K[i + 1, 0] - K[i, 0]
            aby = K[i + 1, 1] - K[i, 1]
            t = ((hx - K[i, 0]) * abx + (hy - K[i, 1]) * aby) / max(abx * abx + aby * aby, 1e-12)
            t = min(max(t, 0.0), 1.0)
            fx = K[i, 0] + t * abx
            fy = K[i, 1] + t * aby
            d = math.hypot(fx - hx, fy - hy)
            if d < best:
                best = d
                leg = i
                foot_x, foot_y, along = fx, fy, t
        if min(along, 1.0 - along) * math.hypot(K[leg + 1, 0] - K[leg, 0], K[leg + 1, 1] - K[leg, 1]) > corner_reach:
            for i in range(nk, leg, -1):
                K[i, 0] = K[i - 1, 0]
                K[i, 1] = K[i - 1, 1]
                hug[i] = hug[i - 1]
            K[leg + 1, 0] = foot_x
            K[leg + 1, 1] = foot_y
            hug[leg + 1] = np.nan
            nk += 1
            insertions += 1
            continue
        corner = -1
        best = np.inf
        for i in range(1, nk - 1):
            u = used_in[i]
            if np.isnan(u) or (not np.isnan(used_out[i]) and used_out[i] > u):
                u = used_out[i]  # np.fmax
            if not (np.isnan(u) or u > min_hug):
                continue
            d = math.hypot(K[i, 0] - hx, K[i, 1] - hy)
            if d < best:
                best = d
                corner = i
        if corner < 0:
            return 1, P[:n_p].copy(), insertions, lowest, 3, worst
        u = used_in[corner]
        if np.isnan(u) or (not np.isnan(used_out[corner]) and used_out[corner] > u):
            u = used_out[corner]
        if np.isnan(u):
            l1 = math.hypot(K[corner - 1, 0] - K[corner, 0], K[corner - 1, 1] - K[corner, 1])
            l2 = math.hypot(K[corner + 1, 0] - K[corner, 0], K[corner + 1, 1] - K[corner, 1])
            hug[corner] = insert_fraction * min(l1, l2)
        else:
            hug[corner] = shrink * u
        insertions += 1
