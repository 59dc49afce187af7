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
