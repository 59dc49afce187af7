"""The named algorithms that configs refer to (SPEC 5), in one registry.

A global-only algorithm is a stopping point of the improved-A* pipeline; its path is the result.
A closed-loop algorithm is a global path (or none), a guidance rule and a set of DWA evaluation
terms, driven through the simulator; the ablations differ only in these fields.
"""

from __future__ import annotations

from dataclasses import dataclass

from soadwa_cli.errors import InputError


CLASSIC_TERMS = ("heading", "velocity", "clearance")
PATH_TERMS = ("path_distance", "path_heading")


@dataclass(frozen=True)
class AlgorithmSpec:
    """One named algorithm.

    global_method: the global path it plans ("astar", "astar_pruned", "improved_astar") or None.
    guidance: None for a global-only algorithm (its path is the result); otherwise how the DWA is
    guided: "goal" (the final goal only), "key_points" (the pruned key points), "astar_turns" (the
    cells where the A* path changes direction), "spline_samples" (points sampled along a B-spline).
    terms: the DWA evaluation terms it uses (their weights come from the config's dwa.weights).
    """

    name: str
    description: str
    global_method: str | None
    guidance: str | None = None
    terms: tuple[str, ...] = ()

    @property
    def closed_loop(self) -> bool:
        return self.guidance is not None


ALGORITHMS: dict[str, AlgorithmSpec] = {
    spec.name: spec
    for spec in (
        AlgorithmSpec("astar", "traditional A*: grid path, cell centres", "astar"),
        AlgorithmSpec("astar_pruned", "A* + redundant-node removal (key points)", "astar_pruned"),
        AlgorithmSpec("improved_astar", "A* + pruning + cubic B-spline smoothing", "improved_astar"),
        AlgorithmSpec("dwa", "traditional DWA: heads for the final goal; heading + velocity + clearance",
                      None, "goal", CLASSIC_TERMS),
        AlgorithmSpec("dwa_baseline", "DWA ablation baseline: improved A* key points as local goals; classic terms",
                      "improved_astar", "key_points", CLASSIC_TERMS),
        AlgorithmSpec("dwa_path_terms", "baseline + path distance + path heading terms",
                      "improved_astar", "key_points", CLASSIC_TERMS + PATH_TERMS),
        AlgorithmSpec("dwa_dynamic_term", "baseline + dynamic (pedestrian direction) term",
                      "improved_astar", "key_points", CLASSIC_TERMS + ("dynamic",)),
        AlgorithmSpec("soa_dwa", "SOA-DWA: improved A* key points, all six terms",
                      "improved_astar", "key_points", CLASSIC_TERMS + PATH_TERMS + ("dynamic",)),
        AlgorithmSpec("fusion_keynode", "stand-in for fusion [24]: A* turning nodes as DWA local goals; classic terms",
                      "astar", "astar_turns", CLASSIC_TERMS),
        AlgorithmSpec("fusion_bspline", "stand-in for fusion [25]: A* path smoothed by a B-spline, DWA tracks points "
                      "sampled along it; classic terms", "astar", "spline_samples", CLASSIC_TERMS),
    )
}


def get_algorithm(name: str) -> AlgorithmSpec:
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise InputError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}") from None


def check_algorithm_names(names: list[str], key: str, source: str) -> None:
    if not names:
        raise InputError(f"key '{key}': needs at least one algorithm", source=source)
    for i, name in enumerate(names):
        if name not in ALGORITHMS:
            raise InputError(f"key '{key}[{i}]': unknown algorithm {name!r} (known: {', '.join(ALGORITHMS)})",
                             source=source)
    if len(set(names)) != len(names):
        raise InputError(f"key '{key}': an algorithm is listed twice", source=source)
