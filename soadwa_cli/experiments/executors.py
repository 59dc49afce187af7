"""Where trials run: the local process pool, or a Dask cluster (``--executor local|dask``).

* ``local`` (the default): soadwa's own process pool of ``--workers`` processes (in-process for
  one worker), whose workers watch their parent (see :mod:`soadwa_cli.experiments.runner`).
* ``dask``: a Dask ``distributed`` cluster. With ``--scheduler ADDRESS`` soadwa connects to a
  running scheduler (started by hand, by dask-jobqueue on SLURM/PBS, by dask-kubernetes, ...);
  without it, it starts a ``LocalCluster`` of ``--workers`` single-threaded worker processes and
  closes it at the end. With a scheduler, ``--workers N`` waits (up to two minutes) until N
  workers have joined; the run then uses every worker the cluster has. Dask is the optional extra ``soadwa[cluster]``; every worker needs the
  same soadwa installed (checked when soadwa connects: its version on every worker must equal
  ours), and any planner plugin the config uses.

Whatever runs them, a trial is the same pure function of (config, scenario, trial), so the
results are the same (timing columns aside). Trials are submitted through
:func:`iter_results`, which keeps a bounded number of them in flight
(:data:`IN_FLIGHT_PER_WORKER` per worker) and submits the next as one finishes: a run of
100,000 trials never holds 100,000 futures. While it waits, SIGINT and SIGTERM are only noted,
and are handed to their own handlers between two waits (see :class:`signals_noted`): an exception
raised by a handler inside ``concurrent.futures.wait`` could leave a future's lock held, and the
pool's shutdown would then wait for it forever.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator

from soadwa_cli.errors import InputError, short

EXECUTOR_KINDS = ("local", "dask")
IN_FLIGHT_PER_WORKER = 4
CLUSTER_EXTRA = "pip install 'soadwa[cluster]'"
CONNECT_TIMEOUT_S = 20
WAIT_FOR_WORKERS_S = 120


class InProcessExecutor(Executor):
    """Runs each task at submit time in this process (workers=1, and easy debugging)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except Exception as exc:  # delivered through the future, like a pool would (not interrupts)
            fut.set_exception(exc)
        return fut


