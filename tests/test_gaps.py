"""The narrowest place a plan passes (global_planning/gaps.py) and `plan`'s warning about it: a
staged wall with a 0.30 m opening on 5 cm cells, planned through by robots of several radii."""

from __future__ import annotations

import json

import numpy as np
import pytest

from soadwa_cli.global_planning.gaps import GAP_MARGIN_M, narrowest_gap
from soadwa_cli.grids.formats import save_map
from soadwa_cli.grids.grid import GridMap

RES = 0.05


def wall_with_opening() -> GridMap:
    """60 x 40 cells of 5 cm; a wall two cells thick at x cells 30-31 with an opening of rows 18-23
    (y 0.9 .. 1.2 m, 0.30 m wide)."""
    occ = np.zeros((40, 60), bool)
    occ[:, 30:32] = True
    occ[18:24, 30:32] = False
    return GridMap(occ, RES, (RES / 2, RES / 2))


def test_the_narrowest_place_of_a_path_through_the_opening():
    grid = wall_with_opening()
    path = np.column_stack([np.linspace(0.5, 2.5, 401), np.full(401, 1.02)])
    gap = narrowest_gap(grid, path, 0.12)
    assert gap.clearance_m == pytest.approx(1.02 - 0.9)  # to the opening's lower edge, y = 0.9 m
    assert 0.30 - RES / 10 <= gap.width_m <= 0.30  # each way: the last step short of the wall
    assert 1.5 <= gap.point[0] <= 1.6 + 1e-9 and gap.point[1] == pytest.approx(1.02)  # inside the opening
    assert 0.30 / 2 - GAP_MARGIN_M - RES / 20 <= gap.radius_passing() <= 0.30 / 2 - GAP_MARGIN_M
    assert narrowest_gap(grid, path, 0.09) is None  # 0.30 m leaves 0.09 m + 6 cm to both sides
    assert narrowest_gap(grid, path[:1], 0.12) is None


def test_a_path_along_one_wall_of_a_wide_space_passes_no_gap():
    """2 cm from a long wall, with 1.9 m of free space on the other side: near, but no gap."""
    occ = np.zeros((40, 60), bool)
    occ[:2, :] = True  # a wall along y < 0.1 m
    grid = GridMap(occ, RES, (RES / 2, RES / 2))
    path = np.column_stack([np.linspace(0.5, 2.5, 201), np.full(201, 0.12)])
    assert narrowest_gap(grid, path, 0.3) is None


@pytest.fixture
def gap_map(tmp_path):
    save_map(wall_with_opening(), tmp_path / "gap.yaml")
    return tmp_path / "gap.yaml"


@pytest.mark.parametrize("radius, warned", [(0.12, True), (0.06, False)])
def test_plan_warns_of_a_gap_passed_with_less_than_5_cm_to_spare(gap_map, run_cli, radius, warned):
    """0.12 m: through the 0.30 m opening, 30 mm to both sides at most, warned once on stderr and in
    --json, with the opening's place and width and a radius that passes it; 0.06 m: no warning."""
    args = ["plan", "--map", gap_map, "--frame", "map", "--start", "0.5,1.05", "--goal", "2.5,1.05",
            "--robot-radius", str(radius)]
    rc, out, err = run_cli(*args, "--json")
    data = json.loads(out)
    assert rc == 0 and data["status"] == "found"
    assert len(data["warnings"]) == (1 if warned else 0)
    assert err.strip().splitlines() == data["warnings"]
    if warned:
        line = data["warnings"][0]
        assert line.startswith("warning: the path passes a gap about 0.30 m wide at (1.5")
        spare = data["metrics"]["min_gap_m"]
        assert 0 <= spare < GAP_MARGIN_M and f"a robot of radius 0.12 m keeps {1000 * spare:.0f} mm to spare" in line
        assert "a robot of radius up to 0.09 m passes its middle with more than 50 mm to both sides" in line
    rc, out, err = run_cli(*args)  # the plain output: the same warning, once
    assert rc == 0 and err.strip().splitlines() == data["warnings"]
