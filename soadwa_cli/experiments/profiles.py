"""Method profiles: named sets of defaults for existing config keys (SPEC 4.5).

* ``article`` runs SPEC 3 and 4 as the article writes them: ``two_pass`` pruning, the plain
  clamped cubic B-spline, Va as in SPEC 4.2 and no curvature limit. It is the default.
  ``turning_reconnect``, the other reading of SPEC 3.2 (corners, then reconnection back from the
  goal), won the criterion fixed for the choice (its astar_pruned lengths are closer to the
  article's Table 3: 0.390 against 0.424, the sum of absolute relative differences of length and
  turning points on scenario1 and scenario2), but it has no compiled kernel yet: it becomes the
  profile's pruning once it has one, so that no reproduction times a numpy pruning beside compiled
  planners, nor runs for seconds on a large map (3.2 s at 1000 x 1000 against 10 ms).
* ``soadwa`` is the project's improved method: shortest-subsequence pruning, the curvature-aware
  B-spline and the curvature-limited window (|omega| <= v / r_min, r_min = 0.5 m, which is
  max_speed / max_yaw_rate of the default robot and the metrics' non-smooth threshold), which
  gives way at a step where it leaves no moving candidate (``curvature_gives_way``, the standstill
  recovery; see :mod:`soadwa_cli.local_planning.dwa`).

A profile only fills in keys that a config (or an algorithm's own overrides) leaves out, so any
single key can still be set by hand.
"""

from __future__ import annotations

from types import MappingProxyType

PROFILES = MappingProxyType({
    "article": MappingProxyType({
        "global_planner": MappingProxyType({"pruning": "two_pass", "smoothing": "bspline"}),
        "dwa": MappingProxyType({"min_turning_radius_m": None, "curvature_gives_way": False}),
    }),
    "soadwa": MappingProxyType({
        "global_planner": MappingProxyType({"pruning": "shortest", "smoothing": "curvature"}),
        "dwa": MappingProxyType({"min_turning_radius_m": 0.5, "curvature_gives_way": True}),
    }),
})
PROFILE_NAMES = tuple(PROFILES)
PROFILE_SECTIONS = ("global_planner", "dwa")


def profile_defaults(profile: str, section: str) -> dict:
    """The keys that `profile` sets in config `section` (an empty dict for other sections)."""
    return dict(PROFILES[profile].get(section, {}))
