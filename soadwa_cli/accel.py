"""The compiled kernels (numba, a core dependency) and when to use them.

Every kernel has a numpy / pure-Python reference next to it, which is what the tests compare it
with: a kernel gives the same answers (the same A* path and expansion count, bit-identical
geodesic distances, the same DWA decision at every step), only faster.

* The closed loop (the DWA step, the move checks, sensing) runs compiled at every map size: a
  step is a few hundred numpy calls in the reference, and one kernel call compiled.
* A* and the grid Dijkstra switch to their kernels from :data:`COMPILED_MIN_CELLS` cells, and the
  pruning and B-spline kernels from :data:`PLANNING_MIN_CELLS` cells: below, the references take
  about a millisecond a plan, and the article's maps (at most 2 401 cells) keep the exact code
  paths their figures were measured with. A 240 x 160 ROS room at 0.05 m (38 400 cells) took
  1.5-2.3 s of CPU to prune and smooth in numpy and 5-70 ms in the kernels.

``SOADWA_REFERENCE=1`` in the environment forces every reference path (for debugging, or to time
the references): nothing is compiled then, and numba is not even imported.

The kernels are compiled once per installation and cached on disk (``cache=True``); later
processes load the machine code (about 0.5 s per process).
"""

from __future__ import annotations

import importlib.util
import os

COMPILED_MIN_CELLS = 100_000  # about 316 x 316; see the module docstring
PLANNING_MIN_CELLS = 20_000  # pruning and smoothing kernels: about 141 x 141 (module docstring)
REFERENCE_ENV = "SOADWA_REFERENCE"
INSTALL_HINT = "numba is missing: reinstall soadwa (pip install .), which depends on it"


def reference_forced() -> bool:
    """Has the user asked for the reference code paths (``SOADWA_REFERENCE=1``)?"""
    return os.environ.get(REFERENCE_ENV, "").strip().lower() not in ("", "0", "false", "no")


def numba_available() -> bool:
    """Is numba installed (and not switched off by ``SOADWA_REFERENCE``)? Found without importing it."""
    return not reference_forced() and importlib.util.find_spec("numba") is not None


def use_compiled(cells: int, minimum: int | None = None) -> bool:
    """Use the compiled kernels for a map of `cells` cells (from `minimum`, by default
    :data:`COMPILED_MIN_CELLS`, on)?"""
    return cells >= (COMPILED_MIN_CELLS if minimum is None else minimum) and numba_available()


def loop_compiled() -> bool:
    """Run the closed loop (DWA step, move checks, sensing) in its kernels?"""
    return numba_available()


def kernels():
    """The kernel module (imports numba; raises ImportError without it)."""
    from soadwa_cli import kernels as module

    return module


# --------------------------------------------------------------------------- first compile

# Every module of kernels, each with a ``warm_up()`` that calls its kernels once on tiny inputs and
# an ``ENTRY_POINTS`` tuple naming the kernels called from Python (whose cache files tell whether
# the module is compiled).
KERNEL_MODULES: tuple[str, ...] = ("soadwa_cli.kernels",)
COMPILE_ESTIMATE_S = 30  # all kernels, first run, 2 cores (measured; see the README's "Speed")


def _cache_files_present(module) -> bool:
    import glob
    import sys

    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    for name in module.ENTRY_POINTS:
        dispatcher = getattr(module, name)
        folder = dispatcher.stats.cache_path
        stem = module.__name__.rsplit(".", 1)[-1]
        if not glob.glob(os.path.join(glob.escape(folder), f"{stem}.{name}-*.{tag}.nbi")):
            return False
    return True


def compile_pending(modules: tuple[str, ...] = KERNEL_MODULES) -> bool:
    """Would the first call of some kernel compile it (no machine code cached on disk yet)?"""
    if not numba_available():
        return False
    import importlib

    return not all(_cache_files_present(importlib.import_module(m)) for m in modules)


def _warm_module(name: str) -> None:
    import importlib

    importlib.import_module(name).warm_up()


def warm_up(notify=None, workers: int = 2) -> bool:
    """Compile every kernel now if some are not cached yet (in up to `workers` processes at once, one
    module each), saying so first through `notify` (one line); later processes load the cache.
    Returns whether it compiled. Does nothing under ``SOADWA_REFERENCE=1``."""
    if not compile_pending():
        return False
    if notify is not None:
        notify(f"compiling soadwa's kernels: once per installation, about {COMPILE_ESTIMATE_S} s on 2 cores")
    pending = list(KERNEL_MODULES)
    if workers > 1 and len(pending) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(workers, len(pending))) as pool:
            list(pool.map(_warm_module, pending))
    else:
        for name in pending:
            _warm_module(name)
    return True
