"""Curvature-aware cubic B-spline smoothing (``smoothing: curvature``).

The curve is the same clamped uniform cubic B-spline as the article's (:mod:`bspline`),
C(u) = sum_i N_{i,3}(u) P_i, sampled the same way, but its control points are optimised instead
of hugging corners. Its curvature is

    kappa(u) = |x'(u) y''(u) - y'(u) x''(u)| / (x'(u)^2 + y'(u)^2)^(3/2),

where C' and C'' are linear in the control points (derivatives of the span basis,
:func:`bspline.span_basis`).

Objective. With P_0 = start and P_n = goal fixed, minimise over the other control points

    F(P) = L + w_speed E + w_bend B,   L = sum_k |C'(u_k)| / q,   E = sum_k |C'(u_k)|^2 / q,
                                      B = sum_k |C''(u_k)|^2 / q,

over q = OPT_SAMPLES samples u_k per knot span: L is the length (midpoint rule); the small speed
energy E keeps the parameterisation even (control points cannot bunch up, which would make the
speed vanish and the curvature blow up); the small bending energy B keeps the curve calm.

Constraints, as quadratic penalties on their violation, with margins:

    kappa(u) <= 1 / r_min   ->  w_kappa max(0, kappa - KAPPA_MARGIN / r_min)^2
    d(C(u))  >= r           ->  w_clear max(0, r + CLEAR_MARGIN_M - d)^2

where d is the exact distance to the nearest occupied square or the map border, imposed at the q
samples per span and at every sample of the full sampling where an exact check found the curve
too tight or too close (an active set that grows between rounds).

Method. The length is minimised by iteratively reweighted least squares (|v| <= (|v|^2 / |v_0| +
|v_0|) / 2, tight at the current speeds) and the whole sum of squares by Levenberg-Marquardt.
Every residual of a sample on span j depends only on P_j..P_{j+3}, so the normal matrix is banded
(7 sub-diagonals in the interleaved (x, y) variables) and each step is one banded Cholesky
solve, O(n). Jacobians are analytic: dkappa/dC' and dkappa/dC'' from the formula above, and
dd/dC = the unit vector from the nearest obstacle point. A sample moves by at most the largest
move of its span's control points (partition of unity), so each step is scaled to move no
control point farther than its trust: MAX_STEP_M (less than the clearance penalty's zone, so no
step can carry the curve across an obstacle without paying on the way), or more where every
sample it influences has that much clearance to spare.

Start. The key polyline with each corner replaced by a circular arc a little wider than the
curvature bound (less where a leg is too short), sampled evenly by arc length and fitted by
least squares with a control point every SPACING_PER_RADIUS x r_min: a curve near the pruned,
collision-free path, in its homotopy class, that already turns about gently enough.

Check. The result is sampled exactly like every other curve (``bspline.evaluate`` with the
plan's step) and accepted only if its clearance (``bspline.curve_clearance``, exact below the
radius) is at least the robot radius and the discrete curvature of every vertex of the sampled
curve (:func:`soadwa_cli.metrics.vertex_turns`, the metric of the tables) is at most 1 / r_min, so
it has no non-smooth turning point. Otherwise the offending samples join the constraints, the
penalty weights grow tenfold and the optimisation goes on, up to ROUNDS rounds. Then the status
is ``curvature_unmet`` with the reason: never the plain B-spline in its place.

The parameters were chosen on 40 random maps that are not Table 1's (seed stream [777, i]):
the fewest optimiser evaluations at 100 % success and the shortest mean length found.
"""

from __future__ import annotations

from dataclasses import dataclass

import copy

import numpy as np
from scipy.linalg import solveh_banded

from soadwa_cli.global_planning.bspline import (
    DEGREE,
    SmoothingResult,
    SmoothingStatus,
    curve_clearance,
    ensure_min_points,
    evaluate,
    samples_per_span,
    span_basis,
    span_types,
)
from soadwa_cli.grids.geometry import point_clearance
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.metrics import MetricThresholds, vertex_turns

