"""The curvature smoother's optimisation (:mod:`curvature_smoothing`): its penalised least-squares
problem and the Levenberg-Marquardt search.

Objective. With P_0 = start and P_n = goal fixed, minimise over the other control points

    F(P) = L + w_speed E + w_bend B,   L = sum_k |C'(u_k)| / q,   E = sum_k |C'(u_k)|^2 / q,
                                      B = sum_k |C''(u_k)|^2 / q,

over q = OPT_SAMPLES samples u_k per knot span: L is the length (midpoint rule); the small speed
energy E keeps the parameterisation even (control points cannot bunch up, which would make the
speed vanish and the curvature blow up); the small bending energy B keeps the curve calm.

Constraints, as quadratic penalties on their violation, with margins:

    kappa(u) <= 1 / r_min   ->  w_kappa max(0, kappa - KAPPA_MARGIN / r_min)^2
    d(C(u))  >= r           ->  w_clear max(0, r + CLEAR_MARGIN_M - d)^2

where d is the exact distance to the nearest occupied square or the map border
(:class:`~soadwa_cli.global_planning.curvature_obstacles.ObstacleFinder`), imposed at the q
samples per span and at every sample of the full sampling where an exact check found the curve
too tight or too close (an active set that grows between rounds, :meth:`_Problem.add_samples`).

Method. The length is minimised by iteratively reweighted least squares (|v| <= (|v|^2 / |v_0| +
|v_0|) / 2, tight at the current speeds) and the whole sum of squares by Levenberg-Marquardt.
Every residual of a sample on span j depends only on P_j..P_{j+3}, so the normal matrix is banded
(7 sub-diagonals in the interleaved (x, y) variables) and each step is one banded Cholesky
solve, O(n). Jacobians are analytic: dkappa/dC' and dkappa/dC'' from the curvature formula, and
dd/dC = the unit vector from the nearest obstacle point. A sample moves by at most the largest
move of its span's control points (partition of unity), so each step is scaled to move no
control point farther than MAX_STEP_M, less than the clearance penalty's zone: no step can carry
the curve across an obstacle without paying on the way.

Damping. Each round starts with mu = MU_START (relative to the diagonal: A + mu diag(max(A_jj, 1e-9))),
divided by MU_DOWN after an accepted step and multiplied by MU_UP after a rejected one.

Stop. A round ends after MAX_ITER steps, when no damped step lowers the cost, when one step lowers
it by less than a relative TOL, or (:meth:`_Problem._settled`) when the last STOP_STEPS steps
together lowered it by less than a relative STOP_TOL while every optimisation sample already keeps
STOP_SLACK of both margins (kappa - kappa_t <= STOP_SLACK (1 / r_min - kappa_t), clear_t - d <=
STOP_SLACK CLEAR_MARGIN_M): the curve is feasible with room to spare and only creeping shorter.

With numba, each step's state (:meth:`_Problem.state_compiled`) and normal equations
(:meth:`_Problem.normal_equations_compiled`) run in the kernels of :mod:`curvature_kernel`
(:func:`_kernel_module`); :meth:`_Problem.state`, :meth:`_Problem.system` and
:meth:`_Problem.assemble` are their numpy reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import copy

import numpy as np
from scipy.linalg.lapack import dpbsv as _pbsv

from soadwa_cli import accel
from soadwa_cli.global_planning.bspline import DEGREE, span_basis, span_types
from soadwa_cli.global_planning.curvature_obstacles import ObstacleFinder
from soadwa_cli.global_planning.curvature_params import (
    CLEAR_MARGIN_M,
    KAPPA_MARGIN,
    MAX_ITER,
    MAX_STEP_M,
    MU_DOWN,
    MU_START,
    MU_UP,
    OPT_SAMPLES,
    STOP_SLACK,
    STOP_STEPS,
    STOP_TOL,
    TOL,
    W_BEND,
    W_SPEED,
    WINDOW_CP,
    WINDOW_OVERLAP,
)
from soadwa_cli.grids.grid import GridMap

_TRI_A, _TRI_B = np.tril_indices(8)


def _kernel_module():
    """The compiled iteration (:mod:`curvature_kernel`) when numba is available, else None (the
    numpy reference)."""
    if not accel.numba_available():
        return None
    from soadwa_cli.global_planning import curvature_kernel

    return curvature_kernel


class _Problem:
    """The penalised least-squares problem over the control points (end points fixed)."""

    def __init__(self, grid: GridMap, n_control: int, radius: float, min_turning_radius: float, spacing: float):
        self.grid = grid
        self.n = n_control
        self.spans = n_control - DEGREE
        self.q = OPT_SAMPLES
        self.kappa_t = KAPPA_MARGIN / min_turning_radius
        self.clear_t = radius + CLEAR_MARGIN_M
        # the stop rule's bounds on the penalties' violations (kappa - kappa_t, clear_t - d)
        self.over_ok = STOP_SLACK * (1.0 / min_turning_radius - self.kappa_t)
        self.short_ok = STOP_SLACK * CLEAR_MARGIN_M
        self.w_speed = W_SPEED / spacing
        self.left, self.right = span_types(self.spans)
        self.obstacles = ObstacleFinder(grid, self.clear_t)
        self.kernel = _kernel_module()
        self.evaluations = {"state": 0, "system": 0}  # of the search, in Python or in its kernel (the tests compare them)
        span = np.repeat(np.arange(self.spans), self.q)
        w = np.tile(np.arange(self.q) / self.q, self.spans)
        self._set_samples(span, w, np.ones(len(span), dtype=bool), grid=True)

    def _grid_basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_basis` of the initial samples (span j's q rows at w = 0, 1/q, ..., (q-1)/q, spans in
        order): per kind of span (its (left, right), at most 7 of them) one table of q rows, the same
        tables :meth:`_basis` reads (span_basis's, for the same w), gathered by span."""
        kinds, which = np.unique(self.left * 8 + self.right, return_inverse=True)
        w = np.arange(self.q) / self.q
        tables = np.stack([np.stack([span_basis(int(k) // 8, int(k) % 8, w, d) for d in range(3)]) for k in kinds])
        rows = tables[which]  # (spans, 3, q, 4)
        return tuple(np.ascontiguousarray(rows[:, d].reshape(-1, 4)) for d in range(3))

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

    def _set_samples(self, span: np.ndarray, w: np.ndarray, energy: np.ndarray, grid: bool = False) -> None:
        """The samples (span, w, energy), sorted by span then w, and their basis rows; `grid`: they
        are the initial ones, already in that order (:meth:`_grid_basis`)."""
        order = np.lexsort((w, span)) if not grid else np.arange(len(span))
        self.span, self.w, self.energy = span[order], w[order], energy[order]
        self.B, self.D1, self.D2 = self._grid_basis() if grid else self._basis(self.span, self.w)
        self.e = self.energy / self.q
        self.bb = W_BEND * self.e  # squared row weight of C''
        for name in _REFERENCE_ARRAYS:  # made again from the samples when the reference needs them
            self.__dict__.pop(name, None)
        self._index_spans()

    def _reference_arrays(self) -> None:
        """The per-sample arrays only the numpy reference (:meth:`state`, :meth:`system`) reads,
        made on first use: the index rows idx, the stacked basis BD, and the products D1 D1^T and
        bb D2 D2^T (Q1, Q2b), each a function of its sample's rows alone."""
        if "Q2b" in self.__dict__:
            return
        self.idx = self.span[:, None] + np.arange(4)[None, :]
        self.BD = np.stack([self.B, self.D1, self.D2], axis=1)
        self.Q1 = (self.D1[:, :, None] * self.D1[:, None, :]).reshape(-1, 16)
        self.Q2b = self.bb[:, None] * (self.D2[:, :, None] * self.D2[:, None, :]).reshape(-1, 16)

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
        self.evaluations["state"] += 1
        self._reference_arrays()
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
        self.evaluations["state"] += 1
        cost, *arrays = self.kernel.state(P, self.span, self.B, self.D1, self.D2, self.e, self.bb, self.w_speed,
                                          self.kappa_t, self.clear_t, float(w_clear), float(w_kappa),
                                          *self.obstacles.kernel_args())
        return _State(P, float(cost), *arrays, weights)

    def normal_equations_compiled(self, S: "_State", lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        """``assemble(*system(S), lo, hi)`` in one kernel call (:func:`curvature_kernel.normal_equations`)."""
        w_clear, w_kappa = S.weights
        self.evaluations["system"] += 1
        return self.kernel.normal_equations(self.span, self.B, self.D1, self.D2, self.e, self.bb, self.w_speed,
                                            float(np.sqrt(w_kappa)), float(np.sqrt(w_clear)), S.d1, S.d2, S.v,
                                            S.v2, S.c, S.kgap, S.gap, S.normal, lo, hi)

    def system(self, S: "_State") -> tuple[np.ndarray, np.ndarray]:
        """Per-span gradient J^T r (spans, 8) and J^T J blocks (spans, 8, 8) of the least-squares
        rows at S, with the length majorised at S's own speeds (IRLS): rows sqrt(a) C' (length and
        speed energy), sqrt(b) C'' (bending), and the active curvature and clearance penalties.

        The length and bending rows of a sample give (a D1 D1^T + b D2 D2^T) on its x and its y
        variables alike, from the per-sample products D1 D1^T, D2 D2^T kept with the samples."""
        self.evaluations["system"] += 1
        self._reference_arrays()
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
        for name in _SAMPLE_ARRAYS + _REFERENCE_ARRAYS:
            if name in self.__dict__:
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
        if compiled_system:
            return self._solve_compiled(P, weights, a, b)
        S = state(np.ascontiguousarray(P, dtype=float).copy(), weights)
        mu = MU_START
        costs = [S.cost]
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
            costs.append(S.cost)
            if self._settled(costs, S.over, S.short):
                break
        return S.P

    def _settled(self, costs: list[float], over: np.ndarray, short: np.ndarray) -> bool:
        """The stop rule besides TOL: the cost fell by less than a relative STOP_TOL over the last
        STOP_STEPS steps, (c_{k-STOP_STEPS} - c_k) / |c_k| < STOP_TOL, and every optimisation sample
        keeps STOP_SLACK of both margins: max(kappa - kappa_t) <= STOP_SLACK (1 / r_min - kappa_t)
        and max(clear_t - d) <= STOP_SLACK CLEAR_MARGIN_M (the check, with 100 samples a span, may
        still find a sample between them too tight: then the next round goes on)."""
        if len(costs) <= STOP_STEPS:
            return False
        if not (costs[-1 - STOP_STEPS] - costs[-1]) / max(abs(costs[-1]), 1e-300) < STOP_TOL:
            return False
        return bool(over.max(initial=0.0) <= self.over_ok and short.max(initial=0.0) <= self.short_ok)

    def _solve_compiled(self, P: np.ndarray, weights: np.ndarray, a: int, b: int) -> np.ndarray:
        """:meth:`_solve` in one kernel call (:func:`curvature_lm_kernel.solve_window`): the same
        steps and decisions, its Cholesky solve in LAPACK's reference order."""
        from soadwa_cli.global_planning.curvature_lm_kernel import solve_window

        w_clear, w_kappa = weights
        out, n_state, n_system = solve_window(
            np.ascontiguousarray(P, dtype=float), a, b, self.span, self.B, self.D1, self.D2, self.e, self.bb,
            self.w_speed, self.kappa_t, self.clear_t, float(w_clear), float(w_kappa), *self.obstacles.kernel_args(),
            MAX_ITER, MAX_STEP_M, TOL, MU_START, MU_DOWN, MU_UP, STOP_STEPS, STOP_TOL, self.over_ok, self.short_ok)
        self.evaluations["state"] += n_state
        self.evaluations["system"] += n_system
        return out

_SAMPLE_ARRAYS = ("span", "w", "energy", "B", "D1", "D2", "e", "bb")
_REFERENCE_ARRAYS = ("BD", "idx", "Q1", "Q2b")  # made on first use (_Problem._reference_arrays)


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
