"""The article's published numbers, and the one place where its names map to ours.

`paper_tables()` and `paper_claims()` read the packaged copies of the article's tables and claims.
`locate(cell)` says which of our configs, scenarios, algorithms and metrics stand for a cell of
the article's tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import pandas as pd

# Article algorithm names -> ours (SPEC 5).
ALGORITHM_NAMES = {
    "traditional_astar": "astar", "improved_astar": "improved_astar",
    "baseline_astar": "astar", "astar_pruning": "astar_pruned", "astar_pruning_smoothing": "improved_astar",
    "baseline_dwa": "dwa_baseline", "dwa_global_path_terms": "dwa_path_terms", "dwa_dynamic_term": "dwa_dynamic_term",
    "astar": "astar", "dwa": "dwa", "soa_dwa": "soa_dwa",
    "fusion_ref24": "fusion_keynode", "fusion_ref25": "fusion_bspline",
    "traditional": None,  # "the traditional algorithms": A* and DWA together (abstract claims)
}

# Article metric names -> ours. Table 4's "search time" (about 1.5 s) is the planners'
# computation time, not the time to drive 60 m, so it maps to planning_time_s.
METRIC_NAMES = {"search_time_s": "planning_time_s", "smoothness": "total_turning_angle_deg"}

# Article table -> our config; (table, scenario_type, scenario) -> our scenario name.
TABLE_CONFIGS = {1: "table1_random_astar", 3: "table3_ablation_astar", 4: "table4_ablation_dwa",
                 5: "table5_soa_dwa", 6: "table6_lab", "figure15": "figure15_comparison"}
_MAP_PREFIX = {"scenario1": "s1", "scenario2": "s2"}


@dataclass(frozen=True)
class OurCell:
    config: str
    scenario: str
    algorithm: str
    metric: str


def _read(name: str) -> pd.DataFrame:
    with resources.files("soadwa_cli.data").joinpath(name).open("r", encoding="utf-8") as fh:
        return pd.read_csv(fh)


def paper_tables() -> pd.DataFrame:
    return _read("paper_tables.csv")


def paper_claims() -> pd.DataFrame:
    return _read("paper_claims.csv")


def our_scenario(table, scenario_type: str, scenario: str) -> str:
    """Our scenario name for an article (table, scenario type, scenario)."""
    if table in (1, "1", "table1"):
        return scenario  # simple / complex
    if table in (3, "3", "table3"):
        return scenario  # scenario1 / scenario2, static known
    if table in (6, "6", "table6") or scenario == "lab":
        return "lab"
    if scenario_type == "comparison":
        return f"{_MAP_PREFIX[scenario]}_comparison"
    return f"{_MAP_PREFIX[scenario]}_{scenario_type}"


def locate(table, scenario_type: str, scenario: str, algorithm: str, metric: str) -> OurCell:
    key = int(table) if str(table).isdigit() else table
    return OurCell(TABLE_CONFIGS[key], our_scenario(key, scenario_type, scenario), ALGORITHM_NAMES[algorithm],
                   METRIC_NAMES.get(metric, metric))


# The article's references [24] and [25] are not named in the text we have: our algorithms stand in
# for them (docs/guide.md, "Fusion stand-ins"). Ours -> (the article's reference, what the stand-in does).
STAND_INS = {"fusion_keynode": ("[24]", "A* turning nodes as DWA goals"),
             "fusion_bspline": ("[25]", "a DWA following the B-spline of the A* path")}
# The article's own sections that the report cites (issue 23 gives the pruning's).
ARTICLE_SECTIONS = {"pruning": "Section 2.3.1, path pruning"}


def stand_in_label(algorithm: str) -> str:
    """`algorithm` as the report names it: a fusion stand-in says what it stands in for."""
    base = algorithm[: -len("_plus")] if algorithm.endswith("_plus") else algorithm
    if base not in STAND_INS:
        return algorithm
    ref, how = STAND_INS[base]
    return f"{algorithm} (stand-in for fusion {ref}: {how})"


def name_stand_ins(text: str) -> str:
    """`text` with each "fusion [24]" / "fusion [25]" followed by what stands in for it."""
    for ref, how in STAND_INS.values():
        text = text.replace(f"fusion {ref}", f"fusion {ref} (our stand-in: {how})")
    return text
