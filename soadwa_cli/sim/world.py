"""The simulated world and what the robot can know of it (SPEC 2).

* ``known``: the map the planners are given;
* ``unknown``: obstacle cells missing from that map (the true obstacles are known | unknown);
* pedestrians: discs walking at constant speed along a segment, back and forth or once.

A :class:`Sensor` is a disc of radius R around the robot. It reveals every unknown cell whose
square comes within R of the robot centre, and reports every pedestrian whose disc does. The
planner's :class:`WorldView` holds only the known map plus what has been revealed so far.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from soadwa_cli.grids.grid import GridMap


@dataclass(frozen=True)
class Pedestrian:
    """A disc walking from `a` to `b` at `speed` (m/s), starting `offset_s` seconds into its walk.

    ``mode = "patrol"`` walks back and forth forever; ``"once"`` walks a -> b and then stands at b.
    Before its walk starts (negative walk time) it stands at a.
    """

    a: tuple[float, float]
    b: tuple[float, float]
    speed: float
    radius: float = 0.3
    mode: Literal["patrol", "once"] = "patrol"
    offset_s: float = 0.0

    @property
    def length(self) -> float:
        return float(np.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1]))

    def state(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Positions (..., 2) and velocities (..., 2) at times `t`."""
        t = np.asarray(t, dtype=float)
        a, b = np.asarray(self.a), np.asarray(self.b)
        length = max(self.length, 1e-9)
        unit = (b - a) / length
        s = np.maximum((t + self.offset_s) * self.speed, 0.0)  # distance walked
        moving = (t + self.offset_s) > 0
        if self.mode == "once":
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
    """All pedestrians of a world as arrays, so their states at a time come in one computation."""

    def __init__(self, pedestrians: tuple[Pedestrian, ...]):
        self.a = np.array([p.a for p in pedestrians], dtype=float).reshape(-1, 2)
        b = np.array([p.b for p in pedestrians], dtype=float).reshape(-1, 2)
        self.length = np.maximum(np.hypot(*(b - self.a).T), 1e-9)
        self.unit = (b - self.a) / self.length[:, None]
        self.speed = np.array([p.speed for p in pedestrians], dtype=float)
        self.offset = np.array([p.offset_s for p in pedestrians], dtype=float)
        self.once = np.array([p.mode == "once" for p in pedestrians], dtype=bool)
        self.radius = np.array([p.radius for p in pedestrians], dtype=float)

    def __len__(self) -> int:
        return len(self.speed)

    def states(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Positions (P, 2) and velocities (P, 2) at time t (the same rule as Pedestrian.state)."""
        walk = t + self.offset
        s = np.maximum(walk * self.speed, 0.0)
        phase = np.mod(s, 2 * self.length)
        forward = phase <= self.length
        along = np.where(self.once, np.minimum(s, self.length),
                         np.where(forward, phase, 2 * self.length - phase))
        direction = np.where(walk > 0, np.where(self.once, (s < self.length) * 1.0,
                                                np.where(forward, 1.0, -1.0)), 0.0)
        return self.a + along[:, None] * self.unit, (direction * self.speed)[:, None] * self.unit


@dataclass(frozen=True)
class World:
    known: GridMap
    unknown: np.ndarray  # bool [y, x]: obstacle cells missing from the known map
    pedestrians: tuple[Pedestrian, ...] = ()
    crowd: Crowd = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "crowd", Crowd(self.pedestrians))

    @property
    def truth(self) -> GridMap:
        return self.known.with_occupancy(self.known.occupancy | self.unknown, name=self.known.name)

    def pedestrian_states(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (P, 2), velocities (P, 2) and radii (P,) of all pedestrians at time t."""
        pos, vel = self.crowd.states(t)
        return pos, vel, self.crowd.radius


@dataclass
class WorldView:
    """What the planner knows: the known map plus the revealed unknown cells (mutable per episode)."""

    known: GridMap
    revealed: np.ndarray = field(default=None)  # bool [y, x]

    def __post_init__(self) -> None:
        if self.revealed is None:
            self.revealed = np.zeros_like(self.known.occupancy)

    @property
    def occupancy(self) -> np.ndarray:
        return self.known.occupancy | self.revealed


@dataclass(frozen=True)
class Sensor:
    range_m: float = 5.0

    def cells_in_range(self, grid: GridMap, x: float, y: float) -> np.ndarray:
        """bool [y, x]: cells whose square comes within range of (x, y)."""
        res = grid.resolution
        cx = grid.origin[0] + np.arange(grid.width) * res
        cy = grid.origin[1] + np.arange(grid.height) * res
        dx = np.maximum(np.abs(cx - x) - res / 2, 0.0)
        dy = np.maximum(np.abs(cy - y) - res / 2, 0.0)
        return (dy[:, None] ** 2 + dx[None, :] ** 2) <= self.range_m ** 2

    def sense(self, world: World, view: WorldView, x: float, y: float) -> np.ndarray:
        """Reveal unknown cells in range; returns the newly revealed cells as (N, 2) x, y."""
        if not world.unknown.any() or view.revealed.sum() == world.unknown.sum():
            return np.empty((0, 2), dtype=int)
        new = world.unknown & self.cells_in_range(world.known, x, y) & ~view.revealed
        if new.any():
            view.revealed = view.revealed | new
        ys, xs = np.nonzero(new)
        return np.column_stack([xs, ys])

    def visible_pedestrians(self, world: World, x: float, y: float, t: float):
        """Positions, velocities and radii of the pedestrians whose disc is within range at time t."""
        pos, vel, rad = world.pedestrian_states(t)
        if len(pos) == 0:
            return pos, vel, rad
        seen = np.hypot(pos[:, 0] - x, pos[:, 1] - y) - rad <= self.range_m
        return pos[seen], vel[seen], rad[seen]
