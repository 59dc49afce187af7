"""Theta* (global_planning/theta_star.py, theta_star_kernel.py).

* on random maps, with w_traversal_cost 0 (the path's length is then what the search minimises):
  Theta*'s path is never longer than the 8-connected A*'s (``plan_global(..., "astar", 8)``, the
  same free space: ``grid.inflated(robot radius)``, the same corner rule) within 1e-9 m;
* with nav2's default weights too, every segment is free: every cell that the closed segment
  between two vertex cell centres touches (an exact integer test) is free of
  ``grid.inflated(robot.radius_m)``, and every line of sight keeps the robot radius from the
  occupied squares (``segments_clearance``, exact); the path runs from the start cell's centre to
  the goal's; on scenario1 (1 m cells) too;
* the traversal cost of a cell, nav2's w (26 + 0.9 c)^2 / 252^2, by hand; a wall: "no_path";
* compiled against reference (`kernel_contract`): the same vertices, expansion count and path
  (exact: the search uses + - * / and sqrt of exact integers only).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from soadwa_cli.global_planning import plan_global
from soadwa_cli.global_planning.theta_star import NAV2_PARAMETERS, ThetaStarPlanner, theta_star_costs
from soadwa_cli.grids.geometry import segments_clearance
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.grids.inflation import inflation_costs

RADIUS = 0.15
ROBOT = SimpleNamespace(radius_m=RADIUS)


def random_grid(seed: int, w: int = 40, h: int = 32, density: float = 0.025, res: float = 0.1) -> GridMap:
    rng = np.random.default_rng([25, seed])
    occ = rng.random((h, w)) < density
    for _ in range(6):
        x, y = rng.integers(0, w - 5), rng.integers(0, h - 5)
        occ[y:y + rng.integers(2, 5), x:x + rng.integers(2, 5)] = True
    occ[1:5, 1:5] = False
    occ[-5:-1, -5:-1] = False
    return GridMap(occ, res, (0.0, 0.0))


def touched_cells(a, b):
    """Every cell whose closed square meets the closed segment between the centres a and b (exact)."""
    (x0, y0), (x1, y1) = a, b
    dx, dy = x1 - x0, y1 - y0
    out = []
    for i in range(min(x0, x1), max(x0, x1) + 1):
        for j in range(min(y0, y1), max(y0, y1) + 1):
            # the square of half side 1/2 about (i, j) meets the line iff its projection on the
            # normal (|dx| + |dy|) / 2 reaches the line; within the bounding box that is the segment
            if abs(2 * (dx * (j - y0) - dy * (i - x0))) <= abs(dx) + abs(dy):
                out.append((i, j))
    return out


def test_defaults_are_the_table():
    import inspect

    sig = inspect.signature(ThetaStarPlanner.__init__)
    for name, default, _, _ in NAV2_PARAMETERS:
        assert sig.parameters[name].default == default, name
    assert {n for n, *_ in NAV2_PARAMETERS} == {n for n in sig.parameters if n not in ("self", "compiled")}


def test_traversal_cost_by_hand():
    occ = np.zeros((7, 7), bool)
    occ[3, 3] = True
    grid = GridMap(occ, 0.1)
    raw = inflation_costs(grid, RADIUS, 0.7, 3.0)
    step_ok, los_ok, step_cost, _ = theta_star_costs(grid, RADIUS, 0.7, 3.0, True, 2.0, (0, 0))
    c = float(raw[0, 3])
    assert step_cost[0 * 7 + 3] == pytest.approx(2.0 * (26 + 0.9 * c) ** 2 / 252 ** 2, rel=1e-15)
    assert step_cost[0] == pytest.approx(2.0 * 26 ** 2 / 252 ** 2, rel=1e-15)  # the start, cleared
    assert not step_ok[3 * 7 + 3] and not los_ok[3 * 7 + 4]


def _segments_free(grid, cells):
    """Every touched cell free of the inflated grid; every line of sight (a segment longer than one
    move) keeps the robot radius from the occupied squares and the border, exactly."""
    blocked = grid.inflated(RADIUS)
    blocked[cells[0][1], cells[0][0]] = False  # the start cell is cleared, as nav2 does
    for a, b in zip(cells[:-1], cells[1:]):
        for i, j in touched_cells(a, b):
            assert not blocked[j, i], (a, b, (i, j))
    pts = grid.cells_to_world(np.array(cells))
    lines = np.hypot(*np.diff(np.array(cells), axis=0).T) > 1.5
    lines[0] = False  # a line from the start cell may pass closer (the robot is there)
    if lines.any():
        gaps = segments_clearance(grid, pts[:-1][lines], pts[1:][lines], reach=1.0)
        assert gaps.min() >= RADIUS - 1e-9


def test_never_longer_than_astar_and_segments_free():
    found = 0
    for seed in range(25):
        grid = random_grid(seed)
        start, goal = (2, 2), (grid.width - 3, grid.height - 3)
        ref = plan_global(grid, start, goal, "astar", 8, robot_radius=RADIUS)
        theta = ThetaStarPlanner(w_traversal_cost=0.0).plan(grid, start, goal, ROBOT)
        assert (ref.status == "found") == (theta.status == "found"), seed
        if theta.status != "found":
            continue
        found += 1
        astar_len = np.hypot(*np.diff(ref.path, axis=0).T).sum()
        theta_len = np.hypot(*np.diff(theta.key_points, axis=0).T).sum()
        assert theta_len <= astar_len + 1e-9, seed
        _segments_free(grid, theta.cells)
        default = ThetaStarPlanner().plan(grid, start, goal, ROBOT)
        assert default.status == "found"
        _segments_free(grid, default.cells)
        for result in (theta, default):
            assert np.allclose(result.path[0], grid.cell_to_world(start))
            assert np.allclose(result.path[-1], grid.cell_to_world(goal))
            steps = np.hypot(*np.diff(result.path, axis=0).T)
            assert steps.max() < 2 * grid.resolution + 1e-9  # nav2's interpolation: gaps below 2 cells
    assert found >= 12


def test_four_corners_and_no_path():
    grid = random_grid(7)
    start, goal = (2, 2), (grid.width - 3, grid.height - 3)
    result = ThetaStarPlanner(how_many_corners=4).plan(grid, start, goal, ROBOT)
    if result.status == "found":
        _segments_free(grid, result.cells)
    occ = np.zeros((20, 30), bool)
    occ[:, 15] = True
    walled = GridMap(occ, 0.1)
    assert ThetaStarPlanner().plan(walled, (2, 10), (27, 10), ROBOT).status == "no_path"
    with pytest.raises(ValueError):
        ThetaStarPlanner(how_many_corners=6)


@pytest.mark.kernel_contract
def test_compiled_equals_reference():
    """The same vertices, expansion count and path (exact)."""
    pytest.importorskip("numba")
    for seed in range(12):
        grid = random_grid(200 + seed, 45, 45)
        start, goal = (2, 2), (grid.width - 3, grid.height - 3)
        for kwargs in ({}, {"how_many_corners": 4}, {"w_traversal_cost": 0.0}):
            planner = ThetaStarPlanner(**kwargs)
            a = planner._plan(grid, start, goal, ROBOT, True)
            b = planner._plan(grid, start, goal, ROBOT, False)
            assert a.status == b.status and a.expanded == b.expanded and a.cells == b.cells
            assert np.array_equal(a.path, b.path)


def test_scenario1_lines_keep_the_radius():
    from soadwa_cli.experiments.resources import resolve_path
    from soadwa_cli.grids.formats import load_map

    grid = load_map(resolve_path("scenario1", "maps", (".txt",)))
    robot = SimpleNamespace(radius_m=0.3)
    result = ThetaStarPlanner().plan(grid, (0, 0), (29, 29), robot)
    assert result.status == "found"
    pts = np.asarray(result.key_points)
    gaps = segments_clearance(grid, pts[1:-1], pts[2:], reach=1.0)  # the lines after the first
    long = np.hypot(*np.diff(pts[1:], axis=0).T) > 1.5
    assert gaps[long].min() >= 0.3 - 1e-9
