"""Map file formats: one reader (and writer) per format, all returning :class:`GridMap`.

:func:`load_map` picks the reader by the file's suffix:

| suffix | format | module |
|---|---|---|
| ``.txt`` (and any unknown suffix) | plain text, ``#`` / ``.`` | :mod:`.text` |
| ``.npy`` | NumPy array ``arr[y, x]``, nonzero = occupied | :mod:`.npy` |
| ``.map`` | MovingAI benchmark map | :mod:`.movingai` |
| ``.yaml``, ``.yml`` | ROS map_server YAML + PGM/PNG image | :mod:`.ros` |
| ``.png``, ``.pgm``, ... | plain image with a brightness threshold | :mod:`.image` |
| ``barn_N`` (bundled) | a BARN world from ``maps/barn/barn_worlds.npz`` | :mod:`.barn` |

A plain image has no resolution: given none, :func:`load_map` refuses it when a ROS map YAML of
its stem lies beside it (that YAML holds the resolution and origin), and otherwise reads it at
1 m per cell, which :func:`assumed_resolution_note` says in one note for the caller to show. The
other formats without one (text, npy, MovingAI) are read at 1 m per cell without a note.

:func:`save_map` writes ``.txt``, ``.npy``, ``.map`` or a ROS map (``.yaml`` + ``.pgm``).
"""

from __future__ import annotations

from pathlib import Path

from soadwa_cli.errors import InputError, short
from soadwa_cli.grids.formats.barn import is_barn_path, load_barn
from soadwa_cli.grids.formats.image import IMAGE_SUFFIXES, load_image_map
from soadwa_cli.grids.formats.movingai import format_movingai, load_movingai, movingai_cell
from soadwa_cli.grids.formats.npy import load_npy, save_npy
from soadwa_cli.grids.formats.ros import ROS_SUFFIXES, UNKNOWN_AS, load_ros_map, ros_image_path, save_ros_map
from soadwa_cli.grids.formats.text import format_text_map, load_text, parse_text_map, save_text
from soadwa_cli.grids.grid import GridMap

MAP_SUFFIXES = (".txt", ".npy", ".map") + ROS_SUFFIXES + IMAGE_SUFFIXES
WRITE_SUFFIXES = (".txt", ".npy", ".map") + ROS_SUFFIXES

__all__ = ["MAP_SUFFIXES", "WRITE_SUFFIXES", "UNKNOWN_AS", "load_map", "save_map", "map_format", "written_files",
           "parse_text_map", "format_text_map", "load_movingai", "movingai_cell", "assumed_resolution_note",
           "OPTION_NAMES", "ARGUMENT_NAMES", "CONFIG_NAMES"]

# How messages about an image's resolution name the map file and the resolution: (the YAML to
# give instead, the resolution to give); "{yaml}" is the YAML's path, "{name}" its file name.
OPTION_NAMES = ("--map {yaml}", "--resolution M")  # plan, simulate --map
ARGUMENT_NAMES = ("{yaml}", "--resolution M")  # maps info, maps convert
CONFIG_NAMES = ("map.file: {name}", "map.resolution: M")  # a config's scenario


def map_format(path: str | Path) -> str:
    """The format :func:`load_map` reads `path` as: text, npy, movingai, ros, image or barn."""
    suffix = Path(path).suffix.lower()
    if is_barn_path(path):
        return "barn"
    if suffix == ".npy":
        return "npy"
    if suffix == ".map":
        return "movingai"
    if suffix in ROS_SUFFIXES:
        return "ros"
    if suffix in IMAGE_SUFFIXES:
        return "image"
    return "text"


def ros_yaml_beside(path: str | Path) -> Path | None:
    """The ROS map YAML of `path`'s stem in its folder (``.yaml``, else ``.yml``), if there is one."""
    path = Path(path)
    for suffix in ROS_SUFFIXES:
        sibling = path.with_suffix(suffix)
        if sibling.is_file():
            return sibling
    return None


