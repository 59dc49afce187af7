"""The crowd experiment's design and its table of outcomes against density.

:func:`trials_design` reads, per scenario with pedestrians, the map, pedestrian model, visibility
and density from trials.csv's own columns (``pedestrian_model``, ``pedestrians``,
``pedestrians_see_robot``; see :data:`soadwa_cli.experiments.runner.CROWD_COLUMNS`);
:func:`crowd_design` reads them from a crowd config (its ``as_dict`` form, as a manifest holds it),
for a trials.csv written before those columns; :func:`design_of` takes the first that applies.
:func:`is_density_design` is the rule for a density table and figure. :func:`crowd_density_table` counts,
per map, model and visibility, density and algorithm, the successes and collisions with their
Wilson 95 % intervals and the social metrics over the successful trials. The report's crowd
section and the density figures are drawn from these.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from soadwa_cli.analysis.summary import grouped_outcome_counts

MODEL_LABELS = {"linear": "linear", "social_force": "social force", "orca": "ORCA"}
# the social metrics of the crowd section (mean +- std over successful trials); the others are in
# summary.csv. close_time_s is intimate_time_s + personal_time_s: the time within 1.2 m, edge to edge.
CROWD_METRICS = (("min_pedestrian_distance_m", "min gap to a pedestrian (m)"),
                 ("close_time_s", "time within 1.2 m (s)"), ("min_time_to_collision_s", "min time to collision (s)"))


def crowd_variant(model: str, sees_robot: bool) -> str:
    """The label of a model and visibility: "linear" (it never reacts to the robot), else e.g.
    "social force, robot seen"."""
    label = MODEL_LABELS.get(model, model)
    return label if model == "linear" else f"{label}, robot {'seen' if sees_robot else 'unseen'}"


def crowd_design(scenarios: list[dict]) -> pd.DataFrame:
    """Per scenario of a config (its ``as_dict`` form, as a manifest holds it): its map, pedestrian
    model, sees_robot, variant label and density (configured walkers + random ones). Empty unless
    every scenario has a pedestrian model (the mapping form of ``pedestrians``)."""
    rows = []
    for sc in scenarios or []:
        crowd = sc.get("crowd") if isinstance(sc, dict) else None
        if not isinstance(crowd, dict) or "model" not in crowd:
            return pd.DataFrame()
        random = crowd.get("random") or {}
        mp = sc.get("map") or {}
        rows.append({"scenario": str(sc.get("name")), "map": str(mp.get("file") or "random map"),
                     "model": str(crowd["model"]), "sees_robot": bool(crowd.get("sees_robot", True)),
                     "variant": crowd_variant(str(crowd["model"]), bool(crowd.get("sees_robot", True))),
                     "density": len(sc.get("pedestrians") or []) + int(random.get("count") or 0)})
    return pd.DataFrame(rows)


def trials_design(trials: pd.DataFrame) -> pd.DataFrame:
    """Per scenario with pedestrians (``pedestrian_model`` other than "none" in its closed-loop
    rows): its map (the trials' ``map``; "random map" when it varies per trial), model, sees_robot,
    variant label and density (``pedestrians``), in the trials' order. Empty when trials.csv has
    no such columns (written before them) or no scenario has pedestrians."""
    from soadwa_cli.analysis.summary import as_bool

    if not {"pedestrian_model", "pedestrians", "pedestrians_see_robot"} <= set(trials.columns):
        return pd.DataFrame()
    t = trials[trials["pedestrian_model"].notna() & (trials["pedestrian_model"].astype(str) != "none")]
    rows = []
    for scen, g in t.groupby(t["scenario"].astype(str), sort=False):
        model, sees = str(g["pedestrian_model"].iloc[0]), bool(as_bool(g["pedestrians_see_robot"]).iloc[0])
        maps = g["map"].astype(str).unique() if "map" in g else []
        rows.append({"scenario": scen, "map": str(maps[0]) if len(maps) == 1 else "random map", "model": model,
                     "sees_robot": sees, "variant": crowd_variant(model, sees),
                     "density": int(pd.to_numeric(g["pedestrians"]).iloc[0])})
    return pd.DataFrame(rows)


def design_of(trials: pd.DataFrame | None, scenarios: list[dict]) -> pd.DataFrame:
    """The crowd design of a run: from its trials' crowd columns (:func:`trials_design`), else
    (a trials.csv written before them) from its config's scenarios (:func:`crowd_design`)."""
    if trials is not None and "pedestrian_model" in trials.columns:
        return trials_design(trials)
    return crowd_design(scenarios)


def is_density_design(design: pd.DataFrame) -> bool:
    """A crowd design worth a density table and figure (a run of the crowd experiment's kind): some
    map and variant (model and visibility) at two densities or more."""
    return len(design) > 0 and bool((design.groupby(["map", "variant"])["density"].nunique() > 1).any())


def crowd_density_table(trials: pd.DataFrame, design: pd.DataFrame) -> pd.DataFrame:
    """One row per map, variant, density and algorithm: trials n, successes, collisions (with a
    pedestrian, with the robot at fault: moving at contact), their Wilson 95 % intervals, and each
    :data:`CROWD_METRICS` entry's mean, std and n over the successful trials. Counted from the
    trials (:func:`~soadwa_cli.analysis.summary.outcome_counts`, by group at once); rows in the design's order of
    maps and variants, densities ascending, algorithms in the trials' order."""
    from soadwa_cli.analysis.summary import as_bool
    from soadwa_cli.analysis.stat_tests import wilson_interval

    t = trials[trials["scenario"].astype(str).isin(set(design["scenario"]))].copy()
    t["scenario"] = t["scenario"].astype(str)
    t = t.merge(design[["scenario", "map", "variant", "density"]].rename(columns={"map": "crowd_map"}),
                on="scenario", how="left")
    if {"intimate_time_s", "personal_time_s"} <= set(t.columns):
        t["close_time_s"] = t["intimate_time_s"].astype(float) + t["personal_time_s"].astype(float)
    maps = list(dict.fromkeys(design["map"]))
    variants = list(dict.fromkeys(design["variant"]))
    algorithms = list(dict.fromkeys(t["algorithm"].astype(str)))
    rows = []
    by = ["crowd_map", "variant", "density", "algorithm"]
    counted = grouped_outcome_counts(t, by) if "outcome" in t else {}
    for (mp, variant, density, alg), g in t.groupby(by, sort=False):
        n = len(g)
        ok = g[as_bool(g["success"])]
        c = counted.get((mp, variant, density, alg), {})
        row = {"map": mp, "variant": variant, "density": int(density), "algorithm": str(alg), "n": n,
               "successes": len(ok), "collisions": c.get("collision_rate", 0),
               "pedestrian_collisions": c.get("pedestrian_collision_rate", 0),
               "robot_at_fault": c.get("robot_at_fault_collision_rate", 0)}
        for key, count in (("success", len(ok)), ("collision", row["collisions"]), ("fault", row["robot_at_fault"])):
            row[f"{key}_rate"] = count / n if n else np.nan
            row[f"{key}_ci_low"], row[f"{key}_ci_high"] = wilson_interval(count, n)
        for metric, _ in CROWD_METRICS:
            vals = ok[metric].astype(float).dropna() if metric in ok else pd.Series(dtype=float)
            row[f"{metric}_mean"] = float(vals.mean()) if len(vals) else np.nan
            row[f"{metric}_std"] = float(vals.std(ddof=1)) if len(vals) > 1 else np.nan
            row[f"{metric}_n"] = len(vals)
        rows.append(row)
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    out["_m"] = out["map"].map(maps.index)
    out["_v"] = out["variant"].map(variants.index)
    out["_a"] = out["algorithm"].map(algorithms.index)
    return out.sort_values(["_m", "_v", "density", "_a"], kind="stable").drop(columns=["_m", "_v", "_a"]) \
        .reset_index(drop=True)

