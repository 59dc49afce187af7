"""nav2's inflation cost in its kernels (soadwa_cli.grids.inflation_kernel) against the scipy
reference: scipy's exact distance transform is the square root of the kernel's integer squared
distance, bit for bit; capped distances are exact below the cap; and the uint8 costs are equal on
hundreds of seeded random grids, at several resolutions, radii and scaling factors, with no
obstacle, all obstacles, a single one, and a table larger than the map."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.grids import inflation
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.inflation import cost_table, inflation_costs, inflation_costs_reference

numba = pytest.importorskip("numba")
pytestmark = [pytest.mark.kernel_contract,
              pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set")]

RESOLUTIONS = (0.03, 0.05, 0.15, 1.0)
# (inscribed, inflation radius, scaling factor): nav2_bringup's global costmap, InflationLayer's own
# defaults, an inscribed radius beyond the reach, a long reach with a slow decay, no reach at all
PARAMS = ((0.22, 0.7, 3.0), (0.0, 0.55, 10.0), (0.5, 0.3, 1.0), (0.1, 2.0, 0.5), (0.3, 0.0, 3.0), (0.05, 1.2, 25.0))


def _random_occupancy(rng: np.random.Generator) -> np.ndarray:
    h, w = (int(n) for n in rng.integers(1, 80, 2))
    return rng.random((h, w)) < rng.choice([0.0005, 0.003, 0.01, 0.05, 0.2, 0.6, 0.95])


def _kernel():
    from soadwa_cli.grids import inflation_kernel

    return inflation_kernel


def test_scipy_edt_is_the_square_root_of_the_kernel_squared_distance():
    from scipy import ndimage

    k = _kernel()
    rng = np.random.default_rng(11)
    for _ in range(300):
        occ = _random_occupancy(rng)
        if not occ.any():
            continue
        h, w = occ.shape
        d2 = k.squared_edt(occ, h + w + 1)  # a cap past every distance: the exact transform
        assert d2.dtype == np.int64
        assert np.array_equal(np.sqrt(d2.astype(np.float64)), ndimage.distance_transform_edt(~occ))


def test_capped_distances_are_exact_below_the_cap():
    k = _kernel()
    rng = np.random.default_rng(12)
    for _ in range(200):
        occ = _random_occupancy(rng)
        h, w = occ.shape
        exact = k.squared_edt(occ, h + w + 1)
        cap = int(rng.integers(1, 25))
        capped = k.squared_edt(occ, cap)
        below = exact < cap * cap
        assert np.array_equal(capped[below], exact[below]) and (capped[~below] >= cap * cap).all()


def test_costs_equal_the_reference_on_random_grids():
    rng = np.random.default_rng(13)
    for _ in range(150):
        occ = _random_occupancy(rng)
        for res in RESOLUTIONS:
            grid = GridMap(occ, res)
            for params in PARAMS:
                got, ref = inflation_costs(grid, *params), inflation_costs_reference(grid, *params)
                assert got.dtype == np.uint8 and got.shape == occ.shape
                assert np.array_equal(got, ref), (occ.shape, res, params)


@pytest.mark.parametrize("res", RESOLUTIONS)
def test_costs_equal_the_reference_on_a_large_map(res):
    from soadwa_cli.bench_scale import _random_grid

    occ = _random_grid(300, 1).occupancy
    sparse = np.random.default_rng(14).random((400, 300)) < 0.0003  # open floor: long reaches
    for o in (occ, sparse):
        grid = GridMap(o, res)
        for params in PARAMS:
            assert np.array_equal(inflation_costs(grid, *params), inflation_costs_reference(grid, *params))


def test_no_obstacles_all_obstacles_and_one():
    for res in RESOLUTIONS:
        for params in PARAMS:
            empty = GridMap(np.zeros((17, 23), bool), res)
            assert not inflation_costs(empty, *params).any() and not inflation_costs_reference(empty, *params).any()
            full = GridMap(np.ones((17, 23), bool), res)
            assert (inflation_costs(full, *params) == inflation.LETHAL).all()
            assert np.array_equal(inflation_costs(full, *params), inflation_costs_reference(full, *params))
            one = np.zeros((41, 37), bool)
            one[20, 3] = True
            grid = GridMap(one, res)
            assert np.array_equal(inflation_costs(grid, *params), inflation_costs_reference(grid, *params))


def test_a_table_larger_than_the_map_takes_the_distances(monkeypatch):
    """An inflation reach of more than sqrt(cells) cells: the costs from every cell's distance, the
    same values (no table is built)."""
    monkeypatch.setattr(inflation, "cost_table", lambda *a: (_ for _ in ()).throw(AssertionError("table")))
    rng = np.random.default_rng(15)
    for _ in range(20):
        occ = rng.random((70, 90)) < 0.002
        occ[int(rng.integers(70)), int(rng.integers(90))] = True
        grid = GridMap(occ, 0.03)
        params = (0.2, 3.0, 2.0)  # 100 cells: a table of 10 001 entries, over the map's 6300 cells
        assert np.array_equal(inflation_costs(grid, *params), inflation_costs_reference(grid, *params))


def test_the_table_is_the_formula_at_each_squared_distance():
    table = cost_table(0.05, 14, 0.22, 3.0)
    assert table.dtype == np.uint8 and len(table) == 14 * 14 + 1
    assert table[0] == inflation.LETHAL and table[16] == inflation.INSCRIBED  # 4 cells = 0.20 m <= 0.22 m
    assert table[25] == int(252 * np.exp(-3.0 * (5 * 0.05 - 0.22)))
    assert table[196] > 0


def test_reference_under_soadwa_reference(monkeypatch):
    """SOADWA_REFERENCE=1: the scipy reference, no kernel."""
    occ = np.random.default_rng(16).random((30, 30)) < 0.1
    grid = GridMap(occ, 0.05)
    monkeypatch.setenv(accel.REFERENCE_ENV, "1")
    monkeypatch.setattr(inflation, "cost_table", lambda *a: (_ for _ in ()).throw(AssertionError("kernel path")))
    assert np.array_equal(inflation_costs(grid, 0.22, 0.7, 3.0), inflation_costs_reference(grid, 0.22, 0.7, 3.0))


def test_stamping_equals_the_envelope_for_small_reaches():
    """The two kernels of inflation_costs give the same costs where both apply (reach 0 to 2: the
    stamp; beyond, the envelope)."""
    k = _kernel()
    rng = np.random.default_rng(15)
    for _ in range(60):
        occ = np.ascontiguousarray(_random_occupancy(rng))
        for reach in (0, 1, 2):
            table = cost_table(0.05, reach, 0.04, 3.0)
            assert np.array_equal(k.inflation_stamp(occ, reach, table), k.inflation_lookup(occ, reach, table))
