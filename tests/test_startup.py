"""The light commands start fast: `soadwa --version`, `--help`, `configs`, `algorithms` and
`maps info FILE` import neither pandas, scipy, matplotlib nor numba (each checked in a fresh
interpreter, which lists the modules loaded when the command has run)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.limits import HANG_GUARD_S

HEAVY = ("pandas", "scipy", "matplotlib", "numba")
ROOT = Path(__file__).resolve().parents[1]

# Run the CLI's main in a fresh interpreter; at exit, print the top-level modules loaded as JSON
# on the last line of stderr (stdout is the command's).
PROBE = """
import atexit, json, sys
atexit.register(lambda: sys.stderr.write("\\n" + json.dumps(sorted({m.split('.')[0] for m in sys.modules})) + "\\n"))
from soadwa_cli.cli import main
main(sys.argv[1:])
"""


def _modules_after(*args: str, preload: str = "") -> tuple[int, set[str], str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-c", preload + PROBE, *args], capture_output=True, text=True,
                          timeout=HANG_GUARD_S, env=env, cwd=ROOT)
    return proc.returncode, set(json.loads(proc.stderr.strip().splitlines()[-1])), proc.stdout


@pytest.mark.parametrize("args, shows", [
    (("--version",), "soadwa "),
    (("--help",), "configs"),
    (("configs",), "table5_soa_dwa"),
    (("algorithms",), "soa_dwa"),
    (("maps", "info", "scenario1"), "size: "),
    (("maps", "info", "maps/movingai/arena.map"), "size: "),
    (("maps", "info", "scenario1", "--json"), '"width"'),
])
def test_light_commands_import_no_heavy_library(args, shows):
    code, modules, out = _modules_after(*args)
    assert code == 0 and shows in out
    assert "soadwa_cli" in modules
    assert not modules & set(HEAVY), sorted(modules & set(HEAVY))


def test_the_probe_sees_heavy_imports():
    """The check can fail: a library loaded before the command is listed."""
    code, modules, _ = _modules_after("--version", preload="import pandas\n")
    assert code == 0 and "pandas" in modules


def test_the_installed_console_script_runs_with_its_bundled_data(soadwa_exe, tmp_path):
    """The other CLI tests run this checkout's code (conftest's PYTHONPATH); here the installed copy
    runs on its own, from a folder outside the checkout: its configs and maps came with it."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for args, shows in ((("configs",), "table5_soa_dwa"), (("maps", "info", "scenario1"), "size: 30 x 30")):
        proc = subprocess.run([str(soadwa_exe), *args], capture_output=True, text=True, timeout=HANG_GUARD_S,
                              env=env, cwd=tmp_path)
        assert proc.returncode == 0 and shows in proc.stdout, proc.stderr
