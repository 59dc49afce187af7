"""Pedestrian models behind one interface, chosen per scenario (``scenarios[].pedestrians.model``).

A :class:`CrowdModel` is built per episode from the world (:func:`make_crowd_model`) and gives the
pedestrians' true states at the control steps: :meth:`CrowdModel.states_at_start` at t = 0, then
:meth:`CrowdModel.advance` (k, robot position, robot velocity, robot radius) the states at k dt from
those at (k-1) dt, explicitly (only states at (k-1) dt are read; the robot's state is the one at
(k-1) dt too). Both episode loops call it identically once a step.

* ``linear`` (:class:`LinearCrowd`): today's walks at constant speed (:class:`~soadwa_cli.sim.world.Crowd`,
  read through :class:`~soadwa_cli.sim.world.CrowdTimeline`): the same numbers, the robot ignored.
* ``social_force`` (:class:`SocialForceCrowd`): Helbing & Molnar (1995), "Social force model for
  pedestrian dynamics", Phys. Rev. E 51, 4282, as implemented by pysocialforce 1.1.2 (Gao et al.):

  - desired force ``(v0 e - v) / tau`` towards the current waypoint (pysocialforce's
    ``GoalAttractiveForce``; v0 the walker's preferred speed, e the unit vector to the waypoint);
  - pedestrian repulsion from the elliptical potential ``V(b) = V0 exp(-b / sigma)``,
    ``2b = sqrt((|r_ab| + |r_ab - dT v_b e_b|)^2 - (dT v_b)^2)``, f_ab = -grad_r_ab V by forward
    differences of step ``gradient_step_m`` (pysocialforce's ``PedPedPotential.grad_r_ab``),
    weighted by the field of view (1 within ``fov_deg`` of e_a, else ``fov_factor``) and scaled by
    ``ped_factor`` (``PedRepulsiveForce``);
  - obstacle repulsion from the nearest obstacle point: ``U(r_aB) = U0 exp(-|r_aB| / r)``,
    -grad by forward differences (``PedSpacePotential``/``SpaceRepulsiveForce`` with one boundary:
    the true map's nearest occupied square, found in a window of the occupancy grid of half-side
    ``obstacle_range_m`` around each walker, never by scanning the map);
  - repulsion from the robot (when ``sees_robot``): the robot is one more b of the elliptical
    potential (its speed and heading of motion as v_b, e_b), with the separation measured from
    the robot disc's edge (r_ab shortened by the robot's radius: the potential is a pedestrian's,
    and a robot's size must count), scaled by ``robot_factor``;
  - a seeded random force, N(0, noise_std^2) per component and step;
  - the update of pysocialforce's ``PedState.step``: v' = cap(v + dt F), x' = x + dt v', the speed
    capped at ``max_speed_multiplier`` x the preferred speed.

  Deliberate differences from pysocialforce: the cap is relative to the preferred speed, not the
  speed at t = 0 (a walker that starts standing could never move); a walker that reached its last
  waypoint with ``at_end: stop`` has e = 0 (it relaxes to standing: -v/tau) instead of being stopped
  dead within 0.5 m of its goal; the potential's dT (``ellipse_step_s``, pysocialforce's
  ``step_width`` default of 1 s) is separate from the integration step (the episode's dt); under
  the square root of b negative values (possible only when e_b = 0 and v_b > 0) are clipped to 0
  instead of giving NaN; the obstacle cut-off (``obstacle_range_m``, 2 m: U0/r e^-10 < 0.0023 m/s^2).
  The models coincide otherwise: tests/test_crowds.py checks the forces against pysocialforce's to 1e-9.
  The numpy code here (``forces`` + ``_step``, ``nearest_obstacle_points``) is the reference; the
  closed loop runs the step in :mod:`~soadwa_cli.sim.crowds_kernel` (numba, bit-identical, numpy's
  own exp kept) when ``accel.loop_compiled()`` (not under ``SOADWA_REFERENCE=1``).
* ``orca`` (:class:`OrcaCrowd`): optimal reciprocal collision avoidance, van den Berg, Guy, Lin &
  Manocha (2011), "Reciprocal n-body collision avoidance", via RVO2 (``pyrvo``, the optional
  ``crowds`` extra). Each walker's preferred velocity is v0 e; the robot (when ``sees_robot``) is one
  more agent, set each step to the robot's position and velocity and never steered by ORCA (so the
  walkers take all of the avoiding on themselves only in as much as ORCA's reciprocity assumes half;
  this is the usual "robot as an ORCA agent" setting). Walls: the true map's occupied cells in the
  box of the walkers' routes widened by ``obstacle_margin_m``, merged into rectangles (runs of a row,
  joined with equal runs of the rows above), added as RVO obstacles; at most
  :data:`MAX_ORCA_RECTANGLES`. Default settings are CrowdNav's ORCA policy (Chen et al. 2019):
  neighbour distance 10 m, 10 neighbours, time horizons 5 s, and its 0.01 m added to every agent's
  radius (``safety_space_m``; the collision test uses the true radii). RVO2 computes in float32. A seeded
  perturbation N(0, noise_std^2) of each walking agent's preferred velocity (0.01 m/s) breaks the
  symmetric deadlocks of ORCA (a walker heading straight at a standing agent stops dead in front of
  it), as RVO2's own examples perturb theirs. :class:`OrcaCrowd` on pyrvo is the reference; the
  whole-loop kernel (sim/episode_loop.py) steps the same agents in :mod:`~soadwa_cli.sim.orca_kernel`
  (RVO2 2.0.3 in numba, float32 operation for operation: the same floats, tested), from an
  ``OrcaCrowd(simulate=False)``; pyrvo stays required for the model either way.

Waypoints and ends (reactive models): each walker heads for its current waypoint; within
``waypoint_radius_m`` of it the next becomes current. At the last one it turns back (walks the
route in reverse), respawns at the first point (a jump: :attr:`CrowdModel.jumped` marks it, and the
episode sweeps that walker from its new position only) or stops, as configured. A walker whose
walk starts later (negative walk time, see :class:`~soadwa_cli.sim.world.Pedestrian`) stands at its
start until then. The reactive models start from the linear walk's state at t = 0.

Random draws come from the world's :class:`~soadwa_cli.sim.world.CrowdSpec` generator (derived from
the trial's seed, a fresh one per episode), never from the trial's generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from soadwa_cli import accel
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.sim.world import CrowdTimeline, World

MODELS = ("linear", "social_force", "orca")
MAX_ORCA_RECTANGLES = 20000
ORCA_MISSING = "model orca needs pyrvo: pip install 'soadwa[crowds]'"


@dataclass(frozen=True)
class SocialForceParams:
    """``pedestrians.params`` of ``model: social_force`` (defaults: pysocialforce 1.1.2's)."""

    tau_s: float = field(default=0.5, metadata={"min": 0.01, "max": 100.0})  # relaxation time
    max_speed_multiplier: float = field(default=1.3, metadata={"min": 1.0, "max": 10.0})
    ped_factor: float = field(default=1.5, metadata={"min": 0.0, "max": 1e3})
    ped_v0: float = field(default=2.1, metadata={"min": 0.0, "max": 1e3})  # m^2/s^2
    ped_sigma_m: float = field(default=0.3, metadata={"min": 0.01, "max": 10.0})
    ellipse_step_s: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0})  # dT of b
    fov_deg: float = field(default=100.0, metadata={"min": 0.0, "max": 180.0})
    fov_factor: float = field(default=0.5, metadata={"min": 0.0, "max": 1.0})
    robot_factor: float = field(default=1.5, metadata={"min": 0.0, "max": 1e3})
    obstacle_factor: float = field(default=1.0, metadata={"min": 0.0, "max": 1e3})
    obstacle_u0: float = field(default=10.0, metadata={"min": 0.0, "max": 1e3})  # m^2/s^2
    obstacle_r_m: float = field(default=0.2, metadata={"min": 0.01, "max": 10.0})
    obstacle_range_m: float = field(default=2.0, metadata={"min": 0.0, "max": 20.0})
    noise_std: float = field(default=0.05, metadata={"min": 0.0, "max": 100.0})  # m/s^2
    waypoint_radius_m: float = field(default=0.3, metadata={"min": 0.01, "max": 10.0})
    gradient_step_m: float = field(default=1e-3, metadata={"min": 1e-9, "max": 0.1})