def default_workers() -> int:
    """The CPUs this process may run on (at least 1)."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


def in_flight_limit(workers: int | None) -> int:
    """How many trials may be submitted and unfinished at once."""
    return max(1, IN_FLIGHT_PER_WORKER * max(1, int(workers or 1)))


WAIT_SLICE_S = 0.25  # how long a signal may wait to be handed on while trials run


class signals_noted:
    """For the length of a block, in the main thread: SIGINT and SIGTERM are noted, not handled.

    :meth:`hand_on` (called where it is safe to stop) restores the previous handlers and raises
    the noted signal again, so it is handled then exactly as it would have been (the CLI's
    handler raises Interrupted; Python's default raises KeyboardInterrupt). A second signal while
    one is noted is handed on at once. Signals that are ignored, or handled outside Python, are
    left alone, as is everything outside the main thread.
    """

    def __init__(self) -> None:
        self.noted: int | None = None
        self._previous: dict = {}

    def __enter__(self) -> "signals_noted":
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in (signal.SIGINT, signal.SIGTERM):
            old = signal.getsignal(sig)
            if old is None or old == signal.SIG_IGN:
                continue
            self._previous[sig] = old
            signal.signal(sig, self._note)
        return self

    def _note(self, signum, frame) -> None:
        if self.noted is not None:
            self.hand_on()  # a second signal: no more waiting
        self.noted = signum

    def _restore(self) -> None:
        previous, self._previous = self._previous, {}
        for sig, old in previous.items():
            signal.signal(sig, old)

    def hand_on(self) -> None:
        """Restore the previous handlers; then raise the noted signal, if any, to them."""
        self._restore()
        noted, self.noted = self.noted, None
        if noted is not None:
            signal.raise_signal(noted)

    def __exit__(self, *exc) -> None:
        self.hand_on()  # a signal noted while the block ended is handled as it would have been


def iter_results(executor: Executor, fn: Callable, argsets: Iterable[tuple], max_in_flight: int) -> Iterator[Any]:
    """``fn(*args)`` for every tuple of `argsets`, run on `executor`, yielded as each finishes.

    At most `max_in_flight` calls are submitted and unfinished at any time; the next is submitted
    as one finishes. When the caller stops listening (an error, an interrupt) the calls not yet
    started are cancelled. A SIGINT or SIGTERM that arrives meanwhile is handled between two waits
    (within :data:`WAIT_SLICE_S`), never inside one.
    """
    pending: set = set()
    todo = iter(argsets)
    exhausted = False

    def top_up() -> None:
        nonlocal exhausted
        while not exhausted and len(pending) < max_in_flight:
            try:
                args = next(todo)
            except StopIteration:
                exhausted = True
                return
            pending.add(executor.submit(fn, *args))

    try:
        with signals_noted() as signals:
            top_up()
            while pending:
                done, rest = wait(pending, timeout=WAIT_SLICE_S, return_when=FIRST_COMPLETED)
                if signals.noted is not None:
                    signals.hand_on()
                pending.clear()
                pending.update(rest)
                for fut in done:
                    yield fut.result()
                    if signals.noted is not None:  # noted while the caller held that result
                        signals.hand_on()
                top_up()
    finally:
        for fut in pending:
            fut.cancel()


# ----------------------------------------------------------------------------- sessions


@dataclass
class ExecutorSession:
    """An executor to run trials on, for the length of a ``with open_executor(...)`` block.

    ``executor`` is None for ``local``: the runner then makes (and owns) its process pool.
    ``workers`` is the number of trials that run at once; ``info`` is what the manifest records.
    """

    kind: str
    executor: Executor | None
    workers: int | None
    info: dict = field(default_factory=dict)


def check_executor_options(kind: str, scheduler: str | None, workers: int | None) -> None:
    if kind not in EXECUTOR_KINDS:
        raise InputError(f"--executor: expected one of {', '.join(EXECUTOR_KINDS)}, got {short(kind)}")
    if scheduler is not None and kind != "dask":
        raise InputError("--scheduler: needs --executor dask")
    if scheduler is not None and not scheduler.strip():
        raise InputError("--scheduler: give the scheduler's address, such as tcp://10.0.0.5:8786")
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be at least 1, got {workers}")


def _distributed():
    try:
        import distributed
    except ImportError:
        raise InputError(f"--executor dask: Dask is not installed; install the cluster extra: {CLUSTER_EXTRA}") from None
    return distributed


def _worker_version() -> str:
    """Run on each Dask worker: the soadwa version installed there."""
    import soadwa_cli

    return soadwa_cli.__version__


@contextmanager
def open_executor(kind: str = "local", workers: int | None = None, scheduler: str | None = None,
                  notify: Callable[[str], None] | None = None) -> Iterator[ExecutorSession]:
    """An :class:`ExecutorSession` for ``--executor KIND [--scheduler ADDRESS] [--workers N]``.

    For ``dask`` this starts a LocalCluster (no scheduler given) or connects to one, checks that
    every worker runs our soadwa version, and closes what it opened at the end. Bad options, a
    missing extra or a scheduler that cannot be reached raise :class:`InputError`.
    """
    check_executor_options(kind, scheduler, workers)
    if kind == "local":
        n = default_workers() if workers is None else workers
        yield ExecutorSession("local", None, workers, {"kind": "local", "workers": n})
        return
    distributed = _distributed()
    cluster = None
    try:
        if scheduler is None:
            n = default_workers() if workers is None else workers
            cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                               dashboard_address=None, silence_logs=logging.ERROR,
                                               memory_limit=0)
            client = distributed.Client(cluster, timeout=f"{CONNECT_TIMEOUT_S}s")
        else:
            try:
                client = distributed.Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
            except Exception as exc:
                raise InputError(f"--scheduler {short(scheduler, 80)}: cannot connect ({type(exc).__name__}: "
                                 f"{short(str(exc), 120)})") from None
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise
    try:
        if scheduler is not None:  # wait for --workers workers (default one) to join
            need = max(1, workers or 1)
            try:
                client.wait_for_workers(need, timeout=WAIT_FOR_WORKERS_S)
            except Exception:
                raise InputError(f"--scheduler {short(scheduler, 80)}: fewer than {need} worker(s) joined within "
                                 f"{WAIT_FOR_WORKERS_S} s; start them (dask-jobqueue: cluster.scale) and try "
                                 "again") from None
        threads = sum(client.nthreads().values())
        check_worker_versions(client, scheduler or "LocalCluster")
        from soadwa_cli.threads import limit_blas_threads

        client.run(limit_blas_threads)  # as in the local pool's workers: one BLAS thread each
        info = {"kind": "dask", "scheduler": client.scheduler.address,
                "cluster": "LocalCluster" if cluster is not None else "external", "workers": threads,
                "dask": getattr(distributed, "__version__", None)}
        yield ExecutorSession("dask", client.get_executor(pure=False), threads, info)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def check_worker_versions(client, where: str) -> None:
    """Refuse a cluster on which a worker cannot import soadwa or runs another version of it."""
    from soadwa_cli import __version__

    try:
        versions = client.run(_worker_version)
    except Exception as exc:
        raise InputError(f"--scheduler {short(where, 80)}: a worker cannot run soadwa ({type(exc).__name__}: "
                         f"{short(str(exc), 120)}); install soadwa {__version__} on every worker") from None
    other = {addr: v for addr, v in versions.items() if v != __version__}
    if other:
        addr, v = next(iter(other.items()))
        raise InputError(f"--scheduler {short(where, 80)}: worker {addr} runs soadwa {v}, this is {__version__} "
                         f"({len(other)} of {len(versions)} workers differ); install the same version everywhere")


def describe_executor(executor: Executor | None, workers: int | None) -> dict:
    """What the manifest records about where the trials ran."""
    if executor is None:
        n = default_workers() if workers is None else workers
        return {"kind": "local", "workers": n, "pool": "in-process" if n <= 1 else "processes"}
    if isinstance(executor, InProcessExecutor):
        return {"kind": "local", "workers": 1, "pool": "in-process"}
    from concurrent.futures import ProcessPoolExecutor

    if isinstance(executor, ProcessPoolExecutor):
        return {"kind": "local", "workers": getattr(executor, "_max_workers", workers), "pool": "processes"}
    client = getattr(executor, "_client", None)
    if client is not None and type(executor).__module__.startswith("distributed"):
        try:
            address = client.scheduler.address
            threads = sum(client.nthreads().values())
        except Exception:
            address, threads = None, workers
        cluster = getattr(client, "cluster", None)
        return {"kind": "dask", "scheduler": address, "workers": threads,
                "cluster": type(cluster).__name__ if cluster is not None else "external"}
    return {"kind": "custom", "type": f"{type(executor).__module__}.{type(executor).__qualname__}",
            "workers": workers}
