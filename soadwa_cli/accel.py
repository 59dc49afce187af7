"""Optional compiled kernels (numba, the ``soadwa[fast]`` extra) and when to use them.

The pure-Python / scipy code next to each kernel is the tested reference; a kernel gives the very
same answers (the same A* path and expansion count, bit-identical geodesic distances), only
faster on large maps. Without numba everything still works through the reference code.

numba is imported only when a kernel is first needed, and only for maps of at least
:data:`COMPILED_MIN_CELLS` cells. Importing numba and loading the cached machine code costs about
0.5 s of CPU per process (measured), against about 1 ms for a whole pure-Python A* on a 30 x 30
map: the worker processes of the article's experiments never import it. At 100 000 cells the
reference A* takes about 0.15 s and the kernel under 10 ms, so a process that plans a few times on
such maps gains; much below, the cold start outweighs what it saves. (The first compiled call in
a process pays that cold start inside its measured planning time.) The kernels are compiled once
per installation and cached on disk (``cache=True``); the very first call on a fresh installation
compiles them (10-30 s on this machine).

Pruning and the article's B-spline switch at :data:`PLANNING_MIN_CELLS` instead: their numpy
references cost far more than A*'s on fine grids, where a corner spans many cells. A 240 x 160
ROS room at 0.05 m (38 400 cells) took 1.5-2.3 s of CPU to prune and smooth in numpy and
5-70 ms in the kernels (0.9 s for the first call of a process); a 100 x 100 map at 1 m, 140 ms
against 6 ms. Every bundled map has at most 2 401 cells, so the article's experiments run the
references.
"""

from __future__ import annotations

import importlib.util

COMPILED_MIN_CELLS = 100_000  # about 316 x 316; see the module docstring
PLANNING_MIN_CELLS = 20_000  # pruning and smoothing kernels: about 141 x 141 (module docstring)
INSTALL_HINT = "pip install 'soadwa[fast]' (numba) for the compiled A* and geodesic kernels"


def numba_available() -> bool:
    """Is numba installed? (Found without importing it; asked only for large maps.)"""
    return importlib.util.find_spec("numba") is not None


def use_compiled(cells: int, minimum: int | None = None) -> bool:
    """Use the compiled kernels for a map of `cells` cells (from `minimum`, by default
    :data:`COMPILED_MIN_CELLS`, on)?"""
    return cells >= (COMPILED_MIN_CELLS if minimum is None else minimum) and numba_available()


def kernels():
    """The kernel module (imports numba; raises ImportError without it)."""
    from soadwa_cli import kernels as module

    return module
