"""Occupancy grid maps: the type, file formats and seeded random maps.

Conventions (SPEC section 2):

* cell (x, y) is array element ``occupancy[y, x]``; y grows upwards;
* the centre of cell (x, y) is at ``origin + (x, y) * resolution`` metres, and the cell covers
  a square of side ``resolution`` around it;
* the map border is a wall: nothing may leave the map.

Plain-text format (``.txt``): one text line per grid row, the top line is the highest y (the map
reads as it looks on screen); ``#`` is an occupied cell, ``.`` a free one; every line has the
same length; blank lines and lines starting with ``;`` are ignored. ``.npy``: a 2-D array
``arr[y, x]``, nonzero = occupied. MovingAI ``.map`` files (rows top to bottom, x = column)
are read by :func:`load_movingai`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from soadwa_cli.errors import InputError

Cell = tuple[int, int]


@dataclass(frozen=True)
class GridMap:
    """A 2-D occupancy grid. ``occupancy[y, x]`` is True where cell (x, y) is blocked."""

    occupancy: np.ndarray
    resolution: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    name: str = field(default="map", compare=False)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupancy, dtype=bool)
        if occ.ndim != 2 or occ.size == 0:
            raise ValueError("occupancy must be a non-empty 2-D array")
        if not self.resolution > 0:
            raise ValueError("resolution must be positive")
        occ = occ.copy()
        occ.setflags(write=False)
        object.__setattr__(self, "occupancy", occ)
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
        return GridMap(occupancy, self.resolution, self.origin, name or self.name)

    def inflated(self, radius: float) -> np.ndarray:
        """Cells whose centre lies closer than `radius` to an occupied cell's square (or the border).

        With radius < resolution / 2 this is the occupancy itself: any free cell centre is at least
        half a cell from every occupied square.
        """
        occ = self.occupancy
        if radius < self.resolution / 2:
            return occ.copy()
        reach = int(np.ceil(radius / self.resolution + 0.5))
        offs = np.arange(-reach, reach + 1)
        dx, dy = np.meshgrid(offs, offs)
        gap = np.hypot(np.maximum(np.abs(dx) - 0.5, 0), np.maximum(np.abs(dy) - 0.5, 0)) * self.resolution
        structure = gap < radius
        padded = np.pad(occ, reach, constant_values=True)  # the border is a wall
        grown = ndimage.binary_dilation(padded, structure=structure)
        return grown[reach:-reach, reach:-reach]


# ----------------------------------------------------------------------------- file formats

def parse_text_map(text: str, source: str = "<text>") -> np.ndarray:
    """Parse the plain-text format into ``occupancy[y, x]`` (top text line = highest y)."""
    rows = [line.rstrip("\r\n") for line in text.splitlines()]
    rows = [r.rstrip() for r in rows if r.strip() and not r.lstrip().startswith(";")]
    if not rows:
        raise InputError("map file has no rows", source=source)
    width = len(rows[0])
    for i, row in enumerate(rows, start=1):
        if len(row) != width:
            raise InputError(f"row {i} has {len(row)} cells, expected {width}", source=source)
        bad = set(row) - {"#", "."}
        if bad:
            raise InputError(f"row {i} has unknown cell character {sorted(bad)[0]!r} (use '#' or '.')",
                             source=source)
    occ = np.array([[c == "#" for c in row] for row in rows], dtype=bool)
    return occ[::-1]  # first text line is the top row (highest y)


def format_text_map(occupancy: np.ndarray) -> str:
    occ = np.asarray(occupancy, dtype=bool)
    return "\n".join("".join("#" if v else "." for v in row) for row in occ[::-1]) + "\n"


def load_map(path: str | Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
    """Load a ``.txt``, ``.npy`` or MovingAI ``.map`` file."""
    path = Path(path)
    if not path.is_file():
        raise InputError("map file not found", source=str(path))
    if path.suffix == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise InputError(f"not a readable .npy array ({exc})", source=str(path)) from None
        if arr.ndim != 2 or arr.size == 0:
            raise InputError(f"expected a 2-D array, got shape {arr.shape}", source=str(path))
        occ = arr != 0
    elif path.suffix == ".map":
        return load_movingai(path, resolution, origin)
    else:
        occ = parse_text_map(path.read_text(encoding="utf-8", errors="replace"), source=str(path))
    return GridMap(occ, resolution, origin, name=path.stem)


def save_map(grid: GridMap, path: str | Path) -> None:
    """Save as ``.npy`` (``arr[y, x]`` as uint8) or the plain-text format (any other suffix)."""
    from soadwa_cli.fileio import atomic_write_bytes, atomic_write_text

    path = Path(path)
    if path.suffix == ".npy":
        import io

        buf = io.BytesIO()
        np.save(buf, grid.occupancy.astype(np.uint8))
        atomic_write_bytes(path, buf.getvalue())
    else:
        atomic_write_text(path, format_text_map(grid.occupancy))


def load_movingai(path: str | Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
    """Read a MovingAI ``.map``: rows top to bottom, x = column; ``.``, ``G``, ``S`` are free.

    MovingAI's row index grows downwards, so its (x, row) is our cell (x, height - 1 - row);
    use :func:`movingai_cell` to convert scenario coordinates.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("map file not found", source=str(path))
    lines = path.read_text().splitlines()
    try:
        height = int(lines[1].split()[1])
        width = int(lines[2].split()[1])
        start = lines.index("map") + 1
    except (IndexError, ValueError):
        raise InputError("not a MovingAI map (expected 'type', 'height', 'width', 'map' lines)",
                         source=str(path)) from None
    rows = lines[start:start + height]
    if len(rows) != height or any(len(r) < width for r in rows):
        raise InputError("MovingAI map rows do not match its height/width", source=str(path))
    occ = np.array([[c not in ".GS" for c in r[:width]] for r in rows], dtype=bool)
    return GridMap(occ[::-1], resolution, origin, name=path.stem)


