"""NumPy maps (``.npy``): a 2-D array ``arr[y, x]``, nonzero = occupied.

The array may be bool, any integer type or any float type; NaN is refused (it is neither free
nor occupied). Structured, object, complex and string arrays, arrays that are not 2-D or have
no cells, and arrays too large for the memory limit are refused from the file's header, before
the data is read.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError
from soadwa_cli.grids.formats.common import check_map_size
from soadwa_cli.grids.grid import GridMap


def read_npy_header(path: Path) -> tuple[tuple[int, ...], bool, np.dtype]:
    """(shape, fortran_order, dtype) from the header of a ``.npy`` file, else InputError."""
    from numpy.lib import format as npformat

    try:
        with open(path, "rb") as fh:
            version = npformat.read_magic(fh)
            if version == (1, 0):
                return npformat.read_array_header_1_0(fh)
            return npformat.read_array_header_2_0(fh)
    except FileNotFoundError:
        raise InputError("map file not found", source=str(path)) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a map file", source=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read the map file ({exc.strerror or exc})", source=str(path)) from None
    except (ValueError, TypeError, SyntaxError, UnicodeDecodeError, EOFError) as exc:
        reason = " ".join(str(exc).split())[:80] or type(exc).__name__
        raise InputError(f"not a .npy array file ({reason})", source=str(path)) from None


def load_npy(path: Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
    path = Path(path)
    shape, _, dtype = read_npy_header(path)
    if dtype.names is not None or dtype.subdtype is not None:
        raise InputError(f"a structured array (dtype {str(dtype)[:60]}) is not a map; expected a plain 2-D array "
                         "of bool, integers or floats", source=str(path))
    if dtype.kind not in "biuf":
        raise InputError(f"an array of dtype {str(dtype)[:40]} is not a map; expected bool, integers or floats",
                         source=str(path))
    if len(shape) != 2:
        raise InputError(f"expected a 2-D array arr[y, x], got shape {shape}", source=str(path))
    height, width = shape
    check_map_size(width, height, path, dtype.itemsize + 2)
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        reason = " ".join(str(exc).split())[:80] or type(exc).__name__
        raise InputError(f"not a readable .npy array ({reason})", source=str(path)) from None
    if not isinstance(arr, np.ndarray) or arr.shape != tuple(shape):
        raise InputError("not a readable .npy array", source=str(path))
    if arr.dtype.kind == "f":
        nan = np.isnan(arr)
        if nan.any():
            y, x = (int(v) for v in np.argwhere(nan)[0])
            raise InputError(f"{int(nan.sum())} NaN value(s), the first at cell ({x}, {y}); a cell must be zero "
                             "(free) or nonzero (occupied)", source=str(path))
    return GridMap(arr != 0, resolution, origin, name=path.stem)


def save_npy(grid: GridMap, path: Path) -> None:
    from soadwa_cli.fileio import atomic_write_bytes

    buf = io.BytesIO()
    np.save(buf, grid.occupancy.astype(np.uint8))
    atomic_write_bytes(path, buf.getvalue())
