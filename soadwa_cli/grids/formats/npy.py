"""NumPy maps (``.npy``): a 2-D array ``arr[y, x]``, nonzero = occupied."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError
from soadwa_cli.grids.grid import GridMap


def load_npy(path: Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InputError(f"not a readable .npy array ({exc})", source=str(path)) from None
    if arr.ndim != 2 or arr.size == 0:
        raise InputError(f"expected a 2-D array, got shape {arr.shape}", source=str(path))
    return GridMap(arr != 0, resolution, origin, name=path.stem)


def save_npy(grid: GridMap, path: Path) -> None:
    from soadwa_cli.fileio import atomic_write_bytes

    buf = io.BytesIO()
    np.save(buf, grid.occupancy.astype(np.uint8))
    atomic_write_bytes(path, buf.getvalue())
