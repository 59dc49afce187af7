"""MovingAI benchmark maps (``.map``; N. Sturtevant, "Benchmarks for Grid-Based Pathfinding", 2012).

The header is ``type``, ``height H``, ``width W`` and ``map``, then H rows top to bottom with x
the column; ``.``, ``G`` and ``S`` are free, anything else is blocked. MovingAI's row index grows
downwards, so its (x, row) is our cell (x, H - 1 - row): use :func:`movingai_cell`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError
from soadwa_cli.grids.grid import Cell, GridMap


def load_movingai(path: str | Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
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
