"""Signals and resume, through the installed `soadwa` console script.

* SIGINT to a running `soadwa run` exits 130 with the "interrupted: N of M trials done; resume
  with: ..." line, and no process of that run is left in the process table;
* SIGTERM exits 143 the same way, and a --resume with another seed is refused, the checkpoint kept;
* SIGKILL of the parent leaves no worker alive after a few seconds;
* a run stopped mid-way (by SIGINT, or by SIGKILL) and resumed gives the same trials.csv and
  trajectories.npz as an uninterrupted run.

The run: table1_random_astar, 6 trials per scenario (12 trials of about 0.15 s each), 2 workers;
the signal is sent once the checkpoint holds 2 trials.
"""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from tests.limits import HANG_GUARD_S

from soadwa_cli import api

TRIALS = 6
CONFIG = "table1_random_astar"


# processes that outlive their parent live on; the ones that end, end at once (under a second when
# quiet): a bound far above that, which only a process left alive reaches
GONE_GUARD_S = 60.0


def _start(exe: Path, out: Path, env: dict, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([str(exe), "run", CONFIG, "--trials", str(TRIALS), "--workers", "2", "--out", str(out),
                             *extra], cwd=out.parent, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _checkpoint_trials(out: Path) -> int:
    path = out.parent / f".{out.name}.partial" / ".soadwa" / "checkpoint.jsonl"
    try:
        return path.read_text().count('{"type": "trial"')
    except OSError:
        return 0


def _wait_for_trials(proc: subprocess.Popen, out: Path, n: int, timeout: float = HANG_GUARD_S) -> None:
    t0 = time.monotonic()
    while _checkpoint_trials(out) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "the run did not start"
        time.sleep(0.02)


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat[stat.rindex(")") + 2:].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive_with(marker: str) -> list[int]:
    """Live (not zombie) processes whose command line contains `marker` (the run's --out)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        if marker in cmdline and stat[stat.rindex(")") + 2:].split()[0] not in ("Z", "X"):
            found.append(int(entry.name))
    return found


def _wait_gone(marker: str, timeout: float) -> list[int]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        alive = _alive_with(marker)
        if not alive:
            return []
        time.sleep(0.1)
    return _alive_with(marker)


def _rows_without_timing(path: Path) -> list[list[str]]:
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    keep = [i for i, name in enumerate(rows[0]) if not name.endswith("_time_s")]
    return [[row[i] for i in keep] for row in rows]


def _same_results(a: Path, b: Path) -> None:
    assert _rows_without_timing(a / "trials.csv") == _rows_without_timing(b / "trials.csv")
    with np.load(a / "trajectories.npz") as x, np.load(b / "trajectories.npz") as y:
        assert x.files == y.files and x.files
        for key in x.files:
            assert np.array_equal(x[key], y[key]), key


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The uninterrupted run (in-process, 2 workers)."""
    out = tmp_path_factory.mktemp("signals") / "reference"
    api.run_config(CONFIG, trials=TRIALS, workers=2, out=out)
    return out


def _interrupt(exe: Path, out: Path, env: dict, sig: int, code: int) -> int:
    """Start the run, send `sig` once 2 trials are done; check the exit and the message; return
    the number of trials done."""
    proc = _start(exe, out, env)
    _wait_for_trials(proc, out, 2)
    assert _children(proc.pid), "the run has no worker processes"
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=HANG_GUARD_S)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("interrupted: ") and f"of {2 * TRIALS} trials done; resume with: " in last, last
    assert last.endswith(f"soadwa run {CONFIG} --trials {TRIALS} --workers 2 --out {out} --resume"), last
    done = int(last.split()[1])
    assert 2 <= done < 2 * TRIALS
    assert _wait_gone(str(out), GONE_GUARD_S) == []  # neither the parent nor a worker is left
    assert not out.exists()
    assert _checkpoint_trials(out) == done  # every trial the message counts is in the checkpoint
    return done


def test_sigint_stops_the_run_keeps_the_checkpoint_and_resumes(tmp_path, soadwa_exe, cli_env, reference):
    out = tmp_path / "interrupted"
    done = _interrupt(soadwa_exe, out, cli_env, signal.SIGINT, 130)
    again = subprocess.run([str(soadwa_exe), "run", CONFIG, "--trials", str(TRIALS), "--workers", "2", "--out",
                            str(out), "--resume", "--json"], cwd=tmp_path, env=cli_env, capture_output=True,
                           text=True, timeout=HANG_GUARD_S)
    assert again.returncode == 0, again.stderr
    summary = json.loads(again.stdout)
    assert summary["resumed"] is True and summary["trials_from_checkpoint"] == done
    _same_results(out, reference)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["resume"]["resumed"] and manifest["resume"]["sessions"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]  # no staging folder, no lock file


def test_sigterm_exits_143_and_a_resume_with_another_seed_is_refused(tmp_path, soadwa_exe, cli_env):
    out = tmp_path / "terminated"
    done = _interrupt(soadwa_exe, out, cli_env, signal.SIGTERM, 143)
    refused = subprocess.run([str(soadwa_exe), "run", CONFIG, "--trials", str(TRIALS), "--seed", "1", "--out",
                              str(out), "--resume"], cwd=tmp_path, env=cli_env, capture_output=True, text=True,
                             timeout=HANG_GUARD_S)
    assert refused.returncode == 2
    lines = refused.stderr.strip().splitlines()
    assert len(lines) == 1 and "different config or seed" in lines[0] and "seed 2025 there, 1 now" in lines[0], lines
    assert _checkpoint_trials(out) == done  # the checkpoint is kept
    assert not out.exists()


def test_sigkill_of_the_parent_leaves_no_worker_and_the_run_resumes(tmp_path, soadwa_exe, cli_env, reference):
    out = tmp_path / "killed"
    proc = _start(soadwa_exe, out, cli_env)
    _wait_for_trials(proc, out, 2)
    workers = _children(proc.pid)
    assert workers
    proc.kill()
    proc.communicate(timeout=HANG_GUARD_S)
    assert _wait_gone(str(out), GONE_GUARD_S) == [], "workers outlived their parent"
    again = subprocess.run([str(soadwa_exe), "run", CONFIG, "--trials", str(TRIALS), "--workers", "2", "--out",
                            str(out), "--resume"], cwd=tmp_path, env=cli_env, capture_output=True, text=True,
                           timeout=HANG_GUARD_S)
    assert again.returncode == 0, again.stderr
    _same_results(out, reference)
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


def test_an_interrupt_while_the_results_are_written_counts_every_trial_and_resumes(tmp_path, monkeypatch, reference):
    """A signal after the last trial, while the tables are written: the interrupt says every trial
    is done (so the CLI prints the resume line), and the resume writes the same results."""
    from soadwa_cli.analysis import runs
    from soadwa_cli.errors import Interrupted

    out = tmp_path / "late"

    def interrupted(*args, **kwargs):
        raise Interrupted(signal.SIGTERM)

    monkeypatch.setattr(runs, "write_results", interrupted)
    with pytest.raises(Interrupted) as info:
        api.run_config(CONFIG, trials=TRIALS, workers=1, out=out)
    assert (info.value.done, info.value.total, info.value.signum) == (2 * TRIALS, 2 * TRIALS, signal.SIGTERM)
    assert info.value.checkpoint and not out.exists()
    monkeypatch.undo()
    api.run_config(CONFIG, trials=TRIALS, workers=1, out=out, resume=True)
    _same_results(out, reference)
