# Table 3 of the article: A* ablation (baseline, + pruning, + smoothing) on the two fixed maps,
# static and known. The planners are deterministic, so every trial gives the same path (std 0).
name: table3_ablation_astar
description: "Table 3: A* ablation on scenario 1 and scenario 2 (static known)"
trials: 30
base_seed: 2025
# The article's procedure (profile: article, whose pruning is turning_reconnect, the reading of
# SPEC 3.2 that the criterion fixed in advance chose); the *_two_pass rows are the other reading
# (two_pass), and rows named *_plus are soadwa's improved method (profile soadwa), each shown beside
# the article's rows, never in their place.
profile: article
algorithms: [astar, astar_pruned, improved_astar, astar_pruned_two_pass, improved_astar_two_pass,
             astar_pruned_plus, improved_astar_plus]
robot:
  radius_m: 0.3
global_planner:
  connectivity: 4
scenarios:
  - name: scenario1
    kind: static_known
    map: {file: scenario1}
    start: [0, 0]
    goal: [29, 29]
  - name: scenario2
    kind: static_known
    map: {file: scenario2}
    start: [0, 0]
    goal: [29, 29]
