"""The plain-text map format (``.txt``).

One text line per grid row; the top line is the highest y, so the map reads as it looks on
screen. ``#`` is an occupied cell and ``.`` a free one; every row has the same length; blank
lines and lines starting with ``;`` are ignored. The file is UTF-8 (a byte-order mark is
allowed); trailing white space on a line is ignored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError
from soadwa_cli.grids.formats.common import check_map_size, check_read_memory, decode_text, read_file_bytes
from soadwa_cli.grids.grid import GridMap

# Reading needs the text, its rows and the grid: a few bytes per cell beyond the file itself.
READ_BYTES_PER_CELL = 16


def parse_text_map(text: str, source: str = "<text>") -> np.ndarray:
    """Parse the plain-text format into ``occupancy[y, x]`` (top text line = highest y)."""
    rows = [r.rstrip() for r in text.splitlines()]
    rows = [r for r in rows if r.strip() and not r.lstrip().startswith(";")]
    if not rows:
        raise InputError("map file has no rows", source=source)
    width = len(rows[0])
    check_map_size(width, len(rows), source, READ_BYTES_PER_CELL)
    for i, row in enumerate(rows, start=1):
        if len(row) != width:
            raise InputError(f"row {i} has {len(row)} cells, expected {width}", source=source)
        bad = set(row) - {"#", "."}
        if bad:
            char = next(c for c in row if c in bad)
            raise InputError(f"row {i} has unknown cell character {char!r} at column {row.index(char) + 1} "
                             "(use '#' or '.')", source=source)
    cells = np.frombuffer("".join(rows).encode("ascii"), dtype=np.uint8).reshape(len(rows), width)
    return (cells == ord("#"))[::-1]  # first text line is the top row (highest y)


def format_text_map(occupancy: np.ndarray) -> str:
    occ = np.asarray(occupancy, dtype=bool)
    chars = np.where(occ[::-1], ord("#"), ord(".")).astype(np.uint8)
    lines = np.hstack([chars, np.full((chars.shape[0], 1), ord("\n"), np.uint8)])
    return lines.tobytes().decode("ascii")


def load_text(path: Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
    path = Path(path)
    data = read_file_bytes(path)
    if not data.strip():
        raise InputError("map file is empty", source=str(path))
    # the file's size bounds its cell count: refuse before decoding what could not be held
    check_read_memory(len(data) * READ_BYTES_PER_CELL, path, f"a {len(data)}-byte text map")
    occ = parse_text_map(decode_text(data, path), source=str(path))
    return GridMap(occ, resolution, origin, name=path.stem)


def save_text(grid: GridMap, path: Path) -> None:
    from soadwa_cli.fileio import atomic_write_text

    atomic_write_text(path, format_text_map(grid.occupancy))
