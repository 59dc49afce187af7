"""How much memory a trial needs, and the limit a run may use (``SOADWA_MAX_MEMORY_GB``).

:func:`estimate_parts` is the one place that knows what a trial allocates. It counts the code
paths that will actually run on a map of that size and resolution (see :mod:`soadwa_cli.accel`):

* the interpreter with numpy and scipy (:data:`INTERPRETER_BYTES`), pandas for a closed-loop
  trial (the trial runner), numba, and the machine code of every kernel (a process loads them all
  before it plans or runs a trial: :func:`soadwa_cli.warmup.load_kernels`);
* the grid copies: the map as read, its occupancy, the inflated occupancy the planners use, the
  true and known maps of a world, the reachability labels (:data:`GRID_BYTES_PER_CELL`);
* A*: the compiled kernel (flat int32 / uint8 arrays), or under ``SOADWA_REFERENCE=1`` the
  pure-Python search (lists of references and the float objects of the cells it touches);
* pruning and smoothing: the kernels (tables per path point: small), or the numpy reference, whose visibility candidates grow with the square of the
  number of path points; the path is taken as ``width + height`` cells (a 4-connected route
  across the map; a winding maze's path can be longer, and needs more);
* closed loop: the geodesic distance to the goal (the grid Dijkstra kernel, or scipy's Dijkstra on a sparse graph of the grid), and the two
  distance fields at their resolution (``grids.distance_field.field_subdivision``): one table
  each up to ``DENSE_MAX_SUBCELLS`` sub-cells, built by a Euclidean distance transform, else the
  tiles touched, taken as a band three tiles wide along a route of ``width + height`` cells.

The phases do not overlap: A* and pruning end before the geodesic field is computed, so the peak
is the larger of the two on top of what persists (the grids, the geodesic field, the distance
fields, the kernels). The constants were measured with ``getrusage`` peaks of ``soadwa plan``
and ``soadwa simulate`` in fresh processes (synthetic office and warehouse maps from 130 x 130
to 2000 x 2000 cells at 0.03-0.05 m, and the bundled maps), minus an interpreter with the same
imports, and rounded up; when a planner changes its memory use, update them here.

A map whose estimate exceeds the limit is refused with its size and the limit before anything
runs. The limit is ``SOADWA_MAX_MEMORY_GB`` (gigabytes, may be fractional) or, by default, 75 %
of the machine's memory (or of the cgroup's limit, if that is lower). With several workers,
each is a process of its own: the estimate is multiplied by their number.
"""

from __future__ import annotations

import math
import os

from soadwa_cli.errors import InputError, short

MB = 1024 ** 2
GB = 1024 ** 3
INTERPRETER_BYTES = 85 * MB  # python, numpy, scipy and soadwa imported
PANDAS_BYTES = 40 * MB  # imported by the trial runner (closed-loop episodes, runs)
NUMBA_BYTES = 60 * MB  # numba and llvmlite, imported by the first kernel
KERNEL_CODE_BYTES = 88 * MB  # every kernel's machine code, all loaded before a process plans or runs a
# trial (warmup.load_kernels): 70 MB measured with the warm-up problems' own arrays, then 8 MB more with
# the unseeing crowd's replay (loop_kernel.crowd_steps holds its own copy of both crowd steps; RSS of
# loading every group but nav2: 108 -> 116 MB)
GRID_BYTES_PER_CELL = 18  # the map as read, the occupancy and its inflated copy (plan)
WORLD_BYTES_PER_CELL = 8  # a trial's true and known maps, the view, the reachability labels
ASTAR_KERNEL_BYTES_PER_CELL = 12  # g (int32 or float64 with diagonals), turns (int32), flags (uint8)
ASTAR_PYTHON_BYTES_PER_CELL = 110  # five lists of references, the floats and heap entries touched
PRUNE_REFERENCE_BYTES_PER_PAIR = 3000  # per (path point)^2: candidate pairs and their probes
GEODESIC_KERNEL_BYTES_PER_CELL = 26  # distances (float64, kept), flags, heap, the scaled copy
GEODESIC_SCIPY_BYTES_PER_CELL = 220  # the sparse graph (four edge lists, CSR) and scipy's work arrays
GEODESIC_KEPT_BYTES_PER_CELL = 8  # the field the episode reads (float64)
FIELD_TABLE_BYTES = 4  # float32 per sub-cell
FIELD_TRANSFORM_BYTES = 32  # per sub-cell of one transform: the feature indices, float64 distances
ENV_VAR = "SOADWA_MAX_MEMORY_GB"
DEFAULT_FRACTION = 0.75


