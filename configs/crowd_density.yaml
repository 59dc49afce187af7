# Beyond the article: the crowd experiment (issue 15 item 5). NOT an article table.
# Written by tools/author_crowd_density.py from configs/scenarios.yaml; do not edit by hand
# (run `python tools/author_crowd_density.py` again; tests check the two agree).
#
# Design, fixed before any run of it was seen (docs/guide.md, "Crowd experiment"):
# - the article's two dynamic scenarios s1_dynamic_unknown and s2_dynamic_unknown (their map,
#   start, goal and kind as the library has them);
# - 2, 4, 8 and 16 pedestrians: the scenario's own synced walkers first (up to the count, in
#   their order, as written there), topped up with `random` walkers drawn per trial from the
#   trial's seed (sim/scenario.py: random_walkers, its default speed, radius and distances);
# - models linear (ignores the robot: one variant), social_force and orca, each with the robot
#   seen and unseen (sees_robot true / false); at_end turn_back;
# - 2 maps x 5 variants x 4 densities = 40 scenarios, named <map>_<variant>_<density>;
# - dwa, soa_dwa and soa_dwa_plus, and nav2's dwb, mppi and rpp (added by issue 24), profile
#   article, reference soa_dwa.
# Trials: 30, by the criterion fixed in advance: at least 10, and a full `soadwa run
# crowd_density` of at most about 4 minutes on 2 workers. Measured on the project's 2-core machine, with pyrvo and the social force step
# compiled (tools/bench_crowd_speed.py): 1200 trials in 182 s, the whole command 3 min 13 s
# (10 trials took 4 min 6 s with the step in numpy), with the first three algorithms only.
# orca needs pyrvo (pip install 'soadwa[crowds]'); without it `unavailable_models: skip` leaves
# the orca scenarios out with one note, recorded in the manifest (`refuse` would stop the run).
name: crowd_density
description: "Beyond the article: success, collisions and social metrics against crowd density, per pedestrian model"
trials: 30
base_seed: 2025
profile: article
algorithms: [dwa, soa_dwa, soa_dwa_plus, dwb, mppi, rpp]
reference_algorithm: soa_dwa
keep_trajectories: 1
unavailable_models: skip
scenarios:
  - name: s1_linear_2
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: linear
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
  - name: s1_linear_4
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: linear
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 1}
  - name: s1_linear_8
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: linear
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 5}
  - name: s1_linear_16
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: linear
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 13}
  - name: s1_sf_seen_2
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
  - name: s1_sf_seen_4
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 1}
  - name: s1_sf_seen_8
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 5}
  - name: s1_sf_seen_16
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 13}
  - name: s1_sf_unseen_2
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
  - name: s1_sf_unseen_4
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 1}
  - name: s1_sf_unseen_8
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 5}
  - name: s1_sf_unseen_16
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: social_force
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 13}
  - name: s1_orca_seen_2
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: orca
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
  - name: s1_orca_seen_4
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: orca
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 1}
  - name: s1_orca_seen_8
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: orca
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 5}
  - name: s1_orca_seen_16
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: orca
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 13}
  - name: s1_orca_unseen_2
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: orca
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
  - name: s1_orca_unseen_4
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: orca
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 1}
  - name: s1_orca_unseen_8
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: orca
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 5}
  - name: s1_orca_unseen_16
    kind: dynamic_unknown
    map: {file: scenario1}
    pedestrians:
      model: orca
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}
        - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8}
        - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}
      random: {count: 13}
  - name: s2_linear_2
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: linear
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
  - name: s2_linear_4
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: linear
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 2}
  - name: s2_linear_8
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: linear
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 6}
  - name: s2_linear_16
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: linear
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 14}
  - name: s2_sf_seen_2
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: social_force
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
  - name: s2_sf_seen_4
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: social_force
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 2}
  - name: s2_sf_seen_8
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: social_force
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 6}
  - name: s2_sf_seen_16
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: social_force
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 14}
  - name: s2_sf_unseen_2
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: social_force
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
  - name: s2_sf_unseen_4
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: social_force
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 2}
  - name: s2_sf_unseen_8
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: social_force
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 6}
  - name: s2_sf_unseen_16
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: social_force
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 14}
  - name: s2_orca_seen_2
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: orca
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
  - name: s2_orca_seen_4
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: orca
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 2}
  - name: s2_orca_seen_8
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: orca
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 6}
  - name: s2_orca_seen_16
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: orca
      sees_robot: true
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 14}
  - name: s2_orca_unseen_2
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: orca
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
  - name: s2_orca_unseen_4
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: orca
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 2}
  - name: s2_orca_unseen_8
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: orca
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 6}
  - name: s2_orca_unseen_16
    kind: dynamic_unknown
    map: {file: scenario2}
    pedestrians:
      model: orca
      sees_robot: false
      at_end: turn_back
      walkers:
        - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}
        - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}
      random: {count: 14}
