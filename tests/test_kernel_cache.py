"""Where numba caches soadwa's kernels, and that the compile check looks there (accel._module_cached):
under NUMBA_CACHE_DIR, in ``__pycache__`` beside a writable source, and in numba's user-wide folder
for a read-only install. In each set-up the first command compiles once and says so; later
commands neither compile nor say they do.

Each set-up is a copy of the package in a temporary folder, run in fresh interpreters with a home
and XDG_CACHE_HOME of their own; the commands check and warm up one tiny kernel module (MODULE, put
into the copy's sim/ beside the real kernels: the cache's mechanics, not a real kernel's compile
time, about 5 s a command), and numba's own statistics of its kernel say where numba looked and
whether it compiled. The package's own kernels load from the cache in the last test.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.limits import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]
MODULE = "soadwa_cli.sim.tiny_cache_kernel"  # written into each copy by _copy_package
TINY_KERNEL = """\
import numpy as np
from numba import njit


@njit(cache=True)
def grid_dijkstra(free, w, h, start):
    out = np.full(w * h, np.inf)
    out[start] = 0.0
    return out
"""

# One command: the compile check, a warm-up, the check again, a second warm-up, then the kernel's
# own call, with accel watching MODULE alone and warm-up's one group calling its kernel.
COMMAND = f"""
import json
import numpy as np
from soadwa_cli import accel, warmup

accel.KERNEL_MODULES = ({MODULE!r},)
warmup.GROUPS = ("geodesic",)

def run(group):
    from soadwa_cli.sim.tiny_cache_kernel import grid_dijkstra
    grid_dijkstra(np.ones(16, dtype=np.bool_), 4, 4, 0)