OPT_SAMPLES = 6  # q: samples per knot span in the optimisation
W_BEND = 0.01  # m: weight of the bending energy against the length
W_SPEED = 0.05  # weight x spacing of the speed energy sum |C'|^2 / q, which keeps the parameterisation even
W_CLEAR = 1.0e3  # 1/m: clearance penalty
W_KAPPA = 1.0e2  # m: curvature penalty
CLEAR_MARGIN_M = 0.02  # the optimiser keeps this much more than the robot radius
KAPPA_MARGIN = 0.92  # and curvature below this fraction of 1 / r_min
ROUNDS = 5  # exact checks (each failed one adds constraints and raises the penalties)
MAX_ITER = 40  # Levenberg-Marquardt steps per round
TOL = 1e-5  # relative decrease of the cost at which a round stops
MAX_STEP_M = 0.1  # a control point may always move this far in one step
FREE_STEP_M = 0.5  # and up to this far where the curve around it has that much clearance to spare
WINDOW_CP = 96  # control points optimised together
WINDOW_OVERLAP = 16  # shared by consecutive windows
SPACING_PER_RADIUS = 2.0  # control point spacing of the start, in minimum turning radii
FILLET_FACTOR = 1.1  # the start's corner arcs: this much wider than the optimiser's curvature bound


_TRI_A, _TRI_B = np.tril_indices(8)


def smooth_curvature(grid: GridMap, key_points: np.ndarray, radius: float, min_turning_radius: float,
                     step: float = 0.01, spacing: float | None = None) -> SmoothingResult:
    """Curvature-limited clamped cubic B-spline in the corridor of `key_points`.

    Returns SMOOTHED when the exact checks hold (clearance >= `radius`, discrete curvature <=
    1 / `min_turning_radius` at every vertex of the sampled curve), else CURVATURE_UNMET with the
    reason. Deterministic: the same input gives the same output.
    """
    keys = np.asarray(key_points, dtype=float).reshape(-1, 2)
    spacing = float(SPACING_PER_RADIUS * min_turning_radius if spacing is None else spacing)
    P = fillet_start(keys, spacing, min_turning_radius / KAPPA_MARGIN * FILLET_FACTOR)
    problem = _Problem(grid, len(P), radius, min_turning_radius, spacing)
    weights = np.array([W_CLEAR, W_KAPPA])
    m = samples_per_span(step)
    for _ in range(ROUNDS):
        P = problem.solve(P, weights)
        verdict = check(grid, P, radius, min_turning_radius, step)
        if verdict.ok:
            return SmoothingResult(SmoothingStatus.SMOOTHED, P, verdict.curve, 0, verdict.clearance)
        problem.add_samples(verdict.tight_samples, m)
        weights = weights * 10
    return SmoothingResult(SmoothingStatus.CURVATURE_UNMET, P, verdict.curve, 0, verdict.clearance, verdict.reason)


@dataclass(frozen=True)
class Verdict:
    """The exact acceptance test of a control polygon."""

    ok: bool
    reason: str
    curve: np.ndarray
    clearance: float
    tight_samples: np.ndarray  # curve samples near or beyond a limit


def check(grid: GridMap, P: np.ndarray, radius: float, min_turning_radius: float, step: float) -> Verdict:
    """Sample `P` like every other curve; exact clearance and the metric's discrete curvature."""
    curve = evaluate(P, step)
    seg_clear = curve_clearance(grid, curve, radius)
    clearance = float(seg_clear.min())
    _, kappa = vertex_turns(curve, MetricThresholds(min_turning_radius_m=min_turning_radius))
    kmax = float(kappa.max()) if len(kappa) else 0.0
    if clearance >= radius and kmax <= 1.0 / min_turning_radius:
        return Verdict(True, "", curve, clearance, np.zeros(0, dtype=np.int64))
    # samples (indices into the curve) that the optimiser should constrain next time: near or
    # beyond either limit, by the analytic curvature at the samples and the exact clearance
    near_k = np.nonzero(analytic_curvature(P, samples_per_span(step)) > KAPPA_MARGIN / min_turning_radius)[0]
    near_c = np.nonzero(seg_clear < radius + CLEAR_MARGIN_M / 2)[0]
    tight = np.unique(np.concatenate([near_k, near_c, near_c + 1]))
    tight = tight[tight < len(curve) - 1]
    if clearance < radius:
        return Verdict(False, f"clearance {clearance:.3f} m < robot radius {radius} m", curve, clearance, tight)
    return Verdict(False, f"curvature radius {1 / kmax:.3f} m < minimum turning radius {min_turning_radius} m",
                   curve, clearance, tight)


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