@dataclass(frozen=True)
class OrcaParams:
    """``pedestrians.params`` of ``model: orca`` (defaults: CrowdNav's ORCA policy)."""

    neighbor_dist_m: float = field(default=10.0, metadata={"min": 0.0, "max": 1e3})
    max_neighbors: int = field(default=10, metadata={"min": 0, "max": 1000})
    time_horizon_s: float = field(default=5.0, metadata={"min": 0.01, "max": 1e3})
    time_horizon_obst_s: float = field(default=5.0, metadata={"min": 0.01, "max": 1e3})
    max_speed_multiplier: float = field(default=1.0, metadata={"min": 1.0, "max": 10.0})
    waypoint_radius_m: float = field(default=0.3, metadata={"min": 0.01, "max": 10.0})
    noise_std: float = field(default=0.01, metadata={"min": 0.0, "max": 10.0})  # m/s, on the preferred velocity
    obstacle_margin_m: float = field(default=3.0, metadata={"min": 0.0, "max": 1e3})
    # added to every agent's radius in RVO2 (walkers and the robot), as CrowdNav's ORCA policy adds
    # 0.01 m + safety_space (0): ORCA lets agents pass exactly touching, and RVO2's float32 state
    # then leaves discs a hair inside each other
    safety_space_m: float = field(default=0.01, metadata={"min": 0.0, "max": 10.0})


