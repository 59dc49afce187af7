"""What every map reader shares: reading a file's bytes, decoding text, and the size checks.

Every reader refuses a malformed file with one :class:`~soadwa_cli.errors.InputError` line that
names the file. Before a reader allocates anything in proportion to the map, it checks the map's
size: at most :data:`MAX_SIDE` cells a side, and the memory the reader itself needs (about
``bytes_per_cell`` bytes a cell) within the limit of :mod:`soadwa_cli.memory`
(``SOADWA_MAX_MEMORY_GB``). Whether the planners can then run on the map is checked separately,
by the commands, with the planners' own estimate.
"""

from __future__ import annotations

from pathlib import Path

from soadwa_cli.errors import InputError

MAX_SIDE = 100_000  # cells per side, as for random maps (experiments/limits.py)


def read_file_bytes(path: Path, what: str = "map file", max_bytes: int | None = None) -> bytes:
    """The bytes of `path` (at most `max_bytes`, else InputError), with every OSError as one line."""
    try:
        with open(path, "rb") as fh:
            data = fh.read() if max_bytes is None else fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise InputError(f"{what} not found", source=str(path)) from None
    except IsADirectoryError:
        raise InputError(f"is a folder, not a {what}", source=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read the {what} ({exc.strerror or exc})", source=str(path)) from None
    if max_bytes is not None and len(data) > max_bytes:
        raise InputError(f"the {what} is larger than {max_bytes // 1024} KiB", source=str(path))
    return data


def decode_text(data: bytes, path: Path) -> str:
    """UTF-8 text (a leading byte-order mark dropped), else InputError naming the first bad byte."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x})", source=str(path)) from None


def check_map_size(width: int, height: int, path: Path | str, bytes_per_cell: int = 16) -> None:
    """Refuse a map with a side of 0 or above MAX_SIDE, or one whose reading alone (about
    `bytes_per_cell` bytes a cell) would exceed the memory limit."""
    if width < 1 or height < 1:
        raise InputError(f"the map has no cells ({width} x {height})", source=str(path))
    if width > MAX_SIDE or height > MAX_SIDE:
        raise InputError(f"a {width} x {height} map is larger than {MAX_SIDE} cells a side", source=str(path))
    check_read_memory(int(width) * int(height) * int(bytes_per_cell), path, f"a {width} x {height} map")


def check_read_memory(need: int, path: Path | str, what: str) -> None:
    """Refuse to read `what` when that needs about `need` bytes, more than the memory limit."""
    from soadwa_cli.memory import ENV_VAR, _size, memory_limit_bytes

    limit = memory_limit_bytes()
    if need > limit:
        raise InputError(f"reading {what} needs about {_size(need)}, more than the limit of {_size(limit)} "
                         f"(set {ENV_VAR} to change it)", source=str(path))
