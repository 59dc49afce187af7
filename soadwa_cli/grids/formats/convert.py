"""``soadwa maps convert`` and ``soadwa maps info``: any readable map out in another format, and
what a map file holds.

:func:`convert_map` reads any map :func:`~soadwa_cli.grids.formats.load_map` reads and writes it
by the output's suffix: a ROS map (``.yaml`` + a ``.pgm`` of the same stem beside it), the text
format (``.txt``), ``.npy`` or MovingAI ``.map``. Each file is written to a temporary name and
renamed; an existing file is never replaced without ``force``. Formats without a resolution or an
origin (text, npy, MovingAI) drop them, and formats without unknown cells write them as the
grid plans them (``unknown_as``); the returned notes say so.
"""

from __future__ import annotations

from pathlib import Path

from soadwa_cli.errors import InputError
from soadwa_cli.grids.formats import (ARGUMENT_NAMES, WRITE_SUFFIXES, assumed_resolution_note, load_map, map_format,
                                     save_map, written_files)
from soadwa_cli.grids.grid import GridMap


def map_info(path: str | Path, resolution: float | None = None, unknown_as: str = "occupied",
             threshold: float | None = None) -> dict:
    """Size, resolution, origin, bounds and the shares of occupied, free and unknown cells, and
    ``notes`` (an image read at the assumed 1 m per cell)."""
    path = Path(path)
    grid = load_map(path, resolution=resolution, unknown_as=unknown_as, threshold=threshold, names=ARGUMENT_NAMES)
    note = assumed_resolution_note(path, resolution, ARGUMENT_NAMES)
    return {**grid_info(grid, path), "notes": [note] if note else []}


def grid_info(grid: GridMap, path: Path | None = None) -> dict:
    cells = grid.width * grid.height
    unknown = 0 if grid.unmapped is None else int(grid.unmapped.sum())
    occupied = int((grid.occupancy & ~grid.unmapped).sum()) if grid.unmapped is not None else grid.obstacle_count
    half = grid.resolution / 2
    xmin, xmax, ymin, ymax = grid.bounds
    return {"file": None if path is None else str(path), "format": None if path is None else map_format(path),
            "width": grid.width, "height": grid.height, "cells": cells, "resolution_m": grid.resolution,
            "origin": [grid.origin[0], grid.origin[1]],
            "ros_origin": [grid.origin[0] - half, grid.origin[1] - half, 0.0],
            "bounds_m": {"xmin": xmin, "xmax": xmax, "ymin": ymin, "ymax": ymax},
            "occupied_cells": occupied, "unknown_cells": unknown, "free_cells": cells - occupied - unknown,
            "occupied_pct": 100.0 * occupied / cells, "unknown_pct": 100.0 * unknown / cells,
            "free_pct": 100.0 * (cells - occupied - unknown) / cells,
            "planned_blocked_pct": 100.0 * grid.obstacle_count / cells}


def convert_map(src: str | Path, dst: str | Path, force: bool = False, resolution: float | None = None,
                unknown_as: str = "occupied", threshold: float | None = None) -> tuple[list[Path], list[str]]:
    """Read `src` and write it as `dst` (its format by suffix); returns (files written, notes)."""
    src, dst = Path(src), Path(dst)
    suffix = dst.suffix.lower()
    if suffix not in WRITE_SUFFIXES:
        raise InputError(f"cannot write this format (write {', '.join(WRITE_SUFFIXES)}: a ROS map is a .yaml "
                         "with a .pgm image beside it)", source=str(dst))
    targets = written_files(dst)
    for target in targets:
        if target.is_dir():
            raise InputError("is a folder", source=str(target))
        if (target.exists() or target.is_symlink()) and not force:
            raise InputError("already exists; use --force to replace it", source=str(target))
    if not dst.parent.is_dir():
        raise InputError(f"the folder {dst.parent} does not exist", source=str(dst))
    grid = load_map(src, resolution=resolution, unknown_as=unknown_as, threshold=threshold, names=ARGUMENT_NAMES)
    note = assumed_resolution_note(src, resolution, ARGUMENT_NAMES)
    notes = [note] if note else []
    if suffix not in (".yaml", ".yml"):
        kept = "no resolution or origin"
        if grid.resolution != 1.0 or grid.origin != (0.0, 0.0):
            notes.append(f"note: {suffix} keeps {kept}; this map has {grid.resolution:g} m cells with cell (0, 0) "
                         f"at ({grid.origin[0]:g}, {grid.origin[1]:g}): give the resolution again when you use it")
        if grid.unmapped is not None:
            notes.append(f"note: {suffix} has no unknown cells; the {int(grid.unmapped.sum())} unknown cells are "
                         f"written as {unknown_as}")
    try:
        written = save_map(grid, dst)
    except OSError as exc:
        raise InputError(f"cannot write ({exc.strerror or exc})", source=str(getattr(exc, "filename", None) or dst)) \
            from None
    return written, notes
