"""Map file formats: one reader (and writer) per format, all returning :class:`GridMap`.

:func:`load_map` picks the reader by the file's suffix.
"""

from __future__ import annotations

from pathlib import Path

from soadwa_cli.errors import InputError
from soadwa_cli.grids.formats.movingai import load_movingai, movingai_cell
from soadwa_cli.grids.formats.npy import load_npy, save_npy
from soadwa_cli.grids.formats.text import format_text_map, load_text, parse_text_map, save_text
from soadwa_cli.grids.grid import GridMap

MAP_SUFFIXES = (".txt", ".npy", ".map")

__all__ = ["MAP_SUFFIXES", "load_map", "save_map", "parse_text_map", "format_text_map", "load_movingai",
           "movingai_cell"]


def load_map(path: str | Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
    """Load a ``.txt``, ``.npy`` or MovingAI ``.map`` file (any other suffix: the text format)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("map file not found", source=str(path))
    if path.suffix == ".npy":
        return load_npy(path, resolution, origin)
    if path.suffix == ".map":
        return load_movingai(path, resolution, origin)
    return load_text(path, resolution, origin)


def save_map(grid: GridMap, path: str | Path) -> None:
    """Save as ``.npy`` (``arr[y, x]`` as uint8) or the plain-text format (any other suffix)."""
    path = Path(path)
    if path.suffix == ".npy":
        save_npy(grid, path)
    else:
        save_text(grid, path)
