"""A memory cap for test modules that build maps, fields or crowds: a runaway test fails alone
(MemoryError) instead of taking the shared machine down."""

from __future__ import annotations

import resource
from contextlib import contextmanager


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
