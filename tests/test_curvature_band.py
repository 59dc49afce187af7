"""The curvature smoother's taut start (curvature_band.py): the kernel against its numpy reference
(tests/contract.py), and what the band is for: a start shorter than the filleted one, with the same
end points, whose samples keep about the clearance target."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.global_planning import curvature_band as cb
from soadwa_cli.global_planning import curvature_params as params
from soadwa_cli.global_planning.astar import astar
from soadwa_cli.global_planning.bench import _corners, block_grid
from soadwa_cli.global_planning.bspline import evaluate
from soadwa_cli.global_planning.curvature_obstacles import ObstacleFinder
from soadwa_cli.global_planning.curvature_start import fillet_start
from soadwa_cli.global_planning.pruning import prune_path
from soadwa_cli.grids.random_maps import random_map
from soadwa_cli.metrics import path_length
from tests.contract import assert_floats_agree

R_MIN = 0.5


def _starts():
    """(grid, filleted start, radius) on random 1 m maps (the finder's near-corner case) and on a
    0.05 m map of 1 m blocks (its window case)."""
    cases = []
    for i in range(4):
        grid = random_map(40, 40, 320, (0, 0), (39, 39), np.random.default_rng([91, i]), clearance=0.3)
        cases.append((grid, (0, 0), (39, 39), 0.3))
    fine = block_grid(60, 1, 0.05)
    cases.append((fine, *_corners(fine, 0.25), 0.25))
    out = []
    for grid, start, goal, radius in cases:
        res = astar(grid, start, goal, 4, blocked=grid.inflated(radius), prefer_straight=True)
        assert res.found
        keys = prune_path(grid, grid.cells_to_world(np.array(res.cells)), radius + 0.05, "shortest")
        P = fillet_start(keys, params.SPACING_PER_RADIUS * R_MIN, R_MIN / params.KAPPA_MARGIN * params.FILLET_FACTOR)
        out.append((grid, P, radius))
    return out


STARTS = _starts()


@pytest.mark.kernel_contract
@pytest.mark.skipif(not accel.numba_available(), reason="numba is not available")
@pytest.mark.parametrize("case", range(len(STARTS)))
@pytest.mark.parametrize("iterations", [1, params.BAND_ITER])
def test_band_kernel_is_the_reference(case, iterations, contract_tally):
    grid, P, radius = STARTS[case]
    ker = cb.taut_start(grid, P, radius, iterations, compiled=True)
    ref = cb.taut_start(grid, P, radius, iterations, compiled=False)
    assert not np.array_equal(ref, P)
    assert_floats_agree(ker, ref, "band control points")
    contract_tally["curvature band starts"] += 1


@pytest.mark.parametrize("case", range(len(STARTS)))
def test_band_shortens_and_keeps_clearance(case):
    grid, P, radius = STARTS[case]
    Q = cb.taut_start(grid, P, radius, compiled=False)
    assert Q.shape == P.shape and np.array_equal(Q[[0, -1]], P[[0, -1]])
    assert path_length(evaluate(Q)) < path_length(evaluate(P))
    # the curve at 1/8 span steps: near the target (the search, with its penalty, takes it from here)
    C = evaluate(Q, 0.125)
    dist, _ = ObstacleFinder(grid, radius)(C)
    assert dist.min() >= radius - 0.1


def test_band_leaves_short_starts_and_zero_iterations_alone():
    grid, P, radius = STARTS[0]
    assert np.array_equal(cb.taut_start(grid, P, radius, 0), P)
    two = P[[0, -1]]
    assert np.array_equal(cb.taut_start(grid, two, radius), two)


def test_span_phases_are_the_uniform_basis():
    ph = cb.span_phases()
    assert np.allclose(ph[:, 1:5].sum(axis=1), 1.0)
    assert np.allclose(ph[0, 1:5], np.array([1, 23, 23, 1]) / 48)
    # f_k moves the sample by the deficit: b1 f1 + b2 f2 = 1
    assert np.allclose(ph[:, 2] * ph[:, 5] + ph[:, 3] * ph[:, 6], 1.0)