PARAMS = {"social_force": SocialForceParams, "orca": OrcaParams}


def orca_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("pyrvo") is not None


# ----------------------------------------------------------------------------- the interface

class CrowdModel:
    """The pedestrians' true states step by step (see the module docstring)."""

    reactive = False

    def __init__(self, world: World, dt: float):
        self.crowd = world.crowd
        self.radius = world.crowd.radius
        self.dt = float(dt)
        self.jumped = np.zeros(len(self.crowd), dtype=bool)  # moved to their start at the last advance

    def __len__(self) -> int:
        return len(self.crowd)

    def states_at_start(self) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def advance(self, k: int, robot_xy, robot_velocity_xy, robot_radius: float) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def sweep_start(self, previous: np.ndarray, current: np.ndarray) -> np.ndarray:
        """Where each walker's motion over the last step starts, for the collision sweep: its
        previous position, or its new one when it jumped (respawned) in that step."""
        if not self.jumped.any():
            return previous
        return np.where(self.jumped[:, None], current, previous)


class LinearCrowd(CrowdModel):
    """``linear``: the walks of :class:`~soadwa_cli.sim.world.Crowd` (exactly ``crowd.states_at``)."""

    def __init__(self, world: World, dt: float):
        super().__init__(world, dt)
        self.timeline = CrowdTimeline(world.crowd, dt)
        self._respawn = bool(world.crowd.respawn.any())

    def states_at_start(self):
        return self.timeline.at(0)

    def advance(self, k, robot_xy=None, robot_velocity_xy=None, robot_radius=0.0):
        if self._respawn:  # a new lap began within the step: the walker jumped to its start
            c = self.crowd
            s = c.walked(np.array([(k - 1) * self.dt, k * self.dt]))
            laps = np.floor(s / c.length)
            self.jumped = c.respawn & (laps[1] > laps[0])
        return self.timeline.at(k)


