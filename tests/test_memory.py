"""The memory estimate (soadwa_cli.memory) against the peaks measured in fresh processes: for
`plan` and `simulate` on a bundled map and two office-like maps at 0.05 m (300 x 300, with the
pure-Python A*, and 600 x 600, with the kernels), the estimate of the process is never below its
peak resident size and at most twice it; the estimate follows the code path that will run; and a
run that still runs out of memory says so in one line and exits 2.

Each measured command runs in its own interpreter, capped with RLIMIT_AS and a timeout, after a
warm-up run that loads (or, on a fresh checkout, compiles) the kernels, so that compilation is not
measured."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.limits import HANG_GUARD_S

from soadwa_cli import memory

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").is_file(), reason="reads VmHWM from /proc")

ROOT = Path(__file__).resolve().parents[1]
CAP_BYTES = 3 * 1024 ** 3  # RLIMIT_AS of each measured process

# Runs the CLI in a fresh interpreter capped at CAP_BYTES; prints the exit status and the peak
# resident size (KiB) as JSON on the last line of stderr. The peak is VmHWM, this program's own
# high-water mark: getrusage's ru_maxrss would also count the resident size of the process that
# started it (Linux carries it over fork and exec), here pytest's.
PROBE = f"""
import json, resource, sys
resource.setrlimit(resource.RLIMIT_AS, ({CAP_BYTES}, {CAP_BYTES}))
from soadwa_cli.cli import main
try:
    main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
hwm = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
sys.stderr.write("\\n" + json.dumps([code, hwm]) + "\\n")
"""


def office_map(side: int, seed: int = 0) -> np.ndarray:
    """An office floor at 0.05 m: walls of 3 cells every 6 m with 1.2 m doors between the rooms,
    and desks (kept off the doors and out of the rooms of the start and the goal)."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((side, side), bool)
    room, door, t = 120, 24, 3
    desks = np.zeros_like(occ)
    for _ in range(side * side // 4000):
        x, y = rng.integers(t, side - 30, size=2)
        desks[y:y + 12, x:x + 20] = True
    for k in range(room, side - t, room):
        occ[:, k:k + t] = True
        occ[k:k + t, :] = True
    for k in range(room, side - t, room):
        for j in range(0, side, room):
            span = min(room, side - j)  # the last rooms may be narrower
            d = j + int(rng.integers(t + 1, span - door - t))
            occ[d:d + door, k:k + t] = False
            desks[max(d - 40, 0):d + door + 40, max(k - 40, 0):k + t + 40] = False
            d = j + int(rng.integers(t + 1, span - door - t))
            occ[k:k + t, d:d + door] = False
            desks[max(k - 40, 0):k + t + 40, max(d - 40, 0):d + door + 40] = False
    desks[:room, :room] = desks[-room:, -room:] = False  # the rooms of the start and the goal
    occ |= desks
    occ[:t, :] = occ[-t:, :] = occ[:, :t] = occ[:, -t:] = True
    return occ


def _run(args: list[str]) -> tuple[int, int]:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, timeout=HANG_GUARD_S,
                          env=env, cwd=ROOT)
    code, peak_kib = json.loads(proc.stderr.strip().splitlines()[-1])
    return code, peak_kib * 1024


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    folder = tmp_path_factory.mktemp("maps")
    out = {}
    for side in (300, 600):
        path = folder / f"office{side}.npy"
        np.save(path, office_map(side).astype(np.uint8))
        out[side] = path
    # warm-up: load (or compile) the planning and closed-loop kernels once, unmeasured
    _run(["simulate", "--map", str(out[600]), "--resolution", "0.05", "--start", "15,15", "--goal", "584,584"])
    return out


CASES = [("scenario1", 30, 30, 1.0, "0,0", "29,29"), ("office300", 300, 300, 0.05, "15,15", "284,284"),
         ("office600", 600, 600, 0.05, "15,15", "584,584")]


@pytest.mark.parametrize("command", ["plan", "simulate"])
@pytest.mark.parametrize("name, width, height, resolution, start, goal", CASES)
def test_estimate_brackets_the_measured_peak(maps, command, name, width, height, resolution, start, goal):
    where = name if name == "scenario1" else str(maps[width])
    args = [command, "--map", where, "--start", start, "--goal", goal, "--json"]
    if name != "scenario1":
        args += ["--resolution", str(resolution)]
    code, peak = _run(args)
    assert code == 0
    estimate = memory.estimate_map_bytes(width, height, closed_loop=command == "simulate", resolution=resolution)
    assert peak <= estimate <= 2 * peak, (command, name, peak / 2 ** 20, estimate / 2 ** 20)


def test_the_estimate_follows_the_code_path(monkeypatch):
    compiled = memory.estimate_parts(400, 400, closed_loop=True, resolution=0.05)
    compiled_plain = memory.estimate_parts(400, 400, closed_loop=True, resolution=0.05, pruning=False)
    monkeypatch.setenv("SOADWA_REFERENCE", "1")
    reference = memory.estimate_parts(400, 400, closed_loop=True, resolution=0.05)
    reference_plain = memory.estimate_parts(400, 400, closed_loop=True, resolution=0.05, pruning=False)
    assert reference["kernel_code"] == 0 < compiled["kernel_code"]
    # the numpy pruning, the pure-Python A* and scipy's geodesic field need more than their kernels
    assert reference["planning"] > compiled["planning"]
    assert reference_plain["closed_loop"] > compiled_plain["closed_loop"]
    monkeypatch.delenv("SOADWA_REFERENCE")
    plain = memory.estimate_parts(300, 300, resolution=0.05, pruning=False)
    assert plain["planning"] == memory.estimate_parts(300, 300, resolution=0.05)["planning"]  # pruning kernels: small
    monkeypatch.setenv("SOADWA_REFERENCE", "1")
    small_plain = memory.estimate_parts(100, 100, resolution=0.05, pruning=False)
    small = memory.estimate_parts(100, 100, resolution=0.05)
    assert small["planning"] > small_plain["planning"]  # the numpy pruning reference
    monkeypatch.delenv("SOADWA_REFERENCE")
    # nav2's warehouse map at 0.03 m and a 2000 x 2000 office at 0.05 m: tiled fields, under 1 GB
    for width, height, res in ((1006, 1674, 0.03), (2000, 2000, 0.05)):
        assert memory.estimate_map_bytes(width, height, closed_loop=True, resolution=res) < 1024 ** 3
    # the same cells at 1 m: 20 x 20 sub-cells each, the tiles of a longer route
    assert memory.estimate_map_bytes(1006, 1674, closed_loop=True, resolution=1.0) > \
        memory.estimate_map_bytes(1006, 1674, closed_loop=True, resolution=0.03)


def test_running_out_of_memory_is_one_line_and_exit_2(monkeypatch):
    from soadwa_cli import api
    from tests.cli_in_process import main_in_process

    def exhausted(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(api, "plan_once", exhausted)
    code, out, err = main_in_process(["plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29"])
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: out of memory")
