"""The contract between a compiled kernel and its numpy reference, as the tests check it (stated in
:mod:`soadwa_cli.accel` and in the user guide, "Compiled kernels and their references"):

* discrete results are equal: decisions, counts, statuses, cells, indices, outcomes;
* a float made only of IEEE 754 arithmetic (+ - * / sqrt, min / max, comparisons) in the
  reference's order is the same float on every CPU: these operations are correctly rounded, and
  neither numba nor numpy's loops fuse them;
* a float that passes through sin, cos, atan2, asin, exp, hypot, ... may differ: numba calls the C
  library's functions, while numpy may dispatch to its own SIMD versions (AVX-512 on x86-64), 1 ulp
  apart on a few percent of the values. Such floats agree within :data:`FLOAT_RTOL` of their size or
  :data:`FLOAT_ATOL` in their unit, whichever is larger (:func:`assert_floats_agree`).

The bound: 1 ulp of a function's result is a relative 1.1e-16; an episode's position adds such an
error once per step (1e-13 m after 1000 steps); a discrete curvature divides the error of a heading
difference (a few ulp of pi, 2e-15 rad) by a mean segment of at least 1 mm (2e-12 / m). 1e-12
relative and 1e-9 absolute leave a margin of 100 and more over all of these, and are far below
anything a decision or a table rests on (a nanometre, a nanoradian).
"""

from __future__ import annotations

import numpy as np

FLOAT_RTOL = 1e-12
FLOAT_ATOL = 1e-9


def floats_agree(got, ref) -> bool:
    """Same shape, the same infinities and NaNs, and every finite value within the bound."""
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    return got.shape == ref.shape and bool(np.allclose(got, ref, rtol=FLOAT_RTOL, atol=FLOAT_ATOL, equal_nan=True))


def assert_floats_agree(got, ref, what: str = "") -> None:
    """Fail naming `what` and the largest deviation where :func:`floats_agree` does not hold."""
    if floats_agree(got, ref):
        return
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    if got.shape != ref.shape:
        raise AssertionError(f"{what}: shape {got.shape} against the reference's {ref.shape}")
    dev = np.abs(got - ref)
    i = np.unravel_index(int(np.nanargmax(np.where(np.isnan(dev), np.inf, dev))), dev.shape)
    raise AssertionError(f"{what}: {got[i]!r} against the reference's {ref[i]!r} at {i} (bound: relative "
                         f"{FLOAT_RTOL} or absolute {FLOAT_ATOL})")


def ulps_apart(a, b) -> np.ndarray:
    """How many units in the last place separate a and b elementwise (float64)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return np.abs(a - b) / np.spacing(np.maximum(np.abs(a), np.abs(b)))


def numpy_dispatch_in_use() -> list[str]:
    """numpy's SIMD dispatch targets that this CPU has and ``NPY_DISABLE_CPU_FEATURES`` left on."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
