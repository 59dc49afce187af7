"""Where trials run: the bounded submission window, a real Dask LocalCluster giving the same
trials as a local run (library and CLI), checkpoint and resume under Dask, the manifest's record
of the executor, and the one-line refusals (a missing extra, bad options)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import threading
import time
from concurrent.futures import Executor, ThreadPoolExecutor
from pathlib import Path

import pandas as pd
import pytest

from tests.limits import HANG_GUARD_S

from soadwa_cli import api
from soadwa_cli.errors import InputError, Interrupted
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.executors import iter_results, open_executor, signals_noted
from soadwa_cli.experiments.runner import TIMING_COLUMNS, run_experiment
from cli_in_process import main_in_process as _main

CLOSED_LOOP = """\
name: exec_test
trials: 3
base_seed: 21
algorithms: [improved_astar, soa_dwa]
scenarios:
  - {name: small_random, kind: static_known, map: {random: {width: 12, height: 12, obstacles: 20}},
     start: [0, 0], goal: [11, 11]}
  - {name: s1_unknown, kind: static_unknown, map: {file: scenario1}, start: [0, 0], goal: [29, 29],
     unknown_obstacles: [[10, 12, 11, 13]]}
"""




class CountingExecutor(Executor):
    """A thread pool that records the largest number of submitted, unfinished tasks."""

    def __init__(self, workers: int = 2):
        self.pool = ThreadPoolExecutor(workers)
        self.lock = threading.Lock()
        self.open = 0
        self.peak = 0
        self.submitted = 0

    def submit(self, fn, *args, **kwargs):
        with self.lock:
            self.open += 1
            self.submitted += 1
            self.peak = max(self.peak, self.open)
        fut = self.pool.submit(fn, *args, **kwargs)

        def done(_):
            with self.lock:
                self.open -= 1

        fut.add_done_callback(done)
        return fut

    def shutdown(self, wait=True, **kwargs):
        self.pool.shutdown(wait=wait)


def test_iter_results_keeps_a_bounded_window():
    ex = CountingExecutor(3)
    out = sorted(iter_results(ex, pow, ((i, 2) for i in range(500)), max_in_flight=8))
    ex.shutdown()
    assert out == sorted(i * i for i in range(500)) and ex.submitted == 500 and ex.peak <= 8


def test_iter_results_cancels_what_has_not_started_when_the_caller_stops():
    ex = CountingExecutor(1)
    gen = iter_results(ex, pow, ((i, 2) for i in range(1000)), max_in_flight=4)
    next(gen)
    gen.close()
    ex.shutdown()
    assert ex.submitted <= 6  # never the whole list


class _Stop(Exception):
    pass


def _raise_stop(signum, frame):
    raise _Stop(signum)


def test_a_signal_while_trials_run_is_noted_and_handled_where_it_is_safe():
    old = signal.signal(signal.SIGTERM, _raise_stop)
    try:
        with signals_noted() as signals:
            signal.raise_signal(signal.SIGTERM)  # no exception here, in the middle of a wait
            assert signals.noted == signal.SIGTERM
            with pytest.raises(_Stop):
                signals.hand_on()
            assert signal.getsignal(signal.SIGTERM) is _raise_stop
        with pytest.raises(_Stop):  # a second signal is handed on at once
            with signals_noted():
                signal.raise_signal(signal.SIGTERM)
                signal.raise_signal(signal.SIGTERM)
        with pytest.raises(_Stop):  # one noted as the block ends is handled then
            with signals_noted():
                signal.raise_signal(signal.SIGTERM)
        assert signal.getsignal(signal.SIGTERM) is _raise_stop
    finally:
        signal.signal(signal.SIGTERM, old)


def test_iter_results_hands_a_signal_on_between_two_waits():
    ex = CountingExecutor(1)
    old = signal.signal(signal.SIGTERM, _raise_stop)
    got = []
    try:
        with pytest.raises(_Stop):
            for value in iter_results(ex, time.sleep, ((0.05,) for _ in range(100)), max_in_flight=2):
                got.append(value)
                if len(got) == 3:
                    signal.raise_signal(signal.SIGTERM)  # while the caller holds a result
        assert len(got) == 3  # handled before the next result was given
    finally:
        signal.signal(signal.SIGTERM, old)
        ex.shutdown()


def test_stopping_a_pool_whose_worker_died_in_the_middle_of_a_result_does_not_hang():
    """A worker killed while it writes a result leaves half a message in the result pipe; the
    stop must still end (in a subprocess, so that a regression fails instead of hanging)."""
    script = textwrap.dedent("""\
        import struct
        from concurrent.futures import ProcessPoolExecutor
        from soadwa_cli.experiments.runner import stop_executor
        pool = ProcessPoolExecutor(max_workers=1)
        assert pool.submit(abs, -1).result() == 1
        pool._result_queue._writer._send(struct.pack("!i", 10000) + b"x" * 100)  # half a message
        stop_executor(pool, now=True)
        print("stopped")
        """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=HANG_GUARD_S)
    assert done.returncode == 0 and done.stdout.strip() == "stopped", done.stderr


def test_a_pool_holding_cancelled_work_drops_it_before_its_workers_are_killed():
    """Killing a pool's workers while it holds work the caller cancelled made the pool's manager
    thread raise InvalidStateError on Python 3.11 (a traceback on stderr, its clean-up undone):
    stop_executor kills them only once the pool has dropped the cancelled work."""
    script = textwrap.dedent("""\
        import time
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing.process import BaseProcess
        from soadwa_cli.experiments.runner import stop_executor
        pool = ProcessPoolExecutor(max_workers=1)
        assert pool.submit(abs, -1).result() == 1
        futures = [pool.submit(time.sleep, 5) for _ in range(6)]
        time.sleep(0.5)
        assert sum(f.cancel() for f in futures) >= 3  # those not yet handed to the worker
        manager, terminate, held = pool._executor_manager_thread, BaseProcess.terminate, []

        def spy(process):
            held.append(sum(i.future.cancelled() for i in list(manager.pending_work_items.values())))
            terminate(process)

        BaseProcess.terminate = spy
        stop_executor(pool, now=True)
        print(held[0])  # at our kill (the broken pool then kills its workers again)
        """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=HANG_GUARD_S)
    assert done.returncode == 0 and done.stdout.strip() == "0", (done.stdout, done.stderr)
    assert "Traceback" not in done.stderr, done.stderr


@pytest.fixture(scope="module")
def closed_loop_config(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("executors") / "exec.yaml"
    path.write_text(CLOSED_LOOP)
    return path


@pytest.fixture(scope="module")
def local_run(closed_loop_config, tmp_path_factory):
    return api.run_config(closed_loop_config, workers=1, out=tmp_path_factory.mktemp("local") / "res")


def test_the_runner_submits_in_chunks(closed_loop_config, local_run):
    cfg = load_config(closed_loop_config)
    ex = CountingExecutor(2)
    run = run_experiment(cfg, executor=ex, workers=1)  # 4 per worker in flight
    ex.shutdown()
    assert ex.submitted == 6 and ex.peak <= 4
    pd.testing.assert_frame_equal(run.trials.drop(columns=TIMING_COLUMNS),
                                  local_run[0].trials.drop(columns=TIMING_COLUMNS))


@pytest.fixture(scope="module")
def dask_executor():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None,
                                  silence_logs=50) as cluster, distributed.Client(cluster) as client:
        yield client.get_executor(pure=False)


def test_dask_local_cluster_gives_the_same_trials(closed_loop_config, local_run, dask_executor, tmp_path):
    run, folder = api.run_config(closed_loop_config, workers=2, executor=dask_executor, out=tmp_path / "dask")
    local, local_folder = local_run
    pd.testing.assert_frame_equal(run.trials.drop(columns=TIMING_COLUMNS), local.trials.drop(columns=TIMING_COLUMNS))
    a = pd.read_csv(folder / "trials.csv").drop(columns=TIMING_COLUMNS)
    b = pd.read_csv(local_folder / "trials.csv").drop(columns=TIMING_COLUMNS)
    pd.testing.assert_frame_equal(a, b)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["executor"]["kind"] == "dask" and manifest["executor"]["workers"] == 2
    assert manifest["executor"]["scheduler"].startswith(("inproc://", "tcp://"))
    assert json.loads((local_folder / "manifest.json").read_text())["executor"] == {
        "kind": "local", "workers": 1, "pool": "in-process"}


def test_checkpoint_and_resume_under_dask(closed_loop_config, local_run, dask_executor, tmp_path):
    out = tmp_path / "resumed"
    seen = []

    def stop_after_two(done, total):
        seen.append(done)
        if done >= 2:
            raise Interrupted(2)

    with pytest.raises(Interrupted) as info:
        api.run_config(closed_loop_config, workers=2, executor=dask_executor, out=out, progress=stop_after_two)
    assert info.value.done >= 2 and not out.exists()
    run, folder = api.run_config(closed_loop_config, workers=2, executor=dask_executor, out=out, resume=True)
    pd.testing.assert_frame_equal(run.trials.drop(columns=TIMING_COLUMNS),
                                  local_run[0].trials.drop(columns=TIMING_COLUMNS))
    resume = json.loads((folder / "manifest.json").read_text())["resume"]
    assert resume["resumed"] and resume["trials_from_checkpoint"] >= 2
    assert resume["trials_from_checkpoint"] + resume["trials_run_now"] == 6
    # the executor passed in is still usable: soadwa cancelled its own futures and left it alone
    assert dask_executor.submit(pow, 2, 5).result() == 32


def test_cli_dask_local_cluster_of_processes(small_config, run_cli, tmp_path):
    """`--executor dask` starts a LocalCluster of --workers processes (global planners only, so
    that the time goes to the cluster, not to the trials)."""
    pytest.importorskip("distributed")
    rc, out, err = run_cli("run", small_config, "--executor", "dask", "--workers", "2", "--trials", "2", "--out",
                           tmp_path / "cli_dask", "--json")
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["executor"]["kind"] == "dask" and summary["executor"]["cluster"] == "LocalCluster"
    assert summary["workers"] == 2
    local, _ = api.run_config(small_config, trials=2, workers=1, out=tmp_path / "local")
    a = pd.read_csv(tmp_path / "cli_dask" / "trials.csv").drop(columns=TIMING_COLUMNS)
    pd.testing.assert_frame_equal(a, pd.read_csv(tmp_path / "local" / "trials.csv").drop(columns=TIMING_COLUMNS))


def test_missing_dask_extra_is_one_line(closed_loop_config, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` raises ImportError
    with pytest.raises(InputError, match=r"pip install 'soadwa\[cluster\]'"):
        with open_executor("dask", 2):
            pass
    rc, out, err = _main(["run", str(closed_loop_config), "--executor", "dask", "--out", str(tmp_path / "x")])
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err == "error: --executor dask: Dask is not installed; install the cluster extra: " \
                  "pip install 'soadwa[cluster]'\n"
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("args, words", [
    (["--executor", "spark"], "--executor: expected one of local, dask, got 'spark'"),
    (["--scheduler", "tcp://127.0.0.1:8786"], "--scheduler: needs --executor dask"),
    (["--executor", "dask", "--workers", "0"], "--workers: must be at least 1, got 0"),
])
def test_bad_executor_options(closed_loop_config, tmp_path, args, words):
    rc, out, err = _main(["run", str(closed_loop_config), "--out", str(tmp_path / "x"), *args])
    assert rc == 2 and err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "x").exists()


def test_sweep_on_dask(tmp_path, small_config, dask_executor):
    """A sweep's points all run on the executor given; the same tables as a local sweep."""
    grid = ["global_planner.connectivity=4,8"]
    dask = api.run_sweep(small_config, grid, out=tmp_path / "d", executor=dask_executor, workers=2, trials=2,
                         figures=False)
    local = api.run_sweep(small_config, grid, out=tmp_path / "l", workers=1, trials=2, figures=False)
    pd.testing.assert_frame_equal(dask.table.drop(columns=TIMING_COLUMNS), local.table.drop(columns=TIMING_COLUMNS))
    manifest = json.loads((tmp_path / "d" / "manifest.json").read_text())
    assert manifest["executor"]["kind"] == "dask"
    point = json.loads((tmp_path / "d" / dask.points[0]["name"] / "manifest.json").read_text())
    assert point["executor"]["kind"] == "dask"
