# Planners compared on your own maps: seeded missions far apart. Each trial draws a start and a
# goal where the robot fits (its radius + missions.margin_m clear of every wall and the map's
# edge), in one connected region, at least missions.min_distance_m apart in a straight line,
# from the trial's own seed; every algorithm of a trial drives the same mission, so the tables
# compare them paired (summary.md's "Missions" section, missions_summary.csv, missions_pairs.csv).
# The rule is written in soadwa_cli/experiments/missions.py and docs/guide.md ("Missions").
#
# `maps` makes one scenario per map, named after the map file (here `lab` and
# `scenario2_rooms`, both bundled 1 m text maps). To run it on your building's maps:
#   soadwa run nav_missions --set 'scenarios[0].maps=[floor1.yaml, floor2.yaml]'
# (ROS map_server .yaml + .pgm, or any map soadwa reads; a relative path is found beside the
# config, else in the current folder, else among the bundled maps), or copy it and edit `maps`:
#   soadwa configs copy nav_missions my_missions.yaml    # then: soadwa run my_missions.yaml
# An entry may carry the map's settings: {file: plan.png, resolution: 0.05, unknown_as: free}.
# Set robot.radius_m to your robot's, and missions.min_distance_m to what is "far" in your maps.
name: nav_missions
description: "Seeded far-apart missions (>= 10 m) on file maps: SOA-DWA, SOA-DWA+, DWA and nav2's DWB, MPPI and RPP, paired"
trials: 10
base_seed: 2025
profile: article
algorithms: [soa_dwa, soa_dwa_plus, dwa, dwb, mppi, rpp]  # nav2's controllers (issue 24) beside them
reference_algorithm: soa_dwa
robot:
  radius_m: 0.3
scenarios:
  - kind: static_known
    maps: [lab, scenario2_rooms]
    missions: {min_distance_m: 10.0, margin_m: 0.1}
