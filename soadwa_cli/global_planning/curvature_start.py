"""The curvature smoother's start (:mod:`curvature_smoothing`): control points near the pruned path.

The key polyline with each corner replaced by a circular arc a little wider than the
curvature bound (less where a leg is too short), sampled evenly by arc length and fitted by
least squares with a control point every SPACING_PER_RADIUS x r_min: a curve near the pruned,
collision-free path, in its homotopy class, that already turns about gently enough.

* :func:`fillet_start`: the filleted polyline (line, arc, line, ..., line), sampled by arc length;
* :func:`fit_spline`: the least-squares fit of a clamped uniform cubic B-spline with its end
  points fixed (banded normal equations, 3 sub-diagonals);
* :func:`resample`: a polyline with points added so that no leg is longer than the spacing (a
  start of fewer than three key points).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solveh_banded

from soadwa_cli.global_planning.bspline import DEGREE, ensure_min_points, span_basis, span_types

FIT_SAMPLES = 4  # samples of the filleted polyline per knot span in the fit


def fillet_start(keys: np.ndarray, spacing: float, radius: float) -> np.ndarray:
    """Control points of a clamped uniform B-spline fitted (least squares, ends fixed) to the key
    polyline with each corner replaced by a circular arc of `radius` (less where a leg is too short
    for the arc's tangent points), sampled evenly by arc length, FIT_SAMPLES samples per knot span
    of about `spacing` (sample k at u = k / FIT_SAMPLES)."""
    K = np.asarray(keys, dtype=float)
    if len(K) < 3:
        return resample(K, spacing)
    d = np.diff(K, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    e = d / np.maximum(length, 1e-12)[:, None]
    ein, eout = e[:-1], e[1:]  # the legs into and out of each interior key point
    turn = np.arctan2(ein[:, 0] * eout[:, 1] - ein[:, 1] * eout[:, 0], (ein * eout).sum(axis=1))
    half = np.abs(turn) / 2
    c = np.flatnonzero(half >= 1e-6)  # the corners that turn
    tan = np.tan(half[c])
    r = np.minimum(radius, 0.5 * np.minimum(length[c], length[c + 1]) / tan)
    t = r * tan
    a = K[c + 1] - t[:, None] * ein[c]  # the arcs' tangent points
    b = K[c + 1] + t[:, None] * eout[c]
    normal = np.column_stack([-ein[c, 1], ein[c, 0]]) * np.sign(turn[c])[:, None]
    centre = a + r[:, None] * normal
    # pieces: line, arc, line, arc, ..., line (a line may have zero length)
    n_arc = len(c)
    starts = np.vstack([K[:1], b]) if n_arc else K[:1]
    ends = np.vstack([a, K[-1:]]) if n_arc else K[-1:]
    line_len = np.hypot(*(ends - starts).T)
    arc_len = np.abs(turn[c]) * r
    lens = np.empty(2 * n_arc + 1)
    lens[0::2] = line_len
    lens[1::2] = arc_len
    total = float(lens.sum())
    n_spans = max(1, int(np.ceil(total / spacing)))
    n_samples = FIT_SAMPLES * n_spans + 1
    s = np.linspace(0.0, total, n_samples)
    cum = np.cumsum(lens)
    which = np.minimum(np.searchsorted(cum, s, side="right"), len(lens) - 1)
    f = np.clip((s - (cum - lens)[which]) / np.maximum(lens[which], 1e-12), 0.0, 1.0)
    X = np.empty((n_samples, 2))
    line = which % 2 == 0
    k = which[line] // 2
    X[line] = starts[k] + f[line, None] * (ends[k] - starts[k])
    arc = ~line
    k = which[arc] // 2
    ang = np.arctan2(a[k, 1] - centre[k, 1], a[k, 0] - centre[k, 0]) + f[arc] * turn[c][k]
    X[arc] = centre[k] + r[k, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    X[0], X[-1] = K[0], K[-1]
    return fit_spline(X, np.arange(n_samples) / FIT_SAMPLES, n_spans)  # u = s / total * n_spans, exactly


def fit_spline(X: np.ndarray, u: np.ndarray, n_spans: int) -> np.ndarray:
    """Control points of the clamped uniform B-spline with `n_spans` spans that fits the points X
    at parameters u by least squares, with its end points fixed at X[0] and X[-1]. Each row of
    the design matrix has 4 non-zeros, so the normal equations are banded (3 sub-diagonals)."""
    n = n_spans + DEGREE
    span = np.minimum(np.floor(u).astype(np.int64), n_spans - 1)
    w = u - span
    B = _basis_rows(span, w, n_spans)
    cols = span[:, None] + np.arange(4)[None, :]
    # the lower band, entry (a - b, cols[:, b]) += B[:, a] B[:, b] for a >= b, in one bincount
    pa, pb = np.tril_indices(4)
    target = ((pa - pb)[None, :] * n + cols[:, pb]).ravel()
    band = np.bincount(target, weights=(B[:, pa] * B[:, pb]).ravel(), minlength=4 * n).reshape(4, n)
    rhs = np.stack([np.bincount(cols.ravel(), weights=(B * X[:, d, None]).ravel(), minlength=n) for d in (0, 1)], axis=1)
    # fixed ends: move their columns to the right-hand side, then make their rows the identity
    for f, value in ((0, X[0]), (n - 1, X[-1])):
        for d in range(4):
            if f + d < n:
                rhs[f + d] -= band[d, f] * value
            if f - d >= 0:
                rhs[f - d] -= band[d, f - d] * value
        for d in range(4):
            if f - d >= 0:
                band[d, f - d] = 0.0
            band[d, f] = 0.0
        band[0, f] = 1.0
        rhs[f] = value
    band[0] += 1e-9  # spans without samples stay solvable
    P = solveh_banded(band, rhs, lower=True, check_finite=False)
    P[0], P[-1] = X[0], X[-1]  # exactly the start and the goal
    return P


def _basis_rows(span: np.ndarray, w: np.ndarray, n_spans: int) -> np.ndarray:
    """(len(w), 4) basis rows N_j..N_{j+3}(w) of samples on spans j = `span`: one span_basis table
    per kind of span (at most 7) over the distinct w (fillet_start's: FIT_SAMPLES + 1 of them),
    gathered by sample."""
    left, right = span_types(n_spans)
    kinds, which = np.unique(left * 8 + right, return_inverse=True)
    ws, inv = np.unique(w, return_inverse=True)
    tables = np.stack([span_basis(int(k) // 8, int(k) % 8, ws) for k in kinds])
    return tables[which[span], inv]


def resample(keys: np.ndarray, spacing: float) -> np.ndarray:
    """The polyline with points added on each leg so that consecutive points are <= spacing apart."""
    if len(keys) < 2:
        keys = np.vstack([keys, keys])
    out = [keys[:1]]
    for a, b in zip(keys[:-1], keys[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / spacing - 1e-9)))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * (b - a))
    return ensure_min_points(np.vstack(out))
