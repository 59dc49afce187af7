# The MovingAI grid-pathfinding benchmark (N. Sturtevant, "Benchmarks for Grid-Based
# Pathfinding", IEEE TCIAIG 4(2):144-148, 2012): the 8-connected A* pipeline on two benchmark
# maps, with the start/goal pairs and optimal lengths of their .scen problem sets (bundled under
# maps/movingai/, see the README there). Trial i of a scenario is problem i of its selection.
# `astar` must match every optimal length (length_ratio 1); pruning and smoothing cut corners
# of the 8-connected path, so their ratio can fall below 1.
name: movingai_benchmark
description: "MovingAI benchmark: 8-connected A*, pruned A* and improved A* against the optimal lengths"
trials: 100
base_seed: 2025
profile: article
algorithms: [astar, astar_pruned, improved_astar, improved_astar_plus]
robot:
  radius_m: 0.3
global_planner:
  connectivity: 8
keep_trajectories: 3
scenarios:
  - name: arena
    kind: static_known
    map: {file: movingai/arena.map}
    scen: {file: movingai/arena.map.scen, limit: 100}
  - name: random-32-32-20
    kind: static_known
    map: {file: movingai/random-32-32-20.map}
    scen: {file: movingai/random-32-32-20-random-1.scen, limit: 100}
