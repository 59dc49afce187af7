"""The simulated world and what the robot can know of it (SPEC 2).

* ``known``: the map the planners are given;
* ``unknown``: obstacle cells missing from that map (the true obstacles are known | unknown);
* pedestrians: discs walking at constant speed along a segment or a polyline, back and forth,
  once, or again from the start (the linear model; :mod:`soadwa_cli.sim.crowds` has the
  reactive ones, which start from these walks).

A :class:`Sensor` is a disc of radius R around the robot. It reveals every unknown cell whose
square comes within R of the robot centre, and reports every pedestrian whose disc does. The
planner's :class:`WorldView` holds only the known map plus what has been revealed so far.

Per control step nothing here touches the whole map, nor even every cell in range: the sensor
tests only the unknown cells near the robot (found through :class:`CellIndex`, the unknown cells
grouped by blocks of the map), with the same arithmetic as the whole-map test, and the counts that
tell it when everything is revealed are kept, not recomputed. The true map (:attr:`World.truth`)
is built once per world.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np

from soadwa_cli.grids.grid import GridMap


END_MODES = {"patrol": "turn_back", "once": "stop", "turn_back": "turn_back", "respawn": "respawn", "stop": "stop"}


@dataclass(frozen=True)
class Pedestrian:
    """A disc walking from `a` to `b` (or along `route`) at `speed` (m/s), starting `offset_s`
    seconds into its walk.

    ``mode``: what it does at the end of its way. ``"patrol"`` (= ``"turn_back"``) walks back and
    forth forever; ``"once"`` (= ``"stop"``) walks to the end and then stands there;
    ``"respawn"`` starts again at the first point. Before its walk starts (negative walk time) it
    stands at the first point. `route` (two or more points, first `a`, last `b`) replaces the
    segment a -> b by a polyline walked at constant speed.
    """

    a: tuple[float, float]
    b: tuple[float, float]
    speed: float
    radius: float = 0.3
    mode: Literal["patrol", "once", "turn_back", "respawn", "stop"] = "patrol"
    offset_s: float = 0.0
    route: tuple[tuple[float, float], ...] = ()

    @property
    def points(self) -> tuple[tuple[float, float], ...]:
        """The way it walks: `route`, or (a, b)."""
        return tuple(self.route) if self.route else (tuple(self.a), tuple(self.b))

    @property
    def end(self) -> str:
        """``turn_back``, ``respawn`` or ``stop``."""
        return END_MODES[self.mode]

    @property
    def length(self) -> float:
        pts = np.asarray(self.points, dtype=float)
        return float(np.hypot(*np.diff(pts, axis=0).T).sum())

    def state(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Positions (..., 2) and velocities (..., 2) at times `t`."""
        if self.route or self.end == "respawn":  # the general rule: Crowd's
            times = np.asarray(t, dtype=float)
            pos, vel = Crowd((self,)).states_at(times.reshape(-1))
            return pos[:, 0].reshape(times.shape + (2,)), vel[:, 0].reshape(times.shape + (2,))
        t = np.asarray(t, dtype=float)
        a, b = np.asarray(self.a), np.asarray(self.b)
        length = max(self.length, 1e-9)
        unit = (b - a) / length
        s = np.maximum((t + self.offset_s) * self.speed, 0.0)  # distance walked
        moving = (t + self.offset_s) > 0
        if self.end == "stop":
            along = np.minimum(s, length)
            direction = np.where((s < length) & moving, 1.0, 0.0)
        else:
            phase = np.mod(s, 2 * length)
            along = np.where(phase <= length, phase, 2 * length - phase)
            direction = np.where(moving, np.where(phase <= length, 1.0, -1.0), 0.0)
        pos = a + along[..., None] * unit
        vel = (direction * self.speed)[..., None] * unit
        return pos, vel


