"""The compiled kernels (numba, a core dependency) and when to use them.

Every kernel has a numpy / pure-Python reference next to it, which is what the tests compare it
with, by one contract on every CPU numpy may dispatch to (user guide, "Compiled kernels and their
references"): discrete results are equal (the same A* path and expansion count, the same DWA
decision at every step, the same statuses and outcomes); floats made of IEEE arithmetic alone are
the same bits (the geodesic distances, the clearances); floats that pass through sin, cos, atan2,
exp, ... agree within a relative 1e-12 or an absolute 1e-9, since numba calls the C library's
functions and numpy may call its own SIMD versions (1 ulp apart on a few percent of the values
with AVX-512).

* Every kernel runs at every map size: the closed loop (the DWA step, the move checks, sensing),
  A*, pruning, both smoothers and the grid Dijkstra. Trials time their planners, and a timing
  claim compares planners: all of them run compiled, none in numpy beside a compiled rival. (Until
  the closed loop was compiled, A* and the Dijkstra switched to their kernels from 100 000 cells and
  pruning and the B-spline from 20 000, because numba's cold start of about 0.5 s a process
  outweighed what they saved on small maps; every process now loads all kernels before it times
  anything, :func:`soadwa_cli.warmup.load_kernels`.) :data:`COMPILED_MIN_CELLS` and :data:`PLANNING_MIN_CELLS` stay,
  at 0, for callers that ask ``use_compiled(cells, minimum)``.

``SOADWA_REFERENCE=1`` in the environment forces every reference path (for debugging, or to time
the references): nothing is compiled then, and numba is not even imported.

The kernels are compiled once per installation and cached on disk (``cache=True``) where numba
puts them: under ``NUMBA_CACHE_DIR`` if set, else in ``__pycache__`` beside the source if numba can
write there, else (a read-only install) in numba's user-wide folder (``~/.cache/numba`` on Linux);
later processes load the machine code (about 0.5 s per process). :func:`compile_pending` asks numba
where that is.
"""

from __future__ import annotations

import importlib.util
import os

COMPILED_MIN_CELLS = 0  # A* and the grid Dijkstra: kernels at every size (module docstring)
PLANNING_MIN_CELLS = 0  # pruning and the article's B-spline: likewise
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
    """Run the closed loop (DWA step, move checks, sensing, the social force pedestrians' step) in
    its kernels?"""
    return numba_available()


# --------------------------------------------------------------------------- first compile

# Every module of kernels, each beside the module whose reference it mirrors.
KERNEL_MODULES: tuple[str, ...] = (
    "soadwa_cli.global_planning.astar_kernel", "soadwa_cli.global_planning.pruning_kernel",
    "soadwa_cli.global_planning.bspline_kernel", "soadwa_cli.global_planning.curvature_kernel",
    "soadwa_cli.global_planning.curvature_lm_kernel", "soadwa_cli.global_planning.curvature_band_kernel",
    "soadwa_cli.global_planning.cost_sight_kernel",
    "soadwa_cli.grids.geometry_kernel", "soadwa_cli.grids.inflation_kernel", "soadwa_cli.grids.distance_field_kernel",
    "soadwa_cli.local_planning.critics_kernel", "soadwa_cli.local_planning.dwa_kernel",
    "soadwa_cli.sim.episode_kernel", "soadwa_cli.sim.geodesic_kernel", "soadwa_cli.sim.crowds_kernel",
    "soadwa_cli.sim.orca_tree_kernel", "soadwa_cli.sim.orca_kernel", "soadwa_cli.sim.loop_kernel",
    "soadwa_cli.global_planning.navfn_kernel", "soadwa_cli.global_planning.theta_star_kernel",
    "soadwa_cli.local_planning.rpp_kernel", "soadwa_cli.local_planning.dwb_kernel",
    "soadwa_cli.local_planning.mppi_kernel", "soadwa_cli.metrics_kernel",
)
# all kernels from an empty cache, 2 cores (docs/guide.md, "Speed"): 29 s wall; measured again in one session
# with the social force kernels (sim/crowds_kernel.py) added: 37.1 s, against 33.7 s without them; with the
# whole-loop kernel (sim/loop_kernel.py, which compiles the DWA step, sensing, both crowd steps and ORCA into
# one function) and ORCA's: 52.9 s, against 37.1 s, one session under a load of about 3
COMPILE_ESTIMATE_S = 55


