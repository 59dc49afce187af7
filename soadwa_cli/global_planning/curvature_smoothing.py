"""Curvature-aware cubic B-spline smoothing (``smoothing: curvature``): not written yet."""

from __future__ import annotations

import numpy as np

from soadwa_cli.global_planning.bspline import SmoothingResult
from soadwa_cli.grids.grid import GridMap


def smooth_curvature(grid: GridMap, key_points: np.ndarray, radius: float, min_turning_radius: float,
                     step: float = 0.01) -> SmoothingResult:
    raise NotImplementedError("curvature-aware smoothing is not written yet")
