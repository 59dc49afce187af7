"""ROS map_server maps: a YAML file and the image it names, read with nav2's semantics.

The YAML (nav2 ``map_server``, ``nav2_map_server/src/map_io.cpp``) has the keys

* ``image``: the image file, relative to the YAML file's folder unless absolute;
* ``resolution``: metres per pixel;
* ``origin``: ``[x, y, yaw]``, the pose of the lower-left corner of the lower-left pixel. A yaw
  other than 0 (a rotated map) is refused;
* ``negate``: 0 or 1 (or false / true): whether white means occupied;
* ``occupied_thresh``, ``free_thresh``: 0 <= free_thresh < occupied_thresh <= 1;
* ``mode`` (optional): ``trinary`` (the default), ``scale`` or ``raw``.

Other keys are ignored, as nav2 does. Each pixel's ``shade`` is the mean of its red, green and
blue values in [0, 1] (grey images: the grey value); in trinary mode an image with an alpha channel
averages the alpha (1 = opaque) in with them, as nav2 does. With ``p = shade`` if ``negate`` else
``1 - shade``, the cell value (nav2's OccupancyGrid values) is

* trinary: 100 if ``p > occupied_thresh``, 0 if ``p < free_thresh``, else -1 (unknown);
* scale: -1 if the pixel is not fully opaque; otherwise as trinary, but in between the thresholds
  the value is ``rint(100 (p - free_thresh) / (occupied_thresh - free_thresh))``;
* raw: ``round(255 shade)`` when that is at most 100, else -1.

A planner reads the values as nav2's static costmap layer does with its defaults
(``lethal_cost_threshold`` 100, ``trinary_costmap`` true): 100 is occupied, -1 unknown, anything
else free. Unknown cells count as occupied unless ``unknown_as="free"``; either way the grid keeps
them in :attr:`GridMap.unmapped`.

Image row 0 is the top of the map. nav2's origin is the map's lower-left corner, while our
``GridMap.origin`` is the centre of cell (0, 0), half a cell further in:
``GridMap.origin = (x + resolution / 2, y + resolution / 2)``.

:func:`save_ros_map` writes a YAML file and an 8-bit PGM next to it in trinary mode (occupied 0,
free 254, unknown 205, ``occupied_thresh`` 0.65, ``free_thresh`` 0.196, the values of ROS's
map_saver), which read back to the same grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError, short
from soadwa_cli.grids.formats.common import decode_text, read_file_bytes
from soadwa_cli.grids.formats.image import encode_pgm, read_image
from soadwa_cli.grids.grid import GridMap

ROS_SUFFIXES = (".yaml", ".yml")
MODES = ("trinary", "scale", "raw")
UNKNOWN_AS = ("occupied", "free")
MAX_YAML_BYTES = 1 << 20
MAX_RESOLUTION = 100.0
MAX_ORIGIN = 1e9
YAW_TOLERANCE = 1e-9
OCCUPIED, FREE, UNKNOWN = 100, 0, -1
# What save_ros_map writes (ROS map_saver's pixel values and thresholds).
PIXEL_OCCUPIED, PIXEL_FREE, PIXEL_UNKNOWN = 0, 254, 205
SAVE_OCCUPIED_THRESH, SAVE_FREE_THRESH = 0.65, 0.196


@dataclass(frozen=True)
class RosMapMeta:
    """The keys of a ROS map YAML, checked."""

    image: Path  # resolved against the YAML file's folder
    resolution: float
    origin: tuple[float, float, float]  # nav2's: the map's lower-left corner, and the yaw
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"

    @property
    def cell_origin(self) -> tuple[float, float]:
        """Our GridMap.origin: the centre of cell (0, 0)."""
        half = self.resolution / 2
        return (self.origin[0] + half, self.origin[1] + half)


def _number(data: dict, key: str, source: str) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"key '{key}': expected a number, got {short(value)}", source=source)
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"key '{key}': must be a finite number, got {short(value)}", source=source)
    return value


def read_ros_yaml(path: str | Path) -> RosMapMeta:
    """Read and check a ROS map YAML (see the module docstring); the image is not read."""
    from soadwa_cli.yaml_loader import load_yaml_text

    path = Path(path)
    source = str(path)
    text = decode_text(read_file_bytes(path, "map YAML file", MAX_YAML_BYTES), path)
    data = load_yaml_text(text, source)
    if not isinstance(data, dict):
        raise InputError("not a ROS map YAML: expected a mapping with the keys image, resolution, origin, negate, "
                         "occupied_thresh and free_thresh", source=source)
    missing = [k for k in ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
               if k not in data]
    if missing:
        raise InputError(f"not a ROS map YAML: missing key '{missing[0]}' (a ROS map YAML needs image, resolution, "
                         "origin, negate, occupied_thresh and free_thresh)", source=source)
    image = data["image"]
    if not isinstance(image, str) or not image.strip():
        raise InputError(f"key 'image': expected the image file name, got {short(image)}", source=source)
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    resolution = _number(data, "resolution", source)
    if not 0.0 < resolution <= MAX_RESOLUTION:
        raise InputError(f"key 'resolution': must be in (0, {MAX_RESOLUTION:g}] metres per pixel, got "
                         f"{short(resolution)}", source=source)
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise InputError(f"key 'origin': expected [x, y, yaw], got {short(origin)}", source=source)
    values = []
    for i, v in enumerate(origin):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise InputError(f"key 'origin[{i}]': expected a finite number, got {short(v)}", source=source)
        values.append(float(v))
    if abs(values[0]) > MAX_ORIGIN or abs(values[1]) > MAX_ORIGIN:
        raise InputError(f"key 'origin': x and y must be within +-{MAX_ORIGIN:g} m, got {short(origin)}",
                         source=source)
    if abs(values[2]) > YAW_TOLERANCE:
        raise InputError(f"key 'origin': a yaw of {values[2]:g} rad (a rotated map) is not supported; rotate the "
                         "image and set the yaw to 0", source=source)
    negate = data["negate"]
    if negate not in (0, 1) or isinstance(negate, float):  # 0, 1, false, true
        raise InputError(f"key 'negate': expected 0 or 1, got {short(negate)}", source=source)
    occupied = _number(data, "occupied_thresh", source)
    free = _number(data, "free_thresh", source)
    for key, v in (("occupied_thresh", occupied), ("free_thresh", free)):
        if not 0.0 <= v <= 1.0:
            raise InputError(f"key '{key}': must be in [0, 1], got {short(v)}", source=source)
    if not free < occupied:
        raise InputError(f"keys 'free_thresh' ({free:g}) and 'occupied_thresh' ({occupied:g}): free_thresh must be "
                         "smaller than occupied_thresh", source=source)
    mode = data.get("mode", "trinary")
    if mode not in MODES:
        raise InputError(f"key 'mode': expected one of {', '.join(MODES)}, got {short(mode)}", source=source)
    return RosMapMeta(image_path, resolution, (values[0], values[1], 0.0), bool(negate), occupied, free, mode)


def ros_cell_values(meta: RosMapMeta, source: str | None = None) -> np.ndarray:
    """nav2's OccupancyGrid values of the map's image, int8 ``[y, x]`` (y up): -1, or 0..100."""
    if not meta.image.is_file():
        raise InputError(f"key 'image': the image file {meta.image} is not there", source=source)
    try:
        px = read_image(meta.image)
    except InputError as exc:
        raise InputError(f"{exc} (the image of {source})") from None
    shade = px.brightness
    if meta.mode == "trinary" and px.alpha is not None:
        shade = (3.0 * px.brightness + px.alpha) / 4.0  # nav2 averages the alpha in with R, G and B
    p = shade if meta.negate else 1.0 - shade
    values = np.full(shade.shape, UNKNOWN, dtype=np.int8)
    if meta.mode == "raw":
        percent = np.floor(shade * 255.0 + 0.5)  # std::round: halves away from zero
        inside = percent <= 100.0
        values[inside] = percent[inside].astype(np.int8)
    else:
        values[p > meta.occupied_thresh] = OCCUPIED
        values[p < meta.free_thresh] = FREE
        if meta.mode == "scale":
            between = (p >= meta.free_thresh) & (p <= meta.occupied_thresh)
            scaled = np.rint((p - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh) * 100.0)
            values[between] = scaled[between].astype(np.int8)
            if px.alpha is not None:
                values[px.alpha < 1.0] = UNKNOWN  # not fully opaque
    return values[::-1]  # image row 0 is the top


def load_ros_map(path: str | Path, unknown_as: str = "occupied", resolution: float | None = None) -> GridMap:
    """A ROS map (YAML + image) as a GridMap; `resolution`, if given, must match the YAML's."""
    path = Path(path)
    if unknown_as not in UNKNOWN_AS:
        raise InputError(f"unknown_as: expected occupied or free, got {short(unknown_as)}")
    meta = read_ros_yaml(path)
    if resolution is not None and not math.isclose(resolution, meta.resolution, rel_tol=1e-9, abs_tol=0.0):
        raise InputError(f"key 'resolution' is {meta.resolution:g} m, but a resolution of {resolution:g} m was asked "
                         "for; a ROS map brings its own (leave the resolution out)", source=str(path))
    values = ros_cell_values(meta, str(path))
    unknown = values == UNKNOWN
    occupied = values == OCCUPIED
    if unknown_as == "occupied":
        occupied = occupied | unknown
    return GridMap(occupied, meta.resolution, meta.cell_origin, name=path.stem, unmapped=unknown)


