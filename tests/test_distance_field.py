"""The distance field: its metric resolution rule, the tiled (lazy) storage against the dense
table (identical values, before and after add_cells, across copies that share tiles), a full
rebuild within 1 cm, and bounded memory on a large fine map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.grids.distance_field import DistanceField, field_subdivision
from soadwa_cli.grids.grid import GridMap


@pytest.mark.parametrize("resolution, subdivision, expected", [
    (1.0, 20, 20), (1.0, 10, 10), (1.0, 8, 8), (0.5, 10, 10), (0.5, 20, 10), (0.15, 20, 3),
    (0.12, 20, 2), (0.1, 20, 2), (0.05, 20, 1), (0.02, 20, 1), (2.0, 20, 20),
])
def test_field_resolution_is_metric(resolution, subdivision, expected):
    """subdivision times finer than the map, never finer than 5 cm, never coarser than the map."""
    assert field_subdivision(resolution, subdivision) == expected
    field = DistanceField(GridMap(np.zeros((3, 3), bool), resolution), np.zeros((3, 3), bool), subdivision)
    assert field.h == pytest.approx(resolution / expected)
    assert field.h >= min(resolution, 0.05) - 1e-12 and field.h <= resolution


def _random_case(rng: np.random.Generator):
    h, w = (int(v) for v in rng.integers(2, 22, 2))
    res = float(rng.choice([1.0, 0.5, 0.25, 0.1, 0.05]))
    sub = int(rng.choice([1, 2, 5, 10, 20]))
    cap = float(rng.choice([0.3, 1.0, 5.0]))
    occ = rng.random((h, w)) < rng.uniform(0.0, 0.4)
    grid = GridMap(occ, res, (float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3))))
    return grid, occ, sub, cap


def _points(rng, grid, n, margin=1.0):
    xs = rng.uniform(grid.bounds[0] - margin, grid.bounds[1] + margin, n).astype(np.float32)
    ys = rng.uniform(grid.bounds[2] - margin, grid.bounds[3] + margin, n).astype(np.float32)
    return xs, ys


def test_tiled_field_equals_the_dense_table_on_random_maps():
    rng = np.random.default_rng(20)
    for case in range(60):
        grid, occ, sub, cap = _random_case(rng)
        dense = DistanceField(grid, occ, sub, cap)
        tiled = DistanceField(grid, occ, sub, cap, tile=int(rng.choice([4, 8, 16, 32])))
        xs, ys = _points(rng, grid, 300)
        np.testing.assert_array_equal(dense(xs, ys), tiled(xs, ys), err_msg=f"case {case}")
        # queries shaped like DWA rollouts: a 2-D block of nearby points
        cx, cy = float(xs[0]), float(ys[0])
        bx = (cx + rng.normal(0, 0.4, (5, 7))).astype(np.float32)
        by = (cy + rng.normal(0, 0.4, (5, 7))).astype(np.float32)
        assert tiled(bx, by).shape == (5, 7)
        np.testing.assert_array_equal(dense(bx, by), tiled(bx, by))
        assert dense.at(cx, cy) == tiled.at(cx, cy)
        np.testing.assert_array_equal(dense.table, tiled.dense(), err_msg=f"case {case}")


def test_tiled_add_cells_equals_dense_add_cells_across_shared_copies():
    rng = np.random.default_rng(21)
    for case in range(40):
        grid, occ, sub, cap = _random_case(rng)
        dense = DistanceField(grid, occ, sub, cap)
        tiled = DistanceField(grid, occ, sub, cap, tile=int(rng.choice([4, 8, 16])))
        sibling = tiled.copy()
        xs, ys = _points(rng, grid, 200)
        sibling(xs, ys)  # builds shared tiles before (and after) the other copy lowers its own
        d, t = dense.copy(), tiled.copy()
        free = np.argwhere(~occ)
        for batch in range(3):
            if len(free) == 0:
                break
            pick = free[rng.choice(len(free), size=min(4, len(free)), replace=False)]
            cells = np.column_stack([pick[:, 1], pick[:, 0]])
            d.add_cells(cells)
            t.add_cells(cells)
            xs, ys = _points(rng, grid, 200)
            np.testing.assert_array_equal(d(xs, ys), t(xs, ys), err_msg=f"case {case} batch {batch}")
            sibling(*_points(rng, grid, 50))
        np.testing.assert_array_equal(d.dense(), t.dense())
        # the shared tiles were never lowered: the untouched copies still equal the dense base
        np.testing.assert_array_equal(sibling.dense(), dense.table)
        np.testing.assert_array_equal(tiled.dense(), dense.table)


@pytest.mark.parametrize("tile", [None, 64])
def test_field_after_add_cells_matches_a_full_rebuild_within_1cm(tile):
    """add_cells writes the exact sub-cell-centre-to-square distance; a rebuilt transform gives the
    distance to the nearest occupied sub-cell centre minus h/2, at most (sqrt 2 - 1) h / 2 more:
    0.83 cm at h = 4 cm (here), 1.04 cm at the default 5 cm (see test_world)."""
    h = 0.04
    tol = (math.sqrt(2) - 1) / 2 * h + 1e-6
    assert tol < 0.01
    rng = np.random.default_rng(22)
    for case in range(6):
        occ = rng.random((18, 15)) < 0.15
        grid = GridMap(occ, 1.0, (float(rng.uniform(-2, 2)), 0.0))
        field = DistanceField(grid, occ, 25, min_step=h, tile=tile)
        assert field.h == pytest.approx(h)
        total = occ.copy()
        free = np.argwhere(~occ)
        for _ in range(2):
            pick = free[rng.choice(len(free), size=5, replace=False)]
            cells = np.column_stack([pick[:, 1], pick[:, 0]])
            field.add_cells(cells)
            total[cells[:, 1], cells[:, 0]] = True
        rebuilt = DistanceField(grid, total, 25, min_step=h, tile=tile)
        err = np.abs(field.dense() - rebuilt.dense())
        assert err.max() <= tol, f"case {case}: {err.max():.4f} m"
        xs, ys = _points(rng, grid, 400, margin=0.0)
        assert np.abs(field(xs, ys) - rebuilt(xs, ys)).max() <= tol


def test_a_large_fine_map_builds_only_the_tiles_it_is_asked_about():
    """2000 x 2000 cells of 5 cm: the old field would need 1.6 billion sub-cells; this one builds
    a tile (256 + 64 sub-cells square, 0.4 MB) per region queried."""
    occ = np.zeros((2000, 2000), bool)
    occ[::50, :] = True
    occ[:, ::70] = True
    grid = GridMap(occ, 0.05)
    field = DistanceField(grid, occ, 20)
    assert field.h == pytest.approx(0.05) and field.tiles_built == 0
    xs = (0.05 * np.arange(200, 240)).astype(np.float32)  # cell centres x = 10.0 .. 11.95 m
    ys = np.full(len(xs), 21.0, np.float32)
    near = field(xs, ys)
    assert field.tiles_built <= 2
    copy = field.copy()
    copy.add_cells(np.array([[205, 420]]))
    assert copy.at(10.25, 21.0) == 0.0 and field.at(10.25, 21.0) > 0.0
    # the exact clearance at a cell centre here: to the wall rows (y = 20, 22.5 m) or columns
    # (x = 10.5 m), minus half a cell
    expected = np.minimum(np.minimum(np.abs(ys - 20.0), np.abs(ys - 22.5)), np.abs(xs - 10.5)) - 0.025
    np.testing.assert_allclose(near, np.clip(expected, 0.0, 5.0), atol=1e-5)


def test_batched_lowering_equals_the_cell_by_cell_lowering():
    """add_cells lowers a run of cells of one map row at once (nearest centre by a sorted search);
    the table is bit for bit the one that lowering cell by cell gives."""
    from soadwa_cli.grids.distance_field import _lower

    rng = np.random.default_rng(23)
    for case in range(40):
        res = float(rng.choice([1.0, 0.25, 0.05]))
        sub = int(rng.choice([1, 4, 20]))
        cap = float(rng.choice([0.4, 1.0, 5.0]))
        h, w = (int(v) for v in rng.integers(5, 40, 2))
        occ = rng.random((h, w)) < 0.1
        grid = GridMap(occ, res, (float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2))))
        field = DistanceField(grid, occ, sub, cap)
        batched, by_cell = field.copy(), field.copy()
        if rng.random() < 0.5:  # a block of cells, as a revealed obstacle
            x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
            xs, ys = np.meshgrid(np.arange(x0, min(x0 + 6, w)), np.arange(y0, min(y0 + 4, h)))
            cells = np.column_stack([xs.ravel(), ys.ravel()])
        else:  # scattered cells, some in the same rows, some repeated
            cells = np.column_stack([rng.integers(0, w, 12), rng.integers(0, h, 12)])
        batched.add_cells(cells)
        for wx, wy in cells * res + np.asarray(grid.origin):
            _lower(by_cell.table, 0, 0, by_cell, wx, wy)
        np.testing.assert_array_equal(batched.table, by_cell.table, err_msg=f"case {case}")


@pytest.mark.kernel_contract
@pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set")
@pytest.mark.parametrize("tile", [None, 16])
def test_the_lowering_kernel_is_the_numpy_loop(monkeypatch, tile):
    """add_cells' loop over the runs in grids/distance_field_kernel.py against its numpy loop: the
    same float32 tables, bit for bit, dense and in tiles, for blocks, rows and scattered cells."""
    rng = np.random.default_rng(5)
    for case in range(30):
        res = float(rng.choice([1.0, 0.25, 0.05]))
        sub, cap = int(rng.choice([1, 4, 20])), float(rng.choice([0.4, 1.0, 5.0]))
        h, w = (int(v) for v in rng.integers(5, 40, 2))
        occ = rng.random((h, w)) < 0.1
        grid = GridMap(occ, res, (float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2))))
        field = DistanceField(grid, occ, sub, cap, tile=tile)
        kernel, reference = field.copy(), field.copy()
        x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
        xs, ys = np.meshgrid(np.arange(x0, min(x0 + 6, w)), np.arange(y0, min(y0 + 4, h)))
        cells = np.vstack([np.column_stack([xs.ravel(), ys.ravel()]),
                           np.column_stack([rng.integers(0, w, 12), rng.integers(0, h, 12)])])
        kernel.add_cells(cells)
        got = kernel.dense()  # a tiled field lowers its tiles as they are built
        monkeypatch.setattr(accel, "numba_available", lambda: False)
        reference.add_cells(cells)
        want = reference.dense()
        monkeypatch.undo()
        np.testing.assert_array_equal(got, want, err_msg=f"case {case}")
