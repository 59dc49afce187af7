"""Limits of the tests: a memory cap for test modules that build maps, fields or crowds (a runaway
test fails alone, MemoryError, instead of taking the shared machine down), and the one time limit
a test puts on a process or a wait."""

from __future__ import annotations

import resource
from contextlib import contextmanager

# A hang guard, never a speed check: a process or a wait of a test that takes longer has hung. Far
# above what any of them takes at a load of 8 on 2 cores; speed is measured by `soadwa bench`.
HANG_GUARD_S = 600


@contextmanager
def capped_address_space(cap_bytes: int):
    """RLIMIT_AS at `cap_bytes` (never above the hard limit) while the block runs, then as it was."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (cap_bytes if hard == resource.RLIM_INFINITY else min(cap_bytes, hard),
                                            hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
