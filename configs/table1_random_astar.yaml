# Table 1 of the article: traditional vs improved A* on 30 random simple (20 %) and 30 random
# complex (25 %) 30 x 30 maps; every trial draws a new map from its own seed.
name: table1_random_astar
description: "Table 1: traditional vs improved A* on random 30 x 30 maps"
trials: 30
base_seed: 2025
# The article's procedure (profile: article); rows named *_plus are soadwa's improved method
# (profile soadwa), shown beside the article's rows, never in their place.
profile: article
algorithms: [astar, improved_astar, improved_astar_plus]
robot:
  radius_m: 0.3
global_planner:
  connectivity: 4
scenarios:
  - name: simple
    kind: static_known
    map: {random: {width: 30, height: 30, obstacles: 180}}
    start: [0, 0]
    goal: [29, 29]
  - name: complex
    kind: static_known
    map: {random: {width: 30, height: 30, obstacles: 225}}
    start: [0, 0]
    goal: [29, 29]
