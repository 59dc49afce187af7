"""Quasi-uniform (clamped) cubic B-spline smoothing of the key points (SPEC 3.3).

The curve of order k = 4 (degree p = 3) with control points P_0..P_n is

    C(u) = sum_i N_{i,p}(u) P_i,   u in [0, n - p + 1],

with the Cox-de Boor recursion

    N_{i,0}(u) = 1 if t_i <= u < t_{i+1} else 0,
    N_{i,p}(u) = (u - t_i) / (t_{i+p} - t_i) N_{i,p-1}(u)
               + (t_{i+p+1} - u) / (t_{i+p+1} - t_{i+1}) N_{i+1,p-1}(u)     (0/0 := 0),

on the clamped knot vector t = (0, 0, 0, 0, 1, 2, ..., n-p, n-p+1, n-p+1, n-p+1, n-p+1): the end
knots are repeated k times, so C(0) = P_0 (the start) and C(end) = P_n (the goal); the interior
knots are uniform. The curve is sampled m = round(1 / step) times per unit knot span (every 0.01
of a span, as in the article), plus the end point.

Evaluation is local. On span j (u in [j, j+1)) only N_j..N_{j+3} are non-zero, and they depend on
the knots t_j..t_{j+7} relative to j, which are the same for every span at least 3 spans from
either end. Each span is evaluated from a small table of its four basis functions at the local
parameters w = 0, 1/m, ..., (m-1)/m, computed by the same Cox-de Boor recursion on its relative
knots. The value of a span therefore depends only on its four control points and its position
relative to the ends, never on the length of the whole curve, which lets the smoother re-evaluate
only the spans an insertion changes (and gives the same floats as a full evaluation).

With fewer than 4 key points, points are inserted at the middle of the longest leg until there
are 4. Where the sampled curve comes closer than the robot radius to an occupied square (it cut a
corner), the corner nearest to the collision is hugged: two control points are put on its legs at
distance s from it, P_i - s e_in and P_i + s e_out, s = half the shorter leg, shrinking by 0.7
while the curve still collides there. A collision far from every corner (the middle of a long leg,
next to an S-bend) instead gets a control point on the leg at the foot of the perpendicular. This
repeats, worst collision first, until the curve is free or the insertion budget is spent (status
FAILED, never a silently unsafe curve).

The control polygon never backtracks. On a leg of length L between key points a and b, the hug
distances at its two ends are clipped so that s_a + s_b <= L - g, g = HUG_GAP x L: each end keeps
what it asked for if that fits, and two ends that both ask for more than (L - g) / 2 get
(L - g) / 2 each. The clip is applied every time the polygon is built, so it holds again after
every insertion (a foot point splits a leg; the hugs next to it are clipped on the shorter leg).
Consecutive control points along every leg are therefore in order.

Costs (keyword ``costs``, the planner's cost grid: :mod:`cost_rule`): the curve may not pass a cell
costing more than L, the highest cost of the cells the key polyline passes and of their eight
neighbours. A sample whose cell costs more than L is a violation there, fixed like a collision (a
foot point on a long leg, else the nearest corner hugged or hugged tighter); collisions come first,
then the first sample of the highest cost above L. A curve that still breaks the rule when the loop
ends is FAILED with the cost in the reason. The end point is a key point, whose cell costs at most L.

Cusp (what the property tests rule out): a sampled curve has a cusp where its heading, unwrapped
along the curve, changes by more than CUSP_ANGLE_DEG = 150 degrees within CUSP_ARC_M = 0.1 m of
arc length (:func:`find_cusps`). A curve that the robot can follow turns 150 degrees over at least
r_min x 2.6 m of arc, far more than 0.1 m for any r_min above 4 cm; a backtracking control
polygon gives a 180 degree reversal within a few samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from soadwa_cli.accel import PLANNING_MIN_CELLS, use_compiled
from soadwa_cli.global_planning.cost_rule import cell_costs, check_costs, cost_reason, polyline_cost_limit
from soadwa_cli.grids.geometry import point_clearance, segments_clearance
from soadwa_cli.grids.grid import GridMap

DEGREE = 3
MIN_HUG_M = 0.02  # a corner hugged closer than this cannot be tightened further
CORNER_REACH_M = 1.0  # a collision farther than this from a leg's ends is fixed on the leg itself
HUG_GAP = 0.02  # fraction of a leg kept free between the hugging points of its two ends
# Insertion budget per key point. Table 1's maps need at most 2.1 per key point (19 at most on a
# 30 x 30 map), so 6 leaves room; the budget never drops below the former fixed 60.
INSERTIONS_PER_KEY = 6
MIN_INSERTIONS = 60
CUSP_ANGLE_DEG = 150.0
CUSP_ARC_M = 0.1


class SmoothingStatus(str, Enum):
    SMOOTHED = "smoothed"
    FAILED = "smoothing_failed"
    CURVATURE_UNMET = "curvature_unmet"  # curvature smoother: no curve met r_min and the clearance


@dataclass(frozen=True)
class SmoothingResult:
    status: SmoothingStatus
    control_points: np.ndarray  # (N, 2)
    curve: np.ndarray  # (M, 2) samples from start to goal
    insertions: int
    clearance: float  # smallest clearance of the sampled curve, metres
    reason: str = ""  # why the status is not SMOOTHED (empty otherwise)


def clamped_knots(n_control: int, degree: int = DEGREE) -> np.ndarray:
    """Clamped uniform knot vector for `n_control` control points."""
    if n_control < degree + 1:
        raise ValueError(f"need at least {degree + 1} control points")
    spans = n_control - degree
    return np.concatenate([np.zeros(degree), np.arange(spans + 1, dtype=float), np.full(degree, float(spans))])


def basis_matrix(knots: np.ndarray, degree: int, u: np.ndarray) -> np.ndarray:
    """(len(u), n_control) matrix of N_{i,degree}(u) by the Cox-de Boor recursion.

    The last knot is included: u == t_end evaluates with the last non-empty span, so the curve
    ends exactly at the last control point.
    """
    t = np.asarray(knots, dtype=float)
    u = np.asarray(u, dtype=float)
    n_basis0 = len(t) - 1
    last_span = np.max(np.nonzero(t[:-1] < t[1:])[0])
    N = ((t[None, :-1] <= u[:, None]) & (u[:, None] < t[None, 1:])).astype(float)
    N[u >= t[-1], :] = 0.0
    N[u >= t[-1], last_span] = 1.0
    for p in range(1, degree + 1):
        n_basis = n_basis0 - p
        left_den = t[p:p + n_basis] - t[:n_basis]
        right_den = t[p + 1:p + 1 + n_basis] - t[1:1 + n_basis]
        with np.errstate(divide="ignore", invalid="ignore"):
            left = np.where(left_den > 0, (u[:, None] - t[None, :n_basis]) / left_den, 0.0)
            right = np.where(right_den > 0, (t[None, p + 1:p + 1 + n_basis] - u[:, None]) / right_den, 0.0)
        N = left * N[:, :n_basis] + right * N[:, 1:n_basis + 1]
    return N


def samples_per_span(step: float) -> int:
    """m = round(1 / step) samples per unit knot span (at least 1)."""
    return max(1, int(round(1.0 / step)))


def span_types(n_spans: int) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) of each span j: min(j, 3) and min(n_spans - j, 4), its place among the ends."""
    j = np.arange(n_spans)
    return np.minimum(j, DEGREE), np.minimum(n_spans - j, DEGREE + 1)


