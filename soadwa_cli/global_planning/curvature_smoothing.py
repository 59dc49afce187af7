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
control point farther than MAX_STEP_M, less than the clearance penalty's zone: no step can carry
the curve across an obstacle without paying on the way.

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

Speed. With numba (``accel.numba_available()``), each Levenberg-Marquardt step's state and normal
equations and the check's curve, clearance and curvature run in the kernels of
:mod:`curvature_kernel` (one call each instead of a few dozen numpy calls, and no BLAS), on every
map: the steps' fixed numpy cost is what the kernels remove, and it is the same on small maps.
The numpy code here stays the reference; the tests hold the two to the same decisions and the
same curve to 1e-9 (tests/test_curvature_kernel.py).

The parameters were chosen on 40 random maps that are not Table 1's (seed stream [777, i]):
the fewest optimiser evaluations at 100 % success and the shortest mean length found. A later
speed-up (the damping factors MU_DOWN and MU_UP, one window for the whole curve, the step limit
without a clearance-based widening) was timed on the 60 Table 1 maps of seed 2025 and the fixed
maps, for CPU time only; it changed the curves of soadwa's rows slightly (mean length on those
maps 48.12 m, was 48.07 m) and none of the article's.
"""

from __future__ import annotations

from dataclasses import dataclass

import copy

import numpy as np
from scipy.linalg import solveh_banded
from scipy.linalg.lapack import dpbsv as _pbsv

from soadwa_cli import accel
from soadwa_cli.global_planning.bspline import (
    DEGREE,
    SmoothingResult,
    SmoothingStatus,
    curve_clearance,
    ensure_min_points,
    evaluate,
    samples_per_span,
    span_basis,
    span_basis_table,
    span_types,
)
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
MAX_STEP_M = 0.1  # no control point moves farther than this in one step
WINDOW_CP = 4096  # control points optimised together
WINDOW_OVERLAP = 16  # shared by consecutive windows
SPACING_PER_RADIUS = 2.0  # control point spacing of the start, in minimum turning radii
FILLET_FACTOR = 1.1  # the start's corner arcs: this much wider than the optimiser's curvature bound
MU_DOWN = 2.0  # Levenberg-Marquardt damping: divided by this after an accepted step
MU_UP = 8.0  # and multiplied by this after a rejected one
CHECK_REACH_CELLS = 0.1  # the check's sample clearances are capped at radius + this many cells


_TRI_A, _TRI_B = np.tril_indices(8)
_CLOSE_TO_PI = 1e-08 + 1e-05 * abs(-np.pi)  # np.isclose(turn, -pi) in metrics.vertex_turns: |turn + pi| <= this


def _kernel_module():
    """The compiled iteration (:mod:`curvature_kernel`) when numba is available, else None (the
    numpy reference)."""
    if not accel.numba_available():
        return None
    from soadwa_cli.global_planning import curvature_kernel

    return curvature_kernel


def smooth_curvature(grid: GridMap, key_points: np.ndarray, radius: float, min_turning_radius: float,
                     step: float = 0.01, spacing: float | None = None) -> SmoothingResult:
    """Curvature-limited clamped cubic B-spline in the corridor of `key_points`.

    Returns SMOOTHED when the exact checks hold (clearance >= `radius`, discrete curvature <=
    1 / `min_turning_radius` at every vertex of the sampled curve), else CURVATURE_UNMET with the
    reason. Deterministic: the same input gives the same output.

    The iteration runs in the kernels of :mod:`curvature_kernel` when numba is available (they
    call no BLAS). The numpy reference's products run on ~10^4 samples on large maps, past
    OpenBLAS's threading threshold, where each costs far more in threads than in one: it runs with
    BLAS limited to one thread (which also makes its sums independent of the machine's cores).
    """
    if _kernel_module() is not None:
        return _smooth_curvature(grid, key_points, radius, min_turning_radius, step, spacing)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _smooth_curvature(grid, key_points, radius, min_turning_radius, step, spacing)


def _smooth_curvature(grid: GridMap, key_points: np.ndarray, radius: float, min_turning_radius: float,
                      step: float, spacing: float | None) -> SmoothingResult:
    keys = np.asarray(key_points, dtype=float).reshape(-1, 2)
    spacing = float(SPACING_PER_RADIUS * min_turning_radius if spacing is None else spacing)
    P = fillet_start(keys, spacing, min_turning_radius / KAPPA_MARGIN * FILLET_FACTOR)
    problem = _Problem(grid, len(P), radius, min_turning_radius, spacing)
    weights = np.array([W_CLEAR, W_KAPPA])
    m = samples_per_span(step)
    for _ in range(ROUNDS):
        P = problem.solve(P, weights)
        verdict = check(grid, P, radius, min_turning_radius, step, problem.kernel)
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


def check(grid: GridMap, P: np.ndarray, radius: float, min_turning_radius: float, step: float,
          kernel=None) -> Verdict:
    """Sample `P` like every other curve; exact clearance and the metric's discrete curvature.

    With `kernel` (:mod:`curvature_kernel`) the curve, its clearance and its largest discrete
    curvature come from the kernels (:func:`curve_and_clearance_compiled`,
    :func:`curvature_kernel.max_vertex_curvature`: the same floats)."""
    reach = radius + CHECK_REACH_CELLS * grid.resolution
    thresholds = MetricThresholds(min_turning_radius_m=min_turning_radius)
    if kernel is None:
        curve = evaluate(P, step)
        seg_clear = curve_clearance(grid, curve, radius, reach=reach)
        _, kappa = vertex_turns(curve, thresholds)
        kmax = float(kappa.max()) if len(kappa) else 0.0
    else:
        curve, seg_clear = curve_and_clearance_compiled(kernel, grid, P, radius, step, reach)
        kmax = float(kernel.max_vertex_curvature(curve, float(thresholds.min_segment_m),
                                                 float(np.radians(thresholds.corner_angle_deg)), _CLOSE_TO_PI))
    clearance = float(seg_clear.min())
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


def curve_and_clearance_compiled(kernel, grid: GridMap, P: np.ndarray, radius: float, step: float,
                                 reach: float) -> tuple[np.ndarray, np.ndarray]:
    """``evaluate(P, step)`` and its ``curve_clearance(..., reach=reach)`` in kernels
    (:func:`curvature_kernel.curve`, :func:`curvature_kernel.curve_clearance`): the same floats."""
    m = samples_per_span(step)
    bases = span_basis_table(m)
    P = np.ascontiguousarray(P, dtype=float)
    curve = kernel.curve(P, bases, m)
    clear = kernel.curve_clearance(np.ascontiguousarray(grid.occupancy).ravel(), grid.width, grid.height,
                                   float(grid.resolution), float(grid.origin[0]), float(grid.origin[1]),
                                   np.array(grid.bounds, dtype=float), curve, float(reach), float(radius))
    return curve, clear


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
    n_samples = 8 * n_spans + 1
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
        self.kernel = _kernel_module()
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
        self.BD = np.stack([self.B, self.D1, self.D2], axis=1)
        self.e = self.energy / self.q
        self.bb = W_BEND * self.e  # squared row weight of C''
        self.Q1 = (self.D1[:, :, None] * self.D1[:, None, :]).reshape(-1, 16)
        self.Q2b = self.bb[:, None] * (self.D2[:, :, None] * self.D2[:, None, :]).reshape(-1, 16)
        self._index_spans()

    def _index_spans(self) -> None:
        self.starts = np.nonzero(np.r_[True, self.span[1:] != self.span[:-1]])[0]
        self.span_pos = np.cumsum(np.r_[False, self.span[1:] != self.span[:-1]])  # sample -> its span's row
        self.longest_span = int(np.diff(np.r_[self.starts, len(self.span)]).max()) if len(self.span) else 0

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
    def state(self, P: np.ndarray, weights: np.ndarray) -> "_State":
        """Everything the cost and the Gauss-Newton system at P need: the true objective (length +
        speed + bending energy + penalties) and the per-sample derivatives."""
        w_clear, w_kappa = weights
        C, d1, d2 = (self.BD @ P[self.idx]).transpose(1, 0, 2)  # (N, 3, 4) @ (N, 4, 2)
        xp, yp, xpp, ypp = d1[:, 0], d1[:, 1], d2[:, 0], d2[:, 1]
        v2 = np.maximum(xp * xp + yp * yp, 1e-18)
        v = np.sqrt(v2)
        c = xp * ypp - yp * xpp
        kappa = np.abs(c) / (v2 * v)
        dist, normal = self.obstacles(C)
        kgap = kappa - self.kappa_t
        over = np.maximum(kgap, 0.0)
        gap = self.clear_t - dist
        short = np.maximum(gap, 0.0)
        e = self.e
        cost = float(e @ v + self.w_speed * (e @ v2) + (self.bb @ (xpp * xpp + ypp * ypp))
                     + w_kappa * (over @ over) + w_clear * (short @ short))
        return _State(P, cost, C, d1, d2, v, v2, c, over, kgap, short, gap, normal, weights)

    def state_compiled(self, P: np.ndarray, weights: np.ndarray) -> "_State":
        """:meth:`state` in one kernel call (:func:`curvature_kernel.state`; the cost's sums in
        sequential order instead of BLAS's)."""
        w_clear, w_kappa = weights
        cost, *arrays = self.kernel.state(P, self.span, self.B, self.D1, self.D2, self.e, self.bb, self.w_speed,
                                          self.kappa_t, self.clear_t, float(w_clear), float(w_kappa),
                                          *self.obstacles.kernel_args())
        return _State(P, float(cost), *arrays, weights)

    def normal_equations_compiled(self, S: "_State", lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        """``assemble(*system(S), lo, hi)`` in one kernel call (:func:`curvature_kernel.normal_equations`)."""
        w_clear, w_kappa = S.weights
        return self.kernel.normal_equations(self.span, self.B, self.D1, self.D2, self.e, self.bb, self.w_speed,
                                            float(np.sqrt(w_kappa)), float(np.sqrt(w_clear)), S.d1, S.d2, S.v,
                                            S.v2, S.c, S.kgap, S.gap, S.normal, lo, hi)

    def system(self, S: "_State") -> tuple[np.ndarray, np.ndarray]:
        """Per-span gradient J^T r (spans, 8) and J^T J blocks (spans, 8, 8) of the least-squares
        rows at S, with the length majorised at S's own speeds (IRLS): rows sqrt(a) C' (length and
        speed energy), sqrt(b) C'' (bending), and the active curvature and clearance penalties.

        The length and bending rows of a sample give (a D1 D1^T + b D2 D2^T) on its x and its y
        variables alike, from the per-sample products D1 D1^T, D2 D2^T kept with the samples."""
        e = self.e
        a = e / (2 * S.v) + self.w_speed * e  # squared row weight of C'
        xp, yp, xpp, ypp = S.d1[:, 0], S.d1[:, 1], S.d2[:, 0], S.d2[:, 1]
        gx = (a * xp)[:, None] * self.D1 + (self.bb * xpp)[:, None] * self.D2
        gy = (a * yp)[:, None] * self.D1 + (self.bb * ypp)[:, None] * self.D2
        H = a[:, None] * self.Q1 + self.Q2b  # (N, 16)
        n_sp = len(self.starts)
        g_s = np.zeros((n_sp, 8))
        g_s[:, 0::2] = np.add.reduceat(gx, self.starts, axis=0)
        g_s[:, 1::2] = np.add.reduceat(gy, self.starts, axis=0)
        H_s = np.add.reduceat(H, self.starts, axis=0).reshape(n_sp, 4, 4)
        A_s = np.zeros((n_sp, 8, 8))
        A_s[:, 0::2, 0::2] = H_s
        A_s[:, 1::2, 1::2] = H_s
        k, J, r = self.penalty_rows(S, S.kgap > 0, S.gap > 0)
        self.add_rows(g_s, A_s, k, J, r)
        return g_s, A_s

    def penalty_rows(self, S: "_State", kap: np.ndarray, clear: np.ndarray):
        """(samples, Jacobian rows (R, 8), residuals) of the curvature rows sqrt(w_kappa) (kappa -
        kappa_t) at the samples `kap` and the clearance rows sqrt(w_clear) (clear_t - d) at the samples
        `clear` (masks), linearised at S; a residual is negative where the limit is not reached."""
        w_clear, w_kappa = S.weights
        rows, vecs, res = [], [], []
        k = np.flatnonzero(kap)
        if len(k):
            sk = np.sqrt(w_kappa)
            xp, yp, xpp, ypp, c = S.d1[k, 0], S.d1[k, 1], S.d2[k, 0], S.d2[k, 1], S.c[k]
            v2, v = S.v2[k], S.v[k]
            v3, v5 = v2 * v, v2 * v2 * v
            sgn, ac = np.sign(c), np.abs(c)
            J = np.empty((len(k), 8))
            D1, D2 = self.D1[k], self.D2[k]
            J[:, 0::2] = sk * ((sgn * ypp / v3 - 3 * ac * xp / v5)[:, None] * D1 + (-sgn * yp / v3)[:, None] * D2)
            J[:, 1::2] = sk * ((-sgn * xpp / v3 - 3 * ac * yp / v5)[:, None] * D1 + (sgn * xp / v3)[:, None] * D2)
            rows.append(k)
            vecs.append(J)
            res.append(sk * S.kgap[k])
        k = np.flatnonzero(clear)
        if len(k):  # dd/dC is the unit normal
            sc = np.sqrt(w_clear)
            J = np.empty((len(k), 8))
            J[:, 0::2] = (-sc * S.normal[k, 0])[:, None] * self.B[k]
            J[:, 1::2] = (-sc * S.normal[k, 1])[:, None] * self.B[k]
            rows.append(k)
            vecs.append(J)
            res.append(sc * S.gap[k])
        if not rows:
            return np.zeros(0, np.int64), np.zeros((0, 8)), np.zeros(0)
        return np.concatenate(rows), np.concatenate(vecs), np.concatenate(res)

    def add_rows(self, g_s: np.ndarray, A_s: np.ndarray, k: np.ndarray, J: np.ndarray, r: np.ndarray) -> None:
        if len(k):
            where = self.span_pos[k]
            np.add.at(g_s, where, J * r[:, None])
            np.add.at(A_s, where, J[:, :, None] * J[:, None, :])

    def assemble(self, g_s: np.ndarray, A_s: np.ndarray, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        """The gradient (hi - lo,) and the lower band (8, hi - lo) of J^T J over the variables
        lo..hi-1 (x and y of each control point, interleaved) from the per-span blocks."""
        first = 2 * self.span[self.starts]
        base = int(first[0])
        size = int(first[-1]) + 8 - base
        at = first - base
        g = np.bincount((at[:, None] + np.arange(8)).ravel(), weights=g_s.ravel(), minlength=size)
        # lower-band entry (a - b, first + b) of each span's block entry (a, b), a >= b
        target = ((_TRI_A - _TRI_B)[None, :] * size + at[:, None] + _TRI_B[None, :]).ravel()
        band = np.bincount(target, weights=A_s[:, _TRI_A, _TRI_B].ravel(), minlength=8 * size)
        band = band[:8 * size].reshape(8, size)[:, lo - base:hi - base].copy()
        return g[lo - base:hi - base].copy(), band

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
        for name in _SAMPLE_ARRAYS:
            setattr(view, name, getattr(self, name)[lo:hi])
        view._index_spans()
        return view

    def _solve(self, P: np.ndarray, weights: np.ndarray, a: int, b: int) -> np.ndarray:
        """Levenberg-Marquardt over control points a..b-1 (1 <= a < b <= n - 1), the others
        fixed: a banded system over those points' variables only."""
        state = self.state if self.kernel is None else self.state_compiled
        # the kernel sums a span's rows as numpy does up to MAX_SPAN_SAMPLES samples (plans with a
        # spline step of 0.01 m have at most 106)
        compiled_system = self.kernel is not None and self.longest_span <= self.kernel.MAX_SPAN_SAMPLES
        S = state(np.ascontiguousarray(P, dtype=float).copy(), weights)
        mu = 1e-4
        for _ in range(MAX_ITER):
            if not compiled_system:
                g, band = self.assemble(*self.system(S), 2 * a, 2 * b)
            else:
                g, band = self.normal_equations_compiled(S, 2 * a, 2 * b)
            diag = band[0].copy()
            scale = np.maximum(diag, 1e-9)
            accepted = False
            for _ in range(12):
                band[0] = diag + mu * scale
                _, step, info = _pbsv(band, -g, lower=1)  # what solveh_banded calls, without its checks
                if info != 0:
                    mu *= 10
                    continue
                step = step.reshape(-1, 2)
                # a sample moves by at most the largest move of its span's control points
                # (partition of unity): no control point moves more than MAX_STEP_M, less than the
                # width of the clearance penalty's zone, so no step carries the curve across an
                # obstacle without paying the penalty on the way
                biggest = float(np.sqrt((step * step).sum(axis=1).max()))
                if biggest > MAX_STEP_M:
                    step = step * (MAX_STEP_M / biggest)  # the same direction
                trial = S.P.copy()
                trial[a:b] += step
                S2 = state(trial, weights)
                if S2.cost < S.cost:
                    rel = (S.cost - S2.cost) / max(abs(S.cost), 1e-300)
                    S = S2
                    mu = max(mu / MU_DOWN, 1e-9)
                    accepted = True
                    break
                mu *= MU_UP
            if not accepted or rel < TOL:
                break
        return S.P

_SAMPLE_ARRAYS = ("span", "w", "energy", "B", "D1", "D2", "BD", "idx", "e", "bb", "Q1", "Q2b")


@dataclass(frozen=True)
class _State:
    P: np.ndarray
    cost: float
    C: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    v: np.ndarray
    v2: np.ndarray
    c: np.ndarray
    over: np.ndarray
    kgap: np.ndarray
    short: np.ndarray
    gap: np.ndarray
    normal: np.ndarray
    weights: np.ndarray


class ObstacleFinder:
    """Exact distance from points to the nearest occupied square or the border, capped at
    `reach`, and the unit vector pointing away from that nearest obstacle point.

    A square within `reach` of a point lies in the W x W cells from ceil(u - 1/2 - R) on along each
    axis (u the point's coordinate in cells, R = reach / cell, W = floor(2 R + 1) + 1: 2 x 2 cells
    for the 1 m maps' 0.32 m). The occupancy is padded once (free outside: the border is measured
    as four walls), so each query is one gather of those cells per point."""

    def __init__(self, grid: GridMap, reach: float):
        self.grid, self.reach = grid, reach
        self.res, (self.ox, self.oy) = grid.resolution, grid.origin
        R = reach / self.res + 1e-9
        self.R = R
        W = int(np.floor(2 * R + 1)) + 1
        self.pad = W + 2
        self.occ = np.pad(grid.occupancy, self.pad, constant_values=False)
        self.width = self.occ.shape[1]
        off = np.arange(W)
        self.wx, self.wy = (a.ravel() for a in np.meshgrid(off, off))
        self.win = self.wy * self.width + self.wx
        self.flat = self.occ.ravel()
        self.bounds = grid.bounds
        self.normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])

    def kernel_args(self) -> tuple:
        """The finder's parameters as :func:`curvature_kernel.state` takes them."""
        xmin, xmax, ymin, ymax = self.bounds
        W = self.pad - 2
        return (self.flat, int(self.width), int(self.pad), int(self.pad - 2), int(self.grid.width),
                int(self.grid.height), float(self.res), float(self.ox), float(self.oy), float(self.R), int(W),
                float(self.reach), float(xmin), float(xmax), float(ymin), float(ymax))

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if self.R < 0.5:
            return self._near_corner(pts)
        xmin, xmax, ymin, ymax = self.bounds
        walls = np.stack([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]], axis=1)
        wall = np.argmin(walls, axis=1)
        dist = np.minimum(np.maximum(walls[np.arange(len(pts)), wall], 0.0), self.reach)
        normal = self.normals[wall]
        g = self.grid
        u = (pts[:, 0] - self.ox) / self.res
        v = (pts[:, 1] - self.oy) / self.res
        lim = self.pad - 2
        cx0 = np.clip(np.ceil(u - 0.5 - self.R).astype(np.int64), -lim, g.width - 1)
        cy0 = np.clip(np.ceil(v - 0.5 - self.R).astype(np.int64), -lim, g.height - 1)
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


def _near_corner_impl(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The finder when `reach` is less than half a cell: a point at offset (fx, fy) from the centre
    of its cell can only be within reach of the squares of the three cells towards its nearest
    cell corner (sx, sy) = the signs of the offset: across the x edge at h - |fx|, across the y
    edge at h - |fy|, and the diagonal one at the corner, hypot of both (h = half a cell)."""
    xmin, xmax, ymin, ymax = self.bounds
    x, y = pts[:, 0], pts[:, 1]
    walls = np.stack([x - xmin, xmax - x, y - ymin, ymax - y], axis=1)
    wall = np.argmin(walls, axis=1)
    dist = np.minimum(np.maximum(walls[np.arange(len(pts)), wall], 0.0), self.reach)
    normal = self.normals[wall]
    res, h, g = self.res, self.res / 2, self.grid
    lim = self.pad - 2
    u = (x - self.ox) / res
    v = (y - self.oy) / res
    cx = np.clip(np.floor(u + 0.5).astype(np.int64), -lim, g.width + lim - 1)
    cy = np.clip(np.floor(v + 0.5).astype(np.int64), -lim, g.height + lim - 1)
    fx, fy = (u - cx) * res, (v - cy) * res
    sx = np.where(fx < 0, -1, 1)
    sy = np.where(fy < 0, -1, 1)
    base = (cy + self.pad) * self.width + cx + self.pad
    flat = self.flat
    own = flat[base]
    ox_, oy_, od = flat[base + sx], flat[base + sy * self.width], flat[base + sy * self.width + sx]
    ex, ey = h - np.abs(fx), h - np.abs(fy)
    inf = np.inf
    d_x = np.where(ox_, ex, inf)
    d_y = np.where(oy_, ey, inf)
    d_d = np.where(od, np.hypot(ex, ey), inf)
    d = np.minimum(np.minimum(d_x, d_y), d_d)
    d = np.where(own, 0.0, d)
    closer = np.flatnonzero(d < dist)
    if len(closer):
        k = closer
        nx_ = np.where(own[k], fx[k], np.where(d[k] == d_x[k], -sx[k] * 1.0, np.where(d[k] == d_y[k], 0.0, -sx[k] * ex[k])))
        ny_ = np.where(own[k], fy[k], np.where(d[k] == d_x[k], 0.0, np.where(d[k] == d_y[k], -sy[k] * 1.0, -sy[k] * ey[k])))
        norm = np.hypot(nx_, ny_)
        bad = norm <= 1e-12
        nx_ = np.where(bad, 1.0, nx_ / np.where(bad, 1.0, norm))
        ny_ = np.where(bad, 0.0, ny_ / np.where(bad, 1.0, norm))
        normal[k, 0] = nx_
        normal[k, 1] = ny_
        dist[k] = d[k]
    return dist, normal


def _distance_impl(self, pts: np.ndarray) -> np.ndarray:
    """Only the distance (the same value as the first result of the call)."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    xmin, xmax, ymin, ymax = self.bounds
    x, y = pts[:, 0], pts[:, 1]
    dist = np.minimum(np.minimum(np.minimum(x - xmin, xmax - x), np.minimum(y - ymin, ymax - y)), self.reach)
    dist = np.maximum(dist, 0.0)
    g = self.grid
    lim = self.pad - 2
    cx0 = np.clip(np.ceil((x - self.ox) / self.res - 0.5 - self.R).astype(np.int64), -lim, g.width - 1)
    cy0 = np.clip(np.ceil((y - self.oy) / self.res - 0.5 - self.R).astype(np.int64), -lim, g.height - 1)
    occ = self.flat.take(((cy0 + self.pad) * self.width + cx0 + self.pad)[:, None] + self.win[None, :])
    half = self.res / 2
    dx = np.maximum(np.abs(x[:, None] - ((cx0[:, None] + self.wx) * self.res + self.ox)) - half, 0.0)
    dy = np.maximum(np.abs(y[:, None] - ((cy0[:, None] + self.wy) * self.res + self.oy)) - half, 0.0)
    d = np.where(occ, np.hypot(dx, dy), np.inf).min(axis=1)
    return np.minimum(dist, d)


ObstacleFinder._near_corner = _near_corner_impl
ObstacleFinder.distance = _distance_impl


def nearest_obstacle(grid: GridMap, points: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact distance to the nearest occupied square or the border (capped at `reach`) and the unit
    vector pointing away from that nearest obstacle point (:class:`ObstacleFinder`)."""
    return ObstacleFinder(grid, reach)(points)
