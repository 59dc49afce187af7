"""The bundled BARN worlds: ``barn_0`` .. ``barn_299``, read from one archive.

The 300 worlds of the BARN benchmark (:mod:`soadwa_cli.benchmarks.barn`; their layout:
:mod:`soadwa_cli.grids.barn_layout`) are bundled as
``maps/barn/barn_worlds.npz`` (written by ``tools/barn_worlds.py``; MIT notice and source
commit beside it). A bundled map name ``barn_N`` (also ``barn/barn_N``) resolves to the virtual
path ``maps/barn/barn_N.barn``: no such file exists, :func:`load_barn` builds the grid from the
archive. Each grid is the world laid out as in Gazebo (start area with its walls, the field,
open space past it up to beyond the goal, free margins each side) at 0.15 m per cell, with its
origin at the centre of cell (0, 0) such that map-frame metres are Gazebo metres.
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

import numpy as np

from soadwa_cli.bundled import bundled_dir
from soadwa_cli.errors import InputError
from soadwa_cli.grids import barn_layout as barn
from soadwa_cli.grids.grid import GridMap

BARN_SUFFIX = ".barn"
ARCHIVE = "barn_worlds.npz"
NAME = re.compile(r"^(?:barn/)?barn_(\d+)(?:\.barn)?$")


def barn_folder() -> Path:
    return bundled_dir("maps") / "barn"


def bundled_barn_path(name: str | Path) -> Path | None:
    """The virtual path of bundled BARN world `name` (``barn_N``, ``barn/barn_N``, ``barn_N.barn``),
    None for any other name; InputError for a BARN name with N outside 0..299."""
    m = NAME.match(str(name).replace("\\", "/"))
    if m is None:
        return None
    n = int(m.group(1))
    if not 0 <= n < barn.N_WORLDS or m.group(1) != str(n):
        raise InputError(f"map '{name}': the BARN worlds are barn_0 .. barn_{barn.N_WORLDS - 1}")
    return barn_folder() / f"barn_{n}{BARN_SUFFIX}"


def is_barn_path(path: str | Path) -> bool:
    """Is `path` the virtual path of a bundled BARN world (its archive present)?"""
    path = Path(path)
    if path.suffix != BARN_SUFFIX or NAME.match(path.name) is None:
        return False
    try:
        return path.parent.resolve() == barn_folder().resolve() and (path.parent / ARCHIVE).is_file()
    except (FileNotFoundError, OSError):
        return False


def barn_world_index(path: str | Path) -> int:
    m = NAME.match(Path(path).name)
    if m is None:
        raise InputError("not a BARN world (barn_N)", source=str(path))
    return int(m.group(1))


@lru_cache(maxsize=2)
def _archive(folder: str) -> dict:
    path = Path(folder) / ARCHIVE
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the BARN archive ({exc})", source=str(path)) from None
    shape = tuple(int(v) for v in data["field_shape"])
    fields = np.unpackbits(data["fields"], axis=1, count=shape[1] * shape[2]).astype(bool).reshape(shape)
    fields.setflags(write=False)
    data["fields"] = fields
    return data


def archive(folder: str | Path | None = None) -> dict:
    """The archive's arrays: ``fields`` (300, 30, 30) bool [row, col], ``path_offsets``,
    ``path_cells``, ``path_length_m``, ``cylinders``, ``filled``, ``source_commit``."""
    return _archive(str(barn_folder() if folder is None else folder))


def barn_field(n: int) -> np.ndarray:
    """World n's restored 30 x 30 field, bool [row, col] (row 0 nearest the start)."""
    return archive()["fields"][n]


def barn_path_cells(n: int) -> np.ndarray:
    """World n's A* path (path_N.npy) as field cells (col, row), shape (K, 2)."""
    a = archive()
    return a["path_cells"][a["path_offsets"][n]:a["path_offsets"][n + 1]].astype(int)


def barn_path_length(n: int) -> float:
    """L of world n in metres, as run.py computes it."""
    return float(archive()["path_length_m"][n])


def barn_grid(n: int) -> GridMap:
    """World n laid out as in Gazebo (see :mod:`soadwa_cli.benchmarks.barn`)."""
    occ = barn.start_area_walls()
    r0, c0 = barn.FIELD_ROW0, barn.MARGIN_COLS
    occ[r0:r0 + barn.FIELD_ROWS, c0:c0 + barn.FIELD_COLS] = barn_field(n)
    return GridMap(occ, barn.RESOLUTION, barn.ORIGIN, name=f"barn_{n}")


def load_barn(path: str | Path, resolution: float | None = None) -> GridMap:
    """The grid of the virtual path ``.../barn_N.barn``; a resolution other than 0.15 is refused."""
    if resolution is not None and abs(resolution - barn.RESOLUTION) > 1e-12:
        raise InputError(f"a BARN world has its own resolution ({barn.RESOLUTION} m); got {resolution}",
                         source=str(path))
    n = barn_world_index(path)
    if not 0 <= n < barn.N_WORLDS:
        raise InputError(f"the BARN worlds are barn_0 .. barn_{barn.N_WORLDS - 1}", source=str(path))
    return barn_grid(n)


def listing_entry() -> dict:
    """The one line of ``soadwa maps`` / ``soadwa configs`` for all 300 worlds."""
    a = archive()
    return {"name": f"barn_0 .. barn_{barn.N_WORLDS - 1}", "file": str(barn_folder() / ARCHIVE),
            "description": (f"{barn.N_WORLDS} BARN worlds, {barn.MAP_WIDTH} x {barn.MAP_HEIGHT} cells at "
                            f"{barn.RESOLUTION} m, {int(a['cylinders'].min())} .. {int(a['cylinders'].max())} "
                            "cylinders (Gazebo frame; see maps/barn/SOURCE)")}