def _field_bytes(width: int, height: int, resolution: float, subdivision: int, copies: int) -> tuple[int, int]:
    """(kept, transient) bytes of one distance field of the map at `subdivision` (see
    :class:`~soadwa_cli.grids.distance_field.DistanceField`): `copies` tables of it are kept (the
    episode lowers a copy of the known field), the shared tiles once."""
    from soadwa_cli.grids.distance_field import DENSE_MAX_SUBCELLS, TILE, TILE_OVERLAP, field_subdivision

    sub = field_subdivision(resolution, subdivision)
    h = resolution / sub
    shape = (height * sub + 2, width * sub + 2)
    n = shape[0] * shape[1]
    if n <= DENSE_MAX_SUBCELLS:
        return copies * n * FIELD_TABLE_BYTES, n * FIELD_TRANSFORM_BYTES
    side = TILE + TILE_OVERLAP
    halo = int(math.ceil((5.0 + h / 2) / h)) + 1  # the tiles' halo at the default 5 m cap
    tile_m = TILE * h
    route_m = (width + height) * resolution
    band = min(3 * math.ceil(route_m / tile_m) + 4, -(-shape[0] // TILE) * -(-shape[1] // TILE))
    kept = band * side * side * FIELD_TABLE_BYTES + width * height  # the tiles, the store's occupancy
    return kept, (side + 2 * halo) ** 2 * FIELD_TRANSFORM_BYTES


def estimate_parts(width: int, height: int, closed_loop: bool = False, field_subdivision: int = 20,
                   resolution: float = 1.0, pruning: bool = True) -> dict[str, int]:
    """The estimated peak memory of one trial on a `width` x `height` map of `resolution` metres
    a cell, by part (bytes; see the module docstring). `pruning`: the global method prunes (and
    smooths) the A* path; `closed_loop`: an episode follows."""
    from soadwa_cli.accel import COMPILED_MIN_CELLS, PLANNING_MIN_CELLS, loop_compiled, use_compiled

    cells = int(width) * int(height)
    compiled_astar = use_compiled(cells) and max(width, height) < 32768
    compiled_planning = use_compiled(cells, PLANNING_MIN_CELLS)
    parts = {"interpreter": INTERPRETER_BYTES + (PANDAS_BYTES if closed_loop else 0),
             "grids": cells * GRID_BYTES_PER_CELL}
    code = KERNEL_CODE_BYTES if loop_compiled() else 0  # all of them or none (warmup.load_kernels)
    astar = cells * (ASTAR_KERNEL_BYTES_PER_CELL if compiled_astar else ASTAR_PYTHON_BYTES_PER_CELL)
    prune = 0
    if pruning and not compiled_planning:
        prune = (int(width) + int(height)) ** 2 * PRUNE_REFERENCE_BYTES_PER_PAIR
    plan_phase = astar + prune
    loop_phase = kept = 0
    if closed_loop:
        parts["grids"] += cells * WORLD_BYTES_PER_CELL
        geodesic = GEODESIC_KERNEL_BYTES_PER_CELL if use_compiled(cells, COMPILED_MIN_CELLS) else \
            GEODESIC_SCIPY_BYTES_PER_CELL
        loop_phase = cells * (geodesic - GEODESIC_KEPT_BYTES_PER_CELL)
        kept = cells * GEODESIC_KEPT_BYTES_PER_CELL
        truth_kept, truth_build = _field_bytes(width, height, resolution, max(2, int(field_subdivision) // 2), 1)
        known_kept, known_build = _field_bytes(width, height, resolution, int(field_subdivision), 2)
        kept += truth_kept + known_kept
        loop_phase = max(loop_phase, truth_build, known_build)
    parts["kernel_code"] = code + (NUMBA_BYTES if code else 0)
    parts["planning"] = plan_phase
    parts["closed_loop"] = kept + max(0, loop_phase - plan_phase)  # the phases follow each other
    return parts


def estimate_map_bytes(width: int, height: int, closed_loop: bool = False, field_subdivision: int = 20,
                       resolution: float = 1.0, pruning: bool = True) -> int:
    """Estimated peak memory (bytes) of one trial's process on a `width` x `height` map: the
    sum of :func:`estimate_parts`."""
    return sum(estimate_parts(width, height, closed_loop, field_subdivision, resolution, pruning).values())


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
                     workers: int = 1, where: str = "map", source: str | None = None, resolution: float = 1.0,
                     pruning: bool = True) -> None:
    """Raise InputError when `workers` trials at once on this map would exceed the limit."""
    need = estimate_map_bytes(width, height, closed_loop, field_subdivision, resolution, pruning) * max(1, int(workers))
    limit = memory_limit_bytes()
    if need > limit:
        per = f" for {int(workers)} workers at once" if workers > 1 else ""
        fewer = "use fewer --workers or " if workers > 1 else ""
        raise InputError(f"{where}: a {width} x {height} map needs about {_size(need)}{per}, more than the "
                         f"limit of {_size(limit)} ({fewer}set {ENV_VAR} to change it)", source=source)


def _size(n: int) -> str:
    return f"{n / GB:.1f} GB" if n >= GB / 10 else f"{n / 1024 ** 2:.0f} MB"