def span_basis(left: int, right: int, w: np.ndarray, derivative: int = 0) -> np.ndarray:
    """(len(w), 4) values of N_j..N_{j+3} (or their `derivative`-th derivative) on a span of type
    (left, right) at local parameters w in [0, 1].

    The relative knots t_{j+o} - j = clip(o - 3, -left, right), o = 0..7, hold the whole
    dependence on the span's place in the curve.
    """
    w = np.asarray(w, dtype=float)
    key = (int(left), int(right), int(derivative), w.tobytes())
    table = _SPAN_BASIS.get(key)
    if table is None:
        local = np.clip(np.arange(2 * DEGREE + 2) - DEGREE, -left, right).astype(float)
        table = basis_matrix(local, DEGREE, w) if derivative == 0 else _span_derivative_basis(local, w, derivative)
        table.setflags(write=False)
        if len(_SPAN_BASIS) < 4096:  # the tables are pure functions of the key
            _SPAN_BASIS[key] = table
    return table


_SPAN_BASIS: dict = {}


def _span_derivative_basis(local: np.ndarray, w: np.ndarray, derivative: int) -> np.ndarray:
    """The `derivative`-th derivative of the four span basis functions, by the B-spline rule
    d/du N_{i,p} = p / (t_{i+p} - t_i) N_{i,p-1} - p / (t_{i+p+1} - t_{i+1}) N_{i+1,p-1} (0/0 := 0),
    written as a matrix A_p from the order p-1 to the order p functions and applied `derivative`
    times: D^d N_3 = N_{3-d} (A_3 A_2 ... A_{4-d})^T."""
    chain = np.eye(DEGREE + 1)
    n_knots = len(local)
    for p in range(DEGREE, DEGREE - derivative, -1):
        n_p = n_knots - 1 - p
        A = np.zeros((n_p, n_p + 1))
        i = np.arange(n_p)
        with np.errstate(divide="ignore", invalid="ignore"):
            left = local[i + p] - local[i]
            right = local[i + p + 1] - local[i + 1]
            A[i, i] = np.where(left > 0, p / np.where(left > 0, left, 1.0), 0.0)
            A[i, i + 1] = -np.where(right > 0, p / np.where(right > 0, right, 1.0), 0.0)
        chain = chain @ A
    return basis_matrix(local, DEGREE - derivative, w) @ chain.T