def movingai_cell(grid: GridMap, x: int, row: int) -> Cell:
    """MovingAI (x, row-from-top) -> our cell (x, y-up)."""
    return (x, grid.height - 1 - row)


# ----------------------------------------------------------------------------- random maps

def random_map(width: int, height: int, obstacles: int, start: Cell, goal: Cell,
               rng: np.random.Generator, clearance: float = 0.0, resolution: float = 1.0,
               max_tries: int = 1000, name: str = "random") -> GridMap:
    """A map with exactly `obstacles` occupied cells, start and goal free, goal reachable.

    Obstacle cells are drawn uniformly without replacement from the cells other than start and
    goal; the map is drawn again until a 4-connected path exists on the grid inflated by
    `clearance` (the robot radius). Raises InputError when `max_tries` draws all fail.
    """
    n = width * height
    if not 0 <= obstacles <= n - 2:
        raise InputError(f"cannot place {obstacles} obstacles on a {width} x {height} map with start and goal free")
    blank = GridMap(np.zeros((height, width), bool), resolution)
    for cell, label in ((start, "start"), (goal, "goal")):
        if not blank.in_bounds(cell):
            raise InputError(f"{label} cell {cell} is outside the {width} x {height} map")
    keep_free = {start[1] * width + start[0], goal[1] * width + goal[0]}
    candidates = np.array([i for i in range(n) if i not in keep_free], dtype=np.intp)
    for _ in range(max_tries):
        occ = np.zeros(n, dtype=bool)
        occ[rng.choice(candidates, size=obstacles, replace=False)] = True
        grid = GridMap(occ.reshape(height, width), resolution, name=name)
        if reachable(grid, start, goal, clearance):
            return grid
    raise InputError(f"no reachable random map after {max_tries} draws "
                     f"({obstacles} obstacles on {width} x {height}, clearance {clearance} m)")


def reachable(grid: GridMap, start: Cell, goal: Cell, clearance: float = 0.0) -> bool:
    """Is `goal` 4-connected to `start` on the grid inflated by `clearance`?"""
    blocked = grid.inflated(clearance)
    if blocked[start[1], start[0]] or blocked[goal[1], goal[0]]:
        return False
    labels, _ = ndimage.label(~blocked)  # default structure = 4-connectivity
    return labels[start[1], start[0]] == labels[goal[1], goal[0]]
