"""One BLAS thread per worker process.

soadwa runs one trial per worker process and as many workers as cores; a BLAS library that also
starts a thread per core in every worker oversubscribes the machine (workers x cores threads
competing for the cores) for no gain on the small matrices of a trial.
"""

from __future__ import annotations

import os

#: The variables the BLAS and OpenMP runtimes read when they load.
BLAS_ENV_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                 "VECLIB_MAXIMUM_THREADS")


def limit_blas_threads(n: int = 1) -> None:
    """Limit this process's BLAS libraries to `n` threads: those already loaded through
    threadpoolctl (numpy's OpenBLAS in a forked worker), those loaded later (scipy's own OpenBLAS
    is loaded with scipy.linalg) through the environment variables they read at load time.
    Meant for worker processes: the limit stays for the life of the process."""
    for name in BLAS_ENV_VARS:
        os.environ[name] = str(n)
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=n, user_api="blas")  # kept, not used as a context: never restored
