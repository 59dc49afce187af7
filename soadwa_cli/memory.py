"""How much memory a map needs, and the limit a run may use (``SOADWA_MAX_MEMORY_GB``).

:func:`estimate_map_bytes` is the one place that knows what the planners allocate per cell; when
a planner changes its memory use, update the constants here (measured with ``/usr/bin/time -v``
on free square maps, peak resident size minus that of a 30 x 30 map):

* global planning (A*, pruning, smoothing, the reachability check): about 3.4 KB per cell;
* a closed-loop episode: the distance fields at ``field_subdivision`` sub-cells per cell side,
  about 40 bytes per sub-cell, on top of the global planning.

A map whose estimate exceeds the limit is refused with its size and the limit before anything
runs. The limit is ``SOADWA_MAX_MEMORY_GB`` (gigabytes, may be fractional) or, by default, 75 %
of the machine's memory (or of the cgroup's limit, if that is lower).
"""

from __future__ import annotations

import math
import os

from soadwa_cli.errors import InputError, short

GLOBAL_BYTES_PER_CELL = 3400
FIELD_BYTES_PER_SUBCELL = 40
ENV_VAR = "SOADWA_MAX_MEMORY_GB"
DEFAULT_FRACTION = 0.75
GB = 1024 ** 3


def estimate_map_bytes(width: int, height: int, closed_loop: bool = False, field_subdivision: int = 20) -> int:
    """Estimated peak memory (bytes) of one trial on a `width` x `height` map."""
    cells = int(width) * int(height)
    total = cells * GLOBAL_BYTES_PER_CELL
    if closed_loop:
        total += cells * int(field_subdivision) ** 2 * FIELD_BYTES_PER_SUBCELL
    return total


def machine_memory_bytes() -> int | None:
    """Physical memory, or the cgroup's memory limit when that is lower (None if unknown)."""
    found = []
    try:
        found.append(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as fh:
                text = fh.read().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 1 << 60:
            found.append(int(text))
    return min(found) if found else None


def memory_limit_bytes() -> int:
    """The memory limit: SOADWA_MAX_MEMORY_GB, else 75 % of the machine's memory (else 8 GB)."""
    text = os.environ.get(ENV_VAR, "").strip()
    if text:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{ENV_VAR}: expected a positive number of gigabytes, got {short(text)}")
        return int(value * GB)
    machine = machine_memory_bytes()
    return int(DEFAULT_FRACTION * machine) if machine else 8 * GB


def check_map_memory(width: int, height: int, *, closed_loop: bool = False, field_subdivision: int = 20,
                     workers: int = 1, where: str = "map", source: str | None = None) -> None:
    """Raise InputError when `workers` trials at once on this map would exceed the limit."""
    need = estimate_map_bytes(width, height, closed_loop, field_subdivision) * max(1, int(workers))
    limit = memory_limit_bytes()
    if need > limit:
        per = f" for {int(workers)} workers at once" if workers > 1 else ""
        fewer = "use fewer --workers or " if workers > 1 else ""
        raise InputError(f"{where}: a {width} x {height} map needs about {_size(need)}{per}, more than the "
                         f"limit of {_size(limit)} ({fewer}set {ENV_VAR} to change it)", source=source)


def _size(n: int) -> str:
    return f"{n / GB:.1f} GB" if n >= GB / 10 else f"{n / 1024 ** 2:.0f} MB"
