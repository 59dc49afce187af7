"""The report's short glossary: the words the report uses that a new reader cannot know, each
with the article's own section where there is one, or the guide's."""

from __future__ import annotations

from soadwa_cli.analysis.claims import TIE_RULE
from soadwa_cli.analysis.differences import LARGE_DIFF_PCT
from soadwa_cli.analysis.metric_units import NEAR_ZERO_RULE
from soadwa_cli.analysis.paper import ARTICLE_SECTIONS, STAND_INS


def glossary_section() -> list[str]:
    stand_ins = "; ".join(f"`{ours}` for fusion {ref} ({how})" for ours, (ref, how) in STAND_INS.items())
    terms = [
        ("path pruning", f"the article's {ARTICLE_SECTIONS['pruning']}: two passes that remove redundant nodes "
         "from the A* path, leaving the key points."),
        ("`turning_reconnect`", "our reading of those two passes, the `article` profile's: pass 1 keeps the "
         "start, the goal and the A* path's corners; pass 2 walks back from the goal, joining each corner to "
         "the farthest-back corner it sees. `two_pass` is the other reading (a forward line-of-sight pass); "
         "`shortest` is soadwa's (the shortest subsequence of the A* nodes)."),
        ("Va with both parts", "the article's admissible velocities, with both of its bounds: a velocity "
         "(v, ω) is kept when v ≤ √(2·dist·a_v) and |ω| ≤ √(2·dist·a_ω), dist being the distance to the "
         "nearest obstacle on its arc (not the speed bound alone)."),
        ("profile", "a named set of defaults: `article` runs the article's procedure (every table's main "
         "rows), `soadwa` runs soadwa's improved method (the `*_plus` rows) (docs/guide.md, \"Two methods\")."),
        ("stand-in", f"an algorithm we run in place of one the article cites but does not describe: {stand_ins} "
         "(docs/guide.md, \"Fusion stand-ins\")."),
        ("weak", "a claim resting on a scenario in which the algorithm or a baseline succeeds in under half "
         "of the trials."),
        ("tie", f"{TIE_RULE}."),
        ("near zero", f"{NEAR_ZERO_RULE}."),
        ("large difference", f"a cell of ours off the article's by {LARGE_DIFF_PCT:.0f} % of its value or more "
         "(\"Where and why we differ\")."),
        ("non-smooth turning point", "a turning point bending tighter than the robot's minimum turning radius "
         "(`min_turning_radius_m`, 0.5 m: max speed over max yaw rate) (docs/guide.md, \"Metrics\")."),
        ("planning time", "CPU seconds of the planner calls (global plus local) on the machine that ran the "
         "report; travel time is simulated seconds to the goal."),
    ]
    return ["## Glossary", ""] + [f"- **{word}**: {text}" for word, text in terms] + [""]
