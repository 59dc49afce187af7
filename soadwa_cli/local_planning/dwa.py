"""The Dynamic Window Approach (SPEC 4), every candidate rolled out and scored at once.

Window (SPEC 4.2): the sampled velocities are Vs ∩ Vd ∩ Va with

    Vs = [v_min, v_max] x [-omega_max, omega_max]
    Vd = [v0 - a_v dt, v0 + a_v dt] x [omega0 - a_w dt, omega0 + a_w dt]
    Va = { (v, omega) : v <= sqrt(2 dist(v, omega) a_v),  |omega| <= sqrt(2 dist(v, omega) a_w) }

as the article writes Va. dist(v, omega) is the free arc length along the candidate's arc: the
distance driven before the robot's disc (radius + safety margin) first touches a known or sensed
static obstacle. Over the horizon it is read off the rollout; past the horizon the same arc is
followed on (a circle of radius v / omega, or a straight line) in steps of at most 5 cm, as the
classic DWA does, up to the cap

    d_cap = max(v_max^2 / (2 a_v), omega_max^2 / (2 a_w)),

beyond which neither inequality can bind (0.5 with the default robot). A candidate with v = 0 does
not move along any arc, so nothing lies on it: dist = d_cap. Note that the second inequality mixes
units (a yaw rate against the square root of a length times an angular acceleration); we apply it
as written, with dist in metres.

Vs ∩ Vd is sampled on an n_v x n_omega grid; each pair is rolled out for horizon / dt steps with
the unicycle model, the clearance of every rollout state comes from the distance field (static)
and from the constant-velocity prediction of every visible pedestrian, a rollout that touches
anything is dropped (SPEC 4.3), the rest that satisfy Va are scored by :func:`critics.score`.

``va`` selects the inequalities that apply (``both``, as the article writes Va; ``speed``,
``yaw_rate`` or ``none``, for measuring what each part changes); the counts of clear rollouts that
each part would exclude are reported whatever it is set to.

Optional curvature limit (``min_turning_radius_m``, off in the article profile): the window keeps

    |omega| <= v / r   and   v >= 2 r |omega_prev| - v_prev,     r = r_min (1 + 2 %),

so every moving candidate follows an arc of radius at least r_min, and so does the driven path:
the robot's polyline bends at the start of each step by the previous step's turn omega_prev dt,
over the mean of that step's length v_prev dt and this one's v dt (slowing down sharply while
turning would bend it tighter than r_min). The 2 % keeps rounding on the safe side of r_min.
Turning in place (v = 0) is allowed only when no moving candidate is admissible.

Standstill recovery (``curvature_gives_way``, soadwa's; off in the article profile): at a step
where the curvature-limited window leaves no moving candidate, the limit gives way for that step
and the window is the article's (Vs ∩ Vd ∩ Va, collision-free), with turns on the spot beside
tight arcs at creeping speed. Without it only the turns on the spot stay, and the critics can
score none of them above facing the local goal: at rest in front of an obstacle on the way (v <=
a_v dt, so |omega| <= a_v dt / r_min: every arc nearly straight, all touching it) the robot faces
the goal, no arc is clear, and so on (a fixed point: the standstill of Table 6's soa_dwa_plus,
see the user guide). A recovery in the spirit of nav2's rotate-in-place behaviour, with the turn
chosen by the DWA's own critics; it changes no decision at a step where a moving arc within the
limit is admissible.

With no admissible pair the robot brakes at full deceleration (the lowest speed of the window)
and turns to the omega whose rollout touches an obstacle latest: it never accelerates into an
obstacle. With the curvature limit it brakes as hard as the previous step's bend allows (fully
once it runs straight), turning no tighter than r_min (see :meth:`DWAPlanner._brake`).

The numpy code here is the reference (:meth:`DWAPlanner.plan_reference`); with numba the step
runs compiled (:mod:`soadwa_cli.local_planning.dwa_kernel`), with the very same decisions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from soadwa_cli.accel import loop_compiled
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning.critics import TERMS, Candidates, score
from soadwa_cli.robot import RobotConfig, RobotState, heading_cos_sin, rollout_time_major

CURVATURE_MARGIN = 0.02  # the curvature limit keeps arcs 2 % wider than r_min


@dataclass(frozen=True)
class DWAWeights:
    """Weights of the evaluation terms. Defaults tuned on the committed scenarios (seed 4242, not
    the tables' seed) for the success of all closed-loop algorithms together; see the user guide, docs/guide.md."""

    heading: float = field(default=2.0, metadata={"min": 0.0})
    velocity: float = field(default=3.0, metadata={"min": 0.0})
    clearance: float = field(default=1.0, metadata={"min": 0.0})
    path_distance: float = field(default=1.0, metadata={"min": 0.0})
    path_heading: float = field(default=1.0, metadata={"min": 0.0})
    dynamic: float = field(default=1.0, metadata={"min": 0.0})

    def restricted(self, terms: tuple[str, ...]) -> dict[str, float]:
        return {name: getattr(self, name) for name in terms}


@dataclass(frozen=True)
class DWAConfig:
    dt: float = field(default=0.1, metadata={"min": 0.01, "max": 1.0})  # control period and rollout step (s)
    horizon_s: float = field(default=2.0, metadata={"min": 0.05, "max": 20.0})
    v_samples: int = field(default=7, metadata={"min": 1, "max": 200})
    omega_samples: int = field(default=21, metadata={"min": 1, "max": 400})
    clearance_cap_m: float = field(default=1.0, metadata={"min": 0.01})
    safety_margin_m: float = field(default=0.05, metadata={"min": 0.0})  # planning radius = robot radius + this
    normalization: Literal["sum", "minmax"] = "sum"
    prefer_motion: bool = True  # stand still only when no moving candidate is admissible
    min_turning_radius_m: float | None = field(default=None, metadata={"min": 0.0})  # curvature limit; None: off
    # with the curvature limit: when it leaves no moving candidate, it gives way for that step
    curvature_gives_way: bool = False
    va: Literal["both", "speed", "yaw_rate", "none"] = "both"  # which inequalities of Va apply (article: both)
    weights: DWAWeights = DWAWeights()

    @property
    def steps(self) -> int:
        return max(1, int(round(self.horizon_s / self.dt)))


@dataclass(frozen=True)
class Decision:
    v: float
    omega: float
    braking: bool
    admissible: int  # how many sampled pairs were admissible (and scored)
    va_excluded_speed: int = 0  # clear rollouts that fail v <= sqrt(2 dist a_v)
    va_excluded_yaw: int = 0  # clear rollouts that pass it but fail |omega| <= sqrt(2 dist a_w)


@dataclass(frozen=True)
class Obstacles:
    """What the local planner sees at one control step."""

    static_clearance: object  # callable (x, y) -> clearance to static obstacles (m)
    pedestrian_pos: np.ndarray  # (P, 2)
    pedestrian_vel: np.ndarray  # (P, 2)
    pedestrian_radius: np.ndarray  # (P,)


def window(robot: RobotConfig, v0: float, omega0: float, dt: float) -> tuple[float, float, float, float]:
    """Vs ∩ Vd as (v_lo, v_hi, omega_lo, omega_hi); never empty (v0 may sit outside Vs after a brake)."""
    v_lo = max(robot.min_speed, v0 - robot.max_accel * dt)
    v_hi = min(robot.max_speed, v0 + robot.max_accel * dt)
    w_lo = max(-robot.max_yaw_rate, omega0 - robot.max_yaw_accel * dt)
    w_hi = min(robot.max_yaw_rate, omega0 + robot.max_yaw_accel * dt)
    if v_lo > v_hi:
        v_lo = v_hi = min(max(v0, robot.min_speed), robot.max_speed)
    if w_lo > w_hi:
        w_lo = w_hi = float(np.clip(omega0, -robot.max_yaw_rate, robot.max_yaw_rate))
    return v_lo, v_hi, w_lo, w_hi


def _samples(lo: float, hi: float, n: int, include: float = 0.0) -> np.ndarray:
    if hi - lo < 1e-12 or n == 1:
        return np.array([(lo + hi) / 2])
    s = lo + (hi - lo) / (n - 1) * np.arange(n)
    if lo < include < hi:  # make sure "straight" / "stop" is a candidate
        s[np.argmin(np.abs(s - include))] = include
    return s


class DWAPlanner:
    """Stateless per step: all state (pose, velocities, goals) comes in through `plan`.

    `plan` runs the compiled step (:mod:`soadwa_cli.local_planning.dwa_kernel`, the same decision
    bit for bit) when `compiled` is true, by default when :func:`soadwa_cli.accel.loop_compiled`
    is (read once, here); :meth:`plan_reference` is the numpy reference, always available. A step
    whose states do not fall into one table block of the distance field (a tiled field, the robot
    at a tile's edge) or whose look-up is not a :class:`DistanceField` runs the reference:
    `reference_steps` counts those.
    """

    def __init__(self, robot: RobotConfig, config: DWAConfig, terms: tuple[str, ...],
                 compiled: bool | None = None):
        self.robot = robot
        self.config = config
        self.weights = config.weights.restricted(terms)
        self.times = ((np.arange(config.steps) + 1) * config.dt).astype(np.float32)
        self.va_cap = max(robot.max_speed ** 2 / (2 * robot.max_accel),
                          robot.max_yaw_rate ** 2 / (2 * robot.max_yaw_accel))
        self.compiled = loop_compiled() if compiled is None else bool(compiled)
        self.reference_steps = 0  # compiled planner: steps that fell back to plan_reference
        if self.compiled:
            self._setup_kernel()

    def _setup_kernel(self) -> None:
        """The kernel's constant inputs (layouts in dwa_kernel)."""
        from soadwa_cli.local_planning import dwa_kernel

        self._kernel = dwa_kernel
        cfg, robot = self.config, self.robot
        r_min = cfg.min_turning_radius_m
        curve_r = r_min * (1 + CURVATURE_MARGIN) if r_min else 0.0
        self._kcfg = np.array([cfg.dt, robot.radius_m + cfg.safety_margin_m, self.va_cap, cfg.clearance_cap_m,
                               robot.max_accel, robot.max_yaw_accel, curve_r])
        self._kicfg = np.array([cfg.steps, dwa_kernel.VA_CODES[cfg.va], int(cfg.prefer_motion),
                                int(cfg.normalization == "minmax"), int(cfg.curvature_gives_way)], np.int64)
        self._kterms = np.array([TERMS.index(name) for name in self.weights], np.int64)
        self._kweights = np.array(list(self.weights.values()), np.float64)
        self._k_dt = np.arange(cfg.steps, dtype=np.float32) * np.float32(cfg.dt)  # as rollout_time_major
        self._klimits = np.array([robot.min_speed, robot.max_speed, robot.max_yaw_rate, robot.max_accel,
                                  robot.max_yaw_accel], np.float64)
        # how far a step's look-ups reach: the rollouts (at most max_speed over the horizon) or the
        # free arc (below the cap plus one sample), with room for rounding
        self._box = max(robot.max_speed * cfg.dt * cfg.steps, self.va_cap + min(0.05, self.va_cap / 4)) + 0.01

    def candidates(self, state: RobotState, obstacles: Obstacles, local_goal: np.ndarray,
                   segment_start: np.ndarray) -> tuple[Candidates, np.ndarray]:
        cfg, robot = self.config, self.robot
        v_lo, v_hi, w_lo, w_hi = window(robot, state.v, state.omega, cfg.dt)
        v = _samples(v_lo, v_hi, cfg.v_samples)
        w = _samples(w_lo, w_hi, cfg.omega_samples)
        xs, ys, end_theta = rollout_time_major(state.x, state.y, state.theta, v, w, cfg.dt, cfg.steps)
        reach = robot.radius_m + cfg.safety_margin_m
        peds = obstacles.pedestrian_pos
        # Already inside the margin (after a pedestrian came close): moves that get no closer are fine.
        now = obstacles.static_clearance.at(state.x, state.y) - reach
        ped_reach = obstacles.pedestrian_radius + reach
        nearest_vel = None
        if len(peds):
            centre = np.hypot(peds[:, 0] - state.x, peds[:, 1] - state.y)
            now = min(now, float((centre - ped_reach).min()))
            nearest_vel = obstacles.pedestrian_vel[int(np.argmin(centre - obstacles.pedestrian_radius))]
            # every pedestrian's predicted position at every rollout time, (P, K, 1, 1) each
            ped_x = (peds[:, 0:1] + obstacles.pedestrian_vel[:, 0:1] * self.times).astype(np.float32)[..., None, None]
            ped_y = (peds[:, 1:2] + obstacles.pedestrian_vel[:, 1:2] * self.times).astype(np.float32)[..., None, None]
        allowed = min(0.0, now - 1e-9)  # a state with a gap below this touches something
        static = obstacles.static_clearance(xs, ys)  # (K, nv, nw) clearance of every rollout state
        gap = static.min(axis=0) - reach  # (nv, nw) smallest gap along each rollout
        for k, rr in enumerate(ped_reach):
            dx = xs - ped_x[k]
            dy = ys - ped_y[k]
            d2 = dx * dx
            d2 += dy * dy  # squared distance: one square root per rollout, not per state
            np.minimum(gap, np.sqrt(d2.min(axis=0)) - rr, out=gap)
        # A rollout touches something iff its smallest gap is below `allowed`; touching rollouts
        # are dropped, so only their existence matters here (where they first touch is worked out
        # in `_first_contact`, for braking, when nothing is admissible).
        collides = gap < allowed
        dist = self._free_arc(v, w, xs, ys, end_theta, collides, obstacles, reach + allowed)
        speed_ok = v[:, None] <= np.sqrt(2 * dist * robot.max_accel)
        yaw_ok = np.abs(w)[None, :] <= np.sqrt(2 * dist * robot.max_yaw_accel)
        clear = ~collides
        excluded_speed = int((clear & ~speed_ok).sum())
        excluded_yaw = int((clear & speed_ok & ~yaw_ok).sum())
        admissible = clear.copy()
        if cfg.va in ("both", "speed"):
            admissible &= speed_ok
        if cfg.va in ("both", "yaw_rate"):
            admissible &= yaw_ok
        moving = v[:, None] > 1e-9
        if cfg.min_turning_radius_m:
            r = cfg.min_turning_radius_m * (1 + CURVATURE_MARGIN)
            # arcs no tighter than r: |omega| <= v / r; and the driven bend at the start of this step
            # (the previous step's turn over the mean of its length and this one's) no tighter either:
            # v >= 2 r |omega_prev| - v_prev
            arcs = admissible & (np.abs(w)[None, :] <= v[:, None] / r)
            if state.v > 1e-9:
                arcs &= v[:, None] >= 2 * r * abs(state.omega) - state.v - 1e-12
            if (arcs & moving).any():
                admissible = arcs
            elif not cfg.curvature_gives_way:  # turning in place only when no such arc is admissible
                admissible = admissible & ~moving
            # else the limit gives way this step: the article's window (standstill recovery)
        if cfg.prefer_motion and (admissible & moving).any():
            admissible = admissible & moving
        cands = Candidates(v=v, omega=w, end_x=xs[-1], end_y=ys[-1], end_theta=end_theta,
                           clearance=np.minimum(gap, cfg.clearance_cap_m), robot_theta=state.theta,
                           local_goal=np.asarray(local_goal, float), segment_start=np.asarray(segment_start, float),
                           pedestrian_velocity=nearest_vel,
                           rollouts=(xs, ys, static, allowed, reach, ped_reach),
                           excluded=(excluded_speed, excluded_yaw))
        return cands, admissible

    def _free_arc(self, v, w, xs, ys, end_theta, collides, obstacles, limit) -> np.ndarray:
        """dist(v, omega) of Va, capped at d_cap, for every candidate (nv, nw).

        A clear rollout has no contact over the horizon, so its free arc is at least the horizon's
        arc v T; where that is shorter than d_cap the arc is followed on, at most 5 cm a sample,
        and dist is the arc length of the last sample before the first one whose static clearance
        is below `limit` (conservative by less than a sample). Touching rollouts are dropped
        anyway and get 0.
        """
        cap = self.va_cap
        horizon_arc = v * (self.config.dt * self.config.steps)  # (nv,)
        dist = np.where(collides, 0.0, cap)
        short = np.nonzero((horizon_arc < cap) & (v > 1e-9))[0]
        if len(short) == 0:
            return dist
        start_arc = horizon_arc[short]  # (r,)
        ds = min(0.05, cap / 4)
        n = int(np.ceil((cap - start_arc.min()) / ds))
        extra = np.arange(1, n + 1) * ds  # arc length beyond the horizon, (n,)
        vs = v[short][:, None, None]  # (r, 1, 1)
        ws = w[None, :, None]  # (1, nw, 1)
        t = extra[None, None, :] / vs  # time along the arc, (r, 1, n)
        th0 = end_theta[None, :, None]
        turning = np.abs(ws) > 1e-9
        safe_w = np.where(turning, ws, 1.0)
        # the exact unicycle arc from the rollout's end pose with the same (v, omega)
        dx = np.where(turning, (np.sin(th0 + ws * t) - np.sin(th0)) * vs / safe_w, np.cos(th0) * vs * t)
        dy = np.where(turning, (np.cos(th0) - np.cos(th0 + ws * t)) * vs / safe_w, np.sin(th0) * vs * t)
        ex = (xs[-1, short][:, :, None] + dx).astype(np.float32)
        ey = (ys[-1, short][:, :, None] + dy).astype(np.float32)
        touching = obstacles.static_clearance(ex, ey) < limit  # (r, nw, n)
        first = np.where(touching.any(axis=2), touching.argmax(axis=2), n)  # index of the first contact
        # arc length at the sample before it: index 0 is the horizon's end
        arcs = start_arc[:, None] + np.concatenate([[0.0], extra])[None, :]  # (r, n + 1)
        before = np.take_along_axis(arcs, first, axis=1)  # (r, nw)
        reached_cap = first >= n
        dist[short] = np.where(collides[short], 0.0, np.where(reached_cap, cap, np.minimum(before, cap)))
        return dist

    def _first_contact(self, cands: Candidates, obstacles: Obstacles, row: int) -> np.ndarray:
        """Steps before each rollout of speed row `row` first touches something (steps + 1: never)."""
        xs, ys, static, allowed, reach, ped_reach = cands.rollouts
        touching = static[:, row] < allowed + reach  # (K, nw)
        for p, vel, rr in zip(obstacles.pedestrian_pos, obstacles.pedestrian_vel, ped_reach):
            limit = rr + allowed
            if limit > 0:
                dx = xs[:, row] - (p[0] + vel[0] * self.times)[:, None]
                dy = ys[:, row] - (p[1] + vel[1] * self.times)[:, None]
                touching |= dx * dx + dy * dy < limit * limit
        return np.where(touching.any(axis=0), touching.argmax(axis=0), self.config.steps + 1)

    def _brake(self, state: RobotState, cands: Candidates, obstacles: Obstacles) -> Decision:
        """No admissible pair: brake at full deceleration, steering to put off contact as long as
        possible (a pedestrian may still be walking at the robot): the slowest sampled speed, the
        omega with the latest first contact on that speed's rollouts.

        With the curvature limit the bend stays within r_min while braking too: the speed is the
        slowest that keeps the previous step's bend (it brakes fully once the robot runs straight),
        and the yaw rate is one the limit allows at that speed, or the nearest to them. With
        ``curvature_gives_way`` the limit gives way at this step too (nothing is admissible, so no
        moving candidate either): the article's braking, at full deceleration (keeping the bend
        kept the robot's speed up and drove it into walls while it braked for pedestrians).
        """
        row = 0
        r_min = None if self.config.curvature_gives_way else self.config.min_turning_radius_m
        if r_min:
            r = r_min * (1 + CURVATURE_MARGIN)
            if state.v > 1e-9:
                keeps_bend = np.nonzero(cands.v >= 2 * r * abs(state.omega) - state.v - 1e-12)[0]
                row = int(keeps_bend[0]) if len(keeps_bend) else len(cands.v) - 1
        ttc = self._first_contact(cands, obstacles, row)
        preference = ttc + 1e-3 * cands.clearance[row]
        v = float(cands.v[row])
        if r_min and v > 1e-9:
            excess = np.maximum(np.abs(cands.omega) - v / r, 0.0)
            preference = np.where(excess <= excess.min() + 1e-9, preference, -np.inf)
        j = int(np.argmax(preference))
        return Decision(v, float(cands.omega[j]), True, 0, *cands.excluded)

    def plan(self, state: RobotState, obstacles: Obstacles, local_goal: np.ndarray,
             segment_start: np.ndarray) -> Decision:
        """The decision of one control step (compiled or reference, see the class docstring)."""
        if self.compiled:
            decision = self._plan_compiled(state, obstacles, local_goal, segment_start)
            if decision is not None:
                return decision
            self.reference_steps += 1
        return self.plan_reference(state, obstacles, local_goal, segment_start)

    def _plan_compiled(self, state: RobotState, obstacles: Obstacles, local_goal: np.ndarray,
                       segment_start: np.ndarray) -> Decision | None:
        """:func:`dwa_kernel.dwa_step` on this step, or None where it cannot run it exactly."""
        dwa_kernel = self._kernel
        field = obstacles.static_clearance
        pos, vel, rad = obstacles.pedestrian_pos, obstacles.pedestrian_vel, obstacles.pedestrian_radius
        if not isinstance(field, DistanceField) or not (pos.dtype == vel.dtype == rad.dtype == np.float64):
            return None  # other dtypes would round differently in the reference
        cfg = self.config
        x, y, theta, v0, w0 = float(state.x), float(state.y), float(state.theta), float(state.v), float(state.omega)
        v, w, heading = dwa_kernel.window_samples(v0, w0, theta, self._klimits, cfg.dt, cfg.v_samples,
                                                  cfg.omega_samples, self._k_dt)
        box = self._box + 2 * field.h  # how far this step's look-ups reach
        block = field.block(x - box, x + box, y - box, y + box)
        if block is None:
            return None
        table, row0, col0 = block
        # the rollout headings' cos / sin as rollout_time_major takes them (float64, rounded to
        # float32): numpy's float32 SIMD cos / sin differ by an ulp between CPUs (AVX-512 and its
        # baseline), and that flipped a near-tie decision of an episode (tools/cpu_features.py)
        cos_h, sin_h = heading_cos_sin(heading)
        status, dv, dw, braking, n_ok, excluded_speed, excluded_yaw = dwa_kernel.dwa_step(
            v, w, cos_h, sin_h, self.times, x, y, theta, v0, w0,
            np.ascontiguousarray(local_goal, np.float64), np.ascontiguousarray(segment_start, np.float64),
            table, row0, col0, float(field.x0), float(field.y0), float(field.inv_h), field.shape[0], field.shape[1],
            np.ascontiguousarray(pos), np.ascontiguousarray(vel), np.ascontiguousarray(rad),
            self._kcfg, self._kicfg, self._kterms, self._kweights)
        if status:
            return None
        return Decision(dv, dw, braking, n_ok, excluded_speed, excluded_yaw)  # numba returns Python scalars

    def plan_reference(self, state: RobotState, obstacles: Obstacles, local_goal: np.ndarray,
                       segment_start: np.ndarray) -> Decision:
        """The numpy reference of one control step (what the compiled step reproduces)."""
        cands, admissible = self.candidates(state, obstacles, local_goal, segment_start)
        n_ok = int(admissible.sum())
        if n_ok == 0:
            return self._brake(state, cands, obstacles)
        g = score(cands, self.weights, admissible, self.config.normalization)
        i, j = np.unravel_index(int(np.argmax(g)), g.shape)
        return Decision(float(cands.v[i]), float(cands.omega[j]), False, n_ok, *cands.excluded)