def fillet_start(keys: np.ndarray, spacing: float, radius: float) -> np.ndarray:
    """Control points of a clamped uniform B-spline fitted (least squares, ends fixed) to the key
    polyline with each corner replaced by a circular arc of `radius` (less where a leg is too short
    for the arc's tangent points), sampled evenly by arc length, about `spacing` per knot span."""
    K = np.asarray(keys, dtype=float)
    if len(K) < 3:
        return resample(K, spacing)
    d = np.diff(K, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    e = d / np.maximum(length, 1e-12)[:, None]
    pieces = []  # (start point, end point, centre or None, signed turn)
    start = K[0]
    for i in range(1, len(K) - 1):
        turn = float(np.arctan2(e[i - 1, 0] * e[i, 1] - e[i - 1, 1] * e[i, 0], e[i - 1] @ e[i]))
        half = abs(turn) / 2
        if half < 1e-6:
            continue
        r = min(radius, 0.5 * min(length[i - 1], length[i]) / np.tan(half))
        t = r * np.tan(half)
        a, b = K[i] - t * e[i - 1], K[i] + t * e[i]
        normal = np.array([-e[i - 1, 1], e[i - 1, 0]]) * np.sign(turn)
        pieces.append((start, a, None, 0.0))
        pieces.append((a, b, a + r * normal, turn))
        start = b
    pieces.append((start, K[-1], None, 0.0))
    lens = np.array([abs(t) * np.hypot(*(a - c)) if c is not None else np.hypot(*(b - a)) for a, b, c, t in pieces])
    total = float(lens.sum())
    n_spans = max(1, int(np.ceil(total / spacing)))
    n_samples = 8 * n_spans + 1
    s = np.linspace(0.0, total, n_samples)
    which = np.minimum(np.searchsorted(np.cumsum(lens), s, side="right"), len(pieces) - 1)
    offset = s - (np.cumsum(lens) - lens)[which]
    X = np.empty((n_samples, 2))
    for k, (a, b, c, t) in enumerate(pieces):
        sel = which == k
        f = np.clip(offset[sel] / max(lens[k], 1e-12), 0.0, 1.0)
        if c is None:
            X[sel] = a + f[:, None] * (b - a)
        else:
            ang = np.arctan2(*(a - c)[::-1]) + f * t
            X[sel] = c + np.hypot(*(a - c)) * np.column_stack([np.cos(ang), np.sin(ang)])
    X[0], X[-1] = K[0], K[-1]
    return fit_spline(X, s / total * n_spans, n_spans)


def fit_spline(X: np.ndarray, u: np.ndarray, n_spans: int) -> np.ndarray:
    """Control points of the clamped uniform B-spline with `n_spans` spans that fits the points X
    at parameters u by least squares, with its end points fixed at X[0] and X[-1]. Each row of
    the design matrix has 4 non-zeros, so the normal equations are banded (3 sub-diagonals)."""
    n = n_spans + DEGREE
    span = np.minimum(np.floor(u).astype(np.int64), n_spans - 1)
    w = u - span
    left, right = span_types(n_spans)
    kind = left[span] * 8 + right[span]
    B = np.empty((len(u), 4))
    for k in np.unique(kind):
        sel = np.flatnonzero(kind == k)
        B[sel] = span_basis(int(k) // 8, int(k) % 8, w[sel])
    cols = span[:, None] + np.arange(4)[None, :]
    band = np.zeros((4, n))
    for a in range(4):
        for b in range(a + 1):
            band[a - b] += np.bincount(cols[:, b], weights=B[:, a] * B[:, b], minlength=n)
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


class _Problem:
    """The penalised least-squares problem over the control points (end points fixed)."""

    def __init__(self, grid: GridMap, n_control: int, radius: float, min_turning_radius: float, spacing: float):
        self.grid = grid
        self.n = n_control
        self.spans = n_control - DEGREE
        self.q = OPT_SAMPLES
        self.kappa_t = KAPPA_MARGIN / min_turning_radius
        self.clear_t = radius + CLEAR_MARGIN_M
        self.w_speed = W_SPEED / spacing
        self.left, self.right = span_types(self.spans)
        self.obstacles = ObstacleFinder(grid, self.clear_t)
        span = np.repeat(np.arange(self.spans), self.q)
        w = np.tile(np.arange(self.q) / self.q, self.spans)
        self._set_samples(span, w, np.ones(len(span), dtype=bool))

    def _basis(self, span: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kind = self.left[span] * 8 + self.right[span]
        B, D1, D2 = (np.empty((len(span), 4)) for _ in range(3))
        for k in np.unique(kind):
            sel = np.flatnonzero(kind == k)
            lt, rt = int(k) // 8, int(k) % 8
            # the rows of a kind depend on w only: evaluate each distinct w once
            ws, inv = np.unique(w[sel], return_inverse=True)
            B[sel] = span_basis(lt, rt, ws)[inv]
            D1[sel] = span_basis(lt, rt, ws, 1)[inv]
            D2[sel] = span_basis(lt, rt, ws, 2)[inv]
        return B, D1, D2

    def _set_samples(self, span: np.ndarray, w: np.ndarray, energy: np.ndarray) -> None:
        order = np.lexsort((w, span))
        self.span, self.w, self.energy = span[order], w[order], energy[order]
        self.B, self.D1, self.D2 = self._basis(self.span, self.w)
        self.idx = self.span[:, None] + np.arange(4)[None, :]
        self.starts = np.nonzero(np.r_[True, self.span[1:] != self.span[:-1]])[0]

    def add_samples(self, curve_index: np.ndarray, m: int) -> None:
        """Constrain (curvature and clearance only) the given samples of the full sampling."""
        if not len(curve_index):
            return
        span = np.minimum(curve_index // m, self.spans - 1)
        w = (curve_index - span * m) / m
        key = np.unique(np.column_stack([span, np.round(w * m).astype(np.int64)]), axis=0)
        have = set(zip(self.span.tolist(), np.round(self.w * m).astype(np.int64).tolist()))
        new = np.array([k for k in key.tolist() if tuple(k) not in have], dtype=np.int64).reshape(-1, 2)
        if not len(new):
            return
        self._set_samples(np.concatenate([self.span, new[:, 0]]), np.concatenate([self.w, new[:, 1] / m]),
                          np.concatenate([self.energy, np.zeros(len(new), dtype=bool)]))

    # -- the residuals --------------------------------------------------------------------------
    def evaluate(self, P: np.ndarray, weights: np.ndarray, speed0: np.ndarray | None):
        """(cost, residual rows (R,), Jacobian rows (R, 8), sample of each row, current speeds).

        With `speed0`, the length rows are the IRLS majoriser at those speeds; the cost is always
        the true objective (length + bending + penalties)."""
        w_clear, w_kappa = weights
        L = P[self.idx]  # (N, 4, 2)
        C = (self.B[:, :, None] * L).sum(axis=1)
        d1 = (self.D1[:, :, None] * L).sum(axis=1)
        d2 = (self.D2[:, :, None] * L).sum(axis=1)
        xp, yp, xpp, ypp = d1[:, 0], d1[:, 1], d2[:, 0], d2[:, 1]
        v2 = np.maximum(xp * xp + yp * yp, 1e-18)
        v = np.sqrt(v2)
        c = xp * ypp - yp * xpp
        kappa = np.abs(c) / (v2 * v)
        dist, normal = self.obstacles(C)
        e = self.energy / self.q
        over = np.maximum(kappa - self.kappa_t, 0.0)
        short = np.maximum(self.clear_t - dist, 0.0)
        cost = float((e * v).sum() + self.w_speed * (e * v2).sum() + W_BEND * (e * (d2 * d2).sum(axis=1)).sum()
                     + w_kappa * (over * over).sum() + w_clear * (short * short).sum())
        if speed0 is None:
            return cost, v
        # rows per sample: length x, length y, bend x, bend y, curvature, clearance (the length
        # majoriser and the speed energy share the first two rows: both are multiples of C')
        a = np.sqrt(e / (2 * np.maximum(speed0, 1e-9)) + self.w_speed * e)
        self._last_a = a
        b = np.sqrt(W_BEND * e)
        sk, sc = np.sqrt(w_kappa), np.sqrt(w_clear)
        n_s = len(self.span)
        r = np.empty((n_s, 6))
        J = np.zeros((n_s, 6, 8))
        r[:, 0], r[:, 1] = a * xp, a * yp
        r[:, 2], r[:, 3] = b * xpp, b * ypp
        r[:, 4] = sk * over
        r[:, 5] = sc * short
        J[:, 0, 0::2] = a[:, None] * self.D1
        J[:, 1, 1::2] = a[:, None] * self.D1
        J[:, 2, 0::2] = b[:, None] * self.D2
        J[:, 3, 1::2] = b[:, None] * self.D2
        sgn = np.sign(c)
        v3, v5 = v2 * v, v2 * v2 * v
        act = np.where(over > 0, sk, 0.0)
        dk_dxp = act * (sgn * ypp / v3 - 3 * np.abs(c) * xp / v5)
        dk_dyp = act * (-sgn * xpp / v3 - 3 * np.abs(c) * yp / v5)
        dk_dxpp = act * (-sgn * yp / v3)
        dk_dypp = act * (sgn * xp / v3)
        J[:, 4, 0::2] = dk_dxp[:, None] * self.D1 + dk_dxpp[:, None] * self.D2
        J[:, 4, 1::2] = dk_dyp[:, None] * self.D1 + dk_dypp[:, None] * self.D2
        act = np.where(short > 0, -sc, 0.0)
        J[:, 5, 0::2] = (act * normal[:, 0])[:, None] * self.B
        J[:, 5, 1::2] = (act * normal[:, 1])[:, None] * self.B
        return cost, v, r, J

    def _normal_equations(self, r: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient and lower band (8, 2n) of J^T J, summed per span and scattered in one pass."""
        n_var = 2 * self.n
        g_s = np.add.reduceat(np.einsum("nrv,nr->nv", J, r), self.starts, axis=0)  # (spans used, 8)
        A_s = np.add.reduceat(np.einsum("nrv,nrw->nvw", J, J), self.starts, axis=0)
        first = 2 * self.span[self.starts]
        g = np.bincount((first[:, None] + np.arange(8)).ravel(), weights=g_s.ravel(), minlength=n_var)
        # lower-band entry (a - b, first + b) of each span's block entry (a, b), a >= b
        target = ((_TRI_A - _TRI_B)[None, :] * n_var + first[:, None] + _TRI_B[None, :]).ravel()
        band = np.bincount(target, weights=A_s[:, _TRI_A, _TRI_B].ravel(), minlength=8 * n_var)
        return g[:n_var], band[:8 * n_var].reshape(8, n_var)

    def solve(self, P: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """Optimise window by window: blocks of WINDOW_CP control points, overlapping by
        WINDOW_OVERLAP, each with the others fixed (the residuals are local, so a window only
        evaluates the samples on spans that touch it). Work grows with the path, not with the
        slowest place on it."""
        n = self.n
        starts = [1]
        while starts[-1] + WINDOW_CP < n - 1:
            starts.append(starts[-1] + WINDOW_CP - WINDOW_OVERLAP)
        for a in starts:
            b = min(a + WINDOW_CP, n - 1)
            P = self._window(a, b)._solve(P, weights, a, b)
        return P

    def _window(self, a: int, b: int) -> "_Problem":
        """A view with the samples of the spans touching control points a..b-1."""
        if a <= 1 and b >= self.n - 1:
            return self
        lo = int(np.searchsorted(self.span, max(a - DEGREE, 0), side="left"))
        hi = int(np.searchsorted(self.span, min(b - 1, self.spans - 1), side="right"))
        view = copy.copy(self)
        for name in ("span", "w", "energy", "B", "D1", "D2", "idx"):
            setattr(view, name, getattr(self, name)[lo:hi])
        view.starts = np.nonzero(np.r_[True, view.span[1:] != view.span[:-1]])[0]
        return view

    def _solve(self, P: np.ndarray, weights: np.ndarray, a: int, b: int) -> np.ndarray:
        """Levenberg-Marquardt over control points a..b-1, the others fixed."""
        P = P.copy()
        n_var = 2 * self.n
        free = np.zeros(n_var, dtype=bool)
        free[2 * a:2 * b] = True
        fixed = np.flatnonzero(~free)
        cost, speed = self.evaluate(P, weights, None)
        _, _, r, J = self.evaluate(P, weights, speed)
        mu = 1e-4
        for _ in range(MAX_ITER):
            g, band = self._normal_equations(r, J)
            g[fixed] = 0.0
            for d in range(8):  # the end points are fixed: zero their rows and columns
                band[d, fixed[fixed - d >= 0] - d] = 0.0
                band[d, fixed] = 0.0
            band[0, fixed] = 1.0
            diag = band[0].copy()
            scale = np.maximum(diag, 1e-9)
            trust = self.trust(P)
            accepted = False
            for _ in range(12):
                band[0] = diag + mu * scale
                try:
                    delta = solveh_banded(band, -g, lower=True, check_finite=False).reshape(-1, 2)
                except np.linalg.LinAlgError:
                    mu *= 10
                    continue
                # a sample moves by at most the largest move of its span's control points
                # (partition of unity): a control point may move as far as the clearance slack of
                # every sample it influences (then the samples stay clear), and at least
                # MAX_STEP_M, less than the width of the clearance penalty's zone, so no step
                # carries the curve across an obstacle without paying the penalty on the way
                move = np.hypot(delta[:, 0], delta[:, 1])
                shrink = float(np.min(trust / np.maximum(move, 1e-300)))
                if shrink < 1.0:
                    delta = delta * shrink  # the same direction, within every point's trust
                trial = P + delta
                # the trial's residuals and Jacobian in one pass (the length rows majorise at
                # the current speeds; the cost is always the true objective)
                cost2, speed2, r2, J2 = self.evaluate(trial, weights, speed)
                if cost2 < cost:
                    rel = (cost - cost2) / max(abs(cost), 1e-300)
                    P, cost, speed = trial, cost2, speed2
                    r, J = self._relinearise(r2, J2, speed2)
                    mu = max(mu / 5, 1e-9)
                    accepted = True
                    break
                mu *= 8
            if not accepted or rel < TOL:
                break
        return P

    def trust(self, P: np.ndarray) -> np.ndarray:
        """Per control point: how far it may move in one step (see solve)."""
        C = (self.B[:, :, None] * P[self.idx]).sum(axis=1)
        slack = point_clearance(self.grid, C, self.clear_t + FREE_STEP_M) - self.clear_t
        per_span = np.full(self.spans, np.inf)
        np.minimum.at(per_span, self.span, slack)
        span_pad = np.concatenate([np.full(DEGREE, np.inf), per_span, np.full(DEGREE, np.inf)])
        # control point i is in spans i-3..i
        near = np.min(np.stack([span_pad[i:i + self.n] for i in range(DEGREE + 1)]), axis=0)
        return np.clip(near, MAX_STEP_M, FREE_STEP_M)

    def _relinearise(self, r: np.ndarray, J: np.ndarray, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Move the length majoriser's rows (0, 1) from the old speeds to the new ones: they are
        sqrt(weight) x C', so rescaling rows by the ratio of the weights is exact."""
        e = self.energy / self.q
        new = np.sqrt(e / (2 * np.maximum(speed, 1e-9)) + self.w_speed * e)
        old = self._last_a
        ratio = np.where(old > 0, new / np.where(old > 0, old, 1.0), 0.0)
        r[:, :2] *= ratio[:, None]
        J[:, :2] *= ratio[:, None, None]
        self._last_a = new
        return r, J


class ObstacleFinder:
    """Exact distance from points to the nearest occupied square or the border, capped at
    `reach`, and the unit vector pointing away from that nearest obstacle point. The occupancy is
    padded once (free outside: the border is measured as four walls), so each query is one gather
    of the (2k+1)^2 cells around each point's cell."""

    def __init__(self, grid: GridMap, reach: float):
        self.grid, self.reach = grid, reach
        self.res, (self.ox, self.oy) = grid.resolution, grid.origin
        k = int(np.ceil(reach / self.res + 0.5))
        self.pad = k + 1
        self.occ = np.pad(grid.occupancy, self.pad, constant_values=False)
        self.width = self.occ.shape[1]
        off = np.arange(-k, k + 1)
        self.wx, self.wy = (a.ravel() for a in np.meshgrid(off, off))
        self.win = self.wy * self.width + self.wx
        self.flat = self.occ.ravel()
        self.bounds = grid.bounds
        self.normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        xmin, xmax, ymin, ymax = self.bounds
        walls = np.stack([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]], axis=1)
        wall = np.argmin(walls, axis=1)
        dist = np.minimum(np.maximum(walls[np.arange(len(pts)), wall], 0.0), self.reach)
        normal = self.normals[wall]
        g = self.grid
        cx0 = np.clip(np.floor((pts[:, 0] - self.ox) / self.res + 0.5).astype(np.int64), -1, g.width)
        cy0 = np.clip(np.floor((pts[:, 1] - self.oy) / self.res + 0.5).astype(np.int64), -1, g.height)
        occ = self.flat.take(((cy0 + self.pad) * self.width + cx0 + self.pad)[:, None] + self.win[None, :])
        hit = np.flatnonzero(occ.any(axis=1))
        if not len(hit):
            return dist, normal
        occ, p = occ[hit], pts[hit]
        sx = (cx0[hit, None] + self.wx[None, :]) * self.res + self.ox  # square centres
        sy = (cy0[hit, None] + self.wy[None, :]) * self.res + self.oy
        half = self.res / 2
        dx = p[:, 0, None] - np.clip(p[:, 0, None], sx - half, sx + half)  # from each square's nearest point
        dy = p[:, 1, None] - np.clip(p[:, 1, None], sy - half, sy + half)
        d = np.where(occ, np.hypot(dx, dy), np.inf)
        j = np.argmin(d, axis=1)
        sub = np.arange(len(hit))
        dj = d[sub, j]
        closer = dj < dist[hit]
        ddx, ddy = dx[sub, j], dy[sub, j]
        inside = dj <= 1e-12  # inside a square: push away from its centre
        ddx = np.where(inside, p[:, 0] - sx[sub, j], ddx)
        ddy = np.where(inside, p[:, 1] - sy[sub, j], ddy)
        norm = np.maximum(np.hypot(ddx, ddy), 1e-12)
        rows = hit[closer]
        normal[rows, 0] = (ddx / norm)[closer]
        normal[rows, 1] = (ddy / norm)[closer]
        dist[rows] = dj[closer]
        return dist, normal


def nearest_obstacle(grid: GridMap, points: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact distance to the nearest occupied square or the border (capped at `reach`) and the unit
    vector pointing away from that nearest obstacle point (:class:`ObstacleFinder`)."""
    return ObstacleFinder(grid, reach)(points)
