"""Static clearance as a look-up table: a Euclidean distance transform on a refined grid.

Every map cell is split into `subdivision` x `subdivision` sub-cells; the map border is a wall.
``scipy.ndimage.distance_transform_edt`` gives, for each free sub-cell centre, the distance to the
nearest occupied sub-cell centre; subtracting half a sub-cell turns that into the distance to the
occupied squares, accurate to about half a sub-cell (2.5 cm with the default 1 m / 20). A query is
one array index per point, so all DWA rollout states are looked up at once.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from soadwa_cli.grids.grid import GridMap


class DistanceField:
    def __init__(self, grid: GridMap, occupancy: np.ndarray, subdivision: int = 20, cap: float = 5.0):
        self.grid = grid
        self.sub = subdivision
        self.h = grid.resolution / subdivision
        fine = np.kron(np.asarray(occupancy, dtype=np.uint8), np.ones((subdivision, subdivision), np.uint8))
        fine = np.pad(fine, 1, constant_values=1)  # the border is a wall
        dist = ndimage.distance_transform_edt(fine == 0, sampling=self.h) - self.h / 2
        self.cap = cap
        self.table = np.clip(dist, 0.0, cap).astype(np.float32)
        xmin, _, ymin, _ = grid.bounds
        self.x0 = xmin - self.h  # world x of the padded table's left edge
        self.y0 = ymin - self.h
        self.shape = self.table.shape
        self.flat = self.table.ravel()
        self.inv_h = 1.0 / self.h

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Clearance (m) at world points; 0 outside the map."""
        ix = ((x - np.float32(self.x0)) * np.float32(self.inv_h)).astype(np.intp)
        iy = ((y - np.float32(self.y0)) * np.float32(self.inv_h)).astype(np.intp)
        np.minimum(np.maximum(ix, 0, out=ix), self.shape[1] - 1, out=ix)  # cheaper than np.clip
        np.minimum(np.maximum(iy, 0, out=iy), self.shape[0] - 1, out=iy)
        iy *= self.shape[1]
        iy += ix
        return self.flat.take(iy)

    def copy(self) -> "DistanceField":
        """An independent copy (its own table), for a field that will be lowered by add_cells."""
        twin = object.__new__(DistanceField)
        twin.__dict__.update(self.__dict__)
        twin.table = self.table.copy()
        twin.flat = twin.table.ravel()
        return twin

    def add_cells(self, cells: np.ndarray) -> None:
        """Lower the table around newly occupied map cells (x, y) instead of rebuilding it.

        Around each new cell, every table point within the cap gets min(old, exact distance from
        its centre to the cell's square): the same quantity the transform approximates.
        """
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        if not len(cells):
            return
        half = self.grid.resolution / 2
        ox, oy = self.grid.origin
        reach = int(np.ceil((self.cap + half) / self.h)) + 1
        for cx, cy in cells:
            wx, wy = ox + cx * self.grid.resolution, oy + cy * self.grid.resolution
            ix0 = int((wx - self.x0) / self.h)
            iy0 = int((wy - self.y0) / self.h)
            xs = slice(max(ix0 - reach, 0), min(ix0 + reach + 1, self.shape[1]))
            ys = slice(max(iy0 - reach, 0), min(iy0 + reach + 1, self.shape[0]))
            px = self.x0 + (np.arange(xs.start, xs.stop) + 0.5) * self.h
            py = self.y0 + (np.arange(ys.start, ys.stop) + 0.5) * self.h
            dx = np.maximum(np.abs(px - wx) - half, 0.0)
            dy = np.maximum(np.abs(py - wy) - half, 0.0)
            local = np.hypot(dy[:, None], dx[None, :]).astype(self.table.dtype)
            np.minimum(self.table[ys, xs], local, out=self.table[ys, xs])

    def at(self, x: float, y: float) -> float:
        """Clearance at one point, without array overhead."""
        ix = min(max(int((x - self.x0) * self.inv_h), 0), self.shape[1] - 1)
        iy = min(max(int((y - self.y0) * self.inv_h), 0), self.shape[0] - 1)
        return float(self.table[iy, ix])
