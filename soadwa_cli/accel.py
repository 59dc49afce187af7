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
"""

from __future__ import annotations

import importlib.util

COMPILED_MIN_CELLS = 100_000  # about 316 x 316; see the module docstring
INSTALL_HINT = "pip install 'soadwa[fast]' (numba) for the compiled A* and geodesic kernels"


def numba_available() -> bool:
    """Is numba installed? (Found without importing it; asked only for large maps.)"""
    return importlib.util.find_spec("numba") is not None


def use_compiled(cells: int) -> bool:
    """Use the compiled kernels for a map of `cells` cells?"""
    return cells >= COMPILED_MIN_CELLS and numba_available()


def kernels():
    """The kernel module (imports numba; raises ImportError without it)."""
    from soadwa_cli import kernels as module

    return module
