"""Tests for soadwa_cli.grids.grid: file formats and their orientation, random maps, inflation,
the MovingAI loader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from soadwa_cli.errors import InputError
from soadwa_cli.grids.geometry import point_clearance
from soadwa_cli.grids.formats import format_text_map, load_map, load_movingai, movingai_cell, parse_text_map, save_map
from soadwa_cli.grids.grid import GridMap, reachable
from soadwa_cli.grids.random_maps import random_map

# 4 wide, 3 high. Top text line is y = 2. Occupied: (0, 2), (3, 2), (1, 1), (2, 0).
ASYM_TEXT = "#..#\n.#..\n..#.\n"
ASYM_OCCUPIED = {(0, 2), (3, 2), (1, 1), (2, 0)}


# ----------------------------------------------------------------------------- text format

def test_text_format_orientation_top_line_is_highest_y():
    occ = parse_text_map(ASYM_TEXT)
    assert occ.shape == (3, 4)  # (height, width)
    grid = GridMap(occ)
    assert grid.width == 4 and grid.height == 3
    for x in range(4):
        for y in range(3):
            assert bool(grid.occupancy[y, x]) == ((x, y) in ASYM_OCCUPIED), (x, y)
            assert grid.is_free((x, y)) == ((x, y) not in ASYM_OCCUPIED)


def test_text_format_ignores_blank_and_comment_lines():
    text = "; a comment\n\n" + ASYM_TEXT + "\n; trailing comment\n"
    assert np.array_equal(parse_text_map(text), parse_text_map(ASYM_TEXT))


def test_format_text_map_inverts_parse():
    occ = parse_text_map(ASYM_TEXT)
    assert format_text_map(occ) == ASYM_TEXT


def test_text_round_trip(tmp_path: Path):
    rng = np.random.default_rng(3)
    grid = GridMap(rng.random((7, 11)) < 0.3)
    path = tmp_path / "m.txt"
    save_map(grid, path)
    back = load_map(path)
    assert np.array_equal(back.occupancy, grid.occupancy)
    assert back.name == "m"
    # the file reads as the map looks: first line is the top row
    first_line = path.read_text().splitlines()[0]
    assert first_line == "".join("#" if v else "." for v in grid.occupancy[-1])


def test_npy_round_trip(tmp_path: Path):
    rng = np.random.default_rng(4)
    grid = GridMap(rng.random((6, 9)) < 0.4)
    path = tmp_path / "m.npy"
    save_map(grid, path)
    raw = np.load(path)
    assert raw.shape == (6, 9)  # arr[y, x]
    assert np.array_equal(raw != 0, grid.occupancy)
    back = load_map(path, resolution=0.5)
    assert np.array_equal(back.occupancy, grid.occupancy)
    assert back.resolution == 0.5


def test_npy_orientation(tmp_path: Path):
    arr = np.zeros((3, 5), dtype=np.uint8)
    arr[2, 4] = 1  # cell (4, 2)
    np.save(tmp_path / "one.npy", arr)
    grid = load_map(tmp_path / "one.npy")
    assert not grid.is_free((4, 2))
    assert grid.obstacle_count == 1


@pytest.mark.parametrize("name, text, expected", [
    ("bad_char.txt", "...\n.x.\n...\n", "'x'"),
    ("ragged.txt", "....\n...\n....\n", "row 2"),
])
def test_bad_map_text_names_file_and_problem(tmp_path: Path, name: str, text: str, expected: str):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_map(path)
    assert str(path) in str(info.value)
    assert expected in str(info.value)


def test_empty_and_missing_map_files(tmp_path: Path):
    empty = tmp_path / "empty.txt"
    empty.write_text("; nothing\n\n")
    with pytest.raises(InputError, match="empty.txt"):
        load_map(empty)
    with pytest.raises(InputError, match="missing.txt"):
        load_map(tmp_path / "missing.txt")


def test_npy_wrong_dimensions_names_file(tmp_path: Path):
    path = tmp_path / "flat.npy"
    np.save(path, np.zeros(5))
    with pytest.raises(InputError, match="flat.npy"):
        load_map(path)


def test_world_coordinates():
    grid = GridMap(np.zeros((4, 6), bool), resolution=0.5, origin=(1.0, -2.0))
    assert grid.cell_to_world((2, 3)) == (2.0, -0.5)
    assert grid.world_to_cell((2.0, -0.5)) == (2, 3)
    assert grid.world_to_cell((2.2, -0.3)) == (2, 3)
    assert grid.bounds == (0.75, 3.75, -2.25, -0.25)


# ----------------------------------------------------------------------------- random maps

@pytest.mark.parametrize("width,height,obstacles,clearance,start,goal", [
    (30, 30, 180, 0.3, (0, 0), (29, 29)), (30, 30, 225, 0.3, (0, 0), (29, 29)),
    (12, 9, 20, 0.0, (0, 0), (11, 8)),
    (10, 10, 8, 0.6, (1, 1), (8, 8)),  # wider than a cell: the border row is blocked, start inside
])
def test_random_map_properties(width, height, obstacles, clearance, start, goal):
    for seed in range(5):
        grid = random_map(width, height, obstacles, start, goal, np.random.default_rng(seed), clearance=clearance)
        assert grid.occupancy.shape == (height, width)
        assert grid.obstacle_count == obstacles
        assert grid.is_free(start) and grid.is_free(goal)
        assert reachable(grid, start, goal, clearance)


def test_random_map_same_seed_same_map():
    a = random_map(30, 30, 180, (0, 0), (29, 29), np.random.default_rng(11), clearance=0.3)
    b = random_map(30, 30, 180, (0, 0), (29, 29), np.random.default_rng(11), clearance=0.3)
    c = random_map(30, 30, 180, (0, 0), (29, 29), np.random.default_rng(12), clearance=0.3)
    assert np.array_equal(a.occupancy, b.occupancy)
    assert not np.array_equal(a.occupancy, c.occupancy)


def test_random_map_rejects_impossible_requests():
    rng = np.random.default_rng(0)
    with pytest.raises(InputError):
        random_map(3, 3, 8, (0, 0), (2, 2), rng)  # 9 cells, 2 kept free
    with pytest.raises(InputError):
        random_map(3, 3, 1, (0, 0), (3, 3), rng)  # goal outside
    with pytest.raises(InputError):
        # a 1-cell-wide corridor blocked for a robot wider than a cell
        random_map(5, 1, 0, (0, 0), (4, 0), rng, clearance=0.6, max_tries=3)


def test_random_map_with_no_free_candidates():
    grid = random_map(2, 1, 0, (0, 0), (1, 0), np.random.default_rng(0))
    assert grid.obstacle_count == 0


def test_reachable_uses_clearance():
    # a gap of one cell between two walls: passable for a point robot, not for a wide one
    occ = np.zeros((5, 5), bool)
    occ[2, :] = True
    occ[2, 2] = False
    grid = GridMap(occ)
    assert reachable(grid, (0, 0), (4, 4), 0.3)
    assert not reachable(grid, (0, 0), (4, 4), 0.6)


# ----------------------------------------------------------------------------- inflation

def test_inflated_small_radius_is_occupancy():
    rng = np.random.default_rng(5)
    grid = GridMap(rng.random((8, 9)) < 0.3)
    for r in (0.0, 0.1, 0.3, 0.4999):
        assert np.array_equal(grid.inflated(r), grid.occupancy)
    half = GridMap(grid.occupancy, resolution=2.0)
    assert np.array_equal(half.inflated(0.99), half.occupancy)


def test_inflated_larger_radius_blocks_neighbours():
    occ = np.zeros((7, 7), bool)
    occ[3, 3] = True
    grid = GridMap(occ)
    r06 = grid.inflated(0.6)  # orthogonal neighbours at 0.5, diagonals at 0.707
    expected = occ.copy()
    expected[[2, 4, 3, 3], [3, 3, 2, 4]] = True
    inner = (slice(1, -1), slice(1, -1))
    assert np.array_equal(r06[inner], expected[inner])
    assert r06[0, :].all() and r06[-1, :].all() and r06[:, 0].all() and r06[:, -1].all()  # border is a wall
    r08 = grid.inflated(0.8)
    assert r08[2:5, 2:5].all()
    assert not r08[3, 1] and not r08[1, 3]  # 1.5 m away


def test_inflated_matches_exact_clearance():
    rng = np.random.default_rng(6)
    for res in (1.0, 0.5):
        grid = GridMap(rng.random((9, 10)) < 0.2, resolution=res, origin=(0.3, -1.0))
        ys, xs = np.mgrid[0:grid.height, 0:grid.width]
        centres = grid.cells_to_world(np.column_stack([xs.ravel(), ys.ravel()]))
        clear = point_clearance(grid, centres, reach=10.0).reshape(grid.height, grid.width)
        for radius in np.array([0.55, 0.72, 1.2, 1.55, 2.3]) * res:  # away from the exact thresholds
            expected = grid.occupancy | (clear < radius)
            assert np.array_equal(grid.inflated(radius), expected), (res, radius)


# ----------------------------------------------------------------------------- MovingAI

def test_movingai_loader_orientation_small(tmp_path: Path):
    path = tmp_path / "tiny.map"
    path.write_text("type octile\nheight 3\nwidth 4\nmap\n@...\n..T.\n.G.S\n")
    grid = load_movingai(path)
    assert (grid.width, grid.height) == (4, 3)
    # MovingAI (x, row): (0, 0) is '@', (2, 1) is 'T', the last row is free
    assert not grid.is_free(movingai_cell(grid, 0, 0))
    assert not grid.is_free(movingai_cell(grid, 2, 1))
    assert movingai_cell(grid, 0, 0) == (0, 2)
    assert grid.obstacle_count == 2
    assert np.array_equal(load_map(path).occupancy, grid.occupancy)


@pytest.mark.parametrize("name", ["arena.map", "random-32-32-20.map"])
def test_movingai_loader_matches_text(movingai_dir: Path, name: str):
    path = movingai_dir / name
    lines = path.read_text().splitlines()
    height = int(lines[1].split()[1])
    width = int(lines[2].split()[1])
    rows = lines[lines.index("map") + 1:][:height]
    grid = load_movingai(path)
    assert (grid.width, grid.height) == (width, height)
    for row, text in enumerate(rows):
        for x, ch in enumerate(text[:width]):
            assert grid.is_free(movingai_cell(grid, x, row)) == (ch in ".GS"), (x, row, ch)


def test_movingai_bad_header(tmp_path: Path):
    path = tmp_path / "broken.map"
    path.write_text("hello\n")
    with pytest.raises(InputError, match="broken.map"):
        load_movingai(path)


def test_fits_is_the_inflated_maps_rule_cell_by_cell():
    """GridMap.fits (one cell's window) against GridMap.inflated (the whole map) on random grids,
    resolutions and radii, border cells included."""
    rng = np.random.default_rng(0)
    cells = 0
    for _ in range(200):
        w, h = (int(v) for v in rng.integers(1, 25, 2))
        res = float(rng.choice([1.0, 0.5, 0.1, 0.05]))
        grid = GridMap(rng.random((h, w)) < rng.uniform(0, 0.4), res)
        radius = float(rng.choice([0.0, 0.05, 0.15, 0.2, 0.25, 0.3, 0.5, 1.0])) * (1 if res >= 0.5 else 5 * res)
        blocked = grid.inflated(radius)
        fits = np.array([[grid.fits((x, y), radius) for x in range(w)] for y in range(h)])
        assert np.array_equal(fits, ~blocked), (w, h, res, radius)
        cells += w * h
    assert cells > 10_000