def spans_curve(control_points: np.ndarray, spans: np.ndarray, m: int,
                bases: dict | None = None) -> np.ndarray:
    """(len(spans), m, 2) samples of the given spans at w = 0, 1/m, ..., (m-1)/m.

    `bases` caches the span basis tables between calls (keyed by span type); by default a module-wide
    cache (the tables depend on the span type and m only).
    """
    P = np.asarray(control_points, dtype=float)
    bases = _BASES if bases is None else bases
    n_spans = len(P) - DEGREE
    spans = np.asarray(spans, dtype=np.int64)
    left, right = span_types(n_spans)
    kind = left[spans] * 8 + right[spans]
    w = np.arange(m) / m
    out = np.empty((len(spans), m, 2))
    for k in np.unique(kind):
        sel = np.nonzero(kind == k)[0]
        B = bases.get((int(k), m))
        if B is None:
            B = bases[(int(k), m)] = span_basis(int(k) // 8, int(k) % 8, w)
            B.setflags(write=False)
        J = spans[sel]
        # a fixed order of elementwise products and sums: the same floats whatever the batch
        acc = B[None, :, 0, None] * P[J][:, None, :]
        acc = acc + B[None, :, 1, None] * P[J + 1][:, None, :]
        acc = acc + B[None, :, 2, None] * P[J + 2][:, None, :]
        out[sel] = acc + B[None, :, 3, None] * P[J + 3][:, None, :]
    return out


_BASES: dict = {}  # (kind, m) -> the span basis table: a pure function of its key, computed once


def evaluate(control_points: np.ndarray, step: float = 0.01) -> np.ndarray:
    """Sample the clamped cubic B-spline m = round(1/step) times per unit knot span, end included."""
    P = np.asarray(control_points, dtype=float)
    clamped_knots(len(P))  # validates the count
    n_spans = len(P) - DEGREE
    m = samples_per_span(step)
    curve = np.empty((n_spans * m + 1, 2))
    curve[:-1] = spans_curve(P, np.arange(n_spans), m).reshape(-1, 2)
    curve[-1] = P[-1]  # C(end) = P_n exactly (clamped)
    return curve


def ensure_min_points(points: np.ndarray, minimum: int = DEGREE + 1) -> np.ndarray:
    """Insert midpoints of the longest leg until there are `minimum` points."""
    pts = [np.asarray(p, dtype=float) for p in points]
    while len(pts) < minimum:
        legs = [np.hypot(*(pts[i + 1] - pts[i])) for i in range(len(pts) - 1)]
        i = int(np.argmax(legs))
        pts.insert(i + 1, (pts[i] + pts[i + 1]) / 2)
    return np.array(pts)


def hug_polygon(keys: np.ndarray, hug: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Control polygon of `keys` with the corners where hug[i] is not NaN hugged at distance hug[i].

    Returns the polygon and, per key point, the clipped hug distances actually used on its incoming
    and outgoing legs (NaN where not hugged). See the module docstring for the clip.
    """
    K = np.asarray(keys, dtype=float)
    n = len(K)
    hug = np.asarray(hug, dtype=float).copy()
    hug[[0, -1]] = np.nan  # start and goal are never hugged
    hugged = ~np.isnan(hug)
    d = K[1:] - K[:-1]
    length = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.where(length[:, None] > 0, d / length[:, None], 0.0)
    want_out = np.where(hugged[:-1], hug[:-1], 0.0)  # at the start of each leg
    want_in = np.where(hugged[1:], hug[1:], 0.0)  # at the end of each leg
    cap = np.maximum(length * (1.0 - HUG_GAP), 0.0)
    half = cap / 2
    s_out = np.maximum(np.minimum(want_out, np.maximum(half, cap - want_in)), 0.0)
    s_in = np.maximum(np.minimum(want_in, np.maximum(half, cap - want_out)), 0.0)
    counts = np.where(hugged, 3, 1)
    first = np.cumsum(counts) - counts
    P = np.empty((int(counts.sum()), 2))
    P[first + np.where(hugged, 1, 0)] = K
    h = np.nonzero(hugged)[0]
    P[first[h]] = K[h] - s_in[h - 1, None] * e[h - 1]
    P[first[h] + 2] = K[h] + s_out[h, None] * e[h]
    used_in = np.full(n, np.nan)
    used_out = np.full(n, np.nan)
    used_in[h] = s_in[h - 1]
    used_out[h] = s_out[h]
    return P, used_in, used_out


def corner_polygon(key_points: np.ndarray, hug: dict[int, float]) -> np.ndarray:
    """Control polygon: the key points, with P_i - s e_in and P_i + s e_out around each hugged corner i."""
    K = np.asarray(key_points, dtype=float)
    arr = np.full(len(K), np.nan)
    for i, s in hug.items():
        arr[i] = s
    return hug_polygon(K, arr)[0]


def smooth_path(grid: GridMap, key_points: np.ndarray, radius: float, step: float = 0.01,
                insert_fraction: float = 0.5, shrink: float = 0.7, max_insertions: int | None = None, *,
                costs: np.ndarray | None = None) -> SmoothingResult:
    """Smooth `key_points` into a collision-free clamped cubic B-spline.

    A corner that the curve cuts into an obstacle gets two extra control points on its legs at
    distance s = `insert_fraction` x the shorter leg; while it still collides there, s shrinks by
    `shrink`. A collision far from every corner (the middle of a leg, next to an S-bend) instead
    gets a control point on the leg at the foot of the perpendicular from the collision. The curve
    hugs a corner only as tightly as the obstacles force it to, which keeps its curvature as low as
    the clearance allows. `max_insertions` defaults to max(60, 6 x key points). `costs` (uint8
    [y, x], the grid's shape; None: no cost rule) adds the cost rule (module docstring): a sample in
    a cell costing more than :func:`~soadwa_cli.global_planning.cost_rule.polyline_cost_limit` of
    the key points is fixed like a collision.

    The loop runs in a kernel (unless ``SOADWA_REFERENCE=1``) (:func:`smooth_path_compiled`: the same result float for float, tested); otherwise
    in numpy (:func:`smooth_path_python`).
    """
    costs = check_costs(costs, grid)
    if use_compiled(grid.width * grid.height, PLANNING_MIN_CELLS):
        keys = ensure_min_points(np.asarray(key_points, dtype=float))
        budget = max(MIN_INSERTIONS, INSERTIONS_PER_KEY * len(keys)) if max_insertions is None else max_insertions
        return smooth_path_compiled(grid, keys, radius, step, insert_fraction, shrink, budget, costs)
    return smooth_path_python(grid, key_points, radius, step, insert_fraction, shrink, max_insertions, costs)


def smooth_path_python(grid: GridMap, key_points: np.ndarray, radius: float, step: float = 0.01,
                       insert_fraction: float = 0.5, shrink: float = 0.7,
                       max_insertions: int | None = None, costs: np.ndarray | None = None) -> SmoothingResult:
    """:func:`smooth_path` in numpy (an :class:`IncrementalCurve`): the reference of the kernel."""
    keys = ensure_min_points(np.asarray(key_points, dtype=float))
    budget = max(MIN_INSERTIONS, INSERTIONS_PER_KEY * len(keys)) if max_insertions is None else max_insertions
    hug = np.full(len(keys), np.nan)
    costs = check_costs(costs, grid)
    limit = 0 if costs is None else polyline_cost_limit(grid, costs, keys)
    state = IncrementalCurve(grid, radius, samples_per_span(step), costs)
    insertions = 0
    while True:
        P, used_in, used_out = hug_polygon(keys, hug)
        span, k, lowest = state.update(P)
        c_span, c_k, worst = state.worst_cost()
        if lowest >= radius:
            if worst <= limit:
                return SmoothingResult(SmoothingStatus.SMOOTHED, P, state.curve(), insertions, lowest)
            span, k = c_span, c_k  # clear of obstacles: fix the highest cost instead
        if insertions >= budget or len(keys) < 3:
            return SmoothingResult(SmoothingStatus.FAILED, P, state.curve(), insertions, lowest,
                                   failure_reason(1 if len(keys) >= 3 else 2, worst, limit))
        hit = state.sample(span, k)
        leg, foot, along = nearest_leg(keys, hit)
        if min(along, 1.0 - along) * np.hypot(*(keys[leg + 1] - keys[leg])) > CORNER_REACH_M:
            # the curve left the middle of a straight leg: pin it to the leg there
            keys = np.vstack([keys[:leg + 1], foot, keys[leg + 1:]])
            hug = np.insert(hug, leg + 1, np.nan)
            insertions += 1
            continue
        interior = np.arange(1, len(keys) - 1)
        by_distance = interior[np.argsort(np.hypot(*(keys[interior] - hit).T), kind="stable")]
        used = np.fmax(used_in, used_out)  # the hug in force (after the clip)
        # the nearest corner that can still be hugged more tightly
        open_corners = by_distance[np.isnan(used[by_distance]) | (used[by_distance] > MIN_HUG_M)]
        if not len(open_corners):
            return SmoothingResult(SmoothingStatus.FAILED, P, state.curve(), insertions, lowest,
                                   failure_reason(3, worst, limit))
        corner = int(open_corners[0])
        if np.isnan(used[corner]):
            legs = np.hypot(*(keys[[corner - 1, corner + 1]] - keys[corner]).T)
            hug[corner] = insert_fraction * float(legs.min())
        else:
            hug[corner] = shrink * float(used[corner])
        insertions += 1


_REASONS = ("", "insertion budget spent", "too few key points", "every corner fully hugged")


def failure_reason(code: int, worst: int, limit: int) -> str:
    """The reason of failure `code` (1 budget spent, 2 too few key points, 3 every corner fully
    hugged), followed by the cost rule's when the curve's highest cell cost `worst` exceeds `limit`."""
    return _REASONS[code] if worst <= limit else f"{_REASONS[code]}; {cost_reason(worst, limit)}"


def span_basis_table(m: int) -> np.ndarray:
    """Every span type's basis at `m` samples, as the kernels take them: row ``left * 8 + right``
    holds :func:`span_basis` (left, right, w) for w = 0, 1/m, ..., (m-1)/m."""
    bases = np.zeros((64, m, 4))
    w = np.arange(m) / m
    for left in range(DEGREE + 1):
        for right in range(1, DEGREE + 2):
            bases[left * 8 + right] = span_basis(left, right, w)
    return bases


def smooth_path_compiled(grid: GridMap, keys: np.ndarray, radius: float, step: float, insert_fraction: float,
                         shrink: float, budget: int, costs: np.ndarray | None = None) -> SmoothingResult:
    """:func:`smooth_path` in the numba kernel :func:`soadwa_cli.global_planning.bspline_kernel.smooth_bspline`: the same
    control points, curve, insertions, clearance and reason (`keys` already has at least 4 points;
    `costs`: the cost rule's grid or None; raises ImportError without numba)."""
    m = samples_per_span(step)
    bases = span_basis_table(m)
    from soadwa_cli.global_planning.bspline_kernel import smooth_bspline

    costs = check_costs(costs, grid)
    limit = 0 if costs is None else polyline_cost_limit(grid, costs, keys)
    flat = np.zeros(0, np.uint8) if costs is None else np.ascontiguousarray(costs).ravel()
    status, P, insertions, lowest, reason, worst = smooth_bspline(
        np.ascontiguousarray(keys, dtype=float), np.ascontiguousarray(grid.occupancy).ravel(), grid.width,
        grid.height, float(grid.resolution), float(grid.origin[0]), float(grid.origin[1]),
        np.array(grid.bounds, dtype=float), float(radius), bases, float(insert_fraction), float(shrink), int(budget),
        HUG_GAP, MIN_HUG_M, CORNER_REACH_M, flat, int(limit))
    curve = evaluate(P, step)
    return SmoothingResult(SmoothingStatus.SMOOTHED if status == 0 else SmoothingStatus.FAILED, P, curve,
                           int(insertions), float(lowest), failure_reason(reason, int(worst), limit) if reason else "")


def nearest_leg(keys: np.ndarray, point: np.ndarray) -> tuple[int, np.ndarray, float]:
    """Index of the polygon leg nearest to `point`, the foot of the perpendicular and its fraction."""
    a, b = keys[:-1], keys[1:]
    ab = b - a
    t = np.clip(((point - a) * ab).sum(axis=1) / np.maximum((ab ** 2).sum(axis=1), 1e-12), 0.0, 1.0)
    foot = a + t[:, None] * ab
    i = int(np.argmin(np.hypot(*(foot - point).T)))
    return i, foot[i], float(t[i])


_nearest_leg = nearest_leg  # former private name


def segment_clearance_from_ends(grid: GridMap, a: np.ndarray, b: np.ndarray, clear_a: np.ndarray,
                                clear_b: np.ndarray, radius: float) -> np.ndarray:
    """Clearance of segments a[i]-b[i] whose end point clearances (capped at radius + one cell)
    are known.

    Point clearance is 1-Lipschitz, so every point of a segment of length l keeps at least
    (c_a + c_b - l) / 2. A segment where that bound reaches the radius is clear and is given
    min(c_a, c_b); every other segment gets the exact segment test. Below the radius the values
    are therefore exact, and no clear segment is reported below the radius.
    """
    seg_len = np.hypot(*(b - a).T)
    lower = (clear_a + clear_b - seg_len) / 2
    clear = np.minimum(clear_a, clear_b)
    doubtful = np.nonzero(lower < radius)[0]
    if len(doubtful):
        clear[doubtful] = segments_clearance(grid, a[doubtful], b[doubtful], reach=radius + grid.resolution)
    return clear


def curve_clearance(grid: GridMap, curve: np.ndarray, radius: float, reach: float | None = None) -> np.ndarray:
    """Clearance of each segment of the sampled curve, capped at radius + one cell: exact below the
    radius, and never below it for a clear segment (:func:`segment_clearance_from_ends`).

    `reach` (default radius + one cell) caps the sample clearances instead: any cap above the
    radius gives the same exact values below the radius; a smaller one looks at fewer cells."""
    curve = np.asarray(curve, dtype=float)
    ends = point_clearance(grid, curve, reach=radius + grid.resolution if reach is None else reach)
    return segment_clearance_from_ends(grid, curve[:-1], curve[1:], ends[:-1], ends[1:], radius)


class IncrementalCurve:
    """The sampled curve of a changing control polygon and its clearance, re-evaluated locally.

    A span's samples depend only on its four control points and its type (place among the ends),
    so spans of the new polygon whose control points and type equal those of the old one at the
    same index (a common prefix) or at the same distance from the end (a common suffix) keep their
    samples and point clearances. The segment clearances of a span also depend on the first sample
    of the next span, so the last span of the prefix is measured again. The result equals
    ``evaluate`` and ``curve_clearance`` of the whole polygon float for float. With `costs` (the
    cost rule's grid) each span also keeps its samples' cell costs (:func:`cost_rule.cell_costs`).
    """

    def __init__(self, grid: GridMap, radius: float, m: int, costs: np.ndarray | None = None):
        self.grid, self.radius, self.m, self.costs = grid, radius, m, costs
        self.scost: list[np.ndarray] = []  # per span: the cell costs of its samples (m,), with costs
        self.span_cost = np.zeros(0, np.int64)
        self.reach = radius + grid.resolution
        self.P: np.ndarray | None = None
        self.bases: dict = _BASES
        self.end_clear: float | None = None
        # per span: samples (m, 2), point clearances (m,), segment clearances (m,)
        self.samples: list[np.ndarray] = []
        self.pclear: list[np.ndarray] = []
        self.sclear: list[np.ndarray] = []
        self.span_min = np.zeros(0)

    def update(self, P: np.ndarray) -> tuple[int, int, float]:
        """Take the polygon `P`; return the (span, sample) of the first smallest segment clearance
        and its value."""
        P = np.asarray(P, dtype=float)
        n_spans, m = len(P) - DEGREE, self.m
        pre = suf = 0
        if self.P is not None:
            old, n_old = self.P, len(self.P) - DEGREE
            n = min(len(P), len(old))
            diff = np.flatnonzero((P[:n] != old[:n]).any(axis=1))
            same_head = int(diff[0]) if len(diff) else n  # equal leading control points
            # a span keeps its type (place among the ends) if it is >= 4 spans from both ends
            pre = max(0, min(same_head - DEGREE, n_spans - DEGREE - 1, n_old - DEGREE - 1))
            diff = np.flatnonzero((P[len(P) - n:] != old[len(old) - n:]).any(axis=1))
            same_tail = n - 1 - int(diff[-1]) if len(diff) else n  # equal trailing control points
            suf = max(0, min(same_tail - DEGREE, n_spans - pre - DEGREE, n_old - pre - DEGREE))
            if same_head == n and same_tail == n and len(P) == len(old):
                pre, suf = n_spans, 0  # nothing changed
        else:
            n_old = 0
            self.end_clear = float(point_clearance(self.grid, P[-1:], self.reach)[0])
        new = np.arange(pre, n_spans - suf)
        if len(new):
            fresh = spans_curve(P, new, m, self.bases)
            pc = point_clearance(self.grid, fresh.reshape(-1, 2), self.reach).reshape(-1, m)
            self.samples[pre:n_old - suf] = list(fresh)
            self.pclear[pre:n_old - suf] = list(pc)
            self.sclear[pre:n_old - suf] = [None] * len(new)
            if self.costs is not None:
                cc = cell_costs(self.grid, self.costs, fresh).reshape(-1, m)
                self.scost[pre:n_old - suf] = list(cc)
                self.span_cost = np.concatenate([self.span_cost[:pre], cc.max(axis=1),
                                                 self.span_cost[len(self.span_cost) - suf:]])
        # segments to re-measure: the new spans and the span before them, whose last segment ends
        # on the first new sample
        redo = list(range(max(pre - 1, 0), n_spans - suf)) if len(new) else []
        if redo:
            a = np.concatenate([self.samples[j] for j in redo])
            ca = np.concatenate([self.pclear[j] for j in redo])
            nxt = [self.samples[j + 1][0] if j + 1 < n_spans else P[-1] for j in redo]
            cnx = [self.pclear[j + 1][0] if j + 1 < n_spans else self.end_clear for j in redo]
            b = np.empty_like(a)
            b[:-1] = a[1:]
            b[m - 1::m] = nxt
            cb = np.empty_like(ca)
            cb[:-1] = ca[1:]
            cb[m - 1::m] = cnx
            sc = segment_clearance_from_ends(self.grid, a, b, ca, cb, self.radius).reshape(-1, m)
            for k, j in enumerate(redo):
                self.sclear[j] = sc[k]
            mins = sc.min(axis=1)
            lo = redo[0]
            self.span_min = np.concatenate([self.span_min[:lo], mins, self.span_min[len(self.span_min) - suf:]
                                            if suf else np.zeros(0)])
        self.P = P.copy()
        span = int(np.argmin(self.span_min))
        k = int(np.argmin(self.sclear[span]))
        return span, k, float(self.sclear[span][k])

    def worst_cost(self) -> tuple[int, int, int]:
        """(span, sample) of the first highest sample cell cost, and that cost ((0, 0, -1) without costs)."""
        if self.costs is None:
            return 0, 0, -1
        span = int(np.argmax(self.span_cost))
        k = int(np.argmax(self.scost[span]))
        return span, k, int(self.scost[span][k])

    def sample(self, span: int, k: int) -> np.ndarray:
        return self.samples[span][k]

    def curve(self) -> np.ndarray:
        out = np.empty((len(self.samples) * self.m + 1, 2))
        out[:-1] = np.concatenate(self.samples) if self.samples else np.zeros((0, 2))
        out[-1] = self.P[-1]
        return out


def find_cusps(curve: np.ndarray, angle_deg: float = CUSP_ANGLE_DEG, arc_m: float = CUSP_ARC_M) -> np.ndarray:
    """Indices (into the curve's segments) where a cusp starts: the unwrapped heading of a later
    segment differs from this segment's by more than `angle_deg`, and the arc length from the end
    of this segment to the start of that one is at most `arc_m`. Zero-length segments have no
    heading and are skipped."""
    pts = np.asarray(curve, dtype=float).reshape(-1, 2)
    d = np.diff(pts, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    keep = np.nonzero(seg > 1e-12)[0]
    if len(keep) < 2:
        return np.zeros(0, dtype=np.int64)
    heading = np.unwrap(np.arctan2(d[keep, 1], d[keep, 0]))
    s_start = (np.cumsum(seg) - seg)[keep]
    s_end = s_start + seg[keep]
    last = np.searchsorted(s_start, s_end + arc_m, side="right") - 1  # last segment within reach
    hi = _range_reduce(heading, last, np.maximum)
    lo = _range_reduce(heading, last, np.minimum)
    turn = np.maximum(hi - heading, heading - lo)
    return keep[np.nonzero(turn > np.radians(angle_deg))[0]]


def _range_reduce(values: np.ndarray, last: np.ndarray, op) -> np.ndarray:
    """op over values[i..last[i]] for every i (sparse table, O(n log n))."""
    n = len(values)
    table = [values]
    width = 1
    while 2 * width <= n:
        prev = table[-1]
        table.append(op(prev[:-width], prev[width:]))
        width *= 2
    length = np.maximum(last - np.arange(n) + 1, 1)
    level = np.floor(np.log2(length)).astype(int)
    out = np.empty(n)
    for k in np.unique(level):
        i = np.nonzero(level == k)[0]
        t = table[k]
        out[i] = op(t[i], t[last[i] - (1 << k) + 1])
    return out
