"""The unit of each metric as the report writes it, and each metric's near-zero floor.

A difference against a near-zero baseline is no percentage: 2.3 non-smooth points against 0.03
reads +7567 %, which says nothing. A baseline is *near zero* when its magnitude is below its
metric's floor (:data:`NEAR_ZERO_FLOOR`): half a point per trial for the counts, 0.5 m for a
length, 5 deg for a turning angle, 1 ms for a planning time, 0.5 s for a travel time. Against such
a baseline the report gives the absolute difference, in the metric's unit, and names the baseline.
"""

from __future__ import annotations

import numpy as np

UNITS = {"path_length_m": "m", "min_clearance_m": "m", "total_turning_angle_deg": "deg",
         "planning_time_s": "s", "travel_time_s": "s", "global_planning_time_s": "s",
         "local_planning_time_s": "s", "path_points": "points", "turning_points": "points",
         "nonsmooth_turning_points": "points"}
NEAR_ZERO_FLOOR = {"path_points": 0.5, "turning_points": 0.5, "nonsmooth_turning_points": 0.5,
                   "path_length_m": 0.5, "total_turning_angle_deg": 5.0, "planning_time_s": 0.001,
                   "travel_time_s": 0.5}
#: the rule in one sentence, as the report states it
NEAR_ZERO_RULE = ("a baseline is *near zero* when its mean is below its metric's floor (half a point per trial "
                  "for the point counts, 0.5 m for a length, 5 deg for a turning angle, 1 ms for a planning "
                  "time, 0.5 s for a travel time); against it the difference is given in the metric's unit, "
                  "not in percent, and the baseline is named")


def unit(metric: str) -> str:
    return UNITS.get(metric, "")


def near_zero(metric: str, value: float) -> bool:
    """Whether `value`, a baseline of `metric`, is too near zero for a percentage."""
    if value is None or np.isnan(value):
        return False
    floor = NEAR_ZERO_FLOOR.get(metric)
    return abs(float(value)) < floor if floor else float(value) == 0.0


def with_unit(value: float, metric: str, digits: int | None = None) -> str:
    """`value` in `metric`'s unit: "0.0214 s", "43.01 m", "615 deg", "2.333 points"."""
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "n/a"
    text = f"{value:.4g}" if digits is None else f"{value:.{digits}f}"
    u = unit(metric)
    if u == "points" and text == "1":
        u = "point"
    return f"{text} {u}" if u else text


def signed_with_unit(value: float, metric: str) -> str:
    """A difference in `metric`'s unit, with its sign: "+2.3 points", "-0.004 s"."""
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "n/a"
    text = f"{value:+.3g}" if metric.endswith("_s") else f"{value:+.1f}"
    u = unit(metric)
    return f"{text} {u}" if u else text
