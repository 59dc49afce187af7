"""Worker processes run their BLAS libraries with one thread (soadwa_cli.threads), those loaded
before the worker started (numpy's) and those loaded in a task (scipy's own OpenBLAS)."""

from __future__ import annotations

import os

from soadwa_cli.experiments.runner import make_executor, stop_executor
from tests.limits import HANG_GUARD_S


def _blas_threads() -> tuple[int, list[int]]:
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401  (scipy bundles a second OpenBLAS, loaded here)
    from threadpoolctl import threadpool_info

    return os.getpid(), [info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"]


def test_worker_processes_run_one_blas_thread():
    pool = make_executor(2)
    try:
        results = [f.result(timeout=HANG_GUARD_S) for f in [pool.submit(_blas_threads) for _ in range(4)]]
    finally:
        stop_executor(pool)
    pids = {pid for pid, _ in results}
    assert os.getpid() not in pids  # the tasks ran in worker processes
    for _, threads in results:
        assert threads and all(n == 1 for n in threads), threads


def test_limit_blas_threads_in_this_process_is_kept(monkeypatch):
    from threadpoolctl import threadpool_info, threadpool_limits

    from soadwa_cli.threads import BLAS_ENV_VARS, limit_blas_threads

    for name in BLAS_ENV_VARS:
        monkeypatch.setenv(name, os.environ.get(name, ""))  # restored after the test
    before = threadpool_limits(limits=None, user_api="blas")  # records the limits to restore
    try:
        limit_blas_threads()
        assert all(info["num_threads"] == 1 for info in threadpool_info() if info["user_api"] == "blas")
        assert all(os.environ[name] == "1" for name in BLAS_ENV_VARS)
    finally:
        before.restore_original_limits()
