"""The checks of what a user gives the API: cells and points as X,Y, numbers in a range, and a
map argument (a file or a bundled map name) resolved to its path."""

from __future__ import annotations

from pathlib import Path

from soadwa_cli.errors import InputError, short
from soadwa_cli.experiments.resources import resolve_path

# The rest of the library is imported by the functions that need it, so that the light commands
# (configs, algorithms, maps info) load neither pandas, scipy, matplotlib nor numba.


def parse_cell(text: str, option: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option}: expected X,Y (two whole numbers), got {short(text)}") from None
    return (x, y)


def parse_point(text: str, option: str) -> tuple[float, float]:
    """X,Y as two finite numbers (metres, for ``--frame map``)."""
    import math

    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option}: expected X,Y (two numbers, metres), got {short(text)}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{option}: expected X,Y (two finite numbers, metres), got {short(text)}")
    return (x, y)


def parse_endpoint(text: str, option: str, frame: str = "cells") -> tuple:
    """--start / --goal: cells X,Y, or with ``frame="map"`` metres X,Y in the map's frame."""
    from soadwa_cli.experiments.config import FRAMES
    from soadwa_cli.experiments.single import check_option

    check_option(frame, "--frame", FRAMES)
    return parse_point(text, option) if frame == "map" else parse_cell(text, option)


def check_number(value: float, option: str, low: float, high: float, low_open: bool = False) -> float:
    """A finite number in [low, high] (or (low, high] with `low_open`), else InputError."""
    import math

    ok = isinstance(value, (int, float)) and math.isfinite(value) and value <= high and (
        value > low if low_open else value >= low)
    if not ok:
        span = f"{'(' if low_open else '['}{low:g}, {high:g}]"
        raise InputError(f"{option}: must be a finite number in {span}, got {short(value)}")
    return float(value)


def map_path(map_file: str | Path) -> Path:
    """A map argument (a map file, or a bundled map name) as its path; InputError (naming the path)
    if that is a folder or no file."""
    from soadwa_cli.grids.formats import MAP_SUFFIXES

    from soadwa_cli.grids.formats.barn import is_barn_path

    path = resolve_path(map_file, "maps", MAP_SUFFIXES)
    if not (path.is_file() or is_barn_path(path)):
        raise InputError("is a folder, not a map file" if path.is_dir() else "map file not found", source=str(path))
    return path


def check_single_endpoints(grid, start_cell, goal_cell, given, frame: str, radius: float, source: str,
                           require_reachable: bool) -> None:
    """The start and goal of ``plan`` / ``simulate --map`` as the user gave them (`given`: cells, or
    metres with ``frame="map"``): each inside a free cell where a robot of `radius` fits (its
    centre at least `radius` from every occupied square and the map's edge, as the planners
    inflate the map), and, with `require_reachable`, joined for that robot. An InputError names
    ``--start`` or ``--goal``, the point in the user's frame, and what to change."""
    import numpy as np

    from soadwa_cli.experiments.config import check_distinct
    from soadwa_cli.grids.geometry import point_clearance
    from soadwa_cli.grids.grid import reachable

    def said(label: str, cell) -> str:
        point = given[0] if label == "start" else given[1]
        return (f"({point[0]:g}, {point[1]:g}) m (cell {tuple(int(v) for v in cell)})" if frame == "map"
                else f"cell {tuple(int(v) for v in cell)}")

    for label, cell in (("start", start_cell), ("goal", goal_cell)):
        if not grid.in_bounds(cell):
            raise InputError(f"--{label}: {said(label, cell)} is outside the {grid.width} x {grid.height} map",
                             source=source)
        if not grid.is_free(cell):
            raise InputError(f"--{label}: {said(label, cell)} is inside an obstacle; give a free {label}",
                             source=source)
        if not grid.fits(cell, radius):
            centre = np.array([grid.cell_to_world(cell)])
            clear = float(point_clearance(grid, centre, reach=max(2 * radius, grid.resolution))[0])
            raise InputError(f"--{label}: a robot of radius {radius:g} m does not fit at {said(label, cell)}: the "
                             f"nearest obstacle or the map's edge is {clear:.3f} m from its centre; move the "
                             f"{label} or give a smaller --robot-radius", source=source)
    check_distinct(start_cell, goal_cell, source, "--start and --goal")
    if require_reachable and not reachable(grid, start_cell, goal_cell, radius):
        raise InputError(f"--goal: {said('goal', goal_cell)} cannot be reached from the start "
                         f"{said('start', start_cell)} by a robot of radius {radius:g} m: no way through is wide "
                         "enough; give a smaller --robot-radius or another goal", source=source)
