"""Guidance and the waypoints of the fusion stand-ins (SPEC 4.4, 5): the local goal advances within
the switch radius, after passing a waypoint, and past a waypoint the sensor has shown to be
blocked; the key-node fusion uses only the A* cells where the path turns, the B-spline fusion
points spaced evenly along the curve; the CPU-time clock does not count sleeping."""

from __future__ import annotations

import time

import numpy as np
import pytest

from soadwa_cli.experiments.runner import resample_by_arc_length, turning_nodes
from soadwa_cli.local_planning.guidance import GoalGuidance, WaypointGuidance


def test_local_goal_advances_within_the_switch_radius():
    g = WaypointGuidance(np.array([[0, 0], [5, 0], [5, 5], [10, 5]]), switch_radius=1.0)
    assert np.array_equal(g.update(np.array([0.0, 0.0]))[1], [5, 0])
    assert np.array_equal(g.update(np.array([3.0, 0.0]))[1], [5, 0])  # still 2 m away
    seg, goal = g.update(np.array([4.2, 0.0]))  # within 1 m: on to the next
    assert np.array_equal(goal, [5, 5]) and np.array_equal(seg, [5, 0])


def test_a_blocked_waypoint_is_skipped():
    """A waypoint the sensor has shown to lie in an obstacle (clearance below the radius) is passed
    over at once, from anywhere; a clear one is not."""
    points = np.array([[0, 0], [5, 0], [5, 5], [10, 5]], float)

    def clearance(x, y):  # (5, 0) is inside a revealed obstacle, everything else is open
        return np.where((np.abs(x - 5) < 0.5) & (np.abs(y) < 0.5), 0.0, 2.0)

    g = WaypointGuidance(points, switch_radius=1.0)
    seg, goal = g.update(np.array([0.0, 0.0]), clearance, radius=0.3)
    assert np.array_equal(goal, [5, 5]) and np.array_equal(seg, [5, 0])
    g2 = WaypointGuidance(points, switch_radius=1.0)
    assert np.array_equal(g2.update(np.array([0.0, 0.0]), lambda x, y: np.full(np.shape(x), 2.0), 0.3)[1], [5, 0])


def test_the_goal_is_never_skipped():
    points = np.array([[0, 0], [5, 0]], float)
    g = WaypointGuidance(points, switch_radius=1.0)
    assert np.array_equal(g.update(np.array([0.0, 0.0]), lambda x, y: np.zeros(np.shape(x)), 0.3)[1], [5, 0])


def test_goal_guidance_heads_for_the_final_goal_only():
    g = GoalGuidance(np.array([0.0, 0.0]), np.array([9.0, 9.0]))
    for p in ([0.0, 0.0], [5.0, 1.0], [8.9, 8.9]):
        seg, goal = g.update(np.array(p))
        assert np.array_equal(goal, [9, 9]) and np.array_equal(seg, [0, 0])


def test_key_node_waypoints_are_the_turning_cells_only():
    cells = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [3, 2], [4, 2], [5, 2]], float)
    nodes = turning_nodes(cells)
    assert nodes.tolist() == [[0, 0], [2, 0], [2, 2], [5, 2]]  # start, the two turns, the goal
    straight = np.array([[0, 0], [1, 0], [2, 0], [3, 0]], float)
    assert turning_nodes(straight).tolist() == [[0, 0], [3, 0]]


def test_spline_waypoints_are_evenly_spaced_along_the_curve():
    t = np.linspace(0, np.pi / 2, 400)
    curve = np.column_stack([10 * np.cos(t), 10 * np.sin(t)])  # a quarter circle, arc 15.7 m
    pts = resample_by_arc_length(curve, 1.0)
    gaps = np.hypot(*np.diff(pts, axis=0).T)
    assert len(pts) == 17  # ceil(15.71 / 1) = 16 gaps
    assert gaps.max() - gaps.min() < 0.01 and gaps.max() <= 1.0
    assert np.allclose(pts[0], curve[0]) and np.allclose(pts[-1], curve[-1])
    assert len(pts) < len(curve)  # not every sample of the curve


def test_cpu_time_does_not_count_sleep():
    """Planning times are CPU seconds (time.thread_time): a planner that sleeps uses almost none."""
    t0, w0 = time.thread_time(), time.perf_counter()
    time.sleep(0.2)
    assert time.perf_counter() - w0 >= 0.19
    assert time.thread_time() - t0 < 0.02


def test_a_waypoint_nearer_than_the_radius_but_not_touching_is_skipped():
    """A waypoint 0.2 m from an obstacle square (outside it) cannot hold a robot of radius 0.3 m:
    it is skipped, on a real distance field; at 0.4 m it is kept."""
    from soadwa_cli.grids.distance_field import DistanceField
    from soadwa_cli.grids.grid import GridMap

    occ = np.zeros((10, 12), bool)
    occ[5, 5] = True  # the square x, y in [4.5, 5.5]
    grid = GridMap(occ, 1.0)
    field = DistanceField(grid, occ, 20)
    for gap, skipped in ((0.2, True), (0.4, False)):
        points = np.array([[1.0, 2.0], [5.5 + gap, 5.0], [10.0, 8.0]])
        assert field(points[1:2, 0], points[1:2, 1])[0] == pytest.approx(gap, abs=0.03)
        seg, goal = WaypointGuidance(points, switch_radius=1.0).update(np.array([1.0, 2.0]), field, radius=0.3)
        assert np.array_equal(goal, points[2] if skipped else points[1]), gap