class Crowd:
    """All pedestrians of a world as arrays, so their states at a time come in one computation.

    Walkers on polylines (``route``) have their segments padded to the longest route; when every
    walker walks one segment the computation is exactly the one-segment rule (no look-up of the
    segment), so two-point walkers give the same numbers bit for bit as before routes existed."""

    def __init__(self, pedestrians: tuple[Pedestrian, ...]):
        routes = [np.asarray(p.points, dtype=float) for p in pedestrians]
        n_seg = max((len(r) - 1 for r in routes), default=1)
        self.n_segments = n_seg
        pts = np.zeros((len(routes), n_seg + 1, 2))
        seg = np.zeros((len(routes), n_seg))
        for i, r in enumerate(routes):
            pts[i, :len(r)] = r
            pts[i, len(r):] = r[-1]  # padding: zero-length segments at the end
            seg[i, :len(r) - 1] = np.hypot(*np.diff(r, axis=0).T)
        self.points = pts
        self.a = pts[:, 0].reshape(-1, 2)
        b = np.array([p.points[-1] for p in pedestrians], dtype=float).reshape(-1, 2)
        if n_seg == 1:
            self.length = np.maximum(np.hypot(*(b - self.a).T), 1e-9)
            self.unit = (b - self.a) / self.length[:, None]
        else:
            self.length = np.maximum(seg.sum(axis=1), 1e-9)
            self.unit = (b - self.a) / np.maximum(np.hypot(*(b - self.a).T), 1e-9)[:, None]
        # per segment: start distance along the route, unit vector; interior boundaries (inf: padding)
        self.cum = np.concatenate([np.zeros((len(routes), 1)), np.cumsum(seg, axis=1)], axis=1)
        self.seg_unit = np.diff(pts, axis=1) / np.maximum(seg, 1e-9)[..., None]
        lengths = np.array([len(r) - 1 for r in routes], dtype=int)
        inner = self.cum[:, 1:n_seg].copy()
        inner[np.arange(1, n_seg)[None, :] >= lengths[:, None]] = np.inf
        self.boundaries = inner
        self.speed = np.array([p.speed for p in pedestrians], dtype=float)
        self.offset = np.array([p.offset_s for p in pedestrians], dtype=float)
        self.once = np.array([p.end == "stop" for p in pedestrians], dtype=bool)
        self.respawn = np.array([p.end == "respawn" for p in pedestrians], dtype=bool)
        self.radius = np.array([p.radius for p in pedestrians], dtype=float)
        self.two_length = 2 * self.length

    def __len__(self) -> int:
        return len(self.speed)

    def states(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Positions (P, 2) and velocities (P, 2) at time t (the same rule as Pedestrian.state)."""
        pos, vel = self.states_at(np.array([t], dtype=float))
        return pos[0], vel[0]

    def walked(self, times: np.ndarray) -> np.ndarray:
        """Distance walked (K, P) by each walker at K times (0 before its walk starts)."""
        walk = np.asarray(times, dtype=float)[:, None] + self.offset
        return np.maximum(walk * self.speed, 0.0)

    def states_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (K, P, 2) and velocities (K, P, 2) at K times; element-wise, so row k equals
        ``states(times[k])`` exactly."""
        walk = np.asarray(times, dtype=float)[:, None] + self.offset
        s = np.maximum(walk * self.speed, 0.0)
        phase = np.mod(s, self.two_length)
        forward = phase <= self.length
        along = np.where(self.once, np.minimum(s, self.length),
                         np.where(forward, phase, self.two_length - phase))
        direction = np.where(walk > 0, np.where(self.once, (s < self.length) * 1.0,
                                                np.where(forward, 1.0, -1.0)), 0.0)
        if self.respawn.any():  # walks the way again from its start: always forward
            along = np.where(self.respawn, np.mod(s, self.length), along)
            direction = np.where(self.respawn, np.where(walk > 0, 1.0, 0.0), direction)
        if self.n_segments == 1:
            return self.a + along[..., None] * self.unit, (direction * self.speed)[..., None] * self.unit
        j = (self.boundaries[None] <= along[..., None]).sum(axis=-1)  # the segment of each walker (K, P)
        rows = np.arange(len(self.speed))[None, :]
        start, unit = self.points[rows, j], self.seg_unit[rows, j]
        return start + (along - self.cum[rows, j])[..., None] * unit, (direction * self.speed)[..., None] * unit

    def segment_and_direction(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """For each walker at time t: the index of the route segment it is on (P,) and its walking
        direction along the route (+1 forward, -1 back, 0 standing), by the rule of
        :meth:`states_at` (the reactive models start from these)."""
        walk = t + self.offset
        s = np.maximum(walk * self.speed, 0.0)
        phase = np.mod(s, self.two_length)
        forward = phase <= self.length
        along = np.where(self.once, np.minimum(s, self.length),
                         np.where(forward, phase, self.two_length - phase))
        direction = np.where(self.once, np.where(s < self.length, 1.0, 0.0), np.where(forward, 1.0, -1.0))
        along = np.where(self.respawn, np.mod(s, self.length), along)
        direction = np.where(self.respawn, 1.0, direction)
        j = (self.boundaries <= along[:, None]).sum(axis=-1)
        return j, direction


class CrowdTimeline:
    """The pedestrians' states at the control steps k dt, k = 0, 1, ..., computed a chunk of
    steps at a time (one array computation instead of one per step)."""

    CHUNK = 128

    def __init__(self, crowd: Crowd, dt: float):
        self.crowd = crowd
        self.dt = dt
        self._first = -1
        self._pos = self._vel = None

    def at(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (P, 2) at time k * dt (as ``crowd.states(k * dt)``)."""
        first = k - k % self.CHUNK
        if first != self._first:
            self._pos, self._vel = self.crowd.states_at(np.arange(first, first + self.CHUNK) * self.dt)
            self._first = first
        return self._pos[k - first], self._vel[k - first]


class CellIndex:
    """The cells of a bool mask, grouped by BLOCK x BLOCK blocks of the map, for finding the
    cells near a point without scanning the map."""

    BLOCK = 32

    def __init__(self, mask: np.ndarray):
        ys, xs = np.nonzero(mask)
        b = self.BLOCK
        self.blocks_x = -(-mask.shape[1] // b)
        self.blocks_y = -(-mask.shape[0] // b)
        key = (ys // b) * self.blocks_x + xs // b
        order = np.argsort(key, kind="stable")
        self.xs, self.ys = xs[order], ys[order]
        self.starts = np.searchsorted(key[order], np.arange(self.blocks_x * self.blocks_y + 1))

    def __len__(self) -> int:
        return len(self.xs)

    def within(self, x0: int, x1: int, y0: int, y1: int) -> np.ndarray:
        """Indices of the cells of every block that meets columns x0..x1-1, rows y0..y1-1."""
        if x1 <= x0 or y1 <= y0 or not len(self.xs):
            return np.empty(0, dtype=np.intp)
        b = self.BLOCK
        bx0, bx1 = x0 // b, (x1 - 1) // b
        pieces = [np.arange(self.starts[by * self.blocks_x + bx0], self.starts[by * self.blocks_x + bx1 + 1])
                  for by in range(y0 // b, (y1 - 1) // b + 1)]
        return np.concatenate(pieces)


@dataclass(frozen=True)
class CrowdSpec:
    """How the pedestrians of a world move (see :mod:`soadwa_cli.sim.crowds`): the model
    (``linear``, ``social_force``, ``orca``), whether the reactive models see the robot, the
    model's parameters (its params dataclass; None: the defaults) and the seed of the model's own
    random generator (a SeedSequence, derived from the trial's seed; every episode of the trial
    starts a fresh generator from it, so every algorithm meets the same pedestrian noise)."""

    model: str = "linear"
    sees_robot: bool = True
    params: Any = None
    seed: np.random.SeedSequence | None = field(default=None, compare=False)

    def rng(self) -> np.random.Generator:
        return np.random.default_rng(self.seed if self.seed is not None else 0)


@dataclass(frozen=True)
class World:
    known: GridMap
    unknown: np.ndarray  # bool [y, x]: obstacle cells missing from the known map
    pedestrians: tuple[Pedestrian, ...] = ()
    crowd_spec: CrowdSpec = CrowdSpec()
    crowd: Crowd = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "crowd", Crowd(self.pedestrians))

    @cached_property
    def truth(self) -> GridMap:
        """The true map, known | unknown (built on first use, then kept)."""
        return self.known.with_occupancy(self.known.occupancy | self.unknown, name=self.known.name)

    @cached_property
    def derived(self) -> dict:
        """A memo of what the world's models derive from it alone and never change, shared by the
        episodes of its trial (the ORCA walls and their tree: sim/crowds.py, sim/orca_kernel.py),
        keyed by what else the value depends on."""
        return {}

    @cached_property
    def unknown_count(self) -> int:
        return int(np.count_nonzero(self.unknown))

    @cached_property
    def unknown_cells(self) -> CellIndex:
        return CellIndex(self.unknown)

    def pedestrian_states(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (P, 2), velocities (P, 2) and radii (P,) of all pedestrians at time t, on their
        `linear` walks (the article's model; an episode records the states of any model in
        ``Episode.crowd_positions`` and ``crowd_velocities``)."""
        pos, vel = self.crowd.states(t)
        return pos, vel, self.crowd.radius


@dataclass
class WorldView:
    """What the planner knows: the known map plus the revealed unknown cells (mutable per episode)."""

    known: GridMap
    revealed: np.ndarray = field(default=None)  # bool [y, x]
    revealed_count: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.revealed is None:
            self.revealed = np.zeros_like(self.known.occupancy)
        else:
            self.revealed = np.array(self.revealed, dtype=bool)
        self.revealed_count = int(np.count_nonzero(self.revealed))
        self._occupancy = None

    def reveal(self, xs: np.ndarray, ys: np.ndarray) -> None:
        """Mark the cells (xs[i], ys[i]) as revealed (none of them revealed before)."""
        self.revealed[ys, xs] = True
        self.revealed_count += len(xs)
        if self._occupancy is not None:
            self._occupancy[ys, xs] = True

    @property
    def occupancy(self) -> np.ndarray:
        """known | revealed (read-only; kept up to date, built on first use)."""
        if self._occupancy is None:
            self._occupancy = self.known.occupancy | self.revealed
        view = self._occupancy.view()
        view.setflags(write=False)
        return view


@dataclass(frozen=True)
class Sensor:
    range_m: float = 5.0

    def window(self, grid: GridMap, x: float, y: float) -> tuple[tuple[slice, slice], np.ndarray]:
        """The cells whose square comes within range of (x, y): a window (row and column slices)
        of the map and a bool mask over it. The window holds every such cell; the mask is the
        exact test, the same arithmetic as :meth:`cells_in_range`."""
        res = grid.resolution
        (y0, y1), (x0, x1) = self._bounds(grid, x, y)
        cx = grid.origin[0] + np.arange(x0, x1) * res
        cy = grid.origin[1] + np.arange(y0, y1) * res
        dx = np.maximum(np.abs(cx - x) - res / 2, 0.0)
        dy = np.maximum(np.abs(cy - y) - res / 2, 0.0)
        return (slice(y0, y1), slice(x0, x1)), (dy[:, None] ** 2 + dx[None, :] ** 2) <= self.range_m ** 2

    def _bounds(self, grid: GridMap, x: float, y: float):
        """((y0, y1), (x0, x1)): a window of cells that holds every cell in range of (x, y)."""
        res = grid.resolution
        r = self.range_m + res  # a little wider than needed: the exact test decides
        x0 = min(max(int(np.floor((x - r - grid.origin[0]) / res)), 0), grid.width)
        x1 = min(max(int(np.ceil((x + r - grid.origin[0]) / res)) + 1, 0), grid.width)
        y0 = min(max(int(np.floor((y - r - grid.origin[1]) / res)), 0), grid.height)
        y1 = min(max(int(np.ceil((y + r - grid.origin[1]) / res)) + 1, 0), grid.height)
        return (y0, y1), (x0, x1)

    def cells_in_range(self, grid: GridMap, x: float, y: float) -> np.ndarray:
        """bool [y, x] over the whole map: cells whose square comes within range of (x, y)."""
        out = np.zeros(grid.occupancy.shape, dtype=bool)
        window, mask = self.window(grid, x, y)
        out[window] = mask
        return out

    def sense(self, world: World, view: WorldView, x: float, y: float) -> np.ndarray:
        """Reveal unknown cells in range; returns the newly revealed cells as (N, 2) x, y, in
        row-major order (by y, then x)."""
        if view.revealed_count >= world.unknown_count:
            return np.empty((0, 2), dtype=int)
        grid = world.known
        index = world.unknown_cells
        if len(index) <= CellIndex.BLOCK:  # a few cells: test them all
            xs, ys = index.xs, index.ys
        else:
            rows, cols = self._bounds(grid, x, y)
            near = index.within(cols[0], cols[1], rows[0], rows[1])
            if not len(near):
                return np.empty((0, 2), dtype=int)
            xs, ys = index.xs[near], index.ys[near]
        res = grid.resolution
        dx = np.maximum(np.abs(grid.origin[0] + xs * res - x) - res / 2, 0.0)  # as in window()
        dy = np.maximum(np.abs(grid.origin[1] + ys * res - y) - res / 2, 0.0)
        new = (dy ** 2 + dx ** 2 <= self.range_m ** 2) & ~view.revealed[ys, xs]
        if not new.any():
            return np.empty((0, 2), dtype=int)
        xs, ys = xs[new], ys[new]
        order = np.lexsort((xs, ys))
        xs, ys = xs[order], ys[order]
        view.reveal(xs, ys)
        return np.column_stack([xs, ys])

    def visible_pedestrians(self, world: World, x: float, y: float, t: float):
        """Positions, velocities and radii of the pedestrians whose disc is within range at time t, on
        their `linear` walks (see :meth:`World.pedestrian_states`)."""
        pos, vel, rad = world.pedestrian_states(t)
        return self.in_range(pos, vel, rad, x, y)

    def in_range(self, pos: np.ndarray, vel: np.ndarray, rad: np.ndarray, x: float, y: float):
        """The pedestrians (given their states) whose disc is within range of (x, y)."""
        if len(pos) == 0:
            return pos, vel, rad
        seen = np.hypot(pos[:, 0] - x, pos[:, 1] - y) - rad <= self.range_m
        return pos[seen], vel[seen], rad[seen]