class ReactiveCrowd(CrowdModel):
    """Walkers that steer: the waypoint and end logic shared by the reactive models."""

    reactive = True

    def __init__(self, world: World, dt: float, params, sees_robot: bool):
        super().__init__(world, dt)
        c = world.crowd
        self.params = params
        self.sees_robot = bool(sees_robot)
        self.rng = world.crowd_spec.rng()
        pos, vel = c.states(0.0)
        self.pos, self.vel = pos.astype(float).copy(), vel.astype(float).copy()
        seg, direction = c.segment_and_direction(0.0)
        self.dir = np.where(direction < 0, -1, 1).astype(int)
        self.target = np.where(self.dir > 0, seg + 1, seg).astype(int)
        self.n_points = np.array([len(p.points) for p in world.pedestrians], dtype=int)
        self.points = c.points
        self.ends = np.array([p.end for p in world.pedestrians], dtype=object)
        self.done = direction == 0  # a walk done once (stands at its end)
        self.v0 = c.speed.astype(float)
        self.start_time = -c.offset  # walks from then on (stands at its start before)
        self.k = 0

    def states_at_start(self):
        return self.pos.copy(), self.vel.copy()

    def desired_directions(self, t: float) -> np.ndarray:
        """e (P, 2): unit vectors to the current waypoints; 0 for standing walkers."""
        goal = self.points[np.arange(len(self.pos)), self.target]
        d = goal - self.pos
        n = np.hypot(d[:, 0], d[:, 1])
        e = np.where(n[:, None] > 0, d / np.where(n > 0, n, 1.0)[:, None], 0.0)
        standing = self.done | (t < self.start_time)
        e[standing] = 0.0
        return e

    def _next_waypoints(self, radius: float) -> None:
        """Switch to the next waypoint within `radius`; turn back, respawn or stop at the last one."""
        self.jumped = np.zeros(len(self.pos), dtype=bool)
        rows = np.arange(len(self.pos))
        goal = self.points[rows, self.target]
        reached = (np.hypot(*(goal - self.pos).T) < radius) & ~self.done
        for i in np.flatnonzero(reached):
            nxt = self.target[i] + self.dir[i]
            if 0 <= nxt < self.n_points[i]:
                self.target[i] = nxt
            elif self.ends[i] == "turn_back":
                self.dir[i] = -self.dir[i]
                self.target[i] += self.dir[i]
            elif self.ends[i] == "respawn":
                first, second = self.points[i, 0], self.points[i, 1]
                d = second - first
                n = math.hypot(d[0], d[1])
                self.pos[i] = first
                self.vel[i] = self.v0[i] * d / n if n > 0 else 0.0
                self.dir[i], self.target[i] = 1, 1
                self.jumped[i] = True
                self._respawned(i)
            else:
                self.done[i] = True

    def _respawned(self, i: int) -> None:
        """A hook: walker i was put back at its start (ORCA moves its agent)."""

    def advance(self, k, robot_xy, robot_velocity_xy, robot_radius):
        if k != self.k + 1:
            raise ValueError(f"a reactive crowd advances one step at a time: step {self.k} to {k}")
        self.k = k
        t_prev = (k - 1) * self.dt
        self._step(t_prev, np.asarray(robot_xy, float), np.asarray(robot_velocity_xy, float), float(robot_radius))
        self._next_waypoints(self.params.waypoint_radius_m)
        return self.pos.copy(), self.vel.copy()

    def _step(self, t_prev, robot_xy, robot_vel, robot_radius) -> None:
        raise NotImplementedError


# ----------------------------------------------------------------------------- social force

def ellipse_b(r_ab: np.ndarray, speeds_b: np.ndarray, dirs_b: np.ndarray, step: float) -> np.ndarray:
    """The semi-minor axis b (A, B) of Helbing & Molnar's ellipse for separations r_ab = r_a - r_b
    (A, B, 2), the speeds (B,) and desired directions (B, 2) of the b's (pysocialforce's
    ``PedPedPotential.b``; negative values under the root clipped to 0)."""
    s = step * speeds_b
    qx = r_ab[..., 0] - s * dirs_b[:, 0]
    qy = r_ab[..., 1] - s * dirs_b[:, 1]
    in_sqrt = (np.sqrt(r_ab[..., 0] ** 2 + r_ab[..., 1] ** 2) + np.sqrt(qx * qx + qy * qy)) ** 2 - s * s
    return 0.5 * np.sqrt(np.maximum(in_sqrt, 0.0))


