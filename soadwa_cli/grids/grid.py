"""Occupancy grid maps: the type and its conventions.

Conventions (SPEC section 2):

* cell (x, y) is array element ``occupancy[y, x]``; y grows upwards;
* the centre of cell (x, y) is at ``origin + (x, y) * resolution`` metres, and the cell covers
  a square of side ``resolution`` around it;
* the map border is a wall: nothing may leave the map;
* ``unmapped`` (optional, bool ``[y, x]``) marks the cells a map file leaves unknown (a ROS
  map's -1 cells). They are already in ``occupancy`` or not, as the reader was told
  (``unknown_as``); the mask is kept so that ``maps info`` and the figures can show them. It
  has nothing to do with a scenario's unknown obstacles (cells missing from the known map).

The file formats are in :mod:`soadwa_cli.grids.formats`, random maps in
:mod:`soadwa_cli.grids.random_maps`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


Cell = tuple[int, int]


@dataclass(frozen=True)
class GridMap:
    """A 2-D occupancy grid. ``occupancy[y, x]`` is True where cell (x, y) is blocked."""

    occupancy: np.ndarray
    resolution: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    name: str = field(default="map", compare=False)
    unmapped: np.ndarray | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupancy, dtype=bool)
        if occ.ndim != 2 or occ.size == 0:
            raise ValueError("occupancy must be a non-empty 2-D array")
        if not self.resolution > 0:
            raise ValueError("resolution must be positive")
        occ = occ.copy()
        occ.setflags(write=False)
        object.__setattr__(self, "occupancy", occ)
        if self.unmapped is not None:
            unmapped = np.array(self.unmapped, dtype=bool)
            if unmapped.shape != occ.shape:
                raise ValueError("unmapped must have the shape of occupancy")
            if not unmapped.any():
                unmapped = None
            else:
                unmapped.setflags(write=False)
            object.__setattr__(self, "unmapped", unmapped)
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))

    @property
    def width(self) -> int:
        return int(self.occupancy.shape[1])

    @property
    def height(self) -> int:
        return int(self.occupancy.shape[0])

    @property
    def obstacle_count(self) -> int:
        return int(self.occupancy.sum())

    @property
    def coverage(self) -> float:
        return self.obstacle_count / self.occupancy.size

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the mapped area in metres (cell edges)."""
        h = self.resolution / 2
        ox, oy = self.origin
        return (ox - h, ox + (self.width - 1) * self.resolution + h,
                oy - h, oy + (self.height - 1) * self.resolution + h)

    def in_bounds(self, cell: Cell) -> bool:
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height

    def is_free(self, cell: Cell) -> bool:
        return self.in_bounds(cell) and not bool(self.occupancy[cell[1], cell[0]])

    def cell_to_world(self, cell: Cell) -> tuple[float, float]:
        return (self.origin[0] + cell[0] * self.resolution, self.origin[1] + cell[1] * self.resolution)

    def cells_to_world(self, cells: np.ndarray) -> np.ndarray:
        """(N, 2) integer cells -> (N, 2) world points (cell centres)."""
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        return cells * self.resolution + np.asarray(self.origin)

    def world_to_cell(self, point: tuple[float, float]) -> Cell:
        x = int(np.floor((point[0] - self.origin[0]) / self.resolution + 0.5))
        y = int(np.floor((point[1] - self.origin[1]) / self.resolution + 0.5))
        return (x, y)

    def with_occupancy(self, occupancy: np.ndarray, name: str | None = None) -> "GridMap":
        return GridMap(occupancy, self.resolution, self.origin, name or self.name, self.unmapped)

    def inflated(self, radius: float) -> np.ndarray:
        """Cells whose centre lies closer than `radius` to an occupied cell's square (or the border).

        With radius < resolution / 2 this is the occupancy itself: any free cell centre is at least
        half a cell from every occupied square.
        """
        occ = self.occupancy
        if radius < self.resolution / 2:
            return occ.copy()
        reach, structure = self._inflation(radius)
        from scipy import ndimage  # here, not at module level: `maps info` and `configs` need no scipy

        padded = np.pad(occ, reach, constant_values=True)  # the border is a wall
        grown = ndimage.binary_dilation(padded, structure=structure)
        return grown[reach:-reach, reach:-reach]

    def fits(self, cell: Cell, radius: float) -> bool:
        """Is `cell` free of :meth:`inflated` (`radius`)? The same rule, on the cell's window alone."""
        x, y = cell
        if radius < self.resolution / 2:
            return not self.occupancy[y, x]
        reach, structure = self._inflation(radius)
        window = np.ones((2 * reach + 1, 2 * reach + 1), dtype=bool)  # off the map: the border, a wall
        y0, y1 = max(y - reach, 0), min(y + reach + 1, self.height)
        x0, x1 = max(x - reach, 0), min(x + reach + 1, self.width)
        window[y0 - y + reach:y1 - y + reach, x0 - x + reach:x1 - x + reach] = self.occupancy[y0:y1, x0:x1]
        return not (window & structure).any()

    def _inflation(self, radius: float) -> tuple[int, np.ndarray]:
        """(reach, structure) of :meth:`inflated`: the offsets (dx, dy) whose square lies within
        `radius` of a cell's centre."""
        reach = int(np.ceil(radius / self.resolution + 0.5))
        offs = np.arange(-reach, reach + 1)
        dx, dy = np.meshgrid(offs, offs)
        gap = np.hypot(np.maximum(np.abs(dx) - 0.5, 0), np.maximum(np.abs(dy) - 0.5, 0)) * self.resolution
        return reach, gap < radius


def reachable(grid: GridMap, start: Cell, goal: Cell, clearance: float = 0.0) -> bool:
    """Is `goal` 4-connected to `start` on the grid inflated by `clearance`?"""
    from scipy import ndimage

    blocked = grid.inflated(clearance)
    if blocked[start[1], start[0]] or blocked[goal[1], goal[0]]:
        return False
    labels, _ = ndimage.label(~blocked)  # default structure = 4-connectivity
    return labels[start[1], start[0]] == labels[goal[1], goal[0]]
