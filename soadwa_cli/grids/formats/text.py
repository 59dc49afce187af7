"""The plain-text map format (``.txt``).

One text line per grid row; the top line is the highest y, so the map reads as it looks on
screen. ``#`` is an occupied cell and ``.`` a free one; every row has the same length; blank
lines and lines starting with ``;`` are ignored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError
from soadwa_cli.grids.grid import GridMap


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


def load_text(path: Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
    occ = parse_text_map(path.read_text(encoding="utf-8", errors="replace"), source=str(path))
    return GridMap(occ, resolution, origin, name=path.stem)


def save_text(grid: GridMap, path: Path) -> None:
    from soadwa_cli.fileio import atomic_write_text

    atomic_write_text(path, format_text_map(grid.occupancy))
