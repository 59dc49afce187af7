"""numba's on-disk cache of soadwa's kernels, keyed by the sources of all of them.

numba keys a cached function by its own file's content alone, yet a kernel's machine code holds
the kernels it calls from other files (the closed loop's holds the DWA step's, the critics' and
the crowds'). Without this, a change to ``dwa_kernel.py`` (a new version, an edit) left the loop
running the old DWA step from the cache, silently. Here every locator numba tries is wrapped so
that, for a file of this package, the stamp numba compares is the hash of that file and of every
kernel module (``*_kernel.py``, :data:`soadwa_cli.accel.KERNEL_MODULES`): any change to any kernel recompiles them all
once (about a minute, ``accel.COMPILE_ESTIMATE_S``), and nothing stale is ever loaded. Other
packages' functions keep numba's own stamps.

Every kernel module imports :data:`njit` from here (numba's, after :func:`install`), so the
locators are in place before its first function is decorated: numba picks a function's locator
when it is decorated.
"""

from __future__ import annotations

import functools
import hashlib
import os

from numba import njit  # noqa: F401 - re-exported: the kernels' decorator, after install()
from numba.core import caching

PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))


@functools.lru_cache(maxsize=None)
def kernel_sources(package_dir: str = PACKAGE_DIR) -> tuple[str, ...]:
    """Every kernel module of the package (``*_kernel.py``, as :data:`soadwa_cli.accel.KERNEL_MODULES`
    names them), sorted: listed once per process."""
    found = []
    for folder, dirs, files in os.walk(package_dir):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        found += [os.path.join(folder, f) for f in files if f.endswith("_kernel.py")]
    return tuple(sorted(found))


def kernels_stamp() -> bytes:
    """The sha256 of every kernel module's source (each file hashed by numba's own memo, which a
    changed size or mtime refreshes)."""
    digest = hashlib.sha256()
    for path in kernel_sources():
        st = os.stat(path)
        digest.update(caching._hash_source_file(path, st.st_mtime, st.st_size))
    return digest.digest()


def _ours(path: str | None) -> bool:
    return path is not None and os.path.abspath(path).startswith(PACKAGE_DIR + os.sep)


def _whole_set(base: type) -> type:
    """`base` (one of numba's locators) with the stamp of :func:`kernels_stamp` for our files."""

    class Locator(base):
        _soadwa_whole_set = True

        def get_source_stamp(self):
            own = super().get_source_stamp()
            if not _ours(getattr(self, "_py_file", None)):
                return own
            return hashlib.sha256(own + kernels_stamp()).digest()

    Locator.__name__ = Locator.__qualname__ = f"WholeSet{base.__name__}"
    return Locator


def install() -> None:
    """Wrap numba's locators (idempotent; see the module docstring)."""
    classes = caching.CacheImpl._locator_classes
    if classes and all(getattr(c, "_soadwa_whole_set", False) for c in classes):
        return
    caching.CacheImpl._locator_classes = [c if getattr(c, "_soadwa_whole_set", False) else _whole_set(c)
                                          for c in classes]


install()
