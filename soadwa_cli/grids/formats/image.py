"""Image maps (PNG, PGM and the other formats Pillow reads), and the pixel reader behind ROS maps.

A plain image map has no metadata: the resolution is the caller's (``--resolution``,
``map.resolution``; without one, 1 m a cell with a note, and refused when a ROS map YAML of the
same stem lies beside it: see :func:`~soadwa_cli.grids.formats.load_map`) and cell (0, 0) is the bottom-left pixel, centred at the
origin. A pixel is occupied when its brightness is below ``threshold`` (default 0.5): the mean of
its red, green and blue values from 0 (black) to 1 (white), with any transparency composited on
white (a transparent pixel is free). Image row 0 is the top of the map (the highest y).

:func:`read_image` gives the brightness and the alpha channel of any image Pillow decodes: 1-bit,
8-bit and 16-bit grey, grey with alpha, palette (with or without transparency), RGB, RGBA and the
other colour modes Pillow converts to RGB. Its size is checked against the memory limit before
the pixels are decoded.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from soadwa_cli.errors import InputError
from soadwa_cli.grids.formats.common import check_map_size
from soadwa_cli.grids.grid import GridMap

IMAGE_SUFFIXES = (".png", ".pgm", ".ppm", ".pbm", ".pnm", ".bmp", ".tif", ".tiff", ".gif")
DEFAULT_THRESHOLD = 0.5
# Decoding holds the image (up to 4 bytes a pixel) and a few float64 planes of it.
READ_BYTES_PER_CELL = 64
_RGB_MODES = ("RGB", "RGBX", "CMYK", "YCbCr", "LAB", "HSV")


@dataclass(frozen=True)
class ImagePixels:
    """The pixels of an image, row 0 at the top: brightness and alpha, each in [0, 1]."""

    brightness: np.ndarray  # float64 [row, col]: the mean of R, G and B (grey: the grey value)
    alpha: np.ndarray | None  # float64 [row, col], 1 = opaque; None when the image has no alpha channel
    mode: str  # Pillow's mode of the file, for messages


def read_image(path: str | Path) -> ImagePixels:
    """Decode an image file into brightness and alpha (see the module docstring), else InputError."""
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # the size is checked below
            im = Image.open(path)
    except FileNotFoundError:
        raise InputError("image file not found", source=str(path)) from None
    except IsADirectoryError:
        raise InputError("is a folder, not an image file", source=str(path)) from None
    except Image.DecompressionBombError as exc:
        raise InputError(f"the image is too large to read ({' '.join(str(exc).split())[:100]})",
                         source=str(path)) from None
    except UnidentifiedImageError:
        raise InputError("not an image file that Pillow can read (PNG, PGM, BMP, TIFF, ...)", source=str(path)) from None
    except (OSError, ValueError, SyntaxError) as exc:
        raise InputError(f"cannot read the image ({_reason(exc)})", source=str(path)) from None
    with im:
        width, height = im.size
        check_map_size(width, height, path, READ_BYTES_PER_CELL)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                im.load()
            return _pixels(im)
        except InputError as exc:
            raise InputError(str(exc), source=str(path)) from None
        except (OSError, ValueError, SyntaxError, EOFError) as exc:
            raise InputError(f"cannot decode the image ({_reason(exc)})", source=str(path)) from None


def _reason(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:100] or type(exc).__name__


def _pixels(im) -> ImagePixels:
    mode = im.mode
    if mode in ("1", "L"):
        return ImagePixels(np.asarray(im.convert("L"), dtype=np.float64) / 255.0, None, mode)
    if mode in ("LA", "La", "PA") or (mode == "P" and "transparency" in im.info):
        if mode == "LA" or mode == "La":
            la = np.asarray(im.convert("LA"), dtype=np.float64) / 255.0
            return ImagePixels(la[..., 0], la[..., 1], mode)
        rgba = np.asarray(im.convert("RGBA"), dtype=np.float64) / 255.0
        return ImagePixels(rgba[..., :3].mean(axis=2), rgba[..., 3], mode)
    if mode == "P" or mode in _RGB_MODES:
        rgb = np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0
        return ImagePixels(rgb.mean(axis=2), None, mode)
    if mode in ("RGBA", "RGBa"):
        rgba = np.asarray(im.convert("RGBA"), dtype=np.float64) / 255.0
        return ImagePixels(rgba[..., :3].mean(axis=2), rgba[..., 3], mode)
    if mode.startswith("I;16") or mode == "I":
        values = np.asarray(im, dtype=np.float64)  # 16-bit grey (Pillow's I;16 or I)
        return ImagePixels(np.clip(values, 0.0, 65535.0) / 65535.0, None, mode)
    raise InputError(f"unsupported image mode {mode!r} (use 8- or 16-bit grey, RGB or RGBA)")


def load_image_map(path: str | Path, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0),
                   threshold: float | None = None) -> GridMap:
    """A plain image as a map: pixels darker than `threshold` are occupied (module docstring)."""
    path = Path(path)
    threshold = DEFAULT_THRESHOLD if threshold is None else float(threshold)
    if not 0.0 <= threshold <= 1.0:
        raise InputError(f"threshold: must be in [0, 1], got {threshold}", source=str(path))
    px = read_image(path)
    shade = px.brightness if px.alpha is None else px.brightness * px.alpha + (1.0 - px.alpha)
    return GridMap((shade < threshold)[::-1], resolution, origin, name=path.stem)


def encode_pgm(values: np.ndarray) -> bytes:
    """The bytes of a binary 8-bit PGM (P5) of ``values[row, col]`` (row 0 at the top)."""
    values = np.ascontiguousarray(values, dtype=np.uint8)
    height, width = values.shape
    return f"P5\n{width} {height}\n255\n".encode("ascii") + values.tobytes()
