# The built-in algorithms (the article's Section 5), as data: each entry is an AlgorithmSpec (experiments/registry.py).
#
#   global_method  the global path: astar | astar_pruned | improved_astar, or null (none)
#   guidance       null: a global-only algorithm, its path is the result; otherwise how the DWA is
#                  guided: goal (the final goal only) | key_points (the pruned key points) |
#                  astar_turns (the cells where the A* path turns) | spline_samples (points sampled
#                  along a B-spline of the A* path)
#   terms          the DWA evaluation terms (their weights come from dwa.weights)
#   profile        a method profile (experiments/profiles.py) whose settings this algorithm uses,
#                  whatever the config's own profile
#   global_planner, dwa   overrides of the config's sections for this algorithm alone
#
# The "_plus" entries are soadwa's improved method beside the article's rows: never the article's.

astar:
  description: "traditional A*: grid path, cell centres"
  global_method: astar
astar_pruned:
  description: "A* + redundant-node removal (key points; the profile's pruning)"
  global_method: astar_pruned
improved_astar:
  description: "A* + pruning + cubic B-spline smoothing"
  global_method: improved_astar
# The first reading of the two passes of the article's Section 2.3.1 (path pruning) (two_pass: forward line of sight from every node, then
# the backward pass), beside the article profile's, turning_reconnect (experiments/profiles.py).
astar_pruned_two_pass:
  description: "A* + redundant-node removal, the first reading of Section 2.3.1's two passes (two_pass: line of sight from every node)"
  global_method: astar_pruned
  global_planner: {pruning: two_pass}
improved_astar_two_pass:
  description: "A* + two_pass pruning (the first reading of Section 2.3.1) + cubic B-spline smoothing"
  global_method: improved_astar
  global_planner: {pruning: two_pass}
dwa:
  description: "traditional DWA: heads for the final goal; heading + velocity + clearance"
  guidance: goal
  terms: [heading, velocity, clearance]
dwa_baseline:
  description: "DWA ablation baseline: improved A* key points as local goals; classic terms"
  global_method: improved_astar
  guidance: key_points
  terms: [heading, velocity, clearance]
dwa_path_terms:
  description: "baseline + path distance + path heading terms"
  global_method: improved_astar
  guidance: key_points
  terms: [heading, velocity, clearance, path_distance, path_heading]
dwa_dynamic_term:
  description: "baseline + dynamic (pedestrian direction) term"
  global_method: improved_astar
  guidance: key_points
  terms: [heading, velocity, clearance, dynamic]
soa_dwa:
  description: "SOA-DWA: improved A* key points, all six terms"
  global_method: improved_astar
  guidance: key_points
  terms: [heading, velocity, clearance, path_distance, path_heading, dynamic]
fusion_keynode:
  description: "stand-in for fusion [24]: A* turning nodes as DWA local goals; classic terms"
  global_method: astar
  guidance: astar_turns
  terms: [heading, velocity, clearance]
fusion_bspline:
  description: "stand-in for fusion [25]: A* path smoothed by a B-spline, DWA tracks points sampled along it; classic terms"
  global_method: astar
  guidance: spline_samples
  terms: [heading, velocity, clearance]

# soadwa's method (profile soadwa): shortest-subsequence pruning, curvature-aware smoothing and,
# for SOA-DWA, the curvature-limited window.
astar_pruned_plus:
  description: "soadwa: A* + shortest-subsequence pruning"
  global_method: astar_pruned
  profile: soadwa
improved_astar_plus:
  description: "soadwa: A* + shortest-subsequence pruning + curvature-aware B-spline"
  global_method: improved_astar
  profile: soadwa
soa_dwa_plus:
  description: "soadwa: SOA-DWA on the improved A* of soadwa's method, with the curvature-limited window"
  global_method: improved_astar
  guidance: key_points
  terms: [heading, velocity, clearance, path_distance, path_heading, dynamic]
  profile: soadwa

# The field's planners (issue 24): nav2's global planners and controllers, soadwa's own planner
# plugins (experiments/builtin_plugins.py; their code in global_planning/ and local_planning/).
# Their options are nav2's parameters, under nav2's names, with nav2's defaults (`soadwa algorithms`
# lists them; a config sets them with global_planner_options / local_planner_options). Each
# controller follows NavFn's path, as nav2's default bringup pairs them: guidance key_points (the
# planner's key points, else its path, as local goals) and the path itself in the observation.
# Another global planner: {name: x, base: mppi, global_planner_plugin: theta_star}, or the
# shorthand {global: theta_star, local: mppi} (registry.py: parse_algorithm_list).
navfn:
  description: "nav2's NavFn: Dijkstra over the inflation cost of the map (nav2_navfn_planner)"
  global_planner_plugin: navfn
theta_star:
  description: "nav2's Theta*: any-angle A* over the inflation cost (nav2_theta_star_planner)"
  global_planner_plugin: theta_star
dwb:
  description: "nav2's DWB controller (dwb_core, nav2's default critics and scales), following NavFn's path"
  global_planner_plugin: navfn
  guidance: key_points
  local_planner_plugin: dwb
  # nav2's default behaviour tree (navigate_to_pose_w_replanning_and_recovery.xml): the path
  # planned again at 1 Hz on the map as sensed, and its recoveries when progress stalls
  navigation: {replan: true, recoveries: [spin, wait, back_up]}
  # nav2's speed defaults are a TurtleBot3's (0.26 m/s); lifted here so that the config's robot
  # limits (which cap every controller, nav2's included) set the speed, as for the other algorithms
  local_planner_options: {max_vel_x: 10.0, max_speed_xy: 10.0, max_vel_theta: 10.0}
mppi:
  description: "nav2's MPPI controller (nav2_mppi_controller, differential drive, seeded from the trial), following NavFn's path"
  global_planner_plugin: navfn
  guidance: key_points
  local_planner_plugin: mppi
  # nav2's default behaviour tree (navigate_to_pose_w_replanning_and_recovery.xml): the path
  # planned again at 1 Hz on the map as sensed, and its recoveries when progress stalls
  navigation: {replan: true, recoveries: [spin, wait, back_up]}
  # nav2's vx_max 0.5 m/s and wz_max 1.9 rad/s lifted: the config's robot limits cap them (see dwb)
  local_planner_options: {vx_max: 10.0, wz_max: 10.0}
rpp:
  description: "nav2's Regulated Pure Pursuit controller (nav2_regulated_pure_pursuit_controller), following NavFn's path"
  global_planner_plugin: navfn
  guidance: key_points
  local_planner_plugin: rpp
  # nav2's default behaviour tree (navigate_to_pose_w_replanning_and_recovery.xml): the path
  # planned again at 1 Hz on the map as sensed, and its recoveries when progress stalls
  navigation: {replan: true, recoveries: [spin, wait, back_up]}
  # nav2's desired_linear_vel 0.5 m/s lifted: the robot's top speed and window cap it (see dwb)
  local_planner_options: {desired_linear_vel: 10.0}
