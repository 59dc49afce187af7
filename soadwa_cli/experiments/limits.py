"""Upper (and a few lower) bounds of config values, beside the ones the dataclasses carry.

:func:`bounds` gives the bounds of a field: its own ``metadata={"min": .., "max": ..}``, then
the entry of :data:`LIMITS` (keyed by the dataclass name and the field name), then, for a number
without an upper bound, :data:`DEFAULT_MAX_ABS`. The limits are generous: they only keep out
values no experiment means (a 10 km robot, a billion trials), which would otherwise run for ever
or exhaust memory. Every float must also be finite (see :mod:`soadwa_cli.experiments.schema`).
"""

from __future__ import annotations

from types import MappingProxyType

DEFAULT_MAX_ABS = 1e9

LIMITS = MappingProxyType({
    ("RandomMapSpec", "width"): {"max": 100_000},
    ("RandomMapSpec", "height"): {"max": 100_000},
    ("RandomMapSpec", "obstacles"): {"max": 10_000_000_000},
    ("MapSpec", "resolution"): {"max": 100.0},
    ("GlobalPlannerConfig", "safety_margin_m"): {"max": 10.0},
    ("PedestrianConfig", "a"): {"min": -1e6, "max": 1e6},
    ("PedestrianConfig", "b"): {"min": -1e6, "max": 1e6},
    ("PedestrianConfig", "speed"): {"max": 20.0},
    ("PedestrianConfig", "radius"): {"max": 10.0},
    ("PedestrianConfig", "offset_s"): {"min": -1e5, "max": 1e5},
    ("PerturbationConfig", "pedestrian_offset_s"): {"max": 1e5},
    ("ScenarioConfig", "start_heading_deg"): {"min": -360.0, "max": 360.0},
    ("GuidanceConfig", "sync_speed"): {"max": 100.0},
    ("GuidanceConfig", "spline_sample_spacing_m"): {"max": 1e4},
    ("ExperimentConfig", "trials"): {"max": 100_000},
    ("ExperimentConfig", "base_seed"): {"max": 2**63 - 1},
    ("ExperimentConfig", "keep_trajectories"): {"max": 100_000},
    ("RobotConfig", "radius_m"): {"max": 10.0},
    ("RobotConfig", "min_speed"): {"max": 100.0},
    ("RobotConfig", "max_speed"): {"max": 100.0},
    ("RobotConfig", "max_yaw_rate"): {"max": 100.0},
    ("RobotConfig", "max_accel"): {"max": 1000.0},
    ("RobotConfig", "max_yaw_accel"): {"max": 1000.0},
    ("DWAWeights", "heading"): {"max": 1e6},
    ("DWAWeights", "velocity"): {"max": 1e6},
    ("DWAWeights", "clearance"): {"max": 1e6},
    ("DWAWeights", "path_distance"): {"max": 1e6},
    ("DWAWeights", "path_heading"): {"max": 1e6},
    ("DWAWeights", "dynamic"): {"max": 1e6},
    ("DWAConfig", "clearance_cap_m"): {"max": 1000.0},
    ("DWAConfig", "safety_margin_m"): {"max": 10.0},
    ("SimulationConfig", "sensor_range_m"): {"max": 1e4},
    ("SimulationConfig", "goal_tolerance_m"): {"max": 1e3},
    ("SimulationConfig", "switch_radius_m"): {"max": 1e4},
    ("SimulationConfig", "max_time_s"): {"max": 86_400.0},
    ("SimulationConfig", "stuck_time_s"): {"max": 86_400.0},
    ("SimulationConfig", "stuck_progress_m"): {"max": 1e4},
    ("MetricThresholds", "min_turn_angle_deg"): {"min": 0.0, "max": 180.0},
    ("MetricThresholds", "corner_angle_deg"): {"min": 0.0, "max": 180.0},
    ("MetricThresholds", "min_turning_radius_m"): {"min": 1e-6, "max": 1e6},
    ("MetricThresholds", "straight_radius_m"): {"min": 1e-6, "max": 1e9},
    ("MetricThresholds", "min_segment_m"): {"min": 0.0, "max": 100.0},
})


def bounds(cls: type, name: str, metadata) -> dict:
    """{"min": .., "max": ..} for field `name` of dataclass `cls` (either key may be missing)."""
    out = dict(LIMITS.get((cls.__name__, name), {}))
    for key in ("min", "max"):
        if key in metadata:  # the dataclass's own bound wins
            out[key] = metadata[key]
    return out