warmup.run = run
lines = []
pending = accel.compile_pending()
compiled = warmup.warm_up(lines.append, workers=1)
pending_after = accel.compile_pending()
again = warmup.warm_up(lines.append, workers=1)
by_hand = accel._cached_by_hand(accel._kernel_source({MODULE!r}))
run("command")
from soadwa_cli.sim import tiny_cache_kernel
stats = tiny_cache_kernel.grid_dijkstra.stats
print(json.dumps({{"file": tiny_cache_kernel.__file__, "pending": pending, "compiled": compiled,
                  "pending_after": pending_after, "again": again, "by_hand": by_hand, "lines": lines,
                  "cache_path": stats.cache_path, "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}}))
"""


def _copy_package(folder: Path) -> Path:
    """The package's source copied into `folder` (no __pycache__: no cache of this worktree's), with
    MODULE in its sim/."""
    shutil.copytree(ROOT / "soadwa_cli", folder / "soadwa_cli", ignore=shutil.ignore_patterns("__pycache__"))
    (folder / "soadwa_cli" / "sim" / "tiny_cache_kernel.py").write_text(TINY_KERNEL)
    return folder


def _env(tmp: Path, package_root: Path, cache_dir: Path | None) -> dict:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("NUMBA_") and k not in ("SOADWA_REFERENCE", "PYTHONPATH")}
    (tmp / "home").mkdir(exist_ok=True)
    env.update(HOME=str(tmp / "home"), XDG_CACHE_HOME=str(tmp / "xdg"), PYTHONPATH=str(package_root),
               PYTHONDONTWRITEBYTECODE="1")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    return env


def numba_subfolder(source_folder: Path) -> str:
    """The folder numba 0.68 gives a source folder's kernels under NUMBA_CACHE_DIR or its user-wide
    folder (get_suitable_cache_subpath): the folder's name and the SHA-1 of its absolute path."""
    return f"{source_folder.name}_{hashlib.sha1(str(source_folder).encode()).hexdigest()}"


WRITE_PROBE = "import sys, tempfile; tempfile.TemporaryFile(dir=sys.argv[1]).close()"  # numba's writability test


def _writable(prefix: list[str], folder: Path) -> bool:
    return subprocess.run([*prefix, sys.executable, "-c", WRITE_PROBE, str(folder)], capture_output=True,
                          timeout=HANG_GUARD_S).returncode == 0


def read_only(folder: Path) -> list[str]:
    """A command prefix under which `folder` cannot be written, as a system or container install's
    site-packages. The folder's write bits are cleared; root ignores them (numba's test, creating a
    file in the folder, succeeds), so for root the command runs in a mount namespace of its own in
    which `folder` is bind-mounted read-only (a write fails with EROFS, as on a read-only
    filesystem; nothing outside the command sees the mount). Skips where neither holds."""
    for path in [folder, *folder.rglob("*")]:
        path.chmod(path.stat().st_mode & ~0o222)
    if not _writable([], folder):
        return []
    remount = 'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" "$1" && shift && exec "$@"'
    for namespace in (["unshare", "--mount", "--propagation", "private"],
                      ["unshare", "--user", "--map-root-user", "--mount", "--propagation", "private"]):
        prefix = [*namespace, "sh", "-c", remount, "sh", str(folder)]
        if shutil.which("unshare") and not _writable(prefix, folder):
            try:
                subprocess.run([*prefix, "true"], check=True, capture_output=True, timeout=HANG_GUARD_S)
            except subprocess.CalledProcessError:
                continue
            return prefix
    pytest.skip("cannot make a folder read-only for root here (no mount namespace)")


def writable_again(folder: Path) -> None:
    for path in [folder, *folder.rglob("*")]:
        path.chmod(path.stat().st_mode | 0o200)


def command(prefix: list[str], env: dict, cwd: Path) -> dict:
    proc = subprocess.run([*prefix, sys.executable, "-c", COMMAND], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=HANG_GUARD_S)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def indexes(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob("*.nbi")) if folder.is_dir() else []


@pytest.mark.parametrize("setup", ["cache_dir", "in_tree", "read_only"])
def test_the_first_command_compiles_once_and_later_ones_load_numbas_cache(tmp_path, setup):
    """NUMBA_CACHE_DIR set: numba caches in ``<dir>/sim_<sha1 of the source's folder>``; a writable
    install: in ``__pycache__`` beside the source; a read-only one: in numba's user-wide folder,
    ``$XDG_CACHE_HOME/numba/sim_<sha1>``. In each, the first command finds MODULE pending, compiles
    it once (numba: one miss) with one line saying so, and then finds nothing pending; the next
    command finds nothing pending, prints nothing and loads the cache (numba: one hit, no miss).
    The check's fallback without numba's internals (accel._cached_by_hand) finds the same index."""
    package = _copy_package(tmp_path / "install")
    sim = package / "soadwa_cli" / "sim"
    user_wide = tmp_path / "xdg" / "numba" / numba_subfolder(sim)
    cache_dir = tmp_path / "numba_cache" if setup == "cache_dir" else None
    expected = {"cache_dir": tmp_path / "numba_cache" / numba_subfolder(sim), "in_tree": sim / "__pycache__",
                "read_only": user_wide}[setup]
    prefix = read_only(package) if setup == "read_only" else []
    env = _env(tmp_path, package, cache_dir)
    try:
        first = command(prefix, env, tmp_path)
        second = command(prefix, env, tmp_path)
    finally:
        writable_again(package)
    assert first["file"] == str(sim / "tiny_cache_kernel.py")  # the copy, not this worktree
    assert first["cache_path"] == second["cache_path"] == str(expected)
    assert (first["pending"], first["compiled"], first["pending_after"], first["again"]) == (True, True, False, False)
    assert len(first["lines"]) == 1 and first["lines"][0].startswith("compiling soadwa's kernels")
    assert (first["misses"], first["hits"]) == (1, 0)
    assert (second["pending"], second["compiled"], second["lines"]) == (False, False, [])
    assert (second["misses"], second["hits"]) == (0, 1)
    assert first["by_hand"] and second["by_hand"]  # the fallback finds what numba wrote
    assert any(name.startswith("tiny_cache_kernel.grid_dijkstra-") for name in indexes(expected))
    for other in {sim / "__pycache__", user_wide} - {expected}:  # numba's first willing locator only
        assert indexes(other) == [], other


# A later command in full: `soadwa run` (one worker: its trials in this interpreter, every kernel
# loaded before the first), then what numba did for each kernel of every kernel module.
LATER_COMMAND = """
import contextlib, io, json, sys
from numba.core.registry import CPUDispatcher
from soadwa_cli import accel
from soadwa_cli.cli import main

err = io.StringIO()
with contextlib.redirect_stderr(err):
    try:
        main(sys.argv[1:])
    except SystemExit as exc:
        code = exc.code
stats = {m: [(sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values()))
             for d in vars(sys.modules[m]).values() if isinstance(d, CPUDispatcher)]
         for m in accel.KERNEL_MODULES if m in sys.modules}  # nav2's kernels load only for configs that use them
print(json.dumps({"code": code, "stderr": err.getvalue(), "stats": stats, "pending": accel.compile_pending()}))
"""


def test_a_later_soadwa_run_compiles_no_kernel_and_says_nothing(tmp_path):
    """Every kernel of this package, compiled by the test session's warm-up (conftest: the first
    command) into the cache numba picks here: a later `soadwa run`, in a fresh interpreter, finds
    nothing pending, prints no compile line, and numba loads the kernels it calls from the cache
    (hits) and compiles none (no miss in any kernel of any kernel module)."""
    from soadwa_cli import accel

    if not accel.numba_available():
        pytest.skip("SOADWA_REFERENCE=1: no kernels")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    env["PYTHONPATH"] = str(ROOT)
    args = ["run", "table3_ablation_astar", "--trials", "1", "--workers", "1", "--out", str(tmp_path / "r")]
    proc = subprocess.run([sys.executable, "-c", LATER_COMMAND, *args], capture_output=True, text=True, env=env,
                          cwd=tmp_path, timeout=HANG_GUARD_S)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["code"] in (0, None), out["stderr"]
    assert "compiling" not in out["stderr"] and not out["pending"]
    # nav2's planners' kernels (warm-up group nav2) load only for a config that uses them
    nav2 = {m for m in accel.KERNEL_MODULES if m.rpartition(".")[2] in
            ("navfn_kernel", "theta_star_kernel", "rpp_kernel", "dwb_kernel", "mppi_kernel")}
    assert len(nav2) == 5 and sorted(out["stats"]) == sorted(set(accel.KERNEL_MODULES) - nav2)
    for module, counts in out["stats"].items():
        assert sum(m for _, m in counts) == 0, module
    assert sum(h for counts in out["stats"].values() for h, _ in counts) >= len(out["stats"])


# Two kernels in two files, as the closed loop calls the DWA step: the caller's machine code holds
# the callee's. numba keys each cached function by its own file alone (kernel_cache: the whole set).
CALLEE = "from soadwa_cli.kernel_cache import njit\n\n\n@njit(cache=True)\ndef value():\n    return {}\n"
CALLER = """\
from soadwa_cli.kernel_cache import njit
from soadwa_cli.sim.tiny_callee_kernel import value


@njit(cache=True)
def call():
    return value()
"""
CALL = """
import json
from soadwa_cli.sim import tiny_caller_kernel as k
got = k.call()
print(json.dumps({"value": got, "hits": sum(k.call.stats.cache_hits.values()),
                  "misses": sum(k.call.stats.cache_misses.values())}))
"""


def test_a_changed_kernel_recompiles_the_kernels_of_other_files_that_call_it(tmp_path):
    """A caller in one file, its callee in another, both cached: after the callee's file changes,
    a fresh interpreter runs the new callee through the caller (numba alone would load the caller's
    old machine code, whose file did not change, and return the old value). An unchanged package
    loads both from the cache."""
    package = _copy_package(tmp_path / "install")
    sim = package / "soadwa_cli" / "sim"
    (sim / "tiny_caller_kernel.py").write_text(CALLER)
    env = _env(tmp_path, package, None)

    def call() -> dict:
        proc = subprocess.run([sys.executable, "-c", CALL], capture_output=True, text=True, env=env, cwd=tmp_path,
                              timeout=HANG_GUARD_S)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout.strip().splitlines()[-1])

    (sim / "tiny_callee_kernel.py").write_text(CALLEE.format(1))
    assert call() == {"value": 1, "hits": 0, "misses": 1}
    assert call() == {"value": 1, "hits": 1, "misses": 0}
    (sim / "tiny_callee_kernel.py").write_text(CALLEE.format(2))
    assert call() == {"value": 2, "hits": 0, "misses": 1}
    assert call() == {"value": 2, "hits": 1, "misses": 0}