def elliptical_repulsion(r_ab: np.ndarray, speeds_b: np.ndarray, dirs_b: np.ndarray, e_a: np.ndarray,
                         pair: np.ndarray, v0: float, sigma: float, step: float, delta: float,
                         fov_deg: float, fov_factor: float, weight: np.ndarray | float = 1.0) -> np.ndarray:
    """Sum over b of weight_b w_ab f_ab (A, 2): f_ab = -grad V(b(r_ab)) by forward differences of
    `delta`, w_ab the field-of-view weight; `pair` (A, B) bool: the pairs that interact (not a
    with itself); `weight` (B,): a factor per b (the robot's own)."""
    def value(r):
        return v0 * np.exp(-ellipse_b(r, speeds_b, dirs_b, step) / sigma)

    v = value(r_ab)
    fx = np.where(pair, -(value(r_ab + np.array([delta, 0.0])) - v) / delta, 0.0)
    fy = np.where(pair, -(value(r_ab + np.array([0.0, delta])) - v) / delta, 0.0)
    in_sight = -(e_a[:, 0:1] * fx + e_a[:, 1:2] * fy) > np.sqrt(fx * fx + fy * fy) * math.cos(math.radians(fov_deg))
    w = np.where(pair, np.where(in_sight, 1.0, fov_factor), 0.0) * weight
    return np.stack([(w * fx).sum(axis=1), (w * fy).sum(axis=1)], axis=-1)


def obstacle_repulsion(pos: np.ndarray, closest: np.ndarray, found: np.ndarray, u0: float, r: float,
                       delta: float) -> np.ndarray:
    """-grad U(r_aB) (P, 2), U = u0 exp(-|r_aB| / r), r_aB = pos - closest, by forward differences
    (pysocialforce's ``PedSpacePotential.grad_r_aB``); 0 where no obstacle was `found`."""
    r_aB = pos - closest

    def value(x):
        return u0 * np.exp(-np.sqrt(x[..., 0] ** 2 + x[..., 1] ** 2) / r)

    v = value(r_aB)
    dvdx = (value(r_aB + np.array([delta, 0.0])) - v) / delta
    dvdy = (value(r_aB + np.array([0.0, delta])) - v) / delta
    return np.where(found[:, None], -np.stack([dvdx, dvdy], axis=-1), 0.0)