def check_image_resolution(path: str | Path, resolution: float | None, names: tuple[str, str] = OPTION_NAMES) -> None:
    """Refuse a plain image given without a resolution when a ROS map YAML lies beside it
    (InputError naming the YAML and, by `names`, how to give it or a resolution)."""
    path = Path(path)
    if resolution is not None or map_format(path) != "image":
        return
    yaml = ros_yaml_beside(path)
    if yaml is not None:
        give_yaml, give_resolution = (n.format(yaml=yaml, name=yaml.name) for n in names)
        raise InputError(f"{yaml.name} lies beside it (a ROS map: its resolution and origin); give {give_yaml}, "
                         f"or {give_resolution} to read the image alone", source=str(path))


def assumed_resolution_note(path: str | Path, resolution: float | None, names: tuple[str, str] = OPTION_NAMES,
                            shown: str | None = None) -> str | None:
    """The note of a plain image read without a resolution (1 m per cell assumed), else None;
    `shown` is how the note names the file (default: `path`)."""
    if resolution is not None or is_barn_path(path) or map_format(path) != "image":
        return None
    return (f"note: {path if shown is None else shown}: no resolution given; 1 m per cell assumed "
            f"(give {names[1]})")


def load_map(path: str | Path, resolution: float | None = None, origin: tuple[float, float] = (0.0, 0.0),
             unknown_as: str = "occupied", threshold: float | None = None,
             names: tuple[str, str] = OPTION_NAMES) -> GridMap:
    """Load a map file by its suffix (see the module docstring).

    `resolution` is metres per cell (default 1; a ROS map brings its own, and a different one
    given here is refused; a plain image without one is refused when a ROS map YAML lies beside
    it, see :func:`check_image_resolution`, whose message names the options by `names`);
    `origin` is the centre of cell (0, 0) for the formats without one. `unknown_as` ("occupied"
    or "free") is how a ROS map's unknown cells are planned; `threshold` is the brightness below
    which an image pixel is occupied (images only).
    """
    path = Path(path)
    if is_barn_path(path):  # a bundled BARN world: built from its archive
        if threshold is not None:
            raise InputError("a threshold applies to image maps (.png, .pgm, ...) only", source=str(path))
        return load_barn(path, resolution)
    if not path.is_file():
        what = "is a folder, not a map file" if path.is_dir() else "map file not found"
        raise InputError(what, source=str(path))
    kind = map_format(path)
    if unknown_as not in UNKNOWN_AS:
        raise InputError(f"unknown_as: expected occupied or free, got {short(unknown_as)}")
    if threshold is not None and kind != "image":
        raise InputError("a threshold applies to image maps (.png, .pgm, ...) only", source=str(path))
    if kind == "ros":
        return load_ros_map(path, unknown_as=unknown_as, resolution=resolution)
    check_image_resolution(path, resolution, names)
    resolution = 1.0 if resolution is None else resolution
    if kind == "npy":
        return load_npy(path, resolution, origin)
    if kind == "movingai":
        return load_movingai(path, resolution, origin)
    if kind == "image":
        return load_image_map(path, resolution, origin, threshold)
    return load_text(path, resolution, origin)


def written_files(path: str | Path) -> list[Path]:
    """The files :func:`save_map` writes for `path` (a ROS map: the YAML and its image)."""
    path = Path(path)
    return [path, ros_image_path(path)] if path.suffix.lower() in ROS_SUFFIXES else [path]


def save_map(grid: GridMap, path: str | Path) -> list[Path]:
    """Save as ``.npy`` (``arr[y, x]`` as uint8), MovingAI ``.map``, a ROS map (``.yaml`` + ``.pgm``)
    or the plain-text format (any other suffix); each file atomically. Returns the files written."""
    from soadwa_cli.fileio import atomic_write_text

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in IMAGE_SUFFIXES:
        raise InputError(f"cannot write a plain {suffix} image; write a ROS map (.yaml, with a .pgm beside it) "
                         "instead", source=str(path))
    if suffix in ROS_SUFFIXES:
        return save_ros_map(grid, path)
    if suffix == ".npy":
        save_npy(grid, path)
    elif suffix == ".map":
        atomic_write_text(path, format_movingai(grid.occupancy))
    else:
        save_text(grid, path)
    return [path]
