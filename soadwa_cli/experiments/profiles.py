"""Method profiles: named sets of defaults for existing config keys (SPEC 4.5).

* ``article`` runs SPEC 3 and 4 as the article writes them: ``turning_reconnect`` pruning (SPEC
  3.2 read as: keep the start, the goal and the corners of the A* path, then walk back from the
  goal reconnecting corners that see each other), the plain clamped cubic B-spline, Va as in SPEC
  4.2 and no curvature limit. It is the default. SPEC 3.2 admits two readings of its two passes;
  the criterion fixed in advance chose between them: the smaller sum, over scenario1
  and scenario2, of the absolute relative differences between astar_pruned's path length and
  turning points and the article's Table 3. ``turning_reconnect`` scored 0.390, ``two_pass``
  (forward line of sight from every node, then the backward pass, which changes nothing) 0.424.
  ``two_pass`` stays selectable (``global_planner.pruning``, the ``*_two_pass`` algorithms of
  Table 3). Both run compiled (``pruning_kernel``); turning_reconnect's kernel takes 0.3-1.4x the
  time of two_pass's (1-17 ms at 1000 x 1000, tools/bench_turning_reconnect.py).
* ``soadwa`` is the project's improved method: shortest-subsequence pruning, the curvature-aware
  B-spline and the curvature-limited window (|omega| <= v / r_min, r_min = 0.5 m, which is
  max_speed / max_yaw_rate of the default robot and the metrics' non-smooth threshold), which
  gives way at a step where it leaves no moving candidate (``curvature_gives_way``, the standstill
  recovery; see :mod:`soadwa_cli.local_planning.dwa`). Its A* is clearance-aware: ``cost_weight``
  2.0, so a step into a cell of nav2 inflation cost c costs (1 + 2 c / 252) times its length
  (inflation radius 0.7 m, cost scaling factor 3.0, the defaults: nav2_bringup's global costmap).
  2.0 is nav2 Smac 2D's ``cost_travel_multiplier`` default, which its README calls a reasonable
  tradeoff between the path's length and its distance from obstacles (nav2_smac_planner README);
  pruning then never cuts back into higher cost than the A* path crossed there. Its A* keeps the
  DWA's safety margin too (``plan_margin_m`` 0.05 = ``dwa.safety_margin_m``): a way narrower than
  2 (r + 0.05), which the local planner cannot pass, is closed to the plan, so such a goal is
  ``no_path`` before any driving rather than a robot stuck in the gap.
  Like a navigation stack (nav2), it also replans on the map as sensed and tries nav2's
  recoveries, in nav2's order (spin, wait, back up), when progress stalls (``navigation``,
  :mod:`soadwa_cli.sim.navigation`); the article profile plans once and never recovers.
  Its A* uses the tight heuristic of its connectivity: ``manhattan`` (|dx| + |dy|) for 4-connected
  moves, the default, and ``octile`` where the connectivity is set to 8 (:func:`profile_defaults`).
  Each is the exact distance on an open grid, so A* finds a path of the same optimal cost as with
  the article's Euclidean heuristic (which underestimates a 4-connected path by up to a factor
  sqrt 2) but expands far fewer cells: 53k instead of 773k on a 1000 x 1000 random map with 20 %
  obstacles (``soadwa bench --scale``). Among equally short paths the two may pick different ones.
  The article profile keeps ``euclidean`` (SPEC 3.1).

A profile only fills in keys that a config (or an algorithm's own overrides) leaves out, so any
single key can still be set by hand.
"""

from __future__ import annotations

from types import MappingProxyType

PROFILES = MappingProxyType({
    "article": MappingProxyType({
        "global_planner": MappingProxyType({"pruning": "turning_reconnect", "smoothing": "bspline", "cost_weight": 0.0,
                                           "plan_margin_m": 0.0,
                                           "heuristic": "euclidean"}),
        "dwa": MappingProxyType({"min_turning_radius_m": None, "curvature_gives_way": False}),
        "navigation": MappingProxyType({"replan": False, "recoveries": ()}),
    }),
    "soadwa": MappingProxyType({
        "global_planner": MappingProxyType({"pruning": "shortest", "smoothing": "curvature", "cost_weight": 2.0,
                                           "plan_margin_m": 0.05,
                                           "heuristic": "manhattan"}),
        "dwa": MappingProxyType({"min_turning_radius_m": 0.5, "curvature_gives_way": True}),
        "navigation": MappingProxyType({"replan": True, "recoveries": ("spin", "wait", "back_up")}),
    }),
})
PROFILE_NAMES = tuple(PROFILES)
PROFILE_SECTIONS = ("global_planner", "dwa", "navigation")


# a profile's heuristic "manhattan" is the tight heuristic of the connectivity: octile for 8
TIGHT_HEURISTIC = MappingProxyType({4: "manhattan", 8: "octile"})


def profile_defaults(profile: str, section: str, connectivity=4) -> dict:
    """The keys that `profile` sets in config `section` (an empty dict for other sections), for a
    global planner of `connectivity` (the profile's tight heuristic follows it: TIGHT_HEURISTIC)."""
    out = dict(PROFILES[profile].get(section, {}))
    if out.get("heuristic") == TIGHT_HEURISTIC[4] and connectivity in (4, 8):
        out["heuristic"] = TIGHT_HEURISTIC[connectivity]
    return out