def ros_image_path(yaml_path: str | Path) -> Path:
    """The image file that :func:`save_ros_map` writes beside `yaml_path`."""
    return Path(yaml_path).with_suffix(".pgm")


def ros_yaml_text(grid: GridMap, image_name: str) -> str:
    half = grid.resolution / 2
    ox, oy = grid.origin[0] - half, grid.origin[1] - half
    return (f"image: {image_name}\nmode: trinary\nresolution: {grid.resolution!r}\n"
            f"origin: [{ox!r}, {oy!r}, 0.0]\nnegate: 0\n"
            f"occupied_thresh: {SAVE_OCCUPIED_THRESH}\nfree_thresh: {SAVE_FREE_THRESH}\n")


def ros_pixels(grid: GridMap) -> np.ndarray:
    """uint8 image rows (row 0 at the top): occupied 0, free 254, unknown (``unmapped``) 205."""
    pixels = np.where(grid.occupancy, PIXEL_OCCUPIED, PIXEL_FREE).astype(np.uint8)
    if grid.unmapped is not None:
        pixels[grid.unmapped] = PIXEL_UNKNOWN
    return pixels[::-1]


def save_ros_map(grid: GridMap, yaml_path: str | Path) -> list[Path]:
    """Write `yaml_path` and its PGM image (:func:`ros_image_path`), each atomically, the image
    first. Returns both paths."""
    from soadwa_cli.fileio import atomic_write_bytes, atomic_write_text

    yaml_path = Path(yaml_path)
    image = ros_image_path(yaml_path)
    text = ros_yaml_text(grid, _yaml_string(image.name))
    atomic_write_bytes(image, encode_pgm(ros_pixels(grid)))
    atomic_write_text(yaml_path, text)
    return [yaml_path, image]


def _yaml_string(name: str) -> str:
    """A file name as a YAML scalar (quoted when YAML would read it as something else)."""
    import json

    plain = name and all(c.isalnum() or c in "._-+" for c in name) and not name[0] in "-+." \
        and name.lower() not in ("null", "true", "false", "yes", "no", "on", "off", "~")
    return name if plain else json.dumps(name)