def nearest_obstacle_points(grid: GridMap, pos: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """For each point (P, 2): the nearest point of an occupied cell square of `grid` within
    `reach` (exact point-to-square distance, ties to the first cell in row-major order of the
    window), and whether there is one. Only a window of cells around each point is read (all
    windows at once: (P, 2w+1, 2w+1) cells, w = ceil(reach / resolution) + 1)."""
    pos = np.asarray(pos, dtype=float).reshape(-1, 2)
    res = grid.resolution
    ox, oy = grid.origin
    half = int(math.ceil(reach / res)) + 1
    offsets = np.arange(-half, half + 1)
    cx = np.floor((pos[:, 0] - ox) / res + 0.5).astype(np.int64)[:, None] + offsets  # (P, W) columns
    cy = np.floor((pos[:, 1] - oy) / res + 0.5).astype(np.int64)[:, None] + offsets  # (P, W) rows
    inside = ((cy >= 0) & (cy < grid.height))[:, :, None] & ((cx >= 0) & (cx < grid.width))[:, None, :]
    occ = grid.occupancy[np.clip(cy, 0, grid.height - 1)[:, :, None], np.clip(cx, 0, grid.width - 1)[:, None, :]]
    occ &= inside  # (P, W rows, W columns)
    centre_x, centre_y = ox + cx * res, oy + cy * res
    qx = np.clip(pos[:, 0:1], centre_x - res / 2, centre_x + res / 2)  # (P, W): per column
    qy = np.clip(pos[:, 1:2], centre_y - res / 2, centre_y + res / 2)  # (P, W): per row
    dx, dy = qx - pos[:, 0:1], qy - pos[:, 1:2]
    d2 = np.where(occ, dy[:, :, None] ** 2 + dx[:, None, :] ** 2, np.inf).reshape(len(pos), -1)
    j = np.argmin(d2, axis=1)
    best = d2[np.arange(len(pos)), j]
    found = best <= reach * reach
    row, col = np.divmod(j, len(offsets))
    closest = np.column_stack([qx[np.arange(len(pos)), col], qy[np.arange(len(pos)), row]])
    return np.where(found[:, None], closest, 0.0), found


def capped(velocity: np.ndarray, max_speed: np.ndarray) -> np.ndarray:
    """Velocities scaled down to `max_speed` (pysocialforce's ``PedState.capped_velocity``)."""
    speed = np.linalg.norm(velocity, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(speed > 0, np.minimum(1.0, max_speed / np.where(speed > 0, speed, 1.0)), 0.0)
    return velocity * factor[:, None]


class SocialForceCrowd(ReactiveCrowd):
    """``social_force`` (see the module docstring for the terms and their source)."""

    def __init__(self, world: World, dt: float, params: SocialForceParams | None = None, sees_robot: bool = True):
        super().__init__(world, dt, params or SocialForceParams(), sees_robot)
        self.truth = world.truth
        # the step in the kernels of sim/crowds_kernel.py (the same floats) unless SOADWA_REFERENCE=1
        self.compiled = accel.loop_compiled()
        if self.compiled:
            p = self.params
            self._occ = np.ascontiguousarray(self.truth.occupancy, dtype=bool)
            self._points = np.ascontiguousarray(self.points, dtype=float)
            self._fp = np.array([p.tau_s, p.ped_factor, p.ped_v0, p.ped_sigma_m, p.ellipse_step_s, p.gradient_step_m,
                                 math.cos(math.radians(p.fov_deg)), p.fov_factor, p.robot_factor, p.obstacle_factor,
                                 p.obstacle_u0, p.obstacle_r_m, p.obstacle_range_m, self.dt, p.max_speed_multiplier],
                                dtype=float)  # the layout of crowds_kernel.TAU ... MAX_SPEED_MULTIPLIER

    def forces(self, t_prev: float, robot_xy: np.ndarray, robot_vel: np.ndarray,
               robot_radius: float = 0.0) -> dict[str, np.ndarray]:
        """Each force (P, 2) on each walker at the current state (without the random one):
        ``desired``, ``pedestrians`` (the other walkers, and the robot when seen), ``obstacles``."""
        p = self.params
        e = self.desired_directions(t_prev)
        out = {"desired": (self.v0[:, None] * e - self.vel) / p.tau_s}
        n = len(self.pos)
        speeds = np.sqrt(self.vel[:, 0] ** 2 + self.vel[:, 1] ** 2)
        r_ab = self.pos[:, None, :] - self.pos[None, :, :]
        pair = ~np.eye(n, dtype=bool)
        weight = np.full(n, p.ped_factor)
        if self.sees_robot:  # the robot: one more column b
            rs = float(np.hypot(*robot_vel))
            re = robot_vel / rs if rs > 0 else np.zeros(2)
            # the separation from the robot disc's edge (the robot is no pedestrian-sized point)
            r = self.pos - robot_xy
            dist = np.hypot(r[:, 0], r[:, 1])
            r = r * (np.maximum(dist - robot_radius, 1e-6) / np.maximum(dist, 1e-12))[:, None]
            r_ab = np.concatenate([r_ab, r[:, None, :]], axis=1)
            speeds, dirs = np.append(speeds, rs), np.vstack([e, re])
            pair = np.concatenate([pair, np.ones((n, 1), dtype=bool)], axis=1)
            weight = np.append(weight, p.robot_factor)
        else:
            dirs = e
        out["pedestrians"] = elliptical_repulsion(r_ab, speeds, dirs, e, pair, p.ped_v0, p.ped_sigma_m,
                                                  p.ellipse_step_s, p.gradient_step_m, p.fov_deg, p.fov_factor,
                                                  weight)
        closest, found = nearest_obstacle_points(self.truth, self.pos, p.obstacle_range_m)
        out["obstacles"] = p.obstacle_factor * obstacle_repulsion(self.pos, closest, found, p.obstacle_u0,
                                                                  p.obstacle_r_m, p.gradient_step_m)
        return out

    def _step(self, t_prev, robot_xy, robot_vel, robot_radius):
        if self.compiled:
            self._step_compiled(t_prev, robot_xy, robot_vel, robot_radius)
            return
        p = self.params
        force = sum(self.forces(t_prev, robot_xy, robot_vel, robot_radius).values())
        if p.noise_std > 0:
            force = force + self.rng.normal(0.0, p.noise_std, size=self.pos.shape)
        self.vel = capped(self.vel + self.dt * force, p.max_speed_multiplier * self.v0)
        self.pos = self.pos + self.dt * self.vel

    def _step_compiled(self, t_prev, robot_xy, robot_vel, robot_radius) -> np.ndarray:
        """:meth:`_step` in the kernels of :mod:`~soadwa_cli.sim.crowds_kernel` (bit-identical):
        the exponents, numpy's exp of them (one call: numpy's exp on every machine), the rest.
        The random force is drawn here, as in the reference (the same draws in the same order).
        Returns the total force without the random one (for the tests)."""
        from soadwa_cli.sim import crowds_kernel as k

        p = self.params
        noisy = p.noise_std > 0
        noise = self.rng.normal(0.0, p.noise_std, size=self.pos.shape) if noisy else self.pos
        grid = self.truth
        robot = np.array([robot_xy[0], robot_xy[1], robot_vel[0], robot_vel[1], robot_radius], dtype=float)
        x, e, desired, found = k.social_force_exponents(
            self.pos, self.vel, self._points, self.target, self.done, self.start_time, self.v0, float(t_prev), robot,
            self.sees_robot, self._occ, float(grid.resolution), float(grid.origin[0]), float(grid.origin[1]),
            self._fp)
        self.pos, self.vel, force = k.social_force_finish(np.exp(x), e, desired, found, self.pos, self.vel, self.v0,
                                                          self.sees_robot, noise, noisy, self._fp)
        return force


# ----------------------------------------------------------------------------- ORCA

def obstacle_rectangles(occupancy: np.ndarray, x0: int, x1: int, y0: int, y1: int) -> list[tuple[int, int, int, int]]:
    """The occupied cells of columns x0..x1, rows y0..y1 (inclusive) as rectangles (cx0, cy0,
    cx1, cy1) of cells: the runs of each row, joined with an equal run of the row below."""
    open_runs: dict[tuple[int, int], int] = {}  # (start, end) -> first row
    out = []
    for y in range(y0, y1 + 2):
        runs = set()
        if y <= y1:
            row = occupancy[y, x0:x1 + 1]
            if row.any():
                d = np.diff(np.concatenate([[0], row.astype(np.int8), [0]]))
                runs = {(int(a) + x0, int(b) - 1 + x0) for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1))}
        for run in sorted(set(open_runs) - runs):
            out.append((run[0], open_runs.pop(run), run[1], y - 1))
        for run in sorted(runs - set(open_runs)):
            open_runs[run] = y
    return sorted(out, key=lambda r: (r[1], r[0]))


