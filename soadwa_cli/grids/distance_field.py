"""Static clearance as a look-up table: a Euclidean distance transform on a refined grid.

Every map cell is split into ``sub`` x ``sub`` sub-cells of side ``h``; the map border is a wall.
``scipy.ndimage.distance_transform_edt`` gives, for each free sub-cell centre, the distance to the
nearest occupied sub-cell centre; subtracting half a sub-cell turns that into the distance to the
occupied squares, accurate to about half a sub-cell (2.5 cm at h = 5 cm). A query is one array
index per point, so all DWA rollout states are looked up at once.

Resolution (metric): ``sub = clamp(floor(resolution / min_step), 1, subdivision)``, i.e. the field
is `subdivision` times finer than the map but never finer than `min_step` (5 cm) and never
coarser than the map: 1 m cells with subdivision 20 give h = 5 cm as always; 0.05 m cells give
h = 5 cm (sub 1) instead of 2.5 mm; 0.12 m cells give sub 2, h = 6 cm. (The sub-cells must tile
the cells exactly, hence the whole number.)

Storage: a field of at most :data:`DENSE_MAX_SUBCELLS` sub-cells (a 50 x 50 m map at 5 cm, every
bundled map) is one table built at once. A larger one is cut into square tiles of
:data:`TILE` sub-cells (plus an overlap of :data:`TILE_OVERLAP`, so that the states of one DWA step
nearly always fall into one tile), each built on first use from the occupancy around it (the
tile plus a halo of ``cap`` + one sub-cell: every obstacle that can matter within the cap) and
shared by all copies of the field. A tile is exactly the same table as the dense build would
hold there: the transform of a window that contains every obstacle within ``cap`` of the tile
agrees with the whole-map transform wherever the distance is below the cap, and both are clipped
to the cap elsewhere. Memory is in proportion to the tiles touched, never to the whole map at the
field's resolution.
"""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.grids.grid import GridMap

FIELD_MIN_STEP_M = 0.05  # the finest field spacing
DENSE_MAX_SUBCELLS = 1 << 20  # fields up to this many sub-cells (with the wall) are one table
TILE = 256  # tile stride in sub-cells (a power of two)
TILE_OVERLAP = 64  # each tile also holds the next 64 sub-cells right and up


def field_subdivision(resolution: float, subdivision: int, min_step: float = FIELD_MIN_STEP_M) -> int:
    """Sub-cells per map cell: `subdivision`, but no sub-cell finer than `min_step`, at least 1."""
    return max(1, min(int(subdivision), int(math.floor(resolution / min_step + 1e-9))))


