"""MovingAI benchmark maps (``.map``; N. Sturtevant, "Benchmarks for Grid-Based Pathfinding", 2012).

The header is four lines: ``type T``, ``height H``, ``width W`` (these two in either order) and
``map``; then H rows of exactly W terrain characters, top to bottom, with x the column. ``.``,
``G`` and ``S`` (swamp) are free; ``@``, ``O`` (out of bounds), ``T`` (trees) and ``W`` (water)
are blocked; any other character is refused. Lines after the H rows are ignored (the benchmark
files end with a citation block), unless the next one is another row of terrain, which means the
header's height is wrong. MovingAI's row index grows downwards, so its (x, row) is our cell
(x, H - 1 - row): use :func:`movingai_cell`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError, short
from soadwa_cli.grids.formats.common import check_map_size, decode_text, read_file_bytes
from soadwa_cli.grids.grid import Cell, GridMap

FREE = ".GS"
TERRAIN = FREE + "@OTW"
READ_BYTES_PER_CELL = 16


def _header_number(line: str, key: str, path: Path) -> int:
    parts = line.split()
    try:
        value = int(parts[1])
    except (IndexError, ValueError):
        raise InputError(f"MovingAI header line {short(line, 30)}: expected '{key} N' with a whole number N",
                         source=str(path)) from None
    if len(parts) != 2:
        raise InputError(f"MovingAI header line {short(line, 30)}: expected '{key} N'", source=str(path))
    return value


def parse_movingai(text: str, path: Path) -> np.ndarray:
    """``occupancy[y, x]`` of a MovingAI map's text (see the module docstring)."""
    lines = text.splitlines()
    expected = "expected the header lines 'type octile', 'height H', 'width W', 'map'"
    if len(lines) < 4:
        raise InputError(f"not a MovingAI map ({expected})", source=str(path))
    head = [line.split()[0] if line.split() else "" for line in lines[:4]]
    if head[0] != "type" or len(lines[0].split()) != 2:
        raise InputError(f"not a MovingAI map: line 1 is {short(lines[0], 30)}; {expected}", source=str(path))
    if sorted(head[1:3]) != ["height", "width"]:
        raise InputError(f"not a MovingAI map: lines 2 and 3 are {short(lines[1], 24)} and {short(lines[2], 24)}; "
                         f"{expected}", source=str(path))
    if lines[3].strip() != "map":
        raise InputError(f"not a MovingAI map: line 4 is {short(lines[3], 30)}; {expected}", source=str(path))
    sizes = {head[i]: _header_number(lines[i], head[i], path) for i in (1, 2)}
    height, width = sizes["height"], sizes["width"]
    check_map_size(width, height, path, READ_BYTES_PER_CELL)
    rows = [line.rstrip() for line in lines[4:4 + height]]
    if len(rows) < height:
        raise InputError(f"the map has {len(rows)} rows, but its header says height {height}", source=str(path))
    for i, row in enumerate(rows):
        if len(row) != width:
            raise InputError(f"row {i} (line {i + 5}) has {len(row)} cells, but the header says width {width}",
                             source=str(path))
        bad = set(row) - set(TERRAIN)
        if bad:
            char = next(c for c in row if c in bad)
            raise InputError(f"row {i} (line {i + 5}), column {row.index(char)}: unknown terrain character "
                             f"{short(char)} (known: {TERRAIN})", source=str(path))
    if len(lines) > 4 + height:
        extra = lines[4 + height].rstrip()
        if extra and not set(extra) - set(TERRAIN):
            raise InputError(f"the map has more rows than its header's height {height} (line {height + 5})",
                             source=str(path))
    cells = np.frombuffer("".join(rows).encode("ascii"), dtype=np.uint8).reshape(height, width)
    free = np.isin(cells, np.frombuffer(FREE.encode("ascii"), dtype=np.uint8))
    return ~free[::-1]


def load_movingai(path: str | Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)) -> GridMap:
    path = Path(path)
    data = read_file_bytes(path)
    if not data.strip():
        raise InputError("map file is empty", source=str(path))
    occ = parse_movingai(decode_text(data, path), path)
    return GridMap(occ, resolution, origin, name=path.stem)


def movingai_cell(grid: GridMap, x: int, row: int) -> Cell:
    """MovingAI (x, row-from-top) -> our cell (x, y-up)."""
    return (x, grid.height - 1 - row)


def format_movingai(occupancy: np.ndarray) -> str:
    """A MovingAI ``.map`` text of ``occupancy[y, x]`` (``@`` occupied, ``.`` free)."""
    occ = np.asarray(occupancy, dtype=bool)
    chars = np.where(occ[::-1], ord("@"), ord(".")).astype(np.uint8)
    rows = np.hstack([chars, np.full((chars.shape[0], 1), ord("\n"), np.uint8)]).tobytes().decode("ascii")
    return f"type octile\nheight {occ.shape[0]}\nwidth {occ.shape[1]}\nmap\n" + rows