def _kernel_source(name: str) -> str:
    """The source file of kernel module `name`, found without importing it."""
    # ours from the package's own folder: find_spec would import the parent packages (the
    # planners, scipy), a second of a light command's start
    parts = name.split(".")
    if parts[0] == __name__.split(".")[0]:
        return os.path.join(os.path.dirname(os.path.abspath(__file__)), *parts[1:]) + ".py"
    return importlib.util.find_spec(name).origin


_PROBE = "_soadwa_cache_probe"


def _cached_by_numba(source: str) -> bool | None:
    """Does numba's cache hold an index of `source`'s kernels that numba would load (written by this
    numba version for this content of `source`), in the folder numba's locators pick for a function
    of `source` (the first that can write there, in numba's order: ``NUMBA_CACHE_DIR``,
    ``__pycache__`` beside the source, the user-wide folder; or ``NUMBA_CACHE_LOCATOR_CLASSES``)?
    None if numba's internals are not as expected (then :func:`_cached_by_hand` answers)."""
    import glob

    try:
        from numba.core import caching, config

        from soadwa_cli import kernel_cache  # noqa: F401 - the kernels' locators (their stamps)

        config.reload_config()  # this process's environment, as a process started now reads it
        namespace: dict = {}
        # a function whose code says it is from `source`: numba's locators look at nothing else
        exec(compile(f"def {_PROBE}():\n    pass\n", source, "exec"), namespace)
        try:
            impl = caching.CompileResultCacheImpl(namespace[_PROBE])
        except RuntimeError:  # no locator can cache `source`: every process compiles
            return False
        locator = impl.locator
        folder, stamp = locator.get_cache_path(), locator.get_source_stamp()
        stem = os.path.splitext(os.path.basename(source))[0]
        head = f"{stem}.{_PROBE}-{locator.get_disambiguator()}"
        if not impl.filename_base.startswith(head):
            return None
        tag = impl.filename_base[len(head):]  # ".py311": the Python version and ABI flags
        for index in glob.glob(os.path.join(glob.escape(folder), f"{glob.escape(stem)}.*{tag}.nbi")):
            try:
                if caching.IndexDataCacheFile(folder, os.path.basename(index)[:-len(".nbi")], stamp)._load_index():
                    return True
            except Exception:  # unreadable: numba could not load it either
                continue
        return False
    except Exception:
        return None


def _cached_by_hand(source: str) -> bool:
    """Is an index of `source`'s kernels in any folder numba 0.68's locators use (``NUMBA_CACHE_DIR``,
    ``__pycache__`` beside the source, the user-wide folder on Linux), each named as numba names it
    (``<folder>_<sha1 of the source's absolute folder>`` outside the source's own)?"""
    import glob
    import hashlib
    import sys

    home = os.path.dirname(os.path.abspath(source))
    sub = f"{os.path.basename(home)}_{hashlib.sha1(home.encode()).hexdigest()}"
    folders = [os.path.join(home, "__pycache__"),
               os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "numba", sub)]
    if os.environ.get("NUMBA_CACHE_DIR"):
        folders.insert(0, os.path.join(os.environ["NUMBA_CACHE_DIR"], sub))
    stem = os.path.splitext(os.path.basename(source))[0]
    tag = f"py{sys.version_info.major}{sys.version_info.minor}{getattr(sys, 'abiflags', '')}"
    return any(glob.glob(os.path.join(glob.escape(f), f"{glob.escape(stem)}.*.{tag}.nbi")) for f in folders)


def _module_cached(name: str) -> bool:
    """Does numba's cache hold machine code of module `name` for this Python, where numba would
    look for it (:func:`_cached_by_numba`, else :func:`_cached_by_hand`)?"""
    source = _kernel_source(name)
    cached = _cached_by_numba(source)
    return _cached_by_hand(source) if cached is None else cached


def compile_pending() -> bool:
    """Would the first call of some kernel compile it (no machine code of its module cached yet)?"""
    if not numba_available():
        return False
    return not all(_module_cached(m) for m in KERNEL_MODULES)