class OrcaCrowd(ReactiveCrowd):
    """``orca`` via RVO2 (``pyrvo``; see the module docstring). With ``simulate=False`` no RVO2
    simulator is made: the whole-loop kernel steps the agents itself (sim/orca_kernel.py, the same
    floats), from this model's state (float32, as RVO2 holds it) and walls."""

    def __init__(self, world: World, dt: float, params: OrcaParams | None = None, sees_robot: bool = True,
                 simulate: bool = True):
        super().__init__(world, dt, params or OrcaParams(), sees_robot)
        try:
            import pyrvo
        except ImportError:
            raise RuntimeError(ORCA_MISSING) from None
        p = self.params
        self.max_speed = p.max_speed_multiplier * self.v0
        key = ("orca_walls", p.obstacle_margin_m)
        if key not in world.derived:  # the same for every episode of the world
            world.derived[key] = self._walls(world.truth)
        self.rectangles = world.derived[key]
        self.world = world
        self._cell = (world.truth.resolution, *world.truth.origin)
        self.robot_agent = None
        if not simulate:
            self.sim = None
            self.pos = self.pos.astype(np.float32).astype(float)  # what _sync reads back from RVO2's agents
            self.vel = self.vel.astype(np.float32).astype(float)
            return
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(self.dt)
        for i in range(len(self.pos)):
            sim.add_agent(tuple(self.pos[i]), p.neighbor_dist_m, p.max_neighbors, p.time_horizon_s,
                          p.time_horizon_obst_s, float(self.radius[i]) + p.safety_space_m, float(self.max_speed[i]),
                          tuple(self.vel[i]))
        for polygon in self.obstacle_polygons():
            sim.add_obstacle(polygon)
        if self.rectangles:
            sim.process_obstacles()
        self.sim = sim
        self._sync()

    def obstacle_polygons(self) -> list[list[tuple[float, float]]]:
        """The walls' rectangles as RVO2 obstacles: their corners counter-clockwise, as RVO2 wants."""
        res, ox, oy = self._cell
        out = []
        for cx0, cy0, cx1, cy1 in self.rectangles:
            xa, xb = ox + (cx0 - 0.5) * res, ox + (cx1 + 0.5) * res
            ya, yb = oy + (cy0 - 0.5) * res, oy + (cy1 + 0.5) * res
            out.append([(xa, ya), (xb, ya), (xb, yb), (xa, yb)])
        return out

    def _walls(self, truth: GridMap) -> list:
        """The rectangles of occupied cells in the walkers' box widened by the margin."""
        if not len(self.pos):
            return []
        pts = self.points.reshape(-1, 2)
        m = self.params.obstacle_margin_m
        lo = truth.world_to_cell((float(pts[:, 0].min()) - m, float(pts[:, 1].min()) - m))
        hi = truth.world_to_cell((float(pts[:, 0].max()) + m, float(pts[:, 1].max()) + m))
        x0, y0 = max(lo[0], 0), max(lo[1], 0)
        x1, y1 = min(hi[0], truth.width - 1), min(hi[1], truth.height - 1)
        if x1 < x0 or y1 < y0:
            return []
        rects = obstacle_rectangles(truth.occupancy, x0, x1, y0, y1)
        if len(rects) > MAX_ORCA_RECTANGLES:
            raise RuntimeError(f"model orca: {len(rects)} obstacle rectangles around the walkers' routes, more "
                               f"than {MAX_ORCA_RECTANGLES}; lower params.obstacle_margin_m")
        return rects

    def _sync(self) -> None:
        """Read the agents' positions and velocities back (RVO2's float32 state is the truth)."""
        for i in range(len(self.pos)):
            self.pos[i] = self.sim.get_agent_position(i).to_tuple()
            self.vel[i] = self.sim.get_agent_velocity(i).to_tuple()

    def _respawned(self, i):
        self.sim.set_agent_position(i, tuple(self.pos[i]))
        self.sim.set_agent_velocity(i, tuple(self.vel[i]))
        self.pos[i] = self.sim.get_agent_position(i).to_tuple()
        self.vel[i] = self.sim.get_agent_velocity(i).to_tuple()

    def _step(self, t_prev, robot_xy, robot_vel, robot_radius):
        p = self.params
        e = self.desired_directions(t_prev)
        pref = self.v0[:, None] * e
        if p.noise_std > 0:  # breaks the symmetric deadlocks of ORCA (as RVO2's own examples do)
            pref = pref + np.where(self.v0[:, None] > 0, self.rng.normal(0.0, p.noise_std, pref.shape), 0.0)
        for i in range(len(self.pos)):
            self.sim.set_agent_pref_velocity(i, tuple(pref[i]))
        if self.sees_robot:
            speed = float(np.hypot(*robot_vel))
            if self.robot_agent is None:
                self.robot_agent = self.sim.add_agent(tuple(robot_xy), p.neighbor_dist_m, p.max_neighbors,
                                                      p.time_horizon_s, p.time_horizon_obst_s,
                                                      robot_radius + p.safety_space_m, max(speed, 1e-3),
                                                      tuple(robot_vel))
            r = self.robot_agent
            self.sim.set_agent_position(r, tuple(robot_xy))
            self.sim.set_agent_velocity(r, tuple(robot_vel))
            self.sim.set_agent_pref_velocity(r, tuple(robot_vel))
            self.sim.set_agent_radius(r, robot_radius + p.safety_space_m)
            self.sim.set_agent_max_speed(r, max(speed, 1e-3))
        self.sim.do_step()
        self._sync()


# ----------------------------------------------------------------------------- building

def make_crowd_model(world: World, dt: float, simulate: bool = True) -> CrowdModel:
    """The world's pedestrian model for one episode (a fresh state and generator); `simulate`
    False: an ORCA model without its RVO2 simulator (the whole-loop kernel steps it)."""
    spec = world.crowd_spec
    if spec.model == "linear" or not len(world.crowd):
        return LinearCrowd(world, dt)
    if spec.model == "social_force":
        return SocialForceCrowd(world, dt, spec.params, spec.sees_robot)
    if spec.model == "orca":
        return OrcaCrowd(world, dt, spec.params, spec.sees_robot, simulate)
    raise ValueError(f"unknown pedestrian model {spec.model!r} (expected one of {', '.join(MODELS)})")