class DistanceField:
    def __init__(self, grid: GridMap, occupancy: np.ndarray, subdivision: int = 20, cap: float = 5.0,
                 min_step: float = FIELD_MIN_STEP_M, tile: int | None = None):
        """`tile` forces tiling with that stride (a power of two; for tests); by default small
        fields are dense and larger ones use :data:`TILE`."""
        self.grid = grid
        self.sub = field_subdivision(grid.resolution, subdivision, min_step)
        self.h = grid.resolution / self.sub
        self.cap = cap
        occ = np.asarray(occupancy, dtype=bool)
        xmin, _, ymin, _ = grid.bounds
        self.x0 = xmin - self.h  # world x of the padded table's left edge
        self.y0 = ymin - self.h
        self.inv_h = 1.0 / self.h
        self.shape = (occ.shape[0] * self.sub + 2, occ.shape[1] * self.sub + 2)
        if tile is None and self.shape[0] * self.shape[1] <= DENSE_MAX_SUBCELLS:
            self._tiles = None
            self.table = _transform(_refined(occ, self.sub, 0, self.shape[0], 0, self.shape[1]), self.h, cap)
            self.flat = self.table.ravel()
            return
        stride = TILE if tile is None else int(tile)
        if stride < 1 or stride & (stride - 1):
            raise ValueError("tile must be a power of two")
        self._tiles = _TileStore(occ, self.sub, self.h, cap, self.shape, stride,
                                 TILE_OVERLAP if tile is None else max(1, stride // 4))
        self._own: dict[tuple[int, int], np.ndarray] = {}  # tiles lowered by add_cells (copy on write)
        self._clean: set[tuple[int, int]] = set()  # shared tiles known to need no lowering
        self._added = np.empty((0, 2))  # cells added by add_cells, world centres

    # ------------------------------------------------------------------ queries

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Clearance (m) at world points; 0 outside the map."""
        ix = ((x - np.float32(self.x0)) * np.float32(self.inv_h)).astype(np.intp)
        iy = ((y - np.float32(self.y0)) * np.float32(self.inv_h)).astype(np.intp)
        np.minimum(np.maximum(ix, 0, out=ix), self.shape[1] - 1, out=ix)  # cheaper than np.clip
        np.minimum(np.maximum(iy, 0, out=iy), self.shape[0] - 1, out=iy)
        if self._tiles is None:
            iy *= self.shape[1]
            iy += ix
            return self.flat.take(iy)
        store = self._tiles
        if ix.size == 0:
            return np.empty(ix.shape, np.float32)
        lo_x, hi_x, lo_y, hi_y = int(ix.min()), int(ix.max()), int(iy.min()), int(iy.max())
        tx, ty = lo_x >> store.shift, lo_y >> store.shift
        c0, r0 = tx << store.shift, ty << store.shift
        if hi_x - c0 < store.side and hi_y - r0 < store.side:  # all in one tile: the usual case
            iy *= store.side
            iy += ix
            iy -= r0 * store.side + c0
            return self._tile(ty, tx).ravel().take(iy)
        out = np.empty(ix.shape, np.float32)
        tys, txs = iy >> store.shift, ix >> store.shift
        for ty in range(lo_y >> store.shift, (hi_y >> store.shift) + 1):
            for tx in range(lo_x >> store.shift, (hi_x >> store.shift) + 1):
                sel = (tys == ty) & (txs == tx)
                if sel.any():
                    local = (iy[sel] - (ty << store.shift)) * store.side + (ix[sel] - (tx << store.shift))
                    out[sel] = self._tile(ty, tx).ravel().take(local)
        return out

    def at(self, x: float, y: float) -> float:
        """Clearance at one point, without array overhead."""
        ix = min(max(int((x - self.x0) * self.inv_h), 0), self.shape[1] - 1)
        iy = min(max(int((y - self.y0) * self.inv_h), 0), self.shape[0] - 1)
        if self._tiles is None:
            return float(self.table[iy, ix])
        s = self._tiles.shift
        ty, tx = iy >> s, ix >> s
        return float(self._tile(ty, tx)[iy - (ty << s), ix - (tx << s)])

    def block(self, x_lo: float, x_hi: float, y_lo: float, y_hi: float) -> tuple[np.ndarray, int, int] | None:
        """The table part holding every point of the world box: (array, row0, col0), where
        array[r - row0, c - col0] is table[r, c] (the whole table of a dense field, one tile of a
        tiled one), or None when the box spans more than one tile. Indices as in :meth:`at`, one
        table point wider on each side for the float32 rounding of :meth:`__call__`."""
        if self._tiles is None:
            return self.table, 0, 0
        c_lo = min(max(int((x_lo - self.x0) * self.inv_h) - 1, 0), self.shape[1] - 1)
        c_hi = min(max(int((x_hi - self.x0) * self.inv_h) + 1, 0), self.shape[1] - 1)
        r_lo = min(max(int((y_lo - self.y0) * self.inv_h) - 1, 0), self.shape[0] - 1)
        r_hi = min(max(int((y_hi - self.y0) * self.inv_h) + 1, 0), self.shape[0] - 1)
        store = self._tiles
        tx, ty = c_lo >> store.shift, r_lo >> store.shift
        c0, r0 = tx << store.shift, ty << store.shift
        if c_hi - c0 < store.side and r_hi - r0 < store.side:
            return self._tile(ty, tx), r0, c0
        return None

    @property
    def tiled(self) -> bool:
        """Is the table held in tiles (a large field), not as one array (:attr:`table`)?"""
        return self._tiles is not None

    @property
    def tiles_built(self) -> int:
        """How many tiles exist (shared ones and this field's lowered ones); 1 for a dense field."""
        if self._tiles is None:
            return 1
        return len(set(self._tiles.tiles) | set(self._own))

    def dense(self) -> np.ndarray:
        """The whole table (builds every tile of a tiled field: for tests and small maps)."""
        if self._tiles is None:
            return self.table
        store = self._tiles
        out = np.empty(self.shape, np.float32)
        for ty in range(store.n_tiles[0]):
            for tx in range(store.n_tiles[1]):
                r0, c0 = ty * store.stride, tx * store.stride
                r1, c1 = min(r0 + store.stride, self.shape[0]), min(c0 + store.stride, self.shape[1])
                out[r0:r1, c0:c1] = self._tile(ty, tx)[:r1 - r0, :c1 - c0]
        return out

    # ------------------------------------------------------------------ updates

    def copy(self) -> "DistanceField":
        """An independent copy, for a field that will be lowered by add_cells (shares the
        unlowered tiles of a tiled field, which are never written)."""
        twin = object.__new__(DistanceField)
        twin.__dict__.update(self.__dict__)
        if self._tiles is None:
            twin.table = self.table.copy()
            twin.flat = twin.table.ravel()
        else:
            twin._own = {key: t.copy() for key, t in self._own.items()}
            twin._clean = set(self._clean)
            twin._added = self._added.copy()
        return twin

    def add_cells(self, cells: np.ndarray) -> None:
        """Lower the table around newly occupied map cells (x, y) instead of rebuilding it.

        Around each new cell, every table point within the cap gets min(old, exact distance from
        its centre to the cell's square): the same quantity the transform approximates. A tile
        built later gets the same lowering when it is built.
        """
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        if not len(cells):
            return
        centres = cells * self.grid.resolution + np.asarray(self.grid.origin)
        if self._tiles is None:
            _lower_many(self.table, 0, 0, self, centres)
            return
        store = self._tiles
        self._added = np.vstack([self._added, centres])
        keys = set()
        for (r0, r1), (c0, c1) in self._windows(centres):
            keys.update(store.tiles_over(r0, r1, c0, c1))
        for ty, tx in sorted(keys):
            key = (ty, tx)
            self._clean.discard(key)
            if key in self._own:
                _lower_many(self._own[key], ty * store.stride, tx * store.stride, self, centres)
            elif key in store.tiles:
                self._tile(ty, tx)  # a lowered copy, by every added cell (these included)
            # a tile not built yet gets the same when it is built (see _tile)

    # ------------------------------------------------------------------ internals

    @property
    def _reach(self) -> int:
        """Half-width (table points) of the window a new cell can lower: beyond it the distance
        to the cell's square exceeds the cap."""
        return int(np.ceil((self.cap + self.grid.resolution / 2) / self.h)) + 1

    def _window(self, wx: float, wy: float) -> tuple[tuple[int, int], tuple[int, int]]:
        """Row and column ranges of the table that a new cell centred at (wx, wy) can lower."""
        reach = self._reach
        ix0 = int((wx - self.x0) / self.h)
        iy0 = int((wy - self.y0) / self.h)
        return ((max(iy0 - reach, 0), min(iy0 + reach + 1, self.shape[0])),
                (max(ix0 - reach, 0), min(ix0 + reach + 1, self.shape[1])))

    def _windows(self, centres: np.ndarray) -> list:
        return [self._window(wx, wy) for wx, wy in centres]

    def _touching(self, centres: np.ndarray, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """The centres whose window meets rows r0:r1 and columns c0:c1 (as _window, vectorised)."""
        reach = self._reach
        ix0 = ((centres[:, 0] - self.x0) / self.h).astype(np.intp)  # truncation, as int()
        iy0 = ((centres[:, 1] - self.y0) / self.h).astype(np.intp)
        meets = ((np.maximum(iy0 - reach, 0) < r1) & (np.minimum(iy0 + reach + 1, self.shape[0]) > r0)
                 & (np.maximum(ix0 - reach, 0) < c1) & (np.minimum(ix0 + reach + 1, self.shape[1]) > c0))
        return centres[meets]

    def _tile(self, ty: int, tx: int) -> np.ndarray:
        key = (ty, tx)
        own = self._own.get(key)
        if own is not None:
            return own
        shared = self._tiles.get(ty, tx)
        if key in self._clean:
            return shared
        store = self._tiles
        r0, c0 = ty * store.stride, tx * store.stride
        near = self._touching(self._added, r0, r0 + store.side, c0, c0 + store.side) if len(self._added) else ()
        if not len(near):
            self._clean.add(key)
            return shared
        lowered = shared.copy()
        _lower_many(lowered, r0, c0, self, near)
        self._own[key] = lowered
        return lowered


def _lower(table: np.ndarray, r0: int, c0: int, field: DistanceField, wx: float, wy: float) -> None:
    """min(table, exact distance to the square of the cell centred at (wx, wy)) over the part of
    the cell's window that `table` (whose element [0, 0] is table row r0, column c0) holds.
    The reference of :func:`_lower_many`."""
    (a0, a1), (b0, b1) = field._window(wx, wy)
    a0, a1 = max(a0, r0), min(a1, r0 + table.shape[0], field.shape[0])
    b0, b1 = max(b0, c0), min(b1, c0 + table.shape[1], field.shape[1])
    if a0 >= a1 or b0 >= b1:
        return
    half = field.grid.resolution / 2
    px = field.x0 + (np.arange(b0, b1) + 0.5) * field.h
    py = field.y0 + (np.arange(a0, a1) + 0.5) * field.h
    dx = np.maximum(np.abs(px - wx) - half, 0.0)
    dy = np.maximum(np.abs(py - wy) - half, 0.0)
    local = np.hypot(dy[:, None], dx[None, :]).astype(table.dtype)
    part = table[a0 - r0:a1 - r0, b0 - c0:b1 - c0]
    np.minimum(part, local, out=part)


def _lower_many(table: np.ndarray, r0: int, c0: int, field: DistanceField, centres: np.ndarray) -> None:
    """:func:`_lower` for every centre, the same values, a run of cells of one map row at a time.

    Within a row all cells share the vertical offset dy, and the distance ``hypot(dy, dx)`` grows
    with dx = max(|px - wx| - half, 0), which grows with |px - wx|: so the minimum over the run is
    ``hypot(dy, max(min |px - wx| - half, 0))``, the nearest centre found by a sorted search. A
    run is split where two cells' windows do not touch, so that the union of the windows is what
    gets written (elsewhere in the union every cell is beyond the cap, and lowers nothing).
    The loop over the runs runs in :mod:`soadwa_cli.grids.distance_field_kernel` (the same floats)
    unless ``SOADWA_REFERENCE=1``.
    """
    if not len(centres):
        return
    half = field.grid.resolution / 2
    reach = field._reach
    width_limit = 2 * reach + 1
    order = np.lexsort((centres[:, 0], centres[:, 1]))
    cs = centres[order]
    ix0 = ((cs[:, 0] - field.x0) / field.h).astype(np.intp)
    breaks = np.nonzero((np.diff(cs[:, 1]) != 0) | (np.diff(ix0) > width_limit))[0] + 1
    from soadwa_cli.accel import numba_available

    if numba_available() and table.dtype == np.float32:  # the loop below in a kernel: the same floats
        from soadwa_cli.grids.distance_field_kernel import lower_runs

        starts = np.concatenate([[0], breaks, [len(cs)]]).astype(np.int64)
        lower_runs(table, int(r0), int(c0), int(field.shape[0]), int(field.shape[1]), float(field.x0),
                   float(field.y0), float(field.h), float(half), int(reach), np.ascontiguousarray(cs[:, 0]),
                   np.ascontiguousarray(cs[:, 1]), starts)
        return
    for run in np.split(np.arange(len(cs)), breaks):
        wxs, wy = cs[run, 0], cs[run[0], 1]
        (a0, a1), (b0, _) = field._window(wxs[0], wy)
        _, (_, b1) = field._window(wxs[-1], wy)
        a0, a1 = max(a0, r0), min(a1, r0 + table.shape[0], field.shape[0])
        b0, b1 = max(b0, c0), min(b1, c0 + table.shape[1], field.shape[1])
        if a0 >= a1 or b0 >= b1:
            continue
        px = field.x0 + (np.arange(b0, b1) + 0.5) * field.h
        py = field.y0 + (np.arange(a0, a1) + 0.5) * field.h
        if len(wxs) == 1:
            near = np.abs(px - wxs[0])
        else:
            k = np.clip(np.searchsorted(wxs, px), 1, len(wxs) - 1)
            near = np.minimum(np.abs(px - wxs[k - 1]), np.abs(px - wxs[k]))
        dx = np.maximum(near - half, 0.0)
        dy = np.maximum(np.abs(py - wy) - half, 0.0)
        local = np.hypot(dy[:, None], dx[None, :]).astype(table.dtype)
        part = table[a0 - r0:a1 - r0, b0 - c0:b1 - c0]
        np.minimum(part, local, out=part)


def _refined(occ: np.ndarray, sub: int, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
    """Rows r0:r1, columns c0:c1 of the occupancy refined `sub` times and padded by a wall."""
    rows = np.arange(r0, r1)
    cols = np.arange(c0, c1)
    height, width = occ.shape
    wall_r = (rows == 0) | (rows == height * sub + 1)
    wall_c = (cols == 0) | (cols == width * sub + 1)
    cell_r = np.clip((rows - 1) // sub, 0, height - 1)
    cell_c = np.clip((cols - 1) // sub, 0, width - 1)
    fine = occ[cell_r[:, None], cell_c[None, :]]
    fine |= wall_r[:, None]
    fine |= wall_c[None, :]
    return fine


def _transform(fine: np.ndarray, h: float, cap: float) -> np.ndarray:
    """Clearance (float32, clipped to [0, cap]) of every sub-cell centre of `fine` (True = occupied)."""
    if not fine.any():
        return np.full(fine.shape, cap, np.float32)
    from scipy import ndimage  # here: importing it costs a light command's start about 0.3 s

    dist = ndimage.distance_transform_edt(~fine, sampling=h) - h / 2
    return np.clip(dist, 0.0, cap).astype(np.float32)


class _TileStore:
    """The unlowered tiles of a tiled field, built on first use and shared by its copies."""

    def __init__(self, occ: np.ndarray, sub: int, h: float, cap: float, shape, stride: int, overlap: int):
        self.occ = occ.copy()
        self.sub, self.h, self.cap, self.shape = sub, h, cap, shape
        self.stride = stride
        self.shift = stride.bit_length() - 1
        self.side = stride + overlap  # a tile holds rows r0 .. r0 + side - 1 (and the same columns)
        self.halo = int(math.ceil((cap + h / 2) / h)) + 1  # every obstacle within the cap, and more
        self.n_tiles = (-(-shape[0] // stride), -(-shape[1] // stride))
        self.tiles: dict[tuple[int, int], np.ndarray] = {}

    def get(self, ty: int, tx: int) -> np.ndarray:
        tile = self.tiles.get((ty, tx))
        if tile is None:
            tile = self.tiles[(ty, tx)] = self._build(ty, tx)
        return tile

    def tiles_over(self, r0: int, r1: int, c0: int, c1: int):
        """(ty, tx) of every tile holding some of rows r0:r1 and columns c0:c1."""
        for ty in range(max(0, (r0 - self.side) // self.stride + 1), min(self.n_tiles[0], (r1 - 1) // self.stride + 1)):
            for tx in range(max(0, (c0 - self.side) // self.stride + 1), min(self.n_tiles[1], (c1 - 1) // self.stride + 1)):
                yield ty, tx

    def _build(self, ty: int, tx: int) -> np.ndarray:
        r0, c0 = ty * self.stride, tx * self.stride
        r1, c1 = min(r0 + self.side, self.shape[0]), min(c0 + self.side, self.shape[1])
        wr0, wc0 = max(r0 - self.halo, 0), max(c0 - self.halo, 0)
        wr1, wc1 = min(r1 + self.halo, self.shape[0]), min(c1 + self.halo, self.shape[1])
        window = _transform(_refined(self.occ, self.sub, wr0, wr1, wc0, wc1), self.h, self.cap)
        tile = np.full((self.side, self.side), self.cap, np.float32)  # beyond the table: never read
        tile[:r1 - r0, :c1 - c0] = window[r0 - wr0:r1 - wr0, c0 - wc0:c1 - wc0]
        return tile
